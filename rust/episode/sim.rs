//! [`Simulator`]: one episode's plant, sensor, clock and end, stepped from
//! outside, one control step at a time.
//!
//! The closed loop of [`run`](super::run) is written in terms of it, so that a
//! loop driven from elsewhere (Python, a reinforcement-learning agent) steps
//! exactly the episode [`run_episode`](super::run_episode) records:
//!
//! ```text
//! let mut sim = Simulator::new(&scenario)?;
//! while !sim.done() {
//!     let [position, angle] = sim.measure();
//!     let force = controller.force(&Observation { angle, position, state: sim.state() });
//!     sim.step(force)?;
//! }
//! ```
//!
//! At control step k (time `k·dt`) the simulator holds the plant's state and
//! whether the episode has ended there: a non-finite state, |φ| above the fall
//! angle (π/2 unless [`Simulator::with_fall_angle`] says otherwise), |p| beyond
//! the track, or k reaching `duration / dt`, checked in that order.
//!
//! **The sensors draw once per control step.** Reading k is drawn the first
//! time it is asked for ([`Simulator::observe`] for φ, [`Simulator::measure`]
//! for `[p̃, φ̃]`) and cached: asking twice gives the same reading, and
//! [`Simulator::step`] draws it if nobody asked. So each sensor's stream (the
//! angle's is stream 1 of the seed, the position's stream 4) advances exactly
//! once per step (not at all without noise), and reading k is the one
//! `run_episode` records at row k, whether or not the caller looks at it.
//!
//! A panic inside the physics engine (building the world, or a step) is
//! caught: building fails with an error naming `scenario`, and a step ends
//! the episode with [`EndReason::EnginePanic`], the state left at the last one
//! read before it. A step whose force diverges the plant (a state that is not
//! finite) ends the episode with [`EndReason::NonFinite`] the same way: no
//! state, observation or recording holds a NaN or an infinity.

use std::f64::consts::FRAC_PI_2;
use std::panic::{catch_unwind, AssertUnwindSafe};

use rand::RngCore;

use super::kinds::EndReason;
use super::Scenario;
use crate::check::check_finite;
use crate::plant::{BodyPose, DebrisTouch, Plant, Sensor, State, P, PHI};
use crate::{rng, Error, Result};

/// The stream of a seed that [`episode_seed`] derives later episodes' seeds
/// from (streams 0, 1 and 2 are the debris, the angle sensor and the pf
/// law's filter; 4 is the position sensor, 5 the estimator).
const EPISODE_STREAM: u32 = 3;

/// The stream of a seed the position sensor draws from.
pub const POSITION_SENSOR_STREAM: u32 = 4;

/// The seed of episode `episode` of a sequence started from `seed`: `seed`
/// itself for episode 0, and for each later one a seed drawn from the keyed
/// stream `(seed, 3, episode)`. A pure function, so that a sequence of
/// episodes (an environment reset without a new seed, or reset automatically)
/// is the same whoever steps it.
pub fn episode_seed(seed: u64, episode: u64) -> u64 {
    if episode == 0 {
        seed
    } else {
        rng::keyed(seed, EPISODE_STREAM, episode).next_u64()
    }
}

/// A scenario's plant and sensor, seeded, with its clock and its end.
pub struct Simulator {
    scenario: Scenario,
    fall_angle: f64,
    steps: usize,
    plant: Box<dyn Plant + Send>,
    sensor: Sensor,
    /// The control step the state belongs to.
    k: usize,
    state: State,
    /// Debris contacts during the step that led to `state`.
    touch: DebrisTouch,
    /// The angle sensor's reading of step `k`, once drawn.
    reading: Option<f64>,
    /// The position sensor's reading of step `k`, once drawn.
    position_reading: Option<f64>,
    end: Option<EndReason>,
}

impl std::fmt::Debug for Simulator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Simulator")
            .field("time", &self.time())
            .field("state", &self.state)
            .field("end", &self.end)
            .finish_non_exhaustive()
    }
}

impl Simulator {
    /// The simulator of `scenario` at t = 0, the pole falling past π/2.
    ///
    /// # Errors
    /// For a bad scenario (validated first), or if the physics engine panics
    /// while building the world.
    pub fn new(scenario: &Scenario) -> Result<Self> {
        Self::with_fall_angle(scenario, FRAC_PI_2)
    }

    /// The simulator of `scenario`, the episode ending when |φ| exceeds
    /// `fall_angle` (rad, in (0, π/2]; CartPole's is 12° = π/15).
    ///
    /// # Errors
    /// As [`Self::new`], and for a `fall_angle` outside (0, π/2].
    pub fn with_fall_angle(scenario: &Scenario, fall_angle: f64) -> Result<Self> {
        if !(fall_angle > 0.0 && fall_angle <= FRAC_PI_2) {
            return Err(Error::invalid(
                "fall_angle",
                format!("must lie in (0, pi/2] rad, got {fall_angle}"),
            ));
        }
        scenario.validate()?;
        let (plant, sensor) = build(scenario)?;
        let mut sim = Self {
            scenario: scenario.clone(),
            fall_angle,
            steps: scenario.steps() as usize,
            state: plant.state(),
            plant,
            sensor,
            k: 0,
            touch: DebrisTouch::default(),
            reading: None,
            position_reading: None,
            end: None,
        };
        sim.end = sim.end_here();
        Ok(sim)
    }

    /// Starts the episode again at t = 0 with `seed` (None: the scenario's
    /// own), as [`Self::new`] would build it, and returns the state.
    ///
    /// # Errors
    /// If the physics engine panics while building the world.
    pub fn reset(&mut self, seed: Option<u64>) -> Result<State> {
        let mut scenario = self.scenario.clone();
        if let Some(seed) = seed {
            scenario.seed = seed;
        }
        self.reset_onto(scenario)
    }

    /// Starts over on `scenario`, which must be valid (a validated one with
    /// another seed, say): what [`Self::reset`] does with its own.
    ///
    /// # Errors
    /// If the engine panics building the world.
    pub(crate) fn reset_onto(&mut self, scenario: Scenario) -> Result<State> {
        let (plant, sensor) = build(&scenario)?;
        self.scenario = scenario;
        self.plant = plant;
        self.sensor = sensor;
        self.k = 0;
        self.state = self.plant.state();
        self.touch = DebrisTouch::default();
        self.reading = None;
        self.position_reading = None;
        self.end = self.end_here();
        Ok(self.state)
    }

    /// The scenario (with the seed of the current episode).
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The fall angle, rad.
    pub fn fall_angle(&self) -> f64 {
        self.fall_angle
    }

    /// The state `[p, ṗ, φ, φ̇]` at the current control step.
    pub fn state(&self) -> State {
        self.state
    }

    /// The current control step k.
    pub fn step_index(&self) -> usize {
        self.k
    }

    /// The time `k·dt`, s.
    pub fn time(&self) -> f64 {
        self.k as f64 * self.scenario.dt
    }

    /// Whether the episode has ended.
    pub fn done(&self) -> bool {
        self.end.is_some()
    }

    /// Why the episode ended (None while it runs).
    pub fn end_reason(&self) -> Option<EndReason> {
        self.end
    }

    /// Cart-debris collider pairs in contact during the step that led here.
    pub fn debris_contacts(&self) -> usize {
        self.touch.contacts
    }

    /// What the cart did to the debris during the step that led here
    /// (contacts, deepest overlap, the skids' crossings of pieces).
    pub fn debris_touch(&self) -> DebrisTouch {
        self.touch
    }

    /// How many bodies [`Self::poses`] returns.
    pub fn bodies(&self) -> usize {
        self.plant.bodies()
    }

    /// Every body's pose: the cart, the pole, then the debris.
    pub fn poses(&self) -> Vec<BodyPose> {
        self.plant.poses()
    }

    /// The sensor's reading of φ at this control step, rad: drawn on the first
    /// call of the step and the same on every later one.
    pub fn observe(&mut self) -> f64 {
        match self.reading {
            Some(r) => r,
            None => {
                let r = self.sensor.read(self.state[PHI]);
                self.reading = Some(r);
                r
            }
        }
    }

    /// The measurement of this control step, `y = [p̃, φ̃]` (m, rad): the
    /// position sensor's reading of p and the angle sensor's of φ (the
    /// reading [`Self::observe`] gives), each drawn on the first call of the
    /// step and the same on every later one.
    pub fn measure(&mut self) -> [f64; 2] {
        let p = match self.position_reading {
            Some(r) => r,
            None => {
                let r = self.sensor.read_position(self.state[P]);
                self.position_reading = Some(r);
                r
            }
        };
        [p, self.observe()]
    }

    /// Holds `force` (N, +x positive) on the cart for one control step `dt`
    /// and returns the state at the next step.
    ///
    /// # Errors
    /// For a non-finite `force`, or when the episode has ended; nothing
    /// changes then.
    pub fn step(&mut self, force: f64) -> Result<State> {
        check_finite("force", force)?;
        if let Some(reason) = self.end {
            return Err(Error::invalid(
                "step",
                format!(
                    "the episode has ended ({} at t = {} s); reset() starts another",
                    reason.name(),
                    self.time()
                ),
            ));
        }
        // The readings of this step are drawn whether or not they were asked for.
        self.measure();
        let dt = self.scenario.dt;
        let plant = &mut self.plant;
        if catch_unwind(AssertUnwindSafe(|| plant.step(force, dt))).is_err() {
            self.end = Some(EndReason::EnginePanic);
            return Ok(self.state);
        }
        let next = self.plant.state();
        if !next.iter().all(|v| v.is_finite()) {
            // The plant diverged under this force (an absurd force blows up
            // the integrator or the engine): the episode ends on the last
            // finite state, which is what the step returns, so that no
            // state, observation or recording holds a NaN or an infinity.
            self.end = Some(EndReason::NonFinite);
            return Ok(self.state);
        }
        self.k += 1;
        self.state = next;
        self.touch = self.plant.debris_touch();
        self.reading = None;
        self.position_reading = None;
        self.end = self.end_here();
        Ok(self.state)
    }

    /// The end at the current step, if it is one.
    fn end_here(&self) -> Option<EndReason> {
        let s = &self.state;
        if s[PHI].abs() > self.fall_angle {
            Some(EndReason::Fallen)
        } else if s[P].abs() > self.scenario.track_half_length {
            Some(EndReason::OffTrack)
        } else if self.k == self.steps {
            Some(EndReason::Duration)
        } else {
            None
        }
    }
}

/// The plant and the sensor of `scenario` (validated), a panic of the
/// engine while building the world reported as an error.
fn build(scenario: &Scenario) -> Result<(Box<dyn Plant + Send>, Sensor)> {
    let plant = catch_unwind(|| scenario.build_plant()).unwrap_or_else(|_| {
        Err(Error::invalid(
            "scenario",
            "the physics engine panicked while building the plant",
        ))
    })?;
    let sensor = Sensor::new(
        scenario.sensor_noise,
        rng::stream(scenario.seed, 1),
        scenario.position_noise,
        rng::stream(scenario.seed, POSITION_SENSOR_STREAM),
    )?;
    Ok((plant, sensor))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::Observation;
    use crate::episode::{run_episode, ControllerKind, PlantKind};

    fn scenario(plant: PlantKind, controller: ControllerKind) -> Scenario {
        Scenario {
            plant,
            controller,
            duration: 1.0,
            n_particles: 50,
            sensor_noise: 0.01,
            seed: 5,
            ..Scenario::default()
        }
    }

    /// The loop of the module doc reproduces run_episode, row by row.
    #[test]
    fn a_loop_over_the_simulator_is_run_episode() {
        for plant in [PlantKind::Analytic, PlantKind::World] {
            for law in [ControllerKind::Pf, ControllerKind::Lqr] {
                let s = scenario(plant, law);
                let e = run_episode(&s).unwrap();
                let mut sim = Simulator::new(&s).unwrap();
                let mut c = s.build_controller().unwrap();
                let (mut angles, mut forces) = (vec![sim.state()[PHI]], Vec::new());
                while !sim.done() {
                    // Asking twice draws once.
                    let y = sim.observe();
                    assert_eq!(y.to_bits(), sim.observe().to_bits());
                    let f = c.force(&Observation {
                        angle: y,
                        position: sim.measure()[0],
                        state: sim.state(),
                    });
                    forces.push(f);
                    angles.push(sim.step(f).unwrap()[PHI]);
                }
                assert_eq!(e.end_reason, sim.end_reason());
                assert_eq!(format!("{angles:?}"), format!("{:?}", e.angle));
                let n = e.force.len() - 1;
                assert_eq!(format!("{forces:?}"), format!("{:?}", &e.force[..n]));
            }
        }
    }

    /// Regression guard for the sensor's stream: a step whose reading nobody
    /// asked for still draws it, so that later readings stay run_episode's.
    #[test]
    fn unasked_readings_are_drawn_all_the_same() {
        let s = scenario(PlantKind::Analytic, ControllerKind::None);
        let e = run_episode(&s).unwrap();
        let mut sim = Simulator::new(&s).unwrap();
        for _ in 0..10 {
            sim.step(0.0).unwrap();
        }
        assert_eq!(sim.observe().to_bits(), e.observed_angle[10].to_bits());
    }

    #[test]
    fn bad_forces_and_steps_past_the_end_are_errors_that_change_nothing() {
        let s = Scenario {
            duration: 0.04,
            ..scenario(PlantKind::Analytic, ControllerKind::None)
        };
        let mut sim = Simulator::new(&s).unwrap();
        for f in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let e = sim.step(f).unwrap_err();
            assert!(e.to_string().starts_with("force:"), "{e}");
        }
        assert_eq!(sim.step_index(), 0);
        sim.step(0.0).unwrap();
        sim.step(0.0).unwrap();
        assert_eq!(sim.end_reason(), Some(EndReason::Duration));
        let before = sim.state();
        let e = sim.step(0.0).unwrap_err();
        assert!(e.to_string().contains("ended"), "{e}");
        assert_eq!(sim.state(), before);
        assert_eq!(sim.step_index(), 2);
    }

    #[test]
    fn a_reset_starts_the_same_episode_again_or_another_seeds() {
        let s = scenario(PlantKind::World, ControllerKind::None);
        let mut sim = Simulator::new(&s).unwrap();
        let run = |sim: &mut Simulator| {
            let mut ys = Vec::new();
            while !sim.done() && ys.len() < 20 {
                ys.push(sim.observe());
                sim.step(1.0).unwrap();
            }
            ys
        };
        let first = run(&mut sim);
        sim.reset(None).unwrap();
        assert_eq!(run(&mut sim), first);
        sim.reset(Some(6)).unwrap();
        assert_ne!(run(&mut sim), first);
        assert_eq!(sim.scenario().seed, 6);
    }

    #[test]
    fn a_smaller_fall_angle_ends_the_episode_sooner() {
        let s = scenario(PlantKind::Analytic, ControllerKind::None);
        let mut sim = Simulator::with_fall_angle(&s, 0.2).unwrap();
        while !sim.done() {
            sim.step(0.0).unwrap();
        }
        assert_eq!(sim.end_reason(), Some(EndReason::Fallen));
        assert!(sim.state()[PHI].abs() > 0.2);
        let e = run_episode(&s).unwrap();
        assert!(e.len() > sim.step_index() + 1);
        for bad in [0.0, -1.0, 2.0, f64::NAN] {
            let e = Simulator::with_fall_angle(&s, bad).unwrap_err();
            assert!(e.to_string().starts_with("fall_angle:"), "{e}");
        }
    }

    #[test]
    fn episode_seeds_start_at_the_seed_and_then_differ() {
        assert_eq!(episode_seed(9, 0), 9);
        let seeds: std::collections::HashSet<u64> = (0..100).map(|j| episode_seed(9, j)).collect();
        assert_eq!(seeds.len(), 100);
        assert_ne!(episode_seed(9, 1), episode_seed(10, 1));
    }
}
