//! # pfpendulum
//!
//! Particle filters and the likelihood-sharing filter of Saito & Kobayashi,
//! "A Study on Using Multiple Sets of Particle Filters to Control an Inverted
//! Pendulum" (WCECS 2013).
//!
//! * [`filter`]: log-weights, four resampling schemes, the bootstrap filter
//!   (section III) and the likelihood-sharing filter (section IV);
//! * [`model`]: the linear-Gaussian state-space model of eqs (1)-(2) and its
//!   exact Kalman filter;
//! * [`rng`]: the seeded streams every random draw comes from.
//!
//! The core is plain Rust. The Python bindings live in `python/` and nowhere else.

#![warn(missing_docs)]

pub mod error;
pub mod filter;
pub mod model;
pub mod rng;

mod python;

pub use error::{Error, Result};
