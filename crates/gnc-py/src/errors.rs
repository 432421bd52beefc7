//! Rust errors as Python exceptions: bad input is a `ValueError`, a run that failed a
//! `RuntimeError`, both with the CLI's message.

use gnc_rocket::env::EnvError;
use pyo3::PyErr;
use pyo3::exceptions::{PyRuntimeError, PyValueError};

/// An environment error: `RuntimeError` for stepping a finished episode, else `ValueError`.
pub fn env_err(e: EnvError) -> PyErr {
    match e {
        EnvError::EpisodeOver => PyRuntimeError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}
