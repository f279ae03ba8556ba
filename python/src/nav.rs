//! Closed-loop navigation from Python: the navigation stage's seeded start-goal pairs, a
//! method's CVaR map and one MPPI trial planned on it, on the library's typed parts
//! (`navigate::{Drive, TrialTask, pairs, run_trial, method_cvar_maps}`,
//! `plan::cvar_maps`), so a trial run here is the stage's trial of the same map, pair, risk
//! level and method.

use std::collections::HashMap;
use std::path::Path;

use numpy::ndarray::{Array2, Array3, Array4};
use numpy::{IntoPyArray, PyArray2, PyArray3};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use pietra::bins::ParamBins;
use pietra::dataset::{Dataset, FeatureLayout, load_map};
use pietra::navigate::{
    Drive, Pair, Trial, TrialResult, TrialTask, method_cvar_maps, pairs, run_trial,
};
use pietra::plan::{CvarMap, MapModel, cvar_maps};
use pietra::prior::PhysicsPrior;
use pietra::terrain::Map;

use super::calls::interruptible;
use super::{guarded, prior_config, py_err, shape_err, value_error};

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
    let found = guarded(py, || -> pietra::Result<Vec<Pair>> {
        let map = pietra::dataset::scenario_map(&sc, map_id)?;
        pairs(&Drive::of(&sc), &map, &layout, tau_m).map_err(|e| e.in_file(&sc.source))
    })?;
    let found = found.map_err(py_err)?;
    let flat: Vec<f64> = found
        .iter()
        .flat_map(|p| [p.start, p.goal].into_iter().flatten())
        .collect();
    let a = Array3::from_shape_vec((found.len(), 2, 2), flat).map_err(shape_err)?;
    Ok(a.into_pyarray(py))
}

/// A finite point (x, y) of `what`.
fn point(what: &str, p: (f64, f64)) -> PyResult<[f64; 2]> {
    if !(p.0.is_finite() && p.1.is_finite()) {
        return Err(value_error(format!("{what} must be finite, got {p:?}")));
    }
    Ok([p.0, p.1])
}

/// `p` (`what`) inside map `m`.
fn on_map(m: &Map, what: &str, p: [f64; 2]) -> pietra::Result<()> {
    let (sx, sy) = (m.size_x_m(), m.size_y_m());
    if (0.0..=sx).contains(&p[0]) && (0.0..=sy).contains(&p[1]) {
        return Ok(());
    }
    Err(pietra::Error::InvalidInput {
        what: what.into(),
        reason: format!(
            "({}, {}) is off map {} ([0, {sx}] x [0, {sy}] m)",
            p[0], p[1], m.id
        ),
    })
}

/// Where a CVaR map comes from, checked on the calling thread: a run folder's navigation
/// method, or a prior of the scenario (the uniform one, or the physics prior with its limits).
enum MapSource<'a> {
    Run(&'a Path),
    Prior {
        uniform: bool,
        prior: pietra::config::PriorConfig,
    },
}

/// `method` with `out` and `limits`, and `alpha`, checked.
fn map_source<'a>(
    sc: &pietra::Scenario,
    alpha: f64,
    method: &str,
    out: Option<&'a str>,
    limits: Option<HashMap<String, f64>>,
) -> PyResult<MapSource<'a>> {
    if !(alpha > 0.0 && alpha <= 1.0) {
        return Err(value_error(format!("alpha must be in (0, 1], got {alpha}")));
    }
    if let Some(out) = out {
        if limits.is_some() {
            return Err(value_error(
                "limits: not with out (a run's navigation uses the prior fitted there)".into(),
            ));
        }
        return Ok(MapSource::Run(Path::new(out)));
    }
    let uniform = match method {
        "Physics prior" => false,
        "Uniform prior" => true,
        _ => {
            return Err(value_error(format!(
                "method \"{method}\" needs out, the run folder whose models it plans with (without one: \"Physics prior\" or \"Uniform prior\")"
            )));
        }
    };
    Ok(MapSource::Prior {
        uniform,
        prior: prior_config(sc, limits)?,
    })
}

/// The terrain of map `map_id` and the CVaR map of `method` there at `alpha`, and whether the
/// method avoids OOD cells: from a run folder of `sc` as the navigation stage builds it from
/// that run's map, fitted prior and selected models (any of the scenario's navigation
/// methods); else from the scenario's prior.
fn method_map(
    sc: &pietra::Scenario,
    map_id: usize,
    alpha: f64,
    method: &str,
    source: &MapSource<'_>,
) -> pietra::Result<(Map, CvarMap, bool)> {
    let (uniform, prior) = match source {
        MapSource::Run(out) => {
            let d = Dataset::load(out, Some(sc.data_fingerprint()))?;
            let terrain = load_map(out, map_id, Some(d.index.fingerprint))?;
            let (mut maps, avoid) = method_cvar_maps(sc, out, &d, method, &terrain, &[alpha])?;
            return Ok((terrain, maps.remove(0), avoid));
        }
        MapSource::Prior { uniform, prior } => (*uniform, prior),
    };
    let phys = PhysicsPrior::new(prior, ParamBins::from_config(&sc.dataset));
    let layout = FeatureLayout::new(&sc.dataset, &sc.vehicle);
    let terrain = pietra::dataset::scenario_map(sc, map_id)?;
    let identity = (vec![0.0f32; layout.len()], vec![1.0f32; layout.len()]);
    let model = MapModel {
        trained: None,
        uniform,
        norm: &identity,
        ood_log_q: None,
    };
    let n = &sc.navigation;
    let cmap = cvar_maps(
        &terrain,
        &model,
        &layout,
        &sc.vehicle,
        &phys,
        (n.cell_m, n.n_yaw),
        &[alpha as f32],
    );
    let cmap = cmap.into_iter().next();
    let cmap = cmap.ok_or_else(|| pietra::Error::Internal("no CVaR map for the alpha".into()))?;
    Ok((terrain, cmap, false))
}

/// The CVaR map of navigation method `method` on map `map_id` of the scenario file `scenario`
/// at risk level `alpha`: with `out` (a run folder) any of the scenario's navigation methods,
/// as `pietra navigate` builds it there; without, the physics prior (with `limits`) or the
/// uniform prior. Returns `values` `[ny, nx, n_yaw, 4]` (CVaR of psi1, psi2, |roll|, |pitch|;
/// radians for the angles), `ood` `[ny, nx, n_yaw]`, `cell_m` and `avoid` (whether the method's
/// planner avoids OOD cells).
#[pyfunction]
#[pyo3(signature = (scenario, map_id, alpha, method = "Physics prior", out = None, limits = None))]
pub fn cvar_map<'py>(
    py: Python<'py>,
    scenario: &str,
    map_id: usize,
    alpha: f64,
    method: &str,
    out: Option<&str>,
    limits: Option<HashMap<String, f64>>,
) -> PyResult<Bound<'py, PyDict>> {
    let sc = super::env::load_scenario(Some(scenario), false)?;
    let source = map_source(&sc, alpha, method, out, limits)?;
    let (_, m, avoid) = interruptible(
        py,
        |_| Ok(()),
        || method_map(&sc, map_id, alpha, method, &source),
    )?;
    let (ny, nx, k) = (m.ny, m.nx, m.n_yaw);
    let values = Array4::from_shape_vec((ny, nx, k, 4), m.values).map_err(shape_err)?;
    let ood = Array3::from_shape_vec((ny, nx, k), m.ood.iter().map(|&o| o != 0).collect())
        .map_err(shape_err)?;
    let d = PyDict::new(py);
    d.set_item("values", values.into_pyarray(py))?;
    d.set_item("ood", ood.into_pyarray(py))?;
    d.set_item("cell_m", m.cell_m)?;
    d.set_item("avoid", avoid)?;
    Ok(d)
}

/// One closed-loop trial of the navigation stage on map `map_id` of the scenario file
/// `scenario`: MPPI drives from `start` to `goal` (x, y in m) on the CVaR map of `method` at
/// risk level `alpha` ([`cvar_map`]'s: with `out` any navigation method of the run, without it
/// a prior); `pair` picks the planner's noise stream as the stage's pair index does. Returns the
/// trial's ending, its measures and its log `[steps, 10]` (`PlanStep::COLUMNS`: t, x, y, z,
/// roll, pitch, yaw, speed, commanded speed, commanded steering).
#[pyfunction]
#[pyo3(signature = (scenario, map_id, start, goal, alpha, method = "Physics prior", pair = 0, limits = None, out = None))]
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
    out: Option<&str>,
) -> PyResult<Bound<'py, PyDict>> {
    let pair_pts = Pair::new(point("start", start)?, point("goal", goal)?);
    let sc = super::env::load_scenario(Some(scenario), false)?;
    let source = map_source(&sc, alpha, method, out, limits)?;
    let r = interruptible(
        py,
        |_| Ok(()),
        || -> pietra::Result<TrialResult> {
            let (terrain, cmap, avoid) = method_map(&sc, map_id, alpha, method, &source)?;
            for (what, p) in [("start", pair_pts.start), ("goal", pair_pts.goal)] {
                on_map(&terrain, what, p)?;
            }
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
                avoid,
                model_key: method,
                layout: &FeatureLayout::new(&sc.dataset, &sc.vehicle),
            };
            let r = run_trial(&Drive::of(&sc), &task, 0).0;
            // An interrupted trial ended early: not a result.
            pietra::interrupt::check()?;
            Ok(r)
        },
    )?;
    let rows: Vec<f32> = r.log.iter().flat_map(|s| s.values()).collect();
    let cols = pietra::plan::PlanStep::COLUMNS.len();
    let log = Array2::from_shape_vec((r.log.len(), cols), rows).map_err(shape_err)?;
    let d = PyDict::new(py);
    d.set_item("end", r.end.name())?;
    d.set_item("success", r.success())?;
    d.set_item("duration_s", r.duration_s)?;
    d.set_item("path_length_m", r.path_length_m)?;
    d.set_item("max_roll_deg", r.max_roll_deg)?;
    d.set_item("max_pitch_deg", r.max_pitch_deg)?;
    d.set_item("final_distance_m", r.final_distance_m)?;
    d.set_item("ood_fraction", r.ood_fraction)?;
    let log: Bound<'py, PyArray2<f32>> = log.into_pyarray(py);
    d.set_item("log", log)?;
    Ok(d)
}
