//! [`Episode`]: the record of one closed-loop run, as a struct of arrays.

use super::kinds::EndReason;
use crate::plant::{BodyKind, BodyPose, DebrisTouch, State, P, PHI, PHI_DOT, P_DOT};

/// A recorded episode, as a struct of arrays: row k is control step k at
/// `time[k] = k·dt`. The last row is the state the episode ended in, with NaN
/// force, observation and estimates.
///
/// Two episodes are equal when every value is the same bit for bit (see the
/// `PartialEq` impl): NaN equals NaN, so that an episode equals itself, its
/// copy, its round trip through Python's pickle and a rerun of its scenario.
#[derive(Debug, Clone, Default)]
pub struct Episode {
    /// t_k, s.
    pub time: Vec<f64>,
    /// p, m.
    pub cart_position: Vec<f64>,
    /// ṗ, m/s.
    pub cart_velocity: Vec<f64>,
    /// φ, rad.
    pub angle: Vec<f64>,
    /// φ̇, rad/s.
    pub angular_velocity: Vec<f64>,
    /// The sensor's reading of φ, rad.
    pub observed_angle: Vec<f64>,
    /// The force held over `[t_k, t_k + dt)`, N.
    pub force: Vec<f64>,
    /// The filter's φ̂ (NaN without a filter), rad.
    pub angle_estimate: Vec<f64>,
    /// The filter's f̂ (NaN without a filter), before eq (9)'s sign and gain.
    pub force_estimate: Vec<f64>,
    /// The deepest overlap of the cart with a piece of debris at the end of
    /// any rapier substep of the step that led to row k, m (0 when none
    /// overlaps, and always for the analytic plant).
    pub debris_penetration: Vec<f64>,
    /// Cart-debris collider pairs in contact during the step that led to row k.
    pub debris_contacts: Vec<u32>,
    /// The skids' crossings of pieces within their reach during that step
    /// ([`DebrisTouch::crossings`]).
    pub debris_crossings: Vec<u32>,
    /// Of those, the crossings without a contact: pieces that passed through
    /// a skid ([`DebrisTouch::tunnelled`]).
    pub debris_tunnelled: Vec<u32>,
    /// The position sensor's reading of p, m (`y = [p̃, φ̃]` with
    /// `observed_angle`).
    pub measured_position: Vec<f64>,
    /// The estimator's p̂, m (NaN without an estimator).
    pub estimated_cart_position: Vec<f64>,
    /// The estimator's ṗ̂, m/s (NaN without an estimator).
    pub estimated_cart_velocity: Vec<f64>,
    /// The estimator's φ̂ of the state estimate, rad (NaN without an
    /// estimator; the pf law's own φ̂ is `angle_estimate`).
    pub estimated_angle: Vec<f64>,
    /// The estimator's φ̇̂, rad/s (NaN without an estimator).
    pub estimated_angular_velocity: Vec<f64>,
    /// The estimator's effective sample size after its update (NaN without
    /// particles).
    pub estimator_ess: Vec<f64>,
    /// Why the episode ended.
    pub end_reason: Option<EndReason>,
    /// The times (s) of the recorded frames
    /// ([`Scenario::pose_every`](super::Scenario::pose_every)).
    pub pose_time: Vec<f64>,
    /// The frames: for each time of `pose_time`, every body's pose (cart,
    /// pole, then the debris), concatenated.
    pub poses: Vec<BodyPose>,
}

/// Whether two float slices hold the same values bit for bit.
fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// Bit for bit: every array, the contacts, the end, and every pose. NaN
/// equals NaN (every episode's last row has a NaN force, and `==` would make
/// no episode equal to itself); 0.0 and -0.0 differ, as they would in a rerun.
impl PartialEq for Episode {
    fn eq(&self, other: &Self) -> bool {
        let pose_bits = |b: &BodyPose| [b.x, b.y, b.angle, b.half_width, b.half_height];
        self.end_reason == other.end_reason
            && self.count_arrays() == other.count_arrays()
            && self
                .float_arrays()
                .iter()
                .zip(other.float_arrays())
                .all(|(a, b)| same_bits(a, b))
            && same_bits(&self.pose_time, &other.pose_time)
            && self.poses.len() == other.poses.len()
            && self
                .poses
                .iter()
                .zip(&other.poses)
                .all(|(a, b)| a.kind == b.kind && same_bits(&pose_bits(a), &pose_bits(b)))
    }
}

impl Episode {
    /// The names of the float arrays of one value a row, in the order of
    /// [`Self::float_arrays`]: the one list the bindings' `to_dict`, pickling
    /// and equality are written from.
    pub const FLOAT_ARRAYS: [&'static str; 16] = [
        "time",
        "cart_position",
        "cart_velocity",
        "angle",
        "angular_velocity",
        "observed_angle",
        "force",
        "angle_estimate",
        "force_estimate",
        "debris_penetration",
        "measured_position",
        "estimated_cart_position",
        "estimated_cart_velocity",
        "estimated_angle",
        "estimated_angular_velocity",
        "estimator_ess",
    ];

    /// The names of the count arrays of one value a row, in the order of
    /// [`Self::count_arrays`].
    pub const COUNT_ARRAYS: [&'static str; 3] =
        ["debris_contacts", "debris_crossings", "debris_tunnelled"];

    /// The count arrays, in the order of [`Self::COUNT_ARRAYS`].
    pub fn count_arrays(&self) -> [&[u32]; 3] {
        [
            &self.debris_contacts,
            &self.debris_crossings,
            &self.debris_tunnelled,
        ]
    }

    /// The count arrays, mutable, in the order of [`Self::COUNT_ARRAYS`].
    pub fn count_arrays_mut(&mut self) -> [&mut Vec<u32>; 3] {
        [
            &mut self.debris_contacts,
            &mut self.debris_crossings,
            &mut self.debris_tunnelled,
        ]
    }

    /// The float arrays, in the order of [`Self::FLOAT_ARRAYS`].
    pub fn float_arrays(&self) -> [&[f64]; 16] {
        [
            &self.time,
            &self.cart_position,
            &self.cart_velocity,
            &self.angle,
            &self.angular_velocity,
            &self.observed_angle,
            &self.force,
            &self.angle_estimate,
            &self.force_estimate,
            &self.debris_penetration,
            &self.measured_position,
            &self.estimated_cart_position,
            &self.estimated_cart_velocity,
            &self.estimated_angle,
            &self.estimated_angular_velocity,
            &self.estimator_ess,
        ]
    }

    /// The float arrays, mutable, in the order of [`Self::FLOAT_ARRAYS`].
    pub fn float_arrays_mut(&mut self) -> [&mut Vec<f64>; 16] {
        [
            &mut self.time,
            &mut self.cart_position,
            &mut self.cart_velocity,
            &mut self.angle,
            &mut self.angular_velocity,
            &mut self.observed_angle,
            &mut self.force,
            &mut self.angle_estimate,
            &mut self.force_estimate,
            &mut self.debris_penetration,
            &mut self.measured_position,
            &mut self.estimated_cart_position,
            &mut self.estimated_cart_velocity,
            &mut self.estimated_angle,
            &mut self.estimated_angular_velocity,
            &mut self.estimator_ess,
        ]
    }

    /// Checks that the arrays describe one recording (for an episode built
    /// from outside, such as an unpickled one): every array and the contacts
    /// have a row per `time`, and the poses hold the same number of bodies
    /// for each frame time, at least the cart and the pole, in their order.
    pub fn validate(&self) -> crate::Result<()> {
        let n = self.time.len();
        if n == 0 {
            // The last row is the state the episode ended in: there is one.
            return Err(crate::Error::invalid(
                "time",
                "an episode has at least one row, got none",
            ));
        }
        for (name, a) in Self::FLOAT_ARRAYS.iter().zip(self.float_arrays()) {
            if a.len() != n {
                return Err(crate::Error::invalid(
                    *name,
                    format!("expected {n} rows like time, got {}", a.len()),
                ));
            }
        }
        for (name, a) in Self::COUNT_ARRAYS.iter().zip(self.count_arrays()) {
            if a.len() != n {
                return Err(crate::Error::invalid(
                    *name,
                    format!("expected {n} rows like time, got {}", a.len()),
                ));
            }
        }
        let frames = self.pose_time.len();
        let bodies = self.bodies_per_frame();
        let shaped = (frames == 0 && self.poses.is_empty())
            || (frames > 0 && self.poses.len() == frames * bodies && bodies >= 2);
        if !shaped {
            return Err(crate::Error::invalid(
                "poses",
                format!(
                    "expected shape (len(pose_time), bodies, 5) with len(pose_time) = {frames}, got {} poses",
                    self.poses.len()
                ),
            ));
        }
        let first = &self.poses[..bodies];
        let cart_pole_first = frames == 0
            || (first[0].kind == BodyKind::Cart
                && first[1].kind == BodyKind::Pole
                && first[2..].iter().all(|b| b.kind == BodyKind::Debris));
        let kinds_repeat = self
            .poses
            .chunks(bodies.max(1))
            .all(|frame| frame.iter().zip(first).all(|(a, b)| a.kind == b.kind));
        if !cart_pole_first {
            return Err(crate::Error::invalid(
                "body_kinds",
                "a frame holds the cart, the pole, then debris, in that order",
            ));
        }
        if !kinds_repeat {
            return Err(crate::Error::invalid(
                "body_kinds",
                "every frame must hold the same bodies in the same order",
            ));
        }
        Ok(())
    }

    /// Whether the pole fell (|φ| > π/2).
    pub fn fallen(&self) -> bool {
        self.end_reason == Some(EndReason::Fallen)
    }

    /// The time the pole fell, s (None if it did not).
    pub fn fall_time(&self) -> Option<f64> {
        if self.fallen() {
            self.time.last().copied()
        } else {
            None
        }
    }

    /// The distance the cart travelled, m: the sum of |p_{k+1} − p_k| over
    /// the recorded rows (a path length sampled every dt; a finite sum even
    /// when the last row is not).
    pub fn distance_travelled(&self) -> f64 {
        path_length(&self.cart_position)
    }

    /// The largest |ṗ| over the recorded rows, m/s (0 for an empty
    /// recording; non-finite rows are left out).
    pub fn max_speed(&self) -> f64 {
        max_abs(&self.cart_velocity)
    }

    /// Rows recorded.
    pub fn len(&self) -> usize {
        self.time.len()
    }

    /// Whether nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }

    /// Bodies per frame (0 when no frame was recorded).
    pub fn bodies_per_frame(&self) -> usize {
        self.poses
            .len()
            .checked_div(self.pose_time.len())
            .unwrap_or(0)
    }

    /// An empty recording. Its vectors grow as the episode runs (most end
    /// long before their duration), and every growth is fallible: see
    /// [`Self::reserve_row`].
    pub(super) fn new() -> Self {
        Self::default()
    }

    /// Makes room for one more row (and `frame` more poses) without aborting
    /// the process when memory runs out: the episode then ends with an error
    /// naming `duration`.
    pub(super) fn reserve_row(&mut self, frame: usize) -> crate::Result<()> {
        fn room<T>(v: &mut Vec<T>, n: usize) -> std::result::Result<(), ()> {
            if v.capacity() - v.len() < n {
                // Doubling, as push would, but fallible.
                v.try_reserve(n.max(v.len()).max(64)).map_err(|_| ())
            } else {
                Ok(())
            }
        }
        let rows = self.time.len();
        let ok = self
            .float_arrays_mut()
            .into_iter()
            .all(|a| room(a, 1).is_ok())
            && self
                .count_arrays_mut()
                .into_iter()
                .all(|a| room(a, 1).is_ok())
            && room(&mut self.pose_time, usize::from(frame > 0)).is_ok()
            && room(&mut self.poses, frame).is_ok();
        if ok {
            Ok(())
        } else {
            Err(crate::Error::invalid(
                "duration",
                format!(
                    "the recording of {} rows needs more memory than can be allocated",
                    rows + 1
                ),
            ))
        }
    }

    pub(super) fn push_state(&mut self, t: f64, s: &State, touch: &DebrisTouch) {
        let count = |n: usize| u32::try_from(n).unwrap_or(u32::MAX);
        self.time.push(t);
        self.debris_penetration.push(touch.penetration);
        self.debris_crossings.push(count(touch.crossings));
        self.debris_tunnelled.push(count(touch.tunnelled));
        self.cart_position.push(s[P]);
        self.cart_velocity.push(s[P_DOT]);
        self.angle.push(s[PHI]);
        self.angular_velocity.push(s[PHI_DOT]);
        self.debris_contacts.push(count(touch.contacts));
    }

    pub(super) fn push_control(&mut self, row: &ControlRow) {
        self.observed_angle.push(row.measurement[1]);
        self.measured_position.push(row.measurement[0]);
        self.force.push(row.force);
        self.angle_estimate.push(row.angle_estimate);
        self.force_estimate.push(row.force_estimate);
        self.estimated_cart_position.push(row.state_estimate[P]);
        self.estimated_cart_velocity.push(row.state_estimate[P_DOT]);
        self.estimated_angle.push(row.state_estimate[PHI]);
        self.estimated_angular_velocity
            .push(row.state_estimate[PHI_DOT]);
        self.estimator_ess.push(row.estimator_ess);
    }

    /// Squares the rows after a run that may have stopped between a state and
    /// its control (an engine panic): the missing controls are NaN.
    pub(super) fn finish(&mut self, reason: EndReason) {
        let n = self.time.len();
        for a in [
            &mut self.observed_angle,
            &mut self.measured_position,
            &mut self.force,
            &mut self.angle_estimate,
            &mut self.force_estimate,
            &mut self.estimated_cart_position,
            &mut self.estimated_cart_velocity,
            &mut self.estimated_angle,
            &mut self.estimated_angular_velocity,
            &mut self.estimator_ess,
        ] {
            a.resize(n, f64::NAN);
        }
        self.end_reason = Some(reason);
    }
}

/// What a control step records beside its state.
#[derive(Debug, Clone, Copy)]
pub(super) struct ControlRow {
    /// `[p̃, φ̃]`.
    pub measurement: [f64; 2],
    pub force: f64,
    /// The pf law's φ̂ and f̂.
    pub angle_estimate: f64,
    pub force_estimate: f64,
    /// The estimator's `x̂` and ESS.
    pub state_estimate: State,
    pub estimator_ess: f64,
}

impl ControlRow {
    /// The row of the step the episode ended at: nothing measured or applied.
    pub const NONE: Self = Self {
        measurement: [f64::NAN; 2],
        force: f64::NAN,
        angle_estimate: f64::NAN,
        force_estimate: f64::NAN,
        state_estimate: [f64::NAN; 4],
        estimator_ess: f64::NAN,
    };
}

/// The sum of |x_{k+1} − x_k|, leaving out non-finite terms.
pub fn path_length(x: &[f64]) -> f64 {
    x.windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .filter(|d| d.is_finite())
        .sum()
}

/// The largest |x_k| among the finite values (0 if none).
pub fn max_abs(x: &[f64]) -> f64 {
    x.iter()
        .map(|v| v.abs())
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max)
}
