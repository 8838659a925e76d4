//! Closed-loop episodes: one Rust loop per episode, on either plant.
//!
//! * [`scenario`]: [`Scenario`], every setting of an episode, declared once;
//! * [`field`]: what a scenario field is made of (its type, rule and description);
//! * [`kinds`]: the names of plants, laws and end reasons;
//! * [`cost`]: the cost model that bounds every accepted scenario's run;
//! * [`sim`]: [`Simulator`], an episode's plant, sensor, clock and end, stepped
//!   from outside (the closed loop is written in terms of it);
//! * [`run`]: the closed loop of one episode;
//! * [`vector`]: [`EnvBatch`], many simulators stepped together as a
//!   reinforcement-learning environment;
//! * [`recorder`]: [`Episode`], what an episode records;
//! * [`batch`]: many episodes on one thread pool.

pub mod batch;
pub mod cost;
pub mod field;
pub mod kinds;
pub mod recorder;
pub mod run;
pub mod scenario;
pub mod sim;
pub mod vector;

pub use batch::{run_episodes, run_episodes_polling, MAX_THREADS};
pub use cost::MAX_STEPS;
pub use field::{Check, Field, FieldInfo};
pub use kinds::{ControllerKind, EndReason, EstimatorKind, PlantKind};
pub use recorder::Episode;
pub use run::{run_episode, run_episode_cancellable, run_episode_with};
// The bindings expand the declaration too; without them only scenario.rs does.
#[cfg(feature = "python")]
pub(crate) use scenario::scenario_fields;
pub use scenario::{
    Scenario, ESTIMATOR_STREAM, MAX_ESTIMATOR_PARTICLES, MAX_POSITION_NOISE, MAX_SENSOR_NOISE,
    MAX_SOLVER_ITERATIONS, MAX_SUBSTEPS,
};
pub use sim::{episode_seed, Simulator};
pub use vector::{ActionKind, EnvBatch, ObservationMode, MAX_ENVS};
