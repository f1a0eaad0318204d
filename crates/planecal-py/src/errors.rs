//! The Python exception hierarchy and the one mapping from `planecal_core::Error` to it.
//!
//! ```text
//! ValueError
//! └── PlanecalError
//!     ├── ModelError      (invalid model, unknown parameter name)
//!     ├── DataError       (bad shapes, joint counts, non-finite numbers, bad planes, bad data sets)
//!     ├── InputError      (a file: .path, .line, .field)
//!     └── NumericalError  (a numerical routine could not produce a result)
//! ```

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::Duration;

use planecal_core::Error;
use pyo3::exceptions::{PyKeyboardInterrupt, PyValueError};
use pyo3::prelude::*;
use pyo3::{PyErr, Python, create_exception};

create_exception!(planecal, PlanecalError, PyValueError, "Base class of every error planecal raises.");
create_exception!(
    planecal,
    ModelError,
    PlanecalError,
    "The kinematic model is malformed, or a parameter name or pattern matches nothing."
);
create_exception!(
    planecal,
    DataError,
    PlanecalError,
    "Measurements, joint vectors, planes or array arguments are invalid (wrong shape, non-finite, inconsistent)."
);
create_exception!(
    planecal,
    InputError,
    PlanecalError,
    "Bad input in a file, or a file that cannot be read or written. Attributes: path, line (1-based, 0 when unknown), field."
);
create_exception!(planecal, NumericalError, PlanecalError, "A numerical routine could not produce a result.");

/// Converts a core error into the matching Python exception, keeping the core's message.
pub(crate) fn to_py(e: Error) -> PyErr {
    match e {
        Error::Model(_) | Error::UnknownParameter(_) => ModelError::new_err(e.to_string()),
        Error::Plane { ref name, ref reason } if name.is_empty() => {
            DataError::new_err(format!("invalid plane: {reason}"))
        }
        Error::JointCount { .. } | Error::NonFinite { .. } | Error::Plane { .. } | Error::Data(_) => {
            DataError::new_err(e.to_string())
        }
        Error::Numerical(_) => NumericalError::new_err(e.to_string()),
        Error::Input { ref path, line, ref field, .. } => {
            input_error(e.to_string(), path.display().to_string(), line, Some(field.clone()))
        }
        Error::Io { ref path, .. } => input_error(e.to_string(), path.display().to_string(), 0, None),
        // Only the interruptible calls pass a cancellation hook, and they raise the pending
        // KeyboardInterrupt themselves; this is the fallback should one reach here.
        Error::Cancelled => PyKeyboardInterrupt::new_err("planecal: cancelled"),
    }
}

fn input_error(message: String, path: String, line: usize, field: Option<String>) -> PyErr {
    let err = InputError::new_err(message);
    Python::attach(|py| {
        let v = err.value(py);
        // Setting attributes on a fresh exception instance cannot fail in practice; if it did,
        // the exception would still carry the full message.
        let _ = v.setattr("path", path);
        let _ = v.setattr("line", line);
        let _ = v.setattr("field", field);
    });
    err
}

/// `result.or_py()?`: core results into Python results.
pub(crate) trait OrPy<T> {
    fn or_py(self) -> PyResult<T>;
}

impl<T> OrPy<T> for planecal_core::Result<T> {
    fn or_py(self) -> PyResult<T> {
        self.map_err(to_py)
    }
}

/// A `DataError` with `message`.
pub(crate) fn data_err(message: impl Into<String>) -> PyErr {
    DataError::new_err(message.into())
}

fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic".to_string()
    }
}

/// Runs core work with the GIL released, turning core errors into Python exceptions and any
/// panic into a `PlanecalError` (so nothing panics into the interpreter).
pub(crate) fn run_core<T, F>(py: Python<'_>, f: F) -> PyResult<T>
where
    T: Send,
    F: Send + FnOnce() -> planecal_core::Result<T>,
{
    let outcome = py.detach(move || catch_unwind(AssertUnwindSafe(f)).map_err(|p| panic_message(&*p)));
    match outcome {
        Ok(result) => result.or_py(),
        Err(msg) => Err(PlanecalError::new_err(format!("internal error in planecal-core (please report): {msg}"))),
    }
}

/// How often a long call looks for a pending signal (Ctrl-C): short against the 1 s a user
/// waits for, long against the microseconds the check costs.
const SIGNAL_POLL: Duration = Duration::from_millis(50);

/// Like [`run_core`], for long calls that must stop on Ctrl-C: called from Python's main thread
/// (the only one on which Python runs signal handlers), `f` runs on a worker thread with a
/// cancellation hook while this thread checks for signals every [`SIGNAL_POLL`]. A signal whose handler raises
/// (KeyboardInterrupt) sets the hook, the core stops at its next check, and that exception is
/// what the caller gets.
pub(crate) fn run_core_interruptible<T, F>(py: Python<'_>, f: F) -> PyResult<T>
where
    T: Send,
    F: Send + FnOnce(&(dyn Fn() -> bool + Sync)) -> planecal_core::Result<T>,
{
    // Python runs signal handlers on its main thread only: from any other thread a poll would
    // only take the GIL, so the call runs as a plain one there.
    if !on_main_thread(py)? {
        return run_core(py, || f(&|| false));
    }
    let cancel = AtomicBool::new(false);
    let mut interrupt: Option<PyErr> = None;
    let outcome = py.detach(|| {
        std::thread::scope(|scope| {
            let (done, finished) = mpsc::channel();
            let cancelled = || cancel.load(Ordering::Relaxed);
            scope.spawn(move || {
                let result = catch_unwind(AssertUnwindSafe(|| f(&cancelled))).map_err(|p| panic_message(&*p));
                // The receiver outlives the scope's threads: the send cannot fail.
                let _ = done.send(result);
            });
            loop {
                match finished.recv_timeout(SIGNAL_POLL) {
                    Ok(result) => return result,
                    Err(mpsc::RecvTimeoutError::Timeout) if interrupt.is_none() => {
                        if let Err(e) = Python::attach(|py| py.check_signals()) {
                            interrupt = Some(e);
                            cancel.store(true, Ordering::Relaxed);
                        }
                    }
                    Err(mpsc::RecvTimeoutError::Timeout) => {}
                    Err(mpsc::RecvTimeoutError::Disconnected) => {
                        return Err("the worker thread ended without a result".to_string());
                    }
                }
            }
        })
    });
    if let Some(e) = interrupt {
        return Err(e);
    }
    match outcome {
        Ok(result) => result.or_py(),
        Err(msg) => Err(PlanecalError::new_err(format!("internal error in planecal-core (please report): {msg}"))),
    }
}

/// Whether the calling thread is Python's main thread (the one that runs signal handlers).
fn on_main_thread(py: Python<'_>) -> PyResult<bool> {
    let threading = py.import("threading")?;
    Ok(threading.call_method0("current_thread")?.is(&threading.call_method0("main_thread")?))
}

/// Like [`run_core`] but keeps the GIL (for short calls).
pub(crate) fn guard<T>(f: impl FnOnce() -> planecal_core::Result<T>) -> PyResult<T> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(result) => result.or_py(),
        Err(p) => Err(PlanecalError::new_err(format!(
            "internal error in planecal-core (please report): {}",
            panic_message(&*p)
        ))),
    }
}

/// Registers the exception classes on the module (with class-level defaults of InputError's attributes).
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("PlanecalError", py.get_type::<PlanecalError>())?;
    m.add("ModelError", py.get_type::<ModelError>())?;
    m.add("DataError", py.get_type::<DataError>())?;
    let input = py.get_type::<InputError>();
    input.setattr("path", py.None())?;
    input.setattr("line", 0)?;
    input.setattr("field", py.None())?;
    m.add("InputError", input)?;
    m.add("NumericalError", py.get_type::<NumericalError>())?;
    Ok(())
}
