//! A state-space model written in Python, run by the core's bootstrap loop
//! (`crate::filter::run_batched`).
//!
//! The protocol (`pfpendulum.StateSpaceModel`) is three methods, each called
//! with the whole particle array, once a step at most:
//!
//! - `initial(rng, n)` returns x_0 for n particles, shape (n, d);
//! - `transition(t, x, rng)` returns x_t given x_{t-1}, shape (n, d);
//! - `log_likelihood(t, x, y)` returns log p(y_t | x_t), shape (n,).
//!
//! `rng` is a `numpy.random.Generator`, `default_rng(seed)` of the filter's
//! seed, made afresh for each run, so that a run is a pure function of the
//! seed. Every return value is checked here, where the callback is known, and
//! an error names it. An exception raised inside a callback is kept, the loop
//! is stopped with a core error, and the exception is raised again as it was,
//! traceback and all ([`PythonModel::into_error`]).

use std::ffi::c_int;

use numpy::npyffi::{self, npy_intp, PY_ARRAY_API};
use numpy::{
    Element, PyArrayDescrMethods, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArray,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyAttributeError, PyMemoryError};
use pyo3::prelude::*;
use pyo3::types::{PyFloat, PyType};
use rand::Rng;

use super::convert;
use super::error::{self, to_py};
use crate::model::{self, BatchedModel};
use crate::{Error, Result};

/// The protocol's methods, in the order a run calls them.
const METHODS: [&str; 3] = ["initial", "transition", "log_likelihood"];

/// A TypeError naming `model` unless it has the protocol's three methods. A
/// method is missing when looking it up raises AttributeError; any other
/// exception (a property that raises, a Ctrl-C) is raised as it is.
pub fn check_protocol(model: &Bound<'_, PyAny>) -> PyResult<()> {
    let py = model.py();
    if let Ok(class) = model.cast::<PyType>() {
        // Its methods would be unbound: the first call would fail with
        // Python's "missing 1 required positional argument", naming nothing.
        let name = class.name()?;
        return Err(error::type_error(format!(
            "model: must be a model object, got the class {name}: make one first, {name}(...)"
        )));
    }
    let mut missing = Vec::new();
    for name in METHODS {
        let callable = match model.getattr(name) {
            Ok(m) => m.is_callable(),
            Err(e) if e.is_instance_of::<PyAttributeError>(py) => false,
            Err(e) => return Err(e),
        };
        if !callable {
            missing.push(name);
        }
    }
    if missing.is_empty() {
        return Ok(());
    }
    Err(error::type_error(format!(
        "model: must be a LinearGaussianModel or a state-space model with the methods \
         initial(rng, n), transition(t, x, rng) and log_likelihood(t, x, y) \
         (pfpendulum.StateSpaceModel); got {}, which lacks {}",
        convert::type_name(model),
        missing.join(", ")
    )))
}

/// Observations for a Python model: the row-major values, the dimension d of a
/// row, and whether `ys` was 1-D (then each `y` handed to `log_likelihood` is a
/// float, otherwise a 1-D array of d values).
pub fn observations(ys: &Bound<'_, PyAny>) -> PyResult<(Vec<f64>, usize, bool)> {
    let py = ys.py();
    // numpy would read a bool among the observations as 0 or 1.
    convert::refuse_bools_in("ys", ys)?;
    let array = match ys.cast::<PyUntypedArray>() {
        Ok(a) => a.clone(),
        Err(_) => py
            .import("numpy")?
            .getattr("asarray")?
            .call1((ys,))
            .map_err(|e| {
                error::type_error(format!("ys: expected an array of floats: {}", e.value(py)))
            })?
            .cast_into::<PyUntypedArray>()?,
    };
    let (ndim, shape) = (array.ndim(), array.shape().to_vec());
    match ndim {
        1 => Ok((convert::observations(&array, 1)?, 1, true)),
        2 if shape[1] >= 1 => Ok((convert::observations(&array, shape[1])?, shape[1], false)),
        _ => {
            // A wrong dtype is reported before a wrong shape, as everywhere.
            convert::values_nd("ys", &array, ndim)?;
            Err(error::value_error(format!(
                "ys: shape mismatch: expected (T, d) with d >= 1, or (T,), got {shape:?}"
            )))
        }
    }
}

/// `value` when it is exactly a numpy ndarray (no subclass: a masked array
/// is one) of float64 in C order with `ndim` dimensions: the common return of
/// a model, read in place. Anything else goes through `convert`, which
/// applies the crate's rules (and costs a few µs more a call).
fn plain_floats<'py>(
    value: &Bound<'py, PyAny>,
    ndim: usize,
) -> Option<PyReadonlyArrayDyn<'py, f64>> {
    // SAFETY: a type check on a live object, with the GIL held.
    let exact = unsafe { numpy::npyffi::PyArray_CheckExact(value.py(), value.as_ptr()) } != 0;
    if !exact {
        return None;
    }
    let array = value.cast::<PyArrayDyn<f64>>().ok()?;
    if array.ndim() != ndim || !array.is_c_contiguous() {
        return None;
    }
    array.try_readonly().ok()
}

/// A fresh C-ordered float64 array of shape `dims` holding `values` (`what`
/// to hand the callback `model.{method}`), or a MemoryError naming them when
/// numpy cannot allocate it. (rust-numpy's `PyArray::new` and `from_slice`
/// panic there instead.)
fn new_floats<'py>(
    py: Python<'py>,
    method: &str,
    what: &str,
    dims: &[usize],
    values: &[f64],
) -> PyResult<Bound<'py, PyAny>> {
    // Each is the length of a buffer the filter holds, so at most isize::MAX.
    let mut dims: Vec<npy_intp> = dims.iter().map(|&d| d as npy_intp).collect();
    // SAFETY: the GIL is held; the descriptor reference is stolen by
    // PyArray_NewFromDescr as its contract says; a NULL result has set
    // numpy's exception, which `from_owned_ptr_or_err` takes. The array is
    // new, so nothing else sees it while it is filled, and all of its values
    // are written before it is handed out.
    unsafe {
        let ptr = PY_ARRAY_API.PyArray_NewFromDescr(
            py,
            npyffi::get_type_object(py, npyffi::NpyTypes::PyArray_Type),
            f64::get_dtype(py).into_dtype_ptr(),
            dims.len() as c_int,
            dims.as_mut_ptr(),
            std::ptr::null_mut(),
            std::ptr::null_mut(),
            0,
            std::ptr::null_mut(),
        );
        let array = Bound::from_owned_ptr_or_err(py, ptr)
            .map_err(|e| {
                if e.is_instance_of::<PyMemoryError>(py) {
                    error::memory_error(format!("model.{method}: {what}: {}", e.value(py)))
                } else {
                    e
                }
            })?
            .cast_into_unchecked::<PyArrayDyn<f64>>();
        array
            .as_slice_mut()
            .expect("a new array is contiguous")
            .copy_from_slice(values);
        Ok(array.into_any())
    }
}

/// A Python model during one run.
pub struct PythonModel<'py> {
    initial: Bound<'py, PyAny>,
    transition: Bound<'py, PyAny>,
    log_likelihood: Bound<'py, PyAny>,
    rng: Bound<'py, PyAny>,
    observation_dim: usize,
    flat: bool,
    /// The particles' count and state dimension, once `initial` has told.
    k: usize,
    n: usize,
    /// The exception that stopped the run, if a callback raised one.
    error: Option<PyErr>,
}

impl<'py> PythonModel<'py> {
    /// Binds the model's methods and seeds its generator,
    /// `numpy.random.default_rng(seed)`.
    pub fn new(
        model: &Bound<'py, PyAny>,
        seed: u64,
        observation_dim: usize,
        flat: bool,
    ) -> PyResult<Self> {
        check_protocol(model)?;
        let py = model.py();
        let rng = py
            .import("numpy.random")?
            .getattr("default_rng")?
            .call1((seed,))?;
        Ok(Self {
            initial: model.getattr(METHODS[0])?,
            transition: model.getattr(METHODS[1])?,
            log_likelihood: model.getattr(METHODS[2])?,
            rng,
            observation_dim,
            flat,
            k: 0,
            n: 0,
            error: None,
        })
    }

    /// The Python exception for the core error that ended a run: the one a
    /// callback raised (or a check here made), else the core's own.
    pub fn into_error(self, error: Error) -> PyErr {
        self.error.unwrap_or_else(|| to_py(error))
    }

    /// Keeps `e` to be raised, and stops the loop.
    fn fail(&mut self, e: PyErr) -> Error {
        self.error = Some(e);
        Error::invalid(
            "model",
            "a Python callback failed (its exception is raised)",
        )
    }

    /// The particles as a fresh (K, n) float64 array (the model may write to
    /// it), or numpy's MemoryError when it cannot be allocated.
    fn particles(&self, name: &str, x: &[f64]) -> PyResult<Bound<'py, PyAny>> {
        let what = "the particles to hand it";
        new_floats(self.initial.py(), name, what, &[self.k, self.n], x)
    }

    /// A returned array of particles, checked: 2-D of float64-convertible
    /// values, `rows` rows (and `n` columns once known), every value finite;
    /// its values are handed to `take` (in place when it is a plain float64
    /// array), with its column count.
    fn states<T>(
        &self,
        name: &str,
        t: usize,
        value: &Bound<'py, PyAny>,
        rows: usize,
        take: impl FnOnce(&[f64]) -> PyResult<T>,
    ) -> PyResult<(T, usize)> {
        let plain = plain_floats(value, 2);
        let converted;
        let (values, shape): (&[f64], &[usize]) = match &plain {
            Some(a) => (a.as_slice().expect("checked contiguous"), a.shape()),
            None => {
                let argument = format!("model.{name} returned at step {t}");
                converted = convert::values_nd(&argument, value, 2)?;
                (&converted.0, &converted.1)
            }
        };
        let cols = self.check_states(name, t, values, shape, rows)?;
        Ok((take(values)?, cols))
    }

    /// Checks a returned array of particles (see [`Self::states`]) and gives
    /// its column count.
    fn check_states(
        &self,
        name: &str,
        t: usize,
        values: &[f64],
        shape: &[usize],
        rows: usize,
    ) -> PyResult<usize> {
        let cols = if self.n == 0 { shape[1].max(1) } else { self.n };
        if shape != [rows, cols] {
            let expected = if self.n == 0 {
                format!("({rows}, d) with d >= 1")
            } else {
                format!("({rows}, {cols})")
            };
            return Err(error::value_error(format!(
                "model.{name}: must return an array of shape {expected} (particles, state \
                 dimension), got {shape:?} at step {t}"
            )));
        }
        // A branch-free test first (it vectorises); the search only on failure.
        let all_finite = values.iter().fold(true, |ok, v| ok & v.is_finite());
        if let Some(i) = (!all_finite)
            .then(|| values.iter().position(|v| !v.is_finite()))
            .flatten()
        {
            return Err(to_py(model::non_finite_state(
                name,
                values[i],
                i / cols,
                i % cols,
                t,
                "",
            )));
        }
        Ok(cols)
    }

    /// `transition`'s return value, checked, into `next`.
    fn moved(&self, t: usize, value: &Bound<'py, PyAny>, next: &mut [f64]) -> PyResult<()> {
        self.states("transition", t, value, self.k, |x| {
            next.copy_from_slice(x);
            Ok(())
        })
        .map(|_| ())
    }

    /// The observation `y_t` as the model sees it.
    fn observation(&self, y: &[f64]) -> PyResult<Bound<'py, PyAny>> {
        let py = self.initial.py();
        if self.flat {
            Ok(PyFloat::new(py, y[0]).into_any())
        } else {
            new_floats(py, "log_likelihood", "the observation", &[y.len()], y)
        }
    }

    fn try_log_likelihood(
        &self,
        t: usize,
        y: &[f64],
        particles: &[f64],
        out: &mut [f64],
    ) -> PyResult<()> {
        let value = self.log_likelihood.call1((
            t,
            self.particles("log_likelihood", particles)?,
            self.observation(y)?,
        ))?;
        let mut check = |ll: &[f64]| {
            if ll.len() != self.k {
                return Err(error::value_error(format!(
                    "model.log_likelihood: must return an array of shape ({},), one value a \
                     particle, got ({},) at step {t}",
                    self.k,
                    ll.len()
                )));
            }
            let bad = |v: &f64| v.is_nan() | (*v == f64::INFINITY);
            let any_bad = ll.iter().fold(false, |any, v| any | bad(v));
            if let Some(i) = any_bad.then(|| ll.iter().position(bad)).flatten() {
                return Err(to_py(model::bad_log_likelihood(ll[i], i, t)));
            }
            if ll.iter().all(|v| *v == f64::NEG_INFINITY) {
                return Err(to_py(model::impossible_observation(y, t)));
            }
            out.copy_from_slice(ll);
            Ok(())
        };
        match plain_floats(&value, 1) {
            Some(a) => check(a.as_slice().expect("checked contiguous")),
            None => convert::with_slice1(
                &format!("model.log_likelihood returned at step {t}"),
                &value,
                check,
            ),
        }
    }
}

impl BatchedModel for PythonModel<'_> {
    fn observation_dim(&self) -> usize {
        self.observation_dim
    }

    fn initial<R: Rng + ?Sized>(&mut self, k: usize, _rng: &mut R) -> Result<(Vec<f64>, usize)> {
        let drawn = self.initial.call1((&self.rng, k)).and_then(|value| {
            self.states("initial", 0, &value, k, |x| {
                let mut owned = convert::try_with_capacity("model.initial", x.len())?;
                owned.extend_from_slice(x);
                Ok(owned)
            })
        });
        match drawn {
            Ok((x, n)) => {
                (self.k, self.n) = (k, n);
                Ok((x, n))
            }
            Err(e) => Err(self.fail(e)),
        }
    }

    fn transition<R: Rng + ?Sized>(
        &mut self,
        t: usize,
        previous: &[f64],
        _rng: &mut R,
        next: &mut [f64],
    ) -> Result<()> {
        let moved = self
            .particles("transition", previous)
            .and_then(|x| self.transition.call1((t, x, &self.rng)))
            .and_then(|value| self.moved(t, &value, next));
        moved.map_err(|e| self.fail(e))
    }

    fn log_likelihood(
        &mut self,
        t: usize,
        y: &[f64],
        particles: &[f64],
        out: &mut [f64],
    ) -> Result<()> {
        self.try_log_likelihood(t, y, particles, out)
            .map_err(|e| self.fail(e))
    }
}
