//! Closed-loop navigation from Python: the navigation stage's seeded start-goal pairs and one
//! MPPI trial planned on a prior's CVaR map, on the library's typed parts
//! (`bench::navigation::{Drive, TrialTask, pairs, run_trial}`, `plan::cvar_maps`), so a trial
//! run here is the stage's trial of the same map, pair, risk level and method.

use std::collections::HashMap;

use numpy::ndarray::{Array2, Array3};
use numpy::{IntoPyArray, PyArray2, PyArray3};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use pietra::bench::navigation::{Drive, Pair, Trial, TrialTask, pairs, run_trial};
use pietra::dataset::FeatureLayout;
use pietra::plan::{MapModel, cvar_maps};
use pietra::prior::{ParamBins, PhysicsPrior};

use super::{prior_config, py_err, value_error};

/// The start-goal pairs `[pairs_per_map, 2, 2]` (start, goal; x, y in m) the navigation stage
/// draws on map `map_id` of the scenario file `scenario`, whose ends are at most
/// `pair_unevenness_factor x tau_m` uneven (`tau_m`: the run's ID threshold,
/// `dataset/index.json`'s `tau_unevenness_m`).
#[pyfunction]
pub fn navigation_pairs<'py>(
    py: Python<'py>,
    scenario: &str,
    map_id: usize,
    tau_m: f64,
) -> PyResult<Bound<'py, PyArray3<f64>>> {
    if !(tau_m.is_finite() && tau_m >= 0.0) {
        return Err(value_error(format!(
            "tau_m must be finite and at least 0, got {tau_m}"
        )));
    }
    let sc = super::env::load_scenario(Some(scenario), false)?;
    let layout = FeatureLayout::new(&sc.dataset, &sc.vehicle);
    let found = py.detach(|| -> pietra::Result<Vec<Pair>> {
        let map = pietra::dataset::scenario_map(&sc, map_id)?;
        pairs(&Drive::of(&sc), &map, &layout, tau_m).map_err(|e| e.in_file(&sc.source))
    });
    let found = found.map_err(py_err)?;
    let flat: Vec<f64> = found
        .iter()
        .flat_map(|p| [p.start, p.goal].into_iter().flatten())
        .collect();
    let a = Array3::from_shape_vec((found.len(), 2, 2), flat)
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
    Ok(a.into_pyarray(py))
}

/// A finite point (x, y) of `what`.
fn point(what: &str, p: (f64, f64)) -> PyResult<[f64; 2]> {
    if !(p.0.is_finite() && p.1.is_finite()) {
        return Err(value_error(format!("{what} must be finite, got {p:?}")));
    }
    Ok([p.0, p.1])
}

/// One closed-loop trial of the navigation stage on map `map_id` of the scenario file
/// `scenario`: MPPI drives from `start` to `goal` (x, y in m) on the CVaR map at risk level
/// `alpha` of `method`, "Physics prior" (with `limits` replacing any of the prior's four
/// numbers, e.g. a run's fitted ones) or "Uniform prior"; `pair` picks the planner's noise
/// stream as the stage's pair index does. Returns the trial's ending, its measures and its log
/// `[steps, 10]` (`PlanStep::COLUMNS`: t, x, y, z, roll, pitch, yaw, speed, commanded speed,
/// commanded steering).
#[pyfunction]
#[pyo3(signature = (scenario, map_id, start, goal, alpha, method = "Physics prior", pair = 0, limits = None))]
#[allow(clippy::too_many_arguments)]
pub fn navigate<'py>(
    py: Python<'py>,
    scenario: &str,
    map_id: usize,
    start: (f64, f64),
    goal: (f64, f64),
    alpha: f64,
    method: &str,
    pair: usize,
    limits: Option<HashMap<String, f64>>,
) -> PyResult<Bound<'py, PyDict>> {
    let uniform = match method {
        "Physics prior" => false,
        "Uniform prior" => true,
        _ => {
            return Err(value_error(format!(
                "method must be \"Physics prior\" or \"Uniform prior\" (a learned method's maps come from `pietra navigate`), got \"{method}\""
            )));
        }
    };
    if !(alpha > 0.0 && alpha <= 1.0) {
        return Err(value_error(format!("alpha must be in (0, 1], got {alpha}")));
    }
    let pair_pts = Pair {
        start: point("start", start)?,
        goal: point("goal", goal)?,
    };
    let sc = super::env::load_scenario(Some(scenario), false)?;
    let phys = PhysicsPrior::new(
        &prior_config(&sc, limits)?,
        ParamBins::from_config(&sc.dataset),
    );
    let layout = FeatureLayout::new(&sc.dataset, &sc.vehicle);
    let result = py.detach(|| -> pietra::Result<_> {
        let terrain = pietra::dataset::scenario_map(&sc, map_id)?;
        let n = &sc.navigation;
        let identity = (vec![0.0f32; layout.len()], vec![1.0f32; layout.len()]);
        let model = MapModel {
            trained: None,
            uniform,
            norm: &identity,
            ood_log_q: None,
        };
        let cmap = cvar_maps(
            &terrain,
            &model,
            &layout,
            &sc.vehicle,
            &phys,
            n.cell_m,
            n.n_yaw,
            &[alpha as f32],
        )
        .remove(0);
        let trial = Trial {
            method: method.to_string(),
            alpha,
            map_id,
            pair,
        };
        let task = TrialTask {
            trial: &trial,
            terrain: &terrain,
            cmap: &cmap,
            pair: pair_pts,
            avoid: false,
            model_key: if uniform {
                "uniform-prior"
            } else {
                "physics-prior"
            },
        };
        Ok(run_trial(&Drive::of(&sc), &task, 0).0)
    });
    let r = result.map_err(py_err)?;
    let rows: Vec<f32> = r.log.iter().flat_map(|s| s.values()).collect();
    let log = Array2::from_shape_vec((r.log.len(), 10), rows)
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
    let d = PyDict::new(py);
    d.set_item("end", r.end.name())?;
    d.set_item("success", r.success())?;
    d.set_item("duration_s", r.duration_s)?;
    d.set_item("path_length_m", r.path_length_m)?;
    d.set_item("max_roll_deg", r.max_roll_deg)?;
    d.set_item("max_pitch_deg", r.max_pitch_deg)?;
    d.set_item("final_distance_m", r.final_distance_m)?;
    let log: Bound<'py, PyArray2<f32>> = log.into_pyarray(py);
    d.set_item("log", log)?;
    Ok(d)
}
