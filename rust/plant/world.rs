//! The rigid-body world: a cart-pole on a ground strewn with debris, simulated by
//! rapier2d (f64). It stands in for the paper's PhysX scene (Figs 3-4, 13-14).
//!
//! # Bodies
//!
//! * **Ground**: a fixed half-space whose top face is `y = 0`, so the cart
//!   never runs off it however far it drives; the episode decides where the
//!   track ends.
//! * **Cart**: a *sliding box* of `cart_mass` kg, a 0.4 m × 0.15 m body with two
//!   round skids (discs of radius 5 cm, [`SKID_RADIUS`], centred on its bottom
//!   face 0.3 m apart, [`SKID_OFFSET`] either side of its centre). The skids
//!   make the cart ride up and over debris instead of shoving it like a plough
//!   blade. No wheels: wheels on revolute joints add rotational inertia
//!   (`I/r²` of extra apparent mass) and need ground friction to roll, and either
//!   would break the debris-free match with eqs (3)-(4), which have a frictionless,
//!   massless track. The cart may pitch and lift: that is how debris disturbs it.
//! * **Pole**: a uniform rod of `pole_mass` kg and length `2l`, with its mass
//!   properties set exactly (`I = m (2l)²/12` about its centre, as eq (3)
//!   assumes), on a revolute joint at the middle of the cart's top face. Hinge
//!   damping, when positive, is a force-based joint motor with target speed 0,
//!   giving the torque `-b_h` times the pole's rate relative to the cart.
//!   Cart-pole contacts are off; the pole can still hit the ground and debris.
//! * **Debris**: [`DebrisConfig`] squares resting on the ground, laid out by a
//!   seeded stream; none starts under a skid. A patch's pieces are all bodies
//!   from the start; an endless field's are bodies only while they are in a
//!   window around the cart ([`super::endless`]).
//!
//! # Presets
//!
//! [`WorldPreset`] picks the engine settings (solver iterations, allowed
//! penetration, contact prediction, damping, an angular-velocity limit and the
//! default frictions): "rapier", this crate's tuning and the default, or the
//! defaults of PhysX 2.8 or 3.x ([`super::preset`]).
//!
//! # Friction
//!
//! The cart's colliders use friction `cart_friction` (default 0) with rapier's
//! `Min` combine rule, which outranks the others' `Average`: the cart's friction
//! against anything is `min(cart_friction, other)`, so the default cart is
//! frictionless against the ground and the debris, as eqs (3)-(4) assume. The
//! ground has `ground_friction` and the debris `friction` (by default the
//! preset's: 0.8 under "rapier", 0.5 under the PhysX presets); a piece grips
//! the ground with their average. Restitution is 0 throughout.
//!
//! # Stepping
//!
//! [`Plant::step`] holds the force for the control period `dt` and takes
//! `substeps` rapier steps of `dt / substeps` (default the preset's: 4 under
//! "rapier", 5 ms at dt = 20 ms, and 8 under the PhysX presets: the cheapest
//! steps docs/convergence.md calls converged).
//! Rapier keeps user forces until they are reset, so each substep resets them
//! and adds `force - b_c ṗ` at the cart's centre of mass, horizontally.
//!
//! Rapier's default allowed penetration is 5 mm (0.005 × its length unit of 1 m),
//! as large as the smallest debris: a skid would sink through a 5 mm piece instead
//! of climbing it. The "rapier" preset sets it to 0.1 mm, and contacts are
//! predicted 2 cm ahead (rapier's default), four times the 5 mm a skid moves in
//! one substep at 1 m/s. The "physx2" preset allows PhysX 2's 25 mm skin. The integration test `world_debris.rs` checks the result: driving the
//! cart at 1.5 m/s over one 5 mm piece lifts it by about the piece's side.
//!
//! # Angles
//!
//! φ is the pole's angle from the world vertical, not from the cart (they differ
//! while the cart pitches): `φ = -θ`, with θ rapier's counter-clockwise rotation.

use std::collections::HashMap;

use crate::named::named_enum;
use rapier2d_f64::parry::query::contact;
use rapier2d_f64::prelude::*;

pub use super::body::{
    BodyKind, BodyPose, CART_HALF_HEIGHT, CART_HALF_WIDTH, CART_REST_HEIGHT, POLE_HALF_WIDTH,
    SKID_OFFSET, SKID_RADIUS,
};
use super::body::{Piece, PieceBody, TAG_CART, TAG_DEBRIS};
use super::debris::{DebrisConfig, DebrisLayout};
use super::endless::DebrisField;
use super::preset::{PresetSettings, WorldPreset};
use super::{CartPoleParams, DebrisTouch, Plant, State, INITIAL_ANGLE, PHI, PHI_DOT, P_DOT};
use crate::check::Check;
use crate::plant::analytic::check_state;
use crate::{rng, Result};

/// Builds a [`World`]. Every setter states its unit and default; [`Self::build`]
/// validates everything at once.
///
/// ```
/// # use pfpendulum::plant::WorldBuilder;
/// let world = WorldBuilder::new().debris(22, 0.005).seed(7).build()?;
/// # Ok::<(), pfpendulum::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
#[must_use]
pub struct WorldBuilder {
    params: CartPoleParams,
    debris: DebrisConfig,
    preset: WorldPreset,
    cart_friction: f64,
    ground_friction: Option<f64>,
    substeps: Option<usize>,
    solver_iterations: Option<usize>,
    initial_state: State,
    seed: u64,
    soft_ccd: f64,
    ccd: CartCcd,
}

impl Default for WorldBuilder {
    fn default() -> Self {
        Self::new()
    }
}

impl WorldBuilder {
    /// The cart's friction coefficient's rule.
    pub const CART_FRICTION: Check = Check::NonNegative;
    /// The ground's friction coefficient's rule (None: the preset's).
    pub const GROUND_FRICTION: Check = Check::NonNegative;
    /// Rapier steps per control step: at least one (a Scenario bounds the
    /// episode's cost further, with its own MAX_SUBSTEPS).
    pub const SUBSTEPS: Check = Check::Count(1, usize::MAX);
    /// Rapier's solver iterations (None: the preset's): at least one (a
    /// Scenario bounds them further, with MAX_SOLVER_ITERATIONS).
    pub const SOLVER_ITERATIONS: Check = Check::Count(1, usize::MAX);

    /// The paper's cart-pole (section V-A), no debris, upright and at rest.
    pub fn new() -> Self {
        Self {
            params: CartPoleParams::default(),
            debris: DebrisConfig::default(),
            preset: WorldPreset::Rapier,
            cart_friction: 0.0,
            ground_friction: None,
            substeps: None,
            solver_iterations: None,
            initial_state: [0.0; 4],
            seed: 0,
            soft_ccd: 0.0,
            ccd: CartCcd::Off,
        }
    }

    /// All physical parameters at once. Default [`CartPoleParams::default`].
    pub fn params(mut self, params: CartPoleParams) -> Self {
        self.params = params;
        self
    }

    /// l, pivot to the pole's centre of mass, m (the rod is 2l). Default 0.5.
    pub fn pole_half_length(mut self, metres: f64) -> Self {
        self.params.pole_half_length = metres;
        self
    }

    /// The pole's mass, kg. Default 0.3.
    pub fn pole_mass(mut self, kg: f64) -> Self {
        self.params.pole_mass = kg;
        self
    }

    /// The cart's mass, kg. Default 3.0.
    pub fn cart_mass(mut self, kg: f64) -> Self {
        self.params.cart_mass = kg;
        self
    }

    /// Gravity, m/s² (downward). Default 9.8.
    pub fn gravity(mut self, m_per_s2: f64) -> Self {
        self.params.gravity = m_per_s2;
        self
    }

    /// Viscous hinge damping, N·m·s/rad. Default 0.
    pub fn hinge_damping(mut self, n_m_s: f64) -> Self {
        self.params.hinge_damping = n_m_s;
        self
    }

    /// Viscous damping of the cart's horizontal motion, N·s/m. Default 0.
    pub fn cart_damping(mut self, n_s_per_m: f64) -> Self {
        self.params.cart_damping = n_s_per_m;
        self
    }

    /// `count` debris squares of side `side_m` metres. Default none, 5 mm.
    pub fn debris(mut self, count: usize, side_m: f64) -> Self {
        self.debris.count = count;
        self.debris.side = side_m;
        self
    }

    /// The whole debris configuration. Default [`DebrisConfig::default`].
    pub fn debris_config(mut self, config: DebrisConfig) -> Self {
        self.debris = config;
        self
    }

    /// The x interval the debris lies in, m. Default (-1, 1).
    pub fn debris_spread(mut self, low_m: f64, high_m: f64) -> Self {
        self.debris.spread = (low_m, high_m);
        self
    }

    /// The debris' areal density, kg/m². Default 1000.
    pub fn debris_density(mut self, kg_per_m2: f64) -> Self {
        self.debris.density = kg_per_m2;
        self
    }

    /// The debris' friction coefficient. Default the preset's (0.8 under
    /// "rapier").
    pub fn debris_friction(mut self, mu: f64) -> Self {
        self.debris.friction = Some(mu);
        self
    }

    /// The debris layout. Default [`DebrisLayout::Patch`].
    pub fn debris_layout(mut self, layout: DebrisLayout) -> Self {
        self.debris.layout = layout;
        self
    }

    /// The endless field's pieces per metre. Default 11.
    pub fn debris_per_metre(mut self, per_metre: f64) -> Self {
        self.debris.per_metre = per_metre;
        self
    }

    /// Whose engine defaults the world takes. Default [`WorldPreset::Rapier`].
    pub fn preset(mut self, preset: WorldPreset) -> Self {
        self.preset = preset;
        self
    }

    /// The cart's friction coefficient against everything (min rule). Default 0.
    pub fn cart_friction(mut self, mu: f64) -> Self {
        self.cart_friction = mu;
        self
    }

    /// The ground's friction coefficient. Default the preset's (0.8 under
    /// "rapier").
    pub fn ground_friction(mut self, mu: f64) -> Self {
        self.ground_friction = Some(mu);
        self
    }

    /// Rapier steps per control step (>= 1). Default the preset's (4 under
    /// "rapier", 8 under the PhysX presets: docs/convergence.md).
    pub fn substeps(mut self, n: usize) -> Self {
        self.substeps = Some(n);
        self
    }

    /// Rapier's solver iterations per step (>= 1). Default the preset's: 8
    /// under "rapier" (rapier's own is 4; the light debris under a heavy cart
    /// needs more), 4 under the PhysX presets.
    pub fn solver_iterations(mut self, n: usize) -> Self {
        self.solver_iterations = Some(n);
        self
    }

    /// The initial state `[p, ṗ, φ, φ̇]` (m, m/s, rad, rad/s), |φ| < π/2.
    /// Default upright at rest at the origin.
    pub fn initial_state(mut self, state: State) -> Self {
        self.initial_state = state;
        self
    }

    /// Rapier's soft-CCD prediction distance for the cart, m (0 turns it off).
    /// Default 0.
    pub fn soft_ccd(mut self, metres: f64) -> Self {
        self.soft_ccd = metres;
        self
    }

    /// Rapier's continuous collision detection on the cart ([`CartCcd`]).
    /// Default off (docs/convergence.md measures what each kind changes and
    /// costs).
    pub fn ccd(mut self, ccd: CartCcd) -> Self {
        self.ccd = ccd;
        self
    }

    /// The seed of the debris layout. Default 0.
    pub fn seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// Validates the settings and builds the world.
    pub fn build(self) -> Result<World> {
        self.params.validate()?;
        self.debris.validate()?;
        Self::CART_FRICTION.float("cart_friction", self.cart_friction)?;
        Self::GROUND_FRICTION.optional("ground_friction", self.ground_friction)?;
        if let Some(n) = self.substeps {
            Self::SUBSTEPS.count("substeps", n)?;
        }
        if let Some(n) = self.solver_iterations {
            Self::SOLVER_ITERATIONS.count("solver_iterations", n)?;
        }
        check_state("initial_state", &self.initial_state)?;
        INITIAL_ANGLE.float("initial_angle", self.initial_state[PHI])?;
        World::new(self)
    }
}

/// Where the skids rest at the start with the cart at `x0`: the x intervals
/// that no piece of side `side` may start in (a skid touches a piece whose
/// centre is within sqrt(2 R s) + s/2 of the skid's centre; a full side is kept).
pub fn skid_keep_out(side: f64, x0: f64) -> [(f64, f64); 2] {
    let reach = (2.0 * SKID_RADIUS * side).sqrt() + side;
    [
        (x0 - SKID_OFFSET - reach, x0 - SKID_OFFSET + reach),
        (x0 + SKID_OFFSET - reach, x0 + SKID_OFFSET + reach),
    ]
}

named_enum! {
    /// Rapier's continuous collision detection (CCD) on the cart, against a
    /// piece passing through a skid between two rapier steps.
    #[derive(Default)]
    pub enum CartCcd ("cart CCD") {
        /// None: contacts are predicted the preset's distance ahead (20 mm
        /// under "rapier"), however far the cart moves in a step.
        #[default]
        Off = "off",
        /// Soft CCD: contacts predicted as far ahead as the cart moves in a
        /// rapier step (|v| h, up to [`SOFT_CCD_REACH`]), which the solver
        /// keeps from closing (speculative contacts).
        Soft = "soft",
        /// Rapier's swept CCD: the cart's colliders are cast along each step
        /// and stopped at the first time of impact.
        Full = "full",
    }
}

/// The farthest ahead soft CCD predicts the cart's contacts, m: 1 m, what the
/// cart covers in a 10 ms step at 100 m/s.
pub const SOFT_CCD_REACH: f64 = 1.0;

/// The rapier2d cart-pole world. Build it with [`WorldBuilder`].
pub struct World {
    physics: PhysicsWorld,
    params: CartPoleParams,
    substeps: usize,
    cart: RigidBodyHandle,
    pole: RigidBodyHandle,
    cart_colliders: [ColliderHandle; 3],
    /// The patch's pieces (empty for an endless field).
    debris: Vec<RigidBodyHandle>,
    /// The endless field (None for a patch).
    field: Option<DebrisField>,
    debris_side: f64,
    max_angular_velocity: Option<f64>,
    touch: DebrisTouch,
    /// Each live piece's side of each skid after the last substep.
    sides: HashMap<RigidBodyHandle, [SkidSide; 2]>,
    /// The map of the substep before, kept for its allocation.
    sides_spare: HashMap<RigidBodyHandle, [SkidSide; 2]>,
}

impl std::fmt::Debug for World {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("World")
            .field("params", &self.params)
            .field("substeps", &self.substeps)
            .field("debris", &self.debris_count())
            .field("state", &self.state())
            .finish()
    }
}

impl World {
    /// Builds the world in the order rapier's handles (and so every bit of a
    /// run) depend on: the ground, the cart, the pole and its hinge, the debris.
    fn new(b: WorldBuilder) -> Result<Self> {
        let preset = b.preset.settings();
        let mut physics = engine(&b, &preset);
        ground(
            &mut physics,
            b.ground_friction.unwrap_or(preset.ground_friction),
        );
        let (cart, cart_colliders) = cart(&mut physics, &b, &preset);
        let pole = pole(&mut physics, &b, &preset);
        hinge(&mut physics, cart, pole, &b.params);
        let (debris, field) = debris(&mut physics, &b, &preset)?;
        Ok(Self {
            physics,
            params: b.params,
            substeps: b.substeps.unwrap_or(preset.substeps),
            cart,
            pole,
            cart_colliders,
            debris,
            field,
            debris_side: b.debris.side,
            max_angular_velocity: preset.max_angular_velocity,
            touch: DebrisTouch::default(),
            sides: HashMap::new(),
            sides_spare: HashMap::new(),
        })
    }

    /// Every body's pose: the cart, the pole, then each debris piece of a
    /// patch in layout order, or the pieces of an endless field nearest the
    /// cart in increasing x ([`DebrisField::poses`]).
    fn body_poses(&self) -> Vec<BodyPose> {
        let pose = |h: RigidBodyHandle, kind, half_width, half_height| {
            let body = &self.physics.bodies[h];
            let t = body.translation();
            BodyPose {
                kind,
                x: t.x,
                y: t.y,
                angle: body.rotation().angle(),
                half_width,
                half_height,
            }
        };
        let l = self.params.pole_half_length;
        let half = 0.5 * self.debris_side;
        let mut out = Vec::with_capacity(self.bodies());
        out.push(pose(
            self.cart,
            BodyKind::Cart,
            CART_HALF_WIDTH,
            CART_HALF_HEIGHT,
        ));
        out.push(pose(self.pole, BodyKind::Pole, POLE_HALF_WIDTH, l));
        out.extend(
            self.debris
                .iter()
                .map(|&h| pose(h, BodyKind::Debris, half, half)),
        );
        if let Some(field) = &self.field {
            let x = self.physics.bodies[self.cart].translation().x;
            out.extend(field.poses(&self.physics, x));
        }
        out
    }

    /// The cart's centre height above the ground, m ([`CART_REST_HEIGHT`] at rest,
    /// a little less while the contacts settle).
    pub fn cart_height(&self) -> f64 {
        self.physics.bodies[self.cart].translation().y
    }

    /// The cart's pitch, rad, counter-clockwise.
    pub fn cart_pitch(&self) -> f64 {
        self.physics.bodies[self.cart].rotation().angle()
    }

    /// The number of debris pieces taking part in the simulation now: every
    /// piece of a patch, the live ones of an endless field.
    pub fn debris_count(&self) -> usize {
        self.debris.len() + self.field.as_ref().map_or(0, DebrisField::live)
    }

    /// The rapier world, read-only: its integration parameters, bodies and
    /// colliders (for tests and for users who want to inspect the engine).
    pub fn physics(&self) -> &PhysicsWorld {
        &self.physics
    }

    /// The cart's body handle in [`Self::physics`].
    pub fn cart_handle(&self) -> RigidBodyHandle {
        self.cart
    }

    /// The pole's body handle in [`Self::physics`].
    pub fn pole_handle(&self) -> RigidBodyHandle {
        self.pole
    }

    /// The endless field's bookkeeping (None for a patch).
    pub fn debris_field(&self) -> Option<&DebrisField> {
        self.field.as_ref()
    }

    /// Every debris piece's centre (m) and velocity (m/s) as rapier has them
    /// now, live pieces only, in no particular order: for tests.
    pub fn live_debris(&self) -> Vec<[f64; 4]> {
        let live = self
            .field
            .as_ref()
            .map_or(&[][..], DebrisField::live_handles);
        self.debris
            .iter()
            .chain(live)
            .map(|&h| {
                let b = &self.physics.bodies[h];
                [
                    b.translation().x,
                    b.translation().y,
                    b.linvel().x,
                    b.linvel().y,
                ]
            })
            .collect()
    }

    /// Pushes the piece of debris nearest `x` (live only) to velocity `vx`:
    /// for tests of the window's bookkeeping. Returns whether one was found.
    pub fn shove_debris_near(&mut self, x: f64, vx: f64) -> bool {
        let live = self
            .field
            .as_ref()
            .map_or(&[][..], DebrisField::live_handles);
        let nearest = self.debris.iter().chain(live).copied().min_by(|&a, &b| {
            let da = (self.physics.bodies[a].translation().x - x).abs();
            let db = (self.physics.bodies[b].translation().x - x).abs();
            da.total_cmp(&db)
        });
        match nearest {
            Some(h) => {
                self.physics.bodies[h].set_linvel(Vector::new(vx, 0.0), true);
                true
            }
            None => false,
        }
    }

    /// Rapier steps per [`Plant::step`].
    pub fn substeps(&self) -> usize {
        self.substeps
    }

    /// PhysX's maxAngularVelocity: every dynamic body's |ω| is held to
    /// `most` rad/s after each rapier step (PhysX applies it inside its
    /// integration; here it acts between steps).
    fn limit_angular_velocity(&mut self, most: f64) {
        let live = self
            .field
            .as_ref()
            .map_or(&[][..], DebrisField::live_handles);
        let bodies = &mut self.physics.bodies;
        for &h in [self.cart, self.pole]
            .iter()
            .chain(&self.debris)
            .chain(live)
        {
            // Read first: a mutable borrow marks the body as changed by the user.
            let w = bodies[h].angvel();
            if w.abs() > most {
                bodies[h].set_angvel(most.copysign(w), false);
            }
        }
    }

    /// The cart-debris collider pairs in active contact, the deepest overlap
    /// of a cart collider with a piece, m (0 when none overlap), and, for each
    /// skid, the piece bodies it touches (an active contact or an overlap).
    /// The overlap is measured from the colliders' shapes at their poses now,
    /// with parry's contact query, not read from the manifolds: rapier recycles
    /// a pair's manifold while it moves less than 5 cm, and the recycled
    /// distance is stale.
    fn debris_contact(&self) -> (usize, f64, [Vec<RigidBodyHandle>; 2]) {
        let colliders = &self.physics.colliders;
        let mut n = 0;
        let mut deepest: f64 = 0.0;
        let mut by_skid: [Vec<RigidBodyHandle>; 2] = Default::default();
        for (i, &c) in self.cart_colliders.iter().enumerate() {
            let Some(cart) = colliders.get(c) else {
                continue;
            };
            for pair in self.physics.contact_pairs_with(c) {
                let other = if pair.collider1 == c {
                    pair.collider2
                } else {
                    pair.collider1
                };
                let Some(piece) = colliders.get(other) else {
                    continue;
                };
                if piece.user_data != TAG_DEBRIS {
                    continue;
                }
                let active = pair.has_any_active_contact();
                n += usize::from(active);
                let overlap = contact(
                    cart.position(),
                    cart.shape(),
                    piece.position(),
                    piece.shape(),
                    0.0,
                );
                let depth = match overlap {
                    Ok(Some(touch)) => -touch.dist,
                    _ => f64::NEG_INFINITY,
                };
                deepest = deepest.max(depth);
                if let (Some(skid), Some(body)) = (i.checked_sub(1), piece.parent()) {
                    if active || depth >= 0.0 {
                        by_skid[skid].push(body);
                    }
                }
            }
        }
        (n, deepest, by_skid)
    }

    /// Counts the skids' crossings of pieces in this substep, and those
    /// without a contact since the last (see [`DebrisTouch`]); keeps each
    /// live piece's side of each skid for the next substep.
    fn track_crossings(&mut self, by_skid: &[Vec<RigidBodyHandle>; 2], touch: &mut DebrisTouch) {
        let skids = [self.cart_colliders[1], self.cart_colliders[2]]
            .map(|c| self.physics.colliders[c].position().translation);
        let live = self
            .field
            .as_ref()
            .map_or(&[][..], DebrisField::live_handles);
        let half = 0.5 * self.debris_side;
        let mut next = std::mem::take(&mut self.sides_spare);
        next.clear();
        for &h in self.debris.iter().chain(live) {
            let body = &self.physics.bodies[h];
            let t = body.translation();
            // The square's highest and lowest corners at its rotation.
            let (sin, cos) = body.rotation().angle().sin_cos();
            let extent = half * (sin.abs() + cos.abs());
            let (bottom, top) = (t.y - extent, t.y + extent);
            let mut now = [SkidSide::default(); 2];
            for (k, skid) in skids.iter().enumerate() {
                let touched = by_skid[k].contains(&h);
                // The skid's lowest point lies within the piece's height: more
                // than the allowed penetration below its top (so the skid cannot
                // pass over it) and less than half a side below its bottom (both
                // sink into the ground a little; a piece higher than that rides
                // on the skid, or flies over it).
                let lowest = skid.y - SKID_RADIUS;
                let within = bottom < lowest + half && lowest < top - CROSSING_DEPTH;
                now[k] = SkidSide {
                    ahead: t.x > skid.x,
                    within,
                    touched,
                };
                if let Some(before) = self.sides.get(&h).map(|s| s[k]) {
                    now[k].touched |= before.touched;
                    if before.ahead != now[k].ahead && before.within && within {
                        touch.crossings += 1;
                        touch.tunnelled += usize::from(!now[k].touched);
                        now[k].touched = touched;
                    }
                }
            }
            next.insert(h, now);
        }
        self.sides_spare = std::mem::replace(&mut self.sides, next);
    }
}

/// How far below a piece's top a skid's bottom must be for a crossing to
/// count, m: rapier's allowed penetration under the "rapier" preset (0.1 mm),
/// so that a skid sliding over a piece's top is not taken to cross it.
const CROSSING_DEPTH: f64 = 1e-4;

/// Where a piece lies relative to one skid, for counting crossings.
#[derive(Debug, Clone, Copy, Default)]
struct SkidSide {
    /// The piece's centre is ahead of the skid's (greater x).
    ahead: bool,
    /// The skid's lowest point lies within the piece's height: it cannot pass
    /// without a contact.
    within: bool,
    /// The skid has touched the piece since it last crossed it.
    touched: bool,
}

/// The engine: gravity and the preset's solver settings (the time step is
/// set at every [`Plant::step`]).
fn engine(b: &WorldBuilder, preset: &PresetSettings) -> PhysicsWorld {
    let mut physics = PhysicsWorld::new();
    physics.gravity = Vector::new(0.0, -b.params.gravity);
    let ip = &mut physics.integration_parameters;
    ip.num_solver_iterations = b.solver_iterations.unwrap_or(preset.solver_iterations);
    ip.num_internal_stabilization_iterations = preset.stabilization_iterations;
    ip.length_unit = 1.0;
    ip.normalized_allowed_linear_error = preset.allowed_penetration;
    ip.normalized_prediction_distance = preset.prediction_distance;
    physics
}

/// The ground: the fixed half-space y <= 0.
fn ground(physics: &mut PhysicsWorld, friction: f64) {
    physics.insert(
        RigidBodyBuilder::fixed(),
        ColliderBuilder::halfspace(rapier2d_f64::na::Unit::new_unchecked(Vector::new(0.0, 1.0)))
            .friction(friction),
    );
}

/// A dynamic body with the preset's damping.
fn damped(body: RigidBodyBuilder, preset: &PresetSettings) -> RigidBodyBuilder {
    body.linear_damping(preset.linear_damping)
        .angular_damping(preset.angular_damping)
}

/// The cart, resting on its skids at the initial position and velocity: its
/// colliders carry no mass, its mass properties are exact. Returns its body
/// and its colliders (the box, then the skids at -x and +x).
fn cart(
    physics: &mut PhysicsWorld,
    b: &WorldBuilder,
    preset: &PresetSettings,
) -> (RigidBodyHandle, [ColliderHandle; 3]) {
    let p = &b.params;
    let [x0, v0, _, _] = b.initial_state;
    let inertia =
        p.cart_mass * ((2.0 * CART_HALF_WIDTH).powi(2) + (2.0 * CART_HALF_HEIGHT).powi(2)) / 12.0;
    let cart = physics.insert_body(damped(
        RigidBodyBuilder::dynamic()
            .translation(Vector::new(x0, CART_REST_HEIGHT))
            .linvel(Vector::new(v0, 0.0))
            .additional_mass_properties(MassProperties::new(Vector::ZERO, p.cart_mass, inertia))
            .soft_ccd_prediction(match b.ccd {
                CartCcd::Soft => b.soft_ccd.max(SOFT_CCD_REACH),
                _ => b.soft_ccd,
            })
            .ccd_enabled(b.ccd == CartCcd::Full)
            .can_sleep(false),
        preset,
    ));
    let collider = |builder: ColliderBuilder| {
        builder
            .density(0.0)
            .friction(b.cart_friction)
            .friction_combine_rule(CoefficientCombineRule::Min)
            .user_data(TAG_CART)
    };
    let body = physics.insert_collider(
        collider(ColliderBuilder::cuboid(CART_HALF_WIDTH, CART_HALF_HEIGHT)),
        Some(cart),
    );
    let mut colliders = [body; 3];
    for (skid, side) in colliders[1..].iter_mut().zip([-1.0, 1.0]) {
        *skid = physics.insert_collider(
            collider(
                ColliderBuilder::ball(SKID_RADIUS)
                    .translation(Vector::new(side * SKID_OFFSET, -CART_HALF_HEIGHT)),
            ),
            Some(cart),
        );
    }
    (cart, colliders)
}

/// The pole at the initial angle and rate, its centre of mass l from the
/// pivot along the rod, moving with the cart.
fn pole(physics: &mut PhysicsWorld, b: &WorldBuilder, preset: &PresetSettings) -> RigidBodyHandle {
    let p = &b.params;
    let l = p.pole_half_length;
    let [x0, v0, phi0, w0] = b.initial_state;
    let (s, c) = phi0.sin_cos();
    let pivot = Vector::new(x0, CART_REST_HEIGHT + CART_HALF_HEIGHT);
    let pole = physics.insert_body(damped(
        RigidBodyBuilder::dynamic()
            .translation(pivot + Vector::new(l * s, l * c))
            .rotation(-phi0)
            .linvel(Vector::new(v0 + l * w0 * c, -l * w0 * s))
            .angvel(-w0)
            .additional_mass_properties(MassProperties::new(
                Vector::ZERO,
                p.pole_mass,
                p.pole_mass * l * l / 3.0,
            ))
            .can_sleep(false),
        preset,
    ));
    physics.insert_collider(
        ColliderBuilder::cuboid(POLE_HALF_WIDTH, l)
            .density(0.0)
            .friction(0.5),
        Some(pole),
    );
    pole
}

/// The revolute joint at the middle of the cart's top face, with hinge
/// damping as a force-based motor of target speed 0.
fn hinge(
    physics: &mut PhysicsWorld,
    cart: RigidBodyHandle,
    pole: RigidBodyHandle,
    p: &CartPoleParams,
) {
    let mut hinge = RevoluteJointBuilder::new()
        .local_anchor1(Vector::new(0.0, CART_HALF_HEIGHT))
        .local_anchor2(Vector::new(0.0, -p.pole_half_length))
        .contacts_enabled(false);
    if p.hinge_damping > 0.0 {
        hinge = hinge
            .motor_model(MotorModel::ForceBased)
            .motor_velocity(0.0, p.hinge_damping);
    }
    physics.insert_impulse_joint(cart, pole, hinge);
}

/// The debris, clear of the skids' resting footprint: a patch's pieces as
/// bodies now (in layout order), or an endless field with the pieces around
/// the start live from the first step.
fn debris(
    physics: &mut PhysicsWorld,
    b: &WorldBuilder,
    preset: &PresetSettings,
) -> Result<(Vec<RigidBodyHandle>, Option<DebrisField>)> {
    let d = b.debris;
    let [x0, v0, _, _] = b.initial_state;
    let keep_out = skid_keep_out(d.side, x0);
    let body = PieceBody {
        side: d.side,
        density: d.density,
        friction: d.friction.unwrap_or(preset.debris_friction),
        linear_damping: preset.linear_damping,
        angular_damping: preset.angular_damping,
    };
    Ok(match d.layout {
        DebrisLayout::Patch => {
            let xs = d.layout(&keep_out, &mut rng::stream(b.seed, 0))?;
            let pieces = xs
                .iter()
                .enumerate()
                .map(|(i, &x)| body.insert(physics, &Piece::at_rest(x, d.side), i as u128))
                .collect();
            (pieces, None)
        }
        DebrisLayout::Endless => {
            let pole_length = 2.0 * b.params.pole_half_length;
            let mut field = DebrisField::new(
                d,
                b.seed,
                keep_out,
                body,
                preset.prediction_distance,
                pole_length,
            );
            field.update(physics, x0, v0, 0.0);
            (Vec::new(), Some(field))
        }
    })
}

impl Plant for World {
    fn state(&self) -> State {
        let cart = &self.physics.bodies[self.cart];
        let pole = &self.physics.bodies[self.pole];
        let mut s = [0.0; 4];
        s[0] = cart.translation().x;
        s[P_DOT] = cart.linvel().x;
        s[PHI] = -pole.rotation().angle();
        s[PHI_DOT] = -pole.angvel();
        s
    }

    fn step(&mut self, force: f64, dt: f64) {
        self.physics.integration_parameters.dt = dt / self.substeps as f64;
        let damping = self.params.cart_damping;
        let mut touch = DebrisTouch::default();
        let h = self.physics.integration_parameters.dt;
        for _ in 0..self.substeps {
            if let Some(field) = &mut self.field {
                let cart = &self.physics.bodies[self.cart];
                let (x, v) = (cart.translation().x, cart.linvel().x);
                field.update(&mut self.physics, x, v, h);
            }
            let cart = &mut self.physics.bodies[self.cart];
            let f = force - damping * cart.linvel().x;
            cart.reset_forces(false);
            cart.add_force(Vector::new(f, 0.0), true);
            self.physics.step();
            if let Some(most) = self.max_angular_velocity {
                self.limit_angular_velocity(most);
            }
            let (n, depth, by_skid) = self.debris_contact();
            touch.contacts = touch.contacts.max(n);
            touch.penetration = touch.penetration.max(depth);
            self.track_crossings(&by_skid, &mut touch);
        }
        self.touch = touch;
    }

    /// The most cart-debris collider pairs in contact at any substep of the
    /// last step, the deepest overlap, and the skids' crossings of pieces.
    fn debris_touch(&self) -> DebrisTouch {
        self.touch
    }

    fn params(&self) -> &CartPoleParams {
        &self.params
    }

    /// The cart, the pole, then each debris piece in layout order, as rapier has them.
    fn poses(&self) -> Vec<BodyPose> {
        self.body_poses()
    }

    fn bodies(&self) -> usize {
        2 + self.debris.len() + self.field.as_ref().map_or(0, DebrisField::frame_pieces)
    }
}
