//! One closed-loop trial as data: what it is ([`Trial`], its start-goal [`Pair`]), what it gave
//! ([`TrialResult`]) and its file (`navigation/trials/<key>.bin`). Shared by the navigation
//! stage, the arena report and the recordings, so none of them depends on another for it.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::plan::PlanStep;
use crate::sim::EndReason;
use crate::storage::{Container, Data};

use super::stuck::StuckCause;

pub(crate) use crate::method::file_stem as slug;

/// One closed-loop trial.
#[derive(Debug, Clone, PartialEq)]
pub struct Trial {
    /// Navigation method (one of [`crate::method::NAV_METHODS`]).
    pub method: String,
    /// Risk tolerance.
    pub alpha: f64,
    /// Map id.
    pub map_id: usize,
    /// Pair index on the map.
    pub pair: usize,
}

impl Trial {
    /// File-name key.
    pub fn key(&self) -> String {
        format!(
            "{}_a{}_m{:03}_p{:02}",
            slug(&self.method),
            self.alpha,
            self.map_id,
            self.pair
        )
    }
}

/// A start and a goal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pair {
    /// Start position.
    pub start: [f64; 2],
    /// Goal position.
    pub goal: [f64; 2],
    /// The car's heading at the start (a scenario task's `yaw_deg`); None: facing the goal. A
    /// trial's result records the ends only (None).
    pub yaw_rad: Option<f64>,
}

impl Pair {
    /// A task from `start` to `goal`, the car starting towards the goal.
    pub fn new(start: [f64; 2], goal: [f64; 2]) -> Pair {
        Pair {
            start,
            goal,
            yaw_rad: None,
        }
    }
}

/// The outcome of one trial.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialResult {
    /// The trial.
    pub trial: Trial,
    /// Key of the model file it planned with (`physics-prior` for the prior).
    pub model_key: String,
    /// Start and goal.
    pub pair: Pair,
    /// How it ended ([`EndReason::Goal`] is a success).
    pub end: EndReason,
    /// Simulated duration (the time to goal of a success).
    pub duration_s: f32,
    /// Distance driven.
    pub path_length_m: f32,
    /// Largest |roll| over the trial.
    pub max_roll_deg: f32,
    /// Largest |pitch|.
    pub max_pitch_deg: f32,
    /// Distance to the goal at the end.
    pub final_distance_m: f32,
    /// Share of replanning steps spent in cells the method flags OOD.
    pub ood_fraction: f32,
    /// The log, one row per replanning step.
    pub log: Vec<PlanStep>,
    /// Why it got stuck (a `stuck` ending only).
    pub stuck: Option<StuckCause>,
}

impl TrialResult {
    /// Whether the car reached the goal within the limits.
    pub fn success(&self) -> bool {
        self.end == EndReason::Goal
    }
}

const LOG_COLS: usize = PlanStep::COLUMNS.len();

pub(crate) fn trial_path(out: &Path, t: &Trial) -> PathBuf {
    out.join("navigation")
        .join("trials")
        .join(format!("{}.bin", t.key()))
}

pub(crate) fn save_trial(path: &Path, r: &TrialResult, fp: u64) -> Result<()> {
    let meta = serde_json::json!({"key": r.trial.key(), "model": r.model_key, "end": r.end.name()});
    let mut c = Container::new("nav-trial", fp, meta);
    c.push("end", 1, 1, Data::U8(vec![r.end as u8]));
    c.push(
        "metrics",
        1,
        10,
        Data::F32(vec![
            r.duration_s,
            r.path_length_m,
            r.max_roll_deg,
            r.max_pitch_deg,
            r.final_distance_m,
            r.ood_fraction,
            r.pair.start[0] as f32,
            r.pair.start[1] as f32,
            r.pair.goal[0] as f32,
            r.pair.goal[1] as f32,
        ]),
    );
    let log: Vec<f32> = r.log.iter().flat_map(|s| s.values()).collect();
    c.push("log", r.log.len(), LOG_COLS, Data::F32(log));
    if let Some(st) = &r.stuck {
        c.push("stuck_cause", 1, 1, Data::U8(vec![st.cause]));
        c.push("stuck", 1, 8, Data::F32(st.values().to_vec()));
    }
    c.write(path)
}

pub(crate) fn load_trial(path: &Path, t: &Trial, model_key: &str, fp: u64) -> Result<TrialResult> {
    let c = Container::read(path, "nav-trial")?;
    if c.fingerprint != fp
        || c.meta["key"] != serde_json::json!(t.key())
        || c.meta["model"] != serde_json::json!(model_key)
    {
        return Err(Error::bad_input(
            path,
            "made by other settings or another model",
        ));
    }
    let end = EndReason::from_code(c.u8s("end", Some(1), 1, path)?[0])
        .ok_or_else(|| Error::bad_input(path, "unknown end code"))?;
    let m = c.f32s("metrics", Some(1), 10, path)?;
    let log = c
        .f32s("log", None, LOG_COLS, path)?
        .chunks_exact(LOG_COLS)
        .map(|r| PlanStep::from_values(r.try_into().expect("rows of LOG_COLS")))
        .collect();
    let stuck = match end {
        EndReason::Stuck => {
            let cause = c.u8s("stuck_cause", Some(1), 1, path)?[0];
            let v: [f32; 8] = c
                .f32s("stuck", Some(1), 8, path)?
                .try_into()
                .expect("shape checked");
            Some(
                StuckCause::from_values(cause, &v)
                    .ok_or_else(|| Error::bad_input(path, "unknown stuck cause"))?,
            )
        }
        _ => None,
    };
    // Through f32 like a fresh result (see `run_trial`), so both print the same.
    Ok(TrialResult {
        trial: t.clone(),
        model_key: model_key.to_string(),
        pair: Pair::new([m[6] as f64, m[7] as f64], [m[8] as f64, m[9] as f64]),
        end,
        duration_s: m[0],
        path_length_m: m[1],
        max_roll_deg: m[2],
        max_pitch_deg: m[3],
        final_distance_m: m[4],
        ood_fraction: m[5],
        log,
        stuck,
    })
}
