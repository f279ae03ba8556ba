//! The navigation stage's plan: everything the stage derives from the scenario, the run folder
//! and the dataset, built once at its door ([`Plan::new`]). Nothing after the constructors
//! reads a [`Scenario`]: the run ([`super::run`]) works from the plan's parts.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use super::domain::*;
use super::files::*;
use super::oracle;
use super::trial::{Pair, Trial};
use crate::bins::ParamBins;
use crate::config::{LearningConfig, ModelConfig, ModelKind, RecordSpec, Scenario};
use crate::dataset::{Dataset, FeatureLayout, load_map};
use crate::error::{Error, Result};
use crate::learn::Job;
use crate::learn::{self, model_file};
use crate::plan::CvarMap;
use crate::plan::{MapModel, cvar_maps, map_inputs, maps_from_pmfs};
use crate::prior::{PhysicsPrior, fit_prior};
use crate::shard::Shard;
use crate::terrain::Map;
use crate::train::Method;
use crate::user_models::files::{LoadedModel, load_user_model, onnx_checksum};

/// The navigation maps with their terrains and start-goal pairs.
pub struct Terrains {
    /// Each navigation map's terrain, by map id.
    pub maps: BTreeMap<usize, Map>,
    /// Each navigation map's start-goal pairs, by map id.
    pub pairs: BTreeMap<usize, Vec<Pair>>,
}

impl Terrains {
    /// The navigation maps of `sc` in `out` (its dataset `d`) and their start-goal pairs (a
    /// cheap check that the pairs can be drawn, which `pietra run` makes before training
    /// anything).
    pub fn of(sc: &Scenario, out: &Path, d: &Dataset) -> Result<Terrains> {
        let ids = nav_maps(sc.navigation.maps, d).map_err(|e| e.in_file(&sc.source))?;
        Terrains::load(&Drive::of(sc), &ids, (out, d), &sc.source)
    }

    /// Maps `ids` of the run folder `out` (its dataset `d`) and their pairs under `drive`; a
    /// refused setting is named in the scenario `file`.
    fn load(
        drive: &Drive,
        ids: &[usize],
        (out, d): (&Path, &Dataset),
        file: &Path,
    ) -> Result<Terrains> {
        let maps: BTreeMap<usize, Map> = ids
            .iter()
            .map(|&id| Ok((id, load_map(out, id, Some(d.index.fingerprint))?)))
            .collect::<Result<_>>()?;
        let pairs = maps
            .iter()
            .map(|(&id, m)| {
                let p = pairs(drive, m, &d.index.layout, d.index.tau_unevenness_m);
                Ok((id, p.map_err(|e| e.in_file(file))?))
            })
            .collect::<Result<_>>()?;
        Ok(Terrains { maps, pairs })
    }
}

/// Where each navigation method's CVaR maps come from: the sources, which model each plans
/// with (its run key) and the fingerprint of its files (the stage's with the model file's
/// checksum in it, so a source's CVaR maps, trials and recordings are tied to its model's
/// content), the user models they load, and the stage's units.
pub(super) struct Sources<'a> {
    /// The scenario's `[[models]]` (labels and method names).
    pub models: &'a [ModelConfig],
    /// The scenario's `[learning]` settings and seed (the oracle trains with them).
    pub learning: (&'a LearningConfig, u64),
    /// The oracle's training job, where the oracle is one of the sources.
    pub oracle: Option<Job>,
    /// Each source's model key.
    pub keys: BTreeMap<Source, String>,
    /// Each source's files' fingerprint.
    pub fps: BTreeMap<Source, u64>,
    /// The user models of the `Source::User` sources, loaded and checked.
    pub users: BTreeMap<usize, LoadedModel>,
    /// The stage's units: (source, map) in [`super::set_units`] order.
    pub units: Vec<(Source, usize)>,
}

impl<'a> Sources<'a> {
    /// The sources of `methods` (navigation method names of `sc`) on `maps`, their models
    /// taken from the run folder `out` (its dataset `d`), under the stage fingerprint `fp`
    /// (the oracle's under the learning stage's fingerprint of `prior` as well).
    pub fn of(
        sc: &'a Scenario,
        (out, d): (&Path, &Dataset),
        methods: &[String],
        (fp, maps): (u64, &[usize]),
        prior: &Prior,
    ) -> Result<Sources<'a>> {
        let set: BTreeSet<Source> = methods
            .iter()
            .filter_map(|m| nav_source(&sc.models, m).map(|x| x.0))
            .collect();
        let runs = if set
            .iter()
            .any(|s| matches!(s, Source::Model(_) | Source::Heads(_) | Source::Oracle))
        {
            selected_runs(out)?
        } else {
            BTreeMap::new()
        };
        let oracle = set.contains(&Source::Oracle).then(|| {
            let vanilla = runs.get(&Method::Vanilla).map(String::as_str);
            oracle::oracle_job(&sc.learning, vanilla)
        });
        let mut keys = BTreeMap::new();
        let mut fps = BTreeMap::new();
        let mut users = BTreeMap::new();
        for &s in &set {
            let key = match (&oracle, s) {
                (Some(job), Source::Oracle) => oracle::oracle_key(job),
                _ => source_key(&sc.models, out, &runs, s)?,
            };
            let sum = match s {
                Source::Model(_) => model_checksum(out, &key)?,
                // The same model file as the method's, another use of it.
                Source::Heads(_) => model_checksum(out, &key)? ^ 0x4845_4144_5321,
                Source::User(i) => onnx_checksum(sc, i)?,
                Source::Oracle => learn::job_fingerprint(prior.learn_fp, &key),
                _ => 0,
            };
            if let Source::User(i) = s {
                let shape = learn::feature_shape(d, sc.dataset.n_bins);
                users.insert(i, load_user_model(sc, i, shape)?);
            }
            keys.insert(s, key);
            fps.insert(s, fp ^ sum.rotate_left(29));
        }
        let units = super::set_units(&set, maps);
        Ok(Sources {
            models: &sc.models,
            learning: (&sc.learning, sc.scenario.seed),
            oracle,
            keys,
            fps,
            users,
            units,
        })
    }

    /// The trial's CVaR-map source and whether its planner avoids OOD cells.
    pub fn nav_of(&self, t: &Trial) -> (Source, bool) {
        nav_source(self.models, &t.method).unwrap_or((Source::Physics, false))
    }
    /// The trial's CVaR-map source.
    pub fn source_of(&self, t: &Trial) -> Source {
        self.nav_of(t).0
    }
    /// The model key of the trial's source.
    pub fn key_of(&self, t: &Trial) -> &str {
        &self.keys[&self.source_of(t)]
    }
    /// The fingerprint of the trial's files.
    pub fn fp_of(&self, t: &Trial) -> u64 {
        self.fps[&self.source_of(t)]
    }
    /// The unit (`--shard`'s partition) a trial belongs to.
    pub fn unit_of(&self, t: &Trial) -> usize {
        self.units
            .iter()
            .position(|u| *u == (self.source_of(t), t.map_id))
            .expect("every trial's source and map are a unit")
    }
    /// The source's name in `cvar_maps.csv` and the CVaR-map file names.
    pub fn label(&self, s: Source) -> String {
        s.label(self.models)
    }
}

/// The checksum of the model file of run `key` (which also verifies it).
fn model_checksum(out: &Path, key: &str) -> Result<u64> {
    crate::storage::file_checksum(&model_file(out, key), "model").map_err(|e| match e {
        Error::BadInput { path, reason } => Error::BadInput {
            path,
            reason: format!("{reason} (run `pietra learn` to retrain it)"),
        },
        other => other,
    })
}

/// The model key of source `s`: a learned method's selected run in `runs`
/// ([`selected_runs`] of `out`), a user model's name, or a prior's name.
fn source_key(
    models: &[ModelConfig],
    out: &Path,
    runs: &BTreeMap<Method, String>,
    s: Source,
) -> Result<String> {
    Ok(match s {
        Source::Physics => "physics-prior".to_string(),
        Source::Uniform => "uniform-prior".to_string(),
        Source::Flat => "flat-map".to_string(),
        Source::Oracle => "oracle".to_string(),
        Source::User(i) => format!("onnx:{}", models[i].name),
        Source::Model(m) | Source::Heads(m) => runs.get(&m).cloned().ok_or_else(|| {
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

/// The physics prior every source uses (fitted where `[prior] fit` fits, as the learning stage
/// fits it) and the fingerprint of the learning stage that the selected models carry.
pub(super) struct Prior {
    /// The prior.
    pub phys: PhysicsPrior,
    /// The learning stage's fingerprint with this prior.
    pub learn_fp: u64,
    /// The prior's part of the navigation stage's fingerprint.
    pub base_fp: u64,
}

impl Prior {
    /// The prior of `sc` on `d`.
    pub fn of(sc: &Scenario, d: &Dataset) -> Result<Prior> {
        let prior = fit_prior(sc, d)?.prior;
        let seed = sc.scenario.seed;
        Ok(Prior {
            learn_fp: learn::fingerprint_with(seed, &sc.learning, d, &prior),
            base_fp: learn::prior_fingerprint(seed, d, &prior),
            phys: PhysicsPrior::new(&prior, ParamBins::from_config(&sc.dataset)),
        })
    }
}

/// The navigation stage's plan: the trial settings, the maps, the sources with their keys and
/// fingerprints, the prior, the trials and recordings of this invocation, and the shard.
pub struct Plan<'a> {
    /// The run folder.
    pub(super) out: &'a Path,
    /// Its dataset.
    pub(super) d: &'a Dataset,
    /// The scenario's name (the stage record's).
    pub(super) name: &'a str,
    /// What a trial reads of the scenario.
    pub(super) drive: Drive<'a>,
    /// The navigation maps, their terrains and pairs.
    pub(super) terrains: Terrains,
    /// The physics prior and the fingerprints built on it.
    pub(super) prior: Prior,
    /// The stage's fingerprint.
    pub(super) fp: u64,
    /// The CVaR-map sources.
    pub(super) sources: Sources<'a>,
    /// The scenario's navigation methods in the summary's order.
    pub(super) methods: Vec<String>,
    /// The trials to record.
    pub(super) specs: Vec<RecordSpec>,
    /// This invocation's trials (the shard's, or all), in trial order.
    pub(super) trials: Vec<Trial>,
    /// The shard, if any.
    pub(super) shard: Option<Shard>,
}

impl<'a> Plan<'a> {
    /// The plan of the navigation stage of `sc` on the dataset `d` and models in `out`: every
    /// unit, or with `shard` only the shard's. Reads, checks and writes nothing else.
    pub fn new(
        sc: &'a Scenario,
        out: &'a Path,
        d: &'a Dataset,
        shard: Option<Shard>,
    ) -> Result<Plan<'a>> {
        let n = &sc.navigation;
        let maps = nav_maps(n.maps, d).map_err(|e| e.in_file(&sc.source))?;
        let prior = Prior::of(sc, d)?;
        let fp = fingerprint(n, prior.base_fp);
        let methods = sc.known_nav_methods();
        let specs = record_specs(n, &methods, &maps);
        check_record_maps(&sc.source, &specs, &maps)?;
        let sources = Sources::of(sc, (out, d), &n.methods, (fp, &maps), &prior)?;
        let trials = trials(n, &methods, &maps)
            .into_iter()
            .filter(|t| shard.is_none_or(|s| s.owns(sources.unit_of(t))))
            .collect();
        let drive = Drive::of(sc);
        Ok(Plan {
            out,
            d,
            name: &sc.scenario.name,
            terrains: Terrains::load(&drive, &maps, (out, d), &sc.source)?,
            drive,
            prior,
            fp,
            sources,
            methods,
            specs,
            trials,
            shard,
        })
    }
}

/// Every recording spec names one of the navigation maps.
fn check_record_maps(file: &Path, specs: &[RecordSpec], maps: &[usize]) -> Result<()> {
    for (i, r) in specs.iter().enumerate() {
        if !maps.contains(&r.map) {
            return Err(Error::config(
                file.display().to_string(),
                format!("navigation.record[{i}]"),
                format!("map {} is not one of the navigation maps {maps:?}", r.map),
            ));
        }
    }
    Ok(())
}

/// What the CVaR-map sets still to build need: the selected models of the learned methods,
/// the user models (with their OOD thresholds) and the physics prior.
pub(super) struct SetBuilder<'a> {
    drive: Drive<'a>,
    models: BTreeMap<Method, SelectedModel>,
    oracle: Option<SelectedModel>,
    users: BTreeMap<usize, (&'a LoadedModel, Option<f64>)>,
    phys: &'a PhysicsPrior,
    layout: &'a FeatureLayout,
    identity: (Vec<f32>, Vec<f32>),
}

impl<'a> SetBuilder<'a> {
    /// A builder for the sources `need` of `sources`, from the run folder `out` (its dataset
    /// `d`) with `prior`; the oracle, where needed, is loaded from its cache or trained (and
    /// cached when `cache`).
    pub fn new(
        (out, d): (&Path, &'a Dataset),
        drive: Drive<'a>,
        (sources, prior): (&'a Sources<'_>, &'a Prior),
        (need, cache): (&BTreeSet<Source>, bool),
    ) -> Result<SetBuilder<'a>> {
        let layout = &d.index.layout;
        let mut b = SetBuilder {
            drive,
            models: BTreeMap::new(),
            oracle: None,
            users: BTreeMap::new(),
            phys: &prior.phys,
            layout,
            identity: (vec![0.0f32; layout.len()], vec![1.0f32; layout.len()]),
        };
        for &s in need {
            match s {
                Source::Model(m) | Source::Heads(m) => {
                    if let std::collections::btree_map::Entry::Vacant(e) = b.models.entry(m) {
                        e.insert(load_selected(out, &sources.keys[&s], prior.learn_fp)?);
                    }
                }
                Source::User(i) => {
                    let m = &sources.users[&i];
                    let th = match m.cfg.kind {
                        ModelKind::Evidential => {
                            Some(user_ood_threshold(&m.model, d, &prior.phys)?)
                        }
                        ModelKind::Pmf => None,
                    };
                    b.users.insert(i, (m, th));
                }
                Source::Oracle => {
                    b.oracle = Some(oracle_model((out, d), (sources, prior), cache)?);
                }
                Source::Physics | Source::Uniform | Source::Flat => {}
            }
        }
        Ok(b)
    }

    /// The CVaR maps of source `s` on `terrain`, one per risk level.
    pub fn build(&self, s: Source, terrain: &Map, alphas: &[f32]) -> Result<MapSet> {
        let n = self.drive.navigation;
        let grid = (n.cell_m, n.n_yaw);
        let vehicle = self.drive.vehicle;
        if let Source::User(i) = s {
            let (m, th) = &self.users[&i];
            let inputs = map_inputs(
                terrain,
                self.layout,
                vehicle,
                self.phys,
                grid,
                &self.identity,
            );
            let p = m.model.predict(&inputs.x, &inputs.prior)?;
            let ood = th.map(|t| (t, p.log_evidence.as_slice()));
            return Ok(MapSet {
                maps: maps_from_pmfs(inputs.grid, &p.pmf, self.phys, alphas, ood),
            });
        }
        if s == Source::Flat {
            return Ok(MapSet {
                maps: flat_maps(terrain, grid, alphas.len()),
            });
        }
        let heads;
        let sel = match s {
            Source::Model(m) => Some(&self.models[&m]),
            Source::Oracle => self.oracle.as_ref(),
            Source::Heads(m) => {
                // The model's network as a plain one: its decoders' softmax, no posterior.
                let x = &self.models[&m];
                heads = SelectedModel {
                    key: x.key.clone(),
                    trained: crate::train::Trained::from_net(
                        Method::Vanilla,
                        x.trained.net.clone(),
                        x.trained.net_config.clone(),
                    ),
                    norm: x.norm.clone(),
                };
                Some(&heads)
            }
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
            maps: cvar_maps(terrain, &mm, self.layout, vehicle, self.phys, grid, alphas),
        })
    }
}

/// The floor's CVaR maps on `terrain`: full traction, zero roll and pitch, nothing OOD, the
/// same at every one of `n_alphas` risk levels (the grid of [`cvar_maps`]).
fn flat_maps(terrain: &Map, (cell_m, n_yaw): (f64, usize), n_alphas: usize) -> Vec<CvarMap> {
    let nx = (terrain.size_x_m() / cell_m).floor() as usize;
    let ny = (terrain.size_y_m() / cell_m).floor() as usize;
    let flat = CvarMap::uniform(nx, ny, cell_m, n_yaw, [1.0, 1.0, 0.0, 0.0]);
    vec![flat; n_alphas]
}

/// The oracle of `sources` (its job and fingerprint): the cached network when its file
/// verifies, else trained on [`oracle::oracle_data`] (and cached when `cache`).
fn oracle_model(
    (out, d): (&Path, &Dataset),
    (sources, prior): (&Sources<'_>, &Prior),
    cache: bool,
) -> Result<SelectedModel> {
    let job = sources.oracle.as_ref().expect("the oracle is a source");
    let key = &sources.keys[&Source::Oracle];
    let fp = sources.fps[&Source::Oracle];
    let path = oracle_path(out, key);
    if let Ok(m) = load_model_at(&path, key, fp) {
        return Ok(m);
    }
    let data = oracle::oracle_data(d, &prior.phys.bins, &prior.phys);
    let (learning, seed) = sources.learning;
    crate::interrupt::check()?;
    let trained = oracle::train_oracle(learning, seed, job, &data);
    crate::interrupt::check()?;
    if cache {
        save_oracle(&path, &trained, &data.norm, fp)?;
    }
    Ok(SelectedModel {
        key: key.clone(),
        trained,
        norm: data.norm,
    })
}
