//! The navigation benchmark (paper sec. sim_nav_results): on each test map, seeded start-goal
//! pairs; for each method and risk level a CVaR map from the method's selected model (or the
//! physics prior); the multibody car driven by MPPI at 10 Hz until goal, attitude violation,
//! immobilisation, leaving the map or the time limit.
//!
//! Resumable: CVaR maps are cached in `navigation/cvar_maps/`, every finished trial writes
//! `navigation/trials/<key>.bin` atomically, and a re-run skips both. Trials run in parallel,
//! one per rayon task; each trial's MPPI noise comes from its (map, pair), so every method meets
//! the same random numbers on the same task and nothing depends on the thread count.
//!
//! This module is the stage, as plan -> run -> merge: [`Plan::new`] derives everything from the
//! scenario, the run folder and the dataset once (`plan`), [`Plan::run`] goes over the plan's
//! units (sharding, resume, rayon and progress; `run`) and merges reused and fresh results;
//! `domain` computes (pairs, trials, statistics) and `files` persists (selected models,
//! CVaR-map sets, recording paths). Recordings are written by the [`TrialRecorder`] the caller
//! passes (the CLI: Rerun's).

mod domain;
mod files;
pub mod oracle;
mod plan;
mod run;
pub mod stuck;
pub mod trial;

pub use domain::{
    Drive, MapStat, Source, TrialTask, fingerprint, nav_maps, nav_method, nav_source, pairs,
    record_specs, run_trial, trials, user_ood_threshold,
};
pub use files::{SelectedModel, load_selected, recording_path, selected_runs};
pub use plan::{Plan, Terrains};
pub use trial::{Pair, Trial, TrialResult};

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use crate::config::Scenario;
use crate::dataset::{Dataset, Progress};
use crate::error::{Error, Result};
use crate::plan::{CvarMap, PlanTrace};
use crate::shard::Shard;
use crate::terrain::Map;

/// Everything the navigation stage produced, for the report.
pub struct NavOutcome {
    /// Every trial, in trial order.
    pub results: Vec<TrialResult>,
    /// Trials run in this invocation (the rest were reused).
    pub ran: usize,
    /// CVaR map sets computed in this invocation.
    pub maps_built: usize,
    /// CVaR map statistics.
    pub map_stats: Vec<MapStat>,
    /// Recordings written in this invocation.
    pub recordings: Vec<PathBuf>,
    /// Physics steps simulated in this invocation.
    pub physics_steps: u64,
    /// The scenario's navigation methods in the summary's order
    /// ([`Scenario::known_nav_methods`]).
    pub methods: Vec<String>,
}

/// The CVaR maps of navigation method `method` (a built-in one or a user model's `NAME` /
/// `NAME+avoid`) on `terrain` at each of `alphas`, built as the stage builds them from the run
/// folder `out` (its dataset `d`, its fitted physics prior and selected models), and whether
/// the method avoids OOD cells. Nothing is cached or written.
pub fn method_cvar_maps(
    sc: &Scenario,
    out: &Path,
    d: &Dataset,
    method: &str,
    terrain: &Map,
    alphas: &[f64],
) -> Result<(Vec<CvarMap>, bool)> {
    let (source, avoid) = nav_source(&sc.models, method).ok_or_else(|| {
        Error::bad_input(
            &sc.source,
            format!("\"{method}\" is not one of the scenario's navigation methods"),
        )
    })?;
    let prior = plan::Prior::of(sc, d)?;
    let sources = plan::Sources::of(sc, (out, d), &[method.to_string()], (0, &[]), &prior)?;
    let need = BTreeSet::from([source]);
    let builder =
        plan::SetBuilder::new((out, d), Drive::of(sc), (&sources, &prior), (&need, false))?;
    let a32: Vec<f32> = alphas.iter().map(|&a| a as f32).collect();
    Ok((builder.build(source, terrain, &a32)?.maps, avoid))
}

/// The stage's name in `<out>/stages/`.
pub const STAGE: &str = "navigate";

/// The stage's units in their order (what `--shard` partitions): every (CVaR-map source, test
/// map), sources in order and maps in order; each unit is the source's CVaR-map set on the map
/// and every trial that plans on it.
pub fn set_units(sources: &BTreeSet<Source>, maps: &[usize]) -> Vec<(Source, usize)> {
    sources
        .iter()
        .flat_map(|&s| maps.iter().map(move |&m| (s, m)))
        .collect()
}

/// Runs the navigation benchmark of `sc` on the dataset `d` and models in `out`: every unit, or
/// with `shard` only the shard's (unit `i` of [`set_units`] when `shard.owns(i)`: its CVaR maps
/// and trials; no recordings), whose outcome then holds only those. Without a `recorder` no
/// recording is made.
pub fn navigate(
    sc: &Scenario,
    out: &Path,
    d: &Dataset,
    progress: &dyn Progress,
    shard: Option<Shard>,
    recorder: Option<&dyn TrialRecorder>,
) -> Result<NavOutcome> {
    Plan::new(sc, out, d, shard)?.run(progress, recorder)
}

/// What a trial's recording shows.
pub struct Recording<'a> {
    /// The terrain it drove on.
    pub terrain: &'a Map,
    /// The CVaR map it planned on.
    pub cmap: &'a CvarMap,
    /// Its result (poses, planner log).
    pub result: &'a TrialResult,
    /// The planner's sampled rollouts per step.
    pub traces: &'a [PlanTrace],
    /// The goal radius.
    pub goal_radius_m: f64,
    /// What the recording is tied to (its checksum sidecar): the trial, its source's
    /// fingerprint and the number of rollouts drawn.
    pub tie: u64,
}

/// Writes trial recordings (the CLI passes Rerun's, `report::rerun::NavigationRecorder`).
pub trait TrialRecorder: Sync {
    /// Writes the recording `rec` at `path` with its checksum sidecar.
    fn record(&self, path: &Path, rec: &Recording<'_>) -> Result<()>;
}

#[cfg(test)]
mod tests {
    use super::trial::{load_trial, save_trial};
    use super::*;
    use crate::config::{NAV_METHODS, Scenario, Split};
    use crate::dataset::FeatureLayout;
    use crate::sim::EndReason;
    use crate::train::Method;

    fn scenario(extra: &str) -> Scenario {
        Scenario::parse(
            &format!("[scenario]\nname = \"t\"\nseed = 3\n{extra}"),
            "test.toml",
        )
        .unwrap()
    }

    #[test]
    fn pairs_are_seeded_in_bounds_and_the_set_distance_apart() {
        let sc = scenario("");
        let map = Map::flat(4, Split::Test, 251, 251, 0.2); // 50 m
        let layout = FeatureLayout::new(&sc.dataset, &sc.vehicle);
        let drive = Drive::of(&sc);
        let p = pairs(&drive, &map, &layout, 0.05).unwrap();
        assert_eq!(p.len(), 10);
        for q in &p {
            let d = (q.goal[0] - q.start[0]).hypot(q.goal[1] - q.start[1]);
            assert!((d - 40.0).abs() < 1e-9, "{d}");
            for v in [q.start, q.goal] {
                assert!(v.iter().all(|&c| (5.0..=45.0).contains(&c)), "{v:?}");
            }
        }
        assert_eq!(p, pairs(&drive, &map, &layout, 0.05).unwrap());
        let other = Map {
            id: 5,
            ..map.clone()
        };
        assert_ne!(p, pairs(&drive, &other, &layout, 0.05).unwrap());
        // A map too small for 40 m pairs is a clear configuration error.
        let small = Map::flat(4, Split::Test, 101, 101, 0.2); // 20 m
        let e = pairs(&drive, &small, &layout, 0.05)
            .unwrap_err()
            .to_string();
        assert!(e.contains("navigation.pair_distance_m"), "{e}");
        // Ends avoid rough ground: 1 m blocks of 0.3 m everywhere except a band y = 20..30 m.
        let mut rough = map.clone();
        for iy in 0..251 {
            for ix in 0..251 {
                let y = iy as f64 * 0.2;
                if !(20.0..=30.0).contains(&y) {
                    rough.elevation_m[iy * 251 + ix] =
                        if (ix / 5 + iy / 5) % 2 == 0 { 0.3 } else { 0.0 };
                }
            }
        }
        for q in pairs(&drive, &rough, &layout, 0.05).unwrap() {
            for v in [q.start, q.goal] {
                assert!(
                    (20.0..=30.0).contains(&v[1]),
                    "an end on rough ground: {v:?}"
                );
            }
        }
    }

    #[test]
    fn a_trial_is_deterministic_and_its_file_round_trips() {
        let sc = scenario("[navigation]\npair_distance_m = 12.0\ntime_limit_s = 30.0\n");
        let terrain = Map::flat(0, Split::Test, 121, 121, 0.2); // 24 m
        let cmap = CvarMap::uniform(24, 24, 1.0, 13, [0.9, 0.9, 0.02, 0.02]);
        let pair = Pair::new([6.0, 6.0], [15.0, 14.0]);
        let t = Trial {
            method: "Physics prior".into(),
            alpha: 0.4,
            map_id: 0,
            pair: 0,
        };
        let task = TrialTask {
            trial: &t,
            terrain: &terrain,
            cmap: &cmap,
            pair,
            avoid: false,
            model_key: "physics-prior",
            layout: &FeatureLayout::new(&sc.dataset, &sc.vehicle),
        };
        let drive = Drive::of(&sc);
        let (a, traces) = run_trial(&drive, &task, 4);
        let (b, _) = run_trial(&drive, &task, 0);
        assert_eq!(a, b, "tracing or a second run changed the trial");
        assert_eq!(a.end, EndReason::Goal, "{a:?}");
        assert!(a.final_distance_m <= 2.0 + 0.1);
        // 12 m to the goal, 10 m to its 2 m radius, at up to 1 m/s from standstill.
        assert!(
            a.duration_s > 10.0 && a.duration_s < 30.0,
            "{}",
            a.duration_s
        );
        assert_eq!(traces.len(), a.log.len());
        assert!(
            traces
                .iter()
                .all(|t| t.samples.len() == 4 && !t.plan.is_empty())
        );
        // Another pair index changes the noise stream (so the log).
        let t2 = Trial {
            pair: 1,
            ..t.clone()
        };
        let (c, _) = run_trial(&drive, &TrialTask { trial: &t2, ..task }, 0);
        assert_ne!(a.log, c.log);

        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.bin");
        save_trial(&p, &a, 42).unwrap();
        assert_eq!(load_trial(&p, &t, "physics-prior", 42).unwrap(), a);
        assert!(load_trial(&p, &t, "physics-prior", 43).is_err());
        assert!(load_trial(&p, &t, "another-model", 42).is_err());
        assert!(load_trial(&p, &t2, "physics-prior", 42).is_err());
    }

    #[test]
    fn the_selected_run_is_the_best_point_then_the_best_seed() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir_all(dir.path().join("learning")).unwrap();
        std::fs::write(
            dir.path().join("learning/runs.csv"),
            "method,lr,kappa,w_ent,seed,val_error\n\
             PIETRA,1e-4,0.1,1e-4,0,0.50\nPIETRA,1e-4,0.1,1e-4,1,0.30\n\
             PIETRA,1e-3,0.1,1e-4,0,0.35\nPIETRA,1e-3,0.1,1e-4,1,0.36\n\
             PI,1e-4,0.1,0e0,0,0.2\nPI,1e-4,0.1,0e0,1,0.2\n",
        )
        .unwrap();
        let s = selected_runs(dir.path()).unwrap();
        // PIETRA: point 1e-3 has mean 0.355 < 0.40; within it seed 0. PI: a tie picks seed 0.
        assert_eq!(s[&Method::Pietra], "PIETRA_lr1e-3_k0.1_e1e-4_s0");
        assert_eq!(s[&Method::Pi], "PI_lr1e-4_k0.1_e0e0_s0");
        assert!(!s.contains_key(&Method::Evora));
    }

    #[test]
    fn method_names_map_to_models_and_avoidance() {
        for m in NAV_METHODS {
            assert!(nav_method(m).is_some(), "{m}");
        }
        assert_eq!(
            nav_method("EVORA"),
            Some((Source::Model(Method::Evora), true))
        );
        assert_eq!(
            nav_method("PIETRA+avoid"),
            Some((Source::Model(Method::Pietra), true))
        );
        assert_eq!(nav_method("Physics prior"), Some((Source::Physics, false)));
        assert_eq!(nav_method("Uniform prior"), Some((Source::Uniform, false)));
        assert_eq!(nav_method("Magic"), None);
    }
}
