//! Rust errors as Python exceptions, with the message the CLI prints after `error: `.

use pyo3::exceptions::{PyFileNotFoundError, PyIsADirectoryError, PyOSError, PyValueError};
use pyo3::{PyErr, create_exception};

create_exception!(
    pqs,
    MapError,
    PyValueError,
    "A map that does not parse, breaks a rule of maps, or whose regions cannot be derived."
);
create_exception!(
    pqs,
    LogError,
    PyOSError,
    "A log that cannot be read or replayed: missing, truncated, corrupt, without detections."
);
create_exception!(
    pqs,
    ModelError,
    PyValueError,
    "Learned models that are missing, malformed or fitted on another map."
);

/// A failure of a binding call, by the library that reported it: each variant raises one
/// Python exception class, with the message the CLI prints after `error: `.
#[derive(Debug, thiserror::Error)]
pub enum BindingError {
    /// Reading, writing or replaying a log, or loading a map or models file.
    #[error(transparent)]
    Log(#[from] pqs_log::LogError),
    /// A map text that does not parse or breaks a rule of maps.
    #[error(transparent)]
    Map(#[from] roc_core::MapError),
    /// A map whose regions cannot be derived.
    #[error("cannot derive regions")]
    Derive(#[from] roc_core::DeriveError),
    /// A mode that cannot run with the models given.
    #[error(transparent)]
    Engine(#[from] pqs_engine::EngineError),
    /// Simulator options out of range, or a trajectory file that cannot be read.
    #[error(transparent)]
    Sim(#[from] pqs_sim::flags::SimError),
    /// An exception Python raised while the call ran (KeyboardInterrupt from Ctrl-C), raised
    /// as it is.
    #[error(transparent)]
    Python(#[from] PyErr),
    /// A failure while working on one log, named first as `pqs replay` names it.
    #[error("{context}")]
    InLog {
        /// The log's path, or what was being done with it.
        context: String,
        /// What went wrong.
        source: Box<BindingError>,
    },
}

impl BindingError {
    /// `source` with the log it happened in, named by `context`.
    pub fn in_log(context: impl Into<String>, source: impl Into<BindingError>) -> BindingError {
        BindingError::InLog {
            context: context.into(),
            source: Box::new(source.into()),
        }
    }

    /// The Python exception of this error, raised with `msg`.
    fn exception(&self, msg: String) -> PyErr {
        use pqs_log::LogError as E;
        match self {
            BindingError::Log(e) => match e {
                E::Engine(_) | E::ModelsFile { .. } => ModelError::new_err(msg),
                E::Map(_) | E::Derive(_) | E::MapFile { .. } | E::DeriveFile { .. } => {
                    MapError::new_err(msg)
                }
                E::File { source, .. } => io_error(source, msg),
                E::Directory { .. } => PyIsADirectoryError::new_err(msg),
                E::NotAFileName { .. } => PyValueError::new_err(msg),
                _ => LogError::new_err(msg),
            },
            BindingError::Map(_) | BindingError::Derive(_) => MapError::new_err(msg),
            BindingError::Engine(_) => ModelError::new_err(msg),
            BindingError::Sim(pqs_sim::flags::SimError::TrajectoryRead { source, .. }) => {
                io_error(source, msg)
            }
            BindingError::Sim(_) => PyValueError::new_err(msg),
            BindingError::InLog { source, .. } => source.exception(msg),
            // Never reached: `From` raises the exception itself.
            BindingError::Python(_) => PyValueError::new_err(msg),
        }
    }
}

impl From<BindingError> for PyErr {
    fn from(e: BindingError) -> PyErr {
        match e {
            BindingError::Python(e) => e,
            e => e.exception(pqs_log::error::error_line(&e)),
        }
    }
}

/// Issues `text` as a Python `UserWarning` (what the CLI prints as a `warning:` line).
pub fn warn_user(py: pyo3::Python<'_>, text: &str) -> pyo3::PyResult<()> {
    let category = py.get_type::<pyo3::exceptions::PyUserWarning>();
    let text = std::ffi::CString::new(text.replace('\0', " "))?;
    PyErr::warn(py, &category, &text, 1)
}

/// The Python exception of a library error (for `map_err`).
pub fn to_py(e: impl Into<BindingError>) -> PyErr {
    e.into().into()
}

/// An I/O error as `FileNotFoundError` or `OSError`.
fn io_error(e: &std::io::Error, msg: String) -> PyErr {
    if e.kind() == std::io::ErrorKind::NotFound {
        PyFileNotFoundError::new_err(msg)
    } else {
        PyOSError::new_err(msg)
    }
}
