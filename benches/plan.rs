//! One MPPI solve, 1024 rollouts x 50 steps with CVaR lookups, one core (paper settings).
//!
//! `cargo bench --bench plan`.

use criterion::{Criterion, criterion_group, criterion_main};
use pietra::plan::{CvarMap, Mppi, MppiConfig};

fn solve(c: &mut Criterion) {
    // A hardware-sized map (81 x 96 cells, 13 yaw bins) with a blocked patch.
    let mut map = CvarMap::uniform(81, 96, 0.5, 13, [0.9, 0.95, 0.05, 0.05]);
    for iy in 40..50 {
        for ix in 30..36 {
            map.set_cell(ix, iy, [0.5, 0.5, 0.7, 0.1]);
        }
    }
    let mut m = Mppi::new(MppiConfig::default(), 1);
    c.bench_function("mppi_solve_1024x50", |b| {
        b.iter(|| m.solve(&map, [5.0, 20.0, 0.3], [35.0, 40.0]))
    });
}

criterion_group!(benches, solve);
criterion_main!(benches);
