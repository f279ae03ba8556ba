//! Long calls that Ctrl-C stops: the work runs on a worker thread while the Python thread
//! waits in short slices, checking for signals (and calling a progress callback) between them.
//! A signal's exception (`KeyboardInterrupt`) asks the library to stop
//! (`pietra::interrupt::request`): the stages check it before each unit and the physics and
//! training loops between steps and epochs, so the call returns within a fraction of a second,
//! with every finished unit's files kept and nothing half-written; the exception is then raised.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Mutex;
use std::sync::mpsc::{RecvTimeoutError, channel};
use std::time::Duration;

use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError};
use pyo3::prelude::*;

use pietra::dataset::Progress;

/// How often the Python thread checks for signals while the work runs.
const SLICE: Duration = Duration::from_millis(50);

/// A panic's payload as an internal error.
pub fn panic_error(p: Box<dyn std::any::Any + Send>) -> PyErr {
    let msg = p
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic".into());
    PyRuntimeError::new_err(format!("internal error: {msg}"))
}

/// Runs `work` on a worker thread with the GIL released; every [`SLICE`] this thread checks
/// for signals and calls `tick`. A signal's exception or one raised by `tick` requests a stop,
/// waits for `work` to return, and is raised (its message says whether the work had still
/// finished). A panic in `work` is a `RuntimeError`.
pub fn interruptible<T: Send>(
    py: Python<'_>,
    mut tick: impl FnMut(Python<'_>) -> PyResult<()>,
    work: impl FnOnce() -> pietra::Result<T> + Send,
) -> PyResult<T> {
    let _scope = pietra::interrupt::Scope::enter();
    let (result, raised) = std::thread::scope(|s| {
        let (tx, rx) = channel();
        s.spawn(move || {
            let _ = tx.send(catch_unwind(AssertUnwindSafe(work)));
        });
        let mut raised: Option<PyErr> = None;
        let mut rx = rx;
        loop {
            // The receiver travels into the wait and back (it is Send, not Sync).
            let (got, back) = py.detach(move || (rx.recv_timeout(SLICE), rx));
            rx = back;
            match got {
                Ok(r) => return (Some(r), raised),
                Err(RecvTimeoutError::Disconnected) => return (None, raised),
                Err(RecvTimeoutError::Timeout) => {}
            }
            if raised.is_none()
                && let Err(e) = py.check_signals().and_then(|()| tick(py))
            {
                pietra::interrupt::request();
                raised = Some(e);
            }
        }
    });
    let result = match result {
        Some(Ok(r)) => r,
        Some(Err(p)) => return Err(panic_error(p)),
        None => {
            return Err(PyRuntimeError::new_err(
                "internal error: the worker vanished",
            ));
        }
    };
    match (raised, result) {
        (None, r) => r.map_err(super::py_err),
        (Some(e), Err(pietra::Error::Interrupted)) => Err(stopped(
            py,
            e,
            "stopped: its finished units are kept, run it again to resume",
        )),
        (Some(e), _) => Err(stopped(py, e, "had finished: its outputs are complete")),
    }
}

/// The exception that stopped a call, a `KeyboardInterrupt` saying what became of it.
fn stopped(py: Python<'_>, e: PyErr, what: &str) -> PyErr {
    if e.is_instance_of::<PyKeyboardInterrupt>(py) {
        PyKeyboardInterrupt::new_err(format!("the call {what}"))
    } else {
        e
    }
}

/// Each phase's counts as the stage reports them, for the progress callback.
#[derive(Default)]
struct Tally {
    /// (phase, done, total, changed since the last report).
    phases: Mutex<Vec<(String, u64, u64, bool)>>,
}

impl Tally {
    fn update(&self, phase: &str, f: impl FnOnce(&mut (String, u64, u64, bool))) {
        let mut p = self.phases.lock().unwrap_or_else(|p| p.into_inner());
        let i = match p.iter().position(|x| x.0 == phase) {
            Some(i) => i,
            None => {
                p.push((phase.to_string(), 0, 0, true));
                p.len() - 1
            }
        };
        f(&mut p[i]);
        p[i].3 = true;
    }

    /// The phases changed since the last call, as (phase, done, total).
    fn changed(&self) -> Vec<(String, u64, u64)> {
        let mut p = self.phases.lock().unwrap_or_else(|p| p.into_inner());
        p.iter_mut()
            .filter(|x| x.3)
            .map(|x| {
                x.3 = false;
                (x.0.clone(), x.1, x.2)
            })
            .collect()
    }
}

impl Progress for Tally {
    fn begin(&self, phase: &str, total: u64) {
        self.update(phase, |x| (x.1, x.2) = (0, total));
    }
    fn advance(&self, phase: &str, n: u64) {
        self.update(phase, |x| x.1 += n);
    }
}

/// Runs the `pietra` command line `args` (without the program's name), as the executable does:
/// progress on stderr, the same files; `progress(phase, done, total)`, if given, is called from
/// this thread as the counts change. Ctrl-C stops it (see the module's docs).
#[pyfunction]
#[pyo3(signature = (args, progress = None))]
pub fn run_args(py: Python<'_>, args: Vec<String>, progress: Option<Py<PyAny>>) -> PyResult<()> {
    let argv: Vec<String> = std::iter::once("pietra".to_string()).chain(args).collect();
    let tally = Tally::default();
    let report = |py: Python<'_>| -> PyResult<()> {
        if let Some(cb) = &progress {
            for (phase, done, total) in tally.changed() {
                cb.call1(py, (phase, done, total))?;
            }
        }
        Ok(())
    };
    let observer: Option<&dyn Progress> = progress.is_some().then_some(&tally as &dyn Progress);
    interruptible(py, &report, || pietra::cli::run_args(argv, observer))?;
    // The last counts (the work may end between two slices).
    report(py)
}

/// The run folder the command line `args` names (`--out`, else `results/<scenario name>`),
/// None for a command without one; bad arguments raise `ValueError`.
#[pyfunction]
pub fn out_of_args(args: Vec<String>) -> PyResult<Option<String>> {
    let argv = std::iter::once("pietra".to_string()).chain(args);
    let out = pietra::cli::out_of_args(argv).map_err(super::py_err)?;
    Ok(out.map(|p| p.to_string_lossy().into_owned()))
}
