//! Scenario field values to and from Python: one [`PyField`] impl for each
//! type a field can have (`crate::episode::field`). Every argument error names
//! the field.

use pyo3::prelude::*;
use pyo3::types::PyTuple;
use pyo3::IntoPyObjectExt;

use super::convert;
use super::error::{self, IntoPy};
use crate::named::NamedEnum;

/// A field type as Python sees it.
pub trait PyField: Sized {
    /// Its Python type, as written in the stubs.
    fn py_type() -> String;
    /// Converts a Python value given for `argument`.
    fn extract(argument: &str, value: &Bound<'_, PyAny>) -> PyResult<Self>;
    /// The value as a Python object.
    fn to_py(&self, py: Python<'_>) -> PyResult<Py<PyAny>>;
}

impl PyField for f64 {
    fn py_type() -> String {
        "float".into()
    }
    fn extract(argument: &str, value: &Bound<'_, PyAny>) -> PyResult<Self> {
        convert::real(argument, value)
    }
    fn to_py(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        self.into_py_any(py)
    }
}

impl PyField for usize {
    fn py_type() -> String {
        "int".into()
    }
    fn extract(argument: &str, value: &Bound<'_, PyAny>) -> PyResult<Self> {
        // The field's own rule (its range) is checked by the core's validation.
        convert::count(argument, value, 0)
    }
    fn to_py(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        self.into_py_any(py)
    }
}

/// The seed: an int in [0, 2**64), or None for fresh OS entropy (numpy's
/// `default_rng(None)`); the drawn seed is then the scenario's, so that the
/// run can be repeated.
impl PyField for u64 {
    fn py_type() -> String {
        "int | None".into()
    }
    fn extract(argument: &str, value: &Bound<'_, PyAny>) -> PyResult<Self> {
        if value.is_none() {
            Ok(rand::random::<u64>())
        } else {
            convert::seed(argument, value)
        }
    }
    fn to_py(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        self.into_py_any(py)
    }
}

impl PyField for Option<f64> {
    fn py_type() -> String {
        "float | None".into()
    }
    fn extract(argument: &str, value: &Bound<'_, PyAny>) -> PyResult<Self> {
        if value.is_none() {
            Ok(None)
        } else {
            convert::real(argument, value).map(Some)
        }
    }
    fn to_py(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        match self {
            None => Ok(py.None()),
            Some(v) => v.into_py_any(py),
        }
    }
}

impl PyField for Option<usize> {
    fn py_type() -> String {
        "int | None".into()
    }
    fn extract(argument: &str, value: &Bound<'_, PyAny>) -> PyResult<Self> {
        if value.is_none() {
            Ok(None)
        } else {
            convert::count(argument, value, 0).map(Some)
        }
    }
    fn to_py(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        match self {
            None => Ok(py.None()),
            Some(v) => v.into_py_any(py),
        }
    }
}

fn floats<const N: usize>(argument: &str, value: &Bound<'_, PyAny>) -> PyResult<[f64; N]> {
    let values = convert::vec1(argument, value)?;
    <[f64; N]>::try_from(values.as_slice()).map_err(|_| {
        error::value_error(format!(
            "{argument}: shape mismatch: expected {N} values, got {}",
            values.len()
        ))
    })
}

impl PyField for (f64, f64) {
    fn py_type() -> String {
        "tuple[float, float]".into()
    }
    fn extract(argument: &str, value: &Bound<'_, PyAny>) -> PyResult<Self> {
        let [a, b] = floats::<2>(argument, value)?;
        Ok((a, b))
    }
    fn to_py(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        self.into_py_any(py)
    }
}

impl PyField for (f64, f64, f64, f64) {
    fn py_type() -> String {
        "tuple[float, float, float, float]".into()
    }
    fn extract(argument: &str, value: &Bound<'_, PyAny>) -> PyResult<Self> {
        let [a, b, c, d] = floats::<4>(argument, value)?;
        Ok((a, b, c, d))
    }
    fn to_py(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        PyTuple::new(py, [self.0, self.1, self.2, self.3])?.into_py_any(py)
    }
}

impl<T: NamedEnum> PyField for T {
    fn py_type() -> String {
        let names: Vec<String> = T::NAMES.iter().map(|n| format!("{n:?}")).collect();
        format!("Literal[{}]", names.join(", "))
    }
    fn extract(argument: &str, value: &Bound<'_, PyAny>) -> PyResult<Self> {
        T::parse_named(argument, &convert::text(argument, value)?).py()
    }
    fn to_py(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        self.name().into_py_any(py)
    }
}
