//! The closed loop of one episode.
//!
//! Each control step k (time `t_k = k·dt`):
//!
//! 1. read the plant's true state and record it;
//! 2. check for the end: a non-finite state, |φ| > π/2 (fallen), |p| beyond the
//!    track, or `t_k` reaching the duration;
//! 3. the sensor reads φ (with its own noise stream);
//! 4. the controller returns a force (the "pf" law steps its filter here);
//! 5. record the force and the filter's estimates, and hold the force on the
//!    plant for dt.
//!
//! A run is a pure function of the [`Scenario`] (seed included), bit for bit:
//! the debris layout, the sensor noise and the filter draw from streams 0, 1 and 2
//! of the seed. The last recorded row is the state the episode ended in; its
//! force and estimates are NaN. A panic inside the physics engine is caught and
//! ends the episode with [`EndReason::EnginePanic`]; it never unwinds further.

use std::f64::consts::FRAC_PI_2;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, Ordering};

use super::kinds::EndReason;
use super::recorder::Episode;
use super::Scenario;
use crate::control::{Controller, Observation};
use crate::plant::{Plant, Sensor, P, PHI};
use crate::{rng, Error, Result};

/// Runs `scenario` to its end.
///
/// # Errors
/// Only for a bad configuration (validated before anything runs). Physics
/// blow-ups and engine panics end the episode with a reason instead.
pub fn run_episode(scenario: &Scenario) -> Result<Episode> {
    run_episode_cancellable(scenario, &AtomicBool::new(false))
}

/// [`run_episode`], returning [`Error::Interrupted`] soon after `cancel` is
/// set (it is read at every control step).
pub fn run_episode_cancellable(scenario: &Scenario, cancel: &AtomicBool) -> Result<Episode> {
    scenario.validate()?;
    // Construction runs rapier too; a panic there must not unwind into the caller.
    let (mut plant, mut controller) =
        catch_unwind(|| Ok::<_, Error>((scenario.build_plant()?, scenario.build_controller()?)))
            .unwrap_or_else(|_| {
                Err(Error::invalid(
                    "scenario",
                    "the physics engine panicked while building the plant",
                ))
            })?;
    let mut sensor = Sensor::new(scenario.sensor_noise, rng::stream(scenario.seed, 1))?;
    let steps = scenario.steps() as usize;
    let mut episode = Episode::new();
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        closed_loop(
            scenario,
            steps,
            plant.as_mut(),
            controller.as_mut(),
            &mut sensor,
            &mut episode,
            cancel,
        )
    }));
    let reason = match outcome {
        Ok(Ok(Some(reason))) => reason,
        Ok(Ok(None)) => return Err(Error::Interrupted),
        Ok(Err(e)) => return Err(e),
        Err(_) => EndReason::EnginePanic,
    };
    episode.finish(reason);
    Ok(episode)
}

/// The loop; None when cancelled, an error when the recording cannot grow.
fn closed_loop(
    scenario: &Scenario,
    steps: usize,
    plant: &mut dyn Plant,
    controller: &mut dyn Controller,
    sensor: &mut Sensor,
    rec: &mut Episode,
    cancel: &AtomicBool,
) -> Result<Option<EndReason>> {
    let dt = scenario.dt;
    let mut contacts = 0;
    for k in 0..=steps {
        // One relaxed load a control step: nothing beside a step's work.
        if cancel.load(Ordering::Relaxed) {
            return Ok(None);
        }
        let every = scenario.pose_every;
        let frame = if every > 0 { plant.bodies() } else { 0 };
        rec.reserve_row(frame)?;
        let state = plant.state();
        rec.push_state(k as f64 * dt, &state, contacts);
        let end = if !state.iter().all(|v| v.is_finite()) {
            Some(EndReason::NonFinite)
        } else if state[PHI].abs() > FRAC_PI_2 {
            Some(EndReason::Fallen)
        } else if state[P].abs() > scenario.track_half_length {
            Some(EndReason::OffTrack)
        } else if k == steps {
            Some(EndReason::Duration)
        } else {
            None
        };
        if every > 0 && (k % every == 0 || end.is_some()) {
            let frame = plant.poses();
            rec.poses.extend(frame);
            rec.pose_time.push(k as f64 * dt);
        }
        if let Some(reason) = end {
            rec.push_control(f64::NAN, f64::NAN, f64::NAN, f64::NAN);
            return Ok(Some(reason));
        }
        let observed = sensor.read(state[PHI]);
        let force = controller.force(&Observation {
            angle: observed,
            state,
        });
        rec.push_control(
            observed,
            force,
            controller.angle_estimate(),
            controller.force_estimate(),
        );
        if !force.is_finite() {
            return Ok(Some(EndReason::NonFinite));
        }
        plant.step(force, dt);
        contacts = plant.debris_contacts();
    }
    unreachable!("the loop returns at k == steps")
}
