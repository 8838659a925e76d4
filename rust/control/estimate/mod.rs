//! State estimators: what an output-feedback controller reads instead of the
//! true state.
//!
//! The sensors measure `y_k = [p̃_k, φ̃_k]` at each control step k
//! (`Simulator::measure`). An [`Estimator`] turns the measurements, and the
//! forces the controller applied, into an estimate `x̂_k` of the state
//! `[p, ṗ, φ, φ̇]`:
//!
//! * at the first step after a reset it corrects its prior at t = 0 (the
//!   scenario's initial state) with `y_0`;
//! * at every later step it first predicts through the force held over the
//!   last control period, then corrects with `y_k`.
//!
//! [`KalmanEstimator`] is the Kalman filter on the linearised plant,
//! [`ParticleEstimator`] the bootstrap particle filter on the nonlinear one.

mod kalman;
mod particle;
pub mod trig;

pub use kalman::{KalmanConfig, KalmanEstimator};
pub use particle::{CartPoleModel, ParticleConfig, ParticleEstimator};

use crate::plant::State;
use crate::{Error, Result};

/// An estimator of the cart-pole's state from its measurements.
pub trait Estimator {
    /// The estimate `x̂_k` from the measurement `y = [p̃, φ̃]` of step k, after
    /// `force` (N) was held over the last control period: None at the first
    /// step after a reset (nothing was applied yet), a force at every later one.
    ///
    /// # Errors
    /// For a non-finite measurement or force, or a force at the first step
    /// (or none at a later one), each naming the argument; the estimator is
    /// then unchanged. An estimate that overflows is an error too (the
    /// particle filter then refuses updates until [`Self::reset`]).
    fn update(&mut self, y: [f64; 2], force: Option<f64>) -> Result<State>;

    /// Back to the prior at t = 0, as built.
    fn reset(&mut self);

    /// The effective sample size after the last update (NaN for an
    /// estimator without particles).
    fn ess(&self) -> f64 {
        f64::NAN
    }

    /// The covariance of the last estimate, row-major: the Kalman filter's
    /// error covariance, or the particles' weighted covariance.
    fn covariance(&self) -> [[f64; 4]; 4];

    /// The discrete linear model `(A_d, B_d)` it predicts with, row-major
    /// (None for a nonlinear model).
    fn linear_model(&self) -> Option<([[f64; 4]; 4], [f64; 4])> {
        None
    }
}

/// Checks that an estimator's initial state is finite.
pub(crate) fn check_initial(initial: &State) -> Result<()> {
    if initial.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(Error::invalid(
            "initial",
            format!("the initial state must be finite, got {initial:?}"),
        ))
    }
}

/// Checks an update's arguments against whether it is the first.
pub(crate) fn check_update(first: bool, y: [f64; 2], force: Option<f64>) -> Result<()> {
    if let Some(i) = y.iter().position(|v| !v.is_finite()) {
        return Err(Error::invalid(
            "y",
            format!("must be finite, got {} at index {i}", y[i]),
        ));
    }
    match (first, force) {
        (true, Some(f)) => Err(Error::invalid(
            "force",
            format!(
                "the first update after a reset corrects the prior at t = 0, before any force \
                 was applied: pass None, got {f}"
            ),
        )),
        (false, None) => Err(Error::invalid(
            "force",
            "every update after the first needs the force held over the last control period, got None",
        )),
        (_, Some(f)) if !f.is_finite() => Err(Error::invalid(
            "force",
            format!("must be finite, got {f}"),
        )),
        _ => Ok(()),
    }
}
