//! Bindings of `crate::model`: the linear-Gaussian model and the Kalman filter.

use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArray3, PyArrayMethods, PyUntypedArrayMethods, ToPyArray,
};
use pyo3::prelude::*;
use pyo3::types::PyTuple;

use super::convert;
use super::error::{self, IntoPy};
use crate::model::{self, FilterOutput, StateSpaceModel};
use crate::rng;

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<LinearGaussianModel>()?;
    m.add_class::<FilterResult>()?;
    m.add_function(wrap_pyfunction!(kalman_filter, m)?)?;
    Ok(())
}

/// The linear-Gaussian model of eqs (1)-(2):
/// x_t = F x_{t-1} + G v_t, v_t ~ N(0, Q); y_t = H x_t + w_t, w_t ~ N(0, R);
/// x_0 ~ N(m0, P0), and y_0 observes x_0. Immutable; pickles and copies.
#[pyclass(module = "pfpendulum._core", frozen)]
pub struct LinearGaussianModel {
    pub(super) inner: model::LinearGaussianModel,
}

impl From<model::LinearGaussianModel> for LinearGaussianModel {
    fn from(inner: model::LinearGaussianModel) -> Self {
        Self { inner }
    }
}

/// A matrix as nested Python lists of floats.
fn matrix_repr(m: &nalgebra::DMatrix<f64>) -> String {
    let rows: Vec<String> = m
        .row_iter()
        .map(|r| convert::py_floats(&r.iter().copied().collect::<Vec<_>>()))
        .collect();
    format!("[{}]", rows.join(", "))
}

/// The model's construction as Python: `LinearGaussianModel(F=[[...]], ...)`.
pub(super) fn model_repr(m: &model::LinearGaussianModel) -> String {
    format!(
        "LinearGaussianModel(F={}, G={}, H={}, Q={}, R={}, m0={}, P0={})",
        matrix_repr(&m.f),
        matrix_repr(&m.g),
        matrix_repr(&m.h),
        matrix_repr(&m.q),
        matrix_repr(&m.r),
        convert::py_floats(m.m0.as_slice()),
        matrix_repr(&m.p0)
    )
}

fn matrix_to_py<'py>(
    py: Python<'py>,
    m: &nalgebra::DMatrix<f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let rows: Vec<f64> = m.transpose().as_slice().to_vec();
    rows.into_pyarray(py).reshape([m.nrows(), m.ncols()])
}

#[pymethods]
impl LinearGaussianModel {
    #[new]
    #[pyo3(signature = (F, G, H, Q, R, m0, P0))]
    #[allow(non_snake_case)]
    fn new(
        F: &Bound<'_, PyAny>,
        G: &Bound<'_, PyAny>,
        H: &Bound<'_, PyAny>,
        Q: &Bound<'_, PyAny>,
        R: &Bound<'_, PyAny>,
        m0: &Bound<'_, PyAny>,
        P0: &Bound<'_, PyAny>,
    ) -> PyResult<Self> {
        let inner = model::LinearGaussianModel::new(
            convert::matrix("F", F)?,
            convert::matrix("G", G)?,
            convert::matrix("H", H)?,
            convert::matrix("Q", Q)?,
            convert::matrix("R", R)?,
            convert::dvector("m0", m0)?,
            convert::matrix("P0", P0)?,
        )
        .py()?;
        Ok(Self { inner })
    }

    /// The state dimension n.
    #[getter]
    fn state_dim(&self) -> usize {
        self.inner.state_dim()
    }

    /// The observation dimension d.
    #[getter]
    fn observation_dim(&self) -> usize {
        self.inner.observation_dim()
    }

    #[getter(F)]
    fn f<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        matrix_to_py(py, &self.inner.f)
    }
    #[getter(G)]
    fn g<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        matrix_to_py(py, &self.inner.g)
    }
    #[getter(H)]
    fn h<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        matrix_to_py(py, &self.inner.h)
    }
    #[getter(Q)]
    fn q<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        matrix_to_py(py, &self.inner.q)
    }
    #[getter(R)]
    fn r<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        matrix_to_py(py, &self.inner.r)
    }
    #[getter]
    fn m0<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner.m0.as_slice().to_pyarray(py)
    }
    #[getter(P0)]
    fn p0<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        matrix_to_py(py, &self.inner.p0)
    }

    /// Simulates ``steps`` states and observations from ``seed`` (fresh OS
    /// entropy when None). Returns ``(xs, ys)`` of shapes (steps, n) and (steps, d).
    #[pyo3(signature = (steps, seed = None))]
    fn simulate<'py>(
        &self,
        py: Python<'py>,
        steps: &Bound<'py, PyAny>,
        seed: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Trajectory<'py>> {
        let steps = convert::count("steps", steps, 0)?;
        let mut r = match seed {
            Some(s) => rng::from_seed(convert::seed("seed", s)?),
            None => rng::from_entropy().py()?,
        };
        let (xs, ys) = self.inner.simulate(steps, &mut r).py()?;
        Ok((
            xs.into_pyarray(py)
                .reshape([steps, self.inner.state_dim()])?,
            ys.into_pyarray(py)
                .reshape([steps, self.inner.observation_dim()])?,
        ))
    }

    /// The construction, as Python (evaluated, it gives an equal model).
    fn __repr__(&self) -> String {
        model_repr(&self.inner)
    }

    /// Models are equal when their seven matrices are, element by element
    /// (the derived factors follow from them). They are immutable but hold
    /// float matrices, so they do not hash.
    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        let Ok(other) = other.cast::<LinearGaussianModel>() else {
            return false;
        };
        let (a, b) = (&self.inner, &other.get().inner);
        a.f == b.f
            && a.g == b.g
            && a.h == b.h
            && a.q == b.q
            && a.r == b.r
            && a.m0 == b.m0
            && a.p0 == b.p0
    }

    /// Pickling: the seven matrices, checked again on the way back.
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let py = slf.py();
        let m = &slf.get().inner;
        let args = PyTuple::new(
            py,
            [
                matrix_to_py(py, &m.f)?.into_any(),
                matrix_to_py(py, &m.g)?.into_any(),
                matrix_to_py(py, &m.h)?.into_any(),
                matrix_to_py(py, &m.q)?.into_any(),
                matrix_to_py(py, &m.r)?.into_any(),
                m.m0.as_slice().to_pyarray(py).into_any(),
                matrix_to_py(py, &m.p0)?.into_any(),
            ],
        )?;
        Ok((slf.get_type().into_any(), args))
    }
}

/// States and observations of a simulation.
type Trajectory<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>);

/// Filtered moments: ``mean`` (T, n), ``cov`` (T, n, n), ``loglik``, and, for
/// particle filters (None for the Kalman filter), ``ess`` (T,), the effective
/// sample size after weighting at each step, and ``resampled`` (T,), whether
/// step t began by resampling (never step 0). The arrays are read-only. The constructor checks the shapes and that every value is
/// finite (``loglik`` may be -inf: an observation impossible under the model);
/// the filters build results themselves, and pickling uses it.
#[pyclass(module = "pfpendulum._core", frozen)]
pub struct FilterResult {
    #[pyo3(get)]
    mean: Py<PyArray2<f64>>,
    #[pyo3(get)]
    cov: Py<PyArray3<f64>>,
    #[pyo3(get)]
    loglik: f64,
    #[pyo3(get)]
    ess: Option<Py<PyArray1<f64>>>,
    #[pyo3(get)]
    resampled: Option<Py<PyArray1<bool>>>,
}

impl FilterResult {
    /// The result of `out`, with a particle filter's ESS and resampling flags.
    pub fn new(
        py: Python<'_>,
        out: FilterOutput,
        particle: Option<(Vec<f64>, Vec<bool>)>,
    ) -> PyResult<Self> {
        let (ess, resampled) = particle.unzip();
        Self::from_parts(py, out, ess, resampled)
    }

    fn from_parts(
        py: Python<'_>,
        out: FilterOutput,
        ess: Option<Vec<f64>>,
        resampled: Option<Vec<bool>>,
    ) -> PyResult<Self> {
        let (t, n) = (out.steps, out.state_dim);
        Ok(Self {
            mean: convert::read_only(out.mean.into_pyarray(py).reshape([t, n])?)?,
            cov: convert::read_only(out.cov.into_pyarray(py).reshape([t, n, n])?)?,
            loglik: out.loglik,
            ess: ess
                .map(|e| convert::read_only(e.into_pyarray(py)))
                .transpose()?,
            resampled: resampled
                .map(|r| convert::read_only(r.into_pyarray(py)))
                .transpose()?,
        })
    }
}

/// `len` booleans from a 1-D array-like of booleans (a TypeError for any other
/// dtype: 0 and 1 are not flags).
fn flags(argument: &str, value: &Bound<'_, PyAny>, len: usize) -> PyResult<Vec<bool>> {
    let array = value
        .py()
        .import("numpy")?
        .getattr("asarray")?
        .call1((value,))
        .map_err(|e| {
            error::type_error(format!(
                "{argument}: expected an array of booleans: {}",
                e.value(value.py())
            ))
        })?;
    let array = array.cast::<PyArray1<bool>>().map_err(|_| {
        let described = match array.cast::<numpy::PyUntypedArray>() {
            Ok(a) => format!("dtype {} and shape {:?}", a.dtype(), a.shape()),
            Err(_) => convert::type_name(&array),
        };
        error::type_error(format!(
            "{argument}: expected a 1-D array of booleans, got {described}"
        ))
    })?;
    let flags = array.readonly().as_array().to_vec();
    if flags.len() != len {
        return Err(error::value_error(format!(
            "{argument}: shape mismatch: expected ({len},) to match mean's, got ({},)",
            flags.len()
        )));
    }
    Ok(flags)
}

/// A ValueError unless every value is finite.
fn check_all_finite(argument: &str, values: &[f64]) -> PyResult<()> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(error::value_error(format!(
            "{argument}: must be finite, got {} at flat index {i}",
            values[i]
        ))),
    }
}

#[pymethods]
impl FilterResult {
    #[new]
    #[pyo3(signature = (mean, cov, loglik, ess = None, resampled = None))]
    fn py_new(
        py: Python<'_>,
        mean: &Bound<'_, PyAny>,
        cov: &Bound<'_, PyAny>,
        loglik: &Bound<'_, PyAny>,
        ess: Option<&Bound<'_, PyAny>>,
        resampled: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let (mean, t, n) = convert::rows2("mean", mean)?;
        check_all_finite("mean", &mean)?;
        let (cov, shape) = convert::values_nd("cov", cov, 3)?;
        if shape != [t, n, n] {
            return Err(error::value_error(format!(
                "cov: shape mismatch: expected ({t}, {n}, {n}) to match mean's ({t}, {n}), got {shape:?}"
            )));
        }
        check_all_finite("cov", &cov)?;
        let loglik = convert::real("loglik", loglik)?;
        if loglik.is_nan() || loglik == f64::INFINITY {
            return Err(error::value_error(format!(
                "loglik: must be finite or -inf, got {loglik}"
            )));
        }
        let ess = match ess {
            None => None,
            Some(e) => {
                let e = convert::vec1("ess", e)?;
                if e.len() != t {
                    return Err(error::value_error(format!(
                        "ess: shape mismatch: expected ({t},) to match mean's, got ({},)",
                        e.len()
                    )));
                }
                check_all_finite("ess", &e)?;
                Some(e)
            }
        };
        let resampled = match resampled {
            None => None,
            Some(r) if r.is_none() => None,
            Some(r) => Some(flags("resampled", r, t)?),
        };
        let out = FilterOutput {
            steps: t,
            state_dim: n,
            mean,
            cov,
            loglik,
        };
        Self::from_parts(py, out, ess, resampled)
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        let shape = self.mean.bind(py).shape();
        format!(
            "<FilterResult: {} steps, state_dim {}, loglik {}{}{}>",
            shape[0],
            shape[1],
            convert::py_float(self.loglik),
            if self.ess.is_some() { ", with ess" } else { "" },
            if self.resampled.is_some() {
                ", with resampled"
            } else {
                ""
            }
        )
    }

    /// Pickling: the arrays and the log-likelihood.
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let py = slf.py();
        let r = slf.get();
        let args = PyTuple::new(
            py,
            [
                r.mean.bind(py).clone().into_any(),
                r.cov.bind(py).clone().into_any(),
                r.loglik.into_pyobject(py)?.into_any(),
                match &r.ess {
                    Some(e) => e.bind(py).clone().into_any(),
                    None => py.None().into_bound(py),
                },
                match &r.resampled {
                    Some(e) => e.bind(py).clone().into_any(),
                    None => py.None().into_bound(py),
                },
            ],
        )?;
        Ok((slf.get_type().into_any(), args))
    }
}

/// The exact Kalman filter of ``model`` over ``ys`` of shape (T, d) (or (T,)
/// when d = 1; a row with a NaN is missing). Returns a ``FilterResult``.
#[pyfunction]
fn kalman_filter(
    py: Python<'_>,
    model: &Bound<'_, PyAny>,
    ys: &Bound<'_, PyAny>,
) -> PyResult<FilterResult> {
    let model = model.cast::<LinearGaussianModel>().map_err(|_| {
        error::type_error(format!(
            "model: must be a LinearGaussianModel, got {}",
            convert::type_name(model)
        ))
    })?;
    let model = model.get();
    let ys = convert::observations(ys, model.inner.observation_dim())?;
    let out = model::kalman_filter(&model.inner, &ys).py()?;
    FilterResult::new(py, out, None)
}
