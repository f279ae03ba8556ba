//! One MPPI solve, 1024 rollouts x 50 steps with CVaR lookups, one core (paper settings).
//!
//! `cargo bench --bench plan`.

use criterion::{Criterion, criterion_group, criterion_main};
use pietra::config::NoiseSampler;
use pietra::plan::{CostToGo, CvarMap, Mppi, MppiConfig, noise};

fn solve(c: &mut Criterion) {
    // A hardware-sized map (81 x 96 cells, 13 yaw bins) with a blocked patch.
    let mut map = CvarMap::uniform(81, 96, 0.5, 13, [0.9, 0.95, 0.05, 0.05]);
    for iy in 40..50 {
        for ix in 30..36 {
            map.set_cell(ix, iy, [0.5, 0.5, 0.7, 0.1]);
        }
    }
    // The default sampler (Box-Muller), then the former one (the ziggurat).
    let cfg = MppiConfig::default();
    let mut m = Mppi::new(cfg.clone(), 1);
    c.bench_function("mppi_solve_1024x50", |b| {
        b.iter(|| m.solve(&map, [5.0, 20.0, 0.3], [35.0, 40.0]))
    });
    let ziggurat = MppiConfig {
        noise_sampler: NoiseSampler::Ziggurat,
        ..cfg.clone()
    };
    let mut m = Mppi::new(ziggurat, 1);
    c.bench_function("mppi_solve_1024x50_ziggurat", |b| {
        b.iter(|| m.solve(&map, [5.0, 20.0, 0.3], [35.0, 40.0]))
    });
    // As navigation plans: the cost-to-go over the map's cells.
    let (roll, pitch) = (cfg.roll_max_rad, cfg.pitch_max_rad);
    let field = CostToGo::grid(&map, [35.0, 40.0], roll, pitch, 0.0);
    let mut m = Mppi::new(cfg, 1).with_cost_to_go(field);
    c.bench_function("mppi_solve_1024x50_grid", |b| {
        b.iter(|| m.solve(&map, [5.0, 20.0, 0.3], [35.0, 40.0]))
    });
}

/// A solve's 102,400 standard normals (1024 rollouts x 50 steps x 2) by each sampler.
fn normals(c: &mut Criterion) {
    use rand::SeedableRng;
    let mut rng = pietra::rng::Rng::seed_from_u64(1);
    let mut out = vec![0.0f32; 102_400];
    c.bench_function("normals_102400_ziggurat", |b| {
        b.iter(|| noise::fill_ziggurat(&mut rng, &mut out))
    });
    c.bench_function("normals_102400_box_muller", |b| {
        b.iter(|| noise::fill_box_muller(&mut rng, &mut out))
    });
}

criterion_group!(benches, solve, normals, cvar_map, inference_vs_gemm_peak);
criterion_main!(benches);

/// Features to CVaR for a hardware-sized map: 81 x 96 cells of 0.5 m, 13 yaw bins, PIETRA-sized
/// network (720-256-256-16, four heads, flow, scales), three risk levels; all cores.
fn cvar_map(c: &mut Criterion) {
    use pietra::bins::ParamBins;
    use pietra::config::{DatasetConfig, PriorConfig, TerrainConfig, VehicleConfig};
    use pietra::dataset::FeatureLayout;
    use pietra::plan::{MapModel, cvar_maps};
    use pietra::prior::PhysicsPrior;
    use pietra::terrain::{Map, generate_map};
    let big = generate_map(&TerrainConfig::default(), 2024, 0, pietra::Split::Test, 4);
    let (nx, ny) = (406, 481); // 40.5 m x 48 m at 0.1 m
    let mut terrain = Map::flat(0, pietra::Split::Test, nx, ny, 0.1);
    for iy in 0..ny {
        for ix in 0..nx {
            terrain.elevation_m[iy * nx + ix] = big.node(ix, iy);
        }
    }
    let (d, v) = (DatasetConfig::default(), VehicleConfig::default());
    let layout = FeatureLayout::new(&d, &v);
    let bins = ParamBins::from_config(&d);
    let phys = PhysicsPrior::new(&PriorConfig::default(), bins);
    let trained = pietra_sized(layout.len());
    let norm = (vec![0.0; layout.len()], vec![1.0; layout.len()]);
    let mm = MapModel {
        trained: Some(&trained),
        uniform: false,
        norm: &norm,
        ood_log_q: Some(0.0),
    };
    let mut g = c.benchmark_group("cvar_map");
    g.sample_size(10);
    g.bench_function("hardware_81x96x13_pietra_3_alphas", |b| {
        b.iter(|| {
            cvar_maps(
                &terrain,
                &mm,
                &layout,
                &v,
                &phys,
                (0.5, 13),
                &[0.4, 0.6, 0.8],
            )
        })
    });
    g.finish();
}

/// The CVaR map's network inference alone (101,088 poses = 81 x 96 cells x 13 yaws, the
/// PIETRA-sized network: about 52.9 GFLOP, 2 x 261.8 k multiply-adds per pose) beside the f32
/// matrix-multiply peak of the same backend (1024^3, 2.15 GFLOP per product): one product per
/// thread on all threads, and one product on one thread. GFLOP/s = GFLOP / median seconds (docs/performance.md).
fn inference_vs_gemm_peak(c: &mut Criterion) {
    use pietra::model::{device, tensor2};
    use pietra::train::{Prepared, predict};
    use rand::{RngExt, SeedableRng};
    let (n, f, b) = (81 * 96 * 13, 720, 12);
    let trained = pietra_sized(f);
    let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(2);
    let data = Prepared::unlabelled(
        (0..n * f).map(|_| r.random_range(-1.0f32..1.0)).collect(),
        f,
        vec![1.0 / b as f32; n * 4 * b],
        b,
        (vec![0.0; f], vec![1.0; f]),
    );
    let idx: Vec<usize> = (0..n).collect();
    let mut g = c.benchmark_group("inference_vs_gemm_peak");
    g.sample_size(10);
    g.bench_function("cvar_map_inference_101088_poses", |bch| {
        bch.iter(|| predict(&trained, &data, &idx))
    });
    let m = 1024;
    let d = device(false);
    let a: Vec<f32> = (0..m * m).map(|_| r.random_range(-1.0f32..1.0)).collect();
    let w: Vec<f32> = (0..m * m).map(|_| r.random_range(-1.0f32..1.0)).collect();
    let (ta, tw) = (tensor2(a, m, m, &d), tensor2(w, m, m, &d));
    // One independent product per thread (as the inference's chunks run): threads x 2.15 GFLOP.
    g.bench_function("gemm_f32_1024_one_per_thread", |bch| {
        use rayon::prelude::*;
        bch.iter(|| {
            (0..rayon::current_num_threads())
                .into_par_iter()
                .map(|_| ta.clone().matmul(tw.clone()).into_data())
                .count()
        })
    });
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("a one-thread pool");
    g.bench_function("gemm_f32_1024_one_core", |bch| {
        bch.iter(|| one.install(|| ta.clone().matmul(tw.clone()).into_data()))
    });
    g.finish();
}

/// An untrained PIETRA-sized model (`n_features`-256-256-16 encoder, four 16-64-12 heads, 8-layer
/// flow, 16-32-4 scales) from a fixed stream.
fn pietra_sized(n_features: usize) -> pietra::train::Trained {
    use pietra::model::{EvidentialNet, NetConfig};
    let net_config = NetConfig {
        n_features,
        encoder_hidden: vec![256, 256],
        latent_dim: 16,
        decoder_hidden: 64,
        n_bins: 12,
        flow_layers: 8,
        scaler_hidden: 32,
        log_budget_offset: 0.0,
    };
    let net = EvidentialNet::new(
        &net_config,
        &mut pietra::rng::stream(1, pietra::rng::Stage::Train, 0),
        &pietra::model::device(false),
    );
    pietra::train::Trained::from_net(pietra::train::Method::Pietra, net, net_config)
}
