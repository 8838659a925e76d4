//! Bindings of `crate::control` (and the plant quantity its laws read): eq (5)'s
//! f1 and the pole offset `l·sin φ`, so that Python's measures and figures use
//! the core's definitions instead of repeating them.
//!
//! Both take a float (and return a float) or an array-like of any shape (and
//! return a new float64 array of that shape). Every input must be finite, and
//! so must every output: an element that is not, or that overflows, is a
//! `ValueError` naming the argument and the element's index.

use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{IntoPyArray, PyArray1, PyUntypedArray};
use pyo3::prelude::*;
use pyo3::types::{PyList, PyTuple};

use super::cell::Cell;
use super::convert;
use super::error::{self, IntoPy};
use super::plant::state4;
use super::scenario::scenario_arg;
use crate::check::check_finite;
use crate::control::{self, eom, Observation};
use crate::episode;
use crate::error::try_vec;
use crate::plant::CartPoleParams;

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Controller>()?;
    m.add_class::<Estimator>()?;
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
    // numpy would read a bool among the numbers as 0 or 1.
    convert::refuse_bools_in(argument, value)?;
    // asanyarray keeps a masked array masked, so that `with_slice1` refuses it.
    let array = py
        .import("numpy")?
        .call_method1("asanyarray", (value,))
        .map_err(|e| {
            error::type_error(format!(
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
        .map_err(|e| error::value_error(format!("{argument}: {e}")))?;
    Ok(out.into_pyarray(py).into_any())
}

fn finite_result(argument: &str, what: &str, x: f64, y: f64) -> PyResult<f64> {
    if y.is_finite() {
        Ok(y)
    } else {
        Err(error::value_error(format!(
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

/// The law of ``scenario`` (its ``controller`` field: "eom", "pf", "lqr" or
/// "none", with the law's fields) as an object, seeded as ``run_episode``
/// seeds it. ``act(state, observed_angle)`` returns the force of one control
/// step, N; the "pf" law steps its filter there.
#[pyclass(module = "pfpendulum._core")]
pub struct Controller {
    scenario: episode::Scenario,
    inner: Cell<Box<dyn control::Controller + Send>>,
}

#[pymethods]
impl Controller {
    #[new]
    fn new(scenario: &Bound<'_, PyAny>) -> PyResult<Self> {
        let scenario = scenario_arg(scenario)?.inner;
        let inner = scenario.build_controller().py()?;
        Ok(Self {
            scenario,
            inner: Cell::new(inner),
        })
    }

    /// The force (N) for ``state`` (shape (4,), the true ``[p, ṗ, φ, φ̇]``)
    /// and the sensor's ``observed_angle`` (rad). Both must be finite; a law
    /// that breaks down (a non-finite force) raises ``ValueError``.
    fn act(
        &mut self,
        state: &Bound<'_, PyAny>,
        observed_angle: &Bound<'_, PyAny>,
    ) -> PyResult<f64> {
        let state = state4("state", state)?;
        let angle = convert::real("observed_angle", observed_angle)?;
        check_finite("observed_angle", angle).py()?;
        let force = self.inner.get_mut().force(&Observation {
            angle,
            position: state[0],
            state,
        });
        if !force.is_finite() {
            return Err(error::value_error(format!(
                "act: the law's force is not finite ({force}) for this state and angle"
            )));
        }
        Ok(force)
    }

    /// The filter's φ̂ after the last ``act`` (NaN without a filter), rad.
    #[getter]
    fn angle_estimate(&self) -> f64 {
        self.inner.get().angle_estimate()
    }

    /// The filter's f̂ after the last ``act`` (NaN without a filter).
    #[getter]
    fn force_estimate(&self) -> f64 {
        self.inner.get().force_estimate()
    }

    /// Starts the law afresh, as built from the scenario.
    fn reset(&mut self) -> PyResult<()> {
        *self.inner.get_mut() = self.scenario.build_controller().py()?;
        Ok(())
    }
}

/// `(A_d, B_d)` as numpy arrays.
type LinearModel<'py> = (Bound<'py, numpy::PyArray2<f64>>, Bound<'py, PyArray1<f64>>);

/// The state estimator of ``scenario`` (its ``estimator`` field, "kalman" or
/// "bootstrap", with the ``estimator_*`` fields and the sensors' noises, the
/// particles drawing from the seed's estimator stream) as an object, built as
/// ``run_episode`` builds it. ``update(y, force)`` takes the measurement ``y =
/// [p̃, φ̃]`` of a control step (``Simulator.measure()``) and the force held over
/// the step before it (None at the first update after a reset), and returns
/// the estimate ``x̂ = [p̂, ṗ̂, φ̂, φ̇̂]``, shape (4,). A loop of ``Simulator``,
/// ``Estimator`` and ``Controller`` steps the episode ``run_episode`` records,
/// bit for bit::
///
///     sim, est, law = pf.Simulator(s), pf.Estimator(s), pf.Controller(s)
///     force = None
///     while not sim.done:
///         x_hat = est.update(sim.measure(), force)
///         force = law.act(x_hat, sim.observe())
///         sim.step(force)
#[pyclass(module = "pfpendulum._core")]
pub struct Estimator {
    scenario: episode::Scenario,
    inner: Cell<Box<dyn control::Estimator + Send>>,
}

#[pymethods]
impl Estimator {
    #[new]
    fn new(scenario: &Bound<'_, PyAny>) -> PyResult<Self> {
        let scenario = scenario_arg(scenario)?.inner;
        scenario.validate().py()?;
        let inner = scenario.build_estimator().py()?.ok_or_else(|| {
            error::value_error(
                "scenario: its estimator is \"none\" (the controller reads the true state); \
                 give estimator=\"kalman\" or \"bootstrap\"",
            )
        })?;
        Ok(Self {
            scenario,
            inner: Cell::new(inner),
        })
    }

    /// The estimate after measuring ``y`` (shape (2,), ``[p̃, φ̃]``, finite),
    /// ``force`` (N, finite) having been held over the last control step:
    /// None at the first update after a reset, a float at every later one.
    /// Shape (4,). Bad arguments raise ``ValueError``/``TypeError`` naming
    /// them, and leave the estimator unchanged.
    #[pyo3(signature = (y, force = None))]
    fn update<'py>(
        &mut self,
        py: Python<'py>,
        y: &Bound<'py, PyAny>,
        force: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let v = convert::vec1("y", y)?;
        let y = <[f64; 2]>::try_from(v.as_slice()).map_err(|_| {
            error::value_error(format!(
                "y: shape mismatch: expected (2,) = [p_measured, phi_measured], got ({},)",
                v.len()
            ))
        })?;
        let force = match force.filter(|f| !f.is_none()) {
            Some(f) => Some(convert::real("force", f)?),
            None => None,
        };
        let x = self.inner.get_mut().update(y, force).py()?;
        Ok(x.to_vec().into_pyarray(py))
    }

    /// The covariance of the last estimate, shape (4, 4): the Kalman
    /// filter's error covariance, or the particles' weighted covariance.
    #[getter]
    fn covariance<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray2<f64>> {
        let c = self.inner.get().covariance();
        numpy::ndarray::Array2::from_shape_fn((4, 4), |(i, j)| c[i][j]).into_pyarray(py)
    }

    /// The effective sample size after the last update (NaN for the Kalman
    /// filter, which has no particles).
    #[getter]
    fn ess(&self) -> f64 {
        self.inner.get().ess()
    }

    /// Back to the prior at t = 0, as built from the scenario.
    fn reset(&mut self) {
        self.inner.get_mut().reset();
    }

    /// ``(A_d, B_d)``, shapes (4, 4) and (4,): the discrete linear model the
    /// Kalman filter predicts with, ``x_{k+1} = A_d x_k + B_d u_k`` (eqs
    /// (3)-(4) linearised about upright, zero-order hold over dt).
    #[getter]
    fn linear_model<'py>(&self, py: Python<'py>) -> PyResult<Option<LinearModel<'py>>> {
        let Some((a, b)) = self.inner.get().linear_model() else {
            return Ok(None);
        };
        let a = numpy::ndarray::Array2::from_shape_fn((4, 4), |(i, j)| a[i][j]).into_pyarray(py);
        Ok(Some((a, b.to_vec().into_pyarray(py))))
    }

    /// The scenario it was built from.
    #[getter]
    fn scenario(&self) -> super::scenario::Scenario {
        super::scenario::Scenario {
            inner: self.scenario.clone(),
        }
    }
}

/// A callable ``f(state, observed_angle) -> force`` (or an object's ``act``)
/// as the core's controller. The first error (raised by ``f``, or a return
/// that is not a finite float) is kept and ends the loop: it answers NaN,
/// which ends the episode, and `run` then raises the error.
pub(super) struct PyLaw<'py> {
    act: Bound<'py, PyAny>,
    /// Whether it is called as ``f(estimate, y)`` (an estimator in the loop)
    /// rather than ``f(state, observed_angle)``.
    measurements: bool,
    /// The object, when it has ``angle_estimate`` and ``force_estimate``.
    estimates: Option<Bound<'py, PyAny>>,
    error: Option<PyErr>,
}

impl<'py> PyLaw<'py> {
    /// `controller` (a callable, or an object with `act`) as a law, called as
    /// ``f(estimate, y)`` when `measurements` (an estimator in the loop), else
    /// as ``f(state, observed_angle)``; a `TypeError` naming `controller` for
    /// anything else.
    pub(super) fn new(controller: &Bound<'py, PyAny>, measurements: bool) -> PyResult<Self> {
        let act = if controller.hasattr("act")? {
            controller.getattr("act")?
        } else {
            controller.clone()
        };
        if !act.is_callable() {
            return Err(error::type_error(format!(
                "controller: must be a callable f(state, observed_angle) -> force or an object with .act (None: the scenario's own law), got {}",
                convert::type_name(controller)
            )));
        }
        let estimates = (controller.hasattr("angle_estimate")?
            && controller.hasattr("force_estimate")?)
        .then(|| controller.clone());
        Ok(PyLaw {
            act,
            measurements,
            estimates,
            error: None,
        })
    }

    /// The first error the law met (it ended the run), else the run's result.
    pub(super) fn finish<T>(self, result: crate::Result<T>) -> PyResult<T> {
        match self.error {
            Some(err) => Err(err),
            None => result.py(),
        }
    }

    fn call(&self, o: &Observation) -> PyResult<f64> {
        let py = self.act.py();
        py.check_signals()?;
        let state = o.state.to_vec().into_pyarray(py);
        let out = if self.measurements {
            self.act
                .call1((state, vec![o.position, o.angle].into_pyarray(py)))?
        } else {
            self.act.call1((state, o.angle))?
        };
        // convert's errors name the controller and say what was wrong: a
        // type, an array, or an int beyond a float's range.
        let force = convert::real("controller: the force it returned", &out)?;
        if !force.is_finite() {
            return Err(error::value_error(format!(
                "controller: returned a non-finite force ({force})"
            )));
        }
        Ok(force)
    }

    fn estimate(&self, name: &str) -> f64 {
        self.estimates
            .as_ref()
            .and_then(|o| o.getattr(name).ok())
            .and_then(|v| v.extract::<f64>().ok())
            .unwrap_or(f64::NAN)
    }
}

impl control::Controller for PyLaw<'_> {
    fn force(&mut self, o: &Observation) -> f64 {
        if self.error.is_some() {
            return f64::NAN;
        }
        match self.call(o) {
            Ok(f) => f,
            Err(e) => {
                self.error = Some(e);
                f64::NAN
            }
        }
    }

    fn angle_estimate(&self) -> f64 {
        self.estimate("angle_estimate")
    }

    fn force_estimate(&self) -> f64 {
        self.estimate("force_estimate")
    }
}
