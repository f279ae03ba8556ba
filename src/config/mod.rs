//! Scenario files: every run is fully described by one TOML file (plus nothing else).
//!
//! The file is parsed with `deny_unknown_fields` (so a misspelt key is an error that names it),
//! then [`Scenario::validate`] checks every value once, naming the dotted key and the reason.
//! Defaults are the documented values of the paper or of `SIM_PROBE.md`; each field says which.
//!
//! One file per stage's sections, each with its checks beside its types: `terrain` (maps),
//! `sim` (the car and its drives), `dataset` (samples, the physics prior, imports), `learning`,
//! `navigation` (and recordings). This module holds the [`Scenario`] itself, the shared checks,
//! the upper bounds, the data fingerprint and the splits.

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

mod dataset;
mod learning;
mod models;
mod navigation;
mod sim;
mod terrain;
mod verti_bench;

pub use crate::method::NAV_METHODS;
pub use dataset::{DatasetConfig, ImportConfig, PriorConfig, PriorValues};
pub use learning::{LearningConfig, LearningPoint};
pub use models::{AVOID_SUFFIX, ModelConfig, ModelKind, user_nav_method};
pub use navigation::{
    CostToGoKind, NavigationConfig, NoiseSampler, RecordSpec, RerunConfig, TaskConfig,
};
pub use sim::{CarModel, SimConfig, TrialConfig, VegetationConfig, VehicleConfig};
pub use terrain::{ArenaConfig, CalibrationConfig, TerrainConfig, UserMapConfig};
pub use verti_bench::{VertiBenchConfig, World, read_world};

/// A whole scenario: what the `generate` stage (and the stages after it) run.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Name and seed.
    pub scenario: Meta,
    /// Terrain generator and splits.
    #[serde(default)]
    pub terrain: TerrainConfig,
    /// The simulated vehicle.
    #[serde(default)]
    pub vehicle: VehicleConfig,
    /// Physics stepping.
    #[serde(default)]
    pub sim: SimConfig,
    /// The sinusoidal data-collection trials.
    #[serde(default)]
    pub trials: TrialConfig,
    /// Sample extraction.
    #[serde(default)]
    pub dataset: DatasetConfig,
    /// Physics priors.
    #[serde(default)]
    pub prior: PriorConfig,
    /// The learning benchmark.
    #[serde(default)]
    pub learning: LearningConfig,
    /// Rerun recordings.
    #[serde(default)]
    pub rerun: RerunConfig,
    /// The closed-loop navigation benchmark.
    #[serde(default)]
    pub navigation: NavigationConfig,
    /// The vegetation-and-ramp arena (the paper's hardware experiment): when present, every
    /// generated map is an arena (training and validation maps: floor and turf; test maps:
    /// bushes and a ramp) and the data-collection trials are "manual" waypoint drives.
    #[serde(default)]
    pub arena: Option<ArenaConfig>,
    /// Maps a user brings (elevation as CSV, 16-bit PNG or 8-bit BMP), added after the generated
    /// ones; `[verti_bench]`'s worlds follow them.
    #[serde(default, rename = "user_map")]
    pub user_maps: Vec<UserMapConfig>,
    /// Worlds of a Verti-Bench folder as user maps, their start-goal pairs as navigation tasks
    /// (expanded when the file is parsed).
    #[serde(default)]
    pub verti_bench: Option<VertiBenchConfig>,
    /// The maps `[verti_bench]` added: (map id, difficulty), in map order (not part of the file).
    #[serde(skip)]
    pub verti_bench_worlds: Vec<(usize, String)>,
    /// A dataset a user brings (`train.npz`, `val.npz`, `test.npz` in `pietra export`'s
    /// layout): when present, `learn` trains on it instead of the simulator's dataset, and the
    /// stages that need the simulator refuse to run.
    #[serde(default)]
    pub import: Option<ImportConfig>,
    /// Traversability models a user brings as ONNX files: each gets a row in the learning
    /// tables and may be named in `navigation.methods`.
    #[serde(default)]
    pub models: Vec<ModelConfig>,
    /// Where the file was read from (not part of the file).
    #[serde(skip)]
    pub source: PathBuf,
}

/// `[scenario]`: identity of the run.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Meta {
    /// Name; the default output folder is `results/<name>`.
    pub name: String,
    /// Root of the seed tree (`rng.rs`): every random draw derives from it.
    pub seed: u64,
}

/// A validator that names the file in every error.
struct Check<'a> {
    file: &'a str,
}

impl Check<'_> {
    fn err(&self, key: &str, reason: impl Into<String>) -> Error {
        Error::config(self.file, key, reason)
    }
    fn finite(&self, key: &str, v: f64) -> Result<()> {
        if v.is_finite() {
            Ok(())
        } else {
            Err(self.err(key, format!("must be a finite number, got {v}")))
        }
    }
    fn positive(&self, key: &str, v: f64) -> Result<()> {
        self.finite(key, v)?;
        if v > 0.0 {
            Ok(())
        } else {
            Err(self.err(key, format!("must be > 0, got {v}")))
        }
    }
    fn non_negative(&self, key: &str, v: f64) -> Result<()> {
        self.finite(key, v)?;
        if v >= 0.0 {
            Ok(())
        } else {
            Err(self.err(key, format!("must be >= 0, got {v}")))
        }
    }
    fn within(&self, key: &str, v: f64, lo: f64, hi: f64) -> Result<()> {
        self.finite(key, v)?;
        if (lo..=hi).contains(&v) {
            Ok(())
        } else {
            Err(self.err(key, format!("must be in [{lo}, {hi}], got {v}")))
        }
    }
    fn range(&self, key: &str, r: [f64; 2], lo: f64, hi: f64) -> Result<()> {
        self.within(key, r[0], lo, hi)?;
        self.within(key, r[1], lo, hi)?;
        if r[0] <= r[1] {
            Ok(())
        } else {
            Err(self.err(key, format!("range [{}, {}] has min > max", r[0], r[1])))
        }
    }
    fn at_least(&self, key: &str, v: usize, min: usize) -> Result<()> {
        if v >= min {
            Ok(())
        } else {
            Err(self.err(key, format!("must be at least {min}, got {v}")))
        }
    }
    /// A count between `min` and `max` (the documented bound that keeps a run inside the machine).
    fn count(&self, key: &str, v: usize, min: usize, max: usize) -> Result<()> {
        if (min..=max).contains(&v) {
            Ok(())
        } else {
            Err(self.err(key, format!("must be between {min} and {max}, got {v}")))
        }
    }
    /// A list with no value twice.
    fn distinct<T: PartialEq + std::fmt::Debug>(&self, key: &str, v: &[T]) -> Result<()> {
        for (i, x) in v.iter().enumerate() {
            if v[..i].contains(x) {
                return Err(self.err(&format!("{key}[{i}]"), format!("{x:?} is listed twice")));
            }
        }
        Ok(())
    }
}

/// Upper bounds of the scenario's counts (docs/reliability.md): each keeps a run inside a
/// workstation's memory and time; the stage's memory and disk estimate (`budget`) then checks
/// the combination against the machine.
pub mod bounds {
    /// Maps per split (`terrain.n_train`, `n_val`, `n_test`).
    pub const MAPS_PER_SPLIT: usize = 10_000;
    /// `trials.per_map`.
    pub const TRIALS_PER_MAP: usize = 10_000;
    /// `sim.solver_iterations`.
    pub const SOLVER_ITERATIONS: usize = 100;
    /// `trials.time_limit_s` and `navigation.time_limit_s`, seconds.
    pub const TIME_LIMIT_S: f64 = 3600.0;
    /// `dataset.n_bins`.
    pub const BINS: usize = 256;
    /// `learning.seeds`.
    pub const SEEDS: usize = 1000;
    /// Values in each of `learning.lr`, `kappa`, `w_ent`.
    pub const GRID_VALUES: usize = 100;
    /// Values in each of `prior.s_max_grid_deg`, `h_max_grid_m`.
    pub const PRIOR_GRID_VALUES: usize = 10_000;
    /// `prior.h_max_m` and the values of `prior.h_max_grid_m`, metres.
    pub const H_MAX_M: f64 = 100.0;
    /// Trainings in one scenario.
    pub const TRAININGS: usize = 100_000;
    /// `learning.batch_size`.
    pub const BATCH: usize = 1 << 20;
    /// `learning.max_epochs`, `warmup_epochs`, `finetune_epochs`.
    pub const EPOCHS: usize = 100_000;
    /// Width of every hidden layer and of the latent space.
    pub const WIDTH: usize = 4096;
    /// `learning.latent_dim`.
    pub const LATENT: usize = 256;
    /// Hidden layers of the encoder.
    pub const ENCODER_LAYERS: usize = 16;
    /// `learning.flow_layers`.
    pub const FLOW_LAYERS: usize = 64;
    /// `learning.unevenness_bins`.
    pub const UNEVENNESS_BINS: usize = 1000;
    /// `navigation.maps`.
    pub const NAV_MAPS: usize = 10_000;
    /// `navigation.pairs_per_map`.
    pub const PAIRS_PER_MAP: usize = 1000;
    /// `navigation.n_yaw`.
    pub const YAW_BINS: usize = 360;
    /// `navigation.rollouts` and `record_rollouts`.
    pub const ROLLOUTS: usize = 65_536;
    /// Steps of an MPPI horizon (`horizon_s / dt_s`).
    pub const HORIZON_STEPS: f64 = 1000.0;
    /// `navigation.alphas` values.
    pub const ALPHAS: usize = 100;
}

/// The split a map belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Split {
    /// Training maps (ID samples train the models).
    Train,
    /// Validation maps (ID samples select hyperparameters).
    Val,
    /// Test maps (all samples; scaled to be more uneven).
    Test,
}

impl Split {
    /// All splits in report order.
    pub const ALL: [Split; 3] = [Split::Train, Split::Val, Split::Test];
    /// The name used in files and tables.
    pub fn name(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Val => "val",
            Split::Test => "test",
        }
    }
    /// Parses a split name.
    pub fn parse(s: &str) -> Option<Split> {
        Split::ALL.into_iter().find(|sp| sp.name() == s)
    }
    /// Stable code used in binary files.
    pub fn code(self) -> u8 {
        self as u8
    }
    /// Inverse of [`Split::code`].
    pub fn from_code(c: u8) -> Option<Split> {
        Split::ALL.get(c as usize).copied()
    }
}

impl Scenario {
    /// Reads, parses and validates a scenario file.
    pub fn load(path: &Path) -> Result<Scenario> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| Error::bad_input(path, format!("cannot read scenario: {e}")))?;
        let mut sc = Scenario::parse(&text, &path.display().to_string())?;
        sc.source = path.to_path_buf();
        Ok(sc)
    }

    /// Parses and validates scenario text; `file` names the source in errors.
    pub fn parse(text: &str, file: &str) -> Result<Scenario> {
        let sc: Scenario = toml::from_str(text).map_err(|e| {
            let line = e
                .span()
                .map(|s| text[..s.start.min(text.len())].lines().count().max(1));
            let msg = e.message().replace('\n', " ");
            match line {
                Some(l) => Error::config(file, format!("line {l}"), msg),
                None => Error::config(file, "toml", msg),
            }
        })?;
        let mut sc = sc;
        let base = Path::new(file).parent().unwrap_or(Path::new(""));
        sc.expand_verti_bench(base, file)?;
        sc.validate(file)?;
        Ok(sc)
    }

    /// Checks every value; the first invalid one is reported with its key.
    pub fn validate(&self, file: &str) -> Result<()> {
        let c = Check { file };
        let name = &self.scenario.name;
        if name.is_empty()
            || !name
                .chars()
                .all(|ch| ch.is_ascii_alphanumeric() || ch == '-' || ch == '_')
        {
            return Err(c.err(
                "scenario.name",
                "must be non-empty and use only letters, digits, '-' and '_'",
            ));
        }
        self.validate_terrain(&c)?;
        self.validate_vehicle(&c)?;
        self.validate_sim(&c)?;
        self.validate_trials(&c)?;
        self.validate_dataset(&c)?;
        self.validate_prior(&c)?;
        self.validate_learning(&c)?;
        self.validate_maps(&c)?;
        if let Some(a) = &self.arena {
            self.validate_arena(&c, a)?;
        }
        self.validate_import(&c)?;
        self.validate_models(&c)?;
        self.validate_navigation(&c)
    }

    /// Total number of maps: generated plus user maps.
    pub fn n_maps(&self) -> usize {
        self.terrain.n_train + self.terrain.n_val + self.terrain.n_test + self.user_maps.len()
    }

    /// The split of map `id` (generated maps come first: train, val, test; then user maps).
    pub fn split_of(&self, id: usize) -> Split {
        let t = &self.terrain;
        if id < t.n_train {
            Split::Train
        } else if id < t.n_train + t.n_val {
            Split::Val
        } else if id < t.n_train + t.n_val + t.n_test {
            Split::Test
        } else {
            let u = &self.user_maps[id - t.n_train - t.n_val - t.n_test];
            // validate() guarantees a known split name.
            Split::parse(&u.split).unwrap_or(Split::Test)
        }
    }

    /// A fingerprint of everything that determines the generated data; stored in every output
    /// file so that a re-run never trusts files made under another scenario.
    pub fn data_fingerprint(&self) -> u64 {
        let key = serde_json::json!({
            "seed": self.scenario.seed,
            "terrain": self.terrain,
            "vehicle": self.vehicle,
            "sim": self.sim,
            "trials": self.trials,
            "dataset": self.dataset,
            "user_maps": self.user_maps,
            "arena": self.arena,
        });
        fnv1a64(key.to_string().as_bytes())
    }

    /// Resolves a path given in the scenario relative to the scenario file's folder.
    pub fn resolve(&self, rel: &str) -> PathBuf {
        let p = Path::new(rel);
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            self.source.parent().unwrap_or(Path::new(".")).join(p)
        }
    }
}

/// FNV-1a, 64 bit: a stable hash for fingerprints and file checksums.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    const MIN: &str = "[scenario]\nname = \"t\"\nseed = 1\n";

    #[test]
    fn defaults_are_valid() {
        let sc = Scenario::parse(MIN, "x.toml").unwrap();
        assert_eq!(sc.n_maps(), 30);
        assert_eq!(sc.split_of(0), Split::Train);
        assert_eq!(sc.split_of(15), Split::Val);
        assert_eq!(sc.split_of(29), Split::Test);
    }

    #[test]
    fn unknown_key_is_named() {
        let e = Scenario::parse(&format!("{MIN}[terrain]\nsize_mm = 3.0\n"), "x.toml").unwrap_err();
        let s = e.to_string();
        assert!(s.contains("size_mm") && s.contains("x.toml"), "{s}");
        assert_eq!(e.exit_code(), 2);
        assert!(!s.contains('\n'));
    }

    #[test]
    fn bad_values_are_named() {
        for (body, key) in [
            ("[terrain]\nsize_m = -5.0\n", "terrain.size_m"),
            ("[terrain]\ncell_m = nan\n", "terrain.cell_m"),
            ("[trials]\nper_map = 0\n", "trials.per_map"),
            (
                "[trials]\nsteer_period_s = [5.0, 2.0]\n",
                "trials.steer_period_s",
            ),
            ("[sim]\ndt_s = 0.05\n", "sim.dt_s"),
            ("[learning]\nflow_patience = 0\n", "learning.flow_patience"),
            (
                "[learning]\nflow_min_delta = -1.0\n",
                "learning.flow_min_delta",
            ),
            (
                "[learning]\nupi_physics_on = \"heads\"\n",
                "learning.upi_physics_on",
            ),
            ("[learning]\nwarmup = \"early\"\n", "learning.warmup"),
            ("[learning]\nschedule = \"later\"\n", "learning.schedule"),
            (
                "[learning]\nschedules = [\"joint\", \"heads\"]\n",
                "learning.schedules[1]",
            ),
            (
                "[learning]\nschedules = [\"joint\", \"joint\"]\n",
                "learning.schedules",
            ),
            (
                "[learning]\nschedule = \"heads_first\"\nschedules = [\"joint\"]\n",
                "learning.schedule",
            ),
            (
                "[learning]\njoint_encoder = \"frozen\"\n",
                "learning.joint_encoder",
            ),
            (
                "[learning]\nevidence_start = \"late\"\n",
                "learning.evidence_start",
            ),
            (
                "[learning]\nevidence_start = \"above_prior\"\ninit_at_prior = true\n",
                "learning.evidence_start",
            ),
            (
                "[[learning.points]]\nmethod = \"PI\"\nlr = 1e-4\nkappa = 0.1\nschedule = \"heads_first\"\n",
                "learning.points[0].schedule",
            ),
            ("[learning]\nstop_on = \"test_error\"\n", "learning.stop_on"),
            (
                "[learning]\nstop_min_delta = -1.0\n",
                "learning.stop_min_delta",
            ),
            (
                "[learning]\nscale_bias_init = nan\n",
                "learning.scale_bias_init",
            ),
            ("[prior]\nfit = \"test\"\n", "prior.fit"),
            ("[prior]\ns_max_grid_deg = []\n", "prior.s_max_grid_deg"),
            (
                "[prior]\ns_max_grid_deg = [20.0, 10.0]\n",
                "prior.s_max_grid_deg[1]",
            ),
            (
                "[prior]\ns_max_grid_deg = [1e-300]\n",
                "prior.s_max_grid_deg[0]",
            ),
            (
                "[prior]\nh_max_grid_m = [5e-324]\n",
                "prior.h_max_grid_m[0]",
            ),
            ("[prior]\nh_max_m = 1e-9\n", "prior.h_max_m"),
            (
                "[prior]\ns_max_grid_deg = [0.0, 10.0]\n",
                "prior.s_max_grid_deg[0]",
            ),
            (
                "[prior]\ns_max_grid_deg = [10.0, 91.0]\n",
                "prior.s_max_grid_deg[1]",
            ),
            (
                "[prior]\ns_max_grid_deg = [10.0, 10.0]\n",
                "prior.s_max_grid_deg",
            ),
            ("[prior]\nh_max_grid_m = []\n", "prior.h_max_grid_m"),
            ("[prior]\nh_max_grid_m = [-0.1]\n", "prior.h_max_grid_m[0]"),
            ("[prior]\nh_max_grid_m = [nan]\n", "prior.h_max_grid_m[0]"),
            // A vegetation grid on rock maps would be ignored without a word.
            ("[prior]\nh_max_grid_m = [0.1, 0.2]\n", "has no [arena]"),
        ] {
            let e = Scenario::parse(&format!("{MIN}{body}"), "x.toml").unwrap_err();
            assert!(e.to_string().contains(key), "{e} should name {key}");
        }
    }

    #[test]
    fn bad_learning_points_are_named() {
        let pt = |body: &str| format!("{MIN}[[learning.points]]\n{body}");
        for (body, key, says) in [
            (
                "method = \"PIETRA\"\nlr = 1e-4\nw_ent = 1e-4\n",
                "learning.points[0].kappa",
                "needs a value",
            ),
            (
                "method = \"EVORA\"\nlr = 1e-4\nkappa = 0.1\nw_ent = 1e-4\n",
                "learning.points[0].kappa",
                "no such term",
            ),
            (
                "method = \"Vanilla\"\nlr = 1e-4\nw_ent = 1e-4\n",
                "learning.points[0].w_ent",
                "no such term",
            ),
            (
                "method = \"Vanilla\"\nlr = 0.0\n",
                "learning.points[0].lr",
                "",
            ),
            (
                "method = \"NatPN\"\nlr = 1e-4\n",
                "learning.points[0].method",
                "",
            ),
        ] {
            let e = Scenario::parse(&pt(body), "x.toml").unwrap_err();
            let s = e.to_string();
            assert!(s.contains(key) && s.contains(says), "{s} should name {key}");
            assert_eq!(e.exit_code(), 2);
        }
        let variants = format!(
            "{MIN}[learning]\ninit_at_prior = true\nstop_evidence_gradient = true\nupi_physics_on = \"network\"\n"
        );
        let l = Scenario::parse(&variants, "x.toml").unwrap().learning;
        assert!(l.init_at_prior && l.stop_evidence_gradient && l.upi_physics_on == "network");
        let ok = pt("method = \"PI\"\nlr = 1e-3\nkappa = 0.5\n");
        assert_eq!(
            Scenario::parse(&ok, "x.toml")
                .unwrap()
                .learning
                .points
                .len(),
            1
        );
    }

    #[test]
    fn fingerprint_tracks_data_settings_only() {
        let a = Scenario::parse(MIN, "x").unwrap();
        let mut b = a.clone();
        b.rerun.file = Some("r.rrd".into());
        assert_eq!(a.data_fingerprint(), b.data_fingerprint());
        b.trials.speed_mps = 1.0;
        assert_ne!(a.data_fingerprint(), b.data_fingerprint());
    }

    #[test]
    fn the_car_model_is_read_named_when_wrong_and_the_multibody_car_keeps_its_old_key() {
        let a = Scenario::parse(MIN, "x").unwrap();
        assert_eq!(a.sim.car, CarModel::BallCast);
        let named = |v: &str| Scenario::parse(&format!("{MIN}[sim]\ncar = \"{v}\"\n"), "x");
        let b = named("ball_cast").unwrap();
        assert_eq!(a.data_fingerprint(), b.data_fingerprint());
        let m = named("multibody").unwrap();
        assert_eq!(m.sim.car, CarModel::Multibody);
        assert_ne!(a.data_fingerprint(), m.data_fingerprint());
        // The multibody car is left out of the key: the runs from before the setting, all of
        // them multibody, keep their fingerprints.
        assert!(!serde_json::to_string(&m.sim).unwrap().contains("car"));
        assert!(
            serde_json::to_string(&a.sim)
                .unwrap()
                .contains("\"car\":\"ball_cast\"")
        );
        let e = named("raycast").unwrap_err().to_string();
        assert!(
            e.contains("unknown variant `raycast`") && e.contains("line"),
            "{e}"
        );
    }

    #[test]
    fn the_noise_sampler_is_read_named_when_wrong_and_the_ziggurat_keeps_its_old_key() {
        // What navigation's fingerprint hashes: the section's JSON.
        let fp = |s: &Scenario| serde_json::to_string(&s.navigation).unwrap();
        let a = Scenario::parse(MIN, "x").unwrap();
        assert_eq!(a.navigation.noise_sampler, NoiseSampler::BoxMuller);
        let named = |v: &str| {
            Scenario::parse(
                &format!("{MIN}[navigation]\nnoise_sampler = \"{v}\"\n"),
                "x",
            )
        };
        let b = named("box_muller").unwrap();
        assert_eq!(fp(&a), fp(&b));
        let z = named("ziggurat").unwrap();
        assert_eq!(z.navigation.noise_sampler, NoiseSampler::Ziggurat);
        assert_ne!(fp(&a), fp(&z));
        // The ziggurat, every earlier run's sampler, is left out of the key.
        assert!(!fp(&z).contains("noise_sampler"));
        // The sampler is navigation's alone: the data keep their fingerprint.
        assert_eq!(a.data_fingerprint(), z.data_fingerprint());
        let e = named("polar").unwrap_err().to_string();
        assert!(
            e.contains("unknown variant `polar`") && e.contains("line"),
            "{e}"
        );
    }
}
