//! The cost model: every scenario that validates finishes in bounded time and
//! memory.
//!
//! An episode's run time is estimated from what its loop does, as an upper
//! bound of this machine's measured rates (benches/README.md, "cost model"):
//!
//! ```text
//! time ≈ build + N · ( T_step + plant + controller )
//! build      = pieces built at the start · T_build                    (world)
//! plant      = substeps · T_substep                                   (analytic)
//!            = substeps · (T_world + solver_iterations · bodies · T_contact)   (world)
//! controller = n_particles · T_particle                               (pf law)
//!            + estimator_particles · estimator_substeps · T_estimator  (bootstrap estimator)
//! ```
//!
//! with N = duration / dt control steps and `bodies` = cart + pole + every
//! piece of debris taking part (as if every piece were in contact at every
//! step: the worst case): all of a patch's, or the pieces of an endless
//! field's window around the cart, whose width does not grow with the
//! distance travelled (`debris_bodies`). A scenario whose estimate exceeds [`MAX_SECONDS`] is refused,
//! naming the fields that drive the cost; so is one whose recording would
//! exceed [`MAX_STEPS`] rows or whose frames would exceed [`MAX_POSE_BYTES`].
//! A run that is long but accepted can still be interrupted: the loop polls a
//! cancel flag ([`super::run_episode_cancellable`]).

use super::kinds::{ControllerKind, EstimatorKind, PlantKind};
use super::Scenario;
use crate::check::Short;
use crate::plant::debris::DebrisLayout;
use crate::plant::{endless, BodyPose};
use crate::{Error, Result};

/// The most control steps of one episode (`duration / dt`): 10 million, a
/// recording of about 800 MB.
pub const MAX_STEPS: usize = 10_000_000;

/// The longest estimated run time of one accepted episode, s: one hour.
pub const MAX_SECONDS: f64 = 3600.0;

/// The most memory the recorded frames of one episode may take, bytes (1 GiB).
pub const MAX_POSE_BYTES: f64 = (1u64 << 30) as f64;

/// A control step's own work (sensor, law, recording), s.
const T_STEP: f64 = 10e-6;
/// An analytic integration substep (RK4, the dearest integrator), s.
const T_SUBSTEP: f64 = 0.3e-6;
/// A rapier step's fixed cost, s.
const T_WORLD: f64 = 50e-6;
/// One solver iteration over one body in contact, s.
const T_CONTACT: f64 = 1.5e-6;
/// Building the world, per debris piece (its layout and its bodies), s.
const T_BUILD: f64 = 1e-3;
/// One particle of the pf law's filter, per control step, s.
const T_PARTICLE: f64 = 150e-9;
/// One particle of the bootstrap estimator, per integration step of its
/// model (RK4's four evaluations of eqs (3)-(4), its noise draws, weights and
/// resampling), s.
const T_ESTIMATOR: f64 = 400e-9;

/// How many debris pieces take part in a world step, and how many the world
/// builds at the start. A patch: all of them, from the start. An endless
/// field: the pieces of its window (at the density, over the window's width
/// with its hysteresis, a 1 m stretch ahead, 200 m/s at 5 ms substeps, and
/// the [`endless::STRAY`] beyond either side where a shoved piece stays live
/// until it stops: under the PhysX presets' friction the cart shoves many),
/// built as the cart reaches them (the build cost is spread over the steps).
fn debris_bodies(s: &Scenario) -> (f64, f64) {
    match s.debris_layout {
        DebrisLayout::Patch => (s.debris_count as f64, s.debris_count as f64),
        DebrisLayout::Endless => {
            let prediction = s.world_preset.settings().prediction_distance;
            let reach = endless::reach(s.debris_size, prediction, 2.0 * s.pole_half_length);
            let window = 2.0 * (reach + endless::HYSTERESIS + endless::STRAY) + 1.0;
            (s.debris_per_metre * window, 0.0)
        }
    }
}

/// The bodies of one recorded frame: the cart, the pole and the debris drawn.
fn frame_bodies(s: &Scenario) -> f64 {
    match (s.plant, s.debris_layout) {
        (PlantKind::Analytic, _) => 2.0,
        (PlantKind::World, DebrisLayout::Patch) => 2.0 + s.debris_count as f64,
        (PlantKind::World, DebrisLayout::Endless) => {
            2.0 + (endless::VIEW * s.debris_per_metre).round()
        }
    }
}

/// The estimated run time of `s`, s (an upper bound of measured rates).
pub fn estimated_seconds(s: &Scenario) -> f64 {
    let steps = s.steps();
    let substeps = s.resolved_substeps() as f64;
    let (build, plant) = match s.plant {
        PlantKind::Analytic => (0.0, substeps * T_SUBSTEP),
        PlantKind::World => {
            let (pieces, built) = debris_bodies(s);
            let bodies = 2.0 + pieces;
            (
                built * T_BUILD,
                substeps * (T_WORLD + s.resolved_solver_iterations() as f64 * bodies * T_CONTACT),
            )
        }
    };
    let controller = match s.controller {
        ControllerKind::Pf => s.n_particles as f64 * T_PARTICLE,
        _ => 0.0,
    } + match s.estimator {
        EstimatorKind::Bootstrap => {
            s.estimator_particles as f64 * s.estimator_substeps as f64 * T_ESTIMATOR
        }
        _ => 0.0,
    };
    build + steps * (T_STEP + plant + controller)
}

/// Refuses a scenario whose run would not finish in bounded time or memory.
pub fn check(s: &Scenario) -> Result<()> {
    let steps = s.steps();
    if steps < 1.0 {
        return Err(Error::invalid(
            "dt",
            format!(
                "must not exceed duration ({} s), got {} s",
                Short(s.duration),
                Short(s.dt)
            ),
        ));
    }
    if steps > MAX_STEPS as f64 {
        return Err(Error::invalid(
            "duration",
            format!(
                "duration / dt = {} s / {} s is {} control steps, more than {MAX_STEPS}; raise dt or shorten duration",
                Short(s.duration),
                Short(s.dt),
                Short(steps)
            ),
        ));
    }
    let seconds = estimated_seconds(s);
    if seconds > MAX_SECONDS {
        let drivers = match (s.plant, s.controller) {
            (PlantKind::World, ControllerKind::Pf) => {
                "substeps, solver_iterations, debris_count (debris_per_metre) or n_particles"
            }
            (PlantKind::World, _) => {
                "substeps, solver_iterations or debris_count (debris_per_metre)"
            }
            (PlantKind::Analytic, ControllerKind::Pf) => "substeps or n_particles",
            (PlantKind::Analytic, _) => "substeps",
        };
        let drivers = if s.estimator == EstimatorKind::Bootstrap {
            format!("{drivers}, estimator_particles or estimator_substeps")
        } else {
            drivers.to_string()
        };
        return Err(Error::invalid(
            "duration",
            format!(
                "{steps} control steps would take about {:.1} h by the cost model \
                 (the cap is {:.0} h an episode); shorten duration, raise dt or lower {drivers}",
                seconds / 3600.0,
                MAX_SECONDS / 3600.0
            ),
        ));
    }
    if s.pose_every > 0 {
        let frames = (steps / s.pose_every as f64).floor() + 2.0;
        let bodies = frame_bodies(s);
        let bytes = frames * bodies * std::mem::size_of::<BodyPose>() as f64;
        if bytes > MAX_POSE_BYTES {
            return Err(Error::invalid(
                "pose_every",
                format!(
                    "{frames} frames of {bodies} bodies would take {:.1} GiB (the cap is 1 GiB); raise pose_every",
                    bytes / MAX_POSE_BYTES
                ),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Regression: the old cap counted integration steps only, so that 1000
    /// substeps of 1000 solver iterations over the most debris for 800 s were
    /// accepted: thousands of hours.
    #[test]
    fn the_fuzzers_thousand_hour_world_is_refused_by_name() {
        let s = Scenario {
            substeps: Some(1000),
            solver_iterations: Some(1000),
            debris_count: crate::plant::MAX_DEBRIS,
            debris_spread: (-1000.0, 1000.0),
            duration: 800.0,
            ..Scenario::default()
        };
        let e = check(&s).unwrap_err().to_string();
        assert!(
            e.starts_with("duration:") && e.contains("solver_iterations"),
            "{e}"
        );
    }

    #[test]
    fn the_default_is_far_below_the_cap() {
        let s = Scenario::default();
        assert!(estimated_seconds(&s) < 5.0);
        check(&s).unwrap();
    }

    #[test]
    fn a_million_particles_for_a_million_steps_is_refused() {
        let s = Scenario {
            plant: PlantKind::Analytic,
            n_particles: 1_000_000,
            duration: 20_000.0,
            ..Scenario::default()
        };
        assert!(check(&s).unwrap_err().to_string().contains("n_particles"));
    }

    #[test]
    fn frames_beyond_a_gibibyte_are_refused_naming_pose_every() {
        // Cheap steps (one substep of one iteration) so that only the frames
        // are too much: 10^6 frames of 202 bodies, about 9 GiB.
        let s = Scenario {
            pose_every: 1,
            duration: 20_000.0,
            debris_count: 200,
            debris_spread: (-10.0, 10.0),
            substeps: Some(1),
            solver_iterations: Some(1),
            ..Scenario::default()
        };
        assert!(estimated_seconds(&s) < MAX_SECONDS);
        assert!(check(&s)
            .unwrap_err()
            .to_string()
            .starts_with("pose_every:"));
    }
}
