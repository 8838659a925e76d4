//! Seeded debris layouts: the small objects scattered under the cart (Figs 4,
//! 13 and 14 of the paper).
//!
//! The paper gives the count of experiment 1 (22 pieces) and the sides (5 mm,
//! then 10 mm, then "over 10 mm"), not where the pieces lie, their mass or their
//! friction. Pieces are squares of side `side` resting on the ground; no two
//! start closer than 1.5 sides centre to centre (half a side of clear ground
//! between them) and none starts under a keep-out interval (where the cart's
//! skids rest at the start). Two layouts ([`DebrisLayout`]):
//!
//! * **patch**: `count` pieces at x positions drawn uniformly from `spread` by
//!   rejection, from one stream. The cart can drive out of it.
//! * **endless**: pieces along the whole track at `per_metre` a metre. The
//!   track is cut into chunks of [`DebrisConfig::chunk_length`] metres; chunk
//!   k holds Poisson(`per_metre` · length) pieces drawn from its own stream,
//!   keyed by (seed, k) ([`rng::keyed`]), uniformly among the placements that
//!   keep the 1.5-side spacing and stay 0.75 side clear of the chunk's ends,
//!   so that no two pieces overlap across a boundary either. The pieces at x
//!   are thus a function of (seed, x) alone, whichever way and whenever the
//!   cart reaches x, and any interval can be laid out without the rest
//!   ([`DebrisConfig::endless_layout`]).

use rand::Rng as _;
use rand_distr::{Distribution, Poisson, Uniform};

use crate::check::{check_finite, Check, Short};
use crate::named::named_enum;
use crate::rng::{self, Rng};
use crate::{Error, Result};

named_enum! {
    /// Where the debris lies.
    pub enum DebrisLayout ("debris layout") {
        /// `count` pieces over `spread` (the paper's experiment: the cart can leave it).
        Patch = "patch",
        /// `per_metre` pieces a metre along the whole track, generated as the
        /// cart reaches them.
        Endless = "endless",
    }
}

/// The endless field is laid out for |x| up to this many metres (a million
/// km; no episode the cost model accepts gets near it).
pub const ENDLESS_EXTENT: f64 = 1e9;

/// The most pieces one call of [`DebrisConfig::endless_layout`] returns
/// (ten million: 160 MB of centres).
pub const MAX_LAYOUT_PIECES: f64 = 1e7;

/// The densest endless field, as a fraction of the densest packing at the
/// 1.5-side spacing (one piece every 1.5 sides): half of it, so that a
/// chunk's Poisson count exceeds its room with a probability below 1e-16
/// (see [`DebrisConfig::chunk_length`]).
pub const MAX_PACKING: f64 = 0.5;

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
    /// The layout. Default [`DebrisLayout::Patch`].
    pub layout: DebrisLayout,
    /// Number of pieces of the patch, at most [`MAX_DEBRIS`]. Default 0.
    pub count: usize,
    /// Side of each square piece, m. Default 0.005 (the paper's 5 mm).
    pub side: f64,
    /// The interval of x (m) the patch lies in. Default (-1.0, 1.0): the cart's
    /// start at 0 plus the metre either way that an upright-held cart travels.
    pub spread: (f64, f64),
    /// Pieces per metre of the endless field. Default 11 (the patch's 22
    /// pieces over 2 m). At most [`DebrisConfig::max_per_metre`].
    pub per_metre: f64,
    /// Areal density, kg/m² (rapier2d's bodies are 2-D). Default 1000, so a 5 mm
    /// piece weighs 25 g and a 10 mm one 100 g: heavy enough that a piece in
    /// front of a skid acts as a bump, light enough that the 3.3 kg cart-pole
    /// stays within the solver's comfortable mass ratios (about 100:1).
    pub density: f64,
    /// Friction coefficient of the pieces with the ground and the cart
    /// (combined by rapier's average rule with the ground; the cart's own rule
    /// decides against the cart). Default None: the world preset's (0.8 under
    /// "rapier").
    pub friction: Option<f64>,
}

impl Default for DebrisConfig {
    fn default() -> Self {
        Self {
            layout: DebrisLayout::Patch,
            count: 0,
            side: 0.005,
            spread: (-1.0, 1.0),
            per_metre: 11.0,
            density: 1000.0,
            friction: None,
        }
    }
}

impl DebrisConfig {
    /// The patch's count's rule.
    pub const COUNT: Check = Check::Count(0, MAX_DEBRIS);
    /// The side's rule, m.
    pub const SIDE: Check = Check::Positive;
    /// The patch's interval's rule, m.
    pub const SPREAD: Check = Check::Ordered;
    /// The endless field's density's rule, pieces per metre.
    pub const PER_METRE: Check = Check::NonNegative;
    /// The areal density's rule, kg/m².
    pub const DENSITY: Check = Check::Positive;
    /// The friction coefficient's rule (None: the preset's).
    pub const FRICTION: Check = Check::NonNegative;

    /// Validates every field, naming the one at fault. The rules between
    /// fields are the chosen layout's: a patch's count must fit its spread, an
    /// endless field's density its piece size.
    pub fn validate(&self) -> Result<()> {
        Self::SIDE.float("debris_size", self.side)?;
        self.check_patch_fields()?;
        Self::PER_METRE.float("debris_per_metre", self.per_metre)?;
        Self::DENSITY.float("debris_density", self.density)?;
        Self::FRICTION.optional("debris_friction", self.friction)?;
        match self.layout {
            DebrisLayout::Patch => self.check_patch_fits(),
            DebrisLayout::Endless => self.check_endless_fits(),
        }
    }

    /// The patch's own fields (checked whichever the layout).
    fn check_patch_fields(&self) -> Result<()> {
        Self::COUNT.count("debris_count", self.count)?;
        Self::SPREAD.pair("debris_spread", self.spread)?;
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
        Ok(())
    }

    /// The patch's count against its spread.
    fn check_patch_fits(&self) -> Result<()> {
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
        Ok(())
    }

    /// The endless field's density against its piece size.
    fn check_endless_fits(&self) -> Result<()> {
        let most = self.max_per_metre();
        if self.per_metre > most {
            return Err(Error::invalid(
                "debris_per_metre",
                format!(
                    "{} pieces of {} m a metre cannot lie 1.5 sides apart without \
                     overlapping: at most {} a metre fit at that size (half the densest packing)",
                    self.per_metre,
                    self.side,
                    Short(most)
                ),
            ));
        }
        Ok(())
    }

    /// The least distance between two pieces' centres at the start, m: 1.5 sides.
    pub fn min_gap(&self) -> f64 {
        1.5 * self.side
    }

    /// The densest endless field of this piece size, pieces a metre:
    /// [`MAX_PACKING`] / [`Self::min_gap`] (66.7 at 5 mm, 16.7 at 20 mm).
    pub fn max_per_metre(&self) -> f64 {
        MAX_PACKING / self.min_gap()
    }

    /// The length of the endless field's chunks, m: 200 gaps, and at least 1 m
    /// (1.5 m at 5 mm). A chunk has room for `(length − gap) / gap + 1` ≈ 200
    /// pieces and holds Poisson(`per_metre` · length) ≤ Poisson(100) of them at
    /// the densest accepted field, so it overflows with a probability below
    /// 1e-16; an overflowing draw keeps as many as there is room for.
    pub fn chunk_length(&self) -> f64 {
        (200.0 * self.min_gap()).max(1.0)
    }

    /// The index of the endless chunk holding x.
    pub fn chunk_of(&self, x: f64) -> i64 {
        (x / self.chunk_length()).floor() as i64
    }

    /// The pieces' centres (m, increasing) of endless chunk `k` of the field
    /// seeded `seed`, before any keep-out. A pure function of (seed, k).
    pub fn endless_chunk(&self, seed: u64, k: i64) -> Vec<f64> {
        let length = self.chunk_length();
        let gap = self.min_gap();
        let mean = self.per_metre * length;
        let mut r = rng::keyed(seed, 0, k as u64);
        let drawn = match Poisson::new(mean) {
            Ok(p) => p.sample(&mut r) as usize,
            // Only a mean of 0 (no debris) is refused by rand_distr here.
            Err(_) => 0,
        };
        // Centres in [start, start + room]: 0.75 side clear of each end, so two
        // chunks' pieces are 1.5 sides apart at least across their boundary.
        let room = length - gap;
        let fits = (room / gap).floor() as usize + 1;
        let n = drawn.min(fits);
        if n == 0 {
            return Vec::new();
        }
        // Uniform among the placements with gaps of at least `gap`: n sorted
        // uniforms on the room left after the gaps, each shifted by i gaps.
        let slack = (room - (n - 1) as f64 * gap).max(0.0);
        let mut u: Vec<f64> = (0..n).map(|_| r.random::<f64>() * slack).collect();
        u.sort_unstable_by(f64::total_cmp);
        let start = k as f64 * length + 0.5 * gap;
        u.iter()
            .enumerate()
            .map(|(i, &ui)| start + ui + i as f64 * gap)
            .collect()
    }

    /// The endless field's pieces (their centres' x, m, increasing) whose
    /// centre lies in `[x_min, x_max)`, avoiding the `keep_out` intervals.
    ///
    /// # Errors
    /// When the interval is not finite, reaches beyond [`ENDLESS_EXTENT`], is
    /// reversed, or would hold more than [`MAX_LAYOUT_PIECES`] pieces.
    pub fn endless_layout(
        &self,
        seed: u64,
        keep_out: &[(f64, f64)],
        x_min: f64,
        x_max: f64,
    ) -> Result<Vec<f64>> {
        self.validate()?;
        check_interval(x_min, x_max, Some(ENDLESS_EXTENT))?;
        if self.per_metre * (x_max - x_min) > MAX_LAYOUT_PIECES {
            return Err(Error::invalid(
                "x_max",
                format!(
                    "the interval [{x_min}, {x_max}) holds about {:.3e} pieces at {} a metre, \
                     more than {MAX_LAYOUT_PIECES:e}; ask for a shorter one",
                    self.per_metre * (x_max - x_min),
                    self.per_metre
                ),
            ));
        }
        let mut out = Vec::new();
        if self.per_metre == 0.0 || x_min == x_max {
            return Ok(out);
        }
        let half = 0.5 * self.side;
        for k in self.chunk_of(x_min)..=self.chunk_of(x_max) {
            out.extend(
                self.endless_chunk(seed, k)
                    .into_iter()
                    .filter(|&x| x >= x_min && x < x_max && !overlaps(x, half, keep_out)),
            );
        }
        Ok(out)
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
            let blocked =
                overlaps(x, half, keep_out) || xs.iter().any(|&o| (o - x).abs() < min_gap);
            if !blocked {
                xs.push(x);
            }
        }
        Ok(xs)
    }
}

impl DebrisConfig {
    /// The pieces (their centres' x, m, increasing) whose centre lies in
    /// `[x_min, x_max)`, for either layout, seeded `seed`, avoiding `keep_out`:
    /// the layout a world built with this configuration and seed starts with.
    ///
    /// # Errors
    /// For a bad configuration or interval (the patch takes infinite ends).
    pub fn pieces_in(
        &self,
        seed: u64,
        keep_out: &[(f64, f64)],
        x_min: f64,
        x_max: f64,
    ) -> Result<Vec<f64>> {
        match self.layout {
            DebrisLayout::Patch => {
                self.validate()?;
                check_interval(x_min, x_max, None)?;
                let mut xs = self.layout(keep_out, &mut rng::stream(seed, 0))?;
                xs.retain(|&x| x >= x_min && x < x_max);
                xs.sort_unstable_by(f64::total_cmp);
                Ok(xs)
            }
            DebrisLayout::Endless => self.endless_layout(seed, keep_out, x_min, x_max),
        }
    }
}

/// Whether a piece centred at `x` of half-side `half` overlaps any of the
/// `keep_out` intervals.
pub fn overlaps(x: f64, half: f64, keep_out: &[(f64, f64)]) -> bool {
    keep_out.iter().any(|&(a, b)| x + half > a && x - half < b)
}

/// Checks an interval `[x_min, x_max)` of the track, naming the end at fault.
/// `extent`: the largest |x| allowed (None: any, infinite included).
pub fn check_interval(x_min: f64, x_max: f64, extent: Option<f64>) -> Result<()> {
    for (name, x) in [("x_min", x_min), ("x_max", x_max)] {
        if x.is_nan() {
            return Err(Error::invalid(name, "must be a number, got NaN"));
        }
        if let Some(e) = extent {
            if x.abs() > e {
                return Err(Error::invalid(
                    name,
                    format!("the endless field is laid out for |x| <= {e:e} m, got {x}"),
                ));
            }
        }
    }
    if x_min > x_max {
        return Err(Error::invalid(
            "x_min",
            format!("must not exceed x_max, got [{x_min}, {x_max})"),
        ));
    }
    Ok(())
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
