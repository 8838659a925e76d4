//! Controllers of the cart-pole, behind one [`Controller`] trait:
//!
//! * [`eom`]: control with the equation of motion, eqs (5)-(6) of section V-C;
//! * [`pf`]: control by the likelihood-sharing filter, eqs (7)-(9) of
//!   section V-D;
//! * [`lqr`]: a full-state linear-quadratic regulator, the textbook baseline;
//! * [`Zero`]: no force at all.
//!
//! [`estimate`] holds the state estimators an output-feedback LQR reads.
//!
//! The paper leaves several readings of eqs (6) and (9) open. Each one is a
//! [`LawOptions`] field, so that the literal law and every variant run side by
//! side; docs/interpretation.md measures them.

pub mod eom;
pub mod estimate;
pub mod lqr;
pub mod pf;

pub use eom::EomController;
pub use estimate::{Estimator, KalmanConfig, KalmanEstimator, ParticleConfig, ParticleEstimator};
pub use lqr::LqrController;
pub use pf::{PfConfig, PfController};

use crate::check::check_positive;
use crate::check::Check;
use crate::named::named_enum;
use crate::plant::{CartPoleParams, State, P, PHI};
use crate::Result;

/// What a controller is given at each control step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// The sensor's reading of φ, rad (noisy when the sensor is).
    pub angle: f64,
    /// The position sensor's reading of p, m (noisy when it is): with
    /// `angle`, the measurement `y = [p̃, φ̃]`.
    pub position: f64,
    /// The plant's true state `[p, ṗ, φ, φ̇]`, or with an estimator in the
    /// loop its estimate `x̂`. Only the parts that a law's specification names
    /// may be read: eq (6) reads p and φ̇, eq (9) reads p, the LQR reads
    /// everything.
    pub state: State,
}

/// A control law: one force per control step.
pub trait Controller {
    /// The horizontal force on the cart, N (+x positive), for `observation`.
    /// It may be non-finite if the law breaks down; the episode then ends.
    fn force(&mut self, observation: &Observation) -> f64;

    /// The filter's estimate of the (observed) angle at the last step, rad; NaN
    /// for a controller without a filter.
    fn angle_estimate(&self) -> f64 {
        f64::NAN
    }

    /// The filter's estimate of the hidden force set f̂ at the last step (before
    /// the sign and gain of eq (9)); NaN for a controller without a filter.
    fn force_estimate(&self) -> f64 {
        f64::NAN
    }
}

/// The law that always answers 0 N: the uncontrolled pendulum.
#[derive(Debug, Clone, Copy, Default)]
pub struct Zero;

impl Controller for Zero {
    fn force(&mut self, _: &Observation) -> f64 {
        0.0
    }
}

named_enum! {
    /// What `p` means in the case switches of eqs (6) and (9).
    pub enum PositionSignal ("position signal") {
        /// The cart's position: section V-A defines p as the cart's "moving
        /// distance".
        Cart = "cart",
        /// The horizontal offset `l·sin φ` of the pole's centre of mass from the
        /// pivot: what Figs 7, 9, 11, 16 and 19 plot as the pendulum's
        /// "position", and the only reading under which eq (9)'s switch follows
        /// "the direction of deflection of the inverted pendulum" (V-D).
        PoleOffset = "pole_offset",
    }
}

named_enum! {
    /// Which angle a law is fed: eq (6)'s φ and the filter's observation of eq (7).
    pub enum AngleInput ("angle input") {
        /// φ itself, signed.
        Signed = "signed",
        /// |φ|: eq (7)'s initial range is non-negative, Figs 6, 8 and 12 plot
        /// absolute values, and V-B leans on the symmetry about upright, the
        /// sign coming from the case switch.
        Abs = "abs",
    }
}

named_enum! {
    /// How the paper's f maps onto our force (positive pushes the cart to +x).
    pub enum ForceSign ("force sign") {
        /// Our force is the paper's f. Eq (3) itself uses our convention: its
        /// `-f cos φ` term makes a positive f tilt the pole toward -x.
        AsWritten = "as_written",
        /// Our force is minus the paper's f: the reading under which eqs (6)
        /// and (9) push the cart under the lean.
        Flipped = "flipped",
    }
}

impl ForceSign {
    /// +1 or -1.
    pub fn factor(self) -> f64 {
        match self {
            ForceSign::AsWritten => 1.0,
            ForceSign::Flipped => -1.0,
        }
    }
}

/// The readings of eqs (6) and (9) that the paper leaves open, and the force
/// limit. [`Default`] is the reading docs/interpretation.md argues for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawOptions {
    /// p in eqs (6) and (9). Default [`PositionSignal::PoleOffset`].
    pub position: PositionSignal,
    /// The angle fed to f1 in eq (6) and to the filter in eq (7). Default
    /// [`AngleInput::Abs`].
    pub angle_input: AngleInput,
    /// The paper's f against ours. Default [`ForceSign::AsWritten`], the literal law.
    pub force_sign: ForceSign,
    /// A factor on eq (6)'s output (f1's unit in N). Default 1: f1 in newtons.
    pub force_scale: f64,
    /// The largest |force| the actuator gives, N; larger forces are clipped.
    /// Default infinite: the paper states no limit.
    pub force_limit: f64,
}

impl Default for LawOptions {
    fn default() -> Self {
        Self {
            position: PositionSignal::PoleOffset,
            angle_input: AngleInput::Abs,
            force_sign: ForceSign::AsWritten,
            force_scale: 1.0,
            force_limit: f64::INFINITY,
        }
    }
}

impl LawOptions {
    /// The rule of the factor on eq (6)'s output.
    pub const FORCE_SCALE: Check = Check::Finite;
    /// The rule of a force limit, N (an infinite limit is none).
    pub const FORCE_LIMIT: Check = Check::Positive;

    /// Validates the numeric fields.
    pub fn validate(&self) -> Result<()> {
        Self::FORCE_SCALE.float("force_scale", self.force_scale)?;
        if self.force_limit != f64::INFINITY {
            Self::FORCE_LIMIT.float("force_limit", self.force_limit)?;
        }
        Ok(())
    }

    /// The p of the case switches, from the true state.
    pub fn position_of(&self, params: &CartPoleParams, state: &State) -> f64 {
        match self.position {
            PositionSignal::Cart => state[P],
            PositionSignal::PoleOffset => params.pole_offset(state[PHI]),
        }
    }

    /// The angle a law is fed, from the sensor's reading.
    pub fn angle_of(&self, sensed: f64) -> f64 {
        match self.angle_input {
            AngleInput::Signed => sensed,
            AngleInput::Abs => sensed.abs(),
        }
    }

    /// The paper's f as our force: sign, then clipping to the force limit.
    pub fn applied(&self, paper_force: f64) -> f64 {
        (self.force_sign.factor() * paper_force).clamp(-self.force_limit, self.force_limit)
    }
}

/// Clips `force` to `[-limit, limit]` (used by laws that have no paper sign).
pub fn clip(force: f64, limit: f64) -> f64 {
    force.clamp(-limit, limit)
}

/// Checks a positive gain, naming it.
pub(crate) fn check_gain(argument: &str, value: f64) -> Result<f64> {
    check_positive(argument, value)
}
