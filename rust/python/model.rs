//! Bindings of `crate::model`: the linear-Gaussian model and the Kalman filter.

use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArray3, PyArrayMethods, PyUntypedArrayMethods, ToPyArray,
};
use pyo3::prelude::*;

use super::convert;
use super::error::IntoPy;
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
/// x_0 ~ N(m0, P0), and y_0 observes x_0.
#[pyclass(module = "pfpendulum._core", frozen)]
pub struct LinearGaussianModel {
    pub(super) inner: model::LinearGaussianModel,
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

    /// Simulates ``steps`` states and observations from ``seed``. Returns
    /// ``(xs, ys)`` of shapes (steps, n) and (steps, d).
    #[pyo3(signature = (steps, seed = None))]
    fn simulate<'py>(
        &self,
        py: Python<'py>,
        steps: &Bound<'py, PyAny>,
        seed: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Trajectory<'py>> {
        let steps = convert::count("steps", steps, 0)?;
        let seed = match seed {
            Some(s) => convert::seed("seed", s)?,
            None => 0,
        };
        let mut r = rng::from_seed(seed);
        let (xs, ys) = self.inner.simulate(steps, &mut r).py()?;
        Ok((
            xs.into_pyarray(py)
                .reshape([steps, self.inner.state_dim()])?,
            ys.into_pyarray(py)
                .reshape([steps, self.inner.observation_dim()])?,
        ))
    }

    fn __repr__(&self) -> String {
        format!(
            "LinearGaussianModel(state_dim={}, observation_dim={}, noise_dim={})",
            self.inner.state_dim(),
            self.inner.observation_dim(),
            self.inner.noise_dim()
        )
    }
}

/// States and observations of a simulation.
type Trajectory<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>);

/// Filtered moments: ``mean`` (T, n), ``cov`` (T, n, n), ``loglik``, and ``ess``
/// (T,) for particle filters (None for the Kalman filter).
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
}

impl FilterResult {
    pub fn new(py: Python<'_>, out: FilterOutput, ess: Option<Vec<f64>>) -> PyResult<Self> {
        let (t, n) = (out.steps, out.state_dim);
        Ok(Self {
            mean: convert::read_only(out.mean.into_pyarray(py).reshape([t, n])?)?,
            cov: convert::read_only(out.cov.into_pyarray(py).reshape([t, n, n])?)?,
            loglik: out.loglik,
            ess: ess
                .map(|e| convert::read_only(e.into_pyarray(py)))
                .transpose()?,
        })
    }
}

#[pymethods]
impl FilterResult {
    fn __repr__(&self, py: Python<'_>) -> String {
        format!(
            "FilterResult(steps={}, state_dim={}, loglik={})",
            self.mean.bind(py).shape()[0],
            self.mean.bind(py).shape()[1],
            self.loglik
        )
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
        pyo3::exceptions::PyTypeError::new_err("model: must be a LinearGaussianModel")
    })?;
    let model = model.get();
    let ys = convert::observations(ys, model.inner.observation_dim())?;
    let out = model::kalman_filter(&model.inner, &ys).py()?;
    FilterResult::new(py, out, None)
}
