//! The `generate` stage, as plan -> run -> merge: [`Plan::new`] takes the collection settings,
//! the map ids and the user maps from the scenario once; [`Plan::run`] makes each map's unit
//! (its map, trials and samples; a map whose files verify is reused); [`Plan::merge`] drives an
//! arena's calibration and writes the ID threshold and the index (not in a shard).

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
use crate::shard::Shard;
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

/// What `generate` did: in a shard the counts of its maps, else also the finished dataset.
#[derive(Debug, Clone)]
pub struct GenerateSummary {
    /// The finished dataset (None in a shard, which writes no index).
    pub dataset: Option<Dataset>,
    /// The maps of this invocation (the shard's, or all).
    pub maps: Vec<usize>,
    /// Maps generated or imported in this run (the others were reused).
    pub maps_made: usize,
    /// Maps whose trials ran in this run.
    pub maps_simulated: usize,
    /// Trials run in this run.
    pub trials_run: usize,
    /// Physics steps simulated in this run.
    pub physics_steps: u64,
}

/// One map's unit of the generate stage, as made or reused.
struct MapUnit {
    map: Map,
    /// Whether the map was made now.
    made: bool,
    samples: Samples,
    episodes: Vec<EpisodeRecord>,
    /// Physics steps simulated now.
    steps: u64,
    /// Whether its trials ran now.
    ran: bool,
}

/// The stage's name in `<out>/stages/`.
pub const STAGE: &str = "generate";

/// Whether map `id`'s unit is done in `out`: its map, samples and step-log files all verify
/// against the scenario's fingerprint.
pub fn map_done(sc: &Scenario, out: &Path, id: usize) -> bool {
    let fp = sc.data_fingerprint();
    let layout = FeatureLayout::new(&sc.dataset, &sc.vehicle);
    unit_done(out, id, fp, &layout)
}

fn unit_done(out: &Path, id: usize, fp: u64, layout: &FeatureLayout) -> bool {
    load_map(out, id, Some(fp)).is_ok()
        && load_samples(out, id, Some(fp), Some(layout)).is_ok_and(|r| {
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

/// Runs the generate stage of `sc` into `out`: every map's unit (reusing those that verify), an
/// arena's calibration drives, then the ID threshold and the index; with `shard` only the
/// shard's maps (`shard.owns(id)`), written as an unsharded run writes them, and no index.
pub fn generate(
    sc: &Scenario,
    out: &Path,
    progress: &dyn Progress,
    shard: Option<Shard>,
) -> Result<GenerateSummary> {
    let plan = Plan::new(sc, out, shard)?;
    let units = plan.run(progress)?;
    plan.merge(units, progress)
}

/// The generate stage's plan: what the collection reads of the scenario, the folder, the
/// fingerprint, the map ids of this invocation and the user maps (read and checked).
pub struct Plan<'a> {
    collection: Collection<'a>,
    rig: Option<Rig<'a>>,
    out: &'a Path,
    name: &'a str,
    fp: u64,
    layout: FeatureLayout,
    id_percentile: f64,
    n_maps: usize,
    ids: Vec<usize>,
    user: Vec<Map>,
    shard: Option<Shard>,
}

impl<'a> Plan<'a> {
    /// The plan of `generate` for `sc` into `out` (with `shard`, its maps only). User maps are
    /// read (and refused if bad) here, before anything is written.
    pub fn new(sc: &'a Scenario, out: &'a Path, shard: Option<Shard>) -> Result<Plan<'a>> {
        let collection = Collection::of(sc);
        let n_gen = collection.n_generated();
        let user = (0..sc.user_maps.len())
            .map(|i| load_user_map(sc, i, n_gen + i))
            .collect::<Result<_>>()?;
        Ok(Plan {
            collection,
            rig: Rig::of(sc),
            out,
            name: &sc.scenario.name,
            fp: sc.data_fingerprint(),
            layout: FeatureLayout::new(&sc.dataset, &sc.vehicle),
            id_percentile: sc.dataset.id_percentile,
            n_maps: sc.n_maps(),
            ids: (0..sc.n_maps())
                .filter(|&id| shard.is_none_or(|s| s.owns(id)))
                .collect(),
            user,
            shard,
        })
    }

    /// The plan's maps: each reused when its files verify, else made (or imported) and its
    /// trials run.
    fn run(&self, progress: &dyn Progress) -> Result<Vec<MapUnit>> {
        self.check_folder()?;
        let maps = self.made_maps(progress)?;
        let per_map = self.collection.trials.per_map;
        progress.begin("trials", (self.ids.len() * per_map) as u64);
        let units = maps
            .into_par_iter()
            .map(|(map, made)| self.map_trials(progress, map, made))
            .collect::<Result<_>>()?;
        progress.end("trials");
        Ok(units)
    }

    /// A shard refuses a folder of other settings; the unsharded run of a sharded stage refuses
    /// to make the shards' missing maps itself.
    fn check_folder(&self) -> Result<()> {
        let (out, fp, shard) = (self.out, self.fp, self.shard);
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
        crate::shard::begin(out, STAGE, self.name, fp, shard)?;
        if shard.is_none()
            && let Some(n) = crate::shard::sharded(out, STAGE, fp)
        {
            let missing: Vec<(usize, String)> = (0..self.n_maps)
                .into_par_iter()
                .filter(|&id| !unit_done(out, id, fp, &self.layout))
                .map(|id| (id, format!("map {id}")))
                .collect();
            if !missing.is_empty() {
                return Err(crate::shard::missing_error(
                    out,
                    STAGE,
                    "maps",
                    self.n_maps,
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

    /// The plan's maps, each loaded when its file verifies, else generated (or the user's) and
    /// written; with whether it was made now.
    fn made_maps(&self, progress: &dyn Progress) -> Result<Vec<(Map, bool)>> {
        let (out, fp) = (self.out, self.fp);
        let n_gen = self.collection.n_generated();
        progress.begin("maps", self.ids.len() as u64);
        let maps: Vec<(Map, bool)> = self
            .ids
            .par_iter()
            .map(|&id| -> Result<(Map, bool)> {
                let res = match load_map(out, id, Some(fp)) {
                    Ok(m) => (m, false),
                    Err(e) => {
                        if crate::dataset::store::map_path(out, id).exists() {
                            progress.note(&format!("{e}; making it again"));
                        }
                        crate::interrupt::check()?;
                        let m = generated_map(&self.collection, id)
                            .unwrap_or_else(|| self.user[id - n_gen].clone());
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

    /// Map `map`'s unit: its samples and episodes loaded when they and the step logs verify,
    /// else its trials run (in parallel, one per task) and written.
    fn map_trials(&self, progress: &dyn Progress, map: Map, made: bool) -> Result<MapUnit> {
        let (out, fp) = (self.out, self.fp);
        // A map is done only when its samples and its step logs both verify.
        let done = load_samples(out, map.id, Some(fp), Some(&self.layout)).and_then(|r| {
            let steps = r.1.iter().map(|e| e.steps).sum();
            verify_trajectories(out, map.id, fp, steps)?;
            Ok(r)
        });
        match done {
            Ok((samples, episodes, _, _)) => {
                progress.advance("trials", episodes.len() as u64);
                let (steps, ran) = (0, false);
                return Ok(MapUnit {
                    map,
                    made,
                    samples,
                    episodes,
                    steps,
                    ran,
                });
            }
            Err(e) if crate::dataset::store::samples_path(out, map.id).exists() => {
                progress.note(&format!("redone: {e}; running the map's trials again"))
            }
            Err(_) => {}
        }
        let runs: Vec<_> = (0..self.collection.trials.per_map)
            .into_par_iter()
            .map(|trial| {
                crate::interrupt::check()?;
                let t = collect_trial(&self.collection, &map, trial);
                progress.advance("trials", 1);
                Ok(t)
            })
            .collect::<Result<_>>()?;
        // An interrupted trial ended early: the map's trials are not written (a rerun runs
        // them).
        crate::interrupt::check()?;
        let mut samples = Samples::default();
        let mut eps = Vec::with_capacity(runs.len());
        let mut steps = 0u64;
        for (rec, ep, s) in runs {
            samples.extend(&s);
            steps += ep.log.len() as u64;
            eps.push((rec, ep));
        }
        save_samples(out, &map, fp, &self.layout, &samples, &eps)?;
        Ok(MapUnit {
            map,
            made,
            samples,
            episodes: eps.into_iter().map(|(r, _)| r).collect(),
            steps,
            ran: true,
        })
    }

    /// The vehicle calibration drives (an arena's, or a rock-map car's ramps where the prior's
    /// fit needs them): the file in the folder when it verifies, else driven now and written.
    /// None otherwise.
    fn calibration(&self, progress: &dyn Progress) -> Result<Option<Calibration>> {
        let Some(rig) = &self.rig else {
            return Ok(None);
        };
        let (out, fp) = (self.out, self.fp);
        match load_calibration(out, Some(fp)) {
            Ok(c) if c.key == rig.key() => return Ok(Some(c)),
            Ok(_) => progress.note("redone: the calibration settings changed; driving it again"),
            Err(e) if calibration_path(out).exists() => {
                progress.note(&format!("redone: {e}; driving the calibration again"))
            }
            Err(_) => {}
        }
        progress.begin("calibration", 1);
        crate::interrupt::check()?;
        let cal = run_calibration(rig);
        // Interrupted drives ended early: the calibration is not written (a rerun drives it).
        crate::interrupt::check()?;
        save_calibration(out, &cal, fp)?;
        progress.end("calibration");
        Ok(Some(cal))
    }

    /// The summary of the run's `units`; without a shard also the calibration drives, the ID
    /// threshold and the index, written, and the finished dataset.
    fn merge(&self, units: Vec<MapUnit>, progress: &dyn Progress) -> Result<GenerateSummary> {
        let fresh = units.iter().filter(|u| u.ran);
        let mut summary = GenerateSummary {
            dataset: None,
            maps: self.ids.clone(),
            maps_made: units.iter().filter(|u| u.made).count(),
            maps_simulated: fresh.clone().count(),
            trials_run: fresh.clone().map(|u| u.episodes.len()).sum(),
            physics_steps: fresh.map(|u| u.steps).sum(),
        };
        if self.shard.is_none() {
            summary.dataset = Some(self.index(units, progress)?);
        }
        Ok(summary)
    }

    /// The ID threshold, an arena's calibration and the index of the full stage's `units`
    /// (written), and the dataset they make.
    fn index(&self, units: Vec<MapUnit>, progress: &dyn Progress) -> Result<Dataset> {
        let (out, fp) = (self.out, self.fp);
        let mut train_u: Vec<f64> = Vec::new();
        for u in units.iter().filter(|u| u.map.split == Split::Train) {
            train_u.extend(u.samples.unevenness.iter().map(|&x| x as f64));
        }
        if train_u.is_empty() {
            return Err(Error::Internal("no training samples were extracted: every training episode ended before the warm-up; check [trials] and [dataset] warmup_s".into()));
        }
        let tau = percentile(&mut train_u, self.id_percentile);
        let calibration = self.calibration(progress)?;
        let index = Index {
            version: DATASET_VERSION,
            fingerprint: fp,
            scenario: self.name.to_string(),
            splits: units.iter().map(|u| u.map.split).collect(),
            layout: self.layout,
            tau_unevenness_m: tau,
            id_percentile: self.id_percentile,
            samples_checksums: units
                .iter()
                .map(|u| samples_checksum(out, u.map.id, fp))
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
        for u in units {
            split.extend(std::iter::repeat_n(u.map.split, u.samples.len()));
            samples.extend(&u.samples);
            episodes.extend(u.episodes);
        }
        Ok(Dataset {
            index,
            samples,
            split,
            episodes,
            calibration,
        })
    }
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
