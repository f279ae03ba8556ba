//! `pietra._pietra.Simulator`: the rapier car on a scenario's maps, stepped one control period
//! at a time (the library's `sim::Stepper`), for the Gymnasium environment `pietra.TerrainEnv`.

use std::collections::HashMap;

use numpy::ndarray::Array3;
use numpy::{IntoPyArray, PyArray2, PyArray3};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use pietra::dataset::FeatureLayout;
use pietra::sim::{Command, Driver, Stepper};
use pietra::terrain::Map;

/// The environment's driver hooks: no task of its own (the goal, if any, is the wrapper's).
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

/// The car on one map of a scenario, advanced one physics step (one control period) per call.
#[pyclass(unsendable, module = "pietra._pietra")]
pub struct Simulator {
    sc: pietra::Scenario,
    layout: FeatureLayout,
    maps: HashMap<usize, Map>,
    map_id: usize,
    stepper: Option<Stepper>,
}

impl Simulator {
    fn map(&self) -> &Map {
        &self.maps[&self.map_id]
    }

    fn stepper(&self) -> PyResult<&Stepper> {
        self.stepper
            .as_ref()
            .ok_or_else(|| PyValueError::new_err("call reset() before step()"))
    }
}

#[pymethods]
impl Simulator {
    /// The simulator of the scenario file `scenario` (None: the defaults; `arena`: an arena's).
    #[new]
    #[pyo3(signature = (scenario = None, arena = false))]
    fn new(scenario: Option<&str>, arena: bool) -> PyResult<Self> {
        let sc = load_scenario(scenario, arena)?;
        let layout = FeatureLayout::new(&sc.dataset, &sc.vehicle);
        Ok(Simulator {
            sc,
            layout,
            maps: HashMap::new(),
            map_id: 0,
            stepper: None,
        })
    }

    /// The scenario's maps: the generated ones (train, val, test, in that order of ids), then
    /// its user maps (`[[user_map]]`).
    #[getter]
    fn n_maps(&self) -> usize {
        self.sc.n_maps()
    }

    /// Spawn poses per map (the trials `generate` drives).
    #[getter]
    fn trials_per_map(&self) -> usize {
        self.sc.trials.per_map
    }

    /// The split of map `map_id`: "train", "val" or "test".
    fn split(&self, map_id: usize) -> &'static str {
        self.sc.split_of(map_id).name()
    }

    /// The commands' limits: (largest speed in m/s, largest steering angle in rad).
    #[getter]
    fn limits(&self) -> (f64, f64) {
        let v = self.sc.trials.speed_mps.max(self.sc.navigation.v_max_mps);
        (v, self.sc.vehicle.max_steer_deg.to_radians())
    }

    /// The features' shape (channels, rows along the heading, columns across it).
    #[getter]
    fn patch_shape(&self) -> (usize, usize, usize) {
        (
            pietra::dataset::N_CHANNELS,
            self.layout.n_long,
            self.layout.n_lat,
        )
    }

    /// The physics step, one control period (s).
    #[getter]
    fn dt_s(&self) -> f64 {
        self.sc.sim.dt_s
    }

    /// The drive `generate` runs for trial `trial` on rock map `map_id`: (speed m/s, steering
    /// amplitude rad, period s, phase rad) of `steer = amplitude sin(2 pi t / period + phase)`.
    fn trial_sinusoid(&self, map_id: usize, trial: usize) -> PyResult<(f64, f64, f64, f64)> {
        if self.sc.arena.is_some() {
            return Err(PyValueError::new_err(
                "an arena's trials are waypoint drives, not sinusoids",
            ));
        }
        let c = pietra::dataset::Collection::of(&self.sc);
        let d = pietra::dataset::trial_sinusoid(&c, map_id, trial);
        Ok((d.speed_mps, d.amplitude_rad, d.period_s, d.phase_rad))
    }

    /// Places the car at spawn pose `trial` of map `map_id`, as `generate` does, at time 0.
    fn reset(&mut self, py: Python<'_>, map_id: usize, trial: usize) -> PyResult<()> {
        if map_id >= self.n_maps() {
            return Err(PyValueError::new_err(format!(
                "map {map_id} does not exist (the scenario has {} maps)",
                self.n_maps()
            )));
        }
        if trial >= self.sc.trials.per_map {
            return Err(PyValueError::new_err(format!(
                "trial {trial} does not exist (the scenario has {} per map)",
                self.sc.trials.per_map
            )));
        }
        let sc = &self.sc;
        if let std::collections::hash_map::Entry::Vacant(e) = self.maps.entry(map_id) {
            let map = py.detach(|| pietra::dataset::scenario_map(sc, map_id));
            e.insert(map.map_err(super::py_err)?);
        }
        self.map_id = map_id;
        let map = &self.maps[&map_id];
        let spawn = map.spawns[trial];
        self.stepper =
            Some(py.detach(|| Stepper::new(map, &sc.vehicle, &sc.sim, &sc.trials, spawn)));
        Ok(())
    }

    /// Applies (speed m/s, steering rad) for one physics step; returns the ending's name when
    /// this step ended the episode ("rollover", "stuck", "left_map", "non_finite",
    /// "time_limit"), else None.
    fn step(
        &mut self,
        py: Python<'_>,
        speed_mps: f64,
        steer_rad: f64,
    ) -> PyResult<Option<&'static str>> {
        if !(speed_mps.is_finite() && steer_rad.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "the action must be finite, got speed {speed_mps}, steering {steer_rad}"
            )));
        }
        let sc = &self.sc;
        let map = &self.maps.get(&self.map_id);
        let (Some(stepper), Some(map)) = (self.stepper.as_mut(), map) else {
            return Err(PyValueError::new_err("call reset() before step()"));
        };
        let cmd = Command {
            speed_mps,
            steer_rad,
        };
        let end = py.detach(|| stepper.step(map, &sc.sim, &sc.trials, cmd, &NoTask));
        Ok(end.map(|e| e.name()))
    }

    /// The simulated time (s).
    #[getter]
    fn time_s(&self) -> PyResult<f64> {
        Ok(self.stepper()?.time_s())
    }

    /// The car's state: position (m, map frame), roll / pitch / yaw (rad), body-frame velocity
    /// (forward, left, up; m/s), map-frame angular velocity (rad/s), tilt (rad).
    fn state(&self) -> PyResult<HashMap<&'static str, Vec<f64>>> {
        let s = self.stepper()?.state();
        Ok(HashMap::from([
            ("position", s.pos_m.to_vec()),
            ("rpy", s.rpy_rad.to_vec()),
            ("velocity", s.vel_body_mps.to_vec()),
            ("angular_velocity", s.angvel_map_rps.to_vec()),
            ("tilt", vec![s.tilt_rad]),
        ]))
    }

    /// The features under the car, `[C, H, W]` float32, as the dataset computes them at the
    /// car's pose (elevation relative to the footprint mean, vegetation flag, vegetation height;
    /// the pose rounded to f32 as the step log keeps it).
    fn patch<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<f32>>> {
        let s = self.stepper()?.state();
        let mut out = vec![0.0f32; self.layout.len()];
        // At the pose as the step log keeps it (f32), as the dataset's samples are.
        let f = |v: f64| v as f32 as f64;
        pietra::dataset::extract_patch(
            self.map(),
            &self.layout,
            f(s.pos_m[0]),
            f(s.pos_m[1]),
            f(s.rpy_rad[2]),
            &mut out,
        );
        let (c, h, w) = self.patch_shape();
        let a = Array3::from_shape_vec((c, h, w), out)
            .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
        Ok(a.into_pyarray(py))
    }

    /// The current map's heights `[ny, nx]` (m; row = y) and its cell size (m).
    fn heights<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyArray2<f32>>, f64)> {
        self.stepper()?;
        let m = self.map();
        let a = numpy::ndarray::Array2::from_shape_vec((m.ny, m.nx), m.elevation_m.clone())
            .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
        Ok((a.into_pyarray(py), m.cell_m))
    }
}

/// The features `[n, C, H, W]` of map `map_id` (generated, or a user map) of the scenario file `scenario` at
/// `poses` `[n, 3]` (x m, y m, yaw rad), computed as the dataset computes a sample's.
#[pyfunction]
pub fn features<'py>(
    py: Python<'py>,
    scenario: &str,
    map_id: usize,
    poses: numpy::PyReadonlyArray2<'py, f64>,
) -> PyResult<Bound<'py, numpy::PyArray4<f32>>> {
    let sc = load_scenario(Some(scenario), false)?;
    let p = poses.as_array();
    if p.ncols() != 3 {
        return Err(PyValueError::new_err(format!(
            "poses must be [n, 3] (x, y, yaw), has {} columns",
            p.ncols()
        )));
    }
    if p.iter().any(|v| !v.is_finite()) {
        return Err(PyValueError::new_err("poses must be finite"));
    }
    let rows: Vec<[f64; 3]> = p.rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect();
    let layout = FeatureLayout::new(&sc.dataset, &sc.vehicle);
    let out = py.detach(|| -> pietra::Result<Vec<f32>> {
        let map = pietra::dataset::scenario_map(&sc, map_id)?;
        let mut out = vec![0.0f32; rows.len() * layout.len()];
        for (r, o) in rows.iter().zip(out.chunks_exact_mut(layout.len().max(1))) {
            pietra::dataset::extract_patch(&map, &layout, r[0], r[1], r[2], o);
        }
        Ok(out)
    });
    let out = out.map_err(super::py_err)?;
    let shape = (
        rows.len(),
        pietra::dataset::N_CHANNELS,
        layout.n_long,
        layout.n_lat,
    );
    let a = numpy::ndarray::Array4::from_shape_vec(shape, out)
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
    Ok(a.into_pyarray(py))
}
