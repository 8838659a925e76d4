//! Bindings of `crate::episode::vector`: `EnvBatch`, the engine of
//! `pfpendulum.envs`.

use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;

use super::cell::Cell;
use super::convert;
use super::error::{self, IntoPy};
use super::plant::{kinds, poses_array};
use super::scenario::scenario_arg;
use crate::episode::{vector, ActionKind, EndReason, EnvBatch as CoreBatch, ObservationMode};

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<EnvBatch>()?;
    m.add("OBSERVATIONS", ObservationMode::NAMES.to_vec())?;
    m.add("MAX_ENVS", vector::MAX_ENVS)?;
    Ok(())
}

/// ``num_envs`` simulators of ``scenario`` stepped together in one call across
/// ``threads`` worker threads (None: one per core; 1: this thread), with the
/// GIL released: the engine of ``pfpendulum.envs``. Sub-environment i starts
/// seeded ``scenario.seed + i``; episode j of a sub-environment seeded s runs
/// with ``episode_seed(s, j)``.
///
/// ``action_type`` says what an action is: "force" (N, any finite float),
/// "continuous" (a finite float, clipped to [-1, 1], the force a fraction of
/// ``max_force`` N) or "discrete" (an int, 0 pushing with -``max_force`` N
/// and 1 with +``max_force``). ``step`` takes one action per
/// sub-environment, shape (num_envs, 1) or (num_envs,) for "continuous" and
/// (num_envs,) otherwise; with ``single`` (a batch of one for a single
/// environment) one action, shape (1,) or a scalar for "continuous" and a
/// scalar for "discrete", its errors naming ``action``. A NaN or infinite
/// action is a ``ValueError``.
///
/// ``observation`` is "state" (``[p, ṗ, φ, φ̇]``), "angle" (the sensor's φ) or
/// "measurement" (``[p̃, φ̃]``, the position and angle sensors' readings).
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
    /// How many actions a step takes (one a sub-environment).
    fn len_actions(&self) -> usize {
        self.shape.iter().product()
    }

    fn actions(&self, value: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
        let name = self.argument;
        let array = value
            .py()
            .import("numpy")?
            .call_method1("asarray", (value,))
            .map_err(|e| error::type_error(format!("{name}: {}", e.value(value.py()))))?;
        let shape: Vec<usize> = array.getattr("shape")?.extract()?;
        let kind: String = array.getattr("dtype")?.getattr("kind")?.extract()?;
        let expected = if self.integers { "iu" } else { "iuf" };
        if !expected.contains(kind.as_str()) {
            let what = if self.integers {
                "ints 0 or 1"
            } else {
                "floats"
            };
            return Err(error::type_error(format!(
                "{name}: must be {what}, got an array of dtype kind {kind:?} ({})",
                convert::type_name(value)
            )));
        }
        // A one-dimensional action space also takes its actions flat: (N,)
        // for (N, 1), and a scalar for a single environment's (1,).
        let flat = !self.integers && shape.iter().product::<usize>() == self.len_actions();
        if shape != self.shape && !(flat && shape.len() + 1 == self.shape.len()) {
            return Err(error::value_error(format!(
                "{name}: expected shape {:?}, got {shape:?}",
                self.shape
            )));
        }
        convert::vec1(name, &array.call_method1("reshape", (-1,))?)
    }
}

/// Times, debris contacts and seeds, as arrays.
type NumericInfos<'py> = (
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<i64>>,
    Bound<'py, PyArray1<u64>>,
);

/// The infos' times (s), debris contacts and seeds, as arrays.
fn numeric_infos<'py>(py: Python<'py>, infos: &[vector::StepInfo]) -> NumericInfos<'py> {
    let time: Vec<f64> = infos.iter().map(|i| i.time).collect();
    let contacts: Vec<i64> = infos
        .iter()
        .map(|i| i64::try_from(i.contacts).unwrap_or(i64::MAX))
        .collect();
    let seeds: Vec<u64> = infos.iter().map(|i| i.seed).collect();
    (
        time.into_pyarray(py),
        contacts.into_pyarray(py),
        seeds.into_pyarray(py),
    )
}

/// The infos' end reasons as an object array (None while running), and the
/// mask of where there is one.
fn end_reasons<'py>(
    py: Python<'py>,
    infos: &[vector::StepInfo],
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyArray1<bool>>)> {
    let reasons: Vec<Option<&'static str>> = infos
        .iter()
        .map(|i| i.end_reason.map(|r| r.name()))
        .collect();
    let ended: Vec<bool> = reasons.iter().map(Option::is_some).collect();
    let numpy = py.import("numpy")?;
    let kwargs = pyo3::types::PyDict::new(py);
    kwargs.set_item("dtype", numpy.getattr("object_")?)?;
    let reasons = numpy.call_method("array", (reasons,), Some(&kwargs))?;
    Ok((reasons, ended.into_pyarray(py)))
}

/// Infos as the dict a vector env gives, as gymnasium's ``_add_info`` builds
/// it from the single infos of the sub-environments ``present`` marks:
/// ``time``, ``debris_contacts``, ``seed`` with their ``_key`` masks (0 where
/// masked out), and, where a present one's episode ended, ``end_reason`` (an
/// object array, None elsewhere) with its mask.
fn info_dict_of<'py>(
    py: Python<'py>,
    infos: &[vector::StepInfo],
    present: &[bool],
) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
    let masked: Vec<vector::StepInfo> = infos
        .iter()
        .zip(present)
        .map(|(i, &p)| {
            if p {
                *i
            } else {
                vector::StepInfo {
                    time: 0.0,
                    end_reason: None,
                    contacts: 0,
                    seed: 0,
                }
            }
        })
        .collect();
    let d = pyo3::types::PyDict::new(py);
    let (time, contacts, seeds) = numeric_infos(py, &masked);
    for (key, value) in [
        ("time", time.into_any()),
        ("debris_contacts", contacts.into_any()),
        ("seed", seeds.into_any()),
    ] {
        d.set_item(key, value)?;
        d.set_item(format!("_{key}"), present.to_vec().into_pyarray(py))?;
    }
    if masked.iter().any(|i| i.end_reason.is_some()) {
        let (reasons, ended) = end_reasons(py, &masked)?;
        d.set_item("end_reason", reasons)?;
        d.set_item("_end_reason", ended)?;
    }
    Ok(d)
}

/// A sub-environment's state as ``snapshot`` gives it and ``restore`` takes it.
type SlotTuple = (
    u64,
    u64,
    Option<Vec<f64>>,
    Vec<f64>,
    f64,
    bool,
    bool,
    Option<(Vec<f64>, (f64, Option<String>, usize, u64))>,
);

/// What ``finals`` returns: where an episode ended, the last observations,
/// their infos as a vector info.
type FinalArrays<'py> = (
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, pyo3::types::PyDict>,
);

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
    #[pyo3(signature = (scenario, num_envs, *, action_type = "force", max_force = None, fall_angle = None, observation = "state", autoreset = true, threads = None, single = false, autoreset_mode = "next_step"))]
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
        autoreset_mode: &str,
    ) -> PyResult<Self> {
        let same_step = match autoreset_mode {
            "next_step" => false,
            "same_step" => true,
            other => {
                return Err(error::value_error(format!(
                    "autoreset_mode: must be 'next_step' or 'same_step', got {other:?}"
                )))
            }
        };
        let s = scenario_arg(scenario)?.inner;
        let n = convert::count("num_envs", num_envs, 1)?;
        if single && n != 1 {
            return Err(error::value_error(format!(
                "num_envs: a single environment is a batch of 1, got {n}"
            )));
        }
        let fall = convert::fall_angle_arg(fall_angle)?;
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
                return Err(error::value_error(format!(
                    "action_type: must be 'force', 'continuous' or 'discrete', got {other:?}"
                )))
            }
        };
        let threads = threads
            .filter(|t| !t.is_none())
            .map(|t| convert::count("threads", t, 1))
            .transpose()?;
        let inner = py
            .detach(|| {
                CoreBatch::new(&s, n, fall, mode, action, autoreset, threads)?
                    .with_same_step(same_step)
            })
            .py()?;
        Ok(Self {
            inner: Cell::new(inner),
            shape,
            integers: matches!(action, ActionKind::Discrete { .. }),
            argument: if single { "action" } else { "actions" },
        })
    }

    /// Starts every sub-environment again: with ``seeds`` (one int each),
    /// episode 0 of each; with None, each one's next episode. With
    /// ``starts`` (shape (num_envs, 4)), sub-environment i's new episode starts
    /// at ``starts[i]`` = ``[p, ṗ, φ, φ̇]`` exactly (its later ones as the
    /// scenario says); a start that is not one raises ``ValueError`` naming
    /// ``starts[i]`` and changes nothing. Returns the observations, shape
    /// (num_envs, dim).
    #[pyo3(signature = (seeds = None, starts = None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seeds: Option<&Bound<'py, PyAny>>,
        starts: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let seeds: Option<Vec<u64>> = match seeds.filter(|s| !s.is_none()) {
            None => None,
            Some(s) => Some(
                s.try_iter()
                    .map_err(|_| error::type_error("seeds: must be a sequence of ints"))?
                    .enumerate()
                    .map(|(i, v)| convert::seed(&format!("seeds[{i}]"), &v?))
                    .collect::<PyResult<_>>()?,
            ),
        };
        let starts: Option<Vec<[f64; 4]>> = match starts.filter(|s| !s.is_none()) {
            None => None,
            Some(s) => Some(
                s.try_iter()
                    .map_err(|_| error::type_error("starts: must be a sequence of [p, ṗ, φ, φ̇]"))?
                    .enumerate()
                    .map(|(i, v)| {
                        let name = format!("starts[{i}]");
                        let x = convert::vec1(&name, &v?)?;
                        <[f64; 4]>::try_from(x.as_slice()).map_err(|_| {
                            error::value_error(format!(
                                "{name}: must hold 4 numbers [p, ṗ, φ, φ̇], got {}",
                                x.len()
                            ))
                        })
                    })
                    .collect::<PyResult<_>>()?,
            ),
        };
        let inner = self.inner.get_mut();
        match starts {
            None => py.detach(|| inner.reset(seeds.as_deref())).py()?,
            Some(x) => py.detach(|| inner.reset_at(seeds.as_deref(), &x)).py()?,
        }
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

    /// Every sub-environment's info as the dict a vector env gives (as
    /// gymnasium's ``_add_info`` builds it from single infos): ``time``,
    /// ``debris_contacts``, ``seed`` with their ``_key`` masks, and, where an
    /// episode ended, ``end_reason`` (an object array, None elsewhere) with
    /// its mask.
    fn info_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
        let infos = self.inner.get().infos();
        info_dict_of(py, &infos, &vec![true; infos.len()])
    }

    /// After a step in the same-step mode: a bool mask of the sub-environments
    /// whose episode the step ended, their last observations (shape
    /// (num_envs, dim), NaN elsewhere) and their infos, as ``info_dict()``
    /// gives them but masked to those sub-environments.
    fn finals<'py>(&self, py: Python<'py>) -> PyResult<FinalArrays<'py>> {
        let b = self.inner.get();
        let finals = b.finals();
        let d = b.mode().dim();
        let mask: Vec<bool> = finals.iter().map(Option::is_some).collect();
        let mut obs = vec![f64::NAN; finals.len() * d];
        let mut infos = b.infos();
        for (i, f) in finals.iter().enumerate() {
            if let Some((o, info)) = f {
                obs[i * d..(i + 1) * d].copy_from_slice(&o[..d]);
                infos[i] = *info;
            }
        }
        let obs = obs.into_pyarray(py).reshape([finals.len(), d])?;
        let info = info_dict_of(py, &infos, &mask)?;
        Ok((mask.into_pyarray(py), obs, info))
    }

    /// Every sub-environment's state, for a copy (pickling): a list of
    /// ``(seed, episode, start or None, forces, reward, terminated, truncated,
    /// final or None)``, ``final`` the same-step mode's ``(observation,
    /// (time, end_reason, debris_contacts, seed))``. ``restore`` takes it.
    fn snapshot(&self) -> PyResult<Vec<SlotTuple>> {
        Ok(self
            .inner
            .get()
            .snapshot()
            .py()?
            .into_iter()
            .map(|s| {
                let last = s.last.map(|(o, i)| {
                    (
                        o.to_vec(),
                        (
                            i.time,
                            i.end_reason.map(|r| r.name().to_string()),
                            i.contacts,
                            i.seed,
                        ),
                    )
                });
                (
                    s.seed,
                    s.episode,
                    s.start_at.map(|x| x.to_vec()),
                    s.forces,
                    s.reward,
                    s.terminated,
                    s.truncated,
                    last,
                )
            })
            .collect())
    }

    /// Puts every sub-environment where ``states`` (a ``snapshot()`` of a
    /// batch of the same scenario and options) says, replaying each one's
    /// episode: bit for bit. A bad state raises ``ValueError`` and changes
    /// nothing.
    fn restore(&mut self, py: Python<'_>, states: Vec<SlotTuple>) -> PyResult<()> {
        let four = |name: &str, v: Vec<f64>| {
            <[f64; 4]>::try_from(v.as_slice())
                .map_err(|_| error::value_error(format!("{name}: must hold 4 numbers")))
        };
        let mut parsed = Vec::with_capacity(states.len());
        for (i, (seed, episode, start, forces, reward, terminated, truncated, last)) in
            states.into_iter().enumerate()
        {
            let name = format!("states[{i}]");
            let start_at = start.map(|x| four(&name, x)).transpose()?;
            let last = match last {
                None => None,
                Some((o, (time, reason, contacts, seed))) => {
                    let end_reason = reason
                        .map(|r| EndReason::parse_named(&name, &r))
                        .transpose()
                        .py()?;
                    let info = vector::StepInfo {
                        time,
                        end_reason,
                        contacts,
                        seed,
                    };
                    Some((four(&name, o)?, info))
                }
            };
            parsed.push(vector::SlotState {
                seed,
                episode,
                start_at,
                forces,
                reward,
                terminated,
                truncated,
                last,
            });
        }
        let inner = self.inner.get_mut();
        py.detach(|| inner.restore(&parsed)).py()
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
