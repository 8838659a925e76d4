//! Seeded debris layouts: the small objects scattered under the cart (Figs 4,
//! 13 and 14 of the paper).
//!
//! The paper gives the count of experiment 1 (22 pieces) and the sides (5 mm,
//! then 10 mm, then "over 10 mm"), not where the pieces lie, their mass or their
//! friction. A layout here is `count` squares of side `side`, resting on the
//! ground at x positions drawn uniformly from `spread` by rejection: no two
//! pieces overlap (they are at least half a side apart) and none starts under a
//! keep-out interval (where the cart's skids rest at the start).

use rand_distr::{Distribution, Uniform};

use crate::error::{check_finite, check_non_negative, check_positive};
use crate::rng::Rng;
use crate::{Error, Result};

/// The most debris pieces a world takes. A world step costs roughly linear time
/// in the number of pieces, and the layout needs room: random sequential
/// placement with centres 1.5 sides apart jams at Rényi's parking density,
/// about `0.75 · width / (1.5 side)` pieces, so 1000 pieces of 5 mm need a
/// spread about 10 m wide. [`DebrisConfig::validate`] asks for 60 % of that
/// density at most (`(count − 1) · 1.5 · side ≤ 0.6 · (width − side)`): the
/// default 2 m spread takes 160 pieces of 5 mm or 80 of 10 mm.
pub const MAX_DEBRIS: usize = 1000;

/// How many debris pieces, of what kind, and where.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DebrisConfig {
    /// Number of pieces, at most [`MAX_DEBRIS`]. Default 0.
    pub count: usize,
    /// Side of each square piece, m. Default 0.005 (the paper's 5 mm).
    pub side: f64,
    /// The interval of x (m) the pieces lie in. Default (-1.0, 1.0): the cart's
    /// start at 0 plus the metre either way that an upright-held cart travels.
    pub spread: (f64, f64),
    /// Areal density, kg/m² (rapier2d's bodies are 2-D). Default 1000, so a 5 mm
    /// piece weighs 25 g and a 10 mm one 100 g: heavy enough that a piece in
    /// front of a skid acts as a bump, light enough that the 3.3 kg cart-pole
    /// stays within the solver's comfortable mass ratios (about 100:1).
    pub density: f64,
    /// Friction coefficient of the pieces with the ground and the cart
    /// (combined by rapier's average rule with the ground; the cart's own rule
    /// decides against the cart). Default 0.8.
    pub friction: f64,
}

impl Default for DebrisConfig {
    fn default() -> Self {
        Self {
            count: 0,
            side: 0.005,
            spread: (-1.0, 1.0),
            density: 1000.0,
            friction: 0.8,
        }
    }
}

impl DebrisConfig {
    /// Validates every field, naming the one at fault.
    pub fn validate(&self) -> Result<()> {
        if self.count > MAX_DEBRIS {
            return Err(Error::invalid(
                "debris_count",
                format!("must be at most {MAX_DEBRIS}, got {}", self.count),
            ));
        }
        check_positive("debris_size", self.side)?;
        check_finite("debris_spread[0]", self.spread.0)?;
        check_finite("debris_spread[1]", self.spread.1)?;
        // Regression: (-1e308, 1e308) passed, and its infinite width failed
        // deep inside the layout's uniform draw instead of here, by name.
        check_finite("debris_spread", self.spread.1 - self.spread.0).map_err(|_| {
            Error::invalid(
                "debris_spread",
                format!(
                    "its width must be a finite number of metres, got {:?}",
                    self.spread
                ),
            )
        })?;
        if self.spread.1 - self.spread.0 < self.side {
            return Err(Error::invalid(
                "debris_spread",
                format!(
                    "must be an interval at least one piece wide, got {:?}",
                    self.spread
                ),
            ));
        }
        // Random sequential placement jams near 75 % cover; 60 % leaves the
        // rejection sampler room to finish quickly.
        // The centres lie in a range one side narrower than the spread.
        let cover = self.count.saturating_sub(1) as f64 * 1.5 * self.side;
        let width = self.spread.1 - self.spread.0 - self.side;
        if cover > 0.6 * width {
            return Err(Error::invalid(
                "debris_count",
                format!(
                    "{} pieces of {} m need a debris_spread at least {:.3} m wide, got {:?}",
                    self.count,
                    self.side,
                    cover / 0.6 + self.side,
                    self.spread
                ),
            ));
        }
        check_positive("debris_density", self.density)?;
        check_non_negative("debris_friction", self.friction)?;
        Ok(())
    }

    /// The x positions (m) of the pieces' centres, drawn from `rng`, avoiding the
    /// `keep_out` intervals. Deterministic given the stream.
    ///
    /// # Errors
    /// When the pieces do not fit: after `200 · count` rejected draws.
    pub fn layout(&self, keep_out: &[(f64, f64)], rng: &mut Rng) -> Result<Vec<f64>> {
        self.validate()?;
        let half = 0.5 * self.side;
        let (lo, hi) = (self.spread.0 + half, self.spread.1 - half);
        let uniform = Uniform::new_inclusive(lo, hi)
            .map_err(|e| Error::invalid("debris_spread", e.to_string()))?;
        // Centres closer than 1.5 sides would leave less than half a side between
        // two pieces: they would touch as soon as one is nudged.
        let min_gap = 1.5 * self.side;
        let mut xs: Vec<f64> = Vec::with_capacity(self.count);
        let mut attempts = 0usize;
        while xs.len() < self.count {
            attempts += 1;
            if attempts > 200 * self.count.max(1) {
                return Err(Error::invalid(
                    "debris_count",
                    format!(
                        "cannot place {} pieces of {} m in {:?} (placed {})",
                        self.count,
                        self.side,
                        self.spread,
                        xs.len()
                    ),
                ));
            }
            let x = uniform.sample(rng);
            let blocked = keep_out.iter().any(|&(a, b)| x + half > a && x - half < b)
                || xs.iter().any(|&o| (o - x).abs() < min_gap);
            if !blocked {
                xs.push(x);
            }
        }
        Ok(xs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng;

    #[test]
    fn layout_respects_spread_gap_and_keep_out() {
        let cfg = DebrisConfig {
            count: 150,
            ..DebrisConfig::default()
        };
        let xs = cfg.layout(&[(-0.1, 0.1)], &mut rng::from_seed(1)).unwrap();
        assert_eq!(xs.len(), 150);
        for (i, &x) in xs.iter().enumerate() {
            assert!((-1.0..=1.0).contains(&x));
            assert!(!(x + 0.0025 > -0.1 && x - 0.0025 < 0.1), "{x}");
            for &o in &xs[i + 1..] {
                assert!((x - o).abs() >= 0.0075);
            }
        }
        let again = cfg.layout(&[(-0.1, 0.1)], &mut rng::from_seed(1)).unwrap();
        assert_eq!(xs, again);
    }

    #[test]
    fn too_many_pieces_are_refused_by_name() {
        let cfg = DebrisConfig {
            count: MAX_DEBRIS + 1,
            ..DebrisConfig::default()
        };
        let e = cfg.validate().unwrap_err().to_string();
        assert!(e.starts_with("debris_count"), "{e}");
        let crowded = DebrisConfig {
            count: 100,
            side: 0.01,
            ..DebrisConfig::default()
        };
        let e = crowded.validate().unwrap_err();
        assert!(e.to_string().starts_with("debris_count"), "{e}");
        let fits = DebrisConfig {
            count: 80,
            ..crowded
        };
        assert_eq!(fits.layout(&[], &mut rng::from_seed(0)).unwrap().len(), 80);
    }
}
