//! The learning stage's tensor code against the scalar references: losses and their gradients,
//! the flow's log-determinant and normalisation, and the posterior's fallback to its prior.

use burn::tensor::Tensor;
use pietra::loss::{self, tensor as lt};
use pietra::model::{self, RadialFlow, posterior};
use rand::{RngExt, SeedableRng};

type R = rand_chacha::ChaCha8Rng;

fn random_pmf(r: &mut R, b: usize) -> Vec<f32> {
    let w: Vec<f32> = (0..b)
        .map(|_| r.random_range(0.01f32..1.0).powi(2))
        .collect();
    let s: f32 = w.iter().sum();
    w.iter().map(|x| x / s).collect()
}

fn random_beta(r: &mut R, b: usize) -> Vec<f32> {
    (0..b)
        .map(|_| 10f32.powf(r.random_range(-1.0f32..2.0)))
        .collect()
}

fn rel_close(a: f64, b: f64, rel: f64, abs: f64) -> bool {
    (a - b).abs() <= abs + rel * a.abs().max(b.abs())
}

#[test]
fn tensor_losses_equal_the_scalar_references() {
    let mut r = R::seed_from_u64(3);
    let dev = model::device(false);
    let (n, b) = (64, 12);
    let p: Vec<Vec<f32>> = (0..n).map(|_| random_pmf(&mut r, b)).collect();
    let y: Vec<Vec<f32>> = (0..n).map(|_| random_pmf(&mut r, b)).collect();
    let beta: Vec<Vec<f32>> = (0..n).map(|_| random_beta(&mut r, b)).collect();
    let t = |v: &Vec<Vec<f32>>| model::tensor2(v.concat(), n, b, &dev);
    let e = model::values(lt::emd2(t(&p), t(&y)));
    let u = model::values(lt::uemd2(t(&beta), t(&y)));
    let h = model::values(lt::dirichlet_entropy(t(&beta)));
    for i in 0..n {
        assert!(
            rel_close(e[i] as f64, loss::emd2(&p[i], &y[i]) as f64, 1e-5, 1e-7),
            "emd2 {i}"
        );
        assert!(
            rel_close(u[i] as f64, loss::uemd2(&beta[i], &y[i]) as f64, 1e-5, 1e-7),
            "uemd2 {i}"
        );
        assert!(
            rel_close(
                h[i] as f64,
                loss::dirichlet_entropy(&beta[i]) as f64,
                1e-5,
                2e-5
            ),
            "entropy {i}: {} vs {}",
            h[i],
            loss::dirichlet_entropy(&beta[i])
        );
    }
    // The special functions over six decades.
    let xs: Vec<f32> = (0..60)
        .map(|k| 0.05 * 10f32.powf(k as f32 / 10.0))
        .collect();
    let lg = model::values(lt::ln_gamma(model::tensor1(xs.clone(), &dev)));
    let dg = model::values(lt::digamma(model::tensor1(xs.clone(), &dev)));
    for (i, &x) in xs.iter().enumerate() {
        assert!(
            rel_close(lg[i] as f64, loss::ln_gamma(x as f64), 1e-5, 1e-5),
            "ln_gamma({x})"
        );
        assert!(
            rel_close(dg[i] as f64, loss::digamma(x as f64), 1e-5, 1e-5),
            "digamma({x})"
        );
    }
}

/// Autodiff gradient of `f(tensor)` summed over the batch, for one row `v`.
fn grad_of(v: &[f32], f: impl Fn(Tensor<2>) -> Tensor<1>) -> Vec<f32> {
    let dev = model::device(true);
    let x = model::tensor2(v.to_vec(), 1, v.len(), &dev).require_grad();
    let g = f(x.clone()).sum().backward();
    model::values(x.grad(&g).expect("gradient"))
}

/// Central finite differences of the f64 scalar reference.
fn fd(v: &[f32], f: impl Fn(&[f64]) -> f64) -> Vec<f64> {
    let v: Vec<f64> = v.iter().map(|&x| x as f64).collect();
    (0..v.len())
        .map(|j| {
            let h = 1e-6 * v[j].abs().max(1e-3);
            let mut a = v.clone();
            let mut b = v.clone();
            a[j] += h;
            b[j] -= h;
            (f(&a) - f(&b)) / (2.0 * h)
        })
        .collect()
}

#[test]
fn loss_gradients_match_finite_differences() {
    let mut r = R::seed_from_u64(5);
    let dev = model::device(true);
    for _ in 0..4 {
        let (p, y, ph) = (
            random_pmf(&mut r, 12),
            random_pmf(&mut r, 12),
            random_pmf(&mut r, 12),
        );
        let beta = random_beta(&mut r, 12);
        let (y64, ph64): (Vec<f64>, Vec<f64>) = (
            y.iter().map(|&v| v as f64).collect(),
            ph.iter().map(|&v| v as f64).collect(),
        );
        let yt = || model::tensor2(y.clone(), 1, 12, &dev);
        let pt = || model::tensor2(ph.clone(), 1, 12, &dev);
        let checks: Vec<(&str, Vec<f32>, Vec<f64>)> = vec![
            (
                "emd2",
                grad_of(&p, |x| lt::emd2(x, yt())),
                fd(&p, |v| loss::emd2_f64(v, &y64)),
            ),
            (
                "uemd2",
                grad_of(&beta, |x| lt::uemd2(x, yt())),
                fd(&beta, |v| loss::uemd2_f64(v, &y64)),
            ),
            (
                "upi",
                grad_of(&beta, |x| {
                    lt::uemd2(x.clone(), yt()) + lt::uemd2(x, pt()) * 0.5
                }),
                fd(&beta, |v| {
                    loss::uemd2_f64(v, &y64) + 0.5 * loss::uemd2_f64(v, &ph64)
                }),
            ),
            (
                "entropy",
                grad_of(&beta, lt::dirichlet_entropy),
                fd(&beta, loss::dirichlet_entropy_f64),
            ),
        ];
        for (name, g, f) in checks {
            for j in 0..12 {
                assert!(
                    rel_close(g[j] as f64, f[j], 1e-3, 1e-5),
                    "{name} d/dx_{j}: autodiff {} vs finite difference {}",
                    g[j],
                    f[j]
                );
            }
        }
    }
}

#[test]
fn flow_log_det_equals_log_of_numerical_jacobian() {
    let dev = model::device(false);
    let mut r = pietra::rng::stream(1, pietra::rng::Stage::Train, 0);
    let flow = RadialFlow::new(3, 8, &mut r, &dev);
    let mut rr = R::seed_from_u64(9);
    for _ in 0..5 {
        let z: Vec<f32> = (0..3).map(|_| rr.random_range(-1.5f32..1.5)).collect();
        let (_, ld) = flow.transform(model::tensor2(z.clone(), 1, 3, &dev));
        let ld = model::values(ld)[0] as f64;
        let h = 1e-2f32;
        let mut jac = [[0.0f64; 3]; 3];
        for j in 0..3 {
            let (mut a, mut b) = (z.clone(), z.clone());
            a[j] += h;
            b[j] -= h;
            let (za, _) = flow.transform(model::tensor2(a, 1, 3, &dev));
            let (zb, _) = flow.transform(model::tensor2(b, 1, 3, &dev));
            let (za, zb) = (model::values(za), model::values(zb));
            for i in 0..3 {
                jac[i][j] = (za[i] as f64 - zb[i] as f64) / (2.0 * h as f64);
            }
        }
        let det = jac[0][0] * (jac[1][1] * jac[2][2] - jac[1][2] * jac[2][1])
            - jac[0][1] * (jac[1][0] * jac[2][2] - jac[1][2] * jac[2][0])
            + jac[0][2] * (jac[1][0] * jac[2][1] - jac[1][1] * jac[2][0]);
        assert!(det > 0.0, "radial flows are orientation-preserving");
        assert!(
            (det.ln() - ld).abs() < 1e-2,
            "log det {ld} vs numerical {}",
            det.ln()
        );
    }
}

#[test]
fn flow_density_integrates_to_one_in_2d() {
    let dev = model::device(false);
    let mut r = pietra::rng::stream(2, pietra::rng::Stage::Train, 0);
    let flow = RadialFlow::new(2, 8, &mut r, &dev);
    let (lim, step) = (9.0f32, 0.05f32);
    let n = (2.0 * lim / step) as usize;
    let mut pts = Vec::with_capacity(n * n * 2);
    for i in 0..n {
        for j in 0..n {
            pts.push(-lim + (i as f32 + 0.5) * step);
            pts.push(-lim + (j as f32 + 0.5) * step);
        }
    }
    let lq = model::values(flow.log_prob(model::tensor2(pts, n * n, 2, &dev)));
    let mass: f64 = lq.iter().map(|&l| (l as f64).exp()).sum::<f64>() * (step as f64).powi(2);
    assert!(
        (mass - 1.0).abs() < 0.02,
        "the density integrates to {mass}"
    );
}

#[test]
fn posterior_falls_back_to_its_prior_without_evidence() {
    let dev = model::device(false);
    let (n, b) = (3, 12);
    let mut r = R::seed_from_u64(11);
    let probs: Vec<f32> = (0..n * 4).flat_map(|_| random_pmf(&mut r, b)).collect();
    let prior: Vec<f32> = (0..n * 4).flat_map(|_| random_pmf(&mut r, b)).collect();
    let t3 = |v: &Vec<f32>| model::tensor2(v.clone(), n * 4, b, &dev).reshape([n, 4, b]);
    let mean = |log_q: f32| {
        let beta = posterior(
            t3(&probs),
            model::tensor1(vec![log_q; n], &dev),
            None,
            t3(&prior),
            b as f64,
            model::log_budget(16),
        );
        let s = beta.clone().sum_dim(2);
        model::values(beta / s)
    };
    // No evidence (log q far below the clamp): the expected PMF is the prior.
    for (a, e) in mean(-1e4).iter().zip(&prior) {
        assert!((a - e).abs() < 1e-6);
    }
    // Huge evidence: it is the network's PMF.
    for (a, e) in mean(1e4).iter().zip(&probs) {
        assert!((a - e).abs() < 1e-6);
    }
}

/// The reference plateau rule of the flow phases on a trace `q` (epoch 0 = the start): the
/// number of epochs a phase runs before `patience` epochs in a row have not beaten the best so
/// far by `min_delta`, or `cap`.
fn plateau_stop(q: &[f64], patience: usize, min_delta: f64, cap: usize) -> usize {
    let (mut best, mut since) = (q[0], 0);
    for (e, &v) in q.iter().enumerate().skip(1) {
        if v >= best + min_delta {
            since = 0;
        } else {
            since += 1;
        }
        best = best.max(v);
        if since >= patience || e >= cap {
            return e;
        }
    }
    0
}

fn smoke_data() -> (pietra::Scenario, pietra::train::Prepared) {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let sc = pietra::Scenario::load(&root.join("scenarios/smoke.toml")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let s = pietra::dataset::generate(&sc, dir.path(), &pietra::dataset::Silent, None).unwrap();
    let d = s.dataset.expect("an unsharded run's dataset");
    let bins = pietra::bins::ParamBins::from_config(&sc.dataset);
    let prior = pietra::prior::fit_prior(&sc, &d).unwrap().prior;
    let phys = pietra::prior::PhysicsPrior::new(&prior, bins);
    (sc, pietra::train::Prepared::new(&d, &bins, &phys))
}

#[test]
fn training_on_smoke_beats_the_uniform_prior_and_is_reproducible() {
    use pietra::train::{Method, TrainConfig, errors, mean_error, train};
    let (_, data) = smoke_data();
    let net = pietra::model::NetConfig {
        n_features: data.n_features,
        encoder_hidden: vec![64, 64],
        latent_dim: 16,
        decoder_hidden: 32,
        n_bins: data.n_bins,
        flow_layers: 8,
        scaler_hidden: 16,
        log_budget_offset: 0.0,
    };
    let cfg = TrainConfig {
        lr: 1e-3,
        kappa: 0.1,
        w_ent: 1e-4,
        batch_size: 8,
        max_epochs: 40,
        patience: 40,
        warmup_epochs: 4,
        warmup_fixed: false,
        finetune_epochs: 4,
        flow_patience: 2,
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
    // The uniform prior's validation error: EMD2 of 1/B against the one-hot targets.
    let b = data.n_bins;
    let uniform: Vec<f32> = vec![1.0 / b as f32; b];
    let mut sums = [(0.0f64, 0usize); 4];
    for &i in &data.val {
        for (k, sum) in sums.iter_mut().enumerate() {
            if data.mask[i * 4 + k] > 0.0 {
                sum.0 += pietra::loss::emd2(&uniform, &data.y[(i * 4 + k) * b..(i * 4 + k + 1) * b])
                    as f64;
                sum.1 += 1;
            }
        }
    }
    let uniform_err = sums
        .iter()
        .filter(|s| s.1 > 0)
        .map(|s| s.0 / s.1 as f64)
        .sum::<f64>()
        / sums.iter().filter(|s| s.1 > 0).count() as f64;
    for method in [Method::Pietra, Method::Evora, Method::Vanilla] {
        let mut r1 = pietra::rng::stream(1, pietra::rng::Stage::Train, 0);
        let a = train(method, &cfg, &net, &data, &mut r1);
        let err = mean_error(&errors(&a, &data, &data.val));
        eprintln!(
            "{}: validation EMD2 {err:.4} (uniform prior {uniform_err:.4}), {} epochs",
            method.name(),
            a.epochs
        );
        assert!(
            err < 0.9 * uniform_err,
            "{}: {err} does not beat the uniform prior {uniform_err}",
            method.name()
        );
        // The same training again, traced: tracing must not change the weights.
        let mut r2 = pietra::rng::stream(1, pietra::rng::Stage::Train, 0);
        let mut rows = Vec::new();
        let mut keep = |t: pietra::train::EpochTrace| rows.push(t);
        let b2 = pietra::train::train_traced(method, &cfg, &net, &data, &mut r2, Some(&mut keep));
        let phases: Vec<&str> = rows.iter().map(|t| t.phase).collect();
        let count = |p: &str| phases.iter().filter(|&&q| q == p).count();
        assert_eq!(phases[0], "init");
        assert_eq!(count("joint"), a.epochs, "{}", method.name());
        // The flow phases report their start as epoch 0, then every epoch they ran.
        let (w, f) = if method.evidential() {
            (a.warmup_epochs + 1, a.finetune_epochs + 1)
        } else {
            (0, 0)
        };
        assert_eq!((count("warmup"), count("finetune")), (w, f));
        for t in &rows {
            assert!(t.val.is_finite() && t.val_heads.is_finite());
            let [med, min, max] = t.log_n_train;
            assert_eq!(method.evidential(), med.is_finite());
            assert!(!method.evidential() || (min <= med && med <= max));
            assert_eq!(
                t.flow_log_q.is_finite(),
                t.phase == "warmup" || t.phase == "finetune"
            );
        }
        let flow_rows = |p: &str| -> Vec<f64> {
            rows.iter()
                .filter(|t| t.phase == p)
                .map(|t| t.flow_log_q)
                .collect()
        };
        if method.evidential() {
            // The warm-up stopped exactly where the plateau rule (or the cap) says.
            let q = flow_rows("warmup");
            assert_eq!(
                plateau_stop(&q, cfg.flow_patience, cfg.flow_min_delta, cfg.warmup_epochs),
                a.warmup_epochs,
                "{}: warm-up log q {q:?}",
                method.name()
            );
            let q = flow_rows("finetune");
            assert_eq!(
                plateau_stop(
                    &q,
                    cfg.flow_patience,
                    cfg.flow_min_delta,
                    cfg.finetune_epochs
                ),
                a.finetune_epochs
            );
            // The fine-tuning kept the epoch of best validation log q (the first on ties):
            // the model's validation error is that epoch's.
            let best = (0..q.len()).fold(0, |b, i| if q[i] > q[b] { i } else { b });
            let kept = rows
                .iter()
                .filter(|t| t.phase == "finetune")
                .nth(best)
                .unwrap();
            assert_eq!(b2.best_val, kept.val, "{}", method.name());
        } else {
            let best_joint = rows
                .iter()
                .filter(|t| t.phase == "joint")
                .map(|t| t.val)
                .fold(f64::INFINITY, f64::min);
            assert!(b2.best_val <= best_joint, "the best weights are kept");
        }
        let bits = |v: Vec<f32>| v.into_iter().map(f32::to_bits).collect::<Vec<_>>();
        assert_eq!(
            bits(errors(&a, &data, &data.test)),
            bits(errors(&b2, &data, &data.test)),
            "same seed, different model"
        );
    }
}

#[test]
fn paper_selected_retrains_the_paper_sweeps_own_jobs_on_its_data() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let paper = pietra::Scenario::load(&root.join("paper.toml")).unwrap();
    let sel = pietra::Scenario::load(&root.join("paper_selected.toml")).unwrap();
    // Same data, same seed, same training settings apart from the grid: same models.
    assert_eq!(paper.data_fingerprint(), sel.data_fingerprint());
    assert_eq!(paper.scenario.seed, sel.scenario.seed);
    let (mut a, mut b) = (paper.learning.clone(), sel.learning.clone());
    (a.lr, a.kappa, a.w_ent, a.points) = (vec![], vec![], vec![], vec![]);
    (b.lr, b.kappa, b.w_ent, b.points) = (vec![], vec![], vec![], vec![]);
    assert_eq!(
        serde_json::to_string(&a).unwrap(),
        serde_json::to_string(&b).unwrap()
    );
    let full: Vec<String> = pietra::learn::jobs(&paper.learning)
        .iter()
        .map(|j| j.key())
        .collect();
    let some = pietra::learn::jobs(&sel.learning);
    assert_eq!(some.len(), 6 * 5, "one point per method, 5 seeds");
    for j in &some {
        assert!(
            full.contains(&j.key()),
            "{} is not in the paper sweep",
            j.key()
        );
    }
    let json = |v: &serde_json::Value| v.to_string();
    for (x, y) in [
        (
            serde_json::to_value(&paper.navigation),
            serde_json::to_value(&sel.navigation),
        ),
        (
            serde_json::to_value(&paper.prior),
            serde_json::to_value(&sel.prior),
        ),
    ] {
        assert_eq!(json(&x.unwrap()), json(&y.unwrap()));
    }
}

/// The quick suite trains every method at the point the paper sweep selected (validation chose
/// them on the paper protocol): quick.toml's points are paper_selected.toml's.
#[test]
fn quick_trains_at_the_paper_sweeps_selected_points() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let quick = pietra::Scenario::load(&root.join("quick.toml")).unwrap();
    let sel = pietra::Scenario::load(&root.join("paper_selected.toml")).unwrap();
    assert_eq!(quick.learning.points.len(), quick.learning.methods.len());
    // A point without a schedule trains quick's one schedule, "joint".
    assert_eq!(
        quick.learning.swept_schedules(),
        [pietra::method::Schedule::Joint]
    );
    let effective = |sc: &pietra::Scenario| {
        let mut points = sc.learning.points.clone();
        for p in &mut points {
            let evidential = pietra::method::Method::parse(&p.method)
                .unwrap()
                .evidential();
            if evidential && p.schedule.is_none() {
                p.schedule = Some("joint".into());
            }
        }
        serde_json::to_value(&points).unwrap()
    };
    assert_eq!(effective(&quick), effective(&sel));
}

#[test]
fn stopping_the_evidence_gradient_leaves_the_encoder_to_the_decoders() {
    // d/dx of (log q + log scales): the encoder's only path to them. With the gradient
    // stopped it is absent (or zero); without, it is not.
    let cfg = pietra::model::NetConfig {
        n_features: 6,
        encoder_hidden: vec![8],
        latent_dim: 4,
        decoder_hidden: 8,
        n_bins: 5,
        flow_layers: 2,
        scaler_hidden: 4,
        log_budget_offset: 0.0,
    };
    let dev = model::device(true);
    let net = pietra::model::EvidentialNet::new(
        &cfg,
        &mut pietra::rng::stream(3, pietra::rng::Stage::Train, 0),
        &dev,
    );
    let grad_norm = |detach: bool, heads: bool| -> f32 {
        let x = model::tensor2((0..12).map(|i| i as f32 * 0.1 - 0.5).collect(), 2, 6, &dev)
            .require_grad();
        let out = net.forward_with(x.clone(), true, true, detach);
        let l = if heads {
            out.probs.narrow(2, 0, 1).sum()
        } else {
            out.log_q.unwrap().sum() + out.log_scale.unwrap().sum()
        };
        let g = l.backward();
        x.grad(&g)
            .map_or(0.0, |g| model::values(g).iter().map(|v| v * v).sum::<f32>())
    };
    assert!(grad_norm(false, false) > 1e-8);
    assert_eq!(grad_norm(true, false), 0.0);
    // The decoders' path is untouched.
    assert!(grad_norm(true, true) > 1e-8);
    assert_eq!(grad_norm(true, true), grad_norm(false, true));
}

fn small_net(data: &pietra::train::Prepared) -> pietra::model::NetConfig {
    pietra::model::NetConfig {
        n_features: data.n_features,
        encoder_hidden: vec![32],
        latent_dim: 8,
        decoder_hidden: 16,
        n_bins: data.n_bins,
        flow_layers: 4,
        scaler_hidden: 8,
        log_budget_offset: 0.0,
    }
}

fn small_cfg() -> pietra::train::TrainConfig {
    pietra::train::TrainConfig {
        lr: 1e-3,
        kappa: 0.1,
        w_ent: 1e-4,
        batch_size: 16,
        max_epochs: 4,
        patience: 4,
        warmup_epochs: 3,
        warmup_fixed: false,
        finetune_epochs: 3,
        flow_patience: 2,
        flow_min_delta: 0.01,
        init_at_prior: true,
        stop_evidence_gradient: false,
        upi_on_network: false,
        stop_on_loss: None,
        scale_bias_init: None,
        heads_first: None,
        evidence_above_prior: false,
        freeze_encoder: false,
    }
}

#[test]
fn a_fixed_warm_up_runs_its_epochs_where_the_plateau_rule_would_stop() {
    // NatPN's warm-up (`natpn/model/estimator.py`: early_stopping=False, max_epochs =
    // warmup_epochs) ignores the plateau rule; the plateau variant stops at its first epoch
    // here, since no epoch can improve by 1e9 nats.
    use pietra::train::{Method, warm_up};
    let (_, data) = smoke_data();
    let net_cfg = small_net(&data);
    let mut cfg = small_cfg();
    cfg.warmup_epochs = 5;
    cfg.flow_patience = 1;
    cfg.flow_min_delta = 1e9;
    for (fixed, want) in [(true, 5), (false, 1)] {
        cfg.warmup_fixed = fixed;
        let mut r = pietra::rng::stream(5, pietra::rng::Stage::Train, 1);
        let net = pietra::model::EvidentialNet::new(&net_cfg, &mut r, &model::device(true));
        let (_, warm) = warm_up(Method::Pietra, &cfg, &net_cfg, net, &data, &mut r, None);
        assert_eq!(warm.epochs, want, "fixed {fixed}");
    }
}

#[test]
fn each_phase_starts_fresh_and_the_phases_compose_to_train() {
    // `train` is exactly warm-up -> start at prior -> joint -> fine-tune, each called on its
    // own: the phase functions make their own Adam, so `train` can share no optimiser state.
    use pietra::train::{
        Method, errors, fine_tune, joint, log_evidence, start_at_prior, train, warm_up,
    };
    let (_, data) = smoke_data();
    let (net_cfg, cfg) = (small_net(&data), small_cfg());
    let method = Method::Pietra;
    let mut r1 = pietra::rng::stream(5, pietra::rng::Stage::Train, 1);
    let whole = train(method, &cfg, &net_cfg, &data, &mut r1);

    let mut r2 = pietra::rng::stream(5, pietra::rng::Stage::Train, 1);
    let mut c = net_cfg.clone();
    let net = pietra::model::EvidentialNet::new(&c, &mut r2, &model::device(true));
    let (net, warm) = warm_up(method, &cfg, &c, net, &data, &mut r2, None);
    let mut ln = log_evidence(method, &net, &c, &data, &data.train);
    ln.sort_by(f32::total_cmp);
    let median = ln[ln.len() / 2] as f64;
    c.log_budget_offset = start_at_prior(median, data.n_bins);
    // The posterior now starts at the prior: median training evidence <= n_prior.
    let mut after = log_evidence(method, &net, &c, &data, &data.train);
    after.sort_by(f32::total_cmp);
    assert!(after[after.len() / 2] as f64 <= (data.n_bins as f64).ln() + 1e-4);
    let j = joint(method, &cfg, &c, net, &data, &mut r2, None);
    let (net, fine) = fine_tune(method, &cfg, &c, j.net, &data, &mut r2, None);

    assert_eq!(whole.warmup_epochs, warm.epochs);
    assert_eq!(whole.warmup_log_n_median, median);
    assert_eq!(whole.net_config, c);
    assert_eq!(
        (whole.epochs, whole.finetune_epochs),
        (j.epochs, fine.epochs)
    );
    let parts = pietra::train::Trained::from_net(method, net, c);
    let bits = |v: Vec<f32>| v.into_iter().map(f32::to_bits).collect::<Vec<_>>();
    assert_eq!(
        bits(errors(&whole, &data, &data.test)),
        bits(errors(&parts, &data, &data.test))
    );
}

#[test]
fn the_heads_first_schedule_composes_the_heads_phase_the_whitening_and_natpns_phases() {
    // `train` with the whitened heads-first schedule is exactly: the heads' phase (the best
    // epoch kept, the flow untouched), the latent whitened, the warm-up, the budget moved so
    // that the median training evidence is e n_prior, joint training and fine-tuning.
    use pietra::train::{
        LatentNorm, Method, errors, fine_tune, head_errors, heads, joint, log_evidence, mean_error,
        normalise_latent, start_above_prior, train, warm_up,
    };
    let (_, data) = smoke_data();
    let net_cfg = small_net(&data);
    let mut cfg = small_cfg();
    cfg.init_at_prior = false;
    cfg.heads_first = Some(LatentNorm::Whiten);
    cfg.evidence_above_prior = true;
    let method = Method::Pietra;
    let mut r1 = pietra::rng::stream(5, pietra::rng::Stage::Train, 2);
    let whole = train(method, &cfg, &net_cfg, &data, &mut r1);

    let mut r2 = pietra::rng::stream(5, pietra::rng::Stage::Train, 2);
    let mut c = net_cfg.clone();
    let start = pietra::model::EvidentialNet::new(&c, &mut r2, &model::device(true));
    let start_heads = mean_error(&head_errors(method, &start, &c, &data, &data.val));
    let d = c.latent_dim;
    let probe = || {
        let z: Vec<f32> = (0..5 * d).map(|i| (i as f32 * 0.37).sin()).collect();
        pietra::model::tensor2(z, 5, d, &model::device(false))
    };
    let density = |n: &pietra::model::EvidentialNet| model::values(n.flow.log_prob(probe()));
    let flow_before = density(&start);
    let h = heads(method, &cfg, &c, start, &data, &mut r2, |_, _| {});
    let kept = mean_error(&head_errors(method, &h.net, &c, &data, &data.val));
    assert_eq!(h.best_val, kept, "the kept epoch's error is reported");
    assert!(h.best_val <= start_heads && h.epochs >= 1);
    assert_eq!(
        density(&h.net),
        flow_before,
        "the flow moved in the heads' phase"
    );
    let net = normalise_latent(h.net, &c, &data, LatentNorm::Whiten);
    let (net, _) = warm_up(method, &cfg, &c, net, &data, &mut r2, None);
    let mut ln = log_evidence(method, &net, &c, &data, &data.train);
    ln.sort_by(f32::total_cmp);
    c.log_budget_offset = start_above_prior(ln[ln.len() / 2] as f64, data.n_bins);
    let mut after = log_evidence(method, &net, &c, &data, &data.train);
    after.sort_by(f32::total_cmp);
    let want = 1.0 + (data.n_bins as f64).ln();
    assert!(
        (after[after.len() / 2] as f64 - want).abs() < 1e-3,
        "median log n {}",
        after[after.len() / 2]
    );
    let j = joint(method, &cfg, &c, net, &data, &mut r2, None);
    let (net, _) = fine_tune(method, &cfg, &c, j.net, &data, &mut r2, None);
    assert_eq!(whole.net_config, c);
    let parts = pietra::train::Trained::from_net(method, net, c);
    let bits = |v: Vec<f32>| v.into_iter().map(f32::to_bits).collect::<Vec<_>>();
    assert_eq!(
        bits(errors(&whole, &data, &data.test)),
        bits(errors(&parts, &data, &data.test))
    );
}

#[test]
fn fine_tuning_keeps_a_better_earlier_epoch() {
    // At a learning rate of 10 the fine-tuning's validation log-density jumps around, and on
    // this seed its last epoch is worse than an earlier one: the flow of that better epoch
    // must come back, not the last.
    use pietra::train::{Method, fine_tune, joint, log_evidence, warm_up};
    let (_, data) = smoke_data();
    let (net_cfg, mut cfg) = (small_net(&data), small_cfg());
    cfg.init_at_prior = false;
    let method = Method::Evora;
    let mut r = pietra::rng::stream(6, pietra::rng::Stage::Train, 2);
    let net = pietra::model::EvidentialNet::new(&net_cfg, &mut r, &model::device(true));
    let (net, _) = warm_up(method, &cfg, &net_cfg, net, &data, &mut r, None);
    let j = joint(method, &cfg, &net_cfg, net, &data, &mut r, None);
    let mut wild = cfg.clone();
    wild.lr = 10.0;
    let mut rows = Vec::new();
    let mut keep = |t: pietra::train::EpochTrace| rows.push(t.flow_log_q);
    let (tuned, phase) = fine_tune(
        method,
        &wild,
        &net_cfg,
        j.net,
        &data,
        &mut r,
        Some(&mut keep),
    );
    assert_eq!(rows.len(), phase.epochs + 1);
    let best = (0..rows.len()).fold(0, |b, i| if rows[i] > rows[b] { i } else { b });
    let last = rows[rows.len() - 1];
    assert!(
        rows[best] > last + 0.01,
        "the setup has a better earlier epoch: {rows:?}"
    );
    assert_eq!(phase.log_q, rows[best]);
    // The returned flow is that epoch's: EVORA's log evidence is log q + log N.
    let ln = log_evidence(method, &tuned, &net_cfg, &data, &data.val);
    let mean_log_q =
        ln.iter().map(|&v| v as f64).sum::<f64>() / ln.len() as f64 - net_cfg.log_budget();
    assert!(
        (mean_log_q - rows[best]).abs() < 1e-3,
        "{mean_log_q} vs {rows:?}"
    );
}

/// The whole evidential objective of PIETRA and PP in f64: per sample and parameter the
/// softmax of the head logits, the log evidence `log q + log N + log sigmoid(raw scale)` clamped
/// to [-30, 30], the posterior `beta = B p_phys + n p`, UEMD2 against the target, kappa UEMD2
/// against the physics prior (PIETRA), minus w_ent times the Dirichlet entropy; masked mean.
#[allow(clippy::too_many_arguments)]
fn objective_f64(
    logits: &[f64],
    raw: &[f64],
    lq: &[f64],
    y: &[f64],
    phys: &[f64],
    mask: &[f64],
    (kappa, w_ent, log_budget): (f64, f64, f64),
    log_n_override: Option<&[f64]>,
) -> f64 {
    let (n, b) = (lq.len(), 12);
    let (mut sum, mut count) = (0.0, 0.0);
    for i in 0..n {
        for k in 0..4 {
            if mask[i * 4 + k] == 0.0 {
                continue;
            }
            let o = (i * 4 + k) * b;
            let l = &logits[o..o + b];
            let mx = l.iter().cloned().fold(f64::MIN, f64::max);
            let z: f64 = l.iter().map(|v| (v - mx).exp()).sum();
            let ls = -(1.0 + (-raw[i * 4 + k]).exp()).ln();
            let log_n = log_n_override
                .map_or(lq[i] + log_budget + ls, |v| v[i * 4 + k])
                .clamp(-30.0, 30.0);
            let beta: Vec<f64> = (0..b)
                .map(|j| b as f64 * phys[o + j] + log_n.exp() * (l[j] - mx).exp() / z)
                .collect();
            sum += loss::uemd2_f64(&beta, &y[o..o + b])
                + kappa * loss::uemd2_f64(&beta, &phys[o..o + b])
                - w_ent * loss::dirichlet_entropy_f64(&beta);
            count += 1.0;
        }
    }
    sum / count
}

#[test]
fn the_whole_physics_prior_objective_matches_finite_differences_at_low_middle_and_high_evidence() {
    // PIETRA (kappa 0.1) and PP (kappa 0) at log n about -6, 2.5 (n near n_prior = 12) and 11,
    // with respect to the head logits, the scale MLP's output and log q; and beyond the clamp
    // (log n = 34) the straight-through gradient: the clamped function's slope at 30.
    use pietra::train::{Method, TrainConfig, objective};
    let dev = model::device(true);
    let mut r = R::seed_from_u64(23);
    let (n, b) = (3usize, 12usize);
    let budget = model::log_budget(16);
    for (method, kappa) in [(Method::Pietra, 0.1), (Method::AblationPp, 0.0)] {
        let cfg = TrainConfig {
            lr: 1e-3,
            kappa,
            w_ent: 1e-4,
            batch_size: n,
            max_epochs: 1,
            patience: 1,
            warmup_epochs: 0,
            warmup_fixed: false,
            finetune_epochs: 0,
            flow_patience: 1,
            flow_min_delta: 0.0,
            init_at_prior: false,
            stop_evidence_gradient: false,
            upi_on_network: false,
            stop_on_loss: None,
            scale_bias_init: None,
            heads_first: None,
            evidence_above_prior: false,
            freeze_encoder: false,
        };
        for target_log_n in [-6.0f64, 2.5, 11.0, 34.0] {
            let logits: Vec<f32> = (0..n * 4 * b)
                .map(|_| r.random_range(-2.0f32..2.0))
                .collect();
            let raw: Vec<f32> = (0..n * 4).map(|_| r.random_range(-1.5f32..1.5)).collect();
            // log q chosen so that log n is near the target (the scale adds log sigmoid(raw)).
            let lq: Vec<f32> = (0..n)
                .map(|_| (target_log_n - budget + 0.7 + r.random_range(-0.3..0.3)) as f32)
                .collect();
            let y: Vec<f32> = (0..n * 4)
                .flat_map(|_| {
                    let mut v = vec![0.0f32; b];
                    v[r.random_range(0..b)] = 1.0;
                    v
                })
                .collect();
            let phys: Vec<f32> = (0..n * 4).flat_map(|_| random_pmf(&mut r, b)).collect();
            let mask: Vec<f32> = (0..n * 4).map(|j| if j == 5 { 0.0 } else { 1.0 }).collect();
            // Autodiff through the training objective.
            let tl = model::tensor2(logits.clone(), n * 4, b, &dev).require_grad();
            let tr = model::tensor2(raw.clone(), n, 4, &dev).require_grad();
            let tq = model::tensor1(lq.clone(), &dev).require_grad();
            let out = pietra::model::NetOutput {
                probs: burn::tensor::activation::softmax(tl.clone().reshape([n, 4, b]), 2),
                log_q: Some(tq.clone()),
                log_scale: Some(burn::tensor::activation::log_sigmoid(tr.clone())),
            };
            let yt = model::tensor2(y.clone(), n * 4, b, &dev).reshape([n, 4, b]);
            let pt = model::tensor2(phys.clone(), n * 4, b, &dev).reshape([n, 4, b]);
            let mt = model::tensor2(mask.clone(), n, 4, &dev);
            let g = objective(method, &cfg, out, (&yt, &pt, &mt), budget).backward();
            let (gl, gr, gq) = (
                model::values(tl.grad(&g).unwrap()),
                model::values(tr.grad(&g).unwrap()),
                model::values(tq.grad(&g).unwrap()),
            );
            let f64s = |v: &[f32]| v.iter().map(|&x| x as f64).collect::<Vec<f64>>();
            let (l64, r64, q64) = (f64s(&logits), f64s(&raw), f64s(&lq));
            let (y64, p64, m64) = (f64s(&y), f64s(&phys), f64s(&mask));
            let hp = (kappa, 1e-4, budget);
            let f = |l: &[f64], rw: &[f64], q: &[f64], o: Option<&[f64]>| {
                objective_f64(l, rw, q, &y64, &p64, &m64, hp, o)
            };
            let what = format!("{} at log n {target_log_n}", method.name());
            // f32 against f64, at the protocol's entropy weight 1e-4.
            let tolerance = |_: &str| 5e-3;
            if target_log_n < 30.0 {
                let checks = [
                    ("logits", gl, fd(&logits, |v| f(v, &r64, &q64, None))),
                    ("scale", gr, fd(&raw, |v| f(&l64, v, &q64, None))),
                    ("log q", gq, fd(&lq, |v| f(&l64, &r64, v, None))),
                ];
                for (name, auto, num) in checks {
                    let worst = auto
                        .iter()
                        .zip(&num)
                        .map(|(a, n)| (*a as f64 - n).abs() / (1e-6 + n.abs()))
                        .fold(0.0, f64::max);
                    eprintln!("{what}: {name}: largest relative difference {worst:.2e}");
                    for (j, (a, n)) in auto.iter().zip(&num).enumerate() {
                        assert!(
                            rel_close(*a as f64, *n, tolerance(name), 1e-6),
                            "{what}: d/d{name}_{j}: autodiff {a} vs finite difference {n}"
                        );
                    }
                }
            } else {
                // Every log n is past the clamp: the forward pass uses n = e^30, and the
                // straight-through gradient with respect to log q is the clamped objective's
                // slope at 30, summed over the sample's parameters (one-sided: above 30 the
                // clamped function is flat).
                let at = |i: usize, d: f64| {
                    let v: Vec<f64> = (0..n * 4)
                        .map(|j| if j / 4 == i { 30.0 + d } else { 30.0 })
                        .collect();
                    f(&l64, &r64, &q64, Some(&v))
                };
                let h = 1e-5;
                for (i, &g) in gq.iter().enumerate() {
                    let slope = (at(i, 0.0) - at(i, -h)) / h;
                    eprintln!("{what}: d/dlog q_{i}: autodiff {} slope at 30 {slope}", g);
                    assert!(
                        slope.abs() > 1e-4,
                        "{what}: the entropy term has a slope at the clamp"
                    );
                    assert!(
                        rel_close(g as f64, slope, 1e-2, 1e-6),
                        "{what}: d/dlog q_{i} past the clamp: autodiff {} vs the slope at 30 {slope}",
                        g
                    );
                }
            }
        }
    }
}

/// d/dx of [`loss::entropy_bin_part`] and of [`loss::entropy_total_part`] (B bins) in f64,
/// from the trigamma function; asymptotic above 6 so that no digit cancels.
fn entropy_part_slopes(x: f64, bins: f64) -> (f64, f64) {
    if x < 6.0 {
        let t = loss::trigamma(x);
        return (1.0 - (x - 1.0) * t, (x - bins) * t - 1.0);
    }
    // trigamma(x) = 1/x + rest, rest from the series `loss::trigamma` sums.
    let z = 1.0 / (x * x);
    let rest = z / 2.0 + z / x * (1.0 / 6.0 - z * (1.0 / 30.0 - z * (1.0 / 42.0 - z / 30.0)));
    (1.0 / x - (x - 1.0) * rest, -bins / x + (x - bins) * rest)
}

#[test]
fn the_entropy_gradient_is_exact_at_high_evidence() {
    // The entropy of the posterior beta = B p_prior + n p as a function of log n, through the
    // tensor code and autodiff (f32), against its exact derivative (f64) from n = 1 to past
    // the clamp's e^30: the textbook form's terms cancel in f32 and left this derivative as
    // rounding noise of order n * 1e-7 (autodiff 35 against 0.19 at e^30 before the fix).
    let dev = model::device(true);
    let mut r = R::seed_from_u64(31);
    let b = 12usize;
    for k in [0.0f64, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0] {
        let prior = random_pmf(&mut r, b);
        let p = random_pmf(&mut r, b);
        let ln = model::tensor1(vec![k as f32], &dev).require_grad();
        let pt = model::tensor2(p.clone(), 1, b, &dev);
        let prt = model::tensor2(prior.clone(), 1, b, &dev);
        let beta = prt * (b as f64) + pt * ln.clone().exp().unsqueeze_dim::<2>(1);
        let h = lt::dirichlet_entropy(beta);
        let g = h.backward();
        let auto = model::values(ln.grad(&g).unwrap())[0] as f64;
        let n = k.exp();
        let betas: Vec<f64> = (0..b)
            .map(|i| b as f64 * prior[i] as f64 + n * p[i] as f64)
            .collect();
        let b0: f64 = betas.iter().sum();
        let exact: f64 = betas
            .iter()
            .zip(&p)
            .map(|(&bi, &pi)| {
                let (fb, _) = entropy_part_slopes(bi, b as f64);
                let (_, gb) = entropy_part_slopes(b0, b as f64);
                n * pi as f64 * (fb + gb)
            })
            .sum();
        eprintln!("log n {k}: dH/dlog n autodiff {auto:.6}, exact {exact:.6}");
        assert!(
            rel_close(auto, exact, 2e-3, 1e-4),
            "log n {k}: dH/dlog n autodiff {auto} vs exact {exact}"
        );
    }
}

#[test]
fn adam_steps_do_not_shrink_with_the_gradients_scale() {
    // The physics-prior methods' heads get gradients scaled by n / (n + n_prior), down to
    // 1e-7..1e-5 per weight at low evidence. Adam is meant to step the same whatever the
    // gradient's scale (NatPN's PyTorch Adam: epsilon 1e-8); with burn's default epsilon 1e-5
    // a gradient 1e5 times smaller moved the weights half as far.
    use burn::optim::GradientsParams;
    let dev = model::device(true);
    let moved = |scale: f64| {
        let mut r = pietra::rng::stream(3, pietra::rng::Stage::Train, 0);
        let mut m = pietra::model::Mlp::new(&[4, 3], &mut r, &dev);
        let start = model::values(m.forward(model::tensor2(vec![1.0; 4], 1, 4, &dev)));
        let mut optim = pietra::train::adam().init();
        for _ in 0..20 {
            let out = m.forward(model::tensor2(vec![1.0, -0.5, 0.25, 2.0], 1, 4, &dev));
            let l = out.sum() * scale;
            let g = GradientsParams::from_grads(l.backward(), &m);
            m = optim.step(1e-2, m, g);
        }
        let end = model::values(m.forward(model::tensor2(vec![1.0; 4], 1, 4, &dev)));
        (end[0] - start[0]) as f64
    };
    let (full, tiny) = (moved(1.0), moved(1e-5));
    eprintln!("output moved {full:.6} with unit gradients, {tiny:.6} with gradients 1e-5 as large");
    assert!(full.abs() > 1e-3);
    assert!((tiny / full - 1.0).abs() < 0.01, "{tiny} vs {full}");
}

#[test]
fn the_study_variants_start_the_scales_near_one_and_stop_on_the_validation_loss() {
    use pietra::train::{Method, joint};
    let (_, data) = smoke_data();
    let net_cfg = small_net(&data);
    let dev = model::device(true);
    // Scales: drawn biases start them near 0.5; an output bias of 4 near sigmoid(4) = 0.98.
    let median_scale = |b: Option<f64>| {
        let mut r = pietra::rng::stream(5, pietra::rng::Stage::Train, 1);
        let mut net = pietra::model::EvidentialNet::new(&net_cfg, &mut r, &dev);
        if let Some(b) = b {
            net = net.with_scale_bias(b);
        }
        let x = model::tensor2(
            data.x[..data.n_features * 64].to_vec(),
            64,
            data.n_features,
            &dev,
        );
        let mut s = model::values(net.forward(x, true, true).log_scale.unwrap().exp());
        s.sort_by(f32::total_cmp);
        s[s.len() / 2]
    };
    let (drawn, near_one) = (median_scale(None), median_scale(Some(4.0)));
    assert!((0.3..0.7).contains(&drawn), "{drawn}");
    assert!(near_one > 0.9, "{near_one}");
    // Validation-loss stopping with a smallest improvement no epoch can reach keeps the start
    // and stops after `patience` epochs; with none it trains on.
    let mut cfg = small_cfg();
    cfg.patience = 2;
    cfg.max_epochs = 6;
    for (delta, want) in [(1e9, 2), (0.0, 6)] {
        cfg.stop_on_loss = Some(delta);
        let mut r = pietra::rng::stream(5, pietra::rng::Stage::Train, 1);
        let net = pietra::model::EvidentialNet::new(&net_cfg, &mut r, &dev);
        let j = joint(Method::Evora, &cfg, &net_cfg, net, &data, &mut r, None);
        assert_eq!(j.epochs, want, "min delta {delta}");
    }
}
