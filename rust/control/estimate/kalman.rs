//! The Kalman filter on the linearised cart-pole: the estimator of LQG.
//!
//! The model is the one the LQR linearises ([`linearise`]): eqs (3)-(4) with
//! their damping terms about upright at rest, discretised exactly for the
//! zero-order hold of one control period ([`discretise`]), the applied force
//! as input, and the sensors measuring p and φ:
//!
//! ```text
//! x_{k+1} = A_d x_k + B_d u_k + w_k,   w_k ~ N(0, diag(process_std²))
//! y_k     = H x_k + v_k,               v_k ~ N(0, diag(measurement_std²)),  H = [e_p; e_φ]
//! ```
//!
//! It is the time-varying filter (the gain is recomputed at every step from
//! the covariance, not the steady-state gain), started from the scenario's
//! initial state with covariance `diag(initial_std²)`, and the covariance is
//! updated in Joseph form, `P = (I − K H) P (I − K H)ᵀ + K R Kᵀ`, which stays
//! symmetric and positive semi-definite under rounding.

use nalgebra::{Matrix2, Matrix2x4, Matrix4, Vector2, Vector4};

use super::{check_initial, check_update, Estimator};
use crate::check::{check_non_negative, check_positive};
use crate::control::lqr::{discretise, linearise};
use crate::plant::{CartPoleParams, State};
use crate::{Error, Result};

/// The noise model of a [`KalmanEstimator`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KalmanConfig {
    /// Standard deviations of the process noise on `[p, ṗ, φ, φ̇]` over one
    /// control period (m, m/s, rad, rad/s), each >= 0.
    pub process_std: [f64; 4],
    /// Standard deviations of the measurement noise on `[p̃, φ̃]` (m, rad),
    /// each > 0.
    pub measurement_std: [f64; 2],
    /// Standard deviations of the initial estimate's error on `[p, ṗ, φ, φ̇]`,
    /// each >= 0.
    pub initial_std: [f64; 4],
}

impl KalmanConfig {
    /// Checks every standard deviation, naming the scenario field it comes from.
    ///
    /// # Errors
    /// A negative or non-finite value, or a measurement one that is not > 0.
    pub fn validate(&self) -> Result<()> {
        for v in self.process_std {
            check_non_negative("estimator_process_std", v)?;
        }
        check_positive("estimator_position_std", self.measurement_std[0])?;
        check_positive("estimator_angle_std", self.measurement_std[1])?;
        for v in self.initial_std {
            check_non_negative("estimator_initial_std", v)?;
        }
        Ok(())
    }
}

/// The Kalman filter on the linearised plant (module doc).
#[derive(Debug, Clone)]
pub struct KalmanEstimator {
    a: Matrix4<f64>,
    b: Vector4<f64>,
    q: Matrix4<f64>,
    r: Matrix2<f64>,
    h: Matrix2x4<f64>,
    x0: Vector4<f64>,
    p0: Matrix4<f64>,
    x: Vector4<f64>,
    p: Matrix4<f64>,
    first: bool,
}

impl KalmanEstimator {
    /// The filter of the plant `params` at control period `dt`, starting
    /// from `initial` with the noise model `config`.
    ///
    /// # Errors
    /// For a bad `config` (named by its field), an `initial` state that is not
    /// finite, or a `dt` the plant cannot be discretised over (as the LQR's).
    pub fn new(
        params: &CartPoleParams,
        dt: f64,
        initial: State,
        config: &KalmanConfig,
    ) -> Result<Self> {
        config.validate()?;
        check_initial(&initial)?;
        let (a, b) = linearise(params);
        let (a, b) = discretise(&a, &b, dt)?;
        let sq = |v: f64| v * v;
        let q = Matrix4::from_diagonal(&Vector4::from(config.process_std.map(sq)));
        let r = Matrix2::from_diagonal(&Vector2::from(config.measurement_std.map(sq)));
        let p0 = Matrix4::from_diagonal(&Vector4::from(config.initial_std.map(sq)));
        #[rustfmt::skip]
        let h = Matrix2x4::new(
            1.0, 0.0, 0.0, 0.0,
            0.0, 0.0, 1.0, 0.0,
        );
        let x0 = Vector4::from(initial);
        Ok(Self {
            a,
            b,
            q,
            r,
            h,
            x0,
            p0,
            x: x0,
            p: p0,
            first: true,
        })
    }
}

impl Estimator for KalmanEstimator {
    fn update(&mut self, y: [f64; 2], force: Option<f64>) -> Result<State> {
        check_update(self.first, y, force)?;
        let (mut x, mut p) = (self.x, self.p);
        if let Some(u) = force {
            x = self.a * x + self.b * u;
            p = self.a * p * self.a.transpose() + self.q;
        }
        let h = &self.h;
        let s = h * p * h.transpose() + self.r;
        // S = H P Hᵀ + R with R positive definite: invertible unless P overflowed.
        let gain = s
            .try_inverse()
            .map(|s_inv| p * h.transpose() * s_inv)
            .unwrap_or_else(|| nalgebra::Matrix4x2::from_element(f64::NAN));
        x += gain * (Vector2::from(y) - h * x);
        let ikh = Matrix4::identity() - gain * h;
        p = ikh * p * ikh.transpose() + gain * self.r * gain.transpose();
        p = (p + p.transpose()) * 0.5;
        if !(x.iter().chain(p.iter()).all(|v| v.is_finite())) {
            return Err(Error::invalid(
                "y",
                format!(
                    "the Kalman estimate overflowed at this update (measurement {y:?}): the \
                     linear model's growing mode has run beyond a float"
                ),
            ));
        }
        self.x = x;
        self.p = p;
        self.first = false;
        Ok([x[0], x[1], x[2], x[3]])
    }

    fn reset(&mut self) {
        self.x = self.x0;
        self.p = self.p0;
        self.first = true;
    }

    fn covariance(&self) -> [[f64; 4]; 4] {
        let p = &self.p;
        std::array::from_fn(|i| std::array::from_fn(|j| p[(i, j)]))
    }

    fn linear_model(&self) -> Option<([[f64; 4]; 4], [f64; 4])> {
        let a = &self.a;
        Some((
            std::array::from_fn(|i| std::array::from_fn(|j| a[(i, j)])),
            std::array::from_fn(|i| self.b[i]),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config() -> KalmanConfig {
        KalmanConfig {
            process_std: [1e-4, 1e-3, 1e-4, 1e-3],
            measurement_std: [0.001, 0.005],
            initial_std: [0.01; 4],
        }
    }

    fn filter() -> KalmanEstimator {
        KalmanEstimator::new(
            &CartPoleParams::default(),
            0.02,
            [0.0, 0.0, 0.1, 0.0],
            &config(),
        )
        .unwrap()
    }

    /// A scalar check of the first correction: with P0 diagonal, p and φ are
    /// corrected independently by the scalar gains P0 / (P0 + R).
    #[test]
    fn the_first_update_is_the_scalar_correction() {
        let mut k = filter();
        let y = [0.002, 0.09];
        let x = k.update(y, None).unwrap();
        let g = |p0: f64, r: f64| p0 * p0 / (p0 * p0 + r * r);
        assert!((x[0] - g(0.01, 0.001) * 0.002).abs() < 1e-15);
        assert!((x[2] - (0.1 + g(0.01, 0.005) * (0.09 - 0.1))).abs() < 1e-15);
        assert_eq!((x[1], x[3]), (0.0, 0.0));
        let p = k.covariance();
        assert!((p[0][0] - (1.0 - g(0.01, 0.001)) * 1e-4).abs() < 1e-18);
    }

    #[test]
    fn a_reset_starts_again_and_misuse_is_refused_unchanged() {
        let mut k = filter();
        let first = k.update([0.0, 0.1], None).unwrap();
        let e = k.update([0.0, 0.1], None).unwrap_err();
        assert!(e.to_string().starts_with("force:"), "{e}");
        k.update([0.001, 0.1], Some(1.0)).unwrap();
        let before = k.covariance();
        for (y, f) in [
            ([f64::NAN, 0.0], Some(0.0)),
            ([0.0, 0.0], Some(f64::INFINITY)),
        ] {
            assert!(k.update(y, f).is_err());
            assert_eq!(k.covariance(), before);
        }
        k.reset();
        assert!(k.update([0.0, 0.0], Some(0.0)).is_err());
        assert_eq!(k.update([0.0, 0.1], None).unwrap(), first);
    }

    #[test]
    fn bad_noise_settings_are_refused_by_field() {
        let p = CartPoleParams::default();
        let s = [0.0, 0.0, 0.1, 0.0];
        for (c, name) in [
            (
                KalmanConfig {
                    measurement_std: [0.0, 0.01],
                    ..config()
                },
                "estimator_position_std",
            ),
            (
                KalmanConfig {
                    measurement_std: [0.01, f64::NAN],
                    ..config()
                },
                "estimator_angle_std",
            ),
            (
                KalmanConfig {
                    process_std: [0.0, -1.0, 0.0, 0.0],
                    ..config()
                },
                "estimator_process_std",
            ),
            (
                KalmanConfig {
                    initial_std: [f64::INFINITY; 4],
                    ..config()
                },
                "estimator_initial_std",
            ),
        ] {
            let e = KalmanEstimator::new(&p, 0.02, s, &c).unwrap_err();
            assert!(e.to_string().starts_with(name), "{e}");
        }
    }
}
