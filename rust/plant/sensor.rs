//! The angle sensor: the controllers see φ, optionally with Gaussian noise.
//!
//! The paper read the angle from PhysX, exactly; noise is an extension. The noise
//! comes from a stream of its own, so turning it on changes nothing else in a run.

use rand_distr::{Distribution, StandardNormal};

use crate::check::check_non_negative;
use crate::rng::Rng;
use crate::Result;

/// Reads φ and adds `N(0, noise_std²)`.
#[derive(Debug, Clone)]
pub struct Sensor {
    noise_std: f64,
    rng: Rng,
}

impl Sensor {
    /// A sensor with noise standard deviation `noise_std` (rad, >= 0; 0 reads
    /// the angle exactly and draws nothing) drawing from `rng`.
    pub fn new(noise_std: f64, rng: Rng) -> Result<Self> {
        check_non_negative("sensor_noise", noise_std)?;
        Ok(Self { noise_std, rng })
    }

    /// The noise standard deviation, rad.
    pub fn noise_std(&self) -> f64 {
        self.noise_std
    }

    /// One reading of the true angle `phi` (rad).
    pub fn read(&mut self, phi: f64) -> f64 {
        if self.noise_std == 0.0 {
            return phi;
        }
        let e: f64 = StandardNormal.sample(&mut self.rng);
        phi + self.noise_std * e
    }
}
