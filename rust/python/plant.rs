//! Bindings of `crate::plant`: the analytic cart-pole of eqs (3)-(4).

use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;

use super::convert;
use super::error::{self, IntoPy};
use super::scenario::Scenario;
use crate::plant::{self, analytic, BodyPose, CartPoleParams, Integrator, State};

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(debris_layout, m)?)?;
    m.add_class::<CartPole>()?;
    m.add("INTEGRATORS", Integrator::NAMES.to_vec())?;
    m.add("MAX_DEBRIS", plant::MAX_DEBRIS)?;
    Ok(())
}

/// A state array-like of shape (4,): ``[p, ṗ, φ, φ̇]``, every entry finite.
pub fn state4(argument: &str, value: &Bound<'_, PyAny>) -> PyResult<State> {
    let v = convert::vec1(argument, value)?;
    let state = <State>::try_from(v.as_slice()).map_err(|_| {
        error::value_error(format!(
            "{argument}: shape mismatch: expected (4,) = [p, p_dot, phi, phi_dot], got ({},)",
            v.len()
        ))
    })?;
    analytic::check_state(argument, &state).py()?;
    Ok(state)
}

/// The six parameters in the constructor's order, for pickling.
type ParamsTuple = (f64, f64, f64, f64, f64, f64);

/// The analytic cart-pole of eqs (3)-(4), section V-C.
///
/// ``pole_half_length`` is l, the pivot-to-centre-of-mass distance (m; the rod
/// is 2l long); masses in kg, gravity in m/s²; ``hinge_damping`` (N·m·s/rad) and
/// ``cart_damping`` (N·s/m) are viscous. An argument left out (or None) takes
/// the core's default: l = 0.5, m = 0.3, m_c = 3.0, g = 9.8, and no damping,
/// the paper's equations. State order ``[p, ṗ, φ, φ̇]``; φ = 0 is upright, φ > 0
/// leans toward +x, and a positive force pushes the cart toward +x.
/// Immutable; pickles and copies.
#[pyclass(module = "pfpendulum._core", frozen)]
pub struct CartPole {
    params: CartPoleParams,
}

#[pymethods]
impl CartPole {
    #[new]
    #[pyo3(signature = (pole_half_length = None, pole_mass = None, cart_mass = None, gravity = None, hinge_damping = None, cart_damping = None))]
    fn new(
        pole_half_length: Option<&Bound<'_, PyAny>>,
        pole_mass: Option<&Bound<'_, PyAny>>,
        cart_mass: Option<&Bound<'_, PyAny>>,
        gravity: Option<&Bound<'_, PyAny>>,
        hinge_damping: Option<&Bound<'_, PyAny>>,
        cart_damping: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let d = CartPoleParams::default();
        let params = CartPoleParams {
            pole_half_length: convert::real_or(
                "pole_half_length",
                pole_half_length,
                d.pole_half_length,
            )?,
            pole_mass: convert::real_or("pole_mass", pole_mass, d.pole_mass)?,
            cart_mass: convert::real_or("cart_mass", cart_mass, d.cart_mass)?,
            gravity: convert::real_or("gravity", gravity, d.gravity)?,
            hinge_damping: convert::real_or("hinge_damping", hinge_damping, d.hinge_damping)?,
            cart_damping: convert::real_or("cart_damping", cart_damping, d.cart_damping)?,
        };
        params.validate().py()?;
        Ok(Self { params })
    }

    /// Simulates from ``state0`` (shape (4,)) under ``forces`` (shape (T,), N,
    /// each held for ``dt`` s) with ``integrator`` (one of ``INTEGRATORS``;
    /// None: "euler"). Returns the states, shape (T+1, 4), starting with ``state0``.
    #[pyo3(signature = (state0, forces, dt, integrator = None))]
    fn simulate<'py>(
        &self,
        py: Python<'py>,
        state0: &Bound<'py, PyAny>,
        forces: &Bound<'py, PyAny>,
        dt: &Bound<'py, PyAny>,
        integrator: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let integrator = match integrator {
            Some(i) => {
                Integrator::parse_named("integrator", &convert::text("integrator", i)?).py()?
            }
            None => Integrator::Euler,
        };
        let state0 = state4("state0", state0)?;
        let forces = convert::vec1("forces", forces)?;
        let dt = convert::real("dt", dt)?;
        let params = self.params;
        let out = py
            .detach(|| analytic::CartPole::simulate(params, integrator, state0, &forces, dt))
            .py()?;
        out.into_pyarray(py).reshape([forces.len() + 1, 4])
    }

    /// The time derivative ``[ṗ, p̈, φ̇, φ̈]`` of ``state`` under ``force`` N: eqs (3)-(4).
    fn derivatives<'py>(
        &self,
        py: Python<'py>,
        state: &Bound<'py, PyAny>,
        force: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let state = state4("state", state)?;
        let force = convert::real("force", force)?;
        crate::check::check_finite("force", force).py()?;
        let d = analytic::derivatives(&self.params, &state, force);
        if d.iter().any(|v| !v.is_finite()) {
            return Err(error::value_error(format!(
                "state: the derivatives overflow for this state, force and parameters: {d:?}"
            )));
        }
        Ok(d.to_vec().into_pyarray(py))
    }

    /// The total mechanical energy of ``state``, J (conserved without force or damping).
    fn energy(&self, state: &Bound<'_, PyAny>) -> PyResult<f64> {
        let e = self.params.energy(&state4("state", state)?);
        if !e.is_finite() {
            return Err(error::value_error(format!(
                "state: the energy overflows for this state and these parameters: {e}"
            )));
        }
        Ok(e)
    }

    /// l, m.
    #[getter]
    fn pole_half_length(&self) -> f64 {
        self.params.pole_half_length
    }
    /// The pole's mass, kg.
    #[getter]
    fn pole_mass(&self) -> f64 {
        self.params.pole_mass
    }
    /// The cart's mass, kg.
    #[getter]
    fn cart_mass(&self) -> f64 {
        self.params.cart_mass
    }
    /// g, m/s².
    #[getter]
    fn gravity(&self) -> f64 {
        self.params.gravity
    }
    /// Hinge damping, N·m·s/rad.
    #[getter]
    fn hinge_damping(&self) -> f64 {
        self.params.hinge_damping
    }
    /// Cart damping, N·s/m.
    #[getter]
    fn cart_damping(&self) -> f64 {
        self.params.cart_damping
    }

    /// The construction, as Python (evaluated, it gives an equal plant).
    fn __repr__(&self) -> String {
        let p = &self.params;
        format!(
            "CartPole(pole_half_length={}, pole_mass={}, cart_mass={}, gravity={}, hinge_damping={}, cart_damping={})",
            convert::py_float(p.pole_half_length),
            convert::py_float(p.pole_mass),
            convert::py_float(p.cart_mass),
            convert::py_float(p.gravity),
            convert::py_float(p.hinge_damping),
            convert::py_float(p.cart_damping)
        )
    }

    /// Pickling: the six parameters.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, ParamsTuple)> {
        let p = slf.get().params;
        Ok((
            slf.get_type().into_any(),
            (
                p.pole_half_length,
                p.pole_mass,
                p.cart_mass,
                p.gravity,
                p.hinge_damping,
                p.cart_damping,
            ),
        ))
    }
}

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
        .map_err(|_| error::type_error("scenario: must be a Scenario"))?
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

/// Poses as a float64 array of shape (B, 5): ``[x, y, angle, half_width,
/// half_height]`` a body.
pub(super) fn poses_array<'py>(
    py: Python<'py>,
    poses: &[BodyPose],
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let flat: Vec<f64> = poses
        .iter()
        .flat_map(|b| [b.x, b.y, b.angle, b.half_width, b.half_height])
        .collect();
    flat.into_pyarray(py).reshape([poses.len(), 5])
}

pub(super) fn kinds(poses: &[BodyPose]) -> Vec<&'static str> {
    poses.iter().map(|b| b.kind.name()).collect()
}
