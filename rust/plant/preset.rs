//! World presets: the rapier world as this crate tunes it, or as close as
//! rapier comes to the defaults of the PhysX SDK the paper may have run
//! (2013: version 2.8 or 3.x).
//!
//! | setting | "rapier" | "physx2" (2.8) | "physx3" (3.x) | rapier's knob |
//! |---|---|---|---|---|
//! | rapier steps a control step | 4 (5 ms) | 8 (2.5 ms) | 8 (2.5 ms) | `substeps` of `dt` = 20 ms: the cheapest docs/convergence.md calls converged |
//! | solver iterations | 8 | 4 | 4 position + 1 velocity | `num_solver_iterations`, `num_internal_stabilization_iterations` |
//! | allowed penetration | 0.1 mm | 25 mm (skin width) | 0.1 mm (rest offset 0) | `normalized_allowed_linear_error` (length unit 1 m) |
//! | contact prediction | 20 mm | 25 mm (skin width) | 20 mm (contact offset) | `normalized_prediction_distance` |
//! | linear / angular damping | 0 / 0 | 0 / 0.05 | 0 / 0.05 | each dynamic body's damping |
//! | max angular velocity | none | 7 rad/s | 7 rad/s | a clamp after every rapier step |
//! | ground and debris friction | 0.8 | 0.5 | 0.5 | the colliders' friction |
//!
//! The 2.x values are NxBodyDesc's, NxShapeDesc's and Nxp.h's defaults; the
//! 3.x ones PxRigidDynamic's, PxShape's and the scene's. Neither SDK's
//! revolute joint has friction or damping by default, which the scenario's
//! `hinge_damping` default (0) already matches: a preset does not change the
//! hinge. Materials: the 2.x material descriptor defaults to 0 for both
//! frictions and the restitution, and 3.x has no default material at all; the
//! SDK samples of both create one with static and dynamic friction 0.5 and
//! restitution 0, which is what a scene built from them ran on, so the PhysX
//! presets take 0.5 (rapier has a single coefficient). Restitution is 0 in
//! every preset. Where the mapping is approximate, docs/interpretation.md
//! says so.

use crate::named::named_enum;

named_enum! {
    /// Which engine's defaults the world takes.
    #[derive(Default)]
    pub enum WorldPreset ("world preset") {
        /// This crate's tuning of rapier (the world before presets existed).
        #[default]
        Rapier = "rapier",
        /// The PhysX 2.8 SDK's defaults.
        Physx2 = "physx2",
        /// The PhysX 3.x SDK's defaults.
        Physx3 = "physx3",
    }
}

/// The engine settings a preset stands for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PresetSettings {
    /// Rapier steps a control step (when the scenario leaves `substeps`
    /// unset): the cheapest that docs/convergence.md's study calls converged
    /// at the preset's solver iterations (4 under "rapier", 5 ms at dt = 20 ms;
    /// 8 under the PhysX presets, whose skids let about a tenth of the pieces
    /// through at 4). The SDKs' own step (1/60 s in PhysX 2.8's default and
    /// both SDKs' samples) is coarser than any of them.
    pub substeps: usize,
    /// Rapier's solver iterations per step (when the scenario leaves them unset).
    pub solver_iterations: usize,
    /// Rapier's unbiased (velocity-only) passes per iteration.
    pub stabilization_iterations: usize,
    /// How deep two shapes may interpenetrate before the solver pushes them
    /// apart, m.
    pub allowed_penetration: f64,
    /// How far apart two shapes may be and still have a contact, m.
    pub prediction_distance: f64,
    /// Every dynamic body's linear damping, 1/s.
    pub linear_damping: f64,
    /// Every dynamic body's angular damping, 1/s.
    pub angular_damping: f64,
    /// The largest |angular velocity| of any dynamic body, rad/s (None: no limit).
    pub max_angular_velocity: Option<f64>,
    /// The ground's friction coefficient (when the scenario leaves it unset).
    pub ground_friction: f64,
    /// The debris' friction coefficient (when the scenario leaves it unset).
    pub debris_friction: f64,
}

impl WorldPreset {
    /// The settings this preset stands for.
    pub fn settings(self) -> PresetSettings {
        match self {
            WorldPreset::Rapier => PresetSettings {
                substeps: 4,
                solver_iterations: 8,
                stabilization_iterations: 1,
                allowed_penetration: 1e-4,
                prediction_distance: 0.02,
                linear_damping: 0.0,
                angular_damping: 0.0,
                max_angular_velocity: None,
                ground_friction: 0.8,
                debris_friction: 0.8,
            },
            WorldPreset::Physx2 => PresetSettings {
                substeps: 8,
                solver_iterations: 4,
                stabilization_iterations: 1,
                allowed_penetration: 0.025,
                prediction_distance: 0.025,
                linear_damping: 0.0,
                angular_damping: 0.05,
                max_angular_velocity: Some(7.0),
                ground_friction: 0.5,
                debris_friction: 0.5,
            },
            WorldPreset::Physx3 => PresetSettings {
                substeps: 8,
                solver_iterations: 4,
                stabilization_iterations: 1,
                allowed_penetration: 1e-4,
                prediction_distance: 0.02,
                linear_damping: 0.0,
                angular_damping: 0.05,
                max_angular_velocity: Some(7.0),
                ground_friction: 0.5,
                debris_friction: 0.5,
            },
        }
    }
}
