//! One error type for the whole core, so the CLI and Python layers can map it once.

use std::path::PathBuf;

/// Everything that can go wrong in planecal-core. Each variant names the item at fault.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The kinematic model itself is malformed (zero-length axis, non-finite value, ...).
    #[error("invalid model: {0}")]
    Model(String),
    /// A parameter name (or pattern) that matches nothing in the model.
    #[error("unknown parameter `{0}` (see `Model::parameters` for the names)")]
    UnknownParameter(String),
    /// A joint vector whose length does not match the model.
    #[error("joint vector {index} has {got} values, the model has {expected} joints")]
    JointCount {
        /// Which joint vector (0-based, in input order).
        index: usize,
        /// The model's joint count.
        expected: usize,
        /// The vector's length.
        got: usize,
    },
    /// A non-finite number where a measurement or parameter is expected.
    #[error("{what} is not finite ({value})")]
    NonFinite {
        /// What the number is (field or parameter name).
        what: String,
        /// The offending value (NaN or ±inf).
        value: f64,
    },
    /// A plane that is not a plane (zero or NaN normal, degenerate points).
    #[error("invalid plane {name}: {reason}")]
    Plane {
        /// The plane's name.
        name: String,
        /// Why it is not a plane.
        reason: String,
    },
    /// A data set that is inconsistent with itself or the model.
    #[error("invalid data: {0}")]
    Data(String),
    /// A numerical routine that could not produce a result.
    #[error("numerical failure: {0}")]
    Numerical(String),
    /// Bad input in a file: names the file, the line (1-based, 0 when unknown) and the field.
    #[error("{}:{line}: {field}: {message}", path.display())]
    Input {
        /// The file.
        path: PathBuf,
        /// 1-based line, 0 when unknown.
        line: usize,
        /// The column or key.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// Reading or writing a file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// A long computation stopped early because its caller asked it to (a cancellation hook
    /// returned true, e.g. after Ctrl-C in Python).
    #[error("cancelled")]
    Cancelled,
}

/// Result alias of planecal-core.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Fails with [`Error::NonFinite`] when `value` is NaN or infinite.
pub(crate) fn finite(what: impl FnOnce() -> String, value: f64) -> Result<f64> {
    if value.is_finite() { Ok(value) } else { Err(Error::NonFinite { what: what(), value }) }
}
