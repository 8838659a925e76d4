//! Bindings of `crate::control` (and the plant quantity its laws read): eq (5)'s
//! f1 and the pole offset `l·sin φ`, so that Python's measures and figures use
//! the core's definitions instead of repeating them.
//!
//! Both take a float (and return a float) or an array-like of any shape (and
//! return a new float64 array of that shape). Every input must be finite, and
//! so must every output: an element that is not, or that overflows, is a
//! `ValueError` naming the argument and the element's index.

use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{IntoPyArray, PyUntypedArray};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyList, PyTuple};

use super::convert;
use super::error::IntoPy;
use crate::control::eom;
use crate::error::{check_finite, try_vec};
use crate::plant::CartPoleParams;

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(f1, m)?)?;
    m.add_function(wrap_pyfunction!(pole_offset, m)?)?;
    Ok(())
}

/// Eq (5) of Saito & Kobayashi (2013), section V-C: ``f1(φ) = −0.806314 φ² +
/// 5.06622 φ`` (N for φ in rad), the force of the equation-of-motion law.
/// ``phi`` is a float or an array-like of any shape; the result has its shape.
#[pyfunction]
fn f1<'py>(phi: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    elementwise("phi", phi, "f1", eom::f1)
}

/// The horizontal offset of the pole's centre of mass from the pivot,
/// ``l·sin φ`` (m), for a pole of half length ``pole_half_length`` (l, m): the
/// "position" of the paper's Figs 7, 9, 11, 16 and 19. ``phi`` (rad) is a float
/// or an array-like of any shape; the result has its shape.
#[pyfunction]
fn pole_offset<'py>(
    phi: &Bound<'py, PyAny>,
    pole_half_length: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyAny>> {
    let params = CartPoleParams {
        pole_half_length: convert::real("pole_half_length", pole_half_length)?,
        ..CartPoleParams::default()
    };
    params.validate().py()?;
    elementwise("phi", phi, "the pole offset", |x| params.pole_offset(x))
}

/// `f` of a float, or of each element of an array-like, checking that every
/// input and every output is finite.
fn elementwise<'py>(
    argument: &str,
    value: &Bound<'py, PyAny>,
    what: &str,
    f: impl Fn(f64) -> f64,
) -> PyResult<Bound<'py, PyAny>> {
    let py = value.py();
    let is_array = value.cast::<PyUntypedArray>().is_ok()
        || value.is_instance_of::<PyList>()
        || value.is_instance_of::<PyTuple>();
    if !is_array {
        let x = check_finite(argument, convert::real(argument, value)?).py()?;
        let y = finite_result(argument, what, x, f(x))?;
        return Ok(y.into_pyobject(py)?.into_any());
    }
    // asanyarray keeps a masked array masked, so that `with_slice1` refuses it.
    let array = py
        .import("numpy")?
        .call_method1("asanyarray", (value,))
        .map_err(|e| {
            PyTypeError::new_err(format!(
                "{argument}: expected a float or an array of floats: {}",
                e.value(py)
            ))
        })?;
    let shape: Vec<usize> = array.getattr("shape")?.extract()?;
    let flat = array.call_method1("reshape", (-1,))?;
    let out = convert::with_slice1(argument, &flat, |xs| {
        let mut out = try_vec(argument, xs.len(), 0.0).py()?;
        for (i, (&x, y)) in xs.iter().zip(out.iter_mut()).enumerate() {
            *y = f(x);
            if !(x.is_finite() && y.is_finite()) {
                // Named only on failure: the loop allocates nothing per element.
                let name = element(argument, &shape, i);
                finite_result(&name, what, check_finite(&name, x).py()?, *y)?;
            }
        }
        Ok(out)
    })?;
    let out = ArrayD::from_shape_vec(IxDyn(&shape), out)
        .map_err(|e| PyValueError::new_err(format!("{argument}: {e}")))?;
    Ok(out.into_pyarray(py).into_any())
}

fn finite_result(argument: &str, what: &str, x: f64, y: f64) -> PyResult<f64> {
    if y.is_finite() {
        Ok(y)
    } else {
        Err(PyValueError::new_err(format!(
            "{argument}: {what} overflows at {x:?}"
        )))
    }
}

/// `phi[i, j]`: the name of the element at flat (row-major) index `flat`.
fn element(argument: &str, shape: &[usize], flat: usize) -> String {
    let mut index = vec![0; shape.len()];
    let mut rest = flat;
    for (k, &n) in shape.iter().enumerate().rev() {
        index[k] = rest % n.max(1);
        rest /= n.max(1);
    }
    let parts: Vec<String> = index.iter().map(usize::to_string).collect();
    format!("{argument}[{}]", parts.join(", "))
}
