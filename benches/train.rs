//! One training step at the size of the PyTorch baseline in DEPS.md: an 800-256-256-16 encoder
//! with four 16-64-12 softmax heads, batch 512, Adam, f32, one thread; with (EVORA: 8-layer
//! radial flow, UEMD2 and entropy) and without (Vanilla: EMD2) the flow.
//!
//! `cargo bench --bench train`; samples/s = 512 / median step time.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use pietra::model::{EvidentialNet, NetConfig};
use pietra::train::{Method, Prepared, TrainConfig, train_step};
use rand::{RngExt, SeedableRng};

fn synthetic(n: usize, f: usize, b: usize) -> Prepared {
    let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let mut y = vec![0.0f32; n * 4 * b];
    for i in 0..n * 4 {
        y[i * b + r.random_range(0..b)] = 1.0;
    }
    Prepared {
        x: (0..n * f).map(|_| r.random_range(-1.0f32..1.0)).collect(),
        n_features: f,
        y,
        mask: vec![1.0; n * 4],
        prior: vec![1.0 / b as f32; n * 4 * b],
        n_bins: b,
        train: (0..n).collect(),
        val: Vec::new(),
        test: Vec::new(),
        norm: (vec![0.0; f], vec![1.0; f]),
    }
}

fn step(c: &mut Criterion) {
    let (n, f, b, batch) = (4096, 800, 12, 512);
    let data = synthetic(n, f, b);
    let net_cfg = NetConfig {
        n_features: f,
        encoder_hidden: vec![256, 256],
        latent_dim: 16,
        decoder_hidden: 64,
        n_bins: b,
        flow_layers: 8,
        scaler_hidden: 32,
        log_budget_offset: 0.0,
    };
    let cfg = TrainConfig {
        lr: 1e-4,
        kappa: 0.1,
        w_ent: 1e-4,
        batch_size: batch,
        max_epochs: 1,
        patience: 1,
        warmup_epochs: 0,
        warmup_fixed: false,
        finetune_epochs: 0,
        flow_patience: 1,
        flow_min_delta: 0.01,
        init_at_prior: false,
        stop_evidence_gradient: false,
        upi_on_network: false,
        stop_on_loss: None,
        scale_bias_init: None,
        heads_first: None,
        evidence_above_prior: false,
        freeze_encoder: false,
    };
    let mut g = c.benchmark_group("train_step_batch512");
    g.throughput(Throughput::Elements(batch as u64));
    g.sample_size(30);
    for (name, method) in [
        ("vanilla_no_flow", Method::Vanilla),
        ("evora_radial_flow8", Method::Evora),
    ] {
        let mut rng = pietra::rng::stream(1, pietra::rng::Stage::Train, 0);
        let mut net = Some(EvidentialNet::new(
            &net_cfg,
            &mut rng,
            &pietra::model::device(true),
        ));
        let mut optim = pietra::train::adam().init();
        let mut k = 0usize;
        g.bench_function(name, |bch| {
            bch.iter(|| {
                let idx: Vec<usize> = (0..batch).map(|i| (k * batch + i) % n).collect();
                k += 1;
                net = Some(train_step(
                    method,
                    &cfg,
                    net.take().expect("net"),
                    &mut optim,
                    &data,
                    &idx,
                ));
            })
        });
    }
    g.finish();
}

criterion_group!(benches, step);
criterion_main!(benches);
