//! Control with the equation of motion, section V-C.
//!
//! ```text
//! f1(φ) = −0.806314 φ² + 5.06622 φ                                      (5)
//!
//!         ⎧ −f1(φ)    if p > 0, φ̇ > 0
//! f(φ) =  ⎨  f1(−φ)   if p > 0, φ̇ < 0                                    (6)
//!         ⎪  f1(φ)    if p ≤ 0, φ̇ > 0
//!         ⎩ −f1(−φ)   if p ≤ 0, φ̇ < 0
//! ```
//!
//! φ is the sensed angle after [`LawOptions::angle_input`]; p is
//! [`LawOptions::position`] of the true state; φ̇ is the plant's true rate (the
//! paper's PhysX scene reports it). Eq (6) has no case for φ̇ = 0 exactly (at
//! rest); the law then gives 0 N. The paper's f becomes our force through
//! [`LawOptions::applied`], after the factor [`LawOptions::force_scale`].
//!
//! Linear analysis: near upright `f1(φ) ≈ 5.07 φ`, so every case of eq (6) is a
//! proportional law of gain 5.07 N/rad (times `force_scale`). Eq (3) linearised
//! is `l (4/3 − m/(m+m_c)) φ̈ = g φ − f/(m+m_c)`: an angle-only law `f = K φ`
//! balances gravity only when `K > (m + m_c) g ≈ 32.3 N/rad`.

use super::{Controller, LawOptions, Observation};
use crate::plant::{CartPoleParams, PHI_DOT};
use crate::Result;

/// Eq (5): f1(φ) = −0.806314 φ² + 5.06622 φ = 0.806314 φ (2π − φ) to 6 digits.
pub fn f1(phi: f64) -> f64 {
    -0.806314 * phi * phi + 5.06622 * phi
}

/// Eq (6) for angle `phi`, switch position `p` and rate `phi_dot`: the paper's f.
pub fn eq6(phi: f64, p: f64, phi_dot: f64) -> f64 {
    if phi_dot > 0.0 {
        if p > 0.0 {
            -f1(phi)
        } else {
            f1(phi)
        }
    } else if phi_dot < 0.0 {
        if p > 0.0 {
            f1(-phi)
        } else {
            -f1(-phi)
        }
    } else {
        0.0
    }
}

/// The controller of eqs (5)-(6).
#[derive(Debug, Clone)]
pub struct EomController {
    params: CartPoleParams,
    options: LawOptions,
}

impl EomController {
    /// The law for a plant with `params`, read according to `options`.
    pub fn new(params: CartPoleParams, options: LawOptions) -> Result<Self> {
        params.validate()?;
        options.validate()?;
        Ok(Self { params, options })
    }
}

impl Controller for EomController {
    fn force(&mut self, obs: &Observation) -> f64 {
        let o = &self.options;
        let phi = o.angle_of(obs.angle);
        let p = o.position_of(&self.params, &obs.state);
        o.applied(o.force_scale * eq6(phi, p, obs.state[PHI_DOT]))
    }
}
