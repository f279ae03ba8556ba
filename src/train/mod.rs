//! Training of the methods of the learning benchmark: data preparation (normalisation on the
//! training split only, one-hot targets, masks, physics priors), the per-method losses, Adam,
//! early stopping on validation EMD2, and NatPN's phases for the evidential methods.

use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::{Device, Tensor};
use rand::seq::SliceRandom;

use crate::dataset::Dataset;
use crate::loss::tensor as lt;
use crate::model::{self, EvidentialNet, NetConfig, NetOutput, log_budget, posterior};
use crate::prior::{ParamBins, PhysicsPrior};
use crate::rng::Rng;

/// The trained methods (paper Learning Benchmark and Ablation Study).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
pub enum Method {
    /// Physics prior in the posterior, UPI loss, evidence scales.
    Pietra,
    /// Uniform prior, UEMD2 loss (the predecessor).
    Evora,
    /// Plain softmax network, EMD2 + kappa EMD2 to physics.
    Pi,
    /// Plain softmax network, EMD2.
    Vanilla,
    /// Ablation: EVORA with the UPI loss.
    AblationUpi,
    /// Ablation: EVORA with the physics prior (and evidence scales).
    AblationPp,
}

/// The prior in a method's posterior.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PriorKind {
    /// No posterior: a plain softmax network.
    None,
    /// Uniform, one pseudo-count per bin.
    Uniform,
    /// The physics prior.
    Physics,
}

impl Method {
    /// The table name.
    pub fn name(self) -> &'static str {
        match self {
            Method::Pietra => "PIETRA",
            Method::Evora => "EVORA",
            Method::Pi => "PI",
            Method::Vanilla => "Vanilla",
            Method::AblationUpi => "UPI",
            Method::AblationPp => "PP",
        }
    }
    /// Which prior the posterior uses.
    pub fn prior(self) -> PriorKind {
        match self {
            Method::Pietra | Method::AblationPp => PriorKind::Physics,
            Method::Evora | Method::AblationUpi => PriorKind::Uniform,
            Method::Pi | Method::Vanilla => PriorKind::None,
        }
    }
    /// Whether the loss has a physics term (kappa).
    pub fn physics_loss(self) -> bool {
        matches!(self, Method::Pietra | Method::Pi | Method::AblationUpi)
    }
    /// Whether the evidence is scaled per parameter. The scales exist to weigh the learned
    /// evidence against an informative prior (paper sec. impl_details), so the methods with the
    /// physics prior have them; EVORA and its UPI ablation do not (s_k = 1).
    pub fn evidence_scales(self) -> bool {
        self.prior() == PriorKind::Physics
    }
    /// Whether the method is evidential.
    pub fn evidential(self) -> bool {
        self.prior() != PriorKind::None
    }
}

/// Hyperparameters of one training.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrainConfig {
    /// Adam learning rate.
    pub lr: f64,
    /// Weight of the physics loss term.
    pub kappa: f64,
    /// Weight of the Dirichlet entropy regulariser.
    pub w_ent: f64,
    /// Minibatch size.
    pub batch_size: usize,
    /// Joint-training epochs at most.
    pub max_epochs: usize,
    /// Stop after this many epochs without a better validation error.
    pub patience: usize,
    /// NatPN's flow-only warm-up epochs.
    pub warmup_epochs: usize,
    /// NatPN's flow-only fine-tuning epochs.
    pub finetune_epochs: usize,
}

/// Tensors-to-be of the whole dataset, prepared once and shared by every training.
pub struct Prepared {
    /// Normalised features, `[n, F]`.
    pub x: Vec<f32>,
    /// Features per sample.
    pub n_features: usize,
    /// One-hot targets `[n, 4, B]`.
    pub y: Vec<f32>,
    /// Target masks `[n, 4]` (1 present, 0 missing).
    pub mask: Vec<f32>,
    /// Physics-prior PMFs `[n, 4, B]`.
    pub prior: Vec<f32>,
    /// Bins per parameter.
    pub n_bins: usize,
    /// Training samples (training maps, ID).
    pub train: Vec<usize>,
    /// Validation samples (validation maps, ID).
    pub val: Vec<usize>,
    /// Test samples (test maps, all).
    pub test: Vec<usize>,
    /// Feature means and standard deviations of the training split.
    pub norm: (Vec<f32>, Vec<f32>),
}

impl Prepared {
    /// Prepares `d` with the scenario's bins and physics prior.
    pub fn new(d: &Dataset, bins: &ParamBins, phys: &PhysicsPrior) -> Prepared {
        use crate::config::Split;
        let s = &d.samples;
        let n = s.len();
        let f = d.index.layout.len();
        let b = bins.0[0].n;
        let train: Vec<usize> = (0..n)
            .filter(|&i| d.split[i] == Split::Train && d.is_id(i))
            .collect();
        let val: Vec<usize> = (0..n)
            .filter(|&i| d.split[i] == Split::Val && d.is_id(i))
            .collect();
        let test: Vec<usize> = (0..n).filter(|&i| d.split[i] == Split::Test).collect();
        // Normalisation statistics from the training split only.
        let mut mean = vec![0.0f64; f];
        let mut sq = vec![0.0f64; f];
        for &i in &train {
            for (j, &v) in s.features[i * f..(i + 1) * f].iter().enumerate() {
                mean[j] += v as f64;
                sq[j] += (v as f64) * (v as f64);
            }
        }
        let m = train.len().max(1) as f64;
        let mean: Vec<f32> = mean.iter().map(|v| (v / m) as f32).collect();
        let std: Vec<f32> = sq
            .iter()
            .zip(&mean)
            .map(|(q, &mu)| ((q / m - (mu as f64).powi(2)).max(0.0).sqrt() as f32).max(1e-6))
            .map(|sd| if sd <= 1e-6 { 1.0 } else { sd })
            .collect();
        let x: Vec<f32> = s
            .features
            .chunks(f)
            .flat_map(|row| {
                row.iter()
                    .zip(&mean)
                    .zip(&std)
                    .map(|((v, mu), sd)| (v - mu) / sd)
                    .collect::<Vec<_>>()
            })
            .collect();
        let mut y = vec![0.0f32; n * 4 * b];
        let mut mask = vec![0.0f32; n * 4];
        for i in 0..n {
            for k in 0..4 {
                if s.mask[i] & (1 << k) != 0 {
                    mask[i * 4 + k] = 1.0;
                    y[(i * 4 + k) * b + bins.0[k].index(s.targets[i * 4 + k] as f64)] = 1.0;
                }
            }
        }
        let mut prior = vec![0.0f32; n * 4 * b];
        phys.pmfs_batch(&s.prior, &mut prior);
        Prepared {
            x,
            n_features: f,
            y,
            mask,
            prior,
            n_bins: b,
            train,
            val,
            test,
            norm: (mean, std),
        }
    }

    fn gather(&self, idx: &[usize], device: &Device) -> Batch {
        let (f, b) = (self.n_features, self.n_bins);
        let mut x = Vec::with_capacity(idx.len() * f);
        let mut y = Vec::with_capacity(idx.len() * 4 * b);
        let mut m = Vec::with_capacity(idx.len() * 4);
        let mut p = Vec::with_capacity(idx.len() * 4 * b);
        for &i in idx {
            x.extend_from_slice(&self.x[i * f..(i + 1) * f]);
            y.extend_from_slice(&self.y[i * 4 * b..(i + 1) * 4 * b]);
            m.extend_from_slice(&self.mask[i * 4..(i + 1) * 4]);
            p.extend_from_slice(&self.prior[i * 4 * b..(i + 1) * 4 * b]);
        }
        let n = idx.len();
        Batch {
            x: model::tensor2(x, n, f, device),
            y: model::tensor2(y, n * 4, b, device).reshape([n, 4, b]),
            mask: model::tensor2(m, n, 4, device),
            prior: model::tensor2(p, n * 4, b, device).reshape([n, 4, b]),
        }
    }
}

struct Batch {
    x: Tensor<2>,
    y: Tensor<3>,
    mask: Tensor<2>,
    prior: Tensor<3>,
}

/// A trained model with everything needed to predict.
#[derive(Debug)]
pub struct Trained {
    /// The method.
    pub method: Method,
    /// The network.
    pub net: EvidentialNet,
    /// Its sizes.
    pub net_config: NetConfig,
    /// Joint-training epochs run.
    pub epochs: usize,
    /// Best validation EMD2 (mean over the four parameters).
    pub best_val: f64,
    /// Lowest latent log-density seen on the training samples (for Phys-if-OOD).
    pub min_train_log_q: f64,
}

fn flat(t: Tensor<3>) -> Tensor<2> {
    let [n, k, b] = t.dims();
    t.reshape([n * k, b])
}

/// What a method predicts for a batch, `[n, 4, B]`.
enum Head {
    /// Dirichlet concentrations (evidential methods).
    Dirichlet(Tensor<3>),
    /// Softmax PMFs (plain networks).
    Softmax(Tensor<3>),
}

/// The Dirichlet concentrations of an evidential method's output (eq. dirichlet_posterior with
/// the method's prior and n_prior = B, one pseudo-count per bin as in MATH.md), or the softmax
/// PMFs of a plain network.
fn method_posterior(method: Method, out: NetOutput, batch: &Batch, latent_dim: usize) -> Head {
    let kind = method.prior();
    if kind == PriorKind::None {
        return Head::Softmax(out.probs);
    }
    let b = out.probs.dims()[2] as f64;
    let prior = if kind == PriorKind::Physics {
        batch.prior.clone()
    } else {
        batch.prior.zeros_like().add_scalar(1.0 / b)
    };
    Head::Dirichlet(posterior(
        out.probs,
        out.log_q.expect("density requested"),
        out.log_scale,
        prior,
        b,
        log_budget(latent_dim),
    ))
}

/// The expected PMF of a head: the Dirichlet mean, or the softmax itself.
fn mean_of(head: Head) -> Tensor<3> {
    match head {
        Head::Dirichlet(beta) => {
            let s = beta.clone().sum_dim(2);
            beta / s
        }
        Head::Softmax(probs) => probs,
    }
}

/// The expected PMF `[n, 4, B]` of a method for a batch (posterior mean, or the softmax).
fn expected_pmf(
    method: Method,
    net: &EvidentialNet,
    batch: &Batch,
    latent_dim: usize,
) -> Tensor<3> {
    let out = net.forward(
        batch.x.clone(),
        method.evidential(),
        method.evidence_scales(),
    );
    mean_of(method_posterior(method, out, batch, latent_dim))
}

/// The training loss of `method` on a batch (masked mean over samples and parameters).
fn loss(
    method: Method,
    cfg: &TrainConfig,
    net: &EvidentialNet,
    batch: &Batch,
    latent_dim: usize,
) -> Tensor<1> {
    let out = net.forward(
        batch.x.clone(),
        method.evidential(),
        method.evidence_scales(),
    );
    let [n, k, _] = out.probs.dims();
    let y = flat(batch.y.clone());
    let per = match method_posterior(method, out, batch, latent_dim) {
        Head::Softmax(probs) => {
            let p = flat(probs);
            let mut l = lt::emd2(p.clone(), y);
            if method.physics_loss() {
                l = l + lt::emd2(p, flat(batch.prior.clone())) * cfg.kappa;
            }
            l
        }
        Head::Dirichlet(beta) => {
            let beta = flat(beta);
            let mut l = lt::uemd2(beta.clone(), y);
            if method.physics_loss() {
                l = l + lt::uemd2(beta.clone(), flat(batch.prior.clone())) * cfg.kappa;
            }
            l - lt::dirichlet_entropy(beta) * cfg.w_ent
        }
    };
    let m = batch.mask.clone().reshape([n * k]);
    (per * m.clone()).sum() / m.sum().clamp_min(1.0)
}

/// Per-sample EMD2 of the expected PMF for samples `idx`: `[idx.len() * 4]` values (NaN where
/// the target is masked).
pub fn errors(t: &Trained, data: &Prepared, idx: &[usize]) -> Vec<f32> {
    let device = model::device(false);
    let net = t.net.clone().valid();
    let mut out = Vec::with_capacity(idx.len() * 4);
    for chunk in idx.chunks(4096) {
        let batch = data.gather(chunk, &device);
        let p = expected_pmf(t.method, &net, &batch, t.net_config.latent_dim);
        let e = model::values(lt::emd2(flat(p), flat(batch.y.clone())));
        let m = model::values(batch.mask.clone());
        out.extend(
            e.iter()
                .zip(&m)
                .map(|(&e, &m)| if m > 0.0 { e } else { f32::NAN }),
        );
    }
    out
}

/// Mean over parameters of the per-parameter mean error (MATH.md's reported error).
pub fn mean_error(errs: &[f32]) -> f64 {
    let m = masked_error(errs, |_| true);
    if m.is_nan() { 0.0 } else { m }
}

/// Mean over the four parameters of the per-parameter mean error over the samples `keep`
/// selects (`errs` is `[n, 4]`, NaN where masked); NaN when nothing is selected.
pub fn masked_error(errs: &[f32], keep: impl Fn(usize) -> bool) -> f64 {
    let mut per = [(0.0f64, 0usize); 4];
    for (j, &e) in errs.iter().enumerate() {
        if e.is_finite() && keep(j / 4) {
            per[j % 4].0 += e as f64;
            per[j % 4].1 += 1;
        }
    }
    let m: Vec<f64> = per
        .iter()
        .filter(|p| p.1 > 0)
        .map(|p| p.0 / p.1 as f64)
        .collect();
    if m.is_empty() {
        f64::NAN
    } else {
        m.iter().sum::<f64>() / m.len() as f64
    }
}

/// What one epoch of [`train_traced`] left behind (for studying the training dynamics).
#[derive(Debug, Clone)]
pub struct EpochTrace {
    /// "init" (before any training), "warmup", "joint" or "finetune".
    pub phase: &'static str,
    /// Epoch number within the phase, from 1.
    pub epoch: usize,
    /// Validation EMD2 of the method's expected PMF (the early-stopping criterion).
    pub val: f64,
    /// Validation EMD2 of the softmax heads alone (what the posterior would be with unlimited
    /// evidence).
    pub val_heads: f64,
    /// Median, minimum and maximum over the training samples of the log evidence averaged over
    /// the four parameters, before the clamp (NaN for plain networks).
    pub log_n_train: [f64; 3],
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

/// The log evidence (mean over the four parameters, unclamped; empty for plain networks) and
/// the per-sample EMD2 of the heads' softmax PMFs (NaN where masked) for samples `idx`.
fn evidence_and_heads(
    method: Method,
    net: &EvidentialNet,
    data: &Prepared,
    idx: &[usize],
) -> (Vec<f32>, Vec<f32>) {
    let device = model::device(false);
    let net = net.clone().valid();
    let d = net.flow.dim();
    let (mut log_n, mut head_err) = (Vec::new(), Vec::new());
    for chunk in idx.chunks(4096) {
        let batch = data.gather(chunk, &device);
        let out = net.forward(batch.x, method.evidential(), method.evidence_scales());
        let e = model::values(lt::emd2(flat(out.probs), flat(batch.y)));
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
                log_n.push(q + s + log_budget(d) as f32);
            }
        }
    }
    (log_n, head_err)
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
    mut trace: Option<&mut dyn FnMut(EpochTrace)>,
) -> Trained {
    let device = model::device(true);
    let mut net = EvidentialNet::new(net_cfg, rng, &device);
    let mut optim = AdamConfig::new().init();
    let d = net_cfg.latent_dim;
    let mut order = data.train.clone();
    // Phases: `Warmup` fits the flow alone to the latents by maximum likelihood; `Joint` trains
    // everything on the method's loss; `Finetune` trains the flow alone on the method's loss.
    #[derive(Clone, Copy, PartialEq)]
    enum Phase {
        Warmup,
        Joint,
        Finetune,
    }
    let mut run_epoch = |net: EvidentialNet,
                         optim: &mut burn::optim::ModuleOptimizer,
                         phase: Phase,
                         rng: &mut Rng|
     -> EvidentialNet {
        order.shuffle(rng);
        let mut net = net;
        let flow_only = phase != Phase::Joint;
        for chunk in order.chunks(cfg.batch_size) {
            let batch = data.gather(chunk, &device);
            let l = if phase == Phase::Warmup {
                // Maximum likelihood of the (frozen) encoder's latents. Measured reason for not
                // warming up on the evidential loss as NatPN does: its gradient towards more
                // evidence is proportional to the evidence, which starts near e^-30 here, and
                // 4 of 5 PIETRA seeds stayed at the physics prior's error (README, Learning).
                net.forward(batch.x.clone(), true, false)
                    .log_q
                    .expect("density")
                    .mean()
                    .neg()
            } else {
                loss(method, cfg, &net, &batch, d)
            };
            let grads = l.backward();
            let grads = if flow_only {
                GradientsParams::from_grads(grads, &net.flow)
            } else {
                GradientsParams::from_grads(grads, &net)
            };
            net = optim.step(cfg.lr, net, grads);
        }
        net
    };
    let eval = |net: &EvidentialNet| -> f64 {
        let t = Trained {
            method,
            net: net.clone(),
            net_config: net_cfg.clone(),
            epochs: 0,
            best_val: 0.0,
            min_train_log_q: 0.0,
        };
        mean_error(&errors(&t, data, &data.val))
    };
    let traced = trace.is_some();
    let mut emit = |net: &EvidentialNet, phase: &'static str, epoch: usize, val: f64| {
        if let Some(f) = trace.as_mut() {
            let (mut log_n, _) = evidence_and_heads(method, net, data, &data.train);
            let (_, heads) = evidence_and_heads(method, net, data, &data.val);
            let val_heads = mean_error(&heads);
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
            f(EpochTrace {
                phase,
                epoch,
                val,
                val_heads,
                log_n_train,
            });
        }
    };
    let val_if = |net: &EvidentialNet| if traced { eval(net) } else { f64::NAN };
    emit(&net, "init", 0, val_if(&net));
    if method.evidential() {
        for e in 1..=cfg.warmup_epochs {
            net = run_epoch(net, &mut optim, Phase::Warmup, rng);
            emit(&net, "warmup", e, val_if(&net));
        }
    }
    let mut best = (eval(&net), net.clone(), 0usize);
    let mut epochs = 0;
    for epoch in 1..=cfg.max_epochs {
        net = run_epoch(net, &mut optim, Phase::Joint, rng);
        epochs = epoch;
        let v = eval(&net);
        emit(&net, "joint", epoch, v);
        if v < best.0 {
            best = (v, net.clone(), epoch);
        } else if epoch - best.2 >= cfg.patience {
            break;
        }
    }
    let (mut best_val, mut net, _) = best;
    if method.evidential() && cfg.finetune_epochs > 0 {
        let mut fine = AdamConfig::new().init();
        for e in 1..=cfg.finetune_epochs {
            let candidate = run_epoch(net.clone(), &mut fine, Phase::Finetune, rng);
            let v = eval(&candidate);
            emit(&candidate, "finetune", e, v);
            if v < best_val {
                best_val = v;
                net = candidate;
            }
        }
    }
    let min_train_log_q = if method.evidential() {
        let dev = model::device(false);
        let valid = net.clone().valid();
        data.train
            .chunks(4096)
            .flat_map(|c| {
                let b = data.gather(c, &dev);
                model::values(valid.forward(b.x, true, false).log_q.expect("density"))
            })
            .fold(f64::INFINITY, |a, v| a.min(v as f64))
    } else {
        f64::NAN
    };
    Trained {
        method,
        net,
        net_config: net_cfg.clone(),
        epochs,
        best_val,
        min_train_log_q,
    }
}

/// Predictions of a trained model for samples `idx`.
pub struct Prediction {
    /// Expected PMFs `[n, 4, B]`.
    pub pmf: Vec<f32>,
    /// Latent log-density `[n]` (NaN for plain networks).
    pub log_q: Vec<f32>,
    /// Log evidence averaged over the four parameters, `[n]` (NaN for plain networks).
    pub log_evidence: Vec<f32>,
}

/// Runs the model on samples `idx` (no gradients), in chunks of 4096 samples spread over the
/// rayon pool: a chunk's result depends only on its samples, so not on the thread count.
pub fn predict(t: &Trained, data: &Prepared, idx: &[usize]) -> Prediction {
    use rayon::prelude::*;
    let net = t.net.clone().valid();
    let budget = log_budget(t.net_config.latent_dim);
    let parts: Vec<Prediction> = idx
        .par_chunks(4096)
        .map(|chunk| {
            let device = model::device(false);
            let batch = data.gather(chunk, &device);
            // One forward pass gives the PMFs, the density and the scales.
            let out = net.forward(
                batch.x.clone(),
                t.method.evidential(),
                t.method.evidence_scales(),
            );
            let (mut log_q, mut log_ev) = (Vec::new(), Vec::new());
            if t.method.evidential() {
                let lq = model::values(out.log_q.clone().expect("density"));
                let ls = out.log_scale.clone().map(model::values);
                for (i, &q) in lq.iter().enumerate() {
                    let mean_scale = ls
                        .as_ref()
                        .map_or(0.0, |s| s[i * 4..i * 4 + 4].iter().sum::<f32>() / 4.0);
                    log_ev.push((q as f64 + budget + mean_scale as f64).clamp(-30.0, 30.0) as f32);
                }
                log_q = lq;
            } else {
                log_q.extend(std::iter::repeat_n(f32::NAN, chunk.len()));
                log_ev.extend(std::iter::repeat_n(f32::NAN, chunk.len()));
            }
            let pmf = model::values(mean_of(method_posterior(
                t.method,
                out,
                &batch,
                t.net_config.latent_dim,
            )));
            Prediction {
                pmf,
                log_q,
                log_evidence: log_ev,
            }
        })
        .collect();
    let mut all = Prediction {
        pmf: Vec::with_capacity(idx.len() * 4 * data.n_bins),
        log_q: Vec::with_capacity(idx.len()),
        log_evidence: Vec::with_capacity(idx.len()),
    };
    for p in parts {
        all.pmf.extend(p.pmf);
        all.log_q.extend(p.log_q);
        all.log_evidence.extend(p.log_evidence);
    }
    all
}

/// One optimisation step of `method` on samples `idx` (for benches and custom loops).
pub fn train_step(
    method: Method,
    cfg: &TrainConfig,
    net: EvidentialNet,
    optim: &mut burn::optim::ModuleOptimizer,
    data: &Prepared,
    idx: &[usize],
) -> EvidentialNet {
    let device = model::device(true);
    let batch = data.gather(idx, &device);
    let d = net_latent_dim(&net);
    let l = loss(method, cfg, &net, &batch, d);
    let grads = GradientsParams::from_grads(l.backward(), &net);
    optim.step(cfg.lr, net, grads)
}

fn net_latent_dim(net: &EvidentialNet) -> usize {
    net.flow.dim()
}
