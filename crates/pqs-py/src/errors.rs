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

/// The exception class of an error: the first cause in its chain that says what it is.
pub fn to_py(e: impl Into<anyhow::Error>) -> PyErr {
    let e: anyhow::Error = e.into();
    let msg = pqs_log::error::error_line(e.as_ref());
    for cause in e.chain() {
        if let Some(le) = cause.downcast_ref::<pqs_log::LogError>() {
            use pqs_log::LogError as E;
            return match le {
                E::Engine(_) | E::ModelsFile { .. } => ModelError::new_err(msg),
                E::Map(_) | E::Derive(_) | E::MapFile { .. } | E::DeriveFile { .. } => {
                    MapError::new_err(msg)
                }
                E::File { source, .. } => io_error(source, msg),
                E::Directory { .. } => PyIsADirectoryError::new_err(msg),
                E::NotAFileName { .. } => PyValueError::new_err(msg),
                _ => LogError::new_err(msg),
            };
        }
        if cause.is::<roc_core::MapError>() || cause.is::<roc_core::DeriveError>() {
            return MapError::new_err(msg);
        }
        if cause.is::<pqs_filter::ModelError>()
            || cause.is::<pqs_engine::EngineError>()
            || cause.is::<serde_json::Error>()
        {
            return ModelError::new_err(msg);
        }
        if let Some(io) = cause.downcast_ref::<std::io::Error>() {
            return io_error(io, msg);
        }
    }
    PyValueError::new_err(msg)
}

/// An I/O error as `FileNotFoundError` or `OSError`.
fn io_error(e: &std::io::Error, msg: String) -> PyErr {
    if e.kind() == std::io::ErrorKind::NotFound {
        PyFileNotFoundError::new_err(msg)
    } else {
        PyOSError::new_err(msg)
    }
}
