//! The navigation benchmark's ceiling, the "Oracle" reference: the best traversability
//! knowledge the harness can give a planner. It is the plain network (Vanilla's architecture,
//! loss and learning rate) trained on the dataset's trials on the training maps *and on the test
//! maps themselves*, ID and OOD alike, early-stopped on the validation maps' samples (all of
//! them). It has seen the terrain it drives on, so what it cannot avoid is what the four
//! traversability parameters and the planner cannot express. Domain code only: the stage
//! caches the trained network (`navigation/oracle/<key>.bin`).

use crate::bins::ParamBins;
use crate::config::{LearningConfig, Split};
use crate::dataset::Dataset;
use crate::learn::{Job, jobs, net_config, train_config};
use crate::prior::PhysicsPrior;
use crate::rng::{self, Stage};
use crate::train::{Method, Prepared, Trained, train};

/// The oracle's training job: the Vanilla run navigation plans with (`vanilla`, its key from
/// `learning/runs.csv`) where the run folder has one and it is one of the scenario's jobs, else
/// the first Vanilla job of the scenario's `[learning]` grid or points.
pub fn oracle_job(l: &LearningConfig, vanilla: Option<&str>) -> Job {
    let only = LearningConfig {
        methods: vec![Method::Vanilla.name().to_string()],
        ..l.clone()
    };
    let all = jobs(&only);
    vanilla
        .and_then(|k| all.iter().find(|j| j.key() == k))
        .or(all.first())
        .cloned()
        .unwrap_or(Job {
            method: Method::Vanilla,
            lr: l.lr.first().copied().unwrap_or(1e-3),
            kappa: 0.0,
            w_ent: 0.0,
            seed: 0,
            schedule: crate::method::Schedule::Joint,
        })
}

/// The oracle's model key (its file's name and the `model` column of its trials).
pub fn oracle_key(job: &Job) -> String {
    format!("oracle-{}", job.key())
}

/// The oracle's data: training on every sample of the training and the test maps (ID and
/// OOD), validation on every sample of the validation maps, no test split; the features are
/// normalised with its own training samples.
pub fn oracle_data(d: &Dataset, bins: &ParamBins, phys: &PhysicsPrior) -> Prepared {
    let n = d.samples.len();
    let train: Vec<usize> = (0..n).filter(|&i| d.split[i] != Split::Val).collect();
    let val: Vec<usize> = (0..n).filter(|&i| d.split[i] == Split::Val).collect();
    Prepared::with_splits(d, bins, phys, [train, val, Vec::new()])
}

/// Trains the oracle of `job` on `data` ([`oracle_data`]) with the `[learning]` settings `l`,
/// from its own random stream of the scenario's `seed`.
pub fn train_oracle(l: &LearningConfig, seed: u64, job: &Job, data: &Prepared) -> Trained {
    let key = crate::config::fnv1a64(oracle_key(job).as_bytes());
    let mut r = rng::stream(seed, Stage::Oracle, key);
    train(
        Method::Vanilla,
        &train_config(l, job),
        &net_config(l, data),
        data,
        &mut r,
    )
}
