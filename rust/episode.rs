//! Closed-loop episodes: one Rust loop per episode, on either plant.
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

use rand::RngCore;

use crate::control::lqr::LqrConfig;
use crate::control::shared_pf::SharedPfConfig;
use crate::control::{
    Controller, EomController, LawOptions, LqrController, Observation, SharedPfController, Zero,
};
use crate::error::{check_finite, check_non_negative, check_positive};
use crate::plant::{
    named_enum, BodyPose, CartPole, CartPoleParams, DebrisConfig, Integrator, Plant, Sensor, State,
    WorldBuilder, P, PHI, PHI_DOT, P_DOT,
};
use crate::{rng, Error, Result};

named_enum! {
    /// Which plant an episode runs on.
    pub enum PlantKind ("plant") {
        /// Eqs (3)-(4) integrated by [`Scenario::integrator`].
        Analytic = "analytic",
        /// The rapier2d world with debris.
        World = "world",
    }
}

named_enum! {
    /// Which law controls the cart.
    pub enum ControllerKind ("controller") {
        /// Eqs (5)-(6).
        Eom = "eom",
        /// Eqs (7)-(9).
        Pf = "pf",
        /// The full-state LQR.
        Lqr = "lqr",
        /// No force.
        None = "none",
    }
}

named_enum! {
    /// Why an episode ended.
    pub enum EndReason ("end reason") {
        /// The duration was reached with the pole up and the cart on the track.
        Duration = "duration",
        /// |φ| exceeded π/2.
        Fallen = "fallen",
        /// |p| exceeded the track's half-length.
        OffTrack = "off_track",
        /// The state (or the controller's force) became non-finite.
        NonFinite = "non_finite",
        /// The physics engine panicked; the episode stopped where it was.
        EnginePanic = "engine_panic",
    }
}

/// The most control steps of one episode (`duration / dt`): 10 million, a
/// recording of about 800 MB.
pub const MAX_STEPS: usize = 10_000_000;

/// The most integration substeps a control step may have.
pub const MAX_SUBSTEPS: usize = 1000;

/// The most rapier solver iterations a world step may have.
pub const MAX_SOLVER_ITERATIONS: usize = 1000;

/// The most integration steps (control steps x substeps) an episode may take,
/// so that no accepted scenario runs for hours (about 10 minutes of the world
/// plant here, a minute of the analytic one).
pub const MAX_SUBSTEPS_TOTAL: usize = 40_000_000;

/// The largest sensor noise standard deviation, rad.
pub const MAX_SENSOR_NOISE: f64 = std::f64::consts::PI;

/// Everything an episode depends on. [`Default`] is the paper's setting where it
/// gives one (section V-A's cart-pole, 500 particles, eqs (7)-(9), 22 pieces of
/// 5 mm debris) and a documented choice elsewhere (docs/interpretation.md).
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// The plant. Default [`PlantKind::World`]: the paper's experiments ran in PhysX.
    pub plant: PlantKind,
    /// The law. Default [`ControllerKind::Pf`], the paper's method.
    pub controller: ControllerKind,
    /// The cart-pole's parameters. Default section V-A's.
    pub params: CartPoleParams,
    /// The analytic plant's integrator. Default RK4 (the world ignores it).
    pub integrator: Integrator,
    /// Integrator or rapier steps per control step. Default 4.
    pub substeps: usize,
    /// Rapier solver iterations per step (world only). Default 8.
    pub solver_iterations: usize,
    /// The cart's friction coefficient (world only). Default 0.
    pub cart_friction: f64,
    /// The ground's friction coefficient (world only). Default 0.8.
    pub ground_friction: f64,
    /// The debris (world only; the analytic plant has none and ignores this).
    /// Default 22 pieces of 5 mm (experiment 1).
    pub debris: DebrisConfig,
    /// Control period, s. Default 0.02.
    pub dt: f64,
    /// Episode length, s. Default 20.
    pub duration: f64,
    /// φ at t = 0, rad, |φ| < π/2. Default 0.1. The cart starts at rest at p = 0.
    pub initial_angle: f64,
    /// φ̇ at t = 0, rad/s. Default 0.
    pub initial_angular_velocity: f64,
    /// The track's half-length, m: |p| beyond it ends the episode. Default 5.
    pub track_half_length: f64,
    /// The sensor's noise standard deviation, rad. Default 0 (PhysX reads φ exactly).
    pub sensor_noise: f64,
    /// The seed of every random stream. Default 0.
    pub seed: u64,
    /// The readings of eqs (6) and (9) and the force limit.
    pub law: LawOptions,
    /// The "pf" law's filter and gain r.
    pub pf: SharedPfConfig,
    /// The LQR's weights.
    pub lqr: LqrConfig,
    /// Record every body's pose every this many control steps (and at the last
    /// row), for drawing frames; 0 records none. Default 0.
    pub pose_every: usize,
}

impl Default for Scenario {
    fn default() -> Self {
        Self {
            plant: PlantKind::World,
            controller: ControllerKind::Pf,
            params: CartPoleParams::default(),
            integrator: Integrator::Rk4,
            substeps: 4,
            solver_iterations: 8,
            cart_friction: 0.0,
            ground_friction: 0.8,
            debris: DebrisConfig {
                count: 22,
                ..DebrisConfig::default()
            },
            dt: 0.02,
            duration: 20.0,
            initial_angle: 0.1,
            initial_angular_velocity: 0.0,
            track_half_length: 5.0,
            sensor_noise: 0.0,
            seed: 0,
            law: LawOptions::default(),
            pf: SharedPfConfig::default(),
            lqr: LqrConfig::default(),
            pose_every: 0,
        }
    }
}

impl Scenario {
    /// Validates every field (all of them, whichever plant and controller are
    /// chosen), naming the one at fault.
    pub fn validate(&self) -> Result<()> {
        self.params.validate()?;
        if !(1..=MAX_SUBSTEPS).contains(&self.substeps) {
            return Err(Error::invalid(
                "substeps",
                format!("must lie in [1, {MAX_SUBSTEPS}], got {}", self.substeps),
            ));
        }
        if !(1..=MAX_SOLVER_ITERATIONS).contains(&self.solver_iterations) {
            return Err(Error::invalid(
                "solver_iterations",
                format!(
                    "must lie in [1, {MAX_SOLVER_ITERATIONS}], got {}",
                    self.solver_iterations
                ),
            ));
        }
        check_non_negative("cart_friction", self.cart_friction)?;
        check_non_negative("ground_friction", self.ground_friction)?;
        self.debris.validate()?;
        check_positive("dt", self.dt)?;
        check_positive("duration", self.duration)?;
        let steps = self.steps();
        if steps * self.substeps as f64 > MAX_SUBSTEPS_TOTAL as f64 {
            return Err(Error::invalid(
                "duration",
                format!(
                    "{} control steps of {} substeps exceed the cap of {MAX_SUBSTEPS_TOTAL} integration steps an episode",
                    steps, self.substeps
                ),
            ));
        }
        if !(1.0..=MAX_STEPS as f64).contains(&steps) {
            return Err(Error::invalid(
                "duration",
                format!(
                    "must be between dt and {MAX_STEPS} dt, got {} s at dt = {} s",
                    self.duration, self.dt
                ),
            ));
        }
        check_finite("initial_angle", self.initial_angle)?;
        if self.initial_angle.abs() >= FRAC_PI_2 {
            return Err(Error::invalid(
                "initial_angle",
                format!("must lie in (-pi/2, pi/2), got {}", self.initial_angle),
            ));
        }
        check_finite("initial_angular_velocity", self.initial_angular_velocity)?;
        check_positive("track_half_length", self.track_half_length)?;
        check_non_negative("sensor_noise", self.sensor_noise)?;
        if self.sensor_noise > MAX_SENSOR_NOISE {
            return Err(Error::invalid(
                "sensor_noise",
                format!(
                    "must not exceed {MAX_SENSOR_NOISE} rad (noise wider than a half turn measures nothing), got {}",
                    self.sensor_noise
                ),
            ));
        }
        self.law.validate()?;
        self.pf.filter.validate().map_err(rename_pf_error)?;
        check_positive("pf_gain", self.pf.gain)?;
        if self.pf.filter.ranges.len() != 2 {
            return Err(Error::shape("pf_ranges", "the pf law has two sets (φ̂, f̂)"));
        }
        for (i, &q) in self.lqr.q.iter().enumerate() {
            check_non_negative(&format!("lqr_q[{i}]"), q)?;
        }
        check_positive("lqr_r", self.lqr.r)?;
        Ok(())
    }

    /// The number of control steps, `duration / dt`, rounded to the nearest.
    fn steps(&self) -> f64 {
        (self.duration / self.dt).round()
    }

    /// The initial state `[0, 0, initial_angle, initial_angular_velocity]`.
    pub fn initial_state(&self) -> State {
        [0.0, 0.0, self.initial_angle, self.initial_angular_velocity]
    }

    /// The plant this scenario runs on, built afresh.
    pub fn build_plant(&self) -> Result<Box<dyn Plant + Send>> {
        Ok(match self.plant {
            PlantKind::Analytic => Box::new(CartPole::new(
                self.params,
                self.integrator,
                self.substeps,
                self.initial_state(),
            )?),
            PlantKind::World => Box::new(
                WorldBuilder::new()
                    .params(self.params)
                    .debris_config(self.debris)
                    .cart_friction(self.cart_friction)
                    .ground_friction(self.ground_friction)
                    .substeps(self.substeps)
                    .solver_iterations(self.solver_iterations)
                    .initial_state(self.initial_state())
                    .seed(self.seed)
                    .build()?,
            ),
        })
    }

    /// The controller this scenario runs, built afresh.
    pub fn build_controller(&self) -> Result<Box<dyn Controller + Send>> {
        Ok(match self.controller {
            ControllerKind::Eom => Box::new(EomController::new(self.params, self.law)?),
            ControllerKind::Pf => {
                let seed = rng::stream(self.seed, 2).next_u64();
                Box::new(SharedPfController::new(
                    self.params,
                    self.law,
                    self.pf.clone(),
                    seed,
                )?)
            }
            ControllerKind::Lqr => Box::new(LqrController::new(
                &self.params,
                self.dt,
                &self.lqr,
                self.law.force_limit,
            )?),
            ControllerKind::None => Box::new(Zero),
        })
    }
}

/// The filter's own field names are reported under the scenario's `pf_` names.
fn rename_pf_error(e: Error) -> Error {
    let name = match &e {
        Error::InvalidValue { argument, .. }
        | Error::Shape { argument, .. }
        | Error::UnknownName { argument, .. } => argument.clone(),
    };
    let renamed = match name.as_str() {
        "n_particles" => return e,
        "ranges[0]" => "pf_angle_range".into(),
        "ranges[1]" => "pf_force_range".into(),
        n if n.starts_with("process_std") => format!("pf_{n}"),
        "observation_std" => "pf_observation_std".into(),
        n => n.into(),
    };
    e.renamed(&renamed)
}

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
    /// The times (s) of the recorded frames ([`Scenario::pose_every`]).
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

    /// Rows recorded.
    pub fn len(&self) -> usize {
        self.time.len()
    }

    /// Whether nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }

    fn with_capacity(n: usize) -> Self {
        let v = || Vec::with_capacity(n);
        Self {
            time: v(),
            cart_position: v(),
            cart_velocity: v(),
            angle: v(),
            angular_velocity: v(),
            observed_angle: v(),
            force: v(),
            angle_estimate: v(),
            force_estimate: v(),
            debris_contacts: Vec::with_capacity(n),
            end_reason: None,
            pose_time: Vec::new(),
            poses: Vec::new(),
        }
    }

    fn push_state(&mut self, t: f64, s: &State, contacts: usize) {
        self.time.push(t);
        self.cart_position.push(s[P]);
        self.cart_velocity.push(s[P_DOT]);
        self.angle.push(s[PHI]);
        self.angular_velocity.push(s[PHI_DOT]);
        self.debris_contacts
            .push(u32::try_from(contacts).unwrap_or(u32::MAX));
    }

    /// Bodies per frame (0 when no frame was recorded).
    pub fn bodies_per_frame(&self) -> usize {
        self.poses
            .len()
            .checked_div(self.pose_time.len())
            .unwrap_or(0)
    }

    fn push_control(&mut self, observed: f64, force: f64, phi_hat: f64, f_hat: f64) {
        self.observed_angle.push(observed);
        self.force.push(force);
        self.angle_estimate.push(phi_hat);
        self.force_estimate.push(f_hat);
    }
}

/// Runs `scenario` to its end.
///
/// # Errors
/// Only for a bad configuration (validated before anything runs). Physics
/// blow-ups and engine panics end the episode with a reason instead.
pub fn run_episode(scenario: &Scenario) -> Result<Episode> {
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
    let mut episode = Episode::with_capacity(steps + 1);
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        closed_loop(
            scenario,
            steps,
            plant.as_mut(),
            controller.as_mut(),
            &mut sensor,
            &mut episode,
        )
    }));
    let reason = outcome.unwrap_or(EndReason::EnginePanic);
    // The panic may have struck between a state and its control: square the rows.
    let n = episode.time.len();
    episode.observed_angle.resize(n, f64::NAN);
    episode.force.resize(n, f64::NAN);
    episode.angle_estimate.resize(n, f64::NAN);
    episode.force_estimate.resize(n, f64::NAN);
    episode.end_reason = Some(reason);
    Ok(episode)
}

fn closed_loop(
    scenario: &Scenario,
    steps: usize,
    plant: &mut dyn Plant,
    controller: &mut dyn Controller,
    sensor: &mut Sensor,
    rec: &mut Episode,
) -> EndReason {
    let dt = scenario.dt;
    let mut contacts = 0;
    for k in 0..=steps {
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
        let every = scenario.pose_every;
        if every > 0 && (k % every == 0 || end.is_some()) {
            let frame = plant.poses();
            rec.poses.extend(frame);
            rec.pose_time.push(k as f64 * dt);
        }
        if let Some(reason) = end {
            rec.push_control(f64::NAN, f64::NAN, f64::NAN, f64::NAN);
            return reason;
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
            return EndReason::NonFinite;
        }
        plant.step(force, dt);
        contacts = plant.debris_contacts();
    }
    unreachable!("the loop returns at k == steps")
}

/// Runs every scenario, in parallel across episodes, and returns the episodes
/// in order. Each is exactly what [`run_episode`] returns: an episode's result
/// does not depend on the thread that ran it. `threads` is the number of worker
/// threads (None: rayon's default, one per core).
///
/// # Errors
/// If `threads` is `Some(0)` or the thread pool cannot be started.
pub fn run_episodes(
    scenarios: &[Scenario],
    threads: Option<usize>,
) -> Result<Vec<Result<Episode>>> {
    use rayon::prelude::*;
    let run = || scenarios.par_iter().map(run_episode).collect();
    match threads {
        None => Ok(run()),
        Some(0) => Err(Error::invalid("threads", "must be at least 1, got 0")),
        Some(n) => {
            // More threads than episodes would only idle (results do not depend
            // on the thread count).
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(n.min(scenarios.len().max(1)))
                .build()
                .map_err(|e| Error::invalid("threads", e.to_string()))?;
            Ok(pool.install(run))
        }
    }
}
