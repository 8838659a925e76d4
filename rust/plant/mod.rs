//! The cart-pole plant of section V, in two forms behind one [`Plant`] trait:
//!
//! * [`analytic`]: eqs (3)-(4) integrated by Euler, semi-implicit Euler or RK4;
//! * [`world`]: a rapier2d rigid-body world (the paper used PhysX) in which the
//!   cart can run over seeded [`debris`].
//!
//! Conventions shared by both (DESIGN.md): SI units; the state is
//! `[p, ṗ, φ, φ̇]`, cart position (m) and velocity (m/s), pole angle from
//! upright (rad) and its rate (rad/s); φ > 0 leans toward +x; a positive force
//! pushes the cart toward +x, so in eq (3) it gives a negative φ̈. `l` is the
//! pivot-to-centre-of-mass distance, half the rod.

pub mod analytic;
pub mod body;
pub mod debris;
pub mod endless;
pub mod preset;
pub mod sensor;
pub mod world;

pub use analytic::{CartPole, Integrator};
pub use body::{BodyKind, BodyPose};
pub use debris::{DebrisConfig, DebrisLayout, MAX_DEBRIS};
pub use preset::WorldPreset;
pub use sensor::Sensor;
pub use world::{skid_keep_out, CartCcd, World, WorldBuilder};

use crate::check::Check;
use crate::Result;

/// The plant state `[p, ṗ, φ, φ̇]` in m, m/s, rad, rad/s.
pub type State = [f64; 4];

/// Index of the cart position p in a [`State`].
pub const P: usize = 0;
/// Index of the cart velocity ṗ in a [`State`].
pub const P_DOT: usize = 1;
/// Index of the pole angle φ in a [`State`].
pub const PHI: usize = 2;
/// Index of the pole rate φ̇ in a [`State`].
pub const PHI_DOT: usize = 3;

/// The rule of the pole's initial angle φ(0), rad: below the horizontal, as
/// both plants and every law assume.
pub const INITIAL_ANGLE: Check = Check::AbsBelow(std::f64::consts::FRAC_PI_2);

/// What the cart did to the debris during one control step.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DebrisTouch {
    /// The most cart-debris collider pairs in active contact at the end of
    /// any rapier substep.
    pub contacts: usize,
    /// The deepest overlap of a cart collider with a piece at the end of any
    /// substep, m: how far a skid sank into a piece.
    pub penetration: f64,
    /// The times a skid crossed a piece lying within its reach (the skid's
    /// bottom below the piece's top): the piece's centre passed from one
    /// side of the skid's centre to the other.
    pub crossings: usize,
    /// Of those crossings, the ones with no contact between the skid and the
    /// piece since the skid last crossed it (or since the piece entered the
    /// simulation): a piece that passed through the skid, tunnelled. A contact
    /// is an overlap or any of rapier's solver contacts, speculative ones too
    /// (up to the contact prediction ahead, 20 mm under "rapier"), so a skid
    /// that passes a piece and leaves a predicted contact behind counts as
    /// touching it: the count is a lower bound of the tunnels.
    pub tunnelled: usize,
}

/// A cart-pole that a controller can push: the analytic model or the rapier world.
pub trait Plant {
    /// The current state `[p, ṗ, φ, φ̇]`.
    fn state(&self) -> State;

    /// Holds the horizontal force `force` (N, +x positive) on the cart for `dt`
    /// seconds and advances the plant. The caller passes a finite force and a
    /// positive, finite `dt`.
    fn step(&mut self, force: f64, dt: f64);

    /// What the cart did to the debris during the last step (all zero for a
    /// plant without debris).
    fn debris_touch(&self) -> DebrisTouch {
        DebrisTouch::default()
    }

    /// The number of debris pieces touching the cart during the last step.
    fn debris_contacts(&self) -> usize {
        self.debris_touch().contacts
    }

    /// The physical parameters.
    fn params(&self) -> &CartPoleParams;

    /// How many bodies [`Self::poses`] returns: the cart and the pole, then
    /// any debris.
    fn bodies(&self) -> usize {
        2
    }

    /// Every body's pose, for drawing a frame: the cart, the pole, then any
    /// debris. The default draws the world's cart and pole geometry at the
    /// current state, level on the ground, so both plants draw alike.
    fn poses(&self) -> Vec<BodyPose> {
        let s = self.state();
        let l = self.params().pole_half_length;
        let pivot_y = body::CART_REST_HEIGHT + body::CART_HALF_HEIGHT;
        vec![
            BodyPose {
                kind: BodyKind::Cart,
                x: s[P],
                y: body::CART_REST_HEIGHT,
                angle: 0.0,
                half_width: body::CART_HALF_WIDTH,
                half_height: body::CART_HALF_HEIGHT,
            },
            BodyPose {
                kind: BodyKind::Pole,
                x: s[P] + l * s[PHI].sin(),
                y: pivot_y + l * s[PHI].cos(),
                angle: -s[PHI],
                half_width: body::POLE_HALF_WIDTH,
                half_height: l,
            },
        ]
    }
}

/// The physical parameters of the cart-pole. [`Default`] gives section V-A's values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CartPoleParams {
    /// l, pivot to the pole's centre of mass, m; the rod is 2l long. Default 0.5.
    pub pole_half_length: f64,
    /// m, the pole's mass, kg. Default 0.3.
    pub pole_mass: f64,
    /// m_c, the cart's mass, kg. Default 3.0.
    pub cart_mass: f64,
    /// g, m/s². Default 9.8.
    pub gravity: f64,
    /// Viscous damping torque of the hinge, N·m·s/rad (torque `-b_h φ̇` on the
    /// pole). Default 0: eqs (3)-(4) have none.
    pub hinge_damping: f64,
    /// Viscous damping force on the cart, N·s/m (force `-b_c ṗ`). Default 0.
    pub cart_damping: f64,
}

impl Default for CartPoleParams {
    fn default() -> Self {
        Self {
            pole_half_length: 0.5,
            pole_mass: 0.3,
            cart_mass: 3.0,
            gravity: 9.8,
            hinge_damping: 0.0,
            cart_damping: 0.0,
        }
    }
}

impl CartPoleParams {
    /// l's rule.
    pub const POLE_HALF_LENGTH: Check = Check::Positive;
    /// m's rule.
    pub const POLE_MASS: Check = Check::Positive;
    /// m_c's rule.
    pub const CART_MASS: Check = Check::Positive;
    /// g's rule.
    pub const GRAVITY: Check = Check::Positive;
    /// b_h's rule.
    pub const HINGE_DAMPING: Check = Check::NonNegative;
    /// b_c's rule.
    pub const CART_DAMPING: Check = Check::NonNegative;

    /// Validates every field by its rule, naming the one at fault.
    pub fn validate(&self) -> Result<()> {
        Self::POLE_HALF_LENGTH.float("pole_half_length", self.pole_half_length)?;
        Self::POLE_MASS.float("pole_mass", self.pole_mass)?;
        Self::CART_MASS.float("cart_mass", self.cart_mass)?;
        Self::GRAVITY.float("gravity", self.gravity)?;
        Self::HINGE_DAMPING.float("hinge_damping", self.hinge_damping)?;
        Self::CART_DAMPING.float("cart_damping", self.cart_damping)?;
        Ok(())
    }

    /// m + m_c, kg.
    pub fn total_mass(&self) -> f64 {
        self.pole_mass + self.cart_mass
    }

    /// The horizontal offset of the pole's centre of mass from the pivot, `l·sin φ`
    /// (m): the quantity the paper's Figs 7, 9, 11, 16 and 19 plot as "position".
    pub fn pole_offset(&self, phi: f64) -> f64 {
        self.pole_half_length * phi.sin()
    }

    /// The total mechanical energy (J) of `state` with the cart's rest height as
    /// the zero of potential energy: conserved by the frictionless, unforced plant.
    pub fn energy(&self, state: &State) -> f64 {
        let (m, mc, l, g) = (
            self.pole_mass,
            self.cart_mass,
            self.pole_half_length,
            self.gravity,
        );
        let (pd, phi, w) = (state[P_DOT], state[PHI], state[PHI_DOT]);
        // Centre-of-mass velocity of the pole: (ṗ + l φ̇ cos φ, -l φ̇ sin φ).
        let vx = pd + l * w * phi.cos();
        let vy = -l * w * phi.sin();
        let pole_inertia = m * l * l / 3.0;
        0.5 * mc * pd * pd
            + 0.5 * m * (vx * vx + vy * vy)
            + 0.5 * pole_inertia * w * w
            + m * g * l * phi.cos()
    }
}
