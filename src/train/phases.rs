//! NatPN's training phases (MATH.md, "Radial normalising flow"), each a function of its own
//! that starts a fresh Adam, as NatPN's code does:
//!
//! 0. with `heads_first` only ([`super::schedule`]): the encoder and the heads alone, then the
//!    latent normalised;
//! 1. [`warm_up`]: the flow alone fits the frozen encoder's training latents by maximum
//!    likelihood for `warmup_epochs` epochs (NatPN's fixed 3 by default), or until the mean
//!    training log-density stops improving (the plateau rule of `flow_patience` /
//!    `flow_min_delta`, with `warmup_epochs` as the cap; `[learning] warmup = "plateau"`);
//!    [`start_at_prior`] then optionally lowers the budget (a study variant), or
//!    [`start_above_prior`] moves it so the median training evidence is e n_prior;
//! 2. [`joint`]: everything trains on the method's loss, with early stopping on validation
//!    EMD2 and the best epoch kept;
//! 3. [`fine_tune`]: the flow alone again fits the training latents by maximum likelihood,
//!    keeping the epoch of best mean *validation* log-density (NatPN's early stopping on
//!    `val/log_prob`).
//!
//! The encoder is frozen in phases 1 and 3, so their latents are computed once per phase and
//! the flow trains on them directly.

use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams};
use rand::seq::SliceRandom;

use super::{Method, Prepared, TrainConfig, Trained, errors, loss, mean_error};
use crate::model::{self, EvidentialNet, NetConfig, RadialFlow};
use crate::rng::Rng;

/// Adam's epsilon: PyTorch's default, which NatPN's reference code uses
/// (`natpn/model/lightning_module.py`: `optim.Adam(self.model.parameters(),
/// lr=self.learning_rate)`); burn's own default is 1e-5. Adam's step is independent of the
/// gradient's scale only while the gradient's root mean square stays well above epsilon: the
/// physics-prior methods' heads, whose gradient the posterior scales by n / (n + n_prior),
/// fall to 1e-7..1e-5 per weight at low evidence (docs/learning.md), where burn's default
/// shrinks their steps up to tenfold.
pub const ADAM_EPSILON: f32 = 1e-8;

/// The optimiser of every phase: Adam (beta 0.9, 0.999) with [`ADAM_EPSILON`].
pub fn adam() -> AdamConfig {
    AdamConfig::new().with_epsilon(ADAM_EPSILON)
}

/// What one epoch of [`train_traced`] left behind (for studying the training dynamics).
#[derive(Debug, Clone)]
pub struct EpochTrace {
    /// "init" (before any training), "heads" (the heads-first schedule's first phase),
    /// "warmup", "joint" or "finetune".
    pub phase: &'static str,
    /// Epoch number within the phase, from 1; the flow phases also report their starting
    /// point as epoch 0.
    pub epoch: usize,
    /// Validation EMD2 of the method's expected PMF (the early-stopping criterion).
    pub val: f64,
    /// Validation EMD2 of the softmax heads alone (what the posterior would be with unlimited
    /// evidence).
    pub val_heads: f64,
    /// Median, minimum and maximum over the training samples of the log evidence averaged over
    /// the four parameters, before the clamp (NaN for plain networks).
    pub log_n_train: [f64; 3],
    /// Over the validation samples (all ID): the 10th percentile and the median of the log
    /// evidence as in `log_n_train`, and the share of samples whose evidence is below n_prior
    /// (NaN for plain networks): the low-evidence tail.
    pub log_n_val: [f64; 3],
    /// The quantity a flow phase monitors: mean log-density of the training latents
    /// ("warmup") or of the validation latents ("finetune"); NaN in the other phases.
    pub flow_log_q: f64,
    /// Validation EMD2 of the expected PMF per parameter psi1..psi4.
    pub val_psi: [f64; 4],
    /// Validation EMD2 of the heads alone per parameter.
    pub val_heads_psi: [f64; 4],
    /// Median over the training samples of the log evidence scale log s_k per parameter (NaN
    /// without scales).
    pub log_scale_median: [f64; 4],
    /// Per loss term ([`super::LOSS_TERMS`]): the gradient's L2 norm in each parameter group
    /// ([`crate::model::PARAM_GROUPS`]) and the term's value, on the first
    /// `DIAGNOSTIC_SAMPLES` training samples as one batch.
    pub grads: [([f64; 4], f64); 3],
}

/// An optional per-epoch observer.
type Trace<'a> = Option<&'a mut dyn FnMut(EpochTrace)>;

/// Lends the observer to one phase.
fn again<'b>(trace: &'b mut Trace<'_>) -> Trace<'b> {
    match trace {
        Some(f) => Some(&mut **f),
        None => None,
    }
}

/// Trains `method` on `data`; all randomness (initialisation, shuffling) comes from `rng`.
pub fn train(
    method: Method,
    cfg: &TrainConfig,
    net_cfg: &NetConfig,
    data: &Prepared,
    rng: &mut Rng,
) -> Trained {
    train_traced(method, cfg, net_cfg, data, rng, None)
}

/// [`train`], calling `trace` after every epoch of every phase (and once, as "init", before
/// the first) with the quantities that show whether the evidence or the heads win the race at
/// the start of joint training. Tracing does not change the trained weights.
pub fn train_traced(
    method: Method,
    cfg: &TrainConfig,
    net_cfg: &NetConfig,
    data: &Prepared,
    rng: &mut Rng,
    mut trace: Trace<'_>,
) -> Trained {
    let device = model::device(true);
    let mut net_cfg = net_cfg.clone();
    let mut net = EvidentialNet::new(&net_cfg, rng, &device);
    if let Some(b) = cfg.scale_bias_init.filter(|_| method.evidence_scales()) {
        net = net.with_scale_bias(b);
    }
    if trace.is_some() {
        let v = val_error(method, &net, &net_cfg, data);
        emit(
            &mut trace,
            &Fit {
                method,
                cfg,
                net_cfg: &net_cfg,
                data,
            },
            &net,
            ("init", 0),
            (v, f64::NAN),
        );
    }
    let (mut net, mut warm, mut warmup_log_n_median) = (net, FlowPhase::default(), f64::NAN);
    if method.evidential() {
        if let Some(norm) = cfg.heads_first {
            net = heads_phase(method, cfg, &net_cfg, net, data, rng, again(&mut trace));
            net = super::normalise_latent(net, &net_cfg, data, norm);
        }
        (net, warm) = warm_up(method, cfg, &net_cfg, net, data, rng, again(&mut trace));
        warmup_log_n_median = median(log_evidence(method, &net, &net_cfg, data, &data.train));
        if cfg.init_at_prior {
            net_cfg.log_budget_offset = start_at_prior(warmup_log_n_median, data.n_bins);
        } else if cfg.evidence_above_prior {
            net_cfg.log_budget_offset = start_above_prior(warmup_log_n_median, data.n_bins);
        }
    }
    let j = joint(method, cfg, &net_cfg, net, data, rng, again(&mut trace));
    let (mut net, mut best_val, mut fine) = (j.net, j.best_val, FlowPhase::default());
    if method.evidential() && cfg.finetune_epochs > 0 {
        (net, fine) = fine_tune(method, cfg, &net_cfg, net, data, rng, again(&mut trace));
        // The flow moved: the posterior's validation error is the kept epoch's.
        best_val = val_error(method, &net, &net_cfg, data);
    }
    let min_train_log_q = if method.evidential() {
        let z = latents(&net, data, &data.train);
        log_q_values(&net.flow, &z, net_cfg.latent_dim)
            .into_iter()
            .fold(f64::INFINITY, |a, v| a.min(v as f64))
    } else {
        f64::NAN
    };
    Trained {
        method,
        net,
        net_config: net_cfg,
        epochs: j.epochs,
        best_val,
        min_train_log_q,
        warmup_epochs: warm.epochs,
        warmup_log_n_median,
        finetune_epochs: fine.epochs,
    }
}

/// What a flow phase did.
#[derive(Debug, Clone, Copy, Default)]
pub struct FlowPhase {
    /// Epochs run.
    pub epochs: usize,
    /// The monitored mean log-density of the weights the phase returns.
    pub log_q: f64,
}

/// Phase 1: the flow alone fits the (frozen) encoder's training latents by maximum
/// likelihood, with a fresh Adam at the method's learning rate, for `warmup_epochs` epochs
/// (NatPN's rule, `warmup_fixed`), or until the mean training log-density has not improved by
/// `flow_min_delta` for `flow_patience` epochs, `warmup_epochs` at most. Returns the last
/// epoch's weights.
pub fn warm_up(
    method: Method,
    cfg: &TrainConfig,
    net_cfg: &NetConfig,
    net: EvidentialNet,
    data: &Prepared,
    rng: &mut Rng,
    trace: Trace<'_>,
) -> (EvidentialNet, FlowPhase) {
    let z = latents(&net, data, &data.train);
    fit_flow(
        &Fit {
            method,
            cfg,
            net_cfg,
            data,
        },
        net,
        (&z, &z),
        (cfg.warmup_epochs, false, !cfg.warmup_fixed),
        rng,
        trace,
        "warmup",
    )
}

/// The budget offset (added to `log N`) that puts the median training sample's evidence at
/// n_prior = `n_bins` when it starts above it: `min(0, ln(n_prior) - median)`.
pub fn start_at_prior(median_log_n: f64, n_bins: usize) -> f64 {
    offset_to(median_log_n, (n_bins as f64).ln()).min(0.0)
}

/// The budget offset that moves a median log evidence to `target` (0 when it is not finite).
fn offset_to(median_log_n: f64, target: f64) -> f64 {
    if median_log_n.is_finite() {
        target - median_log_n
    } else {
        0.0
    }
}

/// The budget offset (added to `log N`) that puts the median training sample's evidence at
/// e n_prior (log n = 1 + ln n_prior), raising or lowering it: NatPN's budget on a standard
/// normal latent gives `N q ~ 2^(D/2) e^(-|z|^2/2)`, far below n_prior, so a normalised
/// latent would start every posterior at its prior.
pub fn start_above_prior(median_log_n: f64, n_bins: usize) -> f64 {
    offset_to(median_log_n, 1.0 + (n_bins as f64).ln())
}

/// [`super::heads`] with the trace's "heads" rows (the epoch's network as it stands).
fn heads_phase(
    method: Method,
    cfg: &TrainConfig,
    net_cfg: &NetConfig,
    net: EvidentialNet,
    data: &Prepared,
    rng: &mut Rng,
    mut trace: Trace<'_>,
) -> EvidentialNet {
    let on_epoch = |epoch: usize, net: &EvidentialNet| {
        if trace.is_some() {
            let v = val_error(method, net, net_cfg, data);
            emit(
                &mut trace,
                &Fit {
                    method,
                    cfg,
                    net_cfg,
                    data,
                },
                net,
                ("heads", epoch),
                (v, f64::NAN),
            );
        }
    };
    super::heads(method, cfg, net_cfg, net, data, rng, on_epoch).net
}

/// What joint training returns.
pub struct Joint {
    /// The weights of the best validation epoch (or the start, if no epoch beat it).
    pub net: EvidentialNet,
    /// Their validation EMD2.
    pub best_val: f64,
    /// Epochs run.
    pub epochs: usize,
}

/// Phase 2: everything trains on the method's loss with a fresh Adam, at most `max_epochs`,
/// stopping after `patience` epochs without a better validation EMD2; the best epoch is kept.
pub fn joint(
    method: Method,
    cfg: &TrainConfig,
    net_cfg: &NetConfig,
    mut net: EvidentialNet,
    data: &Prepared,
    rng: &mut Rng,
    mut trace: Trace<'_>,
) -> Joint {
    let device = model::device(true);
    let mut optim = adam().init();
    let budget = net_cfg.log_budget();
    let mut order = data.train.clone();
    // Early stopping watches the validation EMD2 (the default) or, as NatPN does, the
    // validation loss with a smallest improvement; the epoch kept is the best of what it watches.
    let watch = |net: &EvidentialNet| match cfg.stop_on_loss {
        None => val_error(method, net, net_cfg, data),
        Some(_) => val_loss(method, cfg, net, budget, data),
    };
    let min_delta = cfg.stop_on_loss.unwrap_or(0.0);
    let mut best = (watch(&net), net.clone(), 0usize);
    let mut epochs = 0;
    for epoch in 1..=cfg.max_epochs {
        // A stop request ends the training early; the learning stage discards it.
        if crate::interrupt::requested() {
            break;
        }
        order.shuffle(rng);
        for chunk in order.chunks(cfg.batch_size) {
            let batch = data.gather(chunk, &device);
            let l = loss(method, cfg, &net, &batch, budget);
            let grads = GradientsParams::from_grads(l.backward(), &net);
            net = optim.step(cfg.lr, net, grads);
        }
        epochs = epoch;
        let w = watch(&net);
        if trace.is_some() {
            let v = val_error(method, &net, net_cfg, data);
            emit(
                &mut trace,
                &Fit {
                    method,
                    cfg,
                    net_cfg,
                    data,
                },
                &net,
                ("joint", epoch),
                (v, f64::NAN),
            );
        }
        if w < best.0 - min_delta {
            best = (w, net.clone(), epoch);
        } else if epoch - best.2 >= cfg.patience {
            break;
        }
    }
    let best_val = match cfg.stop_on_loss {
        None => best.0,
        Some(_) => val_error(method, &best.1, net_cfg, data),
    };
    Joint {
        net: best.1,
        best_val,
        epochs,
    }
}

/// Phase 3: the flow alone fits the training latents by maximum likelihood with a fresh Adam,
/// keeping the epoch (the start included) of best mean validation log-density; it stops after
/// `flow_patience` epochs without an improvement of `flow_min_delta`, or at `finetune_epochs`.
pub fn fine_tune(
    method: Method,
    cfg: &TrainConfig,
    net_cfg: &NetConfig,
    net: EvidentialNet,
    data: &Prepared,
    rng: &mut Rng,
    trace: Trace<'_>,
) -> (EvidentialNet, FlowPhase) {
    let z_train = latents(&net, data, &data.train);
    let z_val = latents(&net, data, &data.val);
    fit_flow(
        &Fit {
            method,
            cfg,
            net_cfg,
            data,
        },
        net,
        (&z_train, &z_val),
        (cfg.finetune_epochs, true, true),
        rng,
        trace,
        "finetune",
    )
}

/// What one training fits: the method, its settings, the network's shape and the data.
#[derive(Clone, Copy)]
struct Fit<'a> {
    method: Method,
    cfg: &'a TrainConfig,
    net_cfg: &'a NetConfig,
    data: &'a Prepared,
}

/// Maximum likelihood of the flow on the latents `z.0`, monitoring the mean log-density of
/// `z.1`; `limits` is (epoch cap, keep the best epoch instead of the last, stop on the plateau
/// rule).
fn fit_flow(
    fit: &Fit<'_>,
    mut net: EvidentialNet,
    z: (&[f32], &[f32]),
    limits: (usize, bool, bool),
    rng: &mut Rng,
    mut trace: Trace<'_>,
    phase: &'static str,
) -> (EvidentialNet, FlowPhase) {
    let Fit {
        method,
        cfg,
        net_cfg,
        data,
    } = *fit;
    let (z_fit, z_mon) = z;
    let (cap, keep_best, plateau) = limits;
    let d = net_cfg.latent_dim;
    let device = model::device(true);
    let mut optim = adam().init();
    let mut flow = net.flow.clone();
    let mut order: Vec<usize> = (0..z_fit.len() / d).collect();
    let monitor = |f: &RadialFlow| mean(&log_q_values(f, z_mon, d));
    let start = monitor(&flow);
    // The epoch's trace row, with the network carrying the flow `f`.
    let trace_epoch = |trace: &mut Trace<'_>, f: &RadialFlow, epoch: usize, log_q: f64| {
        if trace.is_some() {
            let mut n = net.clone();
            n.flow = f.clone();
            let v = val_error(method, &n, net_cfg, data);
            emit(trace, fit, &n, (phase, epoch), (v, log_q));
        }
    };
    trace_epoch(&mut trace, &flow, 0, start);
    // `best` is the plateau rule's reference; `kept` the weights returned.
    let mut best = start;
    let mut since = 0usize;
    let mut kept = (flow.clone(), start);
    let mut epochs = 0;
    while epochs < cap && (!plateau || since < cfg.flow_patience) && !crate::interrupt::requested()
    {
        order.shuffle(rng);
        for chunk in order.chunks(cfg.batch_size) {
            let zb: Vec<f32> = chunk
                .iter()
                .flat_map(|&i| z_fit[i * d..(i + 1) * d].iter().copied())
                .collect();
            let l = flow
                .log_prob(model::tensor2(zb, chunk.len(), d, &device))
                .mean()
                .neg();
            let grads = GradientsParams::from_grads(l.backward(), &flow);
            flow = optim.step(cfg.lr, flow, grads);
        }
        epochs += 1;
        let v = monitor(&flow);
        trace_epoch(&mut trace, &flow, epochs, v);
        if v >= best + cfg.flow_min_delta {
            since = 0;
        } else {
            since += 1;
        }
        best = best.max(v);
        if !keep_best || v > kept.1 {
            kept = (flow.clone(), v);
        }
    }
    net.flow = kept.0;
    (
        net,
        FlowPhase {
            epochs,
            log_q: kept.1,
        },
    )
}

/// The encoder's latents of samples `idx`, `[idx.len() * D]` row-major (no gradients).
pub(super) fn latents(net: &EvidentialNet, data: &Prepared, idx: &[usize]) -> Vec<f32> {
    let device = model::device(false);
    let valid = net.clone().valid();
    let mut z = Vec::new();
    for chunk in idx.chunks(super::EVAL_CHUNK) {
        z.extend(model::values(valid.latent(data.gather(chunk, &device).x)));
    }
    z
}

/// `log q` of each latent row of `z` (`[n * d]`).
fn log_q_values(flow: &RadialFlow, z: &[f32], d: usize) -> Vec<f32> {
    let device = model::device(false);
    let flow = flow.clone().valid();
    let mut out = Vec::with_capacity(z.len() / d);
    for chunk in z.chunks(super::EVAL_CHUNK * d) {
        let t = model::tensor2(chunk.to_vec(), chunk.len() / d, d, &device);
        out.extend(model::values(flow.log_prob(t)));
    }
    out
}

fn mean(v: &[f32]) -> f64 {
    v.iter().map(|&x| x as f64).sum::<f64>() / v.len().max(1) as f64
}

fn median(mut v: Vec<f32>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f32::total_cmp);
    v[v.len() / 2] as f64
}

/// The method's training loss on the validation samples (evaluated in chunks; each chunk's
/// masked mean weighted by its present targets).
fn val_loss(
    method: Method,
    cfg: &TrainConfig,
    net: &EvidentialNet,
    log_budget: f64,
    data: &Prepared,
) -> f64 {
    let device = model::device(false);
    let valid = net.clone().valid();
    let (mut sum, mut weight) = (0.0f64, 0.0f64);
    for chunk in data.val.chunks(super::EVAL_CHUNK) {
        let batch = data.gather(chunk, &device);
        let w: f64 = chunk
            .iter()
            .map(|&i| {
                data.mask[i * 4..i * 4 + 4]
                    .iter()
                    .map(|&m| m as f64)
                    .sum::<f64>()
            })
            .sum();
        sum += model::values(loss(method, cfg, &valid, &batch, log_budget))[0] as f64 * w;
        weight += w;
    }
    sum / weight.max(1.0)
}

fn val_error(method: Method, net: &EvidentialNet, net_cfg: &NetConfig, data: &Prepared) -> f64 {
    let t = Trained::from_net(method, net.clone(), net_cfg.clone());
    mean_error(&errors(&t, data, &data.val))
}

/// The log evidence of samples `idx`, averaged over the four parameters and unclamped:
/// `log q(z) + log N (+ offset) + mean_k log s_k` (empty for plain networks).
pub fn log_evidence(
    method: Method,
    net: &EvidentialNet,
    net_cfg: &NetConfig,
    data: &Prepared,
    idx: &[usize],
) -> Vec<f32> {
    evidence_and_heads(method, net, net_cfg, data, idx).0
}

/// The per-sample EMD2 `[idx.len() * 4]` of the softmax heads alone (NaN where masked): what
/// the posterior would be with unlimited evidence.
pub fn head_errors(
    method: Method,
    net: &EvidentialNet,
    net_cfg: &NetConfig,
    data: &Prepared,
    idx: &[usize],
) -> Vec<f32> {
    evidence_and_heads(method, net, net_cfg, data, idx).1
}

/// [`log_evidence`] and the per-sample EMD2 of the heads' softmax PMFs (NaN where masked).
fn evidence_and_heads(
    method: Method,
    net: &EvidentialNet,
    net_cfg: &NetConfig,
    data: &Prepared,
    idx: &[usize],
) -> (Vec<f32>, Vec<f32>) {
    let device = model::device(false);
    let net = net.clone().valid();
    let budget = net_cfg.log_budget() as f32;
    let (mut log_n, mut head_err) = (Vec::new(), Vec::new());
    for chunk in idx.chunks(super::EVAL_CHUNK) {
        let batch = data.gather(chunk, &device);
        let out = net.forward(batch.x, method.evidential(), method.evidence_scales());
        let e = model::values(crate::loss::tensor::emd2(
            super::flat(out.probs),
            super::flat(batch.y),
        ));
        let m = model::values(batch.mask);
        head_err.extend(
            e.iter()
                .zip(&m)
                .map(|(&e, &m)| if m > 0.0 { e } else { f32::NAN }),
        );
        if let Some(lq) = out.log_q {
            let lq = model::values(lq);
            let ls = out.log_scale.map(model::values);
            for (i, q) in lq.iter().enumerate() {
                let s = ls
                    .as_ref()
                    .map_or(0.0, |ls| ls[i * 4..i * 4 + 4].iter().sum::<f32>() / 4.0);
                log_n.push(q + s + budget);
            }
        }
    }
    (log_n, head_err)
}

/// Training samples the gradient diagnostics of a trace use: the first of the training split,
/// at most this many (one batch).
pub const DIAGNOSTIC_SAMPLES: usize = 1024;

/// The median over `rows` (each `[n * 4]` row-major) of column `k`, finite values only.
fn column_median(rows: &[f32], k: usize) -> f64 {
    median(
        rows.iter()
            .skip(k)
            .step_by(4)
            .copied()
            .filter(|v| v.is_finite())
            .collect(),
    )
}

/// The per-parameter mean of `[n * 4]` errors (NaN where no target).
pub fn per_param(errs: &[f32]) -> [f64; 4] {
    std::array::from_fn(|k| {
        let v: Vec<f64> = errs
            .iter()
            .skip(k)
            .step_by(4)
            .filter(|e| e.is_finite())
            .map(|&e| e as f64)
            .collect();
        if v.is_empty() {
            f64::NAN
        } else {
            v.iter().sum::<f64>() / v.len() as f64
        }
    })
}

/// Reports one epoch of `phase` to `trace`, with the validation error `val` and the flow's
/// monitored log-density `flow_log_q` (nothing is computed when there is no observer).
fn emit(
    trace: &mut Trace<'_>,
    fit: &Fit<'_>,
    net: &EvidentialNet,
    (phase, epoch): (&'static str, usize),
    (val, flow_log_q): (f64, f64),
) {
    let Fit {
        method,
        cfg,
        net_cfg,
        data,
    } = *fit;
    let Some(f) = trace.as_mut() else {
        return;
    };
    let (mut log_n, _) = evidence_and_heads(method, net, net_cfg, data, &data.train);
    let (mut val_log_n, heads) = evidence_and_heads(method, net, net_cfg, data, &data.val);
    val_log_n.sort_by(f32::total_cmp);
    let log_n_val = if val_log_n.is_empty() {
        [f64::NAN; 3]
    } else {
        let below = val_log_n.partition_point(|&v| (v as f64) < (data.n_bins as f64).ln());
        [
            val_log_n[val_log_n.len() / 10] as f64,
            val_log_n[val_log_n.len() / 2] as f64,
            below as f64 / val_log_n.len() as f64,
        ]
    };
    log_n.sort_by(f32::total_cmp);
    let log_n_train = if log_n.is_empty() {
        [f64::NAN; 3]
    } else {
        [
            log_n[log_n.len() / 2] as f64,
            log_n[0] as f64,
            log_n[log_n.len() - 1] as f64,
        ]
    };
    let posterior = errors(
        &Trained::from_net(method, net.clone(), net_cfg.clone()),
        data,
        &data.val,
    );
    let diag = &data.train[..data.train.len().min(DIAGNOSTIC_SAMPLES)];
    let scales = log_scales(method, net, data, &data.train);
    f(EpochTrace {
        phase,
        epoch,
        val,
        val_heads: mean_error(&heads),
        log_n_train,
        log_n_val,
        flow_log_q,
        val_psi: per_param(&posterior),
        val_heads_psi: per_param(&heads),
        log_scale_median: std::array::from_fn(|k| column_median(&scales, k)),
        grads: super::gradient_norms(method, cfg, net, net_cfg, data, diag),
    });
}

/// The log evidence scales `[idx.len() * 4]` of samples `idx` (empty without scales).
fn log_scales(method: Method, net: &EvidentialNet, data: &Prepared, idx: &[usize]) -> Vec<f32> {
    if !method.evidence_scales() {
        return Vec::new();
    }
    let device = model::device(false);
    let net = net.clone().valid();
    let mut out = Vec::new();
    for chunk in idx.chunks(super::EVAL_CHUNK) {
        let o = net.forward(data.gather(chunk, &device).x, true, true);
        out.extend(o.log_scale.map(model::values).unwrap_or_default());
    }
    out
}
