//! The navigation benchmark: `[navigation]` with `[[navigation.record]]`, and `[rerun]`, with
//! their checks.

use serde::{Deserialize, Serialize};

use super::{Check, bounds};
use crate::error::{Error, Result};
use crate::method::NAV_METHODS;

/// `[rerun]`: recordings (also `--rerun FILE` on the command line).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RerunConfig {
    /// Write a `.rrd` recording of the generate stage to this file (relative to the out folder).
    pub file: Option<String>,
    /// Maps to record; empty means the first map of each split.
    pub maps: Vec<usize>,
}

/// `[navigation]`: the closed-loop benchmark (paper sec. sim_nav_results): start-goal pairs on
/// the test maps, CVaR maps per method and risk level, MPPI driving the simulated car.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NavigationConfig {
    /// Methods: PIETRA, PIETRA+avoid, EVORA (always with OOD avoidance, as in its paper), PI,
    /// Vanilla, Physics prior, and the references Oracle and Terrain-blind (the default: these
    /// eight), and optionally Uniform prior.
    pub methods: Vec<String>,
    /// Risk tolerances alpha of the CVaR (paper: 0.4, 0.6, 0.8).
    pub alphas: Vec<f64>,
    /// Test maps used, the first ones of the test split (paper: 10).
    pub maps: usize,
    /// Start-goal pairs per map (paper: 10).
    pub pairs_per_map: usize,
    /// Straight-line distance from start to goal (paper: 40 m).
    pub pair_distance_m: f64,
    /// Starts and goals keep this distance from the map edge.
    pub pair_margin_m: f64,
    /// Starts and goals lie where the footprint unevenness is at most this multiple of the ID
    /// threshold tau, so no trial starts high-centred on a boulder. (Measured on quick.toml: 2
    /// accepts 77 % of random footprints on a test map and 89 % on a training map; 1 accepts 4 %
    /// on a test map, whose ground texture is scaled too.)
    pub pair_unevenness_factor: f64,
    /// Cell size of the CVaR maps (the car is 3.4 m long).
    pub cell_m: f64,
    /// Heading bins of the CVaR maps (paper: 13).
    pub n_yaw: usize,
    /// A trial that has not reached the goal after this long fails ("time_limit").
    pub time_limit_s: f64,
    /// The goal counts as reached within this distance of the chassis centre.
    pub goal_radius_m: f64,
    /// |roll| or |pitch| above this fails the trial ("attitude_limit"; paper: 30 degrees). Also
    /// the planner's limit on the right-tail CVaR of psi3 and psi4.
    pub attitude_limit_deg: f64,
    /// A separate |pitch| limit (the arena's: 45 degrees); `attitude_limit_deg` when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pitch_limit_deg: Option<f64>,
    /// Commanded to move but slower than `trials.stuck_speed_mps` for this long: "stuck".
    pub stuck_time_s: f64,
    /// Replanning rate in simulated time (paper: 10 Hz).
    pub replan_hz: f64,
    /// MPPI rollouts (paper: 1024).
    pub rollouts: usize,
    /// Planning horizon (paper: 5 s).
    pub horizon_s: f64,
    /// Step of the planner's bicycle model (paper: 0.1 s).
    pub dt_s: f64,
    /// Speed bound (paper: 1 m/s).
    pub v_max_mps: f64,
    /// Steering bound (paper: 30 degrees).
    pub delta_max_deg: f64,
    /// Standard deviation of the speed (m/s) and steering (rad) perturbations.
    pub noise_std: [f64; 2],
    /// Correlation of consecutive perturbations (AR(1)).
    pub noise_correlation: f64,
    /// How the perturbations' standard normals are drawn: `"box_muller"` (the default: in bulk
    /// and in f32, `plan::noise`; docs/performance.md) or `"ziggurat"` (`rand_distr`'s f64
    /// ziggurat, one draw at a time; the default before). Left out of the fingerprint when the
    /// ziggurat, the sampler of every run before the setting.
    #[serde(skip_serializing_if = "NoiseSampler::is_ziggurat")]
    pub noise_sampler: NoiseSampler,
    /// MPPI temperature (seconds of cost).
    pub lambda: f64,
    /// Weight of the distance-to-goal term per second.
    pub distance_weight: f64,
    /// The remaining distance the distance term and the cost-to-go use: `"grid"` (the default:
    /// the shortest time to the goal over the CVaR map's cells, `plan::CostToGo`, chosen by the
    /// planner study, docs/studies.md) or `"straight"` (the paper's straight line to the goal).
    pub cost_to_go: CostToGoKind,
    /// Cost of a rollout step that breaks a constraint or leaves the map.
    pub violation_cost: f64,
    /// Extra cost per second in cells flagged OOD, for the methods with OOD avoidance: 1 makes
    /// a second on OOD terrain count as two. (Measured on quick.toml: 10 paralyses EVORA and
    /// PIETRA+avoid where most cells are OOD — 79 of 90 EVORA trials timed out standing still.)
    pub ood_cost: f64,
    /// The planner keeps the chassis centre this far inside the map (half the footprint
    /// diagonal plus `trials.edge_margin_m` at least, or the car "leaves the map" first).
    pub bounds_margin_m: f64,
    /// Trials to record to Rerun (`navigation/recordings/`); absent: the first pair of the
    /// first map at the first alpha, for every method; `[]`: none.
    pub record: Option<Vec<RecordSpec>>,
    /// Sampled MPPI rollouts drawn per replanning step in recordings.
    pub record_rollouts: usize,
    /// `[[navigation.task]]`: start-goal tasks named by the scenario, driven after the seeded
    /// pairs of their map (pair indices `pairs_per_map`, `pairs_per_map + 1`, ... in file order).
    #[serde(rename = "task", skip_serializing_if = "Vec::is_empty")]
    pub tasks: Vec<TaskConfig>,
}

/// One `[[navigation.task]]`: a start and a goal on a navigated test map, and the car's heading
/// at the start (facing the goal when absent).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskConfig {
    /// Map id (as in trials.csv): one of the test maps navigation drives on.
    pub map: usize,
    /// Start position on the map, metres from its south-west corner.
    pub start: [f64; 2],
    /// Goal position.
    pub goal: [f64; 2],
    /// Heading at the start, degrees counter-clockwise from +x.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub yaw_deg: Option<f64>,
}

/// What the planner measures the remaining way to the goal with (always part of the stage's
/// fingerprint: no file of a run from before the setting existed is taken for either).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CostToGoKind {
    /// The straight-line distance (the paper's).
    Straight,
    /// The shortest time over the CVaR map's cells, in metres at full speed (the default).
    #[default]
    Grid,
}

/// `navigation.noise_sampler`: how MPPI draws its standard normals (`plan::noise`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NoiseSampler {
    /// `rand_distr`'s standard normal, an f64 ziggurat, cast to f32.
    Ziggurat,
    /// Box–Muller in f32 over the generator's bulk fill, two normals per 64-bit word. The
    /// default.
    #[default]
    BoxMuller,
}

impl NoiseSampler {
    /// Whether this is the ziggurat (left out of the fingerprint, so that runs from before the
    /// setting keep their files and a run of the default never reuses them).
    pub fn is_ziggurat(&self) -> bool {
        *self == NoiseSampler::Ziggurat
    }
}

/// One trial to record: method, alpha, map id (as in trials.csv) and pair index.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecordSpec {
    /// Method name.
    pub method: String,
    /// Risk tolerance.
    pub alpha: f64,
    /// Map id.
    pub map: usize,
    /// Pair index on that map.
    pub pair: usize,
}

impl NavigationConfig {
    /// The |pitch| limit: `pitch_limit_deg`, else `attitude_limit_deg`.
    pub fn pitch_limit_deg(&self) -> f64 {
        self.pitch_limit_deg.unwrap_or(self.attitude_limit_deg)
    }

    /// The scenario's tasks on map `id`, in file order (with their index in the file).
    pub fn tasks_on(&self, id: usize) -> impl Iterator<Item = (usize, &TaskConfig)> {
        self.tasks
            .iter()
            .enumerate()
            .filter(move |(_, t)| t.map == id)
    }

    /// The tasks driven on map `id`: the seeded pairs, then the scenario's tasks there.
    pub fn pairs_on(&self, id: usize) -> usize {
        self.pairs_per_map + self.tasks_on(id).count()
    }
}

impl Default for NavigationConfig {
    fn default() -> Self {
        Self {
            methods: NAV_METHODS[..6]
                .iter()
                .chain(&crate::method::REFERENCES)
                .map(|s| s.to_string())
                .collect(),
            alphas: vec![0.4, 0.6, 0.8],
            maps: 10,
            pairs_per_map: 10,
            pair_distance_m: 40.0,
            pair_margin_m: 5.0,
            pair_unevenness_factor: 2.0,
            cell_m: 1.0,
            n_yaw: 13,
            time_limit_s: 120.0,
            goal_radius_m: 2.0,
            attitude_limit_deg: 30.0,
            pitch_limit_deg: None,
            stuck_time_s: 5.0,
            replan_hz: 10.0,
            rollouts: 1024,
            horizon_s: 5.0,
            dt_s: 0.1,
            v_max_mps: 1.0,
            delta_max_deg: 30.0,
            noise_std: [0.3, 0.3],
            noise_correlation: 0.9,
            noise_sampler: NoiseSampler::BoxMuller,
            lambda: 0.5,
            distance_weight: 0.1,
            cost_to_go: CostToGoKind::Grid,
            violation_cost: 1000.0,
            ood_cost: 1.0,
            bounds_margin_m: 3.0,
            record: None,
            record_rollouts: 16,
            tasks: Vec::new(),
        }
    }
}

impl super::Scenario {
    /// The `[navigation]` checks.
    pub(super) fn validate_navigation(&self, c: &Check) -> Result<()> {
        let n = &self.navigation;
        if n.methods.is_empty() {
            return Err(c.err("navigation.methods", "needs at least one method"));
        }
        c.distinct("navigation.methods", &n.methods)?;
        c.distinct("navigation.alphas", &n.alphas)?;
        if n.alphas.len() > bounds::ALPHAS {
            return Err(c.err(
                "navigation.alphas",
                format!("at most {} values", bounds::ALPHAS),
            ));
        }
        let known = self.known_nav_methods();
        for (i, m) in n.methods.iter().enumerate() {
            if !known.contains(m) {
                return Err(c.err(
                    &format!("navigation.methods[{i}]"),
                    format!("unknown method \"{m}\" ({})", known.join(", ")),
                ));
            }
        }
        if n.alphas.is_empty() {
            return Err(c.err("navigation.alphas", "needs at least one value"));
        }
        for a in &n.alphas {
            c.within("navigation.alphas", *a, 1e-3, 1.0)?;
        }
        c.count("navigation.maps", n.maps, 1, bounds::NAV_MAPS)?;
        // Without seeded pairs the scenario's tasks are the benchmark.
        let least = usize::from(n.tasks.is_empty());
        c.count(
            "navigation.pairs_per_map",
            n.pairs_per_map,
            least,
            bounds::PAIRS_PER_MAP,
        )?;
        c.positive("navigation.pair_distance_m", n.pair_distance_m)?;
        c.non_negative("navigation.pair_margin_m", n.pair_margin_m)?;
        c.positive(
            "navigation.pair_unevenness_factor",
            n.pair_unevenness_factor,
        )?;
        c.within("navigation.cell_m", n.cell_m, 0.05, 10.0)?;
        c.count("navigation.n_yaw", n.n_yaw, 1, bounds::YAW_BINS)?;
        c.positive("navigation.time_limit_s", n.time_limit_s)?;
        c.within(
            "navigation.time_limit_s",
            n.time_limit_s,
            0.0,
            bounds::TIME_LIMIT_S,
        )?;
        c.positive("navigation.goal_radius_m", n.goal_radius_m)?;
        c.within(
            "navigation.attitude_limit_deg",
            n.attitude_limit_deg,
            1.0,
            90.0,
        )?;
        if let Some(p) = n.pitch_limit_deg {
            c.within("navigation.pitch_limit_deg", p, 1.0, 90.0)?;
        }
        c.positive("navigation.stuck_time_s", n.stuck_time_s)?;
        c.within(
            "navigation.replan_hz",
            n.replan_hz,
            0.1,
            1.0 / self.sim.dt_s,
        )?;
        c.count("navigation.rollouts", n.rollouts, 1, bounds::ROLLOUTS)?;
        c.count(
            "navigation.record_rollouts",
            n.record_rollouts,
            0,
            n.rollouts,
        )?;
        self.validate_planner(c)?;
        self.validate_pair_geometry(c)?;
        self.validate_tasks(c)?;
        self.validate_records(c)
    }

    /// The ids of the maps navigation drives on: the first `navigation.maps` test maps.
    pub fn nav_map_ids(&self) -> Vec<usize> {
        (0..self.n_maps())
            .filter(|&i| self.split_of(i) == super::Split::Test)
            .take(self.navigation.maps)
            .collect()
    }

    /// `[[navigation.task]]`: on a navigated test map (not an arena: its task is
    /// `arena.start_m` and `arena.goal_m`), finite ends inside a generated map by the bounds
    /// margin, apart by more
    /// than the goal radius, a finite heading, at most a grid's worth per map. Whether an end
    /// lies off a user map, inside the bounds margin or on uneven ground is checked where the
    /// map is loaded (`navigate::domain::pairs`).
    fn validate_tasks(&self, c: &Check) -> Result<()> {
        let n = &self.navigation;
        if n.tasks.is_empty() {
            return Ok(());
        }
        if self.arena.is_some() {
            return Err(c.err(
                "navigation.task",
                "an arena's task is arena.start_m and arena.goal_m: leave [[navigation.task]] out",
            ));
        }
        let ids = self.nav_map_ids();
        for (i, t) in n.tasks.iter().enumerate() {
            let key = format!("navigation.task[{i}]");
            if !ids.contains(&t.map) {
                return Err(c.err(
                    &format!("{key}.map"),
                    format!(
                        "map {} is not a navigated test map (navigation drives on maps {ids:?})",
                        t.map
                    ),
                ));
            }
            let generated = t.map < self.terrain.n_train + self.terrain.n_val + self.terrain.n_test;
            for (end, p) in [("start", t.start), ("goal", t.goal)] {
                for v in p {
                    c.finite(&format!("{key}.{end}"), v)?;
                }
                let (size, b) = (self.terrain.size_m, n.bounds_margin_m);
                if generated && !p.iter().all(|&v| (b..=size - b).contains(&v)) {
                    return Err(c.err(
                        &format!("{key}.{end}"),
                        format!(
                            "({}, {}) is off map {} or within navigation.bounds_margin_m of its edge ({b} to {} m each way)",
                            p[0],
                            p[1],
                            t.map,
                            size - b
                        ),
                    ));
                }
            }
            let d = (t.goal[0] - t.start[0]).hypot(t.goal[1] - t.start[1]);
            if d <= n.goal_radius_m {
                return Err(c.err(
                    &format!("{key}.goal"),
                    format!(
                        "is {d} m from the start, within navigation.goal_radius_m ({} m): the trial would end at once",
                        n.goal_radius_m
                    ),
                ));
            }
            if let Some(y) = t.yaw_deg {
                c.finite(&format!("{key}.yaw_deg"), y)?;
            }
            if n.pairs_on(t.map) > bounds::PAIRS_PER_MAP {
                return Err(c.err(
                    &key,
                    format!(
                        "map {} has more than {} seeded pairs and tasks",
                        t.map,
                        bounds::PAIRS_PER_MAP
                    ),
                ));
            }
        }
        Ok(())
    }

    /// MPPI's settings: horizon, speed and steering limits, noise, weights and costs.
    fn validate_planner(&self, c: &Check) -> Result<()> {
        let n = &self.navigation;
        c.positive("navigation.dt_s", n.dt_s)?;
        c.within("navigation.horizon_s", n.horizon_s, 0.0, 60.0)?;
        c.positive("navigation.horizon_s", n.horizon_s)?;
        if n.horizon_s < n.dt_s || n.horizon_s / n.dt_s > bounds::HORIZON_STEPS {
            return Err(c.err(
                "navigation.horizon_s",
                format!(
                    "must hold between 1 and {} steps of navigation.dt_s",
                    bounds::HORIZON_STEPS
                ),
            ));
        }
        c.positive("navigation.v_max_mps", n.v_max_mps)?;
        c.within(
            "navigation.delta_max_deg",
            n.delta_max_deg,
            0.0,
            self.vehicle.max_steer_deg,
        )?;
        c.range("navigation.noise_std", n.noise_std, 0.0, 100.0)?;
        c.within(
            "navigation.noise_correlation",
            n.noise_correlation,
            0.0,
            0.999,
        )?;
        c.positive("navigation.lambda", n.lambda)?;
        c.non_negative("navigation.distance_weight", n.distance_weight)?;
        c.non_negative("navigation.violation_cost", n.violation_cost)?;
        c.non_negative("navigation.ood_cost", n.ood_cost)?;
        Ok(())
    }

    /// The bounds margin against the car's size, the pair margin against it, and the pairs' room.
    fn validate_pair_geometry(&self, c: &Check) -> Result<()> {
        let n = &self.navigation;
        let half_car = self.vehicle.half_diagonal_m();
        if !(n.bounds_margin_m.is_finite()
            && n.bounds_margin_m >= half_car + self.trials.edge_margin_m)
        {
            return Err(c.err(
                "navigation.bounds_margin_m",
                format!(
                    "must be at least {:.2} m (half the footprint diagonal plus trials.edge_margin_m), got {}",
                    half_car + self.trials.edge_margin_m,
                    n.bounds_margin_m
                ),
            ));
        }
        if n.pair_margin_m < n.bounds_margin_m {
            return Err(c.err(
                "navigation.pair_margin_m",
                format!(
                    "must be at least navigation.bounds_margin_m ({}), got {}",
                    n.bounds_margin_m, n.pair_margin_m
                ),
            ));
        }
        let room = (self.terrain.size_m - 2.0 * n.pair_margin_m) * std::f64::consts::SQRT_2;
        // (An arena's one start-goal pair is its fixed start and goal.)
        if self.arena.is_none()
            && self.terrain.n_test > 0
            && n.pairs_per_map > 0
            && n.pair_distance_m > 0.95 * room
        {
            return Err(c.err(
                "navigation.pair_distance_m",
                format!(
                    "{} m does not fit on a {} m map with {} m margins (at most {:.1} m)",
                    n.pair_distance_m,
                    self.terrain.size_m,
                    n.pair_margin_m,
                    0.95 * room
                ),
            ));
        }
        Ok(())
    }

    /// `[[navigation.record]]`: each chosen trial is one the scenario runs.
    fn validate_records(&self, c: &Check) -> Result<()> {
        let n = &self.navigation;
        if let Some(rec) = &n.record {
            for (i, r) in rec.iter().enumerate() {
                let key = format!("navigation.record[{i}]");
                if !n.methods.contains(&r.method) {
                    return Err(c.err(
                        &key,
                        format!("method \"{}\" is not in navigation.methods", r.method),
                    ));
                }
                if !n.alphas.contains(&r.alpha) {
                    return Err(c.err(
                        &key,
                        format!("alpha {} is not in navigation.alphas", r.alpha),
                    ));
                }
                if r.pair >= n.pairs_on(r.map) {
                    return Err(c.err(
                        &key,
                        format!(
                            "pair {} does not exist on map {} (navigation.pairs_per_map = {}, {} [[navigation.task]] there)",
                            r.pair,
                            r.map,
                            n.pairs_per_map,
                            n.tasks_on(r.map).count()
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// For the stages that navigate: every navigation method that plans with a learned model
    /// has that model's method in `learning.methods` (checked before anything is written; a
    /// learning-only scenario may leave the default navigation methods alone).
    pub fn check_navigation_models(&self) -> Result<()> {
        let file = self.source.display().to_string();
        for (i, m) in self.navigation.methods.iter().enumerate() {
            let model = m.strip_suffix("+avoid").unwrap_or(m);
            let model = model.strip_suffix(" heads-only").unwrap_or(model);
            let user = self.user_nav_method(m).is_some();
            if !user
                && !model.ends_with(" prior")
                && !crate::method::is_reference(model)
                && !self.learning.methods.iter().any(|x| x == model)
            {
                return Err(Error::config(
                    &file,
                    format!("navigation.methods[{i}]"),
                    format!(
                        "\"{m}\" plans with the {model} model: add \"{model}\" to learning.methods"
                    ),
                ));
            }
        }
        Ok(())
    }
}
