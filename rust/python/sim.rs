//! Bindings of `crate::episode::sim` and `crate::episode::vector`:
//! `Simulator`, `Controller` (a scenario's law as an object), `EnvBatch`
//! (the engine of `pfpendulum.envs`), and a Python controller in the closed
//! loop of `run_episode`.

use std::sync::atomic::AtomicBool;
use std::sync::{Mutex, MutexGuard};

use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;

use super::convert;
use super::episode::Scenario;
use super::error::IntoPy;
use super::plant::state4;
use crate::control::{self, Observation};
use crate::episode::{self, sim, vector, ActionKind, EnvBatch as CoreBatch, ObservationMode};
use crate::error::check_finite;
use crate::plant::BodyPose;

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Simulator>()?;
    m.add_class::<Controller>()?;
    m.add_class::<EnvBatch>()?;
    m.add_function(wrap_pyfunction!(episode_seed, m)?)?;
    m.add("OBSERVATIONS", ObservationMode::NAMES.to_vec())?;
    m.add("MAX_ENVS", vector::MAX_ENVS)?;
    Ok(())
}

/// A core value behind a mutex: pyo3 classes must be `Sync`, and the
/// plant and law trait objects are only `Send`. Methods that take `&mut self`
/// reach it without locking (`get_mut`); the others lock it, which cannot
/// contend (pyo3's borrow flag already excludes a concurrent `&mut self`).
struct Cell<T>(Mutex<T>);

impl<T> Cell<T> {
    fn new(value: T) -> Self {
        Self(Mutex::new(value))
    }

    fn get(&self) -> MutexGuard<'_, T> {
        // A poisoned lock only means a panic while it was held; the value is
        // the core's, which keeps its invariants through a caught panic.
        self.0.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn get_mut(&mut self) -> &mut T {
        self.0.get_mut().unwrap_or_else(|e| e.into_inner())
    }
}

/// The `scenario` argument: a Scenario, or a TypeError naming it.
pub(super) fn scenario_arg(value: &Bound<'_, PyAny>) -> PyResult<Scenario> {
    Ok(value
        .cast::<Scenario>()
        .map_err(|_| {
            PyTypeError::new_err(format!(
                "scenario: must be a Scenario, got {}",
                convert::type_name(value)
            ))
        })?
        .get()
        .clone())
}

fn fall_angle_arg(value: Option<&Bound<'_, PyAny>>) -> PyResult<f64> {
    convert::real_or("fall_angle", value, std::f64::consts::FRAC_PI_2)
}

/// Poses as a float64 array of shape (B, 5): ``[x, y, angle, half_width,
/// half_height]`` a body.
fn poses_array<'py>(py: Python<'py>, poses: &[BodyPose]) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let flat: Vec<f64> = poses
        .iter()
        .flat_map(|b| [b.x, b.y, b.angle, b.half_width, b.half_height])
        .collect();
    flat.into_pyarray(py).reshape([poses.len(), 5])
}

fn kinds(poses: &[BodyPose]) -> Vec<&'static str> {
    poses.iter().map(|b| b.kind.name()).collect()
}

/// The seed of episode ``episode`` of a sequence started from ``seed``:
/// ``seed`` itself for episode 0, then a seed derived from both (what the
/// environments of ``pfpendulum.envs`` reset to when no seed is given).
#[pyfunction]
fn episode_seed(seed: &Bound<'_, PyAny>, episode: &Bound<'_, PyAny>) -> PyResult<u64> {
    Ok(sim::episode_seed(
        convert::seed("seed", seed)?,
        convert::seed("episode", episode)?,
    ))
}

/// The plant of ``scenario`` (analytic or world, with its debris), its sensor
/// (with ``sensor_noise``), its clock and its end, seeded by the scenario,
/// stepped one control step of ``scenario.dt`` at a time.
///
/// The episode ends (``done``) when the state is non-finite, |φ| exceeds
/// ``fall_angle`` (rad, in (0, π/2]; default π/2, as ``run_episode``), |p|
/// exceeds ``track_half_length``, or at the duration. With the scenario's own
/// law (``Controller``), this loop reproduces ``run_episode(scenario)`` bit
/// for bit::
///
///     sim, ctrl = Simulator(scenario), Controller(scenario)
///     s = sim.reset()
///     while not sim.done:
///         s = sim.step(ctrl.act(s, sim.observe()))
///
/// The sensor draws once per control step: ``observe()`` returns the reading
/// of the current step, the same however often it is called, and ``step``
/// draws it if nobody asked, so that later readings stay ``run_episode``'s.
#[pyclass(module = "pfpendulum._core")]
pub struct Simulator {
    inner: Cell<sim::Simulator>,
}

#[pymethods]
impl Simulator {
    #[new]
    #[pyo3(signature = (scenario, *, fall_angle = None))]
    fn new(scenario: &Bound<'_, PyAny>, fall_angle: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let s = scenario_arg(scenario)?.inner;
        let inner = sim::Simulator::with_fall_angle(&s, fall_angle_arg(fall_angle)?).py()?;
        Ok(Self {
            inner: Cell::new(inner),
        })
    }

    /// Starts the episode again at t = 0 (with ``seed``; None: the
    /// scenario's) and returns the state, shape (4,): ``[p, ṗ, φ, φ̇]``.
    #[pyo3(signature = (seed = None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let seed = seed
            .filter(|s| !s.is_none())
            .map(|s| convert::seed("seed", s))
            .transpose()?;
        let inner = self.inner.get_mut();
        Ok(py
            .detach(|| inner.reset(seed))
            .py()?
            .to_vec()
            .into_pyarray(py))
    }

    /// The sensor's reading of φ at this step, rad (with ``sensor_noise``).
    fn observe(&mut self) -> f64 {
        self.inner.get_mut().observe()
    }

    /// Holds ``force`` (N, +x positive; a finite float) on the cart for one
    /// control step and returns the next state, shape (4,). A bad force, or a
    /// step after the end, raises ``ValueError`` and changes nothing.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        force: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let force = convert::real("force", force)?;
        check_finite("force", force).py()?;
        let inner = self.inner.get_mut();
        Ok(py
            .detach(|| inner.step(force))
            .py()?
            .to_vec()
            .into_pyarray(py))
    }

    /// The current state, shape (4,).
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner.get().state().to_vec().into_pyarray(py)
    }

    /// The time of the current step, ``k·dt``, s.
    #[getter]
    fn time(&self) -> f64 {
        self.inner.get().time()
    }

    /// The current control step k.
    #[getter]
    fn step_index(&self) -> usize {
        self.inner.get().step_index()
    }

    /// Whether the episode has ended.
    #[getter]
    fn done(&self) -> bool {
        self.inner.get().done()
    }

    /// Why the episode ended (one of ``END_REASONS``), or None while it runs.
    #[getter]
    fn end_reason(&self) -> Option<&'static str> {
        self.inner.get().end_reason().map(|r| r.name())
    }

    /// Cart-debris collider pairs in contact during the last step.
    #[getter]
    fn debris_contacts(&self) -> usize {
        self.inner.get().debris_contacts()
    }

    /// The fall angle, rad.
    #[getter]
    fn fall_angle(&self) -> f64 {
        self.inner.get().fall_angle()
    }

    /// The scenario (its seed that of the current episode).
    #[getter]
    fn scenario(&self) -> Scenario {
        Scenario {
            inner: self.inner.get().scenario().clone(),
        }
    }

    /// Every body's pose, shape (B, 5): ``[x, y, angle, half_width,
    /// half_height]`` (m, m, rad counter-clockwise, m, m), bodies in the
    /// order of ``body_kinds`` (as ``Episode.poses``' frames).
    fn poses<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        poses_array(py, &self.inner.get().poses())
    }

    /// Each body's kind: "cart", "pole", then "debris".
    #[getter]
    fn body_kinds(&self) -> Vec<&'static str> {
        kinds(&self.inner.get().poses())
    }

    fn __repr__(&self) -> String {
        let s = self.inner.get();
        format!(
            "Simulator(time={}, done={}, end_reason={:?})",
            convert::py_float(s.time()),
            if s.done() { "True" } else { "False" },
            s.end_reason().map_or("None", |r| r.name())
        )
    }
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
        let force = self.inner.get_mut().force(&Observation { angle, state });
        if !force.is_finite() {
            return Err(PyValueError::new_err(format!(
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

/// A callable ``f(state, observed_angle) -> force`` (or an object's ``act``)
/// as the core's controller. The first error (raised by ``f``, or a return
/// that is not a finite float) is kept and ends the loop: it answers NaN,
/// which ends the episode, and `run` then raises the error.
struct PyLaw<'py> {
    act: Bound<'py, PyAny>,
    /// The object, when it has ``angle_estimate`` and ``force_estimate``.
    estimates: Option<Bound<'py, PyAny>>,
    error: Option<PyErr>,
}

impl PyLaw<'_> {
    fn call(&self, o: &Observation) -> PyResult<f64> {
        let py = self.act.py();
        py.check_signals()?;
        let state = o.state.to_vec().into_pyarray(py);
        let out = self.act.call1((state, o.angle))?;
        // convert's errors name the controller and say what was wrong: a
        // type, an array, or an int beyond a float's range.
        let force = convert::real("controller: the force it returned", &out)?;
        if !force.is_finite() {
            return Err(PyValueError::new_err(format!(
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

/// Runs `scenario` with `controller` (a callable, or an object with `act`) in
/// the loop, on this thread with the GIL held (each step calls Python).
pub(super) fn run_with_python_controller(
    scenario: &episode::Scenario,
    controller: &Bound<'_, PyAny>,
) -> PyResult<episode::Episode> {
    let act = if controller.hasattr("act")? {
        controller.getattr("act")?
    } else {
        controller.clone()
    };
    if !act.is_callable() {
        return Err(PyTypeError::new_err(format!(
            "controller: must be a callable f(state, observed_angle) -> force or an object with .act (None: the scenario's own law), got {}",
            convert::type_name(controller)
        )));
    }
    let estimates = (controller.hasattr("angle_estimate")?
        && controller.hasattr("force_estimate")?)
    .then(|| controller.clone());
    let mut law = PyLaw {
        act,
        estimates,
        error: None,
    };
    let e = episode::run_episode_with(scenario, &mut law, &AtomicBool::new(false));
    match law.error {
        Some(err) => Err(err),
        None => e.py(),
    }
}

/// ``num_envs`` simulators of ``scenario`` stepped together in one call across
/// ``threads`` worker threads (None: one per core; 1: this thread), with the
/// GIL released: the engine of ``pfpendulum.envs``. Sub-environment i starts
/// seeded ``scenario.seed + i``; episode j of a sub-environment seeded s runs
/// with ``episode_seed(s, j)``.
///
/// ``action_type`` says what an action is: "force" (N, any finite float),
/// "continuous" (a float in [-1, 1], the force a fraction of ``max_force``
/// N) or "discrete" (an int, 0 pushing with -``max_force`` N and 1 with
/// +``max_force``). ``step`` takes one action per sub-environment, shape
/// (num_envs, 1) for "continuous" and (num_envs,) otherwise; with ``single``
/// (a batch of one for a single environment) one action, shape (1,) for
/// "continuous" and a scalar for "discrete", its errors naming ``action``.
///
/// ``observation`` is "state" (``[p, ṗ, φ, φ̇]``) or "angle" (the sensor's φ).
/// Each step gives reward 1 (0 for an autoreset step); an episode is
/// terminated when the pole falls past ``fall_angle``, the cart leaves the
/// track, the state becomes non-finite (the observation then stays the last
/// finite one) or the engine panics, and truncated at the duration. With
/// ``autoreset`` (gymnasium's next-step mode), the step after an end starts
/// the next episode, its action ignored; without it, that step raises.
#[pyclass(module = "pfpendulum._core")]
pub struct EnvBatch {
    inner: Cell<CoreBatch>,
    /// The shape ``step`` expects, and the name its errors give.
    shape: Vec<usize>,
    integers: bool,
    argument: &'static str,
}

impl EnvBatch {
    fn arrays<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let b = self.inner.get();
        let (n, d) = (b.len(), b.mode().dim());
        b.observations().into_pyarray(py).reshape([n, d])
    }

    /// The actions as floats, checked for shape and (discrete) integer type.
    fn actions(&self, value: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
        let name = self.argument;
        let array = value
            .py()
            .import("numpy")?
            .call_method1("asarray", (value,))
            .map_err(|e| PyTypeError::new_err(format!("{name}: {}", e.value(value.py()))))?;
        let shape: Vec<usize> = array.getattr("shape")?.extract()?;
        let kind: String = array.getattr("dtype")?.getattr("kind")?.extract()?;
        let expected = if self.integers { "iu" } else { "iuf" };
        if !expected.contains(kind.as_str()) {
            let what = if self.integers {
                "ints 0 or 1"
            } else {
                "floats"
            };
            return Err(PyTypeError::new_err(format!(
                "{name}: must be {what}, got an array of dtype kind {kind:?} ({})",
                convert::type_name(value)
            )));
        }
        if shape != self.shape {
            return Err(PyValueError::new_err(format!(
                "{name}: expected shape {:?}, got {shape:?}",
                self.shape
            )));
        }
        convert::vec1(name, &array.call_method1("reshape", (-1,))?)
    }
}

/// What a step returns: observations, rewards, terminated, truncated.
type StepArrays<'py> = (
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
);

#[pymethods]
impl EnvBatch {
    #[new]
    #[pyo3(signature = (scenario, num_envs, *, action_type = "force", max_force = None, fall_angle = None, observation = "state", autoreset = true, threads = None, single = false))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        scenario: &Bound<'_, PyAny>,
        num_envs: &Bound<'_, PyAny>,
        action_type: &str,
        max_force: Option<&Bound<'_, PyAny>>,
        fall_angle: Option<&Bound<'_, PyAny>>,
        observation: &str,
        autoreset: bool,
        threads: Option<&Bound<'_, PyAny>>,
        single: bool,
    ) -> PyResult<Self> {
        let s = scenario_arg(scenario)?.inner;
        let n = convert::count("num_envs", num_envs, 1)?;
        if single && n != 1 {
            return Err(PyValueError::new_err(format!(
                "num_envs: a single environment is a batch of 1, got {n}"
            )));
        }
        let fall = fall_angle_arg(fall_angle)?;
        let mode = ObservationMode::parse_named("observation", observation).py()?;
        let force = || convert::real_or("max_force", max_force, f64::NAN);
        let (action, shape) = match action_type {
            "force" => (ActionKind::Force, vec![n]),
            "continuous" => (
                ActionKind::Continuous {
                    max_force: force()?,
                },
                if single { vec![1] } else { vec![n, 1] },
            ),
            "discrete" => (
                ActionKind::Discrete { force: force()? },
                if single { vec![] } else { vec![n] },
            ),
            other => {
                return Err(PyValueError::new_err(format!(
                    "action_type: must be 'force', 'continuous' or 'discrete', got {other:?}"
                )))
            }
        };
        let threads = threads
            .filter(|t| !t.is_none())
            .map(|t| convert::count("threads", t, 1))
            .transpose()?;
        let inner = py
            .detach(|| CoreBatch::new(&s, n, fall, mode, action, autoreset, threads))
            .py()?;
        Ok(Self {
            inner: Cell::new(inner),
            shape,
            integers: matches!(action, ActionKind::Discrete { .. }),
            argument: if single { "action" } else { "actions" },
        })
    }

    /// Starts every sub-environment again: with ``seeds`` (one int each),
    /// episode 0 of each; with None, each one's next episode. Returns the
    /// observations, shape (num_envs, dim).
    #[pyo3(signature = (seeds = None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seeds: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let seeds: Option<Vec<u64>> = match seeds.filter(|s| !s.is_none()) {
            None => None,
            Some(s) => Some(
                s.try_iter()
                    .map_err(|_| PyTypeError::new_err("seeds: must be a sequence of ints"))?
                    .enumerate()
                    .map(|(i, v)| convert::seed(&format!("seeds[{i}]"), &v?))
                    .collect::<PyResult<_>>()?,
            ),
        };
        let inner = self.inner.get_mut();
        py.detach(|| inner.reset(seeds.as_deref())).py()?;
        self.arrays(py)
    }

    /// Steps every sub-environment under its action. Returns
    /// ``(observations, rewards, terminated, truncated)``. A bad action raises
    /// ``ValueError`` (``TypeError`` for a wrong type) and changes nothing.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
    ) -> PyResult<StepArrays<'py>> {
        let actions = self.actions(actions)?;
        let single = self.argument == "action";
        let inner = self.inner.get_mut();
        py.detach(|| inner.step(&actions))
            .map_err(|e| match e.argument() {
                Some(a) if single && a.starts_with("actions") => e.renamed("action"),
                _ => e,
            })
            .py()?;
        let obs = self.arrays(py)?;
        let b = self.inner.get();
        Ok((
            obs,
            b.rewards().into_pyarray(py),
            b.terminated().into_pyarray(py),
            b.truncated().into_pyarray(py),
        ))
    }

    /// The number of sub-environments.
    fn __len__(&self) -> usize {
        self.inner.get().len()
    }

    /// The observations of the last step or reset, shape (num_envs, dim).
    #[getter]
    fn observations<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.arrays(py)
    }

    /// The observation mode: "state" or "angle".
    #[getter]
    fn observation(&self) -> &'static str {
        self.inner.get().mode().name()
    }

    /// Sub-environment ``index``'s poses, shape (B, 5), as ``Simulator.poses``.
    fn poses<'py>(&self, py: Python<'py>, index: usize) -> PyResult<Bound<'py, PyArray2<f64>>> {
        poses_array(py, &self.inner.get().poses(index).py()?)
    }

    /// Sub-environment ``index``'s body kinds.
    fn body_kinds(&self, index: usize) -> PyResult<Vec<&'static str>> {
        Ok(kinds(&self.inner.get().poses(index).py()?))
    }

    /// Sub-environment ``index``'s time (s), end reason (None while it
    /// runs), debris contacts and the seed of its current episode.
    fn info(&self, index: usize) -> PyResult<(f64, Option<&'static str>, usize, u64)> {
        let b = self.inner.get();
        let s = b.simulator(index).py()?;
        Ok((
            s.time(),
            s.end_reason().map(|r| r.name()),
            s.debris_contacts(),
            s.scenario().seed,
        ))
    }
}
