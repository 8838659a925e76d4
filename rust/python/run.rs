//! Bindings of `crate::episode::run` and `crate::episode::batch`:
//! `run_episode` (the scenario's law, or a Python controller, in the loop) and
//! `run_episodes` (a batch on the pool, with progress and cancellation).

use std::sync::atomic::AtomicBool;

use pyo3::prelude::*;
use pyo3::types::{PyBool, PyList};

use super::control::PyLaw;
use super::convert;
use super::episode::Episode;
use super::error::{self, IntoPy};
use super::scenario::{scenario_arg, Scenario};
use crate::episode;
use crate::Error;

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(run_episode, m)?)?;
    m.add_function(wrap_pyfunction!(run_episodes, m)?)?;
    Ok(())
}

/// Err(InterruptedError) once ``cancel.is_set()`` is true. An exception
/// raised by ``is_set`` itself reaches the caller as raised; a return that is
/// not a bool is a ``TypeError`` naming ``cancel``.
fn check_cancel(py: Python<'_>, cancel: Option<&Py<PyAny>>) -> PyResult<()> {
    let Some(c) = cancel else { return Ok(()) };
    let set = c.bind(py).call_method0("is_set")?;
    let set = set.cast::<PyBool>().map_err(|_| {
        error::type_error(format!(
            "cancel: is_set() must return a bool, got {}",
            convert::type_name(&set)
        ))
    })?;
    if set.is_true() {
        Err(error::interrupted(
            "run_episodes: cancelled (cancel.is_set() returned True)",
        ))
    } else {
        Ok(())
    }
}

/// Runs `scenarios` on the pool with the GIL released, checking for Ctrl-C
/// (and reporting progress) from this thread between results.
fn run_batch(
    py: Python<'_>,
    scenarios: &[episode::Scenario],
    threads: Option<usize>,
    progress: Option<&Bound<'_, PyAny>>,
    cancel: Option<&Bound<'_, PyAny>>,
) -> PyResult<Vec<crate::Result<episode::Episode>>> {
    let progress = progress.map(|p| p.clone().unbind());
    let cancel = cancel.map(|c| c.clone().unbind());
    let mut raised: Option<PyErr> = None;
    let mut reported = 0;
    let result = py.detach(|| {
        episode::run_episodes_polling(scenarios, threads, |done| {
            Python::attach(|py| {
                let r = py
                    .check_signals()
                    .and_then(|()| check_cancel(py, cancel.as_ref()))
                    .and_then(|()| match &progress {
                        Some(p) if done > reported => {
                            reported = done;
                            p.call1(py, (done,)).map(drop)
                        }
                        _ => Ok(()),
                    });
                match r {
                    Ok(()) => true,
                    Err(e) => {
                        raised = Some(e);
                        false
                    }
                }
            })
        })
    });
    match (result, raised) {
        // Ctrl-C, or an exception in the progress callback: it reaches the
        // caller as it was raised.
        (_, Some(e)) => Err(e),
        (r, None) => r.py(),
    }
}

/// Runs one closed-loop episode of ``scenario`` in Rust, with the GIL released,
/// and returns its ``Episode``. The same scenario (seed included) gives the same
/// episode, bit for bit. Ctrl-C interrupts it.
///
/// ``controller``, if given, replaces the scenario's law (whose fields are
/// then unused): a callable ``f(state, observed_angle) -> force`` (state a
/// float64 array of shape (4,), the angle the sensor's reading, the force a
/// finite float in N) or an object with such an ``act`` method, called once a
/// control step with the GIL held. With an estimator in the scenario
/// (``estimator="kalman"`` or ``"bootstrap"``) it reads the measurements alone: it is called as
/// ``f(estimate, y)``, the estimator's ``x̂`` (shape (4,)) and the measurement
/// ``y = [p̃, φ̃]`` (shape (2,)), and never sees the true state. The object is used as given, not reset; if
/// it has ``angle_estimate`` and ``force_estimate`` they are recorded. An
/// exception raised by it reaches the caller as raised; a return that is not a
/// finite float raises ``ValueError``/``TypeError`` naming ``controller``.
#[pyfunction]
#[pyo3(signature = (scenario, *, controller = None))]
fn run_episode(
    py: Python<'_>,
    scenario: &Bound<'_, PyAny>,
    controller: Option<&Bound<'_, PyAny>>,
) -> PyResult<Episode> {
    let s = scenario_arg(scenario)?;
    if let Some(c) = controller.filter(|c| !c.is_none()) {
        let e = run_with_python_controller(&s.inner, c)?;
        return Episode::new(py, e, s);
    }
    let e = run_batch(py, std::slice::from_ref(&s.inner), None, None, None)?
        .pop()
        .unwrap_or(Err(Error::Interrupted))
        .py()?;
    Episode::new(py, e, s)
}

/// Runs every scenario of ``scenarios`` (an iterable of ``Scenario``) in Rust
/// with the GIL released, in parallel across episodes on ``threads`` worker
/// threads (None: one per core; at most 1024). Returns the episodes in order;
/// each equals what ``run_episode`` returns for its scenario. ``progress``, if
/// given, is called as ``progress(done)`` with the number of finished episodes
/// as they finish. Ctrl-C interrupts the batch, on the main thread; on any
/// thread, ``cancel`` (an object with ``is_set()``, such as a
/// ``threading.Event``), if given, is polled at least every 50 ms, and once
/// it is set the running episodes stop at their next control step and the
/// call raises ``InterruptedError``.
#[pyfunction]
#[pyo3(signature = (scenarios, threads = None, *, progress = None, cancel = None))]
fn run_episodes<'py>(
    py: Python<'py>,
    scenarios: &Bound<'py, PyAny>,
    threads: Option<&Bound<'py, PyAny>>,
    progress: Option<&Bound<'py, PyAny>>,
    cancel: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyList>> {
    let threads = threads
        .filter(|t| !t.is_none())
        .map(|t| convert::count("threads", t, 1))
        .transpose()?;
    if let Some(p) = progress.filter(|p| !p.is_none()) {
        if !p.is_callable() {
            return Err(error::type_error(format!(
                "progress: must be callable, got {}",
                convert::type_name(p)
            )));
        }
    }
    let cancel = cancel.filter(|c| !c.is_none());
    if let Some(c) = cancel {
        if !c.getattr("is_set").is_ok_and(|m| m.is_callable()) {
            return Err(error::type_error(format!(
                "cancel: must have an is_set() method (a threading.Event), got {}",
                convert::type_name(c)
            )));
        }
    }
    let items = scenarios.try_iter().map_err(|_| {
        error::type_error(format!(
            "scenarios: must be an iterable of Scenario, got {}",
            convert::type_name(scenarios)
        ))
    })?;
    let mut list = Vec::new();
    for (i, item) in items.enumerate() {
        let item = item?;
        let s = item.cast::<Scenario>().map_err(|_| {
            error::type_error(format!(
                "scenarios[{i}]: must be a Scenario, got {}",
                convert::type_name(&item)
            ))
        })?;
        list.push(s.get().clone());
    }
    let cores: Vec<episode::Scenario> = list.iter().map(|s| s.inner.clone()).collect();
    let results = run_batch(
        py,
        &cores,
        threads,
        progress.filter(|p| !p.is_none()),
        cancel,
    )?;
    let mut out = Vec::with_capacity(results.len());
    for (i, (r, s)) in results.into_iter().zip(list).enumerate() {
        let e = r.map_err(|e| error::value_error(format!("scenarios[{i}]: {e}")))?;
        out.push(Episode::new(py, e, s)?);
    }
    PyList::new(py, out)
}

/// Runs `scenario` with `controller` (a callable, or an object with `act`) in
/// the loop, on this thread with the GIL held (each step calls Python).
fn run_with_python_controller(
    scenario: &episode::Scenario,
    controller: &Bound<'_, PyAny>,
) -> PyResult<episode::Episode> {
    let mut law = PyLaw::new(
        controller,
        scenario.estimator != episode::EstimatorKind::None,
    )?;
    let e = episode::run_episode_with(scenario, &mut law, &AtomicBool::new(false));
    law.finish(e)
}
