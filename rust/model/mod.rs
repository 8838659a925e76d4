//! State-space models (section III, eqs 1-2).
//!
//! A model in the sense of the bootstrap filter: an initial law, a transition
//! that can be sampled, and an observation density that can be evaluated.
//! [`LinearGaussianModel`] is the paper's eqs (1)-(2) with Gaussian noise, and
//! [`kalman_filter`] is its exact filter, the reference every particle filter
//! here is tested against. [`BatchedModel`] is the fallible, whole-array view
//! of a model that the bootstrap filter runs on, so that a model written in
//! Python shares the filter's code with the Rust ones.

mod batched;
pub mod compiled;
mod kalman;
mod linear_gaussian;

pub use batched::{bad_log_likelihood, impossible_observation, non_finite_state, BatchedModel};
pub use kalman::{kalman_filter, FilterOutput};
pub use linear_gaussian::LinearGaussianModel;

use rand::Rng;

/// A state-space model `x_0 ~ p(x_0)`, `x_t ~ p(x_t | x_{t-1})`, `y_t ~ p(y_t | x_t)`.
///
/// Particles are stored row-major: a slice of `K * state_dim` values, one row a
/// particle. Methods act on all particles at once so that a model can keep its
/// inner loops tight. Observations `y_t` come in slices of `observation_dim`.
pub trait StateSpaceModel {
    /// The dimension n of the state.
    fn state_dim(&self) -> usize;
    /// The dimension of an observation.
    fn observation_dim(&self) -> usize;
    /// Draws `x_0` for every particle into `particles` (`K * state_dim` values).
    fn sample_initial<R: Rng + ?Sized>(&self, rng: &mut R, particles: &mut [f64]);
    /// Draws `x_t ~ p(. | x_{t-1})` for every row of `previous` into `next`.
    fn predict<R: Rng + ?Sized>(&self, t: usize, previous: &[f64], rng: &mut R, next: &mut [f64]);
    /// Writes `log p(y | x)` for every row `x` of `particles` into `out` (length K).
    fn log_likelihood(&self, t: usize, y: &[f64], particles: &[f64], out: &mut [f64]);
}

/// Checks a `(T, d)` row-major observation array: every value finite or NaN,
/// where NaN marks a missing observation. Returns T.
pub(crate) fn check_observations(argument: &str, ys: &[f64], dim: usize) -> crate::Result<usize> {
    if dim == 0 || ys.len() % dim != 0 {
        return Err(crate::Error::shape(
            argument,
            format!("expected rows of {dim} values, got {} values", ys.len()),
        ));
    }
    if let Some(i) = ys.iter().position(|v| v.is_infinite()) {
        return Err(crate::Error::invalid(
            argument,
            format!(
                "infinite value {} at row {}, column {}; NaN marks a missing observation",
                ys[i],
                i / dim,
                i % dim
            ),
        ));
    }
    Ok(ys.len() / dim)
}
