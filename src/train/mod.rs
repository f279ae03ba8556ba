//! Training of the methods of the learning benchmark: data preparation (normalisation on the
//! training split only, one-hot targets, masks, physics priors), the per-method losses, Adam,
//! early stopping on validation EMD2, and NatPN's phases for the evidential methods
//! (`phases`).

mod objective;
mod phases;
mod schedule;
use objective::loss;
pub use objective::{LOSS_TERMS, gradient_norms, objective};
pub use phases::per_param;
pub use schedule::{Heads, LatentAffine, LatentNorm, heads, latent_affine, normalise_latent};

pub use phases::{
    ADAM_EPSILON, EpochTrace, FlowPhase, Joint, adam, fine_tune, head_errors, joint, log_evidence,
    start_above_prior, start_at_prior, train, train_traced, warm_up,
};

use burn::module::Module;
use burn::optim::GradientsParams;
use burn::tensor::{Device, Tensor};

pub use crate::method::{Method, PriorKind};

use crate::bins::ParamBins;
use crate::dataset::Dataset;
use crate::loss::tensor as lt;
use crate::model::{self, EvidentialNet, NetConfig, NetOutput, log_budget, posterior};
use crate::prior::PhysicsPrior;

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
    /// NatPN's flow-only warm-up epochs (maximum likelihood of the frozen latents): exactly
    /// this many with `warmup_fixed`, else at most this many, stopped on the plateau rule of
    /// `flow_patience`.
    pub warmup_epochs: usize,
    /// The warm-up runs exactly `warmup_epochs` epochs (NatPN's rule; `[learning] warmup =
    /// "fixed"`). Not serialised when false, so a plateau model's metadata is unchanged.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub warmup_fixed: bool,
    /// NatPN's flow-only fine-tuning epochs at most (maximum likelihood of the training
    /// latents, keeping the epoch of best validation log-density).
    pub finetune_epochs: usize,
    /// A flow phase stops after this many epochs without an improvement of its monitored
    /// mean log-density by at least `flow_min_delta` nats.
    pub flow_patience: usize,
    /// The smallest improvement that counts, in nats.
    pub flow_min_delta: f64,
    /// Lower the budget after the warm-up so that the median training evidence is at most
    /// n_prior (study variant; `[learning] init_at_prior`).
    pub init_at_prior: bool,
    /// Stop the latent's gradient into the flow and the evidence scales in joint training
    /// (study variant; `[learning] stop_evidence_gradient`).
    pub stop_evidence_gradient: bool,
    /// Take the UPI physics term on the network's own PMF instead of the posterior (study
    /// variant; `[learning] upi_physics_on = "network"`).
    pub upi_on_network: bool,
    /// Stop joint training on the validation loss with this smallest improvement instead of
    /// on the validation EMD2 (study variant; `[learning] stop_on = "val_loss"`). Not
    /// serialised when absent, so the metadata of the default's models is unchanged.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stop_on_loss: Option<f64>,
    /// The evidence scales' output biases at initialisation (study variant; `[learning]
    /// scale_bias_init`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scale_bias_init: Option<f64>,
    /// The heads-first schedule (`[learning] schedule = "heads_first"`, evidential methods
    /// only): the heads' phase, then the latent normalised this way, before NatPN's phases.
    /// None: joint training from the start. Not serialised when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heads_first: Option<LatentNorm>,
    /// After the warm-up, move the budget (up or down) so that the median training sample's
    /// evidence is e n_prior (`[learning] evidence_start = "above_prior"`). Not serialised
    /// when false.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub evidence_above_prior: bool,
    /// The encoder does not train in joint training (`[learning] joint_encoder = "frozen"`,
    /// with `heads_first` only): the heads, the flow and the evidence scales do, on the latent
    /// the heads' phase left, as Posterior Network's sequential training freezes its encoder
    /// while its flows train. Not serialised when false.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub freeze_encoder: bool,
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
    /// Samples to predict on, without targets or splits: normalised features `x` (`[n,
    /// n_features]`), their physics-prior PMFs `prior` (`[n, 4, n_bins]`) and the normalisation
    /// they were made with.
    pub fn unlabelled(
        x: Vec<f32>,
        n_features: usize,
        prior: Vec<f32>,
        n_bins: usize,
        norm: (Vec<f32>, Vec<f32>),
    ) -> Prepared {
        let n = x.len() / n_features.max(1);
        Prepared {
            x,
            n_features,
            y: vec![0.0; n * 4 * n_bins],
            mask: vec![0.0; n * 4],
            prior,
            n_bins,
            train: Vec::new(),
            val: Vec::new(),
            test: Vec::new(),
            norm,
        }
    }

    /// Prepares `d` with the scenario's bins and physics prior: training on the training maps'
    /// ID samples, validation on the validation maps' ID samples, test on every test sample.
    pub fn new(d: &Dataset, bins: &ParamBins, phys: &PhysicsPrior) -> Prepared {
        use crate::config::Split;
        let n = d.samples.len();
        let train: Vec<usize> = (0..n)
            .filter(|&i| d.split[i] == Split::Train && d.is_id(i))
            .collect();
        let val: Vec<usize> = (0..n)
            .filter(|&i| d.split[i] == Split::Val && d.is_id(i))
            .collect();
        let test: Vec<usize> = (0..n).filter(|&i| d.split[i] == Split::Test).collect();
        Prepared::with_splits(d, bins, phys, [train, val, test])
    }

    /// Prepares `d` with the sample indices `[train, val, test]`; the features are normalised
    /// with the statistics of `train`.
    pub fn with_splits(
        d: &Dataset,
        bins: &ParamBins,
        phys: &PhysicsPrior,
        [train, val, test]: [Vec<usize>; 3],
    ) -> Prepared {
        let s = &d.samples;
        let n = s.len();
        let f = d.index.layout.len();
        let b = bins.0[0].n;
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
    /// Epochs the flow warm-up ran (0 for plain networks).
    pub warmup_epochs: usize,
    /// Median over the training samples of the log evidence (mean over the four parameters,
    /// unclamped) right after the warm-up, before any `init_at_prior` offset (NaN for plain
    /// networks).
    pub warmup_log_n_median: f64,
    /// Epochs the flow fine-tuning ran.
    pub finetune_epochs: usize,
}

impl Trained {
    /// A model with nothing recorded about its training (epochs 0, NaN statistics): enough to
    /// predict and evaluate.
    pub fn from_net(method: Method, net: EvidentialNet, net_config: NetConfig) -> Trained {
        Trained {
            method,
            net,
            net_config,
            epochs: 0,
            best_val: f64::NAN,
            min_train_log_q: f64::NAN,
            warmup_epochs: 0,
            warmup_log_n_median: f64::NAN,
            finetune_epochs: 0,
        }
    }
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
fn method_posterior(method: Method, out: NetOutput, phys: &Tensor<3>, log_budget: f64) -> Head {
    let kind = method.prior();
    if kind == PriorKind::None {
        return Head::Softmax(out.probs);
    }
    let b = out.probs.dims()[2] as f64;
    let prior = if kind == PriorKind::Physics {
        phys.clone()
    } else {
        phys.zeros_like().add_scalar(1.0 / b)
    };
    Head::Dirichlet(posterior(
        out.probs,
        out.log_q.expect("density requested"),
        out.log_scale,
        prior,
        b,
        log_budget,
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
fn expected_pmf(method: Method, net: &EvidentialNet, batch: &Batch, log_budget: f64) -> Tensor<3> {
    let out = net.forward(
        batch.x.clone(),
        method.evidential(),
        method.evidence_scales(),
    );
    mean_of(method_posterior(method, out, &batch.prior, log_budget))
}

/// Per-sample EMD2 of the expected PMF for samples `idx`: `[idx.len() * 4]` values (NaN where
/// the target is masked).
pub fn errors(t: &Trained, data: &Prepared, idx: &[usize]) -> Vec<f32> {
    let device = model::device(false);
    let net = t.net.clone().valid();
    let mut out = Vec::with_capacity(idx.len() * 4);
    for chunk in idx.chunks(EVAL_CHUNK) {
        let batch = data.gather(chunk, &device);
        let p = expected_pmf(t.method, &net, &batch, t.net_config.log_budget());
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

/// Predictions of a trained model for samples `idx`.
pub struct Prediction {
    /// Expected PMFs `[n, 4, B]`.
    pub pmf: Vec<f32>,
    /// Latent log-density `[n]` (NaN for plain networks).
    pub log_q: Vec<f32>,
    /// Log evidence averaged over the four parameters, `[n]` (NaN for plain networks).
    pub log_evidence: Vec<f32>,
    /// Log evidence per parameter, `[n, 4]`: ln n_k = ln q + ln N + ln s_k, clamped to +-30 as
    /// the posterior clamps it (NaN for plain networks). The posterior weighs the network's
    /// PMF by n_k / (n_k + n_prior) against the prior's.
    pub log_n: Vec<f32>,
}

/// Samples per forward pass when evaluating without gradients. A sample's outputs do not
/// depend on which chunk it is in (the matrix products sum each row in the same order for any
/// number of rows: `predictions_do_not_depend_on_the_chunk_size`), so this is a speed setting
/// only: 512 rows keep a chunk's activations (512 x 256 floats, 0.5 MB) in the cache for the
/// element-wise passes between the products; 4096 spilled them (docs/performance.md).
pub const EVAL_CHUNK: usize = 512;

/// Runs the model on samples `idx` (no gradients), in chunks of [`EVAL_CHUNK`] samples spread
/// over the rayon pool: a chunk's result depends only on its samples, so not on the thread
/// count.
pub fn predict(t: &Trained, data: &Prepared, idx: &[usize]) -> Prediction {
    predict_in_chunks(t, data, idx, EVAL_CHUNK)
}

/// [`predict`] with a chosen chunk size.
pub fn predict_in_chunks(t: &Trained, data: &Prepared, idx: &[usize], chunk: usize) -> Prediction {
    use rayon::prelude::*;
    let net = t.net.clone().valid();
    let budget = t.net_config.log_budget();
    let parts: Vec<Prediction> = idx
        .par_chunks(chunk.max(1))
        .map(|chunk| {
            let device = model::device(false);
            let batch = data.gather(chunk, &device);
            // One forward pass gives the PMFs, the density and the scales.
            let out = net.forward(
                batch.x.clone(),
                t.method.evidential(),
                t.method.evidence_scales(),
            );
            let (mut log_q, mut log_ev, mut log_n) = (Vec::new(), Vec::new(), Vec::new());
            if t.method.evidential() {
                let lq = model::values(out.log_q.clone().expect("density"));
                let ls = out.log_scale.clone().map(model::values);
                for (i, &q) in lq.iter().enumerate() {
                    let scale = |k: usize| ls.as_ref().map_or(0.0, |s| s[i * 4 + k]);
                    let mean_scale = (0..4).map(scale).sum::<f32>() / 4.0;
                    log_ev.push((q as f64 + budget + mean_scale as f64).clamp(-30.0, 30.0) as f32);
                    for k in 0..4 {
                        let v = q as f64 + budget + scale(k) as f64;
                        log_n.push(v.clamp(-30.0, 30.0) as f32);
                    }
                }
                log_q = lq;
            } else {
                log_q.extend(std::iter::repeat_n(f32::NAN, chunk.len()));
                log_ev.extend(std::iter::repeat_n(f32::NAN, chunk.len()));
                log_n.extend(std::iter::repeat_n(f32::NAN, 4 * chunk.len()));
            }
            let pmf = model::values(mean_of(method_posterior(
                t.method,
                out,
                &batch.prior,
                t.net_config.log_budget(),
            )));
            Prediction {
                pmf,
                log_q,
                log_evidence: log_ev,
                log_n,
            }
        })
        .collect();
    let mut all = Prediction {
        pmf: Vec::with_capacity(idx.len() * 4 * data.n_bins),
        log_q: Vec::with_capacity(idx.len()),
        log_evidence: Vec::with_capacity(idx.len()),
        log_n: Vec::with_capacity(idx.len() * 4),
    };
    for p in parts {
        all.pmf.extend(p.pmf);
        all.log_q.extend(p.log_q);
        all.log_evidence.extend(p.log_evidence);
        all.log_n.extend(p.log_n);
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
    let l = loss(method, cfg, &net, &batch, log_budget(net.flow.dim()));
    let grads = GradientsParams::from_grads(l.backward(), &net);
    optim.step(cfg.lr, net, grads)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn predictions_do_not_depend_on_the_chunk_size() {
        // The default (PIETRA-sized) network on 2,100 random samples, evaluated in chunks of 4096 (one chunk), 512, 97 and 1 rows.
        let (n, f, b) = (2100, 720, 12);
        let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let data = Prepared::unlabelled(
            (0..n * f).map(|_| r.random_range(-2.0f32..2.0)).collect(),
            f,
            vec![1.0 / b as f32; n * 4 * b],
            b,
            (vec![0.0; f], vec![1.0; f]),
        );
        // The default scenario's network (PIETRA's sizes).
        let net_cfg = crate::learn::net_config(&crate::config::LearningConfig::default(), &data);
        let net = EvidentialNet::new(
            &net_cfg,
            &mut crate::rng::stream(1, crate::rng::Stage::Train, 0),
            &model::device(false),
        );
        let t = Trained::from_net(Method::Pietra, net, net_cfg);
        let idx: Vec<usize> = (0..n).collect();
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let want = predict_in_chunks(&t, &data, &idx, 4096);
        for chunk in [EVAL_CHUNK, 97, 1] {
            let got = predict_in_chunks(&t, &data, &idx, chunk);
            assert_eq!(bits(&got.pmf), bits(&want.pmf), "chunk {chunk}: PMFs");
            assert_eq!(bits(&got.log_q), bits(&want.log_q), "chunk {chunk}: log q");
            assert_eq!(
                bits(&got.log_evidence),
                bits(&want.log_evidence),
                "chunk {chunk}: log evidence"
            );
        }
    }

    #[test]
    fn upi_on_the_network_swaps_only_the_physics_term() {
        // loss(network) - loss(posterior) = kappa * mean(EMD2(p_phi, p_phys) - UEMD2(q, p_phys)),
        // computed from the scalar references on the same forward pass.
        let (n, f, b) = (6, 5, 4);
        let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let mut y = vec![0.0f32; n * 4 * b];
        let mut prior = vec![0.0f32; n * 4 * b];
        for i in 0..n * 4 {
            y[i * b + r.random_range(0..b)] = 1.0;
            let p: Vec<f32> = (0..b).map(|_| r.random_range(0.1f32..1.0)).collect();
            let s: f32 = p.iter().sum();
            for (j, v) in p.iter().enumerate() {
                prior[i * b + j] = v / s;
            }
        }
        let data = Prepared {
            x: (0..n * f).map(|_| r.random_range(-1.0f32..1.0)).collect(),
            n_features: f,
            y,
            mask: vec![1.0; n * 4],
            prior,
            n_bins: b,
            train: (0..n).collect(),
            val: Vec::new(),
            test: Vec::new(),
            norm: (vec![0.0; f], vec![1.0; f]),
        };
        let net_cfg = NetConfig {
            n_features: f,
            encoder_hidden: vec![8],
            latent_dim: 3,
            decoder_hidden: 6,
            n_bins: b,
            flow_layers: 2,
            scaler_hidden: 4,
            log_budget_offset: -4.0,
        };
        let device = model::device(false);
        let net = EvidentialNet::new(
            &net_cfg,
            &mut crate::rng::stream(1, crate::rng::Stage::Train, 0),
            &device,
        );
        let mut cfg = TrainConfig {
            lr: 1e-3,
            kappa: 0.7,
            w_ent: 0.0,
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
        let batch = data.gather(&data.train, &device);
        let budget = net_cfg.log_budget();
        let method = Method::Pietra;
        let on_posterior = model::values(loss(method, &cfg, &net, &batch, budget))[0] as f64;
        cfg.upi_on_network = true;
        let on_network = model::values(loss(method, &cfg, &net, &batch, budget))[0] as f64;
        let out = net.forward(batch.x.clone(), true, true);
        let probs = model::values(out.probs.clone());
        let Head::Dirichlet(beta) = method_posterior(method, out, &batch.prior, budget) else {
            panic!("PIETRA is evidential");
        };
        let beta = model::values(beta);
        let mut want = 0.0;
        for i in 0..n * 4 {
            let (p, q, ph) = (
                &probs[i * b..(i + 1) * b],
                &beta[i * b..(i + 1) * b],
                &data.prior[i * b..(i + 1) * b],
            );
            want += crate::loss::emd2(p, ph) as f64 - crate::loss::uemd2(q, ph) as f64;
        }
        want *= cfg.kappa / (n * 4) as f64;
        assert!(
            ((on_network - on_posterior) - want).abs() < 1e-4,
            "{on_network} - {on_posterior} vs {want}"
        );
        assert!(want.abs() > 1e-3, "the two terms differ on this batch");
    }
}
