//! The endless debris field inside the rapier world: only the pieces in a
//! window around the cart are rapier bodies; every other piece is a stored
//! pose and velocity, or not yet generated at all.
//!
//! # The window
//!
//! Before every rapier step the window is `[x − R, x + R]` around the cart's
//! centre x, stretched ahead (in the direction of the cart's velocity v) by
//! `2 |v| h`, twice the cart's travel in the step of h seconds. R covers what
//! can touch a piece during the step:
//!
//! * the cart's footprint, [`CART_HALF_WIDTH`] (its body and its skids both
//!   end 0.2 m from its centre), plus 5 cm for the corners of a pitching cart;
//! * the piece's own half side and half again (a piece is added by its centre);
//! * the contact prediction distance, so that a contact exists before the
//!   skid reaches the piece;
//! * the pole, only for pieces at least [`POLE_CLEARANCE`] tall: an upright
//!   pole's lowest point is 0.2 m above the ground, and the episode ends once
//!   it passes the horizontal (|φ| > π/2), so no smaller piece can meet it.
//!
//! The window does not grow with the distance travelled, only with the speed
//! (2 |v| h: 0.3 m at 30 m/s and h = 5 ms), which is what keeps the cost of a
//! step flat however far the cart drives. A piece leaves the simulation when
//! its centre is more than [`HYSTERESIS`] outside the window (so that a piece
//! at the edge is not added and removed on alternate steps) and it is at rest
//! (a moving piece stays until it stops, or strays [`STRAY`] further), and is
//! stored with its full state (pose and velocity); it comes back with that
//! state when the window reaches it again: a piece shoved and left behind is
//! where it was left. A piece is stored under the chunk holding its current centre, so
//! that a shoved piece is found where it lies, not where it was generated.

use std::collections::{BTreeMap, BTreeSet};

use rapier2d_f64::prelude::*;

use super::body::{BodyPose, Piece, PieceBody, CART_HALF_WIDTH, POLE_HALF_WIDTH};
use super::debris::{overlaps, DebrisConfig, ENDLESS_EXTENT};

/// The least piece side (m) that the window widens for the pole's reach.
pub const POLE_CLEARANCE: f64 = 0.1;

/// How far outside the window (m) a piece's centre must be before it leaves.
pub const HYSTERESIS: f64 = 0.1;

/// A piece moving faster than this (m/s), or spinning faster than
/// [`MOVING_SPIN`], stays in the simulation after it leaves the window, until
/// it comes to rest or strays [`STRAY`] beyond it: a shoved piece is stored
/// where it stops, not frozen in flight.
pub const MOVING_SPEED: f64 = 1e-2;

/// See [`MOVING_SPEED`], rad/s.
pub const MOVING_SPIN: f64 = 0.1;

/// How far beyond the window (m) a moving piece may go before it is stored
/// all the same (with its velocity, which it resumes when the window comes
/// back): the bound on what a flung piece can cost.
pub const STRAY: f64 = 2.0;

/// The stretch of track (m) whose pieces a frame of [`DebrisField::poses`]
/// draws, on average: the `round(VIEW · per_metre)` pieces nearest the cart.
pub const VIEW: f64 = 4.0;

/// The window's half-width (m) before its stretch ahead, for pieces of side
/// `side`, contacts predicted `prediction` m ahead and a rod `pole_length` m
/// long (see the module's docs).
pub fn reach(side: f64, prediction: f64, pole_length: f64) -> f64 {
    let cart = CART_HALF_WIDTH + 0.05 + 1.5 * side + prediction;
    if side >= POLE_CLEARANCE {
        cart.max(pole_length + POLE_HALF_WIDTH + 1.5 * side + prediction)
    } else {
        cart
    }
}

/// How far from the cart (m) a frame looks for its pieces.
const SEARCH: f64 = 1e4;

/// The endless field's bookkeeping: what is live, stored or still to generate.
#[derive(Debug)]
pub struct DebrisField {
    config: DebrisConfig,
    seed: u64,
    keep_out: [(f64, f64); 2],
    body: PieceBody,
    /// Half-width of the window around the cart, m.
    reach: f64,
    /// Chunks whose pieces have been generated (into `stored` or live).
    generated: BTreeSet<i64>,
    /// Pieces out of the simulation, by the chunk holding their centre.
    stored: BTreeMap<i64, Vec<Piece>>,
    /// Pieces in the simulation.
    live: Vec<RigidBodyHandle>,
    /// The most pieces live at once so far.
    most_live: usize,
}

impl DebrisField {
    /// An empty field (nothing generated yet) seeded `seed`, avoiding
    /// `keep_out` at the start; `pole_length` is the rod's full length 2l, m.
    pub fn new(
        config: DebrisConfig,
        seed: u64,
        keep_out: [(f64, f64); 2],
        body: PieceBody,
        prediction: f64,
        pole_length: f64,
    ) -> Self {
        let reach = reach(config.side, prediction, pole_length);
        Self {
            config,
            seed,
            keep_out,
            body,
            reach,
            generated: BTreeSet::new(),
            stored: BTreeMap::new(),
            live: Vec::new(),
            most_live: 0,
        }
    }

    /// The window's half-width before its stretch ahead, m.
    pub fn reach(&self) -> f64 {
        self.reach
    }

    /// Pieces in the simulation now.
    pub fn live(&self) -> usize {
        self.live.len()
    }

    /// The most pieces that were in the simulation at once.
    pub fn most_live(&self) -> usize {
        self.most_live
    }

    /// Pieces stored out of the simulation (generated, not live).
    pub fn stored(&self) -> usize {
        self.stored.values().map(Vec::len).sum()
    }

    /// The pieces a frame holds: `round(VIEW · per_metre)`.
    pub fn frame_pieces(&self) -> usize {
        (VIEW * self.config.per_metre).round() as usize
    }

    fn fresh(&self, k: i64) -> Vec<Piece> {
        let half = 0.5 * self.config.side;
        self.config
            .endless_chunk(self.seed, k)
            .into_iter()
            .filter(|&x| !overlaps(x, half, &self.keep_out))
            .map(|x| Piece::at_rest(x, self.config.side))
            .collect()
    }

    fn chunks(&self, lo: f64, hi: f64) -> std::ops::RangeInclusive<i64> {
        let lo = lo.clamp(-ENDLESS_EXTENT, ENDLESS_EXTENT);
        let hi = hi.clamp(-ENDLESS_EXTENT, ENDLESS_EXTENT);
        self.config.chunk_of(lo)..=self.config.chunk_of(hi)
    }

    /// Moves pieces in and out of `physics` for a step of `h` s with the cart
    /// at `x` moving at `v`. A non-finite x or v changes nothing (the episode
    /// ends on that state).
    pub fn update(&mut self, physics: &mut PhysicsWorld, x: f64, v: f64, h: f64) {
        if !(x.is_finite() && v.is_finite()) || x.abs() > ENDLESS_EXTENT {
            return;
        }
        let ahead = 2.0 * v.abs() * h;
        let (lo, hi) = if v >= 0.0 {
            (x - self.reach, x + self.reach + ahead)
        } else {
            (x - self.reach - ahead, x + self.reach)
        };
        // Out: live pieces beyond the window and its hysteresis.
        let (out_lo, out_hi) = (lo - HYSTERESIS, hi + HYSTERESIS);
        let mut kept = Vec::with_capacity(self.live.len());
        for &h in &self.live {
            let b = &physics.bodies[h];
            let t = b.translation();
            let inside = t.x >= out_lo && t.x <= out_hi;
            let moving = b.linvel().length() > MOVING_SPEED || b.angvel().abs() > MOVING_SPIN;
            let stray = t.x < out_lo - STRAY || t.x > out_hi + STRAY || !t.x.is_finite();
            if inside || (moving && !stray) {
                kept.push(h);
                continue;
            }
            let piece = Piece::of(b);
            if piece.x.is_finite() {
                let k = self.config.chunk_of(piece.x);
                self.stored.entry(k).or_default().push(piece);
            }
            physics.remove_body(h);
        }
        self.live = kept;
        // In: generate the chunks the window reaches, then add their pieces.
        for k in self.chunks(lo, hi) {
            if self.generated.insert(k) {
                let fresh = self.fresh(k);
                self.stored.entry(k).or_default().extend(fresh);
            }
            let Some(pieces) = self.stored.get_mut(&k) else {
                continue;
            };
            let mut entering = Vec::new();
            pieces.retain(|p| {
                let inside = p.x >= lo && p.x <= hi;
                if inside {
                    entering.push(*p);
                }
                !inside
            });
            if pieces.is_empty() {
                self.stored.remove(&k);
            }
            for p in entering {
                let h = self.body.insert(physics, &p, 0);
                self.live.push(h);
            }
        }
        self.most_live = self.most_live.max(self.live.len());
    }

    /// Every live piece's handle.
    pub fn live_handles(&self) -> &[RigidBodyHandle] {
        &self.live
    }

    /// The [`Self::frame_pieces`] pieces nearest the cart at `x` (live or
    /// stored, generated or not: a piece not yet generated is drawn where it
    /// will start), in increasing x. Does not change the field.
    pub fn poses(&self, physics: &PhysicsWorld, x: f64) -> Vec<BodyPose> {
        let n = self.frame_pieces();
        let side = self.config.side;
        if n == 0 {
            return Vec::new();
        }
        let x = if x.is_finite() {
            x.clamp(-ENDLESS_EXTENT, ENDLESS_EXTENT)
        } else {
            0.0
        };
        let live: Vec<Piece> = self
            .live
            .iter()
            .map(|&h| {
                let b = &physics.bodies[h];
                Piece::of(b)
            })
            .collect();
        let chunk = self.config.chunk_length();
        let mut r = 1.0;
        loop {
            let (lo, hi) = (x - r * chunk, x + r * chunk);
            let mut found: Vec<Piece> = live.clone();
            for k in self.chunks(lo, hi) {
                if let Some(s) = self.stored.get(&k) {
                    found.extend(s.iter().copied());
                }
                if !self.generated.contains(&k) {
                    found.extend(self.fresh(k));
                }
            }
            found.sort_by(|a, b| (a.x - x).abs().total_cmp(&(b.x - x).abs()));
            // Every piece within r chunks of x is in `found`: enough once the
            // n-th nearest lies within that distance.
            let enough = found.len() >= n && (found[n - 1].x - x).abs() <= r * chunk;
            if enough || r * chunk > SEARCH {
                // Short only if fewer than n pieces lie within SEARCH m of
                // the cart, where round(4 λ) >= 1 pieces expect 2 SEARCH λ >=
                // 2500: never in practice; the last one found then fills the
                // frame, so that every frame has the same number of bodies.
                if let Some(&last) = found.get(found.len().min(n).wrapping_sub(1)) {
                    found.resize(n.max(found.len()), last);
                }
                found.truncate(n);
                found.sort_by(|a, b| a.x.total_cmp(&b.x));
                return found.iter().map(|p| p.pose(side)).collect();
            }
            r *= 2.0;
        }
    }
}
