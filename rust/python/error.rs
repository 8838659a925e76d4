//! How the core's errors reach Python: every [`Error`] is a `ValueError` whose
//! message starts with the argument's name. (Wrong types never reach the core:
//! `convert.rs` converts every argument and raises a `TypeError` that starts
//! with the argument's name.)

use pyo3::exceptions::PyValueError;
use pyo3::PyErr;

use crate::Error;

/// The Python exception for a core error.
pub fn to_py(error: Error) -> PyErr {
    PyValueError::new_err(error.to_string())
}

/// `Result` adapter: `core_call().map_err(to_py)?` reads as `core_call().py()?`.
pub trait IntoPy<T> {
    /// Maps the error to its Python exception.
    fn py(self) -> Result<T, PyErr>;
}

impl<T> IntoPy<T> for Result<T, Error> {
    fn py(self) -> Result<T, PyErr> {
        self.map_err(to_py)
    }
}
