//! The closed loop of one episode.
//!
//! Each control step k (time `t_k = k·dt`):
//!
//! 1. read the plant's true state and record it;
//! 2. check for the end: a non-finite state, |φ| > π/2 (fallen), |p| beyond the
//!    track, or `t_k` reaching the duration;
//! 3. the sensors measure `y = [p̃, φ̃]` (each with its own noise stream);
//! 4. with an estimator (`Scenario::estimator`), it updates its estimate `x̂`
//!    from y and the force of the last step, and the controller reads `x̂`
//!    in place of the true state;
//! 5. the controller returns a force (the "pf" law steps its filter here);
//! 6. record the measurement, the force and the estimates, and hold the force
//!    on the plant for dt.
//!
//! The plant, the sensor, the clock and the end are a [`Simulator`]'s: this
//! loop adds the controller and the recording, so that a loop over a
//! simulator driven from elsewhere steps the same episode.
//!
//! A run is a pure function of the [`Scenario`] (seed included), bit for bit:
//! the debris layout, the angle sensor's noise and the pf law's filter draw
//! from streams 0, 1 and 2 of the seed, the position sensor from stream 4 and
//! the estimator from stream 5. The last recorded row is the state the episode ended in; its
//! force and estimates are NaN. A panic inside the physics engine is caught and
//! ends the episode with [`EndReason::EnginePanic`]; it never unwinds further.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, Ordering};

use super::kinds::EndReason;
use super::recorder::{ControlRow, Episode};
use super::sim::Simulator;
use super::Scenario;
use crate::control::{Controller, Estimator, Observation};
use crate::Result;

/// Runs `scenario` to its end.
///
/// # Errors
/// Only for a bad configuration (validated before anything runs). Physics
/// blow-ups and engine panics end the episode with a reason instead.
pub fn run_episode(scenario: &Scenario) -> Result<Episode> {
    run_episode_cancellable(scenario, &AtomicBool::new(false))
}

/// [`run_episode`], returning [`Error::Interrupted`](crate::Error::Interrupted)
/// soon after `cancel` is set (it is read at every control step).
pub fn run_episode_cancellable(scenario: &Scenario, cancel: &AtomicBool) -> Result<Episode> {
    let sim = Simulator::new(scenario)?;
    let mut controller = scenario.build_controller()?;
    run_with(sim, controller.as_mut(), cancel)
}

/// [`run_episode_cancellable`] with `controller` in the loop instead of the
/// scenario's law (whose fields are then unused); `controller` is used as
/// given, not reset. The recorded estimates are the controller's, and the
/// scenario's estimator (if any) runs: `controller` reads its estimate as the
/// observation's state.
///
/// # Errors
/// As [`run_episode_cancellable`].
pub fn run_episode_with(
    scenario: &Scenario,
    controller: &mut dyn Controller,
    cancel: &AtomicBool,
) -> Result<Episode> {
    run_with(Simulator::new(scenario)?, controller, cancel)
}

/// The loop over `sim` (its scenario validated) with `controller`, and the
/// scenario's estimator built afresh.
fn run_with(
    mut sim: Simulator,
    controller: &mut dyn Controller,
    cancel: &AtomicBool,
) -> Result<Episode> {
    let mut built = sim.scenario().build_estimator()?;
    let estimator = built.as_deref_mut().map(|e| e as &mut dyn Estimator);
    let mut episode = Episode::new();
    let pose_every = sim.scenario().pose_every;
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        closed_loop(
            &mut sim,
            pose_every,
            controller,
            estimator,
            &mut episode,
            cancel,
        )
    }));
    let reason = match outcome {
        Ok(Ok(Some(reason))) => reason,
        Ok(Ok(None)) => return Err(crate::Error::Interrupted),
        Ok(Err(e)) => return Err(e),
        Err(_) => {
            // A panic outside the engine's step (in a law, or in drawing a
            // frame) ends the episode after its row was recorded: give that
            // row its frame if it lacks one and the plant can still draw.
            if pose_every > 0
                && !episode.is_empty()
                && episode.pose_time.last() != episode.time.last()
            {
                if let Ok(frame) = catch_unwind(AssertUnwindSafe(|| sim.poses())) {
                    episode.poses.extend(frame);
                    episode.pose_time.push(sim.time());
                }
            }
            EndReason::EnginePanic
        }
    };
    episode.finish(reason);
    Ok(episode)
}

/// The loop; None when cancelled, an error when the recording cannot grow.
fn closed_loop(
    sim: &mut Simulator,
    every: usize,
    controller: &mut dyn Controller,
    mut estimator: Option<&mut dyn Estimator>,
    rec: &mut Episode,
    cancel: &AtomicBool,
) -> Result<Option<EndReason>> {
    // The force held over the last step: what the estimator predicts through.
    let mut last_force = None;
    loop {
        // One relaxed load a control step: nothing beside a step's work.
        if cancel.load(Ordering::Relaxed) {
            return Ok(None);
        }
        let k = sim.step_index();
        rec.reserve_row(if every > 0 { sim.bodies() } else { 0 })?;
        let state = sim.state();
        rec.push_state(sim.time(), &state, &sim.debris_touch());
        let end = sim.end_reason();
        if every > 0 && (k % every == 0 || end.is_some()) {
            rec.poses.extend(sim.poses());
            rec.pose_time.push(sim.time());
        }
        if let Some(reason) = end {
            rec.push_control(&ControlRow::NONE);
            return Ok(Some(reason));
        }
        let y = sim.measure();
        let (read, estimate, ess) = match estimator.as_deref_mut() {
            Some(e) => match e.update(y, last_force) {
                Ok(x) => (x, x, e.ess()),
                // The estimate overflowed (measurements are finite, and the
                // force of the last step was): the episode ends as a force
                // that diverged would, with nothing applied at this row.
                Err(_) => {
                    rec.push_control(&ControlRow {
                        measurement: y,
                        ..ControlRow::NONE
                    });
                    return Ok(Some(EndReason::NonFinite));
                }
            },
            None => (state, [f64::NAN; 4], f64::NAN),
        };
        let force = controller.force(&Observation {
            angle: y[1],
            position: y[0],
            state: read,
        });
        rec.push_control(&ControlRow {
            measurement: y,
            force,
            angle_estimate: controller.angle_estimate(),
            force_estimate: controller.force_estimate(),
            state_estimate: estimate,
            estimator_ess: ess,
        });
        last_force = Some(force);
        // Every row that ends the episode carries a pose (pose_every's
        // promise); a row between two frames gets one only if it is the last.
        let unposed = every > 0 && k % every != 0;
        if !force.is_finite() {
            if unposed {
                rec.poses.extend(sim.poses());
                rec.pose_time.push(sim.time());
            }
            return Ok(Some(EndReason::NonFinite));
        }
        // A step that ends the episode leaves nothing to draw (the engine's
        // state is unknown after a panic, and not finite after a divergence),
        // so this row's frame is taken before it, and kept only if it ends it.
        let frame = if unposed { Some(sim.poses()) } else { None };
        sim.step(force)?;
        if let Some(reason @ (EndReason::EnginePanic | EndReason::NonFinite)) = sim.end_reason() {
            // No row for the failed step: the last row is the last finite
            // state, with the force that ended the episode.
            if let Some(frame) = frame {
                rec.poses.extend(frame);
                rec.pose_time.push(sim.time());
            }
            return Ok(Some(reason));
        }
    }
}
