//! [`EnvBatch`]: many [`Simulator`]s stepped together as a reinforcement-learning
//! environment, in one call across a thread pool: the engine of the Python
//! package's gymnasium environments.
//!
//! Each sub-environment is one simulator of the same scenario with its own
//! seed sequence: episode j of sub-environment i runs with seed
//! [`episode_seed`]`(seed_i, j)`. A step gives each sub-environment an
//! observation, a reward of +1 (CartPole's convention: every step taken
//! counts, the last one included), and whether the episode terminated (the
//! pole fell past the fall angle, the cart left the track, the state became
//! non-finite or the engine panicked) or was truncated (the scenario's
//! duration).
//!
//! With autoreset (gymnasium's "next-step" mode), the step after an episode's
//! last one starts the next episode of that sub-environment instead: its force
//! is ignored, and it returns the new episode's first observation, reward 0,
//! neither terminated nor truncated. In the "same-step" mode
//! ([`EnvBatch::with_same_step`]) the step that ends an episode starts the next
//! at once: it returns the ended step's reward, terminated and truncated, the
//! new episode's first observation, and keeps the ended episode's last
//! observation and [`StepInfo`] as [`EnvBatch::finals`]. Without autoreset,
//! stepping an ended sub-environment is an error.
//!
//! An observation is never NaN: when the state becomes non-finite (the episode
//! then ends, terminated), the sub-environment's observation stays the last
//! finite one.
//!
//! A sub-environment's results do not depend on the number of threads, nor on
//! the other sub-environments: sub-environment i seeded `s` steps exactly as a
//! batch of one seeded `s`.

use rayon::prelude::*;

use super::kinds::EndReason;
use super::sim::{episode_seed, Simulator};
use super::Scenario;
use crate::named::named_enum;
use crate::plant::{BodyPose, State, PHI};
use crate::pool::pool_of;
use crate::{Error, Result};

/// The most sub-environments a batch may hold.
pub const MAX_ENVS: usize = 1 << 16;

/// The most steps of an episode a sub-environment keeps the forces of, for a
/// copy ([`EnvBatch::snapshot`]): 800 KB a sub-environment at most. A longer
/// episode cannot be copied until it ends (100 times the registered
/// environments' 1000 steps).
pub const MAX_REPLAY_STEPS: usize = 100_000;

named_enum! {
    /// What a sub-environment observes.
    pub enum ObservationMode ("observation") {
        /// The true state `[p, ṗ, φ, φ̇]`.
        State = "state",
        /// The sensor's φ alone (with the scenario's sensor noise): an
        /// estimator must do the rest, the paper's setting.
        Angle = "angle",
        /// The measurement `[p̃, φ̃]` (with the scenario's `position_noise`
        /// and `sensor_noise`): a partially observed cart-pole.
        Measurement = "measurement",
    }
}

impl ObservationMode {
    /// The number of values an observation holds.
    pub fn dim(self) -> usize {
        match self {
            ObservationMode::State => 4,
            ObservationMode::Angle => 1,
            ObservationMode::Measurement => 2,
        }
    }
}

/// How an action becomes the force on the cart.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ActionKind {
    /// The action is the force, N (any finite value).
    Force,
    /// An action a pushes with `a · max_force` N, a clipped to [-1, 1] (the
    /// action space's bounds, as gymnasium's `ClipAction` would: a Gaussian
    /// policy's sample outside them is a push at the limit, not an error).
    Continuous {
        /// N, finite and > 0.
        max_force: f64,
    },
    /// Action 0 pushes with `-force` N and action 1 with `+force` N.
    Discrete {
        /// N, finite and > 0.
        force: f64,
    },
}

impl ActionKind {
    fn validate(self) -> Result<()> {
        match self {
            ActionKind::Force => Ok(()),
            ActionKind::Continuous { max_force: f } | ActionKind::Discrete { force: f } => {
                crate::check::check_positive("max_force", f).map(drop)
            }
        }
    }

    /// The force of action `a`, or why `a` is not an action.
    fn force(self, a: f64) -> std::result::Result<f64, String> {
        match self {
            ActionKind::Force if a.is_finite() => Ok(a),
            ActionKind::Force => Err(format!("must be finite, got {a}")),
            ActionKind::Continuous { max_force } if a.is_finite() => {
                Ok(a.clamp(-1.0, 1.0) * max_force)
            }
            ActionKind::Continuous { max_force } => Err(format!(
                "must be a finite number (the force as a fraction of max_force = {max_force} N, \
                 clipped to [-1, 1]), got {a}"
            )),
            ActionKind::Discrete { force } if a == 0.0 => Ok(-force),
            ActionKind::Discrete { force } if a == 1.0 => Ok(force),
            ActionKind::Discrete { .. } => Err(format!("must be 0 or 1, got {a}")),
        }
    }
}

/// What a sub-environment's info holds: its time (s), why its episode ended
/// (None while it runs), its debris contacts and its episode's seed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepInfo {
    /// s, the simulator's time.
    pub time: f64,
    /// Why the episode ended, if it has.
    pub end_reason: Option<EndReason>,
    /// The cart's debris contacts now.
    pub contacts: usize,
    /// The episode's seed.
    pub seed: u64,
}

impl StepInfo {
    fn of(sim: &Simulator) -> Self {
        Self {
            time: sim.time(),
            end_reason: sim.end_reason(),
            contacts: sim.debris_contacts(),
            seed: sim.scenario().seed,
        }
    }
}

/// One sub-environment and its last results.
#[derive(Debug)]
struct Slot {
    sim: Simulator,
    /// The batch's scenario, whose episodes (by seed) this slot runs.
    base: Scenario,
    seed: u64,
    episode: u64,
    obs: [f64; 4],
    reward: f64,
    terminated: bool,
    truncated: bool,
    /// In the same-step mode, the last observation and info of an episode
    /// that the last step ended (and the next one then started).
    last: Option<([f64; 4], StepInfo)>,
    /// Where the current episode started, if a reset gave its start.
    start_at: Option<State>,
    /// The forces of the current episode's steps, N: with its seed and start,
    /// all that a copy needs to replay it bit for bit ([`EnvBatch::snapshot`]).
    forces: Vec<f64>,
}

/// A sub-environment as [`EnvBatch::snapshot`] gives it: its seed sequence and
/// episode, where the episode started if a reset said, the forces of its steps
/// so far, and its last step's results.
#[derive(Debug, Clone, PartialEq)]
pub struct SlotState {
    /// The seed of the sub-environment's sequence.
    pub seed: u64,
    /// The episode's index in it.
    pub episode: u64,
    /// The start a reset gave the episode (None: the scenario's).
    pub start_at: Option<State>,
    /// N, the forces of the episode's steps.
    pub forces: Vec<f64>,
    /// The last step's reward.
    pub reward: f64,
    /// Whether the last step terminated an episode.
    pub terminated: bool,
    /// Whether the last step truncated one.
    pub truncated: bool,
    /// In the same-step mode, the episode the last step ended.
    pub last: Option<([f64; 4], StepInfo)>,
}

impl Slot {
    fn observe(&mut self, mode: ObservationMode) {
        let s = self.sim.state();
        let obs = match mode {
            ObservationMode::State => s,
            ObservationMode::Angle => {
                // The sensor's reading of a non-finite state is not drawn.
                let y = if s[PHI].is_finite() {
                    self.sim.observe()
                } else {
                    f64::NAN
                };
                [y, 0.0, 0.0, 0.0]
            }
            ObservationMode::Measurement => {
                let [p, phi] = if s.iter().all(|v| v.is_finite()) {
                    self.sim.measure()
                } else {
                    [f64::NAN; 2]
                };
                [p, phi, 0.0, 0.0]
            }
        };
        if obs.iter().all(|v| v.is_finite()) {
            self.obs = obs;
        }
    }

    fn start(&mut self, mode: ObservationMode) -> Result<()> {
        // From the batch's scenario, not the last episode's (which a reset at
        // a given start changed).
        let mut s = self.base.clone();
        s.seed = episode_seed(self.seed, self.episode);
        self.sim.reset_onto(s)?;
        self.start_at = None;
        self.restart(mode);
        Ok(())
    }

    /// The first step's results, after the simulator was reset.
    fn restart(&mut self, mode: ObservationMode) {
        self.last = None;
        self.forces.clear();
        self.reward = 0.0;
        self.terminated = false;
        self.truncated = false;
        self.observe(mode);
    }

    fn step(&mut self, force: f64, mode: ObservationMode, same_step: bool) -> Result<()> {
        self.last = None;
        if self.sim.done() {
            self.episode += 1;
            return self.start(mode);
        }
        self.sim.step(force)?;
        // Past the cap the forces are not kept: the episode cannot be copied
        // (the sim's step index says how many it has run).
        if self.forces.len() < MAX_REPLAY_STEPS {
            self.forces.push(force);
        }
        self.reward = 1.0;
        let end = self.sim.end_reason();
        self.truncated = end == Some(EndReason::Duration);
        self.terminated = end.is_some() && !self.truncated;
        self.observe(mode);
        if same_step && end.is_some() {
            let ended = (self.obs, StepInfo::of(&self.sim));
            let (reward, terminated, truncated) = (self.reward, self.terminated, self.truncated);
            self.episode += 1;
            self.start(mode)?;
            (self.reward, self.terminated, self.truncated) = (reward, terminated, truncated);
            self.last = Some(ended);
        }
        Ok(())
    }
}

/// Sub-environments of one scenario, stepped together.
#[derive(Debug)]
pub struct EnvBatch {
    slots: Vec<Slot>,
    /// The forces of the last step's actions, N (reused from step to step).
    forces: Vec<f64>,
    action: ActionKind,
    mode: ObservationMode,
    autoreset: bool,
    /// With autoreset: gymnasium's same-step mode instead of next-step.
    same_step: bool,
    threads: Option<usize>,
    /// rad: where the pole counts as fallen.
    fall_angle: f64,
    /// With `threads` None, the fewest sub-environments that step on the
    /// pool rather than on the calling thread ([`ANALYTIC_PARALLEL_FROM`] for
    /// the analytic plant, 2 for the world).
    parallel_from: usize,
}

/// With `threads` None, a batch of fewer analytic sub-environments than this
/// steps on the calling thread: an analytic step costs about 1 µs, and
/// splitting a batch's across the pool costs more than it saves below it (2
/// cores, 2026-12-20: 65 against 91 µs a step at 64, 193 against 155 at 256).
/// The results do not depend on it.
pub const ANALYTIC_PARALLEL_FROM: usize = 128;

impl EnvBatch {
    /// `n` sub-environments of `scenario`, the pole falling past `fall_angle`
    /// (rad, in (0, π/2]), observing `mode`, pushed by `action`s; `autoreset` as the module doc
    /// says; `threads` worker threads for a step (None: one per core; 1:
    /// the calling thread alone). The sub-environments start seeded with
    /// `scenario.seed + i`; [`Self::reset`] seeds them anew.
    ///
    /// # Errors
    /// For a bad scenario, fall angle or thread count, `n` outside
    /// `[1, MAX_ENVS]`, or a scenario whose episode ends at t = 0.
    pub fn new(
        scenario: &Scenario,
        n: usize,
        fall_angle: f64,
        mode: ObservationMode,
        action: ActionKind,
        autoreset: bool,
        threads: Option<usize>,
    ) -> Result<Self> {
        action.validate()?;
        if !(1..=MAX_ENVS).contains(&n) {
            return Err(Error::invalid(
                "num_envs",
                format!("must lie in [1, {MAX_ENVS}], got {n}"),
            ));
        }
        if let Some(t) = threads {
            pool_of(t)?;
        }
        let first = Simulator::with_fall_angle(scenario, fall_angle)?;
        if let Some(reason) = first.end_reason() {
            return Err(Error::invalid(
                "scenario",
                format!(
                    "the episode ends at t = 0 ({}): initial_angle beyond the fall angle, or a duration under dt",
                    reason.name()
                ),
            ));
        }
        let mut slots = Vec::new();
        slots
            .try_reserve_exact(n)
            .map_err(|_| Error::invalid("num_envs", "more memory than can be allocated"))?;
        let mut first = Some(first);
        for i in 0..n {
            let sim = match first.take() {
                Some(sim) => sim,
                None => Simulator::with_fall_angle(scenario, fall_angle)?,
            };
            slots.push(Slot {
                sim,
                base: scenario.clone(),
                seed: scenario.seed.wrapping_add(i as u64),
                episode: 0,
                obs: [0.0; 4],
                reward: 0.0,
                terminated: false,
                truncated: false,
                last: None,
                start_at: None,
                forces: Vec::new(),
            });
        }
        let mut batch = Self {
            forces: vec![0.0; n],
            slots,
            action,
            mode,
            autoreset,
            same_step: false,
            threads,
            fall_angle,
            parallel_from: match scenario.plant {
                crate::episode::PlantKind::Analytic => ANALYTIC_PARALLEL_FROM,
                crate::episode::PlantKind::World => 2,
            },
        };
        batch.each(|slot, _| slot.start(mode), &[])?;
        Ok(batch)
    }

    /// The batch in gymnasium's same-step autoreset mode (`on`), or its
    /// next-step mode (the default); see the module doc.
    ///
    /// # Errors
    /// The same-step mode of a batch without autoreset.
    pub fn with_same_step(mut self, on: bool) -> Result<Self> {
        if on && !self.autoreset {
            return Err(Error::invalid(
                "autoreset_mode",
                "the same-step mode needs autoreset",
            ));
        }
        self.same_step = on;
        Ok(self)
    }

    /// Whether the batch autoresets in the same-step mode.
    pub fn same_step(&self) -> bool {
        self.same_step
    }

    /// Each sub-environment's info now.
    pub fn infos(&self) -> Vec<StepInfo> {
        self.slots.iter().map(|s| StepInfo::of(&s.sim)).collect()
    }

    /// In the same-step mode, each sub-environment's ended episode of the
    /// last step, if the step ended one: its last observation and info.
    pub fn finals(&self) -> Vec<Option<([f64; 4], StepInfo)>> {
        self.slots.iter().map(|s| s.last).collect()
    }

    /// The number of sub-environments.
    pub fn len(&self) -> usize {
        self.slots.len()
    }

    /// Always false: a batch holds at least one sub-environment.
    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }

    /// What the sub-environments observe.
    pub fn mode(&self) -> ObservationMode {
        self.mode
    }

    /// Starts every sub-environment's episode again: with `seeds` (one a
    /// sub-environment), episode 0 of each; with None, each one's next
    /// episode.
    ///
    /// # Errors
    /// If `seeds` has the wrong length (nothing changes then), or the engine
    /// panics building a world.
    pub fn reset(&mut self, seeds: Option<&[u64]>) -> Result<()> {
        if let Some(seeds) = seeds {
            if seeds.len() != self.len() {
                return Err(Error::shape(
                    "seeds",
                    format!("expected {} seeds, got {}", self.len(), seeds.len()),
                ));
            }
            for (slot, &seed) in self.slots.iter_mut().zip(seeds) {
                slot.seed = seed;
                slot.episode = 0;
            }
        } else {
            for slot in &mut self.slots {
                slot.episode += 1;
            }
        }
        let mode = self.mode;
        self.each(|slot, _| slot.start(mode), &[])
    }

    /// [`Self::reset`], each sub-environment's new episode started at
    /// `starts[i]` exactly (`[p, ṗ, φ, φ̇]`, no `initial_spread`); its later
    /// episodes start as the scenario says.
    ///
    /// # Errors
    /// Checked before anything changes: `seeds` or `starts` of the wrong
    /// length, and a start that is not one (named `starts[i]`): a field out of
    /// its range, or an episode that would end at t = 0 (past the fall angle,
    /// off the track).
    pub fn reset_at(&mut self, seeds: Option<&[u64]>, starts: &[State]) -> Result<()> {
        let n = self.len();
        for (name, len) in [
            ("seeds", seeds.map_or(n, <[u64]>::len)),
            ("starts", starts.len()),
        ] {
            if len != n {
                return Err(Error::shape(name, format!("expected {n}, got {len}")));
            }
        }
        let mut sims = Vec::with_capacity(n);
        for (i, (slot, &x)) in self.slots.iter().zip(starts).enumerate() {
            let (seed, episode) = match seeds {
                Some(s) => (s[i], 0),
                None => (slot.seed, slot.episode + 1),
            };
            let mut s = slot.base.started_at(x);
            s.seed = episode_seed(seed, episode);
            let named = |e: Error| Error::invalid(format!("starts[{i}]"), e.to_string());
            let sim = Simulator::with_fall_angle(&s, self.fall_angle).map_err(named)?;
            if let Some(reason) = sim.end_reason() {
                return Err(Error::invalid(
                    format!("starts[{i}]"),
                    format!("the episode would end at t = 0 ({})", reason.name()),
                ));
            }
            sims.push((sim, seed, episode));
        }
        let mode = self.mode;
        for ((slot, (sim, seed, episode)), &x) in self.slots.iter_mut().zip(sims).zip(starts) {
            slot.sim = sim;
            slot.seed = seed;
            slot.episode = episode;
            slot.restart(mode);
            slot.start_at = Some(x);
        }
        Ok(())
    }

    /// Every sub-environment's state as [`SlotState`]s: what
    /// [`Self::restore`] needs to make a batch of the same scenario and
    /// options step on bit for bit.
    ///
    /// # Errors
    /// A sub-environment whose episode has run more than
    /// [`MAX_REPLAY_STEPS`] steps (named `num_envs[i]`): its forces were not
    /// all kept.
    pub fn snapshot(&self) -> Result<Vec<SlotState>> {
        if let Some(i) = self
            .slots
            .iter()
            .position(|s| s.sim.step_index() > s.forces.len())
        {
            return Err(Error::invalid(
                format!("num_envs[{i}]"),
                format!(
                    "its episode has run {} steps, more than the {MAX_REPLAY_STEPS} a copy \
                     replays; copy it after the episode ends",
                    self.slots[i].sim.step_index()
                ),
            ));
        }
        Ok(self
            .slots
            .iter()
            .map(|s| SlotState {
                seed: s.seed,
                episode: s.episode,
                start_at: s.start_at,
                forces: s.forces.clone(),
                reward: s.reward,
                terminated: s.terminated,
                truncated: s.truncated,
                last: s.last,
            })
            .collect())
    }

    /// Puts each sub-environment where `states` (a [`Self::snapshot`] of a
    /// batch of the same scenario and options) says, by replaying its
    /// episode from its start: the state, the debris, the generators, bit for
    /// bit.
    ///
    /// # Errors
    /// Checked before anything changes: `states` of the wrong length, or a
    /// state that does not replay (named `states[i]`).
    pub fn restore(&mut self, states: &[SlotState]) -> Result<()> {
        if states.len() != self.len() {
            return Err(Error::shape(
                "states",
                format!("expected {}, got {}", self.len(), states.len()),
            ));
        }
        let mode = self.mode;
        let mut slots = Vec::with_capacity(states.len());
        for (i, (slot, st)) in self.slots.iter().zip(states).enumerate() {
            let named = |e: Error| Error::invalid(format!("states[{i}]"), e.to_string());
            let mut s = match st.start_at {
                Some(x) => slot.base.started_at(x),
                None => slot.base.clone(),
            };
            s.seed = episode_seed(st.seed, st.episode);
            let sim = Simulator::with_fall_angle(&s, self.fall_angle).map_err(named)?;
            let mut new = Slot {
                sim,
                base: slot.base.clone(),
                seed: st.seed,
                episode: st.episode,
                obs: [0.0; 4],
                reward: 0.0,
                terminated: false,
                truncated: false,
                last: None,
                start_at: st.start_at,
                forces: Vec::new(),
            };
            new.restart(mode);
            for &f in &st.forces {
                new.sim.step(f).map_err(named)?;
                new.forces.push(f);
                new.observe(mode);
            }
            (new.reward, new.terminated, new.truncated) = (st.reward, st.terminated, st.truncated);
            new.last = st.last;
            slots.push(new);
        }
        self.slots = slots;
        Ok(())
    }

    /// Steps every sub-environment under its action, in parallel.
    ///
    /// # Errors
    /// Checked before anything changes: `actions` of the wrong length, an
    /// action that is not one (named by its index, `actions[i]`), or, without
    /// autoreset, a sub-environment whose episode has ended.
    pub fn step(&mut self, actions: &[f64]) -> Result<()> {
        if actions.len() != self.len() {
            return Err(Error::shape(
                "actions",
                format!("expected {} actions, got {}", self.len(), actions.len()),
            ));
        }
        for (i, (&a, f)) in actions.iter().zip(&mut self.forces).enumerate() {
            *f = self
                .action
                .force(a)
                .map_err(|reason| Error::invalid(format!("actions[{i}]"), reason))?;
        }
        if !self.autoreset {
            if let Some(i) = self.slots.iter().position(|s| s.sim.done()) {
                let sim = &self.slots[i].sim;
                return Err(Error::invalid(
                    "step",
                    format!(
                        "the episode has ended ({} at t = {} s); reset() starts another",
                        sim.end_reason().map_or("", EndReason::name),
                        sim.time()
                    ),
                ));
            }
        }
        let (mode, same_step) = (self.mode, self.same_step);
        let forces = std::mem::take(&mut self.forces);
        let r = self.each(|slot, f| slot.step(f, mode, same_step), &forces);
        self.forces = forces;
        r
    }

    /// Runs `f(slot, force_i)` on every slot, on the pool (`forces` empty:
    /// 0 for each). The first error, by index, is returned.
    fn each(
        &mut self,
        f: impl Fn(&mut Slot, f64) -> Result<()> + Sync,
        forces: &[f64],
    ) -> Result<()> {
        let force = |i: usize| forces.get(i).copied().unwrap_or(0.0);
        let small = self.threads.is_none() && self.slots.len() < self.parallel_from;
        if self.threads == Some(1) || self.slots.len() == 1 || small {
            return self
                .slots
                .iter_mut()
                .enumerate()
                .try_for_each(|(i, s)| f(s, force(i)));
        }
        let run = |slots: &mut [Slot]| {
            let results: Vec<Result<()>> = slots
                .par_iter_mut()
                .enumerate()
                .map(|(i, s)| f(s, force(i)))
                .collect();
            results.into_iter().collect::<Result<()>>()
        };
        match self.threads {
            Some(t) => pool_of(t)?.install(|| run(&mut self.slots)),
            None => run(&mut self.slots),
        }
    }

    /// Each sub-environment's observation, concatenated (`len() · mode().dim()`
    /// values).
    pub fn observations(&self) -> Vec<f64> {
        let d = self.mode.dim();
        self.slots
            .iter()
            .flat_map(|s| s.obs[..d].iter().copied())
            .collect()
    }

    /// Each sub-environment's last reward.
    pub fn rewards(&self) -> Vec<f64> {
        self.slots.iter().map(|s| s.reward).collect()
    }

    /// Whether each sub-environment's last step terminated its episode.
    pub fn terminated(&self) -> Vec<bool> {
        self.slots.iter().map(|s| s.terminated).collect()
    }

    /// Whether each sub-environment's last step truncated its episode.
    pub fn truncated(&self) -> Vec<bool> {
        self.slots.iter().map(|s| s.truncated).collect()
    }

    /// Sub-environment `i`'s simulator.
    ///
    /// # Errors
    /// For `i` out of range.
    pub fn simulator(&self, i: usize) -> Result<&Simulator> {
        self.slots.get(i).map(|s| &s.sim).ok_or_else(|| {
            Error::invalid(
                "index",
                format!("must be below {}, got {i}", self.slots.len()),
            )
        })
    }

    /// Sub-environment `i`'s bodies, for drawing a frame.
    ///
    /// # Errors
    /// For `i` out of range.
    pub fn poses(&self, i: usize) -> Result<Vec<BodyPose>> {
        Ok(self.simulator(i)?.poses())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::episode::{ControllerKind, PlantKind};

    fn scenario(plant: PlantKind) -> Scenario {
        Scenario {
            plant,
            controller: ControllerKind::None,
            duration: 0.3,
            sensor_noise: 0.01,
            seed: 40,
            ..Scenario::default()
        }
    }

    /// `n` sub-environments observing the angle, pushed by forces, autoreset.
    fn angles(s: &Scenario, n: usize, threads: Option<usize>) -> EnvBatch {
        let (mode, action) = (ObservationMode::Angle, ActionKind::Force);
        EnvBatch::new(s, n, FRAC_PI_2, mode, action, true, threads).unwrap()
    }

    /// The same-step mode: the step that ends an episode gives its reward and
    /// end, the next episode's first observation, and the ended one's last
    /// observation and info; the next-step mode's steps otherwise.
    #[test]
    fn the_same_step_mode_starts_the_next_episode_in_the_ending_step() {
        let s = scenario(PlantKind::Analytic);
        let mode = ObservationMode::State;
        let make = |same| {
            EnvBatch::new(&s, 1, 0.2, mode, ActionKind::Force, true, None)
                .unwrap()
                .with_same_step(same)
                .unwrap()
        };
        let (mut next, mut same) = (make(false), make(true));
        let steps = s.steps() as usize;
        for k in 1..=steps {
            next.step(&[0.5]).unwrap();
            same.step(&[0.5]).unwrap();
            if k < steps {
                assert_eq!(next.observations(), same.observations());
                assert_eq!(same.finals(), vec![None]);
            }
        }
        assert!(next.truncated()[0] && same.truncated()[0]);
        let [Some((last, info))] = same.finals()[..] else {
            panic!("no final observation")
        };
        assert_eq!(last.to_vec(), next.observations());
        assert_eq!(info.end_reason, Some(EndReason::Duration));
        assert_eq!(info.seed, episode_seed(40, 0));
        // The new episode is already under way: what next-step gives a step later.
        next.step(&[0.0]).unwrap();
        assert_eq!(same.observations(), next.observations());
        assert_eq!(same.infos()[0].seed, episode_seed(40, 1));
        let e = EnvBatch::new(&s, 1, 0.2, mode, ActionKind::Force, false, None)
            .unwrap()
            .with_same_step(true)
            .unwrap_err();
        assert!(e.to_string().starts_with("autoreset_mode:"), "{e}");
    }

    /// A batch restored from another's snapshot steps on as it does, in
    /// either autoreset mode, mid-episode and after an end.
    #[test]
    fn a_restored_batch_steps_on_bit_for_bit() {
        let s = scenario(PlantKind::World);
        let mode = ObservationMode::State;
        for same in [false, true] {
            let make = || {
                EnvBatch::new(&s, 2, 0.2, mode, ActionKind::Force, true, None)
                    .unwrap()
                    .with_same_step(same)
                    .unwrap()
            };
            let mut a = make();
            a.reset_at(Some(&[3, 4]), &[[0.0, 0.0, 0.05, 0.0]; 2])
                .unwrap();
            for k in 0..22 {
                a.step(&[0.3 * k as f64, -1.0]).unwrap();
            }
            let mut b = make();
            b.restore(&a.snapshot().unwrap()).unwrap();
            assert_eq!(b.snapshot().unwrap(), a.snapshot().unwrap());
            for k in 0..30 {
                let f = [0.2 * k as f64, 1.0];
                a.step(&f).unwrap();
                b.step(&f).unwrap();
                assert_eq!(a.observations(), b.observations());
                assert_eq!((a.rewards(), a.terminated()), (b.rewards(), b.terminated()));
                assert_eq!(a.finals(), b.finals());
            }
        }
    }

    /// An episode past the replay cap cannot be copied, and says so; the
    /// memory it keeps stays at the cap.
    #[test]
    fn an_episode_past_the_replay_cap_is_not_copied() {
        let s = Scenario {
            plant: PlantKind::Analytic,
            controller: ControllerKind::None,
            initial_angle: 0.0,
            duration: 0.02 * (MAX_REPLAY_STEPS as f64 + 10.0),
            ..Scenario::default()
        };
        let mode = ObservationMode::State;
        let mut b = EnvBatch::new(&s, 1, 0.2, mode, ActionKind::Force, true, None).unwrap();
        for _ in 0..MAX_REPLAY_STEPS {
            b.step(&[0.0]).unwrap();
        }
        assert_eq!(b.snapshot().unwrap()[0].forces.len(), MAX_REPLAY_STEPS);
        b.step(&[0.0]).unwrap();
        let e = b.snapshot().unwrap_err();
        assert!(
            e.to_string()
                .starts_with("num_envs[0]: its episode has run 100001"),
            "{e}"
        );
        assert_eq!(b.slots[0].forces.len(), MAX_REPLAY_STEPS);
    }

    /// A reset at given starts begins there exactly, the later episodes as
    /// the scenario says (drawn, with a spread); a bad start changes nothing.
    #[test]
    fn a_reset_at_a_start_begins_there_and_only_that_episode() {
        let s = Scenario {
            initial_angle: 0.0,
            initial_spread: (0.05, 0.05, 0.05, 0.05),
            ..scenario(PlantKind::Analytic)
        };
        let mode = ObservationMode::State;
        let mut b = EnvBatch::new(&s, 2, 0.2, mode, ActionKind::Force, true, None).unwrap();
        let x = [[0.1, -0.2, 0.03, 0.4], [0.0, 0.0, -0.1, 0.0]];
        b.reset_at(Some(&[7, 8]), &x).unwrap();
        assert_eq!(b.observations(), [x[0], x[1]].concat());
        let before = b.observations();
        for bad in [
            [0.0, 0.0, 0.5, 0.0],
            [0.0, 0.0, f64::NAN, 0.0],
            [9.0, 0.0, 0.0, 0.0],
        ] {
            let e = b.reset_at(None, &[x[0], bad]).unwrap_err();
            assert!(e.to_string().starts_with("starts[1]:"), "{e}");
            assert_eq!(b.observations(), before);
        }
        assert!(b.reset_at(None, &[x[0]]).is_err());
        // The next episode (1 of seed 7) is drawn from its own seed.
        b.reset(None).unwrap();
        let next = Scenario {
            seed: episode_seed(7, 1),
            ..s.clone()
        };
        assert_eq!(b.observations()[..4], next.initial_state());
        assert!(next.initial_state().iter().all(|v| v.abs() <= 0.05));
        assert_ne!(next.initial_state(), s.initial_state());
    }

    /// Sub-environment i of a batch steps as a batch of one seeded alike,
    /// across autoresets, whatever the threads.
    #[test]
    fn a_sub_environment_is_a_batch_of_one() {
        for plant in [PlantKind::Analytic, PlantKind::World] {
            let s = scenario(plant);
            let forces: Vec<Vec<f64>> = (0..40)
                .map(|t| (0..3).map(|i| ((t * 7 + i * 3) % 5) as f64 - 2.0).collect())
                .collect();
            let mut logs = Vec::new();
            for threads in [None, Some(1), Some(2)] {
                let mut b = angles(&s, 3, threads);
                b.reset(Some(&[7, 8, 9])).unwrap();
                let mut log = Vec::new();
                for f in &forces {
                    b.step(f).unwrap();
                    log.push((b.observations(), b.rewards(), b.terminated(), b.truncated()));
                }
                logs.push(format!("{log:?}"));
            }
            assert_eq!(logs[0], logs[1]);
            assert_eq!(logs[0], logs[2]);
            for i in 0..3 {
                let mut one = angles(&s, 1, None);
                one.reset(Some(&[7 + i as u64])).unwrap();
                let mut b = angles(&s, 3, None);
                b.reset(Some(&[7, 8, 9])).unwrap();
                let mut truncations = 0;
                for f in &forces {
                    one.step(&[f[i]]).unwrap();
                    b.step(f).unwrap();
                    assert_eq!(
                        one.observations()[0].to_bits(),
                        b.observations()[i].to_bits()
                    );
                    assert_eq!(one.truncated()[0], b.truncated()[i]);
                    truncations += usize::from(b.truncated()[i]);
                }
                // 0.3 s of 0.02 s steps, 15 steps then an autoreset: 40 steps
                // hold two whole episodes.
                assert_eq!(truncations, 2, "{plant:?}");
            }
        }
    }

    #[test]
    fn the_step_after_the_end_starts_the_next_episode() {
        let s = scenario(PlantKind::Analytic);
        let mut b = EnvBatch::new(
            &s,
            1,
            FRAC_PI_2,
            ObservationMode::State,
            ActionKind::Force,
            true,
            None,
        )
        .unwrap();
        let first = b.observations();
        assert_eq!(first, s.initial_state().to_vec());
        for _ in 0..15 {
            b.step(&[1.0]).unwrap();
            assert_eq!(b.rewards(), [1.0]);
        }
        assert_eq!((b.terminated(), b.truncated()), (vec![false], vec![true]));
        b.step(&[1.0]).unwrap();
        assert_eq!(b.observations(), first);
        assert_eq!(b.rewards(), [0.0]);
        assert_eq!((b.terminated(), b.truncated()), (vec![false], vec![false]));
        assert_eq!(b.simulator(0).unwrap().scenario().seed, episode_seed(40, 1));
    }

    #[test]
    fn bad_steps_are_errors_that_change_nothing() {
        let s = scenario(PlantKind::Analytic);
        let mut b = EnvBatch::new(
            &s,
            2,
            0.2,
            ObservationMode::State,
            ActionKind::Force,
            false,
            None,
        )
        .unwrap();
        let before = b.observations();
        assert!(b
            .step(&[1.0])
            .unwrap_err()
            .to_string()
            .starts_with("actions:"));
        let e = b.step(&[1.0, f64::NAN]).unwrap_err();
        assert!(e.to_string().starts_with("actions[1]:"), "{e}");
        assert_eq!(b.observations(), before);
        while !b.terminated()[0] && !b.truncated()[0] {
            b.step(&[0.0, 0.0]).unwrap();
        }
        assert!(b
            .step(&[0.0, 0.0])
            .unwrap_err()
            .to_string()
            .contains("ended"));
        for n in [0, MAX_ENVS + 1] {
            let e = EnvBatch::new(
                &s,
                n,
                0.2,
                ObservationMode::State,
                ActionKind::Force,
                false,
                None,
            )
            .unwrap_err();
            assert!(e.to_string().starts_with("num_envs:"), "{e}");
        }
        let late = Scenario {
            initial_angle: 0.3,
            ..s
        };
        let e = EnvBatch::new(
            &late,
            1,
            0.2,
            ObservationMode::State,
            ActionKind::Force,
            false,
            None,
        )
        .unwrap_err();
        assert!(e.to_string().contains("t = 0"), "{e}");
    }

    #[test]
    fn actions_map_to_forces_and_anything_else_is_refused_by_index() {
        let c = ActionKind::Continuous { max_force: 20.0 };
        assert_eq!(c.force(-0.5), Ok(-10.0));
        assert_eq!(c.force(1.0), Ok(20.0));
        // Beyond the bounds, the push at the limit.
        assert_eq!(c.force(1.000_000_1), Ok(20.0));
        assert_eq!(c.force(-3e38), Ok(-20.0));
        let d = ActionKind::Discrete { force: 10.0 };
        assert_eq!((d.force(0.0), d.force(1.0)), (Ok(-10.0), Ok(10.0)));
        for (kind, bad) in [
            (c, f64::NAN),
            (c, f64::INFINITY),
            (c, f64::NEG_INFINITY),
            (d, 0.5),
            (d, 2.0),
            (d, -1.0),
        ] {
            assert!(kind.force(bad).is_err(), "{kind:?} {bad}");
        }
        let s = scenario(PlantKind::Analytic);
        let mut b = EnvBatch::new(&s, 2, 0.2, ObservationMode::State, d, true, None).unwrap();
        let e = b.step(&[1.0, 3.0]).unwrap_err();
        assert!(
            e.to_string().starts_with("actions[1]: must be 0 or 1"),
            "{e}"
        );
        let e = EnvBatch::new(
            &s,
            2,
            0.2,
            ObservationMode::State,
            ActionKind::Discrete { force: 0.0 },
            true,
            None,
        )
        .unwrap_err();
        assert!(e.to_string().starts_with("max_force:"), "{e}");
    }

    use std::f64::consts::FRAC_PI_2;
}
