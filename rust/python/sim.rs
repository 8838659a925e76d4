//! Bindings of `crate::episode::sim`: `Simulator`, the step API, and
//! `episode_seed`.

use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::prelude::*;

use super::cell::Cell;
use super::convert;
use super::error::IntoPy;
use super::plant::{kinds, poses_array};
use super::scenario::{scenario_arg, Scenario};
use crate::check::check_finite;
use crate::episode::sim;

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Simulator>()?;
    m.add_function(wrap_pyfunction!(episode_seed, m)?)?;
    Ok(())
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
        let inner =
            sim::Simulator::with_fall_angle(&s, convert::fall_angle_arg(fall_angle)?).py()?;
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

    /// The measurement of this step, ``y = [p̃, φ̃]``, shape (2,): the
    /// position sensor's reading of p (m, with ``position_noise``) and the
    /// angle sensor's of φ (rad, the reading ``observe()`` gives). Asking
    /// twice in a step gives the same reading.
    fn measure<'py>(&mut self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner.get_mut().measure().to_vec().into_pyarray(py)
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

    /// The cart's deepest overlap with a piece of debris at the end of any
    /// rapier substep of the last step, m (0 without debris).
    #[getter]
    fn debris_penetration(&self) -> f64 {
        self.inner.get().debris_touch().penetration
    }

    /// The skids' crossings of pieces within their reach during the last step.
    #[getter]
    fn debris_crossings(&self) -> usize {
        self.inner.get().debris_touch().crossings
    }

    /// Of those, the crossings without a contact (pieces through a skid).
    #[getter]
    fn debris_tunnelled(&self) -> usize {
        self.inner.get().debris_touch().tunnelled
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
