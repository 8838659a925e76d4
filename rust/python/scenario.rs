//! Bindings of `crate::episode::scenario`: `Scenario`, and the names of its
//! enumerated fields.
//!
//! A `Scenario` wraps the core's `episode::Scenario`. Its fields come from the
//! core's one declaration (`scenario_fields!`): this file expands it into the
//! constructor's keywords, one getter each, `to_dict`, `field_info` and the
//! signature that `help()` and `inspect.signature` show. The defaults and the
//! validation live in the core alone.

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use pyo3::IntoPyObjectExt;

use super::convert;
use super::error::{self, IntoPy};
use super::field::PyField;
use crate::control::{AngleInput, ForceSign, PositionSignal};
use crate::episode::{self, scenario_fields, ControllerKind, EndReason, EstimatorKind, PlantKind};
use crate::filter::Scheme;
use crate::plant::{CartCcd, DebrisLayout, Integrator, WorldPreset};

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Scenario>()?;
    m.add("PLANTS", PlantKind::NAMES.to_vec())?;
    m.add("DEBRIS_LAYOUTS", DebrisLayout::NAMES.to_vec())?;
    m.add("WORLD_PRESETS", WorldPreset::NAMES.to_vec())?;
    m.add("CART_CCDS", CartCcd::NAMES.to_vec())?;
    m.add("CONTROLLERS", ControllerKind::NAMES.to_vec())?;
    m.add("ESTIMATORS", EstimatorKind::NAMES.to_vec())?;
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
    error::type_error(format!(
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
                    error::type_error(format!(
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
    error::attribute_error(format!("Scenario is immutable: cannot set '{name}'{hint}"))
}

impl Scenario {
    fn build(base: episode::Scenario, changes: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let mut inner = base;
        if let Some(changes) = changes {
            for (k, v) in changes.iter() {
                let field: String = k.extract().map_err(|_| {
                    error::type_error(format!(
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

/// The `scenario` argument: a Scenario, or a TypeError naming it.
pub(super) fn scenario_arg(value: &Bound<'_, PyAny>) -> PyResult<Scenario> {
    Ok(value
        .cast::<Scenario>()
        .map_err(|_| {
            error::type_error(format!(
                "scenario: must be a Scenario, got {}",
                convert::type_name(value)
            ))
        })?
        .get()
        .clone())
}
