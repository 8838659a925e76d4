//! Bindings of `crate::episode`: `Scenario`, `Episode`, `run_episode` and
//! `run_episodes`.
//!
//! A `Scenario` wraps the core's `episode::Scenario`. Its Python fields are the
//! core's, flattened; [`FIELDS`] lists them, `set_field` and `get_field` map each
//! one, and the defaults live in the core alone (`Scenario::default()`).

use numpy::{IntoPyArray, PyArray1, PyArray3, PyArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use pyo3::IntoPyObjectExt;

// Scenario fields read floats and names as every binding does.
use super::convert::{self, real as float, text as name};
use super::error::IntoPy;
use crate::control::{AngleInput, ForceSign, PositionSignal};
use crate::episode::{self, ControllerKind, EndReason, PlantKind};
use crate::filter::Scheme;
use crate::plant::Integrator;

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Scenario>()?;
    m.add_class::<Episode>()?;
    m.add_function(wrap_pyfunction!(run_episode, m)?)?;
    m.add_function(wrap_pyfunction!(run_episodes, m)?)?;
    m.add("PLANTS", PlantKind::NAMES.to_vec())?;
    m.add("CONTROLLERS", ControllerKind::NAMES.to_vec())?;
    m.add("POSITION_SIGNALS", PositionSignal::NAMES.to_vec())?;
    m.add("ANGLE_INPUTS", AngleInput::NAMES.to_vec())?;
    m.add("FORCE_SIGNS", ForceSign::NAMES.to_vec())?;
    m.add("END_REASONS", EndReason::NAMES.to_vec())?;
    Ok(())
}

/// Every field of a Python `Scenario`, in the order `to_dict` and `repr` give them.
const FIELDS: &[&str] = &[
    "plant",
    "controller",
    "n_particles",
    "debris_count",
    "debris_size",
    "dt",
    "duration",
    "initial_angle",
    "initial_angular_velocity",
    "sensor_noise",
    "seed",
    "position_signal",
    "angle_input",
    "force_sign",
    "force_scale",
    "force_limit",
    "pf_gain",
    "pf_angle_range",
    "pf_force_range",
    "pf_process_std",
    "pf_observation_std",
    "pf_resampling",
    "lqr_q",
    "lqr_r",
    "pole_half_length",
    "pole_mass",
    "cart_mass",
    "gravity",
    "hinge_damping",
    "cart_damping",
    "integrator",
    "substeps",
    "solver_iterations",
    "cart_friction",
    "ground_friction",
    "debris_spread",
    "debris_density",
    "debris_friction",
    "track_half_length",
    "pose_every",
];

fn floats<const N: usize>(name: &str, v: &Bound<'_, PyAny>) -> PyResult<[f64; N]> {
    let values = convert::vec1(name, v)?;
    <[f64; N]>::try_from(values.as_slice()).map_err(|_| {
        PyValueError::new_err(format!(
            "{name}: shape mismatch: expected {N} values, got {}",
            values.len()
        ))
    })
}

fn set_field(s: &mut episode::Scenario, field: &str, v: &Bound<'_, PyAny>) -> PyResult<()> {
    match field {
        "plant" => s.plant = PlantKind::parse_named(field, &name(field, v)?).py()?,
        "controller" => s.controller = ControllerKind::parse_named(field, &name(field, v)?).py()?,
        "n_particles" => s.pf.filter.n_particles = convert::count(field, v, 1)?,
        "debris_count" => s.debris.count = convert::count(field, v, 0)?,
        "debris_size" => s.debris.side = float(field, v)?,
        "dt" => s.dt = float(field, v)?,
        "duration" => s.duration = float(field, v)?,
        "initial_angle" => s.initial_angle = float(field, v)?,
        "initial_angular_velocity" => s.initial_angular_velocity = float(field, v)?,
        "sensor_noise" => s.sensor_noise = float(field, v)?,
        "seed" => s.seed = convert::seed(field, v)?,
        "position_signal" => {
            s.law.position = PositionSignal::parse_named(field, &name(field, v)?).py()?
        }
        "angle_input" => {
            s.law.angle_input = AngleInput::parse_named(field, &name(field, v)?).py()?
        }
        "force_sign" => s.law.force_sign = ForceSign::parse_named(field, &name(field, v)?).py()?,
        "force_scale" => s.law.force_scale = float(field, v)?,
        "force_limit" => {
            s.law.force_limit = if v.is_none() {
                f64::INFINITY
            } else {
                float(field, v)?
            }
        }
        "pf_gain" => s.pf.gain = float(field, v)?,
        "pf_angle_range" => {
            let [a, b] = floats::<2>(field, v)?;
            s.pf.filter.ranges[0] = (a, b);
        }
        "pf_force_range" => {
            let [a, b] = floats::<2>(field, v)?;
            s.pf.filter.ranges[1] = (a, b);
        }
        "pf_process_std" => s.pf.filter.process_std = floats::<2>(field, v)?.to_vec(),
        "pf_observation_std" => s.pf.filter.observation_std = float(field, v)?,
        "pf_resampling" => {
            s.pf.filter.scheme = Scheme::parse_named(field, &name(field, v)?).py()?
        }
        "lqr_q" => s.lqr.q = floats::<4>(field, v)?,
        "lqr_r" => s.lqr.r = float(field, v)?,
        "pole_half_length" => s.params.pole_half_length = float(field, v)?,
        "pole_mass" => s.params.pole_mass = float(field, v)?,
        "cart_mass" => s.params.cart_mass = float(field, v)?,
        "gravity" => s.params.gravity = float(field, v)?,
        "hinge_damping" => s.params.hinge_damping = float(field, v)?,
        "cart_damping" => s.params.cart_damping = float(field, v)?,
        "integrator" => s.integrator = Integrator::parse_named(field, &name(field, v)?).py()?,
        "substeps" => s.substeps = convert::count(field, v, 1)?,
        "solver_iterations" => s.solver_iterations = convert::count(field, v, 1)?,
        "cart_friction" => s.cart_friction = float(field, v)?,
        "ground_friction" => s.ground_friction = float(field, v)?,
        "debris_spread" => {
            let [a, b] = floats::<2>(field, v)?;
            s.debris.spread = (a, b);
        }
        "debris_density" => s.debris.density = float(field, v)?,
        "debris_friction" => s.debris.friction = float(field, v)?,
        "track_half_length" => s.track_half_length = float(field, v)?,
        "pose_every" => s.pose_every = convert::count(field, v, 0)?,
        _ => {
            return Err(PyTypeError::new_err(format!(
                "Scenario: unknown field {field:?}; the fields are {}",
                FIELDS.join(", ")
            )))
        }
    }
    Ok(())
}

fn get_field(py: Python<'_>, s: &episode::Scenario, field: &str) -> PyResult<Py<PyAny>> {
    let pair = |(a, b): (f64, f64)| (a, b).into_py_any(py);
    match field {
        "plant" => s.plant.name().into_py_any(py),
        "controller" => s.controller.name().into_py_any(py),
        "n_particles" => s.pf.filter.n_particles.into_py_any(py),
        "debris_count" => s.debris.count.into_py_any(py),
        "debris_size" => s.debris.side.into_py_any(py),
        "dt" => s.dt.into_py_any(py),
        "duration" => s.duration.into_py_any(py),
        "initial_angle" => s.initial_angle.into_py_any(py),
        "initial_angular_velocity" => s.initial_angular_velocity.into_py_any(py),
        "sensor_noise" => s.sensor_noise.into_py_any(py),
        "seed" => s.seed.into_py_any(py),
        "position_signal" => s.law.position.name().into_py_any(py),
        "angle_input" => s.law.angle_input.name().into_py_any(py),
        "force_sign" => s.law.force_sign.name().into_py_any(py),
        "force_scale" => s.law.force_scale.into_py_any(py),
        "force_limit" => {
            if s.law.force_limit.is_infinite() {
                Ok(py.None())
            } else {
                s.law.force_limit.into_py_any(py)
            }
        }
        "pf_gain" => s.pf.gain.into_py_any(py),
        "pf_angle_range" => pair(s.pf.filter.ranges[0]),
        "pf_force_range" => pair(s.pf.filter.ranges[1]),
        "pf_process_std" => pair((s.pf.filter.process_std[0], s.pf.filter.process_std[1])),
        "pf_observation_std" => s.pf.filter.observation_std.into_py_any(py),
        "pf_resampling" => s.pf.filter.scheme.name().into_py_any(py),
        "lqr_q" => PyTuple::new(py, s.lqr.q)?.into_py_any(py),
        "lqr_r" => s.lqr.r.into_py_any(py),
        "pole_half_length" => s.params.pole_half_length.into_py_any(py),
        "pole_mass" => s.params.pole_mass.into_py_any(py),
        "cart_mass" => s.params.cart_mass.into_py_any(py),
        "gravity" => s.params.gravity.into_py_any(py),
        "hinge_damping" => s.params.hinge_damping.into_py_any(py),
        "cart_damping" => s.params.cart_damping.into_py_any(py),
        "integrator" => s.integrator.name().into_py_any(py),
        "substeps" => s.substeps.into_py_any(py),
        "solver_iterations" => s.solver_iterations.into_py_any(py),
        "cart_friction" => s.cart_friction.into_py_any(py),
        "ground_friction" => s.ground_friction.into_py_any(py),
        "debris_spread" => pair(s.debris.spread),
        "debris_density" => s.debris.density.into_py_any(py),
        "debris_friction" => s.debris.friction.into_py_any(py),
        "track_half_length" => s.track_half_length.into_py_any(py),
        "pose_every" => s.pose_every.into_py_any(py),
        _ => Err(pyo3::exceptions::PyAttributeError::new_err(format!(
            "'Scenario' object has no attribute {field:?}"
        ))),
    }
}

/// One closed-loop episode's configuration: a plain, immutable value.
///
/// Every field is a keyword argument with a default (the paper's setting where
/// it gives one, see docs/interpretation.md for the rest); ``Scenario.fields()``
/// lists them. The whole configuration is validated at construction: a bad value
/// raises ``ValueError`` naming the field, an unknown field ``TypeError``.
/// ``replace(**changes)`` returns a modified copy; ``to_dict()`` gives all
/// fields and ``Scenario.from_dict(d)`` takes them back (scenarios pickle).
#[pyclass(module = "pfpendulum._core", frozen, eq, skip_from_py_object)]
#[derive(Clone, PartialEq)]
pub struct Scenario {
    pub(super) inner: episode::Scenario,
}

impl Scenario {
    fn build(base: episode::Scenario, changes: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let mut inner = base;
        if let Some(changes) = changes {
            for (k, v) in changes.iter() {
                let field: String = k.extract()?;
                set_field(&mut inner, &field, &v)?;
            }
        }
        inner.validate().py()?;
        Ok(Self { inner })
    }
}

#[pymethods]
impl Scenario {
    #[new]
    #[pyo3(signature = (**fields))]
    fn new(fields: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        Self::build(episode::Scenario::default(), fields)
    }

    /// A copy with ``changes`` applied (validated like the constructor).
    #[pyo3(signature = (**changes))]
    fn replace(&self, changes: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        Self::build(self.inner.clone(), changes)
    }

    /// A scenario from a dict of fields (what pickling uses).
    #[staticmethod]
    fn from_dict(fields: &Bound<'_, PyDict>) -> PyResult<Self> {
        Self::build(episode::Scenario::default(), Some(fields))
    }

    /// Pickles as ``Scenario.from_dict(self.to_dict())``.
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, PyDict>,))> {
        let from_dict = slf.get_type().getattr("from_dict")?;
        Ok((from_dict, (slf.get().to_dict(py)?,)))
    }

    /// Every field's name.
    #[staticmethod]
    fn fields() -> Vec<&'static str> {
        FIELDS.to_vec()
    }

    /// Every field and its value.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for &f in FIELDS {
            d.set_item(f, get_field(py, &self.inner, f)?)?;
        }
        Ok(d)
    }

    fn __getattr__(&self, py: Python<'_>, field: &str) -> PyResult<Py<PyAny>> {
        get_field(py, &self.inner, field)
    }

    fn __dir__(&self) -> Vec<&'static str> {
        let mut v = FIELDS.to_vec();
        v.extend(["fields", "from_dict", "replace", "to_dict"]);
        v
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let mut parts = Vec::with_capacity(FIELDS.len());
        for &f in FIELDS {
            parts.push(format!(
                "{f}={}",
                get_field(py, &self.inner, f)?.bind(py).repr()?
            ));
        }
        Ok(format!("Scenario({})", parts.join(", ")))
    }

    /// Scenarios are immutable and compare by value, so they hash by value
    /// too (their repr lists every field), and can key dicts and sets.
    fn __hash__(&self, py: Python<'_>) -> PyResult<isize> {
        use std::hash::{Hash, Hasher};
        let mut h = std::collections::hash_map::DefaultHasher::new();
        self.__repr__(py)?.hash(&mut h);
        Ok(h.finish() as isize)
    }
}

/// A recorded episode: row k is control step k at ``time[k] = k·dt``. Arrays
/// (float64 unless said): ``time`` (s), ``cart_position`` (m), ``cart_velocity``
/// (m/s), ``angle`` (rad), ``angular_velocity`` (rad/s), ``observed_angle`` (the
/// sensor's φ), ``force`` (N, held over [t_k, t_k + dt)), ``angle_estimate`` and
/// ``force_estimate`` (the filter's φ̂ and f̂; NaN without a filter), and
/// ``debris_contacts`` (int64, cart-debris pairs in contact). The last row is the
/// state the episode ended in; its force and estimates are NaN. ``end_reason``
/// is one of ``END_REASONS``; ``fallen`` and ``fall_time`` (s, None unless fallen)
/// follow from it. ``scenario`` is the configuration that produced it.
///
/// With ``Scenario(pose_every=n)``, frames for drawing: ``pose_time`` (F,) and
/// ``poses`` (F, B, 5), each body's ``[x, y, angle, half_width, half_height]``
/// (m, m, rad counter-clockwise, m, m; the ground's top is y = 0), bodies in the
/// order of ``body_kinds`` (cart, pole, then debris). Both are None without frames.
#[pyclass(module = "pfpendulum._core", frozen)]
pub struct Episode {
    #[pyo3(get)]
    time: Py<PyArray1<f64>>,
    #[pyo3(get)]
    cart_position: Py<PyArray1<f64>>,
    #[pyo3(get)]
    cart_velocity: Py<PyArray1<f64>>,
    #[pyo3(get)]
    angle: Py<PyArray1<f64>>,
    #[pyo3(get)]
    angular_velocity: Py<PyArray1<f64>>,
    #[pyo3(get)]
    observed_angle: Py<PyArray1<f64>>,
    #[pyo3(get)]
    force: Py<PyArray1<f64>>,
    #[pyo3(get)]
    angle_estimate: Py<PyArray1<f64>>,
    #[pyo3(get)]
    force_estimate: Py<PyArray1<f64>>,
    #[pyo3(get)]
    debris_contacts: Py<PyArray1<i64>>,
    #[pyo3(get)]
    fallen: bool,
    #[pyo3(get)]
    fall_time: Option<f64>,
    #[pyo3(get)]
    end_reason: &'static str,
    #[pyo3(get)]
    scenario: Py<Scenario>,
    #[pyo3(get)]
    pose_time: Option<Py<PyArray1<f64>>>,
    #[pyo3(get)]
    poses: Option<Py<PyArray3<f64>>>,
    #[pyo3(get)]
    body_kinds: Vec<&'static str>,
    len: usize,
}

impl Episode {
    fn new(py: Python<'_>, e: episode::Episode, scenario: Scenario) -> PyResult<Self> {
        let fallen = e.fallen();
        let fall_time = e.fall_time();
        let end_reason = e.end_reason.map(|r| r.name()).unwrap_or("duration");
        let len = e.len();
        let bodies = e.bodies_per_frame();
        let frames = e.pose_time.len();
        let body_kinds = e.poses[..bodies].iter().map(|b| b.kind.name()).collect();
        let (pose_time, poses) = if frames == 0 {
            (None, None)
        } else {
            let flat: Vec<f64> = e
                .poses
                .iter()
                .flat_map(|b| [b.x, b.y, b.angle, b.half_width, b.half_height])
                .collect();
            (
                Some(convert::read_only(e.pose_time.into_pyarray(py))?),
                Some(convert::read_only(
                    flat.into_pyarray(py).reshape([frames, bodies, 5])?,
                )?),
            )
        };
        let arr = |v: Vec<f64>| convert::read_only(v.into_pyarray(py));
        Ok(Self {
            time: arr(e.time)?,
            cart_position: arr(e.cart_position)?,
            cart_velocity: arr(e.cart_velocity)?,
            angle: arr(e.angle)?,
            angular_velocity: arr(e.angular_velocity)?,
            observed_angle: arr(e.observed_angle)?,
            force: arr(e.force)?,
            angle_estimate: arr(e.angle_estimate)?,
            force_estimate: arr(e.force_estimate)?,
            debris_contacts: convert::read_only(
                e.debris_contacts
                    .into_iter()
                    .map(i64::from)
                    .collect::<Vec<_>>()
                    .into_pyarray(py),
            )?,
            fallen,
            fall_time,
            end_reason,
            scenario: Py::new(py, scenario)?,
            pose_time,
            poses,
            body_kinds,
            len,
        })
    }
}

#[pymethods]
impl Episode {
    fn __len__(&self) -> usize {
        self.len
    }

    fn __repr__(&self) -> String {
        let fall = self
            .fall_time
            .map_or_else(|| "None".to_string(), |t| format!("{t:?}"));
        format!(
            "Episode(steps={}, end_reason={:?}, fall_time={fall})",
            self.len, self.end_reason
        )
    }
}

/// Runs one closed-loop episode of ``scenario`` in Rust, with the GIL released,
/// and returns its ``Episode``. The same scenario (seed included) gives the same
/// episode, bit for bit.
#[pyfunction]
fn run_episode(py: Python<'_>, scenario: PyRef<'_, Scenario>) -> PyResult<Episode> {
    let s = scenario.clone();
    let e = py.detach(|| episode::run_episode(&s.inner)).py()?;
    Episode::new(py, e, s)
}

/// Runs every scenario of ``scenarios`` (a sequence of ``Scenario``) in Rust with
/// the GIL released, in parallel across episodes on ``threads`` worker threads
/// (None: one per core). Returns the episodes in order; each equals what
/// ``run_episode`` returns for its scenario.
#[pyfunction]
#[pyo3(signature = (scenarios, threads = None))]
fn run_episodes<'py>(
    py: Python<'py>,
    scenarios: &Bound<'py, PyAny>,
    threads: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyList>> {
    let threads = threads
        .map(|t| convert::count("threads", t, 1))
        .transpose()?;
    let mut list = Vec::new();
    for (i, item) in scenarios.try_iter()?.enumerate() {
        let item = item?;
        let s = item.cast::<Scenario>().map_err(|_| {
            PyTypeError::new_err(format!(
                "scenarios[{i}]: must be a Scenario, got {}",
                convert::type_name(&item)
            ))
        })?;
        list.push(s.get().clone());
    }
    let cores: Vec<episode::Scenario> = list.iter().map(|s| s.inner.clone()).collect();
    // Batches of a few episodes a worker, with a check for Ctrl-C between them
    // (an episode itself runs to its end).
    let workers = threads.unwrap_or_else(rayon::current_num_threads).max(1);
    let mut results = Vec::with_capacity(cores.len());
    for batch in cores.chunks(4 * workers) {
        results.extend(py.detach(|| episode::run_episodes(batch, threads)).py()?);
        py.check_signals()?;
    }
    let mut out = Vec::with_capacity(results.len());
    for (i, (r, s)) in results.into_iter().zip(list).enumerate() {
        let e = r.map_err(|e| PyValueError::new_err(format!("scenarios[{i}]: {e}")))?;
        out.push(Episode::new(py, e, s)?);
    }
    PyList::new(py, out)
}
