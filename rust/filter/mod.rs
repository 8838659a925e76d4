//! Particle filters: importance weights, resampling, the bootstrap filter
//! (section III) and the likelihood-sharing filter (section IV).

pub mod bootstrap;
pub mod compiled;
pub mod exp;
pub mod resample;
pub mod shared;
pub mod sort;
pub mod weights;

pub use bootstrap::{
    run_batched, BootstrapConfig, BootstrapFilter, BootstrapOutput, BootstrapState, StepReport,
};
pub use resample::{resample, resample_from_uniforms, Scheme};
pub use shared::{SharedConfig, SharedLikelihoodFilter, SharedOptions, SharedState};
pub use weights::{effective_sample_size, log_sum_exp, normalise, Normalisation};
