//! Simulator and feature-extraction speed on a rock map (fixed seeds). One core.
//!
//! `cargo bench --bench sim`; the README quotes the medians.

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use pietra::Split;
use pietra::config::{DatasetConfig, SimConfig, TerrainConfig, VehicleConfig};
use pietra::dataset::{FeatureLayout, extract_patch, prior_inputs};
use pietra::sim::{BallCar, Car, Command, SimWorld};
use pietra::terrain::generate_map;

const STEPS: u64 = 500;

fn sim_step(c: &mut Criterion) {
    let map = generate_map(&TerrainConfig::default(), 2024, 0, Split::Train, 8);
    let v = VehicleConfig::default();
    let mut g = c.benchmark_group("sim");
    g.throughput(Throughput::Elements(STEPS));
    g.sample_size(20);
    let mut k = 0usize;
    // The default (8 solver iterations) and rapier's own default (4) for comparison.
    for iters in [8usize, 4] {
        let sim = SimConfig {
            solver_iterations: iters,
            ..SimConfig::default()
        };
        g.bench_function(format!("car_on_rock_map_500_steps/iters_{iters}"), |b| {
            b.iter_batched(
                || {
                    let s = map.spawns[k % map.spawns.len()];
                    k += 1;
                    let mut w = SimWorld::new(&map, &sim, v.friction);
                    let car = Car::spawn(&mut w, &v, s.x_m, s.y_m, s.yaw_rad, |x, y| {
                        map.height_at(x, y)
                    });
                    (w, car)
                },
                |(mut w, mut car)| {
                    for i in 0..STEPS {
                        let steer = 0.3 * (i as f64 * 0.01).sin();
                        car.apply(
                            &mut w,
                            Command {
                                speed_mps: 2.0,
                                steer_rad: steer,
                            },
                            0.01,
                        );
                        w.step();
                    }
                    car.state(&w)
                },
                BatchSize::PerIteration,
            )
        });
    }
    // The ball-cast car (`sim.car = "ball_cast"`) at the default substeps, on the same drives.
    let sim = SimConfig::default();
    g.bench_function("ball_car_on_rock_map_500_steps/iters_8", |b| {
        b.iter_batched(
            || {
                let s = map.spawns[k % map.spawns.len()];
                k += 1;
                let mut w = SimWorld::new(&map, &sim, v.friction);
                let car = BallCar::spawn(&mut w, &v, s.x_m, s.y_m, s.yaw_rad, |x, y| {
                    map.height_at(x, y)
                });
                (w, car)
            },
            |(mut w, mut car)| {
                for i in 0..STEPS {
                    let steer = 0.3 * (i as f64 * 0.01).sin();
                    let cmd = Command {
                        speed_mps: 2.0,
                        steer_rad: steer,
                    };
                    car.apply(&mut w, &map, cmd, 0.01, false);
                    w.step();
                }
                car.state(&w)
            },
            BatchSize::PerIteration,
        )
    });
    g.finish();
}

fn features(c: &mut Criterion) {
    let map = generate_map(&TerrainConfig::default(), 2024, 0, Split::Train, 8);
    let (v, d) = (VehicleConfig::default(), DatasetConfig::default());
    let layout = FeatureLayout::new(&d, &v);
    let mut out = vec![0.0f32; layout.len()];
    let mut g = c.benchmark_group("dataset");
    g.throughput(Throughput::Elements(1));
    let mut i = 0u32;
    g.bench_function("patch_and_prior_inputs", |b| {
        b.iter(|| {
            i = i.wrapping_add(1);
            let (x, y, yaw) = (10.0 + (i % 300) as f64 * 0.1, 20.0, (i % 13) as f64 * 0.48);
            let u = extract_patch(&map, &layout, x, y, yaw, &mut out);
            let p = prior_inputs(&map, &layout, &v, x, y, yaw);
            (u, p)
        })
    });
    g.finish();
}

criterion_group!(benches, sim_step, features);
criterion_main!(benches);
