//! The learning benchmark's domain: the jobs of a sweep, one training and its evaluation (test
//! errors, evidence, tail coverage), the "learned" rule, the priors' errors and the stage's
//! fingerprint. No file access: the stage (`learning`) reads and writes through `files`.

use crate::bins::ParamBins;
use crate::config::{LearningConfig, PriorConfig};
use crate::dataset::Dataset;
use crate::loss::emd2;
use crate::method::Schedule;
use crate::model::NetConfig;
use crate::prior::fit::{PriorError, prior_errors};
use crate::prior::{PhysicsPrior, PriorFit, uniform_pmf};
use crate::rng::{self, Stage};
use crate::train::{
    LatentNorm, Method, Prediction, Prepared, TrainConfig, Trained, head_errors, log_evidence,
    predict, train,
};

/// Risk levels of the calibration check.
pub const ALPHAS: [f32; 10] = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0];

/// One training of the sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Job {
    /// Method.
    pub method: Method,
    /// Learning rate.
    pub lr: f64,
    /// Physics-loss weight (0 where the method has none).
    pub kappa: f64,
    /// Entropy weight (0 for plain networks).
    pub w_ent: f64,
    /// Seed index.
    pub seed: usize,
    /// The training schedule (always [`Schedule::Joint`] for the plain networks).
    pub schedule: Schedule,
}

impl Job {
    /// File-name key.
    pub fn key(&self) -> String {
        format!(
            "{}_lr{:e}_k{}_e{:e}_s{}{}",
            self.method.name(),
            self.lr,
            self.kappa,
            self.w_ent,
            self.seed,
            self.schedule.key_suffix()
        )
    }
}

/// Parses a method's table name ([`Method::parse`]).
pub fn method_by_name(s: &str) -> Option<Method> {
    Method::parse(s)
}

/// All trainings of the scenario, in a fixed order.
pub fn jobs(l: &LearningConfig) -> Vec<Job> {
    let mut out = Vec::new();
    for name in &l.methods {
        let Some(method) = method_by_name(name) else {
            continue;
        };
        // The method's schedules: the plain networks have one; a point may name its own.
        let swept = if method.evidential() {
            l.swept_schedules()
        } else {
            vec![Schedule::Joint]
        };
        // The method's sweep points (lr, kappa, w_ent): its explicit ones, else the grid.
        let mut points: Vec<(f64, f64, f64, Option<Schedule>)> = l
            .points
            .iter()
            .filter(|p| &p.method == name)
            .map(|p| {
                let schedule = p.schedule.as_deref().and_then(Schedule::parse);
                (
                    p.lr,
                    p.kappa.unwrap_or(0.0),
                    p.w_ent.unwrap_or(0.0),
                    schedule,
                )
            })
            .collect();
        if points.is_empty() {
            let kappas = if method.physics_loss() {
                &l.kappa[..]
            } else {
                &[0.0]
            };
            let ents = if method.evidential() {
                &l.w_ent[..]
            } else {
                &[0.0]
            };
            for &lr in &l.lr {
                for &kappa in kappas {
                    for &w_ent in ents {
                        points.push((lr, kappa, w_ent, None));
                    }
                }
            }
        }
        for (lr, kappa, w_ent, own) in points {
            let schedules = own.map_or_else(|| swept.clone(), |s| vec![s]);
            for schedule in schedules {
                for seed in 0..l.seeds {
                    out.push(Job {
                        method,
                        lr,
                        kappa,
                        w_ent,
                        seed,
                        schedule,
                    });
                }
            }
        }
    }
    out
}

/// The outcome of one training, evaluated.
#[derive(Debug, Clone)]
pub struct RunResult {
    /// The job.
    pub job: Job,
    /// Epochs of joint training.
    pub epochs: usize,
    /// Validation error (mean over parameters).
    pub val_error: f64,
    /// Test error per sample and parameter `[n_test, 4]` (NaN where masked).
    pub test_err: Vec<f32>,
    /// For EVORA: the same with the physics prior used where the latent density is below the
    /// lowest seen in training (the Phys-if-OOD ablation).
    pub test_err_phys_if_ood: Option<Vec<f32>>,
    /// Log evidence per test sample (NaN for plain networks).
    pub log_evidence: Vec<f32>,
    /// Tail coverage `[4, ALPHAS.len()]`.
    pub coverage: Vec<f32>,
    /// The evidence of the trained model (NaN for plain networks).
    pub evidence: EvidenceStats,
}

/// How much evidence a training ended with (the paper's premise: n well above n_prior on ID
/// samples), and what the flow warm-up started it with. Log evidences are averaged over the
/// four parameters and unclamped; all NaN for plain networks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EvidenceStats {
    /// Median log n over the training samples.
    pub train_log_n_median: f64,
    /// Median log n over the validation samples (all ID).
    pub val_id_log_n_median: f64,
    /// Median log n over the ID test samples.
    pub test_id_log_n_median: f64,
    /// Median log n over the OOD test samples.
    pub test_ood_log_n_median: f64,
    /// Epochs the warm-up ran.
    pub warmup_epochs: usize,
    /// Median training log n right after the warm-up (before any `init_at_prior` offset).
    pub warmup_log_n_median: f64,
    /// The budget offset `init_at_prior` applied (0 without it).
    pub log_budget_offset: f64,
    /// Epochs the fine-tuning ran.
    pub finetune_epochs: usize,
    /// Validation EMD2 of the softmax heads alone (what the posterior is with unlimited
    /// evidence; the prediction itself for plain networks).
    pub head_val_error: f64,
    /// Validation EMD2 of the method's prior (physics or uniform; NaN for plain networks):
    /// what the posterior is without evidence.
    pub prior_val_error: f64,
}

impl EvidenceStats {
    /// The column names of the statistics, in [`EvidenceStats::values`] order.
    pub const KEYS: [&'static str; 10] = [
        "train_log_n_median",
        "val_id_log_n_median",
        "test_id_log_n_median",
        "test_ood_log_n_median",
        "warmup_epochs",
        "warmup_log_n_median",
        "log_budget_offset",
        "finetune_epochs",
        "head_val_error",
        "prior_val_error",
    ];
    /// The statistics as numbers (epochs converted), in [`EvidenceStats::KEYS`] order.
    pub fn values(&self) -> [f64; 10] {
        [
            self.train_log_n_median,
            self.val_id_log_n_median,
            self.test_id_log_n_median,
            self.test_ood_log_n_median,
            self.warmup_epochs as f64,
            self.warmup_log_n_median,
            self.log_budget_offset,
            self.finetune_epochs as f64,
            self.head_val_error,
            self.prior_val_error,
        ]
    }
    pub(super) fn from_values(v: [f64; 10]) -> EvidenceStats {
        EvidenceStats {
            train_log_n_median: v[0],
            val_id_log_n_median: v[1],
            test_id_log_n_median: v[2],
            test_ood_log_n_median: v[3],
            warmup_epochs: v[4] as usize,
            warmup_log_n_median: v[5],
            log_budget_offset: v[6],
            finetune_epochs: v[7] as usize,
            head_val_error: v[8],
            prior_val_error: v[9],
        }
    }
}

/// A training "learned" when it is evidential, its validation ID median log evidence is at
/// least ln(2 n_prior) (the learned PMF carries at least two thirds of the posterior's weight
/// on the median ID sample) *and* its posterior's validation EMD2 is at most
/// [`LEARNED_ERROR_RATIO`] of its prior's: evidence alone also counts a seed whose evidence is
/// high on heads that never trained. None for plain networks.
pub fn learned(
    val_id_log_n: f64,
    val_error: f64,
    prior_val_error: f64,
    n_bins: usize,
) -> Option<bool> {
    if val_id_log_n.is_nan() || prior_val_error.is_nan() {
        return None;
    }
    Some(
        val_id_log_n >= (2.0 * n_bins as f64).ln()
            && val_error <= LEARNED_ERROR_RATIO * prior_val_error,
    )
}

/// The largest ratio of a learned training's validation error to its prior's.
pub const LEARNED_ERROR_RATIO: f64 = 0.8;

/// The median of the finite values (NaN when there are none).
pub(super) fn median_of(v: impl Iterator<Item = f32>) -> f64 {
    let mut v: Vec<f32> = v.filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f32::total_cmp);
    v[v.len() / 2] as f64
}

/// Per-sample EMD2 of `pmf` (`[n, 4, B]`) against the one-hot targets of `idx`.
pub fn pmf_errors(pmf: &[f32], data: &Prepared, idx: &[usize]) -> Vec<f32> {
    let b = data.n_bins;
    let mut out = Vec::with_capacity(idx.len() * 4);
    for (r, &i) in idx.iter().enumerate() {
        for k in 0..4 {
            out.push(if data.mask[i * 4 + k] > 0.0 {
                emd2(
                    &pmf[(r * 4 + k) * b..(r * 4 + k + 1) * b],
                    &data.y[(i * 4 + k) * b..(i * 4 + k + 1) * b],
                )
            } else {
                f32::NAN
            });
        }
    }
    out
}

/// How often the true bin lies in the predicted worst-alpha tail (left for traction, right for
/// roll and pitch): the smallest run of bins from the worst end holding at least alpha of mass.
pub fn tail_coverage(pmf: &[f32], data: &Prepared, idx: &[usize]) -> Vec<f32> {
    let b = data.n_bins;
    let mut hits = vec![0usize; 4 * ALPHAS.len()];
    let mut counts = [0usize; 4];
    for (r, &i) in idx.iter().enumerate() {
        for k in 0..4 {
            if data.mask[i * 4 + k] <= 0.0 {
                continue;
            }
            counts[k] += 1;
            let p = &pmf[(r * 4 + k) * b..(r * 4 + k + 1) * b];
            let y = &data.y[(i * 4 + k) * b..(i * 4 + k + 1) * b];
            let true_bin = y.iter().position(|&v| v > 0.5).unwrap_or(0);
            let order: Vec<usize> = if k < 2 {
                (0..b).collect()
            } else {
                (0..b).rev().collect()
            };
            for (a, &alpha) in ALPHAS.iter().enumerate() {
                let mut mass = 0.0f32;
                for &bin in &order {
                    mass += p[bin];
                    if bin == true_bin {
                        hits[k * ALPHAS.len() + a] += 1;
                        break;
                    }
                    if mass >= alpha - 1e-6 {
                        break;
                    }
                }
            }
        }
    }
    hits.iter()
        .enumerate()
        .map(|(j, &h)| h as f32 / counts[j / ALPHAS.len()].max(1) as f32)
        .collect()
}

/// The network sizes of a scenario.
pub fn net_config(l: &LearningConfig, data: &Prepared) -> NetConfig {
    NetConfig {
        n_features: data.n_features,
        encoder_hidden: l.encoder_hidden.clone(),
        latent_dim: l.latent_dim,
        decoder_hidden: l.decoder_hidden,
        n_bins: data.n_bins,
        flow_layers: l.flow_layers,
        scaler_hidden: l.scaler_hidden,
        log_budget_offset: 0.0,
    }
}

/// The training settings of `job`.
pub fn train_config(l: &LearningConfig, job: &Job) -> TrainConfig {
    TrainConfig {
        lr: job.lr,
        kappa: job.kappa,
        w_ent: job.w_ent,
        batch_size: l.batch_size,
        max_epochs: l.max_epochs,
        patience: l.patience,
        warmup_epochs: l.warmup_epochs,
        warmup_fixed: l.warmup == "fixed",
        finetune_epochs: l.finetune_epochs,
        flow_patience: l.flow_patience,
        flow_min_delta: l.flow_min_delta,
        init_at_prior: l.init_at_prior,
        stop_evidence_gradient: l.stop_evidence_gradient,
        upi_on_network: l.upi_physics_on == "network",
        stop_on_loss: (l.stop_on == "val_loss").then(|| l.stop_min_delta.unwrap_or(1e-3)),
        scale_bias_init: l.scale_bias_init,
        heads_first: match job.schedule {
            Schedule::Joint => None,
            Schedule::HeadsFirst => Some(LatentNorm::Standardise),
            Schedule::HeadsFirstWhitened => Some(LatentNorm::Whiten),
        },
        evidence_above_prior: job.schedule == Schedule::HeadsFirstWhitened
            || l.evidence_start == "above_prior",
        freeze_encoder: l.joint_encoder == "frozen",
    }
}

/// The random stream of `job`: one per sweep point and seed (the method, hyperparameters and
/// seed pick it), so a training does not depend on which others run. The schedule does not
/// enter it: a seed starts from the same initial weights and draws the same stream under every
/// schedule, so schedules are compared seed for seed (and a joint job's stream is the one it
/// had before schedules existed).
pub fn job_rng(seed: u64, job: &Job) -> rng::Rng {
    let joint = Job {
        schedule: Schedule::Joint,
        ..job.clone()
    };
    let key_hash = crate::config::fnv1a64(joint.key().as_bytes());
    rng::stream(seed, Stage::Train, key_hash)
}

/// What every training of a stage shares: the `[learning]` settings and the scenario's seed,
/// the prepared data, the network sizes, which test samples are ID, and the validation error
/// of each prior (physics, uniform).
pub(super) struct Context<'a> {
    pub(super) learning: &'a LearningConfig,
    pub(super) seed: u64,
    pub(super) data: &'a Prepared,
    pub(super) net_cfg: &'a NetConfig,
    pub(super) test_is_id: &'a [bool],
    pub(super) prior_val_error: [f64; 2],
}

/// A finished training: its results, its network and what its model file records.
pub(super) struct Evaluated {
    pub(super) result: RunResult,
    pub(super) trained: Trained,
    pub(super) meta: serde_json::Value,
}

/// Trains one job and evaluates it on the test split.
pub(super) fn train_and_evaluate(job: &Job, ctx: &Context) -> Evaluated {
    let data = ctx.data;
    let cfg = train_config(ctx.learning, job);
    let mut r = job_rng(ctx.seed, job);
    let t = train(job.method, &cfg, ctx.net_cfg, data, &mut r);
    let pred = predict(&t, data, &data.test);
    let evidence = evidence_stats(&t, job, ctx);
    let test_err = pmf_errors(&pred.pmf, data, &data.test);
    let test_err_phys_if_ood =
        (job.method == Method::Evora).then(|| phys_if_ood_errors(&t, &pred, data));
    let coverage = tail_coverage(&pred.pmf, data, &data.test);
    let meta = serde_json::json!({"method": job.method.name(), "train": cfg, "norm_mean": data.norm.0, "norm_std": data.norm.1, "epochs": t.epochs, "val_error": t.best_val, "min_train_log_q": t.min_train_log_q});
    let result = RunResult {
        job: job.clone(),
        epochs: t.epochs,
        val_error: t.best_val,
        test_err,
        test_err_phys_if_ood,
        log_evidence: pred.log_evidence,
        coverage,
        evidence,
    };
    Evaluated {
        result,
        trained: t,
        meta,
    }
}

/// The evidence a trained network assigns per split, its warm-up and its heads' and prior's
/// validation errors.
fn evidence_stats(t: &Trained, job: &Job, ctx: &Context) -> EvidenceStats {
    let data = ctx.data;
    let ln = |idx: &[usize]| log_evidence(t.method, &t.net, &t.net_config, data, idx);
    let test = ln(&data.test);
    let split = |id: bool| {
        median_of(
            test.iter()
                .zip(ctx.test_is_id)
                .filter(|(_, i)| **i == id)
                .map(|(v, _)| *v),
        )
    };
    EvidenceStats {
        train_log_n_median: median_of(ln(&data.train).into_iter()),
        val_id_log_n_median: median_of(ln(&data.val).into_iter()),
        test_id_log_n_median: split(true),
        test_ood_log_n_median: split(false),
        warmup_epochs: t.warmup_epochs,
        warmup_log_n_median: t.warmup_log_n_median,
        log_budget_offset: t.net_config.log_budget_offset,
        finetune_epochs: t.finetune_epochs,
        head_val_error: crate::train::mean_error(&head_errors(
            t.method,
            &t.net,
            &t.net_config,
            data,
            &data.val,
        )),
        prior_val_error: match job.method.prior() {
            crate::train::PriorKind::Physics => ctx.prior_val_error[0],
            crate::train::PriorKind::Uniform => ctx.prior_val_error[1],
            crate::train::PriorKind::None => f64::NAN,
        },
    }
}

/// EVORA's test errors with the physics prior in place of its prediction wherever the latent
/// density is below every training sample's (the Phys-if-OOD ablation).
fn phys_if_ood_errors(t: &Trained, pred: &Prediction, data: &Prepared) -> Vec<f32> {
    let b = data.n_bins;
    let mut pmf = pred.pmf.clone();
    for (r, &i) in data.test.iter().enumerate() {
        if (pred.log_q[r] as f64) < t.min_train_log_q {
            pmf[r * 4 * b..(r + 1) * 4 * b]
                .copy_from_slice(&data.prior[i * 4 * b..(i + 1) * 4 * b]);
        }
    }
    pmf_errors(&pmf, data, &data.test)
}

/// The learning stage's fingerprint: what every training of a run shares and nothing else.
/// The dataset (its settings, through the index fingerprint, and its content, through the
/// index checksum), the physics prior the trainings use (`prior`: the fitted one, see
/// [`crate::prior::fit_prior`]; only its four numbers enter, so a prior fitted to the values a
/// `fit = "none"` scenario names shares that scenario's trainings), the scenario's seed (every
/// training's random stream starts from it, see [`job_rng`]) and the `[learning]` settings
/// other than the sweep's dimensions (methods, `lr`, `kappa`, `w_ent`, `seeds`, `points`,
/// `schedule`, `schedules`: a job's key names its own) and the report's `unevenness_bins`.
/// A training's files carry [`job_fingerprint`] of it, so a grown sweep (another method,
/// learning rate, seed or schedule) keeps every training it had, sharded or not.
pub fn fingerprint_with(
    seed: u64,
    learning: &LearningConfig,
    d: &Dataset,
    prior: &PriorConfig,
) -> u64 {
    let shared = LearningConfig {
        methods: Vec::new(),
        lr: Vec::new(),
        kappa: Vec::new(),
        w_ent: Vec::new(),
        seeds: 0,
        points: Vec::new(),
        schedule: Schedule::Joint.name().to_string(),
        schedules: Vec::new(),
        unevenness_bins: 0,
        ..learning.clone()
    };
    prior_fingerprint(seed, d, prior)
        ^ crate::config::fnv1a64(
            serde_json::to_string(&shared)
                .unwrap_or_default()
                .as_bytes(),
        )
}

/// The dataset (settings and content), the physics prior's four numbers and the scenario's
/// seed: what the physics prior's CVaR maps and every training start from.
pub fn prior_fingerprint(seed: u64, d: &Dataset, prior: &PriorConfig) -> u64 {
    // The index checksum ties every training to the dataset's content (its samples files and
    // tau), not only to the settings that made it.
    d.index.fingerprint
        ^ d.index.checksum.rotate_left(17)
        ^ crate::config::fnv1a64(
            serde_json::to_string(&prior.values())
                .unwrap_or_default()
                .as_bytes(),
        )
        ^ seed.rotate_left(53)
}

/// The fingerprint in the files of the training with key `key` ([`Job::key`], which names its
/// method, sweep point, seed and schedule) of a run whose trainings share `stage`
/// ([`fingerprint_with`]).
pub fn job_fingerprint(stage: u64, key: &str) -> u64 {
    stage ^ crate::config::fnv1a64(key.as_bytes()).rotate_left(23)
}

/// Per-sample EMD2 of the physics prior (`physics`) or the uniform prior on samples `idx`.
pub(super) fn prior_errors_on(data: &Prepared, idx: &[usize], physics: bool) -> Vec<f32> {
    let b = data.n_bins;
    let pmf: Vec<f32> = if physics {
        idx.iter()
            .flat_map(|&i| data.prior[i * 4 * b..(i + 1) * 4 * b].to_vec())
            .collect()
    } else {
        let uni = uniform_pmf(b);
        (0..idx.len() * 4).flat_map(|_| uni.clone()).collect()
    };
    pmf_errors(&pmf, data, idx)
}

/// The physics prior's error on every split with the scenario's limits `prior` ("scenario")
/// and, where they were fitted, with the fitted limits ("fitted").
/// The `prior` column of a `fit = "validated"` candidate in `prior_errors.csv`.
pub fn candidate_name(source: &str) -> &'static str {
    if source == "train" {
        "candidate_train"
    } else {
        "candidate_calibration"
    }
}

pub(super) fn prior_error_table(
    prior: &PriorConfig,
    bins: ParamBins,
    d: &Dataset,
    fit: &PriorFit,
) -> Vec<(&'static str, PriorConfig, Vec<PriorError>)> {
    let errors = |p: &PriorConfig| prior_errors(&PhysicsPrior::new(p, bins), d);
    let mut rows = vec![("scenario", prior.clone(), errors(prior))];
    if !fit.curves.is_empty() {
        // A validated fit's chosen candidate is the fitted prior: its errors are computed.
        let e = match fit.candidates.iter().find(|c| c.chosen) {
            Some(c) => c.errors.clone(),
            None => errors(&fit.prior),
        };
        rows.push(("fitted", fit.prior.clone(), e));
    }
    // `fit = "validated"`: both candidates as well.
    for c in &fit.candidates {
        rows.push((candidate_name(c.source), c.prior.clone(), c.errors.clone()));
    }
    rows
}
