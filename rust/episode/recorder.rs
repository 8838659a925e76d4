//! [`Episode`]: the record of one closed-loop run, as a struct of arrays.

use super::kinds::EndReason;
use crate::plant::{BodyPose, State, P, PHI, PHI_DOT, P_DOT};

/// A recorded episode, as a struct of arrays: row k is control step k at
/// `time[k] = k·dt`. The last row is the state the episode ended in, with NaN
/// force, observation and estimates.
#[derive(Debug, Clone, PartialEq, Default)]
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
    /// Cart-debris collider pairs in contact during the step that led to row k.
    pub debris_contacts: Vec<u32>,
    /// Why the episode ended.
    pub end_reason: Option<EndReason>,
    /// The times (s) of the recorded frames
    /// ([`Scenario::pose_every`](super::Scenario::pose_every)).
    pub pose_time: Vec<f64>,
    /// The frames: for each time of `pose_time`, every body's pose (cart,
    /// pole, then the debris), concatenated.
    pub poses: Vec<BodyPose>,
}

impl Episode {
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
        let ok = room(&mut self.time, 1).is_ok()
            && room(&mut self.cart_position, 1).is_ok()
            && room(&mut self.cart_velocity, 1).is_ok()
            && room(&mut self.angle, 1).is_ok()
            && room(&mut self.angular_velocity, 1).is_ok()
            && room(&mut self.observed_angle, 1).is_ok()
            && room(&mut self.force, 1).is_ok()
            && room(&mut self.angle_estimate, 1).is_ok()
            && room(&mut self.force_estimate, 1).is_ok()
            && room(&mut self.debris_contacts, 1).is_ok()
            && room(&mut self.pose_time, usize::from(frame > 0)).is_ok()
            && room(&mut self.poses, frame).is_ok();
        if ok {
            Ok(())
        } else {
            Err(crate::Error::invalid(
                "duration",
                format!(
                    "the recording of {} rows needs more memory than can be allocated",
                    self.time.len() + 1
                ),
            ))
        }
    }

    pub(super) fn push_state(&mut self, t: f64, s: &State, contacts: usize) {
        self.time.push(t);
        self.cart_position.push(s[P]);
        self.cart_velocity.push(s[P_DOT]);
        self.angle.push(s[PHI]);
        self.angular_velocity.push(s[PHI_DOT]);
        self.debris_contacts
            .push(u32::try_from(contacts).unwrap_or(u32::MAX));
    }

    pub(super) fn push_control(&mut self, observed: f64, force: f64, phi_hat: f64, f_hat: f64) {
        self.observed_angle.push(observed);
        self.force.push(force);
        self.angle_estimate.push(phi_hat);
        self.force_estimate.push(f_hat);
    }

    /// Squares the rows after a run that may have stopped between a state and
    /// its control (an engine panic): the missing controls are NaN.
    pub(super) fn finish(&mut self, reason: EndReason) {
        let n = self.time.len();
        self.observed_angle.resize(n, f64::NAN);
        self.force.resize(n, f64::NAN);
        self.angle_estimate.resize(n, f64::NAN);
        self.force_estimate.resize(n, f64::NAN);
        self.end_reason = Some(reason);
    }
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
