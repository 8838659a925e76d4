//! Control by the likelihood-sharing filter, section V-D.
//!
//! Two particle sets, `X_t = {φ̂_t^(k), f̂_t^(k), π_t^(k)}`, k = 1..K (K = 500),
//! are run by [`SharedLikelihoodFilter`] (section IV): φ̂ observes the angle, f̂
//! is hidden and receives φ̂'s weights by rank. Their initial ranges are
//!
//! ```text
//! 0.0 ≤ φ̂_0 ≤ 0.5                                                        (7)
//! 0.0 ≤ f̂_0 ≤ 10.0                                                       (8)
//! f = r f̂ if p < 0,  f = −r f̂ if p ≥ 0,   r = 5.0                        (9)
//! ```
//!
//! with f̂ the filter's estimate (its weighted mean before resampling). The
//! filter observes the sensed angle after [`LawOptions::angle_input`]; p is
//! [`LawOptions::position`] of the true state; the paper's f becomes our force
//! through [`LawOptions::applied`]. `force_scale` does not apply here: r is
//! eq (9)'s own gain.
//!
//! Because the sets are rank-aligned, f̂ is the f̂-quantile at the rank where
//! φ̂ meets the observation. At the start both sets are uniform, so
//! `f̂ ≈ 20 φ̂` and eq (9) is a proportional law of gain `r · 20 = 100 N/rad`,
//! above the 32.3 N/rad that gravity needs; as the sets resample, the map
//! drifts, which docs/interpretation.md measures.

use super::{check_gain, Controller, LawOptions, Observation};
use crate::filter::{SharedConfig, SharedLikelihoodFilter};
use crate::plant::CartPoleParams;
use crate::Result;

/// The settings of the "pf" law beyond [`LawOptions`]. [`Default`] is section V-D.
#[derive(Debug, Clone, PartialEq)]
pub struct PfConfig {
    /// The filter: K, the ranges of eqs (7)-(8), its noise levels and resampling.
    /// Default [`SharedConfig::default`] (K = 500, ranges (7)-(8)).
    pub filter: SharedConfig,
    /// r of eq (9), N per unit of f̂. Default 5.0.
    pub gain: f64,
}

impl Default for PfConfig {
    fn default() -> Self {
        Self {
            filter: SharedConfig::default(),
            gain: 5.0,
        }
    }
}

/// The controller of eqs (7)-(9).
#[derive(Debug, Clone)]
pub struct PfController {
    params: CartPoleParams,
    options: LawOptions,
    gain: f64,
    filter: SharedLikelihoodFilter,
    estimate: [f64; 2],
}

impl PfController {
    /// The law for a plant with `params`, its filter seeded by `seed`.
    pub fn new(
        params: CartPoleParams,
        options: LawOptions,
        config: PfConfig,
        seed: u64,
    ) -> Result<Self> {
        params.validate()?;
        options.validate()?;
        check_gain("pf_gain", config.gain)?;
        if config.filter.ranges.len() != 2 {
            return Err(crate::Error::shape(
                "pf_ranges",
                format!(
                    "the pf law has two sets (φ̂, f̂), got {}",
                    config.filter.ranges.len()
                ),
            ));
        }
        let filter = SharedLikelihoodFilter::new(config.filter, seed)?;
        Ok(Self {
            params,
            options,
            gain: config.gain,
            filter,
            estimate: [f64::NAN; 2],
        })
    }

    /// The filter, for inspection.
    pub fn filter(&self) -> &SharedLikelihoodFilter {
        &self.filter
    }
}

/// Eq (9): the paper's f from the estimate `f_hat`, the switch position `p` and `r`.
pub fn eq9(f_hat: f64, p: f64, r: f64) -> f64 {
    if p < 0.0 {
        r * f_hat
    } else {
        -r * f_hat
    }
}

impl Controller for PfController {
    fn force(&mut self, obs: &Observation) -> f64 {
        let y = self.options.angle_of(obs.angle);
        // A non-finite reading can only come from a plant that already blew up;
        // the filter treats NaN as missing and the episode ends on that state.
        let y = if y.is_finite() { y } else { f64::NAN };
        match self.filter.step(y) {
            Ok(e) => {
                self.estimate = [e[0], e[1]];
            }
            Err(_) => return f64::NAN,
        }
        let p = self.options.position_of(&self.params, &obs.state);
        self.options.applied(eq9(self.estimate[1], p, self.gain))
    }

    fn angle_estimate(&self) -> f64 {
        self.estimate[0]
    }

    fn force_estimate(&self) -> f64 {
        self.estimate[1]
    }
}
