//! A state-space model seen a whole particle array at a time, whose calls may
//! fail: what the bootstrap filter's loop runs on.
//!
//! [`StateSpaceModel`](super::StateSpaceModel) is the Rust side's model: it knows
//! its dimensions in advance and cannot fail. A model written elsewhere (a
//! Python object, through `rust/python/`) learns its state dimension from its
//! first draw, and any of its calls may fail (an exception, a wrong shape). The
//! filter's weights, ESS, resampling, moments and log-likelihood are one piece
//! of code for both: `filter::bootstrap::run_batched` over a [`BatchedModel`],
//! with every `&M` for `M: StateSpaceModel` a `BatchedModel` that never fails.

use rand::Rng;

use super::StateSpaceModel;
use crate::{error, Error, Result};

/// A model of `x_0 ~ p(x_0)`, `x_t ~ p(x_t | x_{t-1})`, `y_t ~ p(y_t | x_t)` that
/// draws and weighs all K particles in one call each, and may fail.
///
/// Particles are row-major, one row of `n` values a particle. Each method is
/// called once a step at most, never once a particle. An error stops the
/// filter, which returns it as it is.
pub trait BatchedModel {
    /// The dimension of an observation `y_t`.
    fn observation_dim(&self) -> usize;
    /// Draws `x_0` for `k` particles: returns the `k * n` values and the state
    /// dimension n (at least 1).
    fn initial<R: Rng + ?Sized>(&mut self, k: usize, rng: &mut R) -> Result<(Vec<f64>, usize)>;
    /// Draws `x_t ~ p(. | x_{t-1})` for every row of `previous` into `next`
    /// (same length).
    fn transition<R: Rng + ?Sized>(
        &mut self,
        t: usize,
        previous: &[f64],
        rng: &mut R,
        next: &mut [f64],
    ) -> Result<()>;
    /// Writes `log p(y | x)` for every row `x` of `particles` into `out`
    /// (length K). Values are finite or -inf (an impossible particle).
    fn log_likelihood(
        &mut self,
        t: usize,
        y: &[f64],
        particles: &[f64],
        out: &mut [f64],
    ) -> Result<()>;
}

impl<M: StateSpaceModel + ?Sized> BatchedModel for &M {
    fn observation_dim(&self) -> usize {
        StateSpaceModel::observation_dim(*self)
    }

    fn initial<R: Rng + ?Sized>(&mut self, k: usize, rng: &mut R) -> Result<(Vec<f64>, usize)> {
        let n = self.state_dim();
        let mut x = error::try_vec(
            "n_particles",
            error::checked_size("n_particles", k, n)?,
            0.0,
        )?;
        self.sample_initial(rng, &mut x);
        Ok((x, n))
    }

    fn transition<R: Rng + ?Sized>(
        &mut self,
        t: usize,
        previous: &[f64],
        rng: &mut R,
        next: &mut [f64],
    ) -> Result<()> {
        self.predict(t, previous, rng, next);
        Ok(())
    }

    fn log_likelihood(
        &mut self,
        t: usize,
        y: &[f64],
        particles: &[f64],
        out: &mut [f64],
    ) -> Result<()> {
        StateSpaceModel::log_likelihood(*self, t, y, particles, out);
        Ok(())
    }
}

/// The error of a model whose `method` gave a state value that is not
/// finite (`value`, at `particle`'s `component`, step `step`), for every
/// model written outside Rust: one message, whichever path checked it.
/// `hint` is appended (empty for none).
pub fn non_finite_state(
    method: &str,
    value: f64,
    particle: usize,
    component: usize,
    step: usize,
    hint: &str,
) -> Error {
    Error::invalid(
        format!("model.{method}"),
        format!(
            "returned {value} for particle {particle}, component {component} at step {step}; \
             states must be finite{hint}"
        ),
    )
}

/// The error of a log-likelihood that is NaN or +inf (`value`, at
/// `particle`, step `step`).
pub fn bad_log_likelihood(value: f64, particle: usize, step: usize) -> Error {
    Error::invalid(
        "model.log_likelihood",
        format!(
            "returned {value} for particle {particle} at step {step}; values must be finite, \
             or -inf for an impossible particle"
        ),
    )
}

/// The error of a log-likelihood that is -inf for every particle at step
/// `step`, whose observation is `y`.
pub fn impossible_observation(y: &[f64], step: usize) -> Error {
    Error::invalid(
        "model.log_likelihood",
        format!(
            "returned -inf for every particle at step {step}: observation {y:?} is impossible \
             under all of them"
        ),
    )
}
