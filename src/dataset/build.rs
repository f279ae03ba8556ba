//! The `generate` stage: maps, trials, samples, the ID threshold and the index. Resumable: a
//! map whose files exist and match the scenario's fingerprint is not redone.

use rayon::prelude::*;
use std::path::Path;

use super::calibration::{Calibration, Rig, run_calibration};
use super::collect::{Collection, collect_trial, generated_map};
use super::features::FeatureLayout;
use super::samples::Samples;
use super::stats::percentile;
use super::store::{
    DATASET_VERSION, Dataset, EpisodeRecord, Index, calibration_path, load_calibration, load_map,
    load_samples, samples_checksum, save_calibration, save_map, save_samples, verify_trajectories,
};
use crate::config::{Scenario, Split};
use crate::error::{Error, Result};
use crate::terrain::{Map, load_user_map};

/// Progress reporting, implemented by the CLI (progress bars); the library never reads the
/// clock, so timing lives there too.
pub trait Progress: Sync {
    /// A phase with `total` units begins.
    fn begin(&self, _phase: &str, _total: u64) {}
    /// `n` units of the phase are done.
    fn advance(&self, _phase: &str, _n: u64) {}
    /// The phase is over.
    fn end(&self, _phase: &str) {}
    /// Something worth telling the user (a corrupt file being redone, say).
    fn note(&self, _msg: &str) {}
}

/// Reports nothing.
pub struct Silent;
impl Progress for Silent {}

/// What `generate` did.
#[derive(Debug, Clone)]
pub struct GenerateSummary {
    /// The finished dataset.
    pub dataset: Dataset,
    /// Maps generated or imported in this run (the others were reused).
    pub maps_made: usize,
    /// Maps whose trials ran in this run.
    pub maps_simulated: usize,
    /// Trials run in this run.
    pub trials_run: usize,
    /// Physics steps simulated in this run.
    pub physics_steps: u64,
}

/// One map's unit of the generate stage: the map, whether it was made now, its samples and
/// episodes, the physics steps simulated now, and whether its trials ran now.
type MapUnit = (Map, bool, Samples, Vec<EpisodeRecord>, u64, bool);

/// The stage's name in `<out>/stages/`.
pub const STAGE: &str = "generate";

/// Whether map `id`'s unit is done in `out`: its map, samples and step-log files all verify
/// against the scenario's fingerprint.
pub fn map_done(sc: &Scenario, out: &Path, id: usize) -> bool {
    let fp = sc.data_fingerprint();
    let layout = FeatureLayout::new(&sc.dataset, &sc.vehicle);
    load_map(out, id, Some(fp)).is_ok()
        && load_samples(out, id, Some(fp), Some(&layout)).is_ok_and(|r| {
            let steps = r.1.iter().map(|e| e.steps).sum();
            verify_trajectories(out, id, fp, steps).is_ok()
        })
}

/// The maps whose units are not done in `out`, as (map id, name) for
/// [`crate::shard::missing_error`].
pub fn missing_maps(sc: &Scenario, out: &Path) -> Vec<(usize, String)> {
    (0..sc.n_maps())
        .into_par_iter()
        .filter(|&id| !map_done(sc, out, id))
        .map(|id| (id, format!("map {id}")))
        .collect()
}

/// What one shard of `generate` did.
#[derive(Debug, Clone)]
pub struct ShardSummary {
    /// The shard's maps.
    pub maps: Vec<usize>,
    /// Maps generated or imported now.
    pub maps_made: usize,
    /// Trials run now.
    pub trials_run: usize,
    /// Physics steps simulated now.
    pub physics_steps: u64,
}

/// Runs shard `shard` of the generate stage: the maps `id` with `shard.owns(id)`, their trials
/// and samples, written as an unsharded run writes them; no index and no report.
pub fn generate_shard(
    sc: &Scenario,
    out: &Path,
    progress: &dyn Progress,
    shard: crate::shard::Shard,
) -> Result<ShardSummary> {
    let ids: Vec<usize> = (0..sc.n_maps()).filter(|&id| shard.owns(id)).collect();
    let units = map_units(sc, out, progress, &ids, Some(shard))?;
    Ok(ShardSummary {
        maps: ids,
        maps_made: units.iter().filter(|u| u.1).count(),
        trials_run: units.iter().filter(|u| u.5).map(|u| u.3.len()).sum(),
        physics_steps: units.iter().map(|u| u.4).sum(),
    })
}

/// Maps `ids`: each reused when its files verify, else made (or imported) and its trials run.
fn map_units(
    sc: &Scenario,
    out: &Path,
    progress: &dyn Progress,
    ids: &[usize],
    shard: Option<crate::shard::Shard>,
) -> Result<Vec<MapUnit>> {
    let n_gen = sc.terrain.n_train + sc.terrain.n_val + sc.terrain.n_test;
    // User maps are read (and refused if bad) before anything is written.
    let mut user = Vec::new();
    for i in 0..sc.user_maps.len() {
        user.push(load_user_map(sc, i, n_gen + i)?);
    }
    check_folder(sc, out, shard)?;
    let maps = made_maps(sc, out, progress, ids, &user)?;
    progress.begin("trials", (ids.len() * sc.trials.per_map) as u64);
    let per_map: Vec<(Samples, Vec<EpisodeRecord>, u64, bool)> = maps
        .par_iter()
        .map(|(map, _)| map_trials(sc, out, progress, map))
        .collect::<Result<_>>()?;
    progress.end("trials");
    Ok(maps
        .into_iter()
        .zip(per_map)
        .map(|((m, made), (s, e, steps, ran))| (m, made, s, e, steps, ran))
        .collect())
}

/// A shard refuses a folder of other settings; the unsharded run of a sharded stage refuses to
/// make the shards' missing maps itself.
fn check_folder(sc: &Scenario, out: &Path, shard: Option<crate::shard::Shard>) -> Result<()> {
    let fp = sc.data_fingerprint();
    if shard.is_some()
        && let Some(other) = Dataset::index_fingerprint(out).filter(|&f| f != fp)
    {
        return Err(Error::bad_input(
            out,
            format!(
                "--shard: the folder holds the dataset of other settings (fingerprint {other:016x}, this scenario's is {fp:016x}); use another --out"
            ),
        ));
    }
    crate::shard::begin(out, STAGE, &sc.scenario.name, fp, shard)?;
    if shard.is_none()
        && let Some(n) = crate::shard::sharded(out, STAGE, fp)
    {
        let missing = missing_maps(sc, out);
        if !missing.is_empty() {
            return Err(crate::shard::missing_error(
                out,
                STAGE,
                "maps",
                sc.n_maps(),
                &missing,
                n,
                &format!(
                    "run those `generate --shard K/{n}` again, or remove {} to make them here",
                    crate::shard::record_path(out, STAGE).display()
                ),
            ));
        }
    }
    Ok(())
}

/// Map `id` of `sc` as `generate` makes it: a generated map, or the user's map (`[[user_map]]`,
/// read and checked) for the ids after them.
pub fn scenario_map(sc: &Scenario, id: usize) -> Result<Map> {
    let c = Collection::of(sc);
    if let Some(m) = generated_map(&c, id) {
        return Ok(m);
    }
    let i = id - c.n_generated();
    if i >= sc.user_maps.len() {
        return Err(Error::bad_input(
            &sc.source,
            format!(
                "map {id} does not exist (the scenario has {} maps: {} generated, {} user maps)",
                sc.n_maps(),
                c.n_generated(),
                sc.user_maps.len()
            ),
        ));
    }
    load_user_map(sc, i, id)
}

/// Maps `ids`, each loaded when its file verifies, else generated (or the user's) and written.
fn made_maps(
    sc: &Scenario,
    out: &Path,
    progress: &dyn Progress,
    ids: &[usize],
    user: &[Map],
) -> Result<Vec<(Map, bool)>> {
    let fp = sc.data_fingerprint();
    let n_gen = sc.terrain.n_train + sc.terrain.n_val + sc.terrain.n_test;
    progress.begin("maps", ids.len() as u64);
    let maps: Vec<(Map, bool)> = ids
        .par_iter()
        .map(|&id| -> Result<(Map, bool)> {
            let res = match load_map(out, id, Some(fp)) {
                Ok(m) => (m, false),
                Err(e) => {
                    if crate::dataset::store::map_path(out, id).exists() {
                        progress.note(&format!("{e}; making it again"));
                    }
                    crate::interrupt::check()?;
                    let m = generated_map(&Collection::of(sc), id)
                        .unwrap_or_else(|| user[id - n_gen].clone());
                    save_map(&m, out, fp)?;
                    (m, true)
                }
            };
            progress.advance("maps", 1);
            Ok(res)
        })
        .collect::<Result<_>>()?;
    progress.end("maps");
    Ok(maps)
}

/// Map `map`'s samples and episodes: loaded when they and the step logs verify, else its trials
/// run (in parallel, one per task) and written. Returns them with the physics steps run now and
/// whether the trials ran.
fn map_trials(
    sc: &Scenario,
    out: &Path,
    progress: &dyn Progress,
    map: &Map,
) -> Result<(Samples, Vec<EpisodeRecord>, u64, bool)> {
    let fp = sc.data_fingerprint();
    let layout = FeatureLayout::new(&sc.dataset, &sc.vehicle);
    // A map is done only when its samples and its step logs both verify.
    let done = load_samples(out, map.id, Some(fp), Some(&layout)).and_then(|r| {
        let steps = r.1.iter().map(|e| e.steps).sum();
        verify_trajectories(out, map.id, fp, steps)?;
        Ok(r)
    });
    match done {
        Ok((s, e, _, _)) => {
            progress.advance("trials", e.len() as u64);
            return Ok((s, e, 0, false));
        }
        Err(e) if crate::dataset::store::samples_path(out, map.id).exists() => {
            progress.note(&format!("redone: {e}; running the map's trials again"))
        }
        Err(_) => {}
    }
    let runs: Vec<_> = (0..sc.trials.per_map)
        .into_par_iter()
        .map(|trial| {
            crate::interrupt::check()?;
            let t = collect_trial(&Collection::of(sc), map, trial);
            progress.advance("trials", 1);
            Ok(t)
        })
        .collect::<Result<_>>()?;
    // An interrupted trial ended early: the map's trials are not written (a rerun runs them).
    crate::interrupt::check()?;
    let mut samples = Samples::default();
    let mut eps = Vec::with_capacity(runs.len());
    let mut steps = 0u64;
    for (rec, ep, s) in runs {
        samples.extend(&s);
        steps += ep.log.len() as u64;
        eps.push((rec, ep));
    }
    save_samples(out, map, fp, &layout, &samples, &eps)?;
    Ok((
        samples,
        eps.into_iter().map(|(r, _)| r).collect(),
        steps,
        true,
    ))
}

/// An arena's vehicle calibration drives: the file in `out` when it verifies, else driven now
/// and written. None for rock maps.
fn calibration(sc: &Scenario, out: &Path, progress: &dyn Progress) -> Result<Option<Calibration>> {
    if sc.arena.is_none() {
        return Ok(None);
    }
    let fp = sc.data_fingerprint();
    match load_calibration(out, Some(fp)) {
        Ok(c) => return Ok(Some(c)),
        Err(e) if calibration_path(out).exists() => {
            progress.note(&format!("redone: {e}; driving the calibration again"))
        }
        Err(_) => {}
    }
    progress.begin("calibration", 1);
    let rig = Rig::of(sc).expect("an arena scenario");
    crate::interrupt::check()?;
    let cal = run_calibration(&rig);
    // Interrupted drives ended early: the calibration is not written (a rerun drives it).
    crate::interrupt::check()?;
    save_calibration(out, &cal, fp)?;
    progress.end("calibration");
    Ok(Some(cal))
}

/// Runs the generate stage of `sc` into `out`: every map's unit (reusing those that verify),
/// an arena's calibration drives, then the ID threshold and the index.
pub fn generate(sc: &Scenario, out: &Path, progress: &dyn Progress) -> Result<GenerateSummary> {
    let fp = sc.data_fingerprint();
    let layout = FeatureLayout::new(&sc.dataset, &sc.vehicle);
    let ids: Vec<usize> = (0..sc.n_maps()).collect();
    let units = map_units(sc, out, progress, &ids, None)?;
    let maps_made = units.iter().filter(|u| u.1).count();

    let mut train_u: Vec<f64> = Vec::new();
    for (map, _, s, _, _, _) in &units {
        if map.split == Split::Train {
            train_u.extend(s.unevenness.iter().map(|&u| u as f64));
        }
    }
    if train_u.is_empty() {
        return Err(Error::Internal("no training samples were extracted: every training episode ended before the warm-up; check [trials] and [dataset] warmup_s".into()));
    }
    let tau = percentile(&mut train_u, sc.dataset.id_percentile);
    let calibration = calibration(sc, out, progress)?;
    let index = Index {
        version: DATASET_VERSION,
        fingerprint: fp,
        scenario: sc.scenario.name.clone(),
        splits: units.iter().map(|u| u.0.split).collect(),
        layout,
        tau_unevenness_m: tau,
        id_percentile: sc.dataset.id_percentile,
        samples_checksums: units
            .iter()
            .map(|u| samples_checksum(out, u.0.id, fp))
            .collect::<Result<_>>()?,
        calibration_checksum: match &calibration {
            Some(_) => Some(crate::storage::file_checksum(
                &calibration_path(out),
                "calibration",
            )?),
            None => None,
        },
        checksum: 0,
    }
    .seal();
    Dataset::write_index(out, &index)?;
    crate::shard::finish(out, STAGE)?;

    let mut samples = Samples::default();
    let mut split = Vec::new();
    let mut episodes = Vec::new();
    let (mut maps_simulated, mut trials_run, mut physics_steps) = (0, 0, 0);
    for (map, _, s, e, steps, ran) in units {
        split.extend(std::iter::repeat_n(map.split, s.len()));
        samples.extend(&s);
        if ran {
            maps_simulated += 1;
            trials_run += e.len();
            physics_steps += steps;
        }
        episodes.extend(e);
    }
    Ok(GenerateSummary {
        dataset: Dataset {
            index,
            samples,
            split,
            episodes,
            calibration,
        },
        maps_made,
        maps_simulated,
        trials_run,
        physics_steps,
    })
}
