//! `pietra._pietra`, the native module of the `pietra` Python package: the library's math core
//! on NumPy arrays (the losses, the Dirichlet entropy, CVaR, the physics prior), its stages
//! (`run_args`, what `pietra.run` calls), and the simulator stepped one control period at a
//! time (`Simulator` for `pietra.TerrainEnv`, `Fleet` for `pietra.VectorTerrainEnv`). Every
//! function calls the library's public API, checks its input with the library's own checks,
//! releases the GIL while it computes, and raises `ValueError` with the library's one-line
//! message for bad input (exit code 2 on the command line), `RuntimeError` for anything else
//! (a panic included: none reaches Python as `PanicException`). Long calls run on a worker
//! thread while this one checks for signals, so Ctrl-C stops them within a fraction of a
//! second (`calls.rs`). The Python layer (`pietra/`) converts arguments to the types here.

use std::borrow::Cow;
use std::collections::HashMap;

use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{IntoPyArray, PyArrayDyn, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

use pietra::bins::ParamBins;
use pietra::dataset::PriorInputs;
use pietra::prior::{Limit, PhysicsPrior};

mod calls;
mod env;
mod fleet;
mod nav;

/// The library's error as a Python exception: `ValueError` for bad input, `KeyboardInterrupt`
/// for an interrupted call, else `RuntimeError`.
fn py_err(e: pietra::Error) -> PyErr {
    match e.exit_code() {
        2 => PyValueError::new_err(e.to_string()),
        130 => PyKeyboardInterrupt::new_err(e.to_string()),
        _ => PyRuntimeError::new_err(e.to_string()),
    }
}

fn value_error(msg: String) -> PyErr {
    PyValueError::new_err(msg)
}

fn shape_err(e: numpy::ndarray::ShapeError) -> PyErr {
    PyRuntimeError::new_err(format!("internal error: {e}"))
}

/// `repr(obj)`, for messages.
fn shown(obj: &Bound<'_, PyAny>) -> String {
    obj.repr()
        .map_or_else(|_| "a value".into(), |r| r.to_string())
}

/// A non-negative integer id from Python (an `int` or a NumPy integer; not a bool, not a
/// float): anything else is a `ValueError`, as the `pietra` layer's checks give.
#[derive(Debug, Clone, Copy)]
pub struct Id(pub usize);

impl<'a, 'py> FromPyObject<'a, 'py> for Id {
    type Error = PyErr;
    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Id> {
        let bad = || {
            value_error(format!(
                "an id must be a non-negative integer, got {}",
                shown(&obj)
            ))
        };
        if obj.is_instance_of::<pyo3::types::PyBool>() {
            return Err(bad());
        }
        obj.extract::<usize>().map(Id).map_err(|_| bad())
    }
}

/// A real number from Python (an `int`, a `float` or a NumPy number; not a bool, not a str):
/// anything else is a `ValueError`.
#[derive(Debug, Clone, Copy)]
pub struct Real(pub f64);

impl<'a, 'py> FromPyObject<'a, 'py> for Real {
    type Error = PyErr;
    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Real> {
        let bad = || value_error(format!("expected a real number, got {}", shown(&obj)));
        if obj.is_instance_of::<pyo3::types::PyBool>() {
            return Err(bad());
        }
        obj.extract::<f64>().map(Real).map_err(|_| bad())
    }
}

/// Runs `f` with the GIL released; a panic in it is a `RuntimeError` (an internal error), never
/// a `PanicException`.
fn guarded<T: Send>(py: Python<'_>, f: impl FnOnce() -> T + Send) -> PyResult<T> {
    py.detach(|| std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)))
        .map_err(calls::panic_error)
}

/// An array's shape and its values in C (row-major) order: borrowed when it is C-contiguous,
/// else copied in logical order (a Fortran-ordered array or a strided view reads as its
/// indices say, not as its memory lies).
fn values<'a>(a: &'a PyReadonlyArrayDyn<'_, f32>) -> (Vec<usize>, Cow<'a, [f32]>) {
    let shape = a.shape().to_vec();
    let v = match a.as_slice() {
        Ok(s) if a.is_c_contiguous() => Cow::Borrowed(s),
        _ => Cow::Owned(a.as_array().iter().copied().collect()),
    };
    (shape, v)
}

/// Applies `f` to every row (the last axis) of arrays of one shape; the result has the shape
/// without its last axis. `names` name the arguments in errors.
fn per_row<'py>(
    py: Python<'py>,
    arrays: &[&PyReadonlyArrayDyn<'py, f32>],
    names: &[&str],
    f: impl Fn(&[&[f32]]) -> pietra::Result<f32> + Send + Sync,
) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
    let data: Vec<(Vec<usize>, Cow<[f32]>)> = arrays.iter().map(|a| values(a)).collect();
    let shape = data[0].0.clone();
    let Some(&width) = shape.last().filter(|&&w| w > 0) else {
        return Err(value_error(format!(
            "{} must have a last axis of at least one bin, has shape {shape:?}",
            names[0]
        )));
    };
    for (i, (s, _)) in data.iter().enumerate().skip(1) {
        if *s != shape {
            return Err(value_error(format!(
                "{} has shape {s:?}, {} has {shape:?}: they must be equal",
                names[i], names[0]
            )));
        }
    }
    let n = data[0].1.len() / width;
    let out = guarded(py, || {
        (0..n)
            .map(|r| {
                let rows: Vec<&[f32]> = data
                    .iter()
                    .map(|(_, v)| &v[r * width..(r + 1) * width])
                    .collect();
                f(&rows).map_err(|e| (r, e))
            })
            .collect::<Result<Vec<f32>, _>>()
    })?
    .map_err(|(r, e)| value_error(format!("row {r}: {e}")))?;
    let out_shape = &shape[..shape.len() - 1];
    let arr = ArrayD::from_shape_vec(IxDyn(out_shape), out).map_err(shape_err)?;
    Ok(arr.into_pyarray(py))
}

/// Squared Earth Mover's distance (eq. emd2) between PMFs `p` and `y` over their last axis.
#[pyfunction]
fn emd2<'py>(
    py: Python<'py>,
    p: PyReadonlyArrayDyn<'py, f32>,
    y: PyReadonlyArrayDyn<'py, f32>,
) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
    per_row(py, &[&p, &y], &["p", "y"], |r| {
        pietra::loss::emd2_checked(r[0], r[1])
    })
}

/// The expected EMD2 under the Dirichlet `beta` (eq. uemd2_def, closed form).
#[pyfunction]
fn uemd2<'py>(
    py: Python<'py>,
    beta: PyReadonlyArrayDyn<'py, f32>,
    y: PyReadonlyArrayDyn<'py, f32>,
) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
    per_row(py, &[&beta, &y], &["beta", "y"], |r| {
        pietra::loss::uemd2_checked(r[0], r[1])
    })
}

/// The UPI loss (eq. upi): `UEMD2(beta, y) + kappa UEMD2(beta, p_phys)`.
#[pyfunction]
fn upi<'py>(
    py: Python<'py>,
    beta: PyReadonlyArrayDyn<'py, f32>,
    y: PyReadonlyArrayDyn<'py, f32>,
    p_phys: PyReadonlyArrayDyn<'py, f32>,
    kappa: f32,
) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
    per_row(py, &[&beta, &y, &p_phys], &["beta", "y", "p_phys"], |r| {
        pietra::loss::upi_checked(r[0], r[1], r[2], kappa)
    })
}

/// The PI baseline's loss: `EMD2(p, y) + kappa EMD2(p, p_phys)`.
#[pyfunction]
fn pi_loss<'py>(
    py: Python<'py>,
    p: PyReadonlyArrayDyn<'py, f32>,
    y: PyReadonlyArrayDyn<'py, f32>,
    p_phys: PyReadonlyArrayDyn<'py, f32>,
    kappa: f32,
) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
    per_row(py, &[&p, &y, &p_phys], &["p", "y", "p_phys"], |r| {
        pietra::loss::pi_loss_checked(r[0], r[1], r[2], kappa)
    })
}

/// The entropy of the Dirichlet with concentrations `beta` (NatPN's regulariser).
#[pyfunction]
fn dirichlet_entropy<'py>(
    py: Python<'py>,
    beta: PyReadonlyArrayDyn<'py, f32>,
) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
    per_row(py, &[&beta], &["beta"], |r| {
        pietra::loss::dirichlet_entropy_checked(r[0])
    })
}

/// CVaR at level `alpha` of binned PMFs `pmf` (last axis) over bin `values`: the mean of the
/// worst `alpha` of the mass, the low values for `tail = "left"` (traction), the high ones for
/// `tail = "right"` (|roll|, |pitch|).
#[pyfunction]
#[pyo3(signature = (pmf, values, alpha, tail = "left"))]
fn cvar<'py>(
    py: Python<'py>,
    pmf: PyReadonlyArrayDyn<'py, f32>,
    values: PyReadonlyArrayDyn<'py, f32>,
    alpha: f32,
    tail: &str,
) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
    let f = match tail {
        "left" => pietra::risk::cvar_left_checked,
        "right" => pietra::risk::cvar_right_checked,
        _ => {
            return Err(value_error(format!(
                "tail must be \"left\" or \"right\", got \"{tail}\""
            )));
        }
    };
    let (vs, v) = self::values(&values);
    if vs.len() != 1 || pmf.shape().last() != Some(&vs[0]) {
        return Err(value_error(format!(
            "values must be one value per bin: shape [{}], has {vs:?}",
            pmf.shape().last().copied().unwrap_or(0)
        )));
    }
    let v = v.into_owned();
    per_row(py, &[&pmf], &["pmf"], move |r| f(r[0], &v, alpha))
}

/// The prior's limits of `scenario` with `limits` (a dict of `s_max_linear_deg`,
/// `s_max_angular_deg`, `h_max_m`, `w_unif`) in their place.
fn prior_config(
    sc: &pietra::Scenario,
    limits: Option<HashMap<String, f64>>,
) -> PyResult<pietra::config::PriorConfig> {
    let mut p = sc.prior.clone();
    for (k, v) in limits.unwrap_or_default() {
        let (limit, lo, hi) = match k.as_str() {
            "s_max_linear_deg" => (Some(Limit::SlopeLinear), 1e-3, 90.0),
            "s_max_angular_deg" => (Some(Limit::SlopeAngular), 1e-3, 90.0),
            "h_max_m" => (Some(Limit::VegHeight), 1e-3, 100.0),
            "w_unif" => (None, 0.0, 1.0),
            _ => {
                return Err(value_error(format!(
                    "limits: unknown key \"{k}\" (s_max_linear_deg, s_max_angular_deg, h_max_m, w_unif)"
                )));
            }
        };
        if !(v >= lo && v <= hi) {
            return Err(value_error(format!(
                "limits: {k} must be in [{lo}, {hi}], got {v}"
            )));
        }
        match limit {
            Some(l) => p = l.set(&p, v),
            None => p.w_unif = v,
        }
    }
    Ok(p)
}

/// The physics prior's PMFs `[..., 4, B]` of `prior_inputs` `[..., 18]` (the dataset's
/// `prior_inputs`), with the bins and `[prior]` of the scenario file `scenario` and any of its
/// four numbers replaced by `limits` (for example a run's fitted ones, `learning/priors.csv`).
#[pyfunction]
#[pyo3(signature = (prior_inputs, scenario, limits = None))]
fn physics_prior<'py>(
    py: Python<'py>,
    prior_inputs: PyReadonlyArrayDyn<'py, f32>,
    scenario: &str,
    limits: Option<HashMap<String, f64>>,
) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
    let sc = pietra::Scenario::load(std::path::Path::new(scenario)).map_err(py_err)?;
    let cfg = prior_config(&sc, limits)?;
    let (shape, x) = values(&prior_inputs);
    let width = pietra::dataset::N_PRIOR_INPUTS;
    if shape.last() != Some(&width) {
        return Err(value_error(format!(
            "prior_inputs must have a last axis of {width} (the dataset's prior inputs), has shape {shape:?}"
        )));
    }
    if let Some((r, e)) = x
        .chunks_exact(width)
        .enumerate()
        .find_map(|(r, row)| PriorInputs::check_row(row).err().map(|e| (r, e)))
    {
        return Err(value_error(format!("prior_inputs row {r}: {e}")));
    }
    let prior = PhysicsPrior::new(&cfg, ParamBins::from_config(&sc.dataset));
    let b = prior.n_bins();
    let n = x.len() / width;
    let out = guarded(py, || {
        let mut out = vec![0.0f32; n * 4 * b];
        prior.pmfs_batch(&x, &mut out);
        out
    })?;
    let mut out_shape = shape[..shape.len() - 1].to_vec();
    out_shape.extend([4, b]);
    let arr = ArrayD::from_shape_vec(IxDyn(&out_shape), out).map_err(shape_err)?;
    Ok(arr.into_pyarray(py))
}

#[pymodule]
fn _pietra(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(emd2, m)?)?;
    m.add_function(wrap_pyfunction!(uemd2, m)?)?;
    m.add_function(wrap_pyfunction!(upi, m)?)?;
    m.add_function(wrap_pyfunction!(pi_loss, m)?)?;
    m.add_function(wrap_pyfunction!(dirichlet_entropy, m)?)?;
    m.add_function(wrap_pyfunction!(cvar, m)?)?;
    m.add_function(wrap_pyfunction!(physics_prior, m)?)?;
    m.add_function(wrap_pyfunction!(calls::run_args, m)?)?;
    m.add_function(wrap_pyfunction!(calls::out_of_args, m)?)?;
    m.add_class::<env::Simulator>()?;
    m.add_class::<env::EnvState>()?;
    m.add_class::<fleet::Fleet>()?;
    m.add_function(wrap_pyfunction!(env::features, m)?)?;
    m.add_function(wrap_pyfunction!(nav::navigation_pairs, m)?)?;
    m.add_function(wrap_pyfunction!(nav::navigate, m)?)?;
    m.add_function(wrap_pyfunction!(nav::cvar_map, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
