//! The sensors: the pole angle φ, and the cart position p, each optionally
//! with Gaussian noise.
//!
//! The paper read the angle from PhysX, exactly; noise is an extension, and
//! so is the position sensor (an estimator in the loop measures
//! `y = [p̃, φ̃]`). Each noise comes from a stream of its own, so turning one
//! on changes nothing else in a run, and a noise of 0 draws nothing.

use rand_distr::{Distribution, StandardNormal};

use crate::check::check_non_negative;
use crate::rng::Rng;
use crate::Result;

/// One reading channel: the true value plus `N(0, noise_std²)`.
#[derive(Debug, Clone)]
struct Channel {
    noise_std: f64,
    rng: Rng,
}

impl Channel {
    fn new(argument: &str, noise_std: f64, rng: Rng) -> Result<Self> {
        check_non_negative(argument, noise_std)?;
        Ok(Self { noise_std, rng })
    }

    fn read(&mut self, value: f64) -> f64 {
        if self.noise_std == 0.0 {
            return value;
        }
        let e: f64 = StandardNormal.sample(&mut self.rng);
        value + self.noise_std * e
    }
}

/// Reads φ and p, each adding its own Gaussian noise.
#[derive(Debug, Clone)]
pub struct Sensor {
    angle: Channel,
    position: Channel,
}

impl Sensor {
    /// A sensor of φ (noise `angle_noise`, rad, from `angle_rng`) and of p
    /// (noise `position_noise`, m, from `position_rng`); each >= 0, and 0
    /// reads exactly and draws nothing.
    pub fn new(
        angle_noise: f64,
        angle_rng: Rng,
        position_noise: f64,
        position_rng: Rng,
    ) -> Result<Self> {
        Ok(Self {
            angle: Channel::new("sensor_noise", angle_noise, angle_rng)?,
            position: Channel::new("position_noise", position_noise, position_rng)?,
        })
    }

    /// The angle's noise standard deviation, rad.
    pub fn noise_std(&self) -> f64 {
        self.angle.noise_std
    }

    /// The position's noise standard deviation, m.
    pub fn position_noise_std(&self) -> f64 {
        self.position.noise_std
    }

    /// One reading of the true angle `phi` (rad).
    pub fn read(&mut self, phi: f64) -> f64 {
        self.angle.read(phi)
    }

    /// One reading of the true cart position `p` (m).
    pub fn read_position(&mut self, p: f64) -> f64 {
        self.position.read(p)
    }
}
