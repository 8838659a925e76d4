//! The world's bodies as data: the cart's and the pole's geometry, a body's
//! pose for drawing, and a debris piece, with the one function that makes a
//! piece a rapier body. Both debris layouts use it: the patch at the start
//! (`world.rs`), the endless field whenever a piece enters its window
//! (`endless.rs`).

use rapier2d_f64::prelude::*;

use crate::named::named_enum;

/// Half-width of the cart's body, m.
pub const CART_HALF_WIDTH: f64 = 0.2;
/// Half-height of the cart's body, m.
pub const CART_HALF_HEIGHT: f64 = 0.075;
/// Radius of the cart's two skids, m.
pub const SKID_RADIUS: f64 = 0.05;
/// Horizontal distance of each skid's centre from the cart's centre, m.
pub const SKID_OFFSET: f64 = 0.15;
/// Half-width of the pole's collider (it is drawn and collides as a 2 cm wide
/// rod; its inertia is a thin rod's), m.
pub const POLE_HALF_WIDTH: f64 = 0.01;
/// Height of the cart's centre of mass above the ground at rest, m.
pub const CART_REST_HEIGHT: f64 = CART_HALF_HEIGHT + SKID_RADIUS;

/// The user data of the cart's colliders.
pub(crate) const TAG_CART: u128 = 1;
/// The user data of every debris collider.
pub(crate) const TAG_DEBRIS: u128 = 3;

named_enum! {
    /// Which body a [`BodyPose`] is.
    pub enum BodyKind ("body kind") {
        /// The cart (a box; its skids hang below it).
        Cart = "cart",
        /// The pole.
        Pole = "pole",
        /// A debris piece.
        Debris = "debris",
    }
}

/// Where a body is, for drawing a frame: its centre (m), its counter-clockwise
/// rotation (rad, rapier's convention) and the half-extents of its box (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyPose {
    /// The body.
    pub kind: BodyKind,
    /// Centre x, m.
    pub x: f64,
    /// Centre y, m (the ground's top is y = 0).
    pub y: f64,
    /// Counter-clockwise rotation, rad.
    pub angle: f64,
    /// Half-width of the body's box, m.
    pub half_width: f64,
    /// Half-height of the body's box, m.
    pub half_height: f64,
}

/// One debris piece's full state: its centre (m), rotation (rad), velocity
/// (m/s) and angular velocity (rad/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Piece {
    pub x: f64,
    pub y: f64,
    pub angle: f64,
    pub vx: f64,
    pub vy: f64,
    pub w: f64,
}

impl Piece {
    /// A live body's full state.
    pub fn of(b: &RigidBody) -> Self {
        let (t, v) = (b.translation(), b.linvel());
        Piece {
            x: t.x,
            y: t.y,
            angle: b.rotation().angle(),
            vx: v.x,
            vy: v.y,
            w: b.angvel(),
        }
    }

    /// A piece of side `side` resting level on the ground, centred at `x`.
    pub fn at_rest(x: f64, side: f64) -> Self {
        Piece {
            x,
            y: 0.5 * side,
            angle: 0.0,
            vx: 0.0,
            vy: 0.0,
            w: 0.0,
        }
    }

    /// Its pose, for a frame.
    pub fn pose(&self, side: f64) -> BodyPose {
        let half = 0.5 * side;
        BodyPose {
            kind: BodyKind::Debris,
            x: self.x,
            y: self.y,
            angle: self.angle,
            half_width: half,
            half_height: half,
        }
    }
}

/// How a piece's body is built: what every piece of a world shares.
#[derive(Debug, Clone, Copy)]
pub struct PieceBody {
    /// Side of the square, m.
    pub side: f64,
    /// Areal density, kg/m².
    pub density: f64,
    /// Friction coefficient.
    pub friction: f64,
    /// Linear damping, 1/s.
    pub linear_damping: f64,
    /// Angular damping, 1/s.
    pub angular_damping: f64,
}

impl PieceBody {
    /// Makes `piece` a dynamic body with its square collider (tagged
    /// [`TAG_DEBRIS`]); `label` is the body's user data (a patch numbers its
    /// pieces in layout order).
    ///
    /// Not `.sleeping(true)`: a sleeping piece is woken one step late and a
    /// 3 m/s skid passes through it (see tests/world_debris.rs), though sleep
    /// is 40 % faster with 200 pieces.
    pub(crate) fn insert(
        &self,
        physics: &mut PhysicsWorld,
        piece: &Piece,
        label: u128,
    ) -> RigidBodyHandle {
        let half = 0.5 * self.side;
        let h = physics.insert_body(
            RigidBodyBuilder::dynamic()
                .translation(Vector::new(piece.x, piece.y))
                .rotation(piece.angle)
                .linvel(Vector::new(piece.vx, piece.vy))
                .angvel(piece.w)
                .linear_damping(self.linear_damping)
                .angular_damping(self.angular_damping)
                .user_data(label),
        );
        physics.insert_collider(
            ColliderBuilder::cuboid(half, half)
                .density(self.density)
                .friction(self.friction)
                .user_data(TAG_DEBRIS),
            Some(h),
        );
        h
    }
}
