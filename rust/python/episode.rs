//! Bindings of `crate::episode`: `Scenario`, `Episode`, `run_episode` and
//! `run_episodes`.
//!
//! A `Scenario` wraps the core's `episode::Scenario`. Its fields come from the
//! core's one declaration (`scenario_fields!`): this file expands it into the
//! constructor's keywords, one getter each, `to_dict`, `field_info` and the
//! signature that `help()` and `inspect.signature` show. The defaults and the
//! validation live in the core alone.

use numpy::{IntoPyArray, PyArray1, PyArray3, PyArrayMethods};
use pyo3::exceptions::{PyAttributeError, PyInterruptedError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyList};
use pyo3::IntoPyObjectExt;

use super::convert;
use super::error::IntoPy;
use super::field::PyField;
use crate::control::{AngleInput, ForceSign, PositionSignal};
use crate::episode::{self, scenario_fields, ControllerKind, EndReason, PlantKind};
use crate::filter::Scheme;
use crate::plant::{DebrisLayout, Integrator, WorldPreset};
use crate::Error;

/// The debris the world of ``scenario`` starts with whose centres lie in
/// ``[x_min, x_max)`` (m): a float64 array of shape (n, 2), each row a piece's
/// centre ``[x, y]``, in increasing x. Either layout: a patch (the pieces of
/// ``debris_spread``; infinite ends are fine) or the endless field (a pure
/// function of the seed and x, so that split intervals give the same pieces;
/// the interval must be finite, within 1e9 m of the origin, and hold at most
/// 1e7 pieces). Empty for the analytic plant, which has no debris.
#[pyfunction]
fn debris_layout<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    x_min: &Bound<'py, PyAny>,
    x_max: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
    let scenario = scenario
        .cast::<Scenario>()
        .map_err(|_| PyTypeError::new_err("scenario: must be a Scenario"))?
        .get()
        .inner
        .clone();
    let x_min = convert::real("x_min", x_min)?;
    let x_max = convert::real("x_max", x_max)?;
    let pieces = py.detach(|| scenario.debris_layout(x_min, x_max)).py()?;
    let n = pieces.len();
    let flat: Vec<f64> = pieces.into_iter().flatten().collect();
    flat.into_pyarray(py).reshape([n, 2])
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Scenario>()?;
    m.add_class::<Episode>()?;
    m.add_function(wrap_pyfunction!(run_episode, m)?)?;
    m.add_function(wrap_pyfunction!(run_episodes, m)?)?;
    m.add_function(wrap_pyfunction!(debris_layout, m)?)?;
    m.add("PLANTS", PlantKind::NAMES.to_vec())?;
    m.add("DEBRIS_LAYOUTS", DebrisLayout::NAMES.to_vec())?;
    m.add("WORLD_PRESETS", WorldPreset::NAMES.to_vec())?;
    m.add("CONTROLLERS", ControllerKind::NAMES.to_vec())?;
    m.add("POSITION_SIGNALS", PositionSignal::NAMES.to_vec())?;
    m.add("ANGLE_INPUTS", AngleInput::NAMES.to_vec())?;
    m.add("FORCE_SIGNS", ForceSign::NAMES.to_vec())?;
    m.add("END_REASONS", EndReason::NAMES.to_vec())?;
    Ok(())
}

/// One closed-loop episode's configuration: a plain, immutable value.
///
/// Every field is a keyword-only argument with a default (the paper's setting
/// where it gives one; docs/scenario.md lists every field with its unit and
/// valid range, docs/interpretation.md the readings the paper leaves open) and
/// an attribute of the same name. The whole configuration is validated at
/// construction: a bad value raises ``ValueError`` naming the field, a wrong
/// type or an unknown field ``TypeError``. A scenario is immutable:
/// ``s.replace(dt=0.01)`` returns a modified copy. ``to_dict()`` gives every
/// field and ``Scenario.from_dict(d)`` takes them back; scenarios compare and
/// hash by value, and pickle.
#[pyclass(module = "pfpendulum._core", frozen, eq, skip_from_py_object)]
#[derive(Clone, PartialEq)]
pub struct Scenario {
    pub(super) inner: episode::Scenario,
}

fn unknown_field(field: &str) -> PyErr {
    PyTypeError::new_err(format!(
        "Scenario: unknown field '{field}'; the fields are {}",
        FIELDS.join(", ")
    ))
}

/// The unit, for a getter's doc.
macro_rules! unit_doc {
    ("") => {
        ""
    };
    ($unit:literal) => {
        concat!(" Unit: ", $unit, ".")
    };
}

macro_rules! py_scenario {
    ($(
        $(#[doc = $doc:literal])+
        $name:ident : $ty:ty = $default:expr, unit $unit:literal, check $check:expr;
    )+) => {
        /// Every field's name, in declaration order.
        const FIELDS: &[&str] = &[$(stringify!($name)),+];

        fn set_field(s: &mut episode::Scenario, field: &str, v: &Bound<'_, PyAny>) -> PyResult<()> {
            match field {
                $( stringify!($name) => s.$name = <$ty as PyField>::extract(field, v)?, )+
                _ => return Err(unknown_field(field)),
            }
            Ok(())
        }

        fn get_field(py: Python<'_>, s: &episode::Scenario, field: &str) -> PyResult<Py<PyAny>> {
            match field {
                $( stringify!($name) => PyField::to_py(&s.$name, py), )+
                _ => Err(unknown_field(field)),
            }
        }

        /// Each field's Python type, in declaration order.
        fn py_types() -> Vec<String> {
            vec![$(<$ty as PyField>::py_type()),+]
        }

        #[pymethods]
        impl Scenario {
            $(
                #[doc = concat!($($doc, "\n",)+ unit_doc!($unit), " Default: ", stringify!($default), ".")]
                #[getter]
                fn $name(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
                    PyField::to_py(&self.inner.$name, py)
                }
            )+

            #[new]
            #[pyo3(signature = (**fields), text_signature = None)]
            fn new(fields: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
                Self::build(episode::Scenario::default(), fields)
            }

            /// A copy with ``changes`` applied (validated like the constructor).
            #[pyo3(signature = (**changes))]
            fn replace(&self, changes: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
                Self::build(self.inner.clone(), changes)
            }

            /// A scenario from a dict of fields (the inverse of ``to_dict``).
            #[staticmethod]
            fn from_dict(fields: &Bound<'_, PyAny>) -> PyResult<Self> {
                let fields = fields.cast::<PyDict>().map_err(|_| {
                    PyTypeError::new_err(format!(
                        "fields: must be a dict, got {}",
                        convert::type_name(fields)
                    ))
                })?;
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

            /// Every field's name, in declaration order.
            #[staticmethod]
            fn fields() -> Vec<&'static str> {
                FIELDS.to_vec()
            }

            /// Every field's description, in declaration order: a list of dicts
            /// with ``name``, ``type`` (as in the stubs), ``default``, ``unit``,
            /// ``rule`` (the valid values) and ``doc``.
            #[staticmethod]
            fn field_info(py: Python<'_>) -> PyResult<Bound<'_, PyList>> {
                let defaults = episode::Scenario::default();
                let list = PyList::empty(py);
                for (info, ty) in episode::Scenario::FIELDS.iter().zip(py_types()) {
                    let d = PyDict::new(py);
                    d.set_item("name", info.name)?;
                    d.set_item("type", ty)?;
                    d.set_item("default", get_field(py, &defaults, info.name)?)?;
                    d.set_item("unit", info.unit)?;
                    d.set_item("rule", info.check.to_string())?;
                    let doc: Vec<&str> = info.doc.lines().map(str::trim).collect();
                    d.set_item("doc", doc.join(" ").trim().to_string())?;
                    list.append(d)?;
                }
                Ok(list)
            }

            /// The keyword-only signature, with each field's default and type.
            #[classattr]
            fn __signature__(py: Python<'_>) -> PyResult<Py<PyAny>> {
                let inspect = py.import("inspect")?;
                let parameter = inspect.getattr("Parameter")?;
                let keyword_only = parameter.getattr("KEYWORD_ONLY")?;
                let defaults = episode::Scenario::default();
                // The stubs' type expressions, evaluated, so that help() shows
                // `plant: Literal['analytic', 'world'] = 'world'`.
                let names = PyDict::new(py);
                names.set_item("Literal", py.import("typing")?.getattr("Literal")?)?;
                let eval = py.import("builtins")?.getattr("eval")?;
                let mut params = Vec::with_capacity(FIELDS.len());
                for (name, ty) in FIELDS.iter().zip(py_types()) {
                    let kwargs = PyDict::new(py);
                    kwargs.set_item("default", get_field(py, &defaults, name)?)?;
                    kwargs.set_item("annotation", eval.call1((ty, &names))?)?;
                    params.push(parameter.call((*name, &keyword_only), Some(&kwargs))?);
                }
                inspect.getattr("Signature")?.call1((params,))?.into_py_any(py)
            }

            /// The cost model's estimate of this episode's run time, s (an upper
            /// bound of this machine's measured rates; a scenario above an hour
            /// is refused). See docs/scenario.md.
            fn estimated_seconds(&self) -> f64 {
                episode::cost::estimated_seconds(&self.inner)
            }

            /// Every field and its value.
            fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
                let d = PyDict::new(py);
                for &f in FIELDS {
                    d.set_item(f, get_field(py, &self.inner, f)?)?;
                }
                Ok(d)
            }

            fn __setattr__(&self, name: &str, _value: &Bound<'_, PyAny>) -> PyResult<()> {
                Err(immutable(name))
            }

            fn __delattr__(&self, name: &str) -> PyResult<()> {
                Err(immutable(name))
            }

            fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
                let mut parts = Vec::with_capacity(FIELDS.len());
                for &f in FIELDS {
                    parts.push(format!("{f}={}", get_field(py, &self.inner, f)?.bind(py).repr()?));
                }
                Ok(format!("Scenario({})", parts.join(", ")))
            }

            /// Hashes agree with ``==`` (``0.0`` and ``-0.0`` hash alike).
            fn __hash__(&self) -> u64 {
                use std::hash::{Hash, Hasher};
                let mut h = std::collections::hash_map::DefaultHasher::new();
                self.inner.hash(&mut h);
                h.finish()
            }
        }
    };
}

scenario_fields!(py_scenario);

fn immutable(name: &str) -> PyErr {
    let hint = if FIELDS.contains(&name) {
        format!("; use s.replace({name}=...) for a modified copy")
    } else {
        "; s.replace(**changes) gives a modified copy".to_string()
    };
    PyAttributeError::new_err(format!("Scenario is immutable: cannot set '{name}'{hint}"))
}

impl Scenario {
    fn build(base: episode::Scenario, changes: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let mut inner = base;
        if let Some(changes) = changes {
            for (k, v) in changes.iter() {
                let field: String = k.extract().map_err(|_| {
                    PyTypeError::new_err(format!(
                        "Scenario: field names must be str, got {} ({})",
                        convert::type_name(&k),
                        k.repr().map(|r| r.to_string()).unwrap_or_default()
                    ))
                })?;
                set_field(&mut inner, &field, &v)?;
            }
        }
        inner.validate().py()?;
        Ok(Self { inner })
    }
}

/// A recorded episode: row k is control step k at ``time[k] = k·dt``. Arrays
/// (float64 unless said, read-only): ``time`` (s), ``cart_position`` (m),
/// ``cart_velocity`` (m/s), ``angle`` (rad), ``angular_velocity`` (rad/s),
/// ``observed_angle`` (the sensor's φ), ``force`` (N, held over [t_k, t_k + dt)),
/// ``angle_estimate`` and ``force_estimate`` (the filter's φ̂ and f̂; NaN without
/// a filter), and ``debris_contacts`` (int64, cart-debris pairs in contact). The
/// last row is the state the episode ended in; its force and estimates are NaN.
/// ``end_reason`` is one of ``END_REASONS``; ``fallen`` and ``fall_time`` (s,
/// None unless fallen) follow from it. ``scenario`` is the configuration that
/// produced it.
///
/// With ``Scenario(pose_every=n)``, frames for drawing: ``pose_time`` (F,) and
/// ``poses`` (F, B, 5), each body's ``[x, y, angle, half_width, half_height]``
/// (m, m, rad counter-clockwise, m, m; the ground's top is y = 0), bodies in the
/// order of ``body_kinds`` (cart, pole, then debris). Both are None without frames.
///
/// ``to_dict()`` gives every array and scalar; episodes pickle (to ship them
/// between processes) and compare by value.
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

/// The float arrays of an Episode, in the order of its doc and of ``to_dict``.
const ARRAYS: [&str; 9] = [
    "time",
    "cart_position",
    "cart_velocity",
    "angle",
    "angular_velocity",
    "observed_angle",
    "force",
    "angle_estimate",
    "force_estimate",
];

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
            let mut flat = convert::try_with_capacity("poses", 5 * e.poses.len())?;
            flat.extend(
                e.poses
                    .iter()
                    .flat_map(|b| [b.x, b.y, b.angle, b.half_width, b.half_height]),
            );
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
            debris_contacts: {
                let mut c = convert::try_with_capacity("debris_contacts", len)?;
                c.extend(e.debris_contacts.into_iter().map(i64::from));
                convert::read_only(c.into_pyarray(py))?
            },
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

    fn arrays(&self) -> [&Py<PyArray1<f64>>; 9] {
        [
            &self.time,
            &self.cart_position,
            &self.cart_velocity,
            &self.angle,
            &self.angular_velocity,
            &self.observed_angle,
            &self.force,
            &self.angle_estimate,
            &self.force_estimate,
        ]
    }
}

/// A float64 array of `d[key]` with `n` rows (`n = None`: any length), copied
/// and read-only.
fn stored_array(
    py: Python<'_>,
    d: &Bound<'_, PyDict>,
    key: &str,
    n: Option<usize>,
) -> PyResult<Py<PyArray1<f64>>> {
    let v = item(d, key)?;
    let values = convert::vec1(key, &v)?;
    if let Some(n) = n {
        if values.len() != n {
            return Err(PyValueError::new_err(format!(
                "{key}: expected {n} rows like time, got {}",
                values.len()
            )));
        }
    }
    convert::read_only(values.into_pyarray(py))
}

fn item<'py>(d: &Bound<'py, PyDict>, key: &str) -> PyResult<Bound<'py, PyAny>> {
    d.get_item(key)?
        .ok_or_else(|| PyValueError::new_err(format!("state: missing {key:?}")))
}

#[pymethods]
impl Episode {
    fn __len__(&self) -> usize {
        self.len
    }

    /// The distance the cart travelled, m: the sum of |Δp| over the rows (a
    /// path length sampled every dt).
    #[getter]
    fn distance_travelled(&self, py: Python<'_>) -> PyResult<f64> {
        let p = self.cart_position.bind(py).readonly();
        Ok(episode::recorder::path_length(p.as_slice()?))
    }

    /// The largest |ṗ| over the rows, m/s.
    #[getter]
    fn max_speed(&self, py: Python<'_>) -> PyResult<f64> {
        let v = self.cart_velocity.bind(py).readonly();
        Ok(episode::recorder::max_abs(v.as_slice()?))
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let fall = self.fall_time.into_py_any(py)?;
        Ok(format!(
            "Episode(steps={}, end_reason={}, fall_time={})",
            self.len,
            self.end_reason.into_py_any(py)?.bind(py).repr()?,
            fall.bind(py).repr()?
        ))
    }

    /// Every array (numpy, read-only) and scalar of the episode, and its
    /// ``scenario`` (a Scenario): what ``pickle`` ships.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, a) in ARRAYS.iter().zip(self.arrays()) {
            d.set_item(k, a.clone_ref(py))?;
        }
        d.set_item("debris_contacts", self.debris_contacts.clone_ref(py))?;
        d.set_item("end_reason", self.end_reason)?;
        d.set_item("fallen", self.fallen)?;
        d.set_item("fall_time", self.fall_time)?;
        d.set_item("scenario", self.scenario.clone_ref(py))?;
        d.set_item(
            "pose_time",
            self.pose_time.as_ref().map(|a| a.clone_ref(py)),
        )?;
        d.set_item("poses", self.poses.as_ref().map(|a| a.clone_ref(py)))?;
        d.set_item("body_kinds", self.body_kinds.clone())?;
        Ok(d)
    }

    /// An Episode from ``to_dict()``'s output (what unpickling calls). Every
    /// array is checked and copied.
    #[staticmethod]
    fn _from_dict(py: Python<'_>, state: &Bound<'_, PyAny>) -> PyResult<Self> {
        let d = state.cast::<PyDict>().map_err(|_| {
            PyTypeError::new_err(format!(
                "state: must be a dict, got {}",
                convert::type_name(state)
            ))
        })?;
        let time = stored_array(py, d, "time", None)?;
        let n = time.bind(py).len()?;
        let arr = |k: &str| stored_array(py, d, k, Some(n));
        let scenario = item(d, "scenario")?
            .cast::<Scenario>()
            .map_err(|_| PyTypeError::new_err("scenario: must be a Scenario"))?
            .get()
            .clone();
        let end = EndReason::parse_named(
            "end_reason",
            &convert::text("end_reason", &item(d, "end_reason")?)?,
        )
        .py()?;
        let contacts: Vec<i64> = item(d, "debris_contacts")?
            .extract()
            .map_err(|_| PyTypeError::new_err("debris_contacts: must be a sequence of ints"))?;
        if contacts.len() != n {
            return Err(PyValueError::new_err(
                "debris_contacts: expected as many rows as time",
            ));
        }
        let (pose_time, poses, body_kinds) =
            match (item(d, "pose_time")?.is_none(), item(d, "poses")?.is_none()) {
                (true, true) => (None, None, Vec::new()),
                (false, false) => {
                    let pose_time = stored_array(py, d, "pose_time", None)?;
                    let (flat, frames, bodies) = convert::rows2(
                        "poses",
                        &item(d, "poses")?.call_method1("reshape", ((-1, 5),))?,
                    )?;
                    let kinds: Vec<String> = item(d, "body_kinds")?.extract()?;
                    let frames_n = pose_time.bind(py).len()?;
                    if bodies != 5
                        || frames_n == 0
                        || frames % frames_n != 0
                        || frames / frames_n != kinds.len()
                    {
                        return Err(PyValueError::new_err(
                            "poses: expected shape (len(pose_time), len(body_kinds), 5)",
                        ));
                    }
                    let kinds = kinds
                        .iter()
                        .map(|k| {
                            crate::plant::BodyKind::parse_named("body_kinds", k).map(|k| k.name())
                        })
                        .collect::<Result<Vec<_>, Error>>()
                        .py()?;
                    let poses = convert::read_only(flat.into_pyarray(py).reshape([
                        frames_n,
                        kinds.len(),
                        5,
                    ])?)?;
                    (Some(pose_time), Some(poses), kinds)
                }
                _ => {
                    return Err(PyValueError::new_err(
                        "poses: give both pose_time and poses, or neither",
                    ))
                }
            };
        let fallen = end == EndReason::Fallen;
        let fall_time = if fallen {
            time.bind(py).readonly().as_slice()?.last().copied()
        } else {
            None
        };
        Ok(Self {
            time,
            cart_position: arr("cart_position")?,
            cart_velocity: arr("cart_velocity")?,
            angle: arr("angle")?,
            angular_velocity: arr("angular_velocity")?,
            observed_angle: arr("observed_angle")?,
            force: arr("force")?,
            angle_estimate: arr("angle_estimate")?,
            force_estimate: arr("force_estimate")?,
            debris_contacts: convert::read_only(contacts.into_pyarray(py))?,
            fallen,
            fall_time,
            end_reason: end.name(),
            scenario: Py::new(py, scenario)?,
            pose_time,
            poses,
            body_kinds,
            len: n,
        })
    }

    /// Pickles as ``Episode._from_dict(self.to_dict())``.
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, PyDict>,))> {
        let from_dict = slf.get_type().getattr("_from_dict")?;
        Ok((from_dict, (slf.get().to_dict(py)?,)))
    }

    /// Episodes are equal when every array (NaN equal to NaN), scalar and
    /// scenario is.
    fn __eq__(&self, py: Python<'_>, other: &Bound<'_, PyAny>) -> PyResult<bool> {
        let Ok(other) = other.cast::<Episode>() else {
            return Ok(false);
        };
        let other = other.get();
        if self.end_reason != other.end_reason
            || self.len != other.len
            || self.scenario.get().inner != other.scenario.get().inner
            || self.body_kinds != other.body_kinds
        {
            return Ok(false);
        }
        let same = |a: &Py<PyArray1<f64>>, b: &Py<PyArray1<f64>>| -> PyResult<bool> {
            let (a, b) = (a.bind(py).readonly(), b.bind(py).readonly());
            let (a, b) = (a.as_slice()?, b.as_slice()?);
            Ok(a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()))
        };
        for (a, b) in self.arrays().into_iter().zip(other.arrays()) {
            if !same(a, b)? {
                return Ok(false);
            }
        }
        let contacts = |e: &Episode| -> PyResult<Vec<i64>> {
            Ok(e.debris_contacts.bind(py).readonly().as_slice()?.to_vec())
        };
        if contacts(self)? != contacts(other)? {
            return Ok(false);
        }
        match (&self.pose_time, &other.pose_time, &self.poses, &other.poses) {
            (None, None, None, None) => Ok(true),
            (Some(ta), Some(tb), Some(pa), Some(pb)) => {
                // Bit for bit, as the arrays above: a frame recorded at a
                // non-finite end holds NaN, which `==` would call unequal.
                let (pa, pb) = (pa.bind(py).readonly(), pb.bind(py).readonly());
                let (pa, pb) = (pa.as_array(), pb.as_array());
                Ok(same(ta, tb)?
                    && pa.shape() == pb.shape()
                    && pa
                        .iter()
                        .zip(pb.iter())
                        .all(|(x, y)| x.to_bits() == y.to_bits()))
            }
            _ => Ok(false),
        }
    }
}

/// Err(InterruptedError) once ``cancel.is_set()`` is true. An exception
/// raised by ``is_set`` itself reaches the caller as raised; a return that is
/// not a bool is a ``TypeError`` naming ``cancel``.
fn check_cancel(py: Python<'_>, cancel: Option<&Py<PyAny>>) -> PyResult<()> {
    let Some(c) = cancel else { return Ok(()) };
    let set = c.bind(py).call_method0("is_set")?;
    let set = set.cast::<PyBool>().map_err(|_| {
        PyTypeError::new_err(format!(
            "cancel: is_set() must return a bool, got {}",
            convert::type_name(&set)
        ))
    })?;
    if set.is_true() {
        Err(PyInterruptedError::new_err(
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
/// control step with the GIL held. The object is used as given, not reset; if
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
    let s = super::sim::scenario_arg(scenario)?;
    if let Some(c) = controller.filter(|c| !c.is_none()) {
        let e = super::sim::run_with_python_controller(&s.inner, c)?;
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
            return Err(PyTypeError::new_err(format!(
                "progress: must be callable, got {}",
                convert::type_name(p)
            )));
        }
    }
    let cancel = cancel.filter(|c| !c.is_none());
    if let Some(c) = cancel {
        if !c.getattr("is_set").is_ok_and(|m| m.is_callable()) {
            return Err(PyTypeError::new_err(format!(
                "cancel: must have an is_set() method (a threading.Event), got {}",
                convert::type_name(c)
            )));
        }
    }
    let items = scenarios.try_iter().map_err(|_| {
        PyTypeError::new_err(format!(
            "scenarios: must be an iterable of Scenario, got {}",
            convert::type_name(scenarios)
        ))
    })?;
    let mut list = Vec::new();
    for (i, item) in items.enumerate() {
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
    let results = run_batch(
        py,
        &cores,
        threads,
        progress.filter(|p| !p.is_none()),
        cancel,
    )?;
    let mut out = Vec::with_capacity(results.len());
    for (i, (r, s)) in results.into_iter().zip(list).enumerate() {
        let e = r.map_err(|e| PyValueError::new_err(format!("scenarios[{i}]: {e}")))?;
        out.push(Episode::new(py, e, s)?);
    }
    PyList::new(py, out)
}
