//! Argument conversions shared by the wrappers: numpy array-likes to Rust
//! vectors and matrices, Python numbers to floats, seeds and counts.
//!
//! Every argument is converted here rather than by pyo3's own extraction,
//! whose errors name the argument only in `__notes__`: each error message
//! here starts with the argument's name. One rule for booleans holds
//! throughout: `True`, `numpy.True_`, boolean arrays and lists or tuples that
//! hold a boolean among numbers are refused (`TypeError`) wherever a number is
//! expected, even though Python counts `bool` as an `int` and numpy would read
//! it as 0 or 1.

use nalgebra::{DMatrix, DVector};
use numpy::{
    PyArrayDescrMethods, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArray,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyMemoryError, PyOverflowError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyBool, PyInt, PyList, PyTuple, PyType};

use super::error::{self, IntoPy};
use crate::rng;

/// Any float array-like, converted by numpy.
type FloatsDyn<'py> = PyReadonlyArrayDyn<'py, f64>;

/// Whether `value` is a boolean: Python's `bool`, numpy's `bool_`, or a numpy
/// array of booleans (a 0-d one converts to a float too).
fn is_bool(value: &Bound<'_, PyAny>) -> PyResult<bool> {
    static NUMPY_BOOL: PyOnceLock<Py<PyType>> = PyOnceLock::new();
    if value.is_instance_of::<PyBool>() {
        return Ok(true);
    }
    if let Ok(array) = value.cast::<PyUntypedArray>() {
        return Ok(array.dtype().kind() == b'b');
    }
    value.is_instance(NUMPY_BOOL.import(value.py(), "numpy", "bool_")?)
}

/// Whether a list or tuple holds a boolean (a Python `bool`, a numpy `bool_`
/// or a boolean array) at any depth up to [`MAX_NESTING`]; anything else is
/// left to numpy. An array's own dtype is checked after the conversion.
fn holds_bool(value: &Bound<'_, PyAny>, depth: usize) -> PyResult<bool> {
    if depth > 0 && is_bool(value)? {
        return Ok(true);
    }
    if depth >= MAX_NESTING
        || !(value.is_instance_of::<PyList>() || value.is_instance_of::<PyTuple>())
    {
        return Ok(false);
    }
    for item in value.try_iter()? {
        if holds_bool(&item?, depth + 1)? {
            return Ok(true);
        }
    }
    Ok(false)
}

/// How deep [`holds_bool`] looks into nested lists: deeper than any array
/// argument here (the deepest is a 2-D matrix).
const MAX_NESTING: usize = 8;

/// The TypeError for a boolean given where a number is expected.
fn refuse_bool(argument: &str, what: &str) -> PyErr {
    error::type_error(format!(
        "{argument}: must be {what}, got bool (booleans are not accepted as numbers)"
    ))
}

/// Refuses a list or tuple that holds a boolean among its numbers, as
/// [`floats`] does: for the callers that convert with numpy themselves
/// (numpy reads `[0.1, True]` as `[0.1, 1.0]`).
pub fn refuse_bools_in(argument: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
    if value.cast::<PyUntypedArray>().is_err() && holds_bool(value, 0)? {
        return Err(error::type_error(format!(
            "{argument}: expected real numbers, got a bool among them (booleans are not accepted as numbers)"
        )));
    }
    Ok(())
}

/// Converts any float array-like (numpy array, list, ...) with numpy's
/// `asarray(dtype=float64)`, naming `argument` in the error. A float64 array
/// is used as it is, without a copy.
fn floats<'py>(argument: &str, value: &Bound<'py, PyAny>) -> PyResult<FloatsDyn<'py>> {
    // numpy's asarray(dtype=float64) would quietly drop imaginary parts, parse
    // strings, turn booleans into 0 and 1, and ignore a masked array's mask:
    // each of those is refused, by name, instead.
    let py = value.py();
    let np = py.import("numpy")?;
    // numpy reads [1.0, True] as [1.0, 1.0]: a bool among numbers is
    // refused like a bare one.
    refuse_bools_in(argument, value)?;
    let array = match value.cast::<PyUntypedArray>() {
        Ok(array) => array.clone(),
        Err(_) => np
            .getattr("asarray")?
            .call1((value,))
            .map_err(|e| {
                keep_memory_error(argument, py, e).unwrap_or_else(|e| {
                    error::type_error(format!(
                        "{argument}: expected an array of floats: {}",
                        e.value(py)
                    ))
                })
            })?
            .cast_into::<PyUntypedArray>()?,
    };
    let kind = array.dtype().kind();
    if !matches!(kind, b'f' | b'i' | b'u') {
        return Err(error::type_error(format!(
            "{argument}: expected real numbers, got an array of dtype kind {:?} (bool, complex, string or object)",
            kind as char
        )));
    }
    if value.hasattr("mask")? && value.hasattr("filled")? {
        return Err(error::type_error(format!(
            "{argument}: masked arrays are not accepted; fill or compress them first"
        )));
    }
    // Other dtypes are cast by numpy, which raises MemoryError when the copy
    // cannot be had. (rust-numpy's own conversion goes through a Rust Vec of
    // the sequence's length, allocated infallibly: an int array of 2**40
    // broadcast elements aborted the interpreter.)
    let array = match array.cast::<PyArrayDyn<f64>>() {
        Ok(floats) => floats.clone(),
        Err(_) => {
            let kwargs = pyo3::types::PyDict::new(py);
            kwargs.set_item("dtype", np.getattr("float64")?)?;
            np.getattr("asarray")?
                .call((&array,), Some(&kwargs))
                .map_err(|e| {
                    keep_memory_error(argument, py, e).unwrap_or_else(|e| {
                        error::type_error(format!(
                            "{argument}: expected an array of floats, got {}: {}",
                            type_name(value),
                            e.value(py)
                        ))
                    })
                })?
                .cast_into::<PyArrayDyn<f64>>()?
        }
    };
    array
        .try_readonly()
        .map_err(|e| error::value_error(format!("{argument}: the array cannot be read: {e}")))
}

/// A MemoryError from numpy, renamed to start with `argument`; any other
/// error is handed back for the caller to word.
fn keep_memory_error(argument: &str, py: Python<'_>, e: PyErr) -> Result<PyErr, PyErr> {
    if e.is_instance_of::<PyMemoryError>(py) {
        Ok(error::memory_error(format!("{argument}: {}", e.value(py))))
    } else {
        Err(e)
    }
}

/// The values in logical (row-major) order: one copy of the buffer when it is
/// C-contiguous, an element-wise walk otherwise. (`as_slice` also succeeds for
/// Fortran-ordered arrays, whose memory order is column-major: only the C
/// order may be copied as it lies.) A copy that cannot be allocated is a
/// MemoryError, not an abort.
fn values(argument: &str, array: &FloatsDyn<'_>) -> PyResult<Vec<f64>> {
    let mut out = try_with_capacity(argument, array.len())?;
    match array.as_slice() {
        Ok(slice) if array.is_c_contiguous() => out.extend_from_slice(slice),
        _ => out.extend(array.as_array().iter().copied()),
    }
    Ok(out)
}

/// An empty vector with room for `n` values, or a MemoryError naming
/// `argument` (an infallible allocation aborts the interpreter when the
/// memory cannot be had).
pub fn try_with_capacity<T>(argument: &str, n: usize) -> PyResult<Vec<T>> {
    let mut v = Vec::new();
    v.try_reserve_exact(n).map_err(|_| {
        error::memory_error(format!(
            "{argument}: {n} values ({} bytes) cannot be allocated",
            (n as u128) * std::mem::size_of::<T>() as u128
        ))
    })?;
    Ok(v)
}

fn expect_ndim(argument: &str, array: &FloatsDyn<'_>, ndim: usize, what: &str) -> PyResult<()> {
    if array.ndim() == ndim {
        Ok(())
    } else {
        Err(error::value_error(format!(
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
        Err(_) => f(&values(argument, &a)?),
    }
}

/// A 2-D float array-like as row-major values and its shape.
pub fn rows2(argument: &str, value: &Bound<'_, PyAny>) -> PyResult<(Vec<f64>, usize, usize)> {
    let a = floats(argument, value)?;
    expect_ndim(argument, &a, 2, "a 2-D array")?;
    let shape = a.shape();
    let (r, c) = (shape[0], shape[1]);
    Ok((values(argument, &a)?, r, c))
}

/// An `ndim`-D float array-like as row-major values and its shape.
pub fn values_nd(
    argument: &str,
    value: &Bound<'_, PyAny>,
    ndim: usize,
) -> PyResult<(Vec<f64>, Vec<usize>)> {
    let a = floats(argument, value)?;
    expect_ndim(argument, &a, ndim, &format!("a {ndim}-D array"))?;
    Ok((values(argument, &a)?, a.shape().to_vec()))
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
        2 if a.shape()[1] == dim => values("ys", &a),
        1 if dim == 1 => values("ys", &a),
        _ => Err(error::value_error(format!(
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

/// An integer argument: a Python int, or anything with `__index__` (numpy's
/// integer scalars); booleans and floats are refused.
fn integer<'py>(argument: &str, value: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyInt>> {
    if is_bool(value)? {
        return Err(refuse_bool(argument, "an int"));
    }
    if let Ok(i) = value.cast::<PyInt>() {
        return Ok(i.clone());
    }
    let not_an_int = || {
        error::type_error(format!(
            "{argument}: must be an int, got {}",
            type_name(value)
        ))
    };
    if !value.hasattr("__index__")? {
        return Err(not_an_int());
    }
    value
        .call_method0("__index__")
        .ok()
        .and_then(|i| i.cast_into::<PyInt>().ok())
        .ok_or_else(not_an_int)
}

/// `value` for a message: its digits, or its size when it has too many to
/// read (and Python refuses to print ints of more than 4300 digits).
fn describe_int(value: &Bound<'_, PyInt>) -> String {
    let bits: u64 = value
        .call_method0("bit_length")
        .and_then(|b| b.extract())
        .unwrap_or(u64::MAX);
    if bits <= 256 {
        value.to_string()
    } else {
        let sign = if value.lt(0).unwrap_or(false) {
            "a negative"
        } else {
            "an"
        };
        format!("{sign} int of {bits} bits")
    }
}

/// An integer in `[min, max]`, with a ValueError that gives the range and says
/// which way `value` falls outside it.
fn bounded(
    argument: &str,
    value: &Bound<'_, PyAny>,
    min: u64,
    max: u64,
    range: &str,
) -> PyResult<u64> {
    let i = integer(argument, value)?;
    let negative = i.lt(0)?;
    match i.extract::<u64>() {
        Ok(v) if (min..=max).contains(&v) => Ok(v),
        Ok(v) if v < min => Err(error::value_error(format!(
            "{argument}: must be at least {min}, got {v}"
        ))),
        _ if negative => Err(error::value_error(format!(
            "{argument}: must be at least {min}, got {}",
            describe_int(&i)
        ))),
        _ => Err(error::value_error(format!(
            "{argument}: too large: must be an integer in {range}, got {}",
            describe_int(&i)
        ))),
    }
}

/// A seed: an int in `[0, 2**64)`.
pub fn seed(argument: &str, value: &Bound<'_, PyAny>) -> PyResult<u64> {
    bounded(argument, value, 0, u64::MAX, "[0, 2**64)")
}

/// A seed that may be `None`: fresh entropy from the operating system then, as
/// numpy's `default_rng(None)`. The seed is returned, to be recorded (a
/// filter's `repr` and pickle name it, so that its run can be repeated).
pub fn seed_or_entropy(argument: &str, value: Option<&Bound<'_, PyAny>>) -> PyResult<u64> {
    match value {
        Some(v) if !v.is_none() => seed(argument, v),
        _ => rng::entropy_seed().map_err(|e| e.renamed(argument)).py(),
    }
}

/// A count: an int of at least `min` that fits a `usize`.
pub fn count(argument: &str, value: &Bound<'_, PyAny>, min: usize) -> PyResult<usize> {
    let max = usize::MAX as u64;
    let v = bounded(argument, value, min as u64, max, &format!("[{min}, {max}]"))?;
    Ok(v as usize)
}

/// A string argument (a scheme's or an integrator's name), with a TypeError
/// that names the argument.
pub fn text(argument: &str, value: &Bound<'_, PyAny>) -> PyResult<String> {
    value.extract::<String>().map_err(|_| {
        error::type_error(format!(
            "{argument}: must be a str, got {}",
            type_name(value)
        ))
    })
}

/// A float argument: a Python or numpy float, or an int (numpy's too);
/// booleans are refused, and so are arrays of one or more dimensions (numpy
/// deprecates reading a size-1 array as a number). An int beyond a float's
/// range (`10**400`) is a ValueError that says so, not a type error.
pub fn real(argument: &str, value: &Bound<'_, PyAny>) -> PyResult<f64> {
    if is_bool(value)? {
        return Err(refuse_bool(argument, "a float"));
    }
    if let Ok(array) = value.cast::<PyUntypedArray>() {
        if array.ndim() > 0 {
            return Err(error::type_error(format!(
                "{argument}: must be a float, got an array of shape {:?}",
                array.shape()
            )));
        }
    }
    value.extract::<f64>().map_err(|e| {
        if e.is_instance_of::<PyOverflowError>(value.py()) {
            let what = match value.cast::<PyInt>() {
                Ok(i) => describe_int(i),
                Err(_) => format!("a {} too large", type_name(value)),
            };
            error::value_error(format!(
                "{argument}: out of a float's range (magnitudes up to about 1.8e308), got {what}"
            ))
        } else {
            error::type_error(format!(
                "{argument}: must be a float, got {}",
                type_name(value)
            ))
        }
    })
}

/// A float argument that may be omitted (`None`): `default` then.
pub fn real_or(argument: &str, value: Option<&Bound<'_, PyAny>>, default: f64) -> PyResult<f64> {
    match value {
        Some(v) if !v.is_none() => real(argument, v),
        _ => Ok(default),
    }
}

/// `(low, high)` pairs from any `(n, 2)` float array-like (a list of tuples or
/// lists, or an array).
pub fn pairs(argument: &str, value: &Bound<'_, PyAny>) -> PyResult<Vec<(f64, f64)>> {
    let (rows, r, c) = rows2(argument, value)?;
    if c != 2 {
        return Err(error::value_error(format!(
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

/// Clears an array's WRITEABLE flag in place: for the views a result object
/// hands out over its own memory (`Episode.angle`).
pub fn set_read_only<T, D>(array: &Bound<'_, numpy::PyArray<T, D>>) {
    use numpy::PyUntypedArrayMethods as _;
    // SAFETY: the array is a live numpy array; clearing a flag is what
    // numpy's own setflags(write=False) does, and needs no other check.
    unsafe {
        (*array.as_array_ptr()).flags &= !numpy::npyffi::flags::NPY_ARRAY_WRITEABLE;
    }
}

/// `v` as Python's `repr` writes it: the shortest digits that read back as
/// `v`, in fixed notation for exponents in [-4, 16) and otherwise as `1e-05`
/// or `1.5e+16`. (Rust's `{:?}` has the same digits but writes `1e-5`.)
pub fn py_float(v: f64) -> String {
    if v.is_nan() {
        return "nan".into();
    }
    if v.is_infinite() {
        return if v > 0.0 { "inf" } else { "-inf" }.into();
    }
    // `{:e}` gives the shortest round-trip digits: "-1.2345e3", "0e0".
    let sci = format!("{v:e}");
    let (mantissa, exp) = sci.split_once('e').expect("{:e} writes an exponent");
    let exp: i32 = exp.parse().expect("{:e} writes an integer exponent");
    let (sign, mantissa) = match mantissa.strip_prefix('-') {
        Some(m) => ("-", m),
        None => ("", mantissa),
    };
    let digits: String = mantissa.chars().filter(|c| *c != '.').collect();
    if (-4..16).contains(&exp) {
        if exp >= 0 {
            let int_len = exp as usize + 1;
            if digits.len() <= int_len {
                format!("{sign}{digits}{}.0", "0".repeat(int_len - digits.len()))
            } else {
                format!("{sign}{}.{}", &digits[..int_len], &digits[int_len..])
            }
        } else {
            format!("{sign}0.{}{digits}", "0".repeat((-exp - 1) as usize))
        }
    } else {
        let m = if digits.len() > 1 {
            format!("{}.{}", &digits[..1], &digits[1..])
        } else {
            digits
        };
        let exp_sign = if exp < 0 { '-' } else { '+' };
        format!("{sign}{m}e{exp_sign}{:02}", exp.abs())
    }
}

/// A list of floats as Python writes it: `[0.01, 0.2]`.
pub fn py_floats(values: &[f64]) -> String {
    let items: Vec<String> = values.iter().map(|&v| py_float(v)).collect();
    format!("[{}]", items.join(", "))
}

/// `(low, high)` pairs as Python writes a list of tuples: `[(0.0, 0.5), (0.0, 10.0)]`.
pub fn py_pairs(pairs: &[(f64, f64)]) -> String {
    let items: Vec<String> = pairs
        .iter()
        .map(|&(a, b)| format!("({}, {})", py_float(a), py_float(b)))
        .collect();
    format!("[{}]", items.join(", "))
}

/// The `fall_angle` argument, rad (default π/2, as `run_episode`).
pub fn fall_angle_arg(value: Option<&Bound<'_, PyAny>>) -> PyResult<f64> {
    real_or("fall_angle", value, std::f64::consts::FRAC_PI_2)
}
