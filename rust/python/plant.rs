//! Bindings of `crate::plant`: the analytic cart-pole of eqs (3)-(4).

use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use super::convert;
use super::error::IntoPy;
use crate::plant::{self, analytic, CartPoleParams, Integrator, State};

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<CartPole>()?;
    m.add("INTEGRATORS", Integrator::NAMES.to_vec())?;
    m.add("MAX_DEBRIS", plant::MAX_DEBRIS)?;
    Ok(())
}

/// A state array-like of shape (4,): ``[p, ṗ, φ, φ̇]``.
pub fn state4(argument: &str, value: &Bound<'_, PyAny>) -> PyResult<State> {
    let v = convert::vec1(argument, value)?;
    if let Some((i, x)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "{argument}[{i}]: must be finite, got {x}"
        )));
    }
    <State>::try_from(v.as_slice()).map_err(|_| {
        PyValueError::new_err(format!(
            "{argument}: shape mismatch: expected (4,) = [p, p_dot, phi, phi_dot], got ({},)",
            v.len()
        ))
    })
}

/// The analytic cart-pole of eqs (3)-(4), section V-C.
///
/// ``pole_half_length`` is l, the pivot-to-centre-of-mass distance (m; the rod
/// is 2l long); masses in kg, gravity in m/s²; ``hinge_damping`` (N·m·s/rad) and
/// ``cart_damping`` (N·s/m) are viscous and default to 0, the paper's equations.
/// State order ``[p, ṗ, φ, φ̇]``; φ = 0 is upright, φ > 0 leans toward +x, and a
/// positive force pushes the cart toward +x.
#[pyclass(module = "pfpendulum._core", frozen)]
pub struct CartPole {
    params: CartPoleParams,
}

#[pymethods]
impl CartPole {
    #[new]
    #[pyo3(signature = (pole_half_length = 0.5, pole_mass = 0.3, cart_mass = 3.0, gravity = 9.8, hinge_damping = 0.0, cart_damping = 0.0))]
    fn new(
        pole_half_length: f64,
        pole_mass: f64,
        cart_mass: f64,
        gravity: f64,
        hinge_damping: f64,
        cart_damping: f64,
    ) -> PyResult<Self> {
        let params = CartPoleParams {
            pole_half_length,
            pole_mass,
            cart_mass,
            gravity,
            hinge_damping,
            cart_damping,
        };
        params.validate().py()?;
        Ok(Self { params })
    }

    /// Simulates from ``state0`` (shape (4,)) under ``forces`` (shape (T,), N,
    /// each held for ``dt`` s) with ``integrator`` (one of ``INTEGRATORS``).
    /// Returns the states, shape (T+1, 4), starting with ``state0``.
    #[pyo3(signature = (state0, forces, dt, integrator = "euler"))]
    fn simulate<'py>(
        &self,
        py: Python<'py>,
        state0: &Bound<'py, PyAny>,
        forces: &Bound<'py, PyAny>,
        dt: f64,
        integrator: &str,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let integrator = Integrator::parse_named("integrator", integrator).py()?;
        let state0 = state4("state0", state0)?;
        let forces = convert::vec1("forces", forces)?;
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
        force: f64,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let state = state4("state", state)?;
        crate::error::check_finite("force", force).py()?;
        let d = analytic::derivatives(&self.params, &state, force);
        if d.iter().any(|v| !v.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "state: the derivatives overflow for this state, force and parameters: {d:?}"
            )));
        }
        Ok(d.to_vec().into_pyarray(py))
    }

    /// The total mechanical energy of ``state``, J (conserved without force or damping).
    fn energy(&self, state: &Bound<'_, PyAny>) -> PyResult<f64> {
        let e = self.params.energy(&state4("state", state)?);
        if !e.is_finite() {
            return Err(PyValueError::new_err(format!(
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

    fn __repr__(&self) -> String {
        let p = &self.params;
        format!(
            "CartPole(pole_half_length={:?}, pole_mass={:?}, cart_mass={:?}, gravity={:?}, hinge_damping={:?}, cart_damping={:?})",
            p.pole_half_length, p.pole_mass, p.cart_mass, p.gravity, p.hinge_damping, p.cart_damping
        )
    }
}
