//! The exact Kalman filter for [`LinearGaussianModel`]: the reference that the
//! particle filters are tested against.
//!
//! With `y_0` observing `x_0`, the filter starts from the prediction
//! `(m0, P0)`. A row of `ys` containing a NaN is a missing observation: the
//! update is skipped and the log-likelihood gets no term for it. Covariance
//! updates use the Joseph form, which stays symmetric positive semidefinite.

use nalgebra::{DMatrix, DVector};

use super::{check_observations, LinearGaussianModel, StateSpaceModel};
use crate::Result;

/// Filtered moments at each step, plus the log-likelihood of all observations.
/// Produced by [`kalman_filter`] and by the bootstrap filter alike.
#[derive(Debug, Clone, PartialEq)]
pub struct FilterOutput {
    /// Number of time steps T.
    pub steps: usize,
    /// State dimension n.
    pub state_dim: usize,
    /// Filtered means `E[x_t | y_0..y_t]`, row-major `(T, n)`.
    pub mean: Vec<f64>,
    /// Filtered covariances, row-major `(T, n, n)`.
    pub cov: Vec<f64>,
    /// `log p(y_0, ..., y_t)` summed over all steps (an estimate for particle filters).
    pub loglik: f64,
}

/// Runs the Kalman filter of `model` over `ys`, row-major `(T, d)`.
///
/// # Errors
/// If `ys` does not have rows of length d, or holds an infinite value; if a
/// prediction overflows f64 (an explosive `F`: named `model`); if an update or
/// the log-likelihood does (an observation too far from its prediction, such
/// as ±1.8e308: named `ys`). No output is ever NaN or infinite.
pub fn kalman_filter(model: &LinearGaussianModel, ys: &[f64]) -> Result<FilterOutput> {
    let n = model.state_dim();
    let d = model.observation_dim();
    let steps = check_observations("ys", ys, d)?;
    let gqg = &model.g * &model.q * model.g.transpose();
    let eye = DMatrix::<f64>::identity(n, n);
    let log_2pi = (2.0 * std::f64::consts::PI).ln();
    let mut m_pred = model.m0.clone();
    let mut p_pred = model.p0.clone();
    let mut out = FilterOutput {
        steps,
        state_dim: n,
        mean: Vec::with_capacity(steps * n),
        cov: Vec::with_capacity(steps * n * n),
        loglik: 0.0,
    };
    for t in 0..steps {
        if !all_finite(&m_pred, &p_pred) {
            return Err(crate::Error::invalid(
                "model",
                format!(
                    "the prediction of step {t} overflowed: the model's states (F, G Q Gᵀ) \
                     grow beyond the largest float"
                ),
            ));
        }
        let y = &ys[t * d..(t + 1) * d];
        let (m, p) = if y.iter().any(|v| v.is_nan()) {
            (m_pred.clone(), p_pred.clone())
        } else {
            let y = DVector::from_column_slice(y);
            let s = &model.h * &p_pred * model.h.transpose() + &model.r;
            // S = H P H^T + R is positive definite because R is.
            let chol = match s.clone().cholesky() {
                Some(c) => c,
                None => {
                    return Err(crate::Error::invalid(
                        "model",
                        format!("innovation covariance is not positive definite at step {t}"),
                    ))
                }
            };
            let innovation = y - &model.h * &m_pred;
            let gain = &p_pred * model.h.transpose() * chol.inverse();
            let z = chol
                .l()
                .solve_lower_triangular(&innovation)
                .unwrap_or(innovation.clone());
            let log_det: f64 = 2.0 * chol.l().diagonal().iter().map(|v| v.ln()).sum::<f64>();
            out.loglik += -0.5 * (d as f64 * log_2pi + log_det + z.norm_squared());
            let m = &m_pred + &gain * innovation;
            let a = &eye - &gain * &model.h;
            let p = &a * &p_pred * a.transpose() + &gain * &model.r * gain.transpose();
            (m, p)
        };
        // Overflow inside the update (an innovation of ±1e308, a gain times a
        // huge innovation) shows as inf or NaN here: say so instead.
        if !(all_finite(&m, &p) && out.loglik.is_finite()) {
            return Err(crate::Error::invalid(
                "ys",
                format!(
                    "the update of step {t} overflowed: observation {y:?} is too far from its \
                     prediction for the filter's mean, covariance or log-likelihood to be a float"
                ),
            ));
        }
        out.mean.extend(m.iter());
        out.cov.extend(p.transpose().iter());
        m_pred = &model.f * &m;
        p_pred = &model.f * &p * model.f.transpose() + &gqg;
    }
    Ok(out)
}

fn all_finite(m: &DVector<f64>, p: &DMatrix<f64>) -> bool {
    m.iter().chain(p.iter()).all(|v| v.is_finite())
}
