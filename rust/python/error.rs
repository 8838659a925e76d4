//! How the core's errors reach Python: every [`Error`] is a `ValueError` whose
//! message starts with the argument's name. (Wrong types never reach the core:
//! `convert.rs` converts every argument and raises a `TypeError` that starts
//! with the argument's name.)

use pyo3::exceptions::{
    PyAttributeError, PyInterruptedError, PyMemoryError, PyTypeError, PyValueError,
};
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

/// A `ValueError`: a value of the right type that the argument's rule refuses.
/// The message starts with the argument's name.
pub fn value_error(message: impl Into<String>) -> PyErr {
    PyValueError::new_err(message.into())
}

/// A `TypeError`: an argument of the wrong type, or an unknown keyword. The
/// message starts with the argument's name.
pub fn type_error(message: impl Into<String>) -> PyErr {
    PyTypeError::new_err(message.into())
}

/// An `AttributeError`: setting a field of an immutable value.
pub fn attribute_error(message: impl Into<String>) -> PyErr {
    PyAttributeError::new_err(message.into())
}

/// A `MemoryError`: an allocation the argument asked for failed.
pub fn memory_error(message: impl Into<String>) -> PyErr {
    PyMemoryError::new_err(message.into())
}

/// A `RuntimeError`: something that should not happen did (a compiled
/// callback that failed once and not again).
pub fn runtime_error(message: impl Into<String>) -> PyErr {
    pyo3::exceptions::PyRuntimeError::new_err(message.into())
}

/// An `InterruptedError`: a run cancelled through its `cancel` event.
pub fn interrupted(message: impl Into<String>) -> PyErr {
    PyInterruptedError::new_err(message.into())
}
