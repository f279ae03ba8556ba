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
//! This module is the stage: sharding, resume, rayon and progress; `domain` computes (pairs,
//! trials, statistics) and `files` persists (selected models, CVaR-map sets, recording paths).
//! Recordings are written by the [`TrialRecorder`] the caller passes (the CLI: Rerun's).

mod domain;
mod files;

use domain::*;
pub use domain::{
    Drive, MapStat, Source, TrialTask, fingerprint, nav_maps, nav_method, nav_source, pairs,
    record_specs, run_trial, trials, user_ood_threshold,
};
use files::*;
pub use files::{SelectedModel, load_selected, recording_path, selected_runs};

use rayon::prelude::*;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use crate::config::{NavigationConfig, PriorConfig, RecordSpec, Scenario};
use crate::dataset::{Dataset, FeatureLayout, Progress, load_map};
use crate::error::{Error, Result};
use crate::plan::{CvarMap, MapModel, PlanTrace, cvar_maps, map_inputs, maps_from_pmfs};
use crate::prior::{ParamBins, PhysicsPrior, fit_prior};
use crate::terrain::Map;
use crate::train::Method;

use crate::bench::learning::{self, model_file};
pub use crate::bench::trial::{Pair, Trial, TrialResult};
use crate::bench::trial::{load_trial, save_trial, trial_path};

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

/// The navigation maps of `sc` and their start-goal pairs (a cheap check that the pairs can
/// be drawn, which `pietra run` makes before training anything).
#[allow(clippy::type_complexity)]
pub fn maps_and_pairs(
    sc: &Scenario,
    out: &Path,
    d: &Dataset,
) -> Result<(BTreeMap<usize, Map>, BTreeMap<usize, Vec<Pair>>)> {
    let terrains: BTreeMap<usize, Map> = scenario_nav_maps(sc, d)?
        .iter()
        .map(|&id| Ok((id, load_map(out, id, Some(d.index.fingerprint))?)))
        .collect::<Result<_>>()?;
    let drive = Drive::of(sc);
    let pair_sets = terrains
        .iter()
        .map(|(&id, m)| {
            let p = pairs(&drive, m, &d.index.layout, d.index.tau_unevenness_m);
            Ok((id, p.map_err(|e| e.in_file(&sc.source))?))
        })
        .collect::<Result<_>>()?;
    Ok((terrains, pair_sets))
}

/// The navigation maps of `sc` on `d` ([`nav_maps`]).
fn scenario_nav_maps(sc: &Scenario, d: &Dataset) -> Result<Vec<usize>> {
    nav_maps(sc.navigation.maps, d).map_err(|e| e.in_file(&sc.source))
}

/// Which model each CVaR-map source plans with (its run key) and the fingerprint of its files:
/// the stage's `fp` with the model file's checksum in it, so a source's CVaR maps, trials and
/// recordings are tied to its model's content.
#[allow(clippy::type_complexity)]
fn source_keys(
    sc: &Scenario,
    out: &Path,
    fp: u64,
) -> Result<(
    BTreeSet<Source>,
    BTreeMap<Source, String>,
    BTreeMap<Source, u64>,
)> {
    let n = &sc.navigation;
    // Which model each source uses.
    let sources: BTreeSet<Source> = n
        .methods
        .iter()
        .filter_map(|m| nav_source(&sc.models, m).map(|x| x.0))
        .collect();
    let runs = if sources.iter().any(|s| matches!(s, Source::Model(_))) {
        selected_runs(out)?
    } else {
        BTreeMap::new()
    };
    let mut keys: BTreeMap<Source, String> = BTreeMap::new();
    for &s in &sources {
        keys.insert(s, source_key(sc, out, &runs, s)?);
    }
    // Each source's files are tied to its model's content: the model file's checksum (which
    // also verifies it) enters the fingerprint of its CVaR maps and trials.
    let mut fps: BTreeMap<Source, u64> = BTreeMap::new();
    for (&s, key) in &keys {
        let sum = match s {
            Source::Model(_) => crate::storage::file_checksum(&model_file(out, key), "model")
                .map_err(|e| match e {
                    Error::BadInput { path, reason } => Error::BadInput {
                        path,
                        reason: format!("{reason} (run `pietra learn` to retrain it)"),
                    },
                    other => other,
                })?,
            Source::User(i) => crate::external::files::onnx_checksum(sc, i)?,
            _ => 0,
        };
        fps.insert(s, fp ^ sum.rotate_left(29));
    }
    Ok((sources, keys, fps))
}

/// The model key of source `s`: a learned method's selected run in `runs`
/// ([`selected_runs`] of `out`), a user model's name, or a prior's name.
fn source_key(
    sc: &Scenario,
    out: &Path,
    runs: &BTreeMap<Method, String>,
    s: Source,
) -> Result<String> {
    Ok(match s {
        Source::Physics => "physics-prior".to_string(),
        Source::Uniform => "uniform-prior".to_string(),
        Source::User(i) => format!("onnx:{}", sc.models[i].name),
        Source::Model(m) => runs.get(&m).cloned().ok_or_else(|| {
            Error::bad_input(
                out.join("learning").join("runs.csv"),
                format!(
                    "has no run of {} (navigation.methods needs it: add it to learning.methods)",
                    m.name()
                ),
            )
        })?,
    })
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
    let prior = fit_prior(sc, d)?.prior;
    let learn_fp = learning::fingerprint_with(sc.scenario.seed, &sc.learning, d, &prior);
    let runs = match source {
        Source::Model(_) => selected_runs(out)?,
        _ => BTreeMap::new(),
    };
    let keys = BTreeMap::from([(source, source_key(sc, out, &runs, source)?)]);
    let phys = PhysicsPrior::new(&prior, ParamBins::from_config(&sc.dataset));
    let need = BTreeSet::from([source]);
    let builder = SetBuilder::new(sc, out, d, &need, &keys, (&phys, learn_fp))?;
    let a32: Vec<f32> = alphas.iter().map(|&a| a as f32).collect();
    Ok((builder.build(source, terrain, &a32)?.maps, avoid))
}

/// Every (source, map) CVaR map set: the cached file when it verifies, else built from the
/// selected model (or a prior) and written; returns the combinations, their sets and how many
/// were built.
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
fn cvar_map_sets(
    sc: &Scenario,
    out: &Path,
    d: &Dataset,
    maps: &[usize],
    sources: &BTreeSet<Source>,
    (keys, fps): (&BTreeMap<Source, String>, &BTreeMap<Source, u64>),
    terrains: &BTreeMap<usize, Map>,
    (prior, learn_fp): (&PriorConfig, u64),
    progress: &dyn Progress,
    shard: Option<crate::shard::Shard>,
) -> Result<(Vec<(Source, usize)>, Vec<MapSet>, usize)> {
    let n = &sc.navigation;
    // CVaR maps: cached, else computed from the selected model (all of them, for the stats).
    let bins = ParamBins::from_config(&sc.dataset);
    let phys = PhysicsPrior::new(prior, bins);
    let alphas32: Vec<f32> = n.alphas.iter().map(|&a| a as f32).collect();
    let combos: Vec<(Source, usize)> = set_units(sources, maps)
        .into_iter()
        .enumerate()
        .filter(|(i, _)| shard.is_none_or(|s| s.owns(*i)))
        .map(|(_, c)| c)
        .collect();
    let cached: Vec<Option<MapSet>> = combos
        .par_iter()
        .map(|&(s, m)| {
            let path = cvar_path(out, &s.label(&sc.models), m);
            match load_mapset(&path, &keys[&s], n.alphas.len(), n.cell_m, fps[&s]) {
                Ok(set) => Some(set),
                Err(e) => {
                    if path.exists() {
                        progress.note(&format!("redone: {e}; building the CVaR maps again"));
                    }
                    None
                }
            }
        })
        .collect();
    let need: BTreeSet<Source> = combos
        .iter()
        .zip(&cached)
        .filter(|(_, c)| c.is_none())
        .map(|((s, _), _)| *s)
        .collect();
    let builder = SetBuilder::new(sc, out, d, &need, keys, (&phys, learn_fp))?;
    let missing = cached.iter().filter(|c| c.is_none()).count();
    progress.begin("cvar maps", missing as u64);
    let sets: Vec<MapSet> = combos
        .par_iter()
        .zip(cached)
        .map(|(&(s, m), c)| -> Result<MapSet> {
            if let Some(c) = c {
                return Ok(c);
            }
            crate::interrupt::check()?;
            let set = builder.build(s, &terrains[&m], &alphas32)?;
            crate::interrupt::check()?;
            save_mapset(
                &cvar_path(out, &s.label(&sc.models), m),
                &set,
                &keys[&s],
                &n.alphas,
                fps[&s],
            )?;
            progress.advance("cvar maps", 1);
            Ok(set)
        })
        .collect::<Result<_>>()?;
    progress.end("cvar maps");
    Ok((combos, sets, missing))
}

/// What the CVaR-map sets still to build need: the selected models of the learned methods,
/// the user models (with their OOD thresholds) and the physics prior.
struct SetBuilder<'a> {
    vehicle: &'a crate::config::VehicleConfig,
    grid: (f64, usize),
    models: BTreeMap<Method, SelectedModel>,
    users: BTreeMap<usize, (crate::external::files::LoadedModel, Option<f64>)>,
    phys: &'a PhysicsPrior,
    layout: &'a FeatureLayout,
    identity: (Vec<f32>, Vec<f32>),
}

impl<'a> SetBuilder<'a> {
    fn new(
        sc: &'a Scenario,
        out: &Path,
        d: &'a Dataset,
        need: &BTreeSet<Source>,
        keys: &BTreeMap<Source, String>,
        (phys, learn_fp): (&'a PhysicsPrior, u64),
    ) -> Result<SetBuilder<'a>> {
        let layout = &d.index.layout;
        let mut b = SetBuilder {
            vehicle: &sc.vehicle,
            grid: (sc.navigation.cell_m, sc.navigation.n_yaw),
            models: BTreeMap::new(),
            users: BTreeMap::new(),
            phys,
            layout,
            identity: (vec![0.0f32; layout.len()], vec![1.0f32; layout.len()]),
        };
        for &s in need {
            match s {
                Source::Model(m) => {
                    b.models.insert(m, load_selected(out, &keys[&s], learn_fp)?);
                }
                Source::User(i) => {
                    let shape = learning::feature_shape(d, phys.n_bins());
                    let m = crate::external::files::load_user_model(sc, i, shape)?;
                    let th = match m.cfg.kind {
                        crate::config::ModelKind::Evidential => {
                            Some(user_ood_threshold(&m.model, d, phys)?)
                        }
                        crate::config::ModelKind::Pmf => None,
                    };
                    b.users.insert(i, (m, th));
                }
                Source::Physics | Source::Uniform => {}
            }
        }
        Ok(b)
    }

    /// The CVaR maps of source `s` on `terrain`, one per risk level.
    fn build(&self, s: Source, terrain: &Map, alphas: &[f32]) -> Result<MapSet> {
        if let Source::User(i) = s {
            let (m, th) = &self.users[&i];
            let inputs = map_inputs(
                terrain,
                self.layout,
                self.vehicle,
                self.phys,
                self.grid,
                &self.identity,
            );
            let p = m.model.predict(&inputs.x, &inputs.prior)?;
            let ood = th.map(|t| (t, p.log_evidence.as_slice()));
            return Ok(MapSet {
                maps: maps_from_pmfs(inputs.grid, &p.pmf, self.phys, alphas, ood),
            });
        }
        let sel = match s {
            Source::Model(m) => Some(&self.models[&m]),
            _ => None,
        };
        let mm = MapModel {
            trained: sel.map(|x| &x.trained),
            uniform: s == Source::Uniform,
            norm: sel.map_or(&self.identity, |x| &x.norm),
            ood_log_q: sel
                .filter(|x| x.trained.method.evidential())
                .map(|x| x.trained.min_train_log_q),
        };
        Ok(MapSet {
            maps: cvar_maps(
                terrain,
                &mm,
                self.layout,
                self.vehicle,
                self.phys,
                self.grid.0,
                self.grid.1,
                alphas,
            ),
        })
    }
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

/// Runs the navigation benchmark of `sc` on the dataset and models in `out`: every unit, or
/// with `shard` only the shard's (unit `i` of [`set_units`] when `shard.owns(i)`: its CVaR maps
/// and trials; no recordings), whose outcome then holds only those. Without a `recorder` no
/// recording is made.
pub fn navigate(
    sc: &Scenario,
    out: &Path,
    d: &Dataset,
    progress: &dyn Progress,
    shard: Option<crate::shard::Shard>,
    recorder: Option<&dyn TrialRecorder>,
) -> Result<NavOutcome> {
    let n = &sc.navigation;
    let maps = scenario_nav_maps(sc, d)?;
    // The physics prior of the learning stage (fitted where `[prior] fit` fits), for the
    // physics-prior source and the posteriors of the physics-prior models.
    let prior = fit_prior(sc, d)?.prior;
    let seed = sc.scenario.seed;
    let fp = fingerprint(n, learning::prior_fingerprint(seed, d, &prior));
    let learn_fp = learning::fingerprint_with(seed, &sc.learning, d, &prior);
    let known = sc.known_nav_methods();
    let specs = record_specs(n, &known, &maps);
    check_record_maps(sc, &specs, &maps)?;
    let (sources, keys, fps) = source_keys(sc, out, fp)?;
    let src = Sources::new(sc, (&keys, &fps), &sources, &maps);
    let all: Vec<Trial> = trials(n, &known, &maps)
        .into_iter()
        .filter(|t| shard.is_none_or(|s| s.owns(src.unit_of(t))))
        .collect();
    crate::shard::begin(out, STAGE, &sc.scenario.name, fp, shard)?;
    let (loaded, todo) = trials_to_run(out, (fp, shard), &all, &src, progress)?;
    let to_record = match (recorder, shard) {
        (Some(_), None) => recordings_to_make(out, &specs, &src, n.record_rollouts, progress),
        _ => Vec::new(),
    };
    let (terrains, pair_sets) = maps_and_pairs(sc, out, d)?;
    let (combos, sets, missing) = cvar_map_sets(
        sc,
        out,
        d,
        &maps,
        &sources,
        (&keys, &fps),
        &terrains,
        (&prior, learn_fp),
        progress,
        shard,
    )?;
    let stats = all_map_stats(sc, &combos, &sets);
    let world = World {
        terrains: &terrains,
        pair_sets: &pair_sets,
        combos: &combos,
        sets: &sets,
    };
    let drive = Drive::of(sc);
    let (fresh, physics_steps) = run_todo(
        &drive,
        out,
        (&all, &todo),
        (&to_record, recorder),
        &world,
        &src,
        progress,
    )?;
    let ran = fresh.len();
    let results = merged(loaded, fresh);
    if let Some(rec) = recorder {
        let not_run: Vec<&Trial> = to_record
            .iter()
            .filter(|r| !todo.iter().any(|&i| all[i] == **r))
            .collect();
        record_not_run(&drive, out, &not_run, (&world, &src), &results, rec)?;
    }
    let recordings = to_record.iter().map(|t| recording_path(out, t)).collect();

    Ok(NavOutcome {
        results,
        ran,
        maps_built: missing,
        map_stats: stats,
        recordings,
        physics_steps,
        methods: known,
    })
}

/// The trials' results in trial order: those loaded from disk, with the ones run now (by
/// index) in their empty places.
fn merged(
    mut loaded: Vec<Option<TrialResult>>,
    fresh: Vec<(usize, TrialResult)>,
) -> Vec<TrialResult> {
    for (i, r) in fresh {
        loaded[i] = Some(r);
    }
    loaded.into_iter().flatten().collect()
}

/// What every (source, map) set of CVaR maps says (`cvar_maps.csv`).
fn all_map_stats(sc: &Scenario, combos: &[(Source, usize)], sets: &[MapSet]) -> Vec<MapStat> {
    let n = &sc.navigation;
    let limit = n.attitude_limit_deg.to_radians() as f32;
    combos
        .iter()
        .zip(sets)
        .flat_map(|((s, m), set)| map_stats(s.label(&sc.models), *m, set, &n.alphas, limit))
        .collect()
}

/// Which CVaR-map source, model key and fingerprint each trial has, and the stage's units.
struct Sources<'a> {
    models: &'a [crate::config::ModelConfig],
    keys: &'a BTreeMap<Source, String>,
    fps: &'a BTreeMap<Source, u64>,
    units: Vec<(Source, usize)>,
}

impl<'a> Sources<'a> {
    fn new(
        sc: &'a Scenario,
        (keys, fps): (&'a BTreeMap<Source, String>, &'a BTreeMap<Source, u64>),
        sources: &BTreeSet<Source>,
        maps: &[usize],
    ) -> Sources<'a> {
        Sources {
            models: &sc.models,
            keys,
            fps,
            units: set_units(sources, maps),
        }
    }
    fn source_of(&self, t: &Trial) -> Source {
        self.nav_of(t).0
    }
    /// The trial's CVaR-map source and whether its planner avoids OOD cells.
    fn nav_of(&self, t: &Trial) -> (Source, bool) {
        nav_source(self.models, &t.method).unwrap_or((Source::Physics, false))
    }
    fn key_of(&self, t: &Trial) -> &str {
        &self.keys[&self.source_of(t)]
    }
    fn fp_of(&self, t: &Trial) -> u64 {
        self.fps[&self.source_of(t)]
    }
    /// The unit (`--shard`'s partition) a trial belongs to.
    fn unit_of(&self, t: &Trial) -> usize {
        self.units
            .iter()
            .position(|u| *u == (self.source_of(t), t.map_id))
            .expect("every trial's source and map are a unit")
    }
}

/// The terrains, start-goal pairs and CVaR map sets the trials run on.
struct World<'a> {
    terrains: &'a BTreeMap<usize, Map>,
    pair_sets: &'a BTreeMap<usize, Vec<Pair>>,
    combos: &'a [(Source, usize)],
    sets: &'a [MapSet],
}

impl World<'_> {
    /// The CVaR map a trial plans on (its source's on its map, at its alpha).
    fn cvar_map(&self, alphas: &[f64], s: Source, t: &Trial) -> &CvarMap {
        let i = self
            .combos
            .iter()
            .position(|c| *c == (s, t.map_id))
            .expect("every trial's source and map have a CVaR map set");
        let a = alphas
            .iter()
            .position(|&a| a == t.alpha)
            .expect("trial alphas come from the scenario");
        &self.sets[i].maps[a]
    }

    /// Trial `t`'s task under the navigation settings `n`.
    fn task<'b>(&'b self, n: &NavigationConfig, t: &'b Trial, src: &'b Sources) -> TrialTask<'b> {
        let (source, avoid) = src.nav_of(t);
        TrialTask {
            trial: t,
            terrain: &self.terrains[&t.map_id],
            cmap: self.cvar_map(&n.alphas, source, t),
            pair: self.pair_sets[&t.map_id][t.pair],
            avoid,
            model_key: src.key_of(t),
        }
    }

    /// What a recording of trial `t` needs.
    fn record_job<'b>(
        &'b self,
        n: &NavigationConfig,
        t: &'b Trial,
        src: &'b Sources,
    ) -> RecordJob<'b> {
        RecordJob {
            task: self.task(n, t, src),
            tie: recording_tie(t, src.fp_of(t), n.record_rollouts),
        }
    }
}

/// Every recording spec names one of the navigation maps.
fn check_record_maps(sc: &Scenario, specs: &[RecordSpec], maps: &[usize]) -> Result<()> {
    for (i, r) in specs.iter().enumerate() {
        if !maps.contains(&r.map) {
            return Err(Error::config(
                sc.source.display().to_string(),
                format!("navigation.record[{i}]"),
                format!("map {} is not one of the navigation maps {maps:?}", r.map),
            ));
        }
    }
    Ok(())
}

/// Of this invocation's trials `all`: those already done in `out` (None for the others) and the
/// indices of those to run. The unsharded run of a sharded stage refuses the shards' gaps; then
/// a note for each trial whose file did not verify (it is run again).
fn trials_to_run(
    out: &Path,
    (fp, shard): (u64, Option<crate::shard::Shard>),
    all: &[Trial],
    src: &Sources,
    progress: &dyn Progress,
) -> Result<(Vec<Option<TrialResult>>, Vec<usize>)> {
    let (loaded, redone) = finished_trials(out, all, src);
    let todo: Vec<usize> = (0..all.len()).filter(|&i| loaded[i].is_none()).collect();
    if shard.is_none() {
        refuse_sharded_gaps(out, fp, all, &todo, src)?;
    }
    // Only now: a trial the shards must redo is not run here.
    for note in &redone {
        progress.note(note);
    }
    Ok((loaded, todo))
}

/// Recordings of chosen trials that were not run now: each trial again with tracing
/// (deterministic: it must match its stored result in `results`).
fn record_not_run(
    drive: &Drive,
    out: &Path,
    not_run: &[&Trial],
    (world, src): (&World, &Sources),
    results: &[TrialResult],
    rec: &dyn TrialRecorder,
) -> Result<()> {
    let jobs: Vec<RecordJob<'_>> = not_run
        .iter()
        .map(|t| world.record_job(drive.navigation, t, src))
        .collect();
    record_trials(drive, out, &jobs, results, rec)
}

/// The trials already done in `out` (their files verify), None for the others; and a note for
/// each trial whose file exists but does not verify (it is run again).
fn finished_trials(
    out: &Path,
    all: &[Trial],
    src: &Sources,
) -> (Vec<Option<TrialResult>>, Vec<String>) {
    let checked: Vec<(Option<TrialResult>, Option<String>)> = all
        .par_iter()
        .map(|t| {
            let path = trial_path(out, t);
            match load_trial(&path, t, src.key_of(t), src.fp_of(t)) {
                Ok(r) => (Some(r), None),
                Err(e) => {
                    let note = path
                        .exists()
                        .then(|| format!("redone: {e}; running trial {} again", t.key()));
                    (None, note)
                }
            }
        })
        .collect();
    let notes = checked.iter().filter_map(|(_, n)| n.clone()).collect();
    (checked.into_iter().map(|(r, _)| r).collect(), notes)
}

/// The unsharded run of a sharded stage refuses to run the shards' missing trials itself.
fn refuse_sharded_gaps(
    out: &Path,
    fp: u64,
    all: &[Trial],
    todo: &[usize],
    src: &Sources,
) -> Result<()> {
    let Some(n) = crate::shard::sharded(out, STAGE, fp).filter(|_| !todo.is_empty()) else {
        return Ok(());
    };
    let missing: Vec<(usize, String)> = todo
        .iter()
        .map(|&i| (src.unit_of(&all[i]), all[i].key()))
        .collect();
    Err(crate::shard::missing_error(
        out,
        STAGE,
        "trials",
        all.len(),
        &missing,
        n,
        &format!(
            "run those `navigate --shard K/{n}` again, or remove {} to run them here",
            crate::shard::record_path(out, STAGE).display()
        ),
    ))
}

/// The chosen trials whose recordings are missing or do not verify.
fn recordings_to_make(
    out: &Path,
    specs: &[RecordSpec],
    src: &Sources,
    record_rollouts: usize,
    progress: &dyn Progress,
) -> Vec<Trial> {
    specs
        .iter()
        .map(|r| Trial {
            method: r.method.clone(),
            alpha: r.alpha,
            map_id: r.map,
            pair: r.pair,
        })
        // A recording is kept only when it matches its checksum sidecar and was made from this
        // trial.
        .filter(|t| {
            let path = recording_path(out, t);
            match crate::storage::verify_sidecar(
                &path,
                recording_tie(t, src.fp_of(t), record_rollouts),
            ) {
                Ok(()) => false,
                Err(e) => {
                    if path.exists() {
                        progress.note(&format!("redone: {e}; recording it again"));
                    }
                    true
                }
            }
        })
        .collect()
}

/// Runs the trials `todo` of `all`, one per rayon task, each written as it finishes; a trial to
/// record is traced and recorded as it runs (tracing only observes). Returns the new results by
/// index and the physics steps they took.
fn run_todo(
    drive: &Drive,
    out: &Path,
    (all, todo): (&[Trial], &[usize]),
    (to_record, recorder): (&[Trial], Option<&dyn TrialRecorder>),
    world: &World,
    src: &Sources,
    progress: &dyn Progress,
) -> Result<(Vec<(usize, TrialResult)>, u64)> {
    let n = drive.navigation;
    progress.begin("trials", todo.len() as u64);
    let fresh: Vec<(usize, TrialResult, u64)> = todo
        .par_iter()
        .map(|&i| -> Result<(usize, TrialResult, u64)> {
            let t = &all[i];
            let record = to_record.iter().position(|r| r == t);
            let trace = if record.is_some() {
                n.record_rollouts
            } else {
                0
            };
            crate::interrupt::check()?;
            let (r, traces) = run_trial(drive, &world.task(n, t, src), trace);
            // An interrupted trial ended early: it is not written (a rerun runs it again).
            crate::interrupt::check()?;
            save_trial(&trial_path(out, t), &r, src.fp_of(t))?;
            if let (Some(k), Some(rec)) = (record, recorder) {
                let job = world.record_job(n, &to_record[k], src);
                write_job(n, out, &job, &r, &traces, rec)?;
            }
            progress.advance("trials", 1);
            let steps = (r.duration_s as f64 / drive.sim.dt_s).round() as u64;
            Ok((i, r, steps))
        })
        .collect::<Result<_>>()?;
    progress.end("trials");
    let steps = fresh.iter().map(|f| f.2).sum();
    Ok((fresh.into_iter().map(|(i, r, _)| (i, r)).collect(), steps))
}

/// One trial to record: everything its re-run needs.
struct RecordJob<'a> {
    task: TrialTask<'a>,
    tie: u64,
}

/// Runs each job's trial again with tracing, checks it against its stored result (a trial is
/// deterministic), and writes its recording.
fn record_trials(
    drive: &Drive,
    out: &Path,
    jobs: &[RecordJob<'_>],
    results: &[TrialResult],
    recorder: &dyn TrialRecorder,
) -> Result<()> {
    let n = drive.navigation;
    jobs.par_iter()
        .map(|j| -> Result<()> {
            let t = j.task.trial;
            crate::interrupt::check()?;
            let (r, traces) = run_trial(drive, &j.task, n.record_rollouts);
            crate::interrupt::check()?;
            let stored = results.iter().find(|x| x.trial == *t);
            if stored.is_some_and(|s| s.end != r.end || s.log != r.log) {
                return Err(Error::Internal(format!(
                    "trial {} gave a different result when run again for its recording",
                    t.key()
                )));
            }
            write_job(n, out, j, &r, &traces, recorder)
        })
        .collect()
}

/// Writes job `j`'s recording (at [`recording_path`]) from its trial's result and traces.
fn write_job(
    n: &NavigationConfig,
    out: &Path,
    j: &RecordJob<'_>,
    r: &TrialResult,
    traces: &[PlanTrace],
    recorder: &dyn TrialRecorder,
) -> Result<()> {
    let rec = Recording {
        terrain: j.task.terrain,
        cmap: j.task.cmap,
        result: r,
        traces,
        goal_radius_m: n.goal_radius_m,
        tie: j.tie,
    };
    recorder.record(&recording_path(out, j.task.trial), &rec)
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
    use super::*;
    use crate::config::{NAV_METHODS, Split};
    use crate::sim::EndReason;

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
        let pair = Pair {
            start: [6.0, 6.0],
            goal: [15.0, 14.0],
        };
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
