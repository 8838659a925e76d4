//! Argument conversions shared by the wrappers: numpy array-likes to Rust
//! vectors and matrices, and Python integers to seeds and counts with errors
//! that name the argument (pyo3's own would be an `OverflowError`).

use nalgebra::{DMatrix, DVector};
use numpy::{
    AllowTypeChange, PyArrayDescrMethods, PyArrayLikeDyn, PyUntypedArray, PyUntypedArrayMethods,
};

/// Any float array-like, converted by numpy.
type FloatsDyn<'py> = PyArrayLikeDyn<'py, f64, AllowTypeChange>;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyBool;

/// Converts any float array-like (numpy array, list, ...) with numpy's
/// `asarray(dtype=float64)`, naming `argument` in the error.
fn floats<'py>(argument: &str, value: &Bound<'py, PyAny>) -> PyResult<FloatsDyn<'py>> {
    // numpy's asarray(dtype=float64) would quietly drop imaginary parts, parse
    // strings, turn booleans into 0 and 1, and ignore a masked array's mask:
    // each of those is refused, by name, instead.
    let kind = match value.cast::<PyUntypedArray>() {
        Ok(array) => array.dtype().kind(),
        Err(_) => {
            let np = value.py().import("numpy")?;
            let array = np.getattr("asarray")?.call1((value,)).map_err(|e| {
                PyTypeError::new_err(format!(
                    "{argument}: expected an array of floats: {}",
                    e.value(value.py())
                ))
            })?;
            array.cast::<PyUntypedArray>()?.dtype().kind()
        }
    };
    if !matches!(kind, b'f' | b'i' | b'u') {
        return Err(PyTypeError::new_err(format!(
            "{argument}: expected real numbers, got an array of dtype kind {:?} (bool, complex, string or object)",
            kind as char
        )));
    }
    if value.hasattr("mask")? && value.hasattr("filled")? {
        return Err(PyTypeError::new_err(format!(
            "{argument}: masked arrays are not accepted; fill or compress them first"
        )));
    }
    value.extract::<FloatsDyn<'py>>().map_err(|e| {
        PyTypeError::new_err(format!(
            "{argument}: expected an array of floats, got {}: {}",
            type_name(value),
            e.value(value.py())
        ))
    })
}

/// The values in logical (row-major) order: one copy of the buffer when it is
/// C-contiguous, an element-wise walk otherwise. (`as_slice` also succeeds for
/// Fortran-ordered arrays, whose memory order is column-major: only the C
/// order may be copied as it lies.)
fn values(array: &FloatsDyn<'_>) -> Vec<f64> {
    if array.is_c_contiguous() {
        if let Ok(slice) = array.as_slice() {
            return slice.to_vec();
        }
    }
    array.as_array().iter().copied().collect()
}

fn expect_ndim(argument: &str, array: &FloatsDyn<'_>, ndim: usize, what: &str) -> PyResult<()> {
    if array.ndim() == ndim {
        Ok(())
    } else {
        Err(PyValueError::new_err(format!(
            "{argument}: expected {what}, got shape {:?}",
            array.shape()
        )))
    }
}

/// A 1-D float array-like, copied into a vector.
pub fn vec1(argument: &str, value: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    with_slice1(argument, value, |slice| Ok(slice.to_vec()))
}

/// Calls `f` with a 1-D float array-like's values: the array's own memory
/// when it is a contiguous float64 array (read-only, no copy), a copy
/// otherwise. For large inputs that are only read.
pub fn with_slice1<T>(
    argument: &str,
    value: &Bound<'_, PyAny>,
    f: impl FnOnce(&[f64]) -> PyResult<T>,
) -> PyResult<T> {
    let a = floats(argument, value)?;
    expect_ndim(argument, &a, 1, "a 1-D array")?;
    match a.as_slice() {
        Ok(slice) => f(slice),
        Err(_) => f(&values(&a)),
    }
}

/// A 2-D float array-like as row-major values and its shape.
pub fn rows2(argument: &str, value: &Bound<'_, PyAny>) -> PyResult<(Vec<f64>, usize, usize)> {
    let a = floats(argument, value)?;
    expect_ndim(argument, &a, 2, "a 2-D array")?;
    let shape = a.shape();
    let (r, c) = (shape[0], shape[1]);
    Ok((values(&a), r, c))
}

/// A 2-D float array-like as a matrix.
pub fn matrix(argument: &str, value: &Bound<'_, PyAny>) -> PyResult<DMatrix<f64>> {
    let (rows, r, c) = rows2(argument, value)?;
    Ok(DMatrix::from_row_slice(r, c, &rows))
}

/// A 1-D float array-like as a vector.
pub fn dvector(argument: &str, value: &Bound<'_, PyAny>) -> PyResult<DVector<f64>> {
    Ok(DVector::from_vec(vec1(argument, value)?))
}

/// An observation array of shape `(T, d)`, or `(T,)` when `d == 1`, as row-major values.
pub fn observations(ys: &Bound<'_, PyAny>, dim: usize) -> PyResult<Vec<f64>> {
    let a = floats("ys", ys)?;
    match a.ndim() {
        2 if a.shape()[1] == dim => Ok(values(&a)),
        1 if dim == 1 => Ok(values(&a)),
        _ => Err(PyValueError::new_err(format!(
            "ys: shape mismatch: expected (T, {dim}){}, got {:?}",
            if dim == 1 { " or (T,)" } else { "" },
            a.shape()
        ))),
    }
}

/// The name of `value`'s type, for error messages.
pub fn type_name(value: &Bound<'_, PyAny>) -> String {
    value
        .get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_default()
}

/// A seed: a Python int in `[0, 2**64)`.
pub fn seed(argument: &str, value: &Bound<'_, PyAny>) -> PyResult<u64> {
    if value.is_instance_of::<PyBool>() {
        return Err(PyTypeError::new_err(format!(
            "{argument}: must be an int, got bool"
        )));
    }
    match value.extract::<u64>() {
        Ok(v) => Ok(v),
        Err(_) if value.extract::<i128>().is_ok() || value.hasattr("__index__")? => {
            Err(PyValueError::new_err(format!(
                "{argument}: must be an integer in [0, 2**64), got {value}"
            )))
        }
        Err(_) => Err(PyTypeError::new_err(format!(
            "{argument}: must be an int, got {}",
            type_name(value)
        ))),
    }
}

/// A count that must be at least `min`.
pub fn count(argument: &str, value: &Bound<'_, PyAny>, min: usize) -> PyResult<usize> {
    if value.is_instance_of::<PyBool>() {
        return Err(PyTypeError::new_err(format!(
            "{argument}: must be an int, got bool"
        )));
    }
    let v = value.extract::<i128>().map_err(|_| {
        PyTypeError::new_err(format!(
            "{argument}: must be an int, got {}",
            type_name(value)
        ))
    })?;
    if v < min as i128 || v > usize::MAX as i128 {
        return Err(PyValueError::new_err(format!(
            "{argument}: must be at least {min}, got {v}"
        )));
    }
    Ok(v as usize)
}

/// A string argument (a scheme's or an integrator's name), with a TypeError
/// that names the argument.
pub fn text(argument: &str, value: &Bound<'_, PyAny>) -> PyResult<String> {
    value.extract::<String>().map_err(|_| {
        PyTypeError::new_err(format!(
            "{argument}: must be a str, got {}",
            type_name(value)
        ))
    })
}

/// A float argument (bools refused), with a TypeError that names the argument.
pub fn real(argument: &str, value: &Bound<'_, PyAny>) -> PyResult<f64> {
    if value.is_instance_of::<PyBool>() {
        return Err(PyTypeError::new_err(format!(
            "{argument}: must be a float, got bool"
        )));
    }
    value.extract::<f64>().map_err(|_| {
        PyTypeError::new_err(format!(
            "{argument}: must be a float, got {}",
            type_name(value)
        ))
    })
}

/// `(low, high)` pairs from any `(n, 2)` float array-like (a list of tuples or
/// lists, or an array).
pub fn pairs(argument: &str, value: &Bound<'_, PyAny>) -> PyResult<Vec<(f64, f64)>> {
    let (rows, r, c) = rows2(argument, value)?;
    if c != 2 {
        return Err(PyValueError::new_err(format!(
            "{argument}: expected (low, high) pairs, shape (n, 2), got ({r}, {c})"
        )));
    }
    Ok(rows.chunks_exact(2).map(|p| (p[0], p[1])).collect())
}

/// Marks an array read-only and returns it unbound: for arrays a result object
/// keeps and hands out on every access (`Episode.angle`, `FilterResult.mean`),
/// so that writing into one cannot change the stored result.
pub fn read_only<T, D>(
    array: Bound<'_, numpy::PyArray<T, D>>,
) -> PyResult<Py<numpy::PyArray<T, D>>> {
    let kwargs = pyo3::types::PyDict::new(array.py());
    kwargs.set_item("write", false)?;
    array.as_any().call_method("setflags", (), Some(&kwargs))?;
    Ok(array.unbind())
}
