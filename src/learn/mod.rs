//! The learning benchmark (paper sec. sim_learning_results and sim_ablation): every method over
//! its sweep grid and seeds, selection on validation, test errors Overall / ID / OOD, the priors,
//! the ablations, error binned by unevenness, and beyond the paper the ID/OOD AUROC of the
//! evidence and the calibration of the predicted tails.
//!
//! Resumable: each finished training writes `learning/runs/<key>.bin` (its results) and
//! `learning/models/<key>.bin` (its weights) atomically; a re-run skips them.
//!
//! The stage lives here, as plan -> run -> merge: [`Plan::new`] takes the prior, the prepared
//! data and the jobs from the scenario once, [`Plan::run`] trains (or reuses) the jobs
//! (sharding, resume, rayon, progress) and merges them with the priors' errors and the user
//! models' evaluations; `domain` computes and `files` persists.

mod domain;
mod external;
mod files;

pub use domain::*;
pub use external::{ExternalResult, evaluate_user_model, predict_user};
use files::*;
pub use files::{model_file, run_key, selected_points};

use rayon::prelude::*;
use std::path::Path;

use crate::bins::ParamBins;
use crate::config::{LearningConfig, PriorConfig, Scenario, Split};
use crate::dataset::{Dataset, Progress};
use crate::error::{Error, Result};
use crate::prior::fit::PriorError;
use crate::prior::{PhysicsPrior, PriorFit, fit_prior};
use crate::shard::Shard;
use crate::train::Prepared;
use crate::user_models::files::{LoadedModel, load_user_models};

/// The stage's fingerprint ([`fingerprint_with`]) with the prior fitted for `sc` on `d`.
pub fn fingerprint(sc: &Scenario, d: &Dataset) -> Result<u64> {
    Ok(fingerprint_with(
        sc.scenario.seed,
        &sc.learning,
        d,
        &fit_prior(sc, d)?.prior,
    ))
}

/// The stage's name in `<out>/stages/`.
pub const STAGE: &str = "learn";

/// Everything the learning stage produced, for the report.
pub struct LearnOutcome {
    /// Every run, in job order.
    pub runs: Vec<RunResult>,
    /// Runs trained in this invocation (the rest were reused).
    pub trained: usize,
    /// Test errors of the physics prior `[n_test, 4]`.
    pub physics_err: Vec<f32>,
    /// Test errors of the uniform prior.
    pub uniform_err: Vec<f32>,
    /// Whether each test sample is ID.
    pub test_is_id: Vec<bool>,
    /// Unevenness of each test sample.
    pub test_unevenness: Vec<f32>,
    /// The ID threshold.
    pub tau: f64,
    /// Bins per parameter B (= n_prior).
    pub n_bins: usize,
    /// The physics prior every method used, with the curves that fitted it.
    pub prior_fit: PriorFit,
    /// The physics prior's error per split and parameter: with the scenario's limits, and with
    /// the fitted ones where they were fitted.
    pub prior_errors: Vec<(&'static str, PriorConfig, Vec<PriorError>)>,
    /// The user models' evaluations (`[[models]]`, in order; none in a shard's outcome).
    pub external: Vec<ExternalResult>,
}

/// The shape of the features a user model is fed, from the dataset's layout.
pub fn feature_shape(d: &Dataset, n_bins: usize) -> crate::user_models::FeatureShape {
    feature_shape_of(&d.index.layout, n_bins)
}

/// The shape of the features of `layout`.
pub fn feature_shape_of(
    layout: &crate::dataset::FeatureLayout,
    n_bins: usize,
) -> crate::user_models::FeatureShape {
    crate::user_models::FeatureShape {
        channels: crate::dataset::N_CHANNELS,
        rows: layout.n_long,
        cols: layout.n_lat,
        n_bins,
    }
}

/// The trainings of `sc` not done in `out` (run or model file missing or not verifying), as
/// (job index, key) for [`crate::shard::missing_error`].
pub fn missing_trainings(sc: &Scenario, out: &Path, d: &Dataset) -> Result<Vec<(usize, String)>> {
    let fp = fingerprint(sc, d)?;
    let n_test = d.split.iter().filter(|s| **s == Split::Test).count();
    Ok(missing(out, &jobs(&sc.learning), fp, n_test))
}

/// The jobs of `all` not done in `out` under the stage fingerprint `fp`, as (job index, key).
fn missing(out: &Path, all: &[Job], fp: u64, n_test: usize) -> Vec<(usize, String)> {
    all.par_iter()
        .enumerate()
        .filter(|(_, j)| finished(out, j, fp, n_test).is_err())
        .map(|(i, j)| (i, j.key()))
        .collect()
}

/// Runs the learning benchmark of `sc` on the dataset `d` in `out`: every training, or with
/// `shard` only the shard's (job `i` of [`jobs`] when `shard.owns(i)`), whose outcome then holds
/// only those runs.
pub fn learn(
    sc: &Scenario,
    out: &Path,
    d: &Dataset,
    progress: &dyn Progress,
    shard: Option<Shard>,
) -> Result<LearnOutcome> {
    Plan::new(sc, out, d, shard)?.run(progress)
}

/// The learning stage's plan: the sweep's settings, the fitted prior, the prepared data, the
/// fingerprint, the jobs of this invocation and the user models (checked).
pub struct Plan<'a> {
    out: &'a Path,
    d: &'a Dataset,
    name: &'a str,
    learning: &'a LearningConfig,
    prior_cfg: &'a PriorConfig,
    seed: u64,
    bins: ParamBins,
    prior_fit: PriorFit,
    data: Prepared,
    fp: u64,
    net_cfg: crate::model::NetConfig,
    test_is_id: Vec<bool>,
    user_models: Vec<LoadedModel>,
    /// Every job of the sweep, and the indices of this invocation's.
    all: Vec<Job>,
    mine: Vec<usize>,
    shard: Option<Shard>,
}

impl<'a> Plan<'a> {
    /// The plan of `learn` for `sc` on the dataset `d` in `out` (with `shard`, its jobs only).
    /// User models are checked here, before anything is trained (a shard does not evaluate
    /// them).
    pub fn new(
        sc: &'a Scenario,
        out: &'a Path,
        d: &'a Dataset,
        shard: Option<Shard>,
    ) -> Result<Plan<'a>> {
        let bins = ParamBins::from_config(&sc.dataset);
        let prior_fit = fit_prior(sc, d)?;
        let phys = PhysicsPrior::new(&prior_fit.prior, bins);
        let data = Prepared::new(d, &bins, &phys);
        if data.train.is_empty() || data.val.is_empty() || data.test.is_empty() {
            return Err(Error::Internal(format!(
                "the dataset has {} training, {} validation and {} test samples: every split needs some",
                data.train.len(),
                data.val.len(),
                data.test.len()
            )));
        }
        let user_models = match shard {
            None => load_user_models(sc, feature_shape(d, data.n_bins))?,
            Some(_) => Vec::new(),
        };
        let all = jobs(&sc.learning);
        Ok(Plan {
            out,
            d,
            name: &sc.scenario.name,
            learning: &sc.learning,
            prior_cfg: &sc.prior,
            seed: sc.scenario.seed,
            bins,
            fp: fingerprint_with(sc.scenario.seed, &sc.learning, d, &prior_fit.prior),
            prior_fit,
            net_cfg: net_config(&sc.learning, &data),
            test_is_id: data.test.iter().map(|&i| d.is_id(i)).collect(),
            data,
            user_models,
            mine: (0..all.len())
                .filter(|&i| shard.is_none_or(|s| s.owns(i)))
                .collect(),
            all,
            shard,
        })
    }

    /// Runs the plan: every job of this invocation trained, or reused where its files verify;
    /// then the merge with the priors' errors and the user models' evaluations.
    pub fn run(self, progress: &dyn Progress) -> Result<LearnOutcome> {
        crate::shard::begin(self.out, STAGE, self.name, self.fp, self.shard)?;
        if self.shard.is_none() {
            self.refuse_sharded_gaps()?;
        }
        let results = self.trainings(progress)?;
        self.merge(results)
    }

    /// The unsharded run of a stage that was sharded trains nothing itself: it refuses, naming
    /// the trainings the shards left undone.
    fn refuse_sharded_gaps(&self) -> Result<()> {
        let (out, all) = (self.out, &self.all);
        let Some(n) = crate::shard::sharded(out, STAGE, self.fp) else {
            return Ok(());
        };
        let missing = missing(out, all, self.fp, self.data.test.len());
        if !missing.is_empty() {
            return Err(crate::shard::missing_error(
                out,
                STAGE,
                "trainings",
                all.len(),
                &missing,
                n,
                &format!(
                    "run those `learn --shard K/{n}` again, or remove {} to train them here",
                    crate::shard::record_path(out, STAGE).display()
                ),
            ));
        }
        Ok(())
    }

    /// This invocation's jobs, one per rayon task: each reused when its run file and its model
    /// both verify, else trained again (to the same bytes: its random stream depends on its
    /// key); with whether it was trained now.
    fn trainings(&self, progress: &dyn Progress) -> Result<Vec<(RunResult, bool)>> {
        let ctx = Context {
            learning: self.learning,
            seed: self.seed,
            data: &self.data,
            net_cfg: &self.net_cfg,
            test_is_id: &self.test_is_id,
            prior_val_error: [true, false].map(|physics| {
                crate::train::mean_error(&prior_errors_on(&self.data, &self.data.val, physics))
            }),
        };
        let (out, fp) = (self.out, self.fp);
        progress.begin("trainings", self.mine.len() as u64);
        let results = self
            .mine
            .par_iter()
            .map(|&i| -> Result<(RunResult, bool)> {
                let job = &self.all[i];
                let res = match finished(out, job, fp, self.data.test.len()) {
                    Ok(r) => (r, false),
                    Err(e) => {
                        if run_path(out, job).exists() || model_path(out, job).exists() {
                            progress.note(&format!("redone: {e}; training {} again", job.key()));
                        }
                        (run_job(job, &ctx, out, fp)?, true)
                    }
                };
                progress.advance("trainings", 1);
                Ok(res)
            })
            .collect::<Result<_>>()?;
        progress.end("trainings");
        Ok(results)
    }

    /// The outcome: the runs with the priors' errors and the user models' evaluations.
    fn merge(self, results: Vec<(RunResult, bool)>) -> Result<LearnOutcome> {
        let (d, data) = (self.d, &self.data);
        let external = self
            .user_models
            .iter()
            .map(|m| evaluate_user_model(m, d, data))
            .collect::<Result<Vec<_>>>()?;
        let trained = results.iter().filter(|(_, t)| *t).count();
        Ok(LearnOutcome {
            runs: results.into_iter().map(|(r, _)| r).collect(),
            trained,
            physics_err: prior_errors_on(data, &data.test, true),
            uniform_err: prior_errors_on(data, &data.test, false),
            test_unevenness: data.test.iter().map(|&i| d.samples.unevenness[i]).collect(),
            tau: d.index.tau_unevenness_m,
            n_bins: data.n_bins,
            prior_errors: prior_error_table(self.prior_cfg, self.bins, d, &self.prior_fit),
            test_is_id: self.test_is_id,
            prior_fit: self.prior_fit,
            external,
        })
    }
}

/// Trains and evaluates one job and writes its model and run files, under its
/// [`job_fingerprint`] of the stage's `stage_fp`.
fn run_job(job: &Job, ctx: &Context, out: &Path, stage_fp: u64) -> Result<RunResult> {
    let fp = job_fingerprint(stage_fp, &job.key());
    crate::interrupt::check()?;
    let e = train_and_evaluate(job, ctx);
    // An interrupted training ended early: it is not written (a rerun trains it again).
    crate::interrupt::check()?;
    crate::model::save_model(
        &model_path(out, job),
        &e.trained.net,
        ctx.net_cfg,
        e.meta,
        fp,
    )?;
    save_run(&run_path(out, job), &e.result, fp, ctx.data.test.len())?;
    Ok(e.result)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{LearningConfig, LearningPoint};
    use crate::storage::CsvFile;
    use crate::train::Method;

    #[test]
    fn a_seed_is_learned_only_with_evidence_and_an_error_below_its_priors() {
        // ln(2 * 12) = 3.18; 80 % of the prior's 0.25 is 0.2.
        assert_eq!(learned(5.0, 0.11, 0.25, 12), Some(true));
        // High evidence on heads that never trained (the posterior follows them).
        assert_eq!(learned(10.0, 2.7, 0.25, 12), Some(false));
        // A good error with the evidence below ln(2 n_prior): the prior, not the network.
        assert_eq!(learned(3.0, 0.19, 0.25, 12), Some(false));
        // On the boundaries.
        assert_eq!(learned(24f64.ln(), 0.2, 0.25, 12), Some(true));
        assert_eq!(learned(24f64.ln(), 0.2001, 0.25, 12), Some(false));
        // Plain networks have neither.
        assert_eq!(learned(f64::NAN, 0.1, f64::NAN, 12), None);
    }

    #[test]
    fn every_method_parses_from_its_name() {
        for m in Method::ALL {
            assert_eq!(method_by_name(m.name()), Some(m));
        }
        assert_eq!(method_by_name("EVORA+"), None);
    }

    #[test]
    fn the_selected_point_has_the_lowest_mean_validation_error_first_on_ties() {
        let row = |m: &str, lr: &str, seed: &str, v: &str| {
            [m, lr, "0", "0e0", seed, v].map(String::from).to_vec()
        };
        let runs = CsvFile {
            path: "runs.csv".into(),
            header: ["method", "lr", "kappa", "w_ent", "seed", "val_error"]
                .map(String::from)
                .to_vec(),
            rows: vec![
                // Vanilla: 1e-3 has the best single seed, 1e-4 the best mean.
                row("Vanilla", "1e-3", "0", "0.05"),
                row("Vanilla", "1e-3", "1", "0.50"),
                row("Vanilla", "1e-4", "0", "0.20"),
                row("Vanilla", "1e-4", "1", "0.20"),
                // PI: two points with equal means: the first in the file wins.
                row("PI", "1e-5", "0", "0.30"),
                row("PI", "1e-3", "0", "0.30"),
            ],
        };
        let sel = selected_points(&runs).unwrap();
        assert_eq!(sel["Vanilla"], vec![2, 3]);
        assert_eq!(sel["PI"], vec![4]);
        let mut bad = runs.clone();
        bad.rows[0][5] = "x".into();
        assert!(
            selected_points(&bad)
                .unwrap_err()
                .to_string()
                .contains("not a number")
        );
    }

    #[test]
    fn explicit_points_pick_the_grids_own_jobs() {
        let grid = LearningConfig {
            lr: vec![1e-3, 1e-4],
            kappa: vec![0.1, 1.0],
            w_ent: vec![1e-4, 1e-5],
            seeds: 2,
            ..LearningConfig::default()
        };
        let full = jobs(&grid);
        let mut picked = grid.clone();
        picked.points = vec![
            LearningPoint {
                method: "PIETRA".into(),
                lr: 1e-4,
                kappa: Some(1.0),
                w_ent: Some(1e-4),
                schedule: None,
            },
            LearningPoint {
                method: "Vanilla".into(),
                lr: 1e-3,
                kappa: None,
                w_ent: None,
                schedule: None,
            },
        ];
        let some = jobs(&picked);
        // The named methods train only their points; the others keep the whole grid.
        let count = |js: &[Job], m: &str| js.iter().filter(|j| j.method.name() == m).count();
        assert_eq!(count(&some, "PIETRA"), 2);
        assert_eq!(count(&some, "Vanilla"), 2);
        assert_eq!(count(&some, "EVORA"), count(&full, "EVORA"));
        // Every picked job is one of the grid's, with the same key (hence the same stream).
        for j in &some {
            assert!(full.iter().any(|f| f.key() == j.key()), "{}", j.key());
        }
        let keys: Vec<String> = some
            .iter()
            .filter(|j| j.method.name() == "PIETRA")
            .map(Job::key)
            .collect();
        assert_eq!(
            keys,
            ["PIETRA_lr1e-4_k1_e1e-4_s0", "PIETRA_lr1e-4_k1_e1e-4_s1"]
        );
    }

    #[test]
    fn schedules_multiply_the_evidential_jobs_and_keep_the_joint_keys() {
        use crate::method::Schedule;
        let joint = LearningConfig {
            methods: vec!["PIETRA".into(), "PI".into()],
            seeds: 2,
            ..LearningConfig::default()
        };
        let mut swept = joint.clone();
        swept.schedules = vec![
            "joint".into(),
            "heads_first".into(),
            "heads_first_whitened".into(),
        ];
        let (a, b) = (jobs(&joint), jobs(&swept));
        let of = |js: &[Job], m: Method| js.iter().filter(|j| j.method == m).count();
        assert_eq!(of(&b, Method::Pietra), 3 * of(&a, Method::Pietra));
        assert_eq!(
            of(&b, Method::Pi),
            of(&a, Method::Pi),
            "PI has one schedule"
        );
        assert!(
            b.iter()
                .all(|j| j.method == Method::Pietra || j.schedule == Schedule::Joint)
        );
        // The joint jobs are the ones a run without schedules has, keys and all.
        let joint_keys: Vec<String> = b
            .iter()
            .filter(|j| j.schedule == Schedule::Joint)
            .map(Job::key)
            .collect();
        assert_eq!(joint_keys, a.iter().map(Job::key).collect::<Vec<_>>());
        let whitened = b
            .iter()
            .find(|j| j.schedule == Schedule::HeadsFirstWhitened)
            .unwrap();
        assert_eq!(whitened.key(), "PIETRA_lr1e-4_k0.1_e1e-4_s0_hfw");
        // A point that names its schedule trains that schedule only.
        swept.points = vec![LearningPoint {
            method: "PIETRA".into(),
            lr: 1e-3,
            kappa: Some(0.5),
            w_ent: Some(1e-5),
            schedule: Some("heads_first".into()),
        }];
        let keys: Vec<String> = jobs(&swept)
            .iter()
            .filter(|j| j.method == Method::Pietra)
            .map(Job::key)
            .collect();
        assert_eq!(
            keys,
            [
                "PIETRA_lr1e-3_k0.5_e1e-5_s0_hf",
                "PIETRA_lr1e-3_k0.5_e1e-5_s1_hf"
            ]
        );
    }
}
