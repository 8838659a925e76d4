//! The analytic cart-pole, eqs (3)-(4) of section V-C.
//!
//! ```text
//! φ̈ = [g sin φ + cos φ (−f − m l φ̇² sin φ)/(m_c + m) − b_h φ̇/(m l)]
//!     / [l (4/3 − m cos² φ/(m_c + m))]                                   (3)
//! p̈ = [f + m l (φ̇² sin φ − φ̈ cos φ)]/(m_c + m)                            (4)
//! ```
//!
//! with `f` the applied force less the cart's viscous damping `b_c ṗ`. The paper
//! prints `φ²` where the standard cart-pole equations (Barto, Sutton & Anderson
//! 1983; gymnasium's CartPole), which the paper's reference \[3\] (Stahl et al.)
//! uses, have the centripetal `φ̇²`; we use `φ̇²`. The hinge term
//! is Florian's ("Correct equations for the dynamics of the cart-pole system",
//! 2007) with viscous instead of Coulomb friction; both damping terms default to 0,
//! which gives the paper's equations exactly.

use super::{CartPoleParams, Plant, State, PHI, PHI_DOT, P_DOT};
use crate::check;
use crate::named::named_enum;
use crate::{Error, Result};

named_enum! {
    /// How [`CartPole`] advances one (sub)step of length h.
    pub enum Integrator ("integrator") {
        /// Explicit Euler in gymnasium's order: positions from the old
        /// velocities, then velocities from the old accelerations. First order;
        /// it gains energy on the free pendulum.
        Euler = "euler",
        /// Semi-implicit (symplectic) Euler: velocities first, then positions from
        /// the new velocities. First order, bounded energy error.
        SemiImplicit = "semi-implicit",
        /// Classical fourth-order Runge-Kutta.
        Rk4 = "rk4",
    }
}

/// The time derivative `[ṗ, p̈, φ̇, φ̈]` of `state` under force `force` (N):
/// eqs (3)-(4) plus the optional damping terms.
pub fn derivatives(params: &CartPoleParams, state: &State, force: f64) -> State {
    let (m, l, g) = (params.pole_mass, params.pole_half_length, params.gravity);
    let total = params.total_mass();
    let [_, p_dot, phi, phi_dot] = *state;
    let (s, c) = phi.sin_cos();
    let f = force - params.cart_damping * p_dot;
    let temp = (f + m * l * phi_dot * phi_dot * s) / total;
    let phi_acc = (g * s - c * temp - params.hinge_damping * phi_dot / (m * l))
        / (l * (4.0 / 3.0 - m * c * c / total));
    let p_acc = temp - m * l * phi_acc * c / total;
    [p_dot, p_acc, phi_dot, phi_acc]
}

/// Advances `state` by `h` seconds with constant `force` using `integrator`.
pub fn advance(
    params: &CartPoleParams,
    integrator: Integrator,
    state: &State,
    force: f64,
    h: f64,
) -> State {
    match integrator {
        Integrator::Euler => {
            let d = derivatives(params, state, force);
            std::array::from_fn(|i| state[i] + h * d[i])
        }
        Integrator::SemiImplicit => {
            let d = derivatives(params, state, force);
            let p_dot = state[P_DOT] + h * d[1];
            let phi_dot = state[PHI_DOT] + h * d[3];
            [
                state[0] + h * p_dot,
                p_dot,
                state[PHI] + h * phi_dot,
                phi_dot,
            ]
        }
        Integrator::Rk4 => {
            let k1 = derivatives(params, state, force);
            let at = |k: &State, a: f64| -> State { std::array::from_fn(|i| state[i] + a * k[i]) };
            let k2 = derivatives(params, &at(&k1, 0.5 * h), force);
            let k3 = derivatives(params, &at(&k2, 0.5 * h), force);
            let k4 = derivatives(params, &at(&k3, h), force);
            std::array::from_fn(|i| {
                state[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            })
        }
    }
}

/// The analytic plant: eqs (3)-(4) and an integrator.
#[derive(Debug, Clone)]
pub struct CartPole {
    params: CartPoleParams,
    integrator: Integrator,
    substeps: usize,
    state: State,
}

impl CartPole {
    /// The integrator steps a control step takes when a scenario leaves
    /// `substeps` unset: 4 RK4 steps of 5 ms at dt = 20 ms.
    pub const DEFAULT_SUBSTEPS: usize = 4;

    /// A cart-pole at `state0` (every entry finite) that takes `substeps` (>= 1)
    /// integrator steps of `dt / substeps` per [`Plant::step`].
    pub fn new(
        params: CartPoleParams,
        integrator: Integrator,
        substeps: usize,
        state0: State,
    ) -> Result<Self> {
        params.validate()?;
        if substeps == 0 {
            return Err(Error::invalid("substeps", "must be at least 1, got 0"));
        }
        check_state("state0", &state0)?;
        Ok(Self {
            params,
            integrator,
            substeps,
            state: state0,
        })
    }

    /// The integrator.
    pub fn integrator(&self) -> Integrator {
        self.integrator
    }

    /// Integrator steps per [`Plant::step`].
    pub fn substeps(&self) -> usize {
        self.substeps
    }

    /// Simulates from `state0` under the piecewise-constant `forces` (N, one per
    /// step of `dt` seconds) and returns the `T + 1` states, row-major `(T+1, 4)`,
    /// starting with `state0`.
    ///
    /// # Errors
    /// If `dt` is not positive and finite, a force is not finite, `params` or
    /// `state0` is invalid, or the state turns non-finite (a blow-up: dt, the
    /// forces or the parameters too large for the integrator), reported
    /// against `dt` with the step and the state; no row is ever non-finite.
    pub fn simulate(
        params: CartPoleParams,
        integrator: Integrator,
        state0: State,
        forces: &[f64],
        dt: f64,
    ) -> Result<Vec<f64>> {
        check::check_positive("dt", dt)?;
        if let Some(i) = forces.iter().position(|f| !f.is_finite()) {
            return Err(Error::invalid(
                "forces",
                format!("must be finite, got {} at index {i}", forces[i]),
            ));
        }
        let mut plant = CartPole::new(params, integrator, 1, state0)?;
        let mut out = Vec::with_capacity(4 * (forces.len() + 1));
        out.extend_from_slice(&state0);
        for (t, &f) in forces.iter().enumerate() {
            plant.step(f, dt);
            if plant.state.iter().any(|v| !v.is_finite()) {
                // Too large a dt or force for the integrator, or extreme
                // parameters: say so instead of returning NaN rows.
                return Err(Error::invalid(
                    "dt",
                    format!(
                        "the state became non-finite at step {}: {:?} (dt, forces or the parameters are too large for the integrator)",
                        t + 1,
                        plant.state
                    ),
                ));
            }
            out.extend_from_slice(&plant.state);
        }
        Ok(out)
    }
}

impl Plant for CartPole {
    fn state(&self) -> State {
        self.state
    }

    fn step(&mut self, force: f64, dt: f64) {
        let h = dt / self.substeps as f64;
        for _ in 0..self.substeps {
            self.state = advance(&self.params, self.integrator, &self.state, force, h);
        }
    }

    fn params(&self) -> &CartPoleParams {
        &self.params
    }
}

/// Checks that every entry of a state is finite, naming `argument[i]`.
pub fn check_state(argument: &str, state: &State) -> Result<()> {
    for (i, &v) in state.iter().enumerate() {
        check::check_finite(&format!("{argument}[{i}]"), v)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integrator_names_round_trip() {
        for &n in Integrator::NAMES {
            assert_eq!(n.parse::<Integrator>().unwrap().name(), n);
        }
        let e = Integrator::parse_named("integrator", "leapfrog").unwrap_err();
        assert!(
            e.to_string().starts_with("integrator: unknown integrator"),
            "{e}"
        );
    }
}
