//! The rapier car on a scenario's maps, stepped one control period at a time (the library's
//! `sim::Stepper`): one car for `pietra.TerrainEnv` (`Simulator`), many stepped in parallel for
//! `pietra.VectorTerrainEnv` (`Fleet`, in `fleet.rs`). Both step the same [`EnvCar`], so a car
//! of a fleet is bit for bit the single environment given the same resets and actions.

use std::collections::HashMap;
use std::sync::Arc;

use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use pietra::dataset::FeatureLayout;
use pietra::sim::{Command, Driver, Stepper};
use pietra::terrain::Map;

use super::{Id, Real, guarded, value_error};

/// The environment's driver hooks: no task of its own (the goal is [`EnvCar`]'s).
struct NoTask;

impl Driver for NoTask {
    fn command(&mut self, _t_s: f64, _state: &pietra::sim::CarState) -> Command {
        Command {
            speed_mps: 0.0,
            steer_rad: 0.0,
        }
    }
}

/// The shipped arena scenario (the paper's hardware experiment, simulated): `Arena-v0`'s.
const ARENA: &str = include_str!("../../scenarios/arena.toml");

/// The scenario of `scenario` (a file); without one the library's defaults (rock maps), or
/// with `arena` the shipped `scenarios/arena.toml`.
pub fn load_scenario(scenario: Option<&str>, arena: bool) -> PyResult<pietra::Scenario> {
    let loaded = match (scenario, arena) {
        (Some(p), _) => pietra::Scenario::load(std::path::Path::new(p)),
        (None, true) => pietra::Scenario::parse(ARENA, "scenarios/arena.toml"),
        (None, false) => {
            pietra::Scenario::parse("[scenario]\nname = \"rock_maps\"\nseed = 1\n", "<defaults>")
        }
    };
    loaded.map_err(super::py_err)
}

/// An environment's scenario and what it derives from it once: the feature layout and the
/// maps made so far (shared by every car on them).
pub struct World {
    pub sc: pietra::Scenario,
    pub layout: FeatureLayout,
    maps: HashMap<usize, Arc<Map>>,
}

impl World {
    pub fn new(scenario: Option<&str>, arena: bool) -> PyResult<World> {
        let sc = load_scenario(scenario, arena)?;
        let layout = FeatureLayout::new(&sc.dataset, &sc.vehicle);
        Ok(World {
            sc,
            layout,
            maps: HashMap::new(),
        })
    }

    /// `map_id` checked against the scenario's maps.
    pub fn check_map(&self, map_id: usize) -> PyResult<()> {
        if map_id >= self.sc.n_maps() {
            return Err(value_error(format!(
                "map {map_id} does not exist (the scenario has {} maps)",
                self.sc.n_maps()
            )));
        }
        Ok(())
    }

    /// `trial` checked against the scenario's spawn poses per map.
    pub fn check_trial(&self, trial: usize) -> PyResult<()> {
        if trial >= self.sc.trials.per_map {
            return Err(value_error(format!(
                "trial {trial} does not exist (the scenario has {} per map)",
                self.sc.trials.per_map
            )));
        }
        Ok(())
    }

    /// Map `map_id`, made as `generate` makes it the first time it is asked for.
    pub fn map(&mut self, py: Python<'_>, map_id: usize) -> PyResult<Arc<Map>> {
        self.check_map(map_id)?;
        if let Some(m) = self.maps.get(&map_id) {
            return Ok(m.clone());
        }
        let sc = &self.sc;
        let map = guarded(py, || pietra::dataset::scenario_map(sc, map_id))?;
        let map = Arc::new(map.map_err(super::py_err)?);
        self.maps.insert(map_id, map.clone());
        Ok(map)
    }

    /// A car at spawn pose `trial` of map `map_id` at time 0, with `goal` (checked: finite and
    /// on the map) reached within `radius_m`.
    pub fn car(
        &mut self,
        py: Python<'_>,
        map_id: usize,
        trial: usize,
        goal: Option<(f64, f64)>,
        radius_m: f64,
    ) -> PyResult<EnvCar> {
        self.check_trial(trial)?;
        if !(radius_m.is_finite() && radius_m > 0.0) {
            return Err(value_error(format!(
                "goal_radius_m must be finite and above 0, got {radius_m}"
            )));
        }
        let map = self.map(py, map_id)?;
        let goal = goal.map(|g| check_goal(&map, g)).transpose()?;
        let sc = &self.sc;
        let stepper = guarded(py, || {
            Stepper::new(&map, &sc.vehicle, &sc.sim, &sc.trials, map.spawns[trial])
        })?;
        let mut car = EnvCar {
            map,
            map_id,
            trial,
            stepper,
            goal,
            radius_m,
            distance_m: f64::NAN,
            end: None,
            actions: Vec::new(),
        };
        car.distance_m = car.goal_distance();
        Ok(car)
    }

    /// The commands' limits: (largest speed in m/s, largest steering angle in rad).
    pub fn limits(&self) -> (f64, f64) {
        let v = self.sc.trials.speed_mps.max(self.sc.navigation.v_max_mps);
        (v, self.sc.vehicle.max_steer_deg.to_radians())
    }
}

/// A goal: finite and on the map (within the edge margin an episode ends at).
fn check_goal(map: &Map, (x, y): (f64, f64)) -> PyResult<[f64; 2]> {
    let (sx, sy) = (map.size_x_m(), map.size_y_m());
    if !(x.is_finite() && y.is_finite()) {
        return Err(value_error(format!("goal must be finite, got ({x}, {y})")));
    }
    if !((0.0..=sx).contains(&x) && (0.0..=sy).contains(&y)) {
        return Err(value_error(format!(
            "goal ({x}, {y}) is off the map ([0, {sx}] x [0, {sy}] m)"
        )));
    }
    Ok([x, y])
}

/// One car's episode: the stepper on its map, its goal and the actions so far (what a pickled
/// environment replays).
#[derive(Clone)]
pub struct EnvCar {
    map: Arc<Map>,
    pub map_id: usize,
    pub trial: usize,
    stepper: Stepper,
    goal: Option<[f64; 2]>,
    radius_m: f64,
    /// The distance to the goal now (NaN without one).
    distance_m: f64,
    /// The episode's ending, once it has ended (the goal included).
    pub end: Option<&'static str>,
    pub actions: Vec<[f64; 2]>,
}

/// An observation row's parts, written by [`EnvCar::observe`].
pub struct ObsRow<'a> {
    pub patch: &'a mut [f32],
    pub pose: &'a mut [f64],
    pub velocity: &'a mut [f64],
    pub goal: &'a mut [f64],
}

impl EnvCar {
    fn goal_distance(&self) -> f64 {
        let p = self.stepper.state().pos_m;
        self.goal
            .map_or(f64::NAN, |g| (g[0] - p[0]).hypot(g[1] - p[1]))
    }

    /// Applies (speed m/s, steering rad) for one physics step; returns the reward (the
    /// decrease of the distance to the goal, 0 without one) and the ending if this step ended
    /// the episode. Refused once the episode has ended.
    pub fn step(
        &mut self,
        sc: &pietra::Scenario,
        action: [f64; 2],
    ) -> Result<(f64, Option<&'static str>), String> {
        if let Some(e) = self.end {
            return Err(format!(
                "the episode ended ({e}): call reset() before step()"
            ));
        }
        if !(action[0].is_finite() && action[1].is_finite()) {
            return Err(format!(
                "the action must be finite, got speed {}, steering {}",
                action[0], action[1]
            ));
        }
        let cmd = Command {
            speed_mps: action[0],
            steer_rad: action[1],
        };
        self.actions.push(action);
        let mut end = self
            .stepper
            .step(&self.map, &sc.sim, &sc.trials, cmd, &NoTask)
            .map(|e| e.name());
        let mut reward = 0.0;
        if self.goal.is_some() {
            let d = self.goal_distance();
            reward = self.distance_m - d;
            self.distance_m = d;
            if end.is_none() && d <= self.radius_m {
                end = Some("goal");
            }
        }
        self.end = end;
        Ok((reward, end))
    }

    /// The observation now: the features under the car (as the dataset computes them at the
    /// pose the step log keeps, rounded to f32), the pose, the velocity and the goal relative
    /// to the car (zeros without one).
    pub fn observe(&self, layout: &FeatureLayout, o: ObsRow<'_>) {
        let s = self.stepper.state();
        let f = |v: f64| v as f32 as f64;
        pietra::dataset::extract_patch(
            &self.map,
            layout,
            f(s.pos_m[0]),
            f(s.pos_m[1]),
            f(s.rpy_rad[2]),
            o.patch,
        );
        o.pose[..3].copy_from_slice(&s.pos_m);
        o.pose[3..].copy_from_slice(&s.rpy_rad);
        o.velocity[..3].copy_from_slice(&s.vel_body_mps);
        o.velocity[3] = s.angvel_map_rps[2];
        let g = self
            .goal
            .map_or([0.0, 0.0], |g| [g[0] - s.pos_m[0], g[1] - s.pos_m[1]]);
        o.goal.copy_from_slice(&g);
    }

    pub fn time_s(&self) -> f64 {
        self.stepper.time_s()
    }

    pub fn goal(&self) -> Option<[f64; 2]> {
        self.goal
    }

    pub fn radius_m(&self) -> f64 {
        self.radius_m
    }
}

/// One observation as NumPy arrays: (patch `[C, H, W]` float32, pose `[6]`, velocity `[4]`,
/// goal `[2]` float64).
pub type Obs<'py> = (
    Bound<'py, PyArray3<f32>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
);

/// An episode's record (`Simulator::record`): map, trial, goal, goal radius, actions `[steps, 2]`.
pub type Record<'py> = (
    usize,
    usize,
    Option<(f64, f64)>,
    f64,
    Bound<'py, PyArray2<f64>>,
);

/// An episode's state, opaque: what `Simulator.get_state` returns and `set_state` restores.
#[pyclass(module = "pietra._pietra", frozen)]
pub struct EnvState {
    car: EnvCar,
    scenario: u64,
}

impl EnvState {
    /// `car`'s state in `world`.
    pub fn of(car: &EnvCar, world: &World) -> EnvState {
        EnvState {
            car: car.clone(),
            scenario: world.sc.data_fingerprint(),
        }
    }

    /// The car again, for a simulator of the same scenario.
    pub fn restore(&self, world: &World) -> PyResult<EnvCar> {
        if self.scenario != world.sc.data_fingerprint() {
            return Err(value_error(
                "state: from a simulator of another scenario".into(),
            ));
        }
        Ok(self.car.clone())
    }
}

/// The car on one map of a scenario, advanced one physics step (one control period) per call.
#[pyclass(module = "pietra._pietra")]
pub struct Simulator {
    world: World,
    car: Option<EnvCar>,
}

impl Simulator {
    fn car(&self) -> PyResult<&EnvCar> {
        self.car
            .as_ref()
            .ok_or_else(|| PyValueError::new_err("call reset() before step()"))
    }

    fn obs<'py>(&self, py: Python<'py>) -> PyResult<Obs<'py>> {
        let car = self.car()?;
        let (c, h, w) = patch_shape(&self.world.layout);
        let mut patch = vec![0.0f32; self.world.layout.len()];
        let (mut pose, mut vel, mut goal) = ([0.0; 6], [0.0; 4], [0.0; 2]);
        car.observe(
            &self.world.layout,
            ObsRow {
                patch: &mut patch,
                pose: &mut pose,
                velocity: &mut vel,
                goal: &mut goal,
            },
        );
        let patch = Array3::from_shape_vec((c, h, w), patch).map_err(super::shape_err)?;
        Ok((
            patch.into_pyarray(py),
            Array1::from(pose.to_vec()).into_pyarray(py),
            Array1::from(vel.to_vec()).into_pyarray(py),
            Array1::from(goal.to_vec()).into_pyarray(py),
        ))
    }
}

/// The features' shape (channels, rows along the heading, columns across it).
pub fn patch_shape(layout: &FeatureLayout) -> (usize, usize, usize) {
    (pietra::dataset::N_CHANNELS, layout.n_long, layout.n_lat)
}

#[pymethods]
impl Simulator {
    /// The simulator of the scenario file `scenario` (None: the defaults; `arena`: an arena's).
    #[new]
    #[pyo3(signature = (scenario = None, arena = false))]
    fn new(scenario: Option<&str>, arena: bool) -> PyResult<Self> {
        Ok(Simulator {
            world: World::new(scenario, arena)?,
            car: None,
        })
    }

    /// The scenario's maps: the generated ones (train, val, test, in that order of ids), then
    /// its user maps (`[[user_map]]`).
    #[getter]
    fn n_maps(&self) -> usize {
        self.world.sc.n_maps()
    }

    /// Spawn poses per map (the trials `generate` drives).
    #[getter]
    fn trials_per_map(&self) -> usize {
        self.world.sc.trials.per_map
    }

    /// The split of map `map_id`: "train", "val" or "test".
    fn split(&self, map_id: Id) -> PyResult<&'static str> {
        let Id(map_id) = map_id;
        self.world.check_map(map_id)?;
        Ok(self.world.sc.split_of(map_id).name())
    }

    /// The commands' limits: (largest speed in m/s, largest steering angle in rad).
    #[getter]
    fn limits(&self) -> (f64, f64) {
        self.world.limits()
    }

    /// The features' shape (channels, rows along the heading, columns across it).
    #[getter]
    fn patch_shape(&self) -> (usize, usize, usize) {
        patch_shape(&self.world.layout)
    }

    /// The physics step, one control period (s).
    #[getter]
    fn dt_s(&self) -> f64 {
        self.world.sc.sim.dt_s
    }

    /// A fingerprint of the scenario's data settings (equal scenarios, equal fingerprints).
    #[getter]
    fn fingerprint(&self) -> u64 {
        self.world.sc.data_fingerprint()
    }

    /// The drive `generate` runs for trial `trial` on rock map `map_id`: (speed m/s, steering
    /// amplitude rad, period s, phase rad) of `steer = amplitude sin(2 pi t / period + phase)`.
    fn trial_sinusoid(&self, map_id: Id, trial: Id) -> PyResult<(f64, f64, f64, f64)> {
        let (Id(map_id), Id(trial)) = (map_id, trial);
        let sc = &self.world.sc;
        if sc.arena.is_some() {
            return Err(value_error(
                "an arena's trials are waypoint drives, not sinusoids".into(),
            ));
        }
        self.world.check_map(map_id)?;
        self.world.check_trial(trial)?;
        let c = pietra::dataset::Collection::of(sc);
        let d = pietra::dataset::trial_sinusoid(&c, map_id, trial);
        Ok((d.speed_mps, d.amplitude_rad, d.period_s, d.phase_rad))
    }

    /// Places the car at spawn pose `trial` of map `map_id`, as `generate` does, at time 0,
    /// with an optional `goal` (x, y in m, on the map) reached within `goal_radius_m`; returns
    /// the first observation. A refused reset leaves no episode (step() needs a reset).
    #[pyo3(signature = (map_id, trial, goal = None, goal_radius_m = Real(1.0)))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        map_id: Id,
        trial: Id,
        goal: Option<(Real, Real)>,
        goal_radius_m: Real,
    ) -> PyResult<Obs<'py>> {
        self.car = None;
        let goal = goal.map(|(x, y)| (x.0, y.0));
        self.car = Some(
            self.world
                .car(py, map_id.0, trial.0, goal, goal_radius_m.0)?,
        );
        self.obs(py)
    }

    /// Applies (speed m/s, steering rad) for one physics step; returns the observation, the
    /// reward and the ending's name when this step ended the episode ("rollover", "stuck",
    /// "left_map", "non_finite", "time_limit", "goal"), else None. Refused before a reset and
    /// once the episode has ended.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        speed_mps: Real,
        steer_rad: Real,
    ) -> PyResult<(Obs<'py>, f64, Option<&'static str>)> {
        let (Real(speed_mps), Real(steer_rad)) = (speed_mps, steer_rad);
        let sc = &self.world.sc;
        let car = self
            .car
            .as_mut()
            .ok_or_else(|| PyValueError::new_err("call reset() before step()"))?;
        let r = guarded(py, || car.step(sc, [speed_mps, steer_rad]))?;
        let (reward, end) = r.map_err(value_error)?;
        Ok((self.obs(py)?, reward, end))
    }

    /// Whether an episode was placed (by a reset that was not refused, or a restored state).
    #[getter]
    fn has_episode(&self) -> bool {
        self.car.is_some()
    }

    /// The map, trial, ending (None while it runs) and simulated time (s) of the episode.
    fn episode(&self) -> PyResult<(usize, usize, Option<&'static str>, f64)> {
        let c = self.car()?;
        Ok((c.map_id, c.trial, c.end, c.time_s()))
    }

    /// The episode's record: map, trial, goal (None without one), goal radius and the actions
    /// applied so far `[steps, 2]`; [`Simulator::replay`] of it is this state to the bit.
    fn record<'py>(&self, py: Python<'py>) -> PyResult<Record<'py>> {
        let c = self.car()?;
        let flat: Vec<f64> = c.actions.iter().flatten().copied().collect();
        let a = Array2::from_shape_vec((c.actions.len(), 2), flat).map_err(super::shape_err)?;
        Ok((
            c.map_id,
            c.trial,
            c.goal().map(|g| (g[0], g[1])),
            c.radius_m(),
            a.into_pyarray(py),
        ))
    }

    /// Restores an episode from its [`Simulator::record`]: a reset, then its actions again.
    #[pyo3(signature = (map_id, trial, goal, goal_radius_m, actions))]
    fn replay(
        &mut self,
        py: Python<'_>,
        map_id: Id,
        trial: Id,
        goal: Option<(Real, Real)>,
        goal_radius_m: Real,
        actions: numpy::PyReadonlyArray2<'_, f64>,
    ) -> PyResult<()> {
        self.car = None;
        let (map_id, trial, goal_radius_m) = (map_id.0, trial.0, goal_radius_m.0);
        let goal = goal.map(|(x, y)| (x.0, y.0));
        let a = actions.as_array();
        if a.ncols() != 2 {
            return Err(value_error(format!(
                "actions must be [steps, 2], has shape {:?}",
                a.shape()
            )));
        }
        let rows: Vec<[f64; 2]> = a.rows().into_iter().map(|r| [r[0], r[1]]).collect();
        let mut car = self.world.car(py, map_id, trial, goal, goal_radius_m)?;
        let sc = &self.world.sc;
        guarded(py, || {
            rows.iter().enumerate().try_for_each(|(i, &r)| {
                car.step(sc, r)
                    .map(|_| ())
                    .map_err(|e| format!("action {i}: {e}"))
            })
        })?
        .map_err(value_error)?;
        self.car = Some(car);
        Ok(())
    }

    /// A copy of the episode's state (the simulator's whole state, contacts included).
    fn get_state(&self) -> PyResult<EnvState> {
        Ok(EnvState::of(self.car()?, &self.world))
    }

    /// Restores a state from [`Simulator::get_state`] of a simulator of the same scenario; the
    /// episode steps on from it exactly as the original did.
    fn set_state(&mut self, state: &EnvState) -> PyResult<()> {
        self.car = Some(state.restore(&self.world)?);
        Ok(())
    }

    /// The simulated time (s).
    #[getter]
    fn time_s(&self) -> PyResult<f64> {
        Ok(self.car()?.time_s())
    }

    /// The car's state: position (m, map frame), roll / pitch / yaw (rad), body-frame velocity
    /// (forward, left, up; m/s), map-frame angular velocity (rad/s), tilt (rad).
    fn state(&self) -> PyResult<HashMap<&'static str, Vec<f64>>> {
        let s = self.car()?.stepper.state();
        Ok(HashMap::from([
            ("position", s.pos_m.to_vec()),
            ("rpy", s.rpy_rad.to_vec()),
            ("velocity", s.vel_body_mps.to_vec()),
            ("angular_velocity", s.angvel_map_rps.to_vec()),
            ("tilt", vec![s.tilt_rad]),
        ]))
    }

    /// The features under the car, `[C, H, W]` float32 (the observation's `patch`).
    fn patch<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<f32>>> {
        Ok(self.obs(py)?.0)
    }

    /// The current map's heights `[ny, nx]` (m; row = y) and its cell size (m).
    fn heights<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyArray2<f32>>, f64)> {
        let m = &self.car()?.map;
        let a = Array2::from_shape_vec((m.ny, m.nx), m.elevation_m.clone())
            .map_err(super::shape_err)?;
        Ok((a.into_pyarray(py), m.cell_m))
    }
}

/// The features `[n, C, H, W]` of map `map_id` (generated, or a user map) of the scenario file
/// `scenario` at `poses` `[n, 3]` (x m, y m, yaw rad), computed as the dataset computes a
/// sample's.
#[pyfunction]
pub fn features<'py>(
    py: Python<'py>,
    scenario: &str,
    map_id: usize,
    poses: numpy::PyReadonlyArray2<'py, f64>,
) -> PyResult<Bound<'py, numpy::PyArray4<f32>>> {
    let mut world = World::new(Some(scenario), false)?;
    let p = poses.as_array();
    if p.ncols() != 3 {
        return Err(value_error(format!(
            "poses must be [n, 3] (x, y, yaw), has {} columns",
            p.ncols()
        )));
    }
    if p.iter().any(|v| !v.is_finite()) {
        return Err(value_error("poses must be finite".into()));
    }
    let rows: Vec<[f64; 3]> = p.rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect();
    let map = world.map(py, map_id)?;
    let layout = world.layout;
    let out = guarded(py, || {
        let mut out = vec![0.0f32; rows.len() * layout.len()];
        for (r, o) in rows.iter().zip(out.chunks_exact_mut(layout.len().max(1))) {
            pietra::dataset::extract_patch(&map, &layout, r[0], r[1], r[2], o);
        }
        out
    })?;
    let (c, h, w) = patch_shape(&layout);
    let a = numpy::ndarray::Array4::from_shape_vec((rows.len(), c, h, w), out)
        .map_err(super::shape_err)?;
    Ok(a.into_pyarray(py))
}
