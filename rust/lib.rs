//! # pfpendulum
//!
//! Particle filters and the likelihood-sharing filter of Saito & Kobayashi,
//! "A Study on Using Multiple Sets of Particle Filters to Control an Inverted
//! Pendulum" (WCECS 2013).
//!
//! * [`filter`]: log-weights, four resampling schemes, the bootstrap filter
//!   (section III) and the likelihood-sharing filter (section IV);
//! * [`model`]: the linear-Gaussian state-space model of eqs (1)-(2) and its
//!   exact Kalman filter, and the compiled model's C callbacks;
//! * [`plant`]: the cart-pole of eqs (3)-(4) and its rapier2d world with debris;
//! * [`control`]: the laws of eqs (5)-(6) and (7)-(9), and an LQR baseline;
//! * [`episode`]: closed-loop episodes on either plant;
//! * [`check`]: the rules a configuration's values obey, each stated once;
//! * [`rng`]: the seeded streams every random draw comes from;
//! * [`pool`]: the thread pools, one per thread count;
//! * [`named`]: the enums of named values (schemes, plants, laws, ...).
//!
//! The core is plain Rust. The Python bindings live in `python/` and nowhere
//! else, behind the default cargo feature `python`: `cargo test
//! --no-default-features` builds and tests the core without pyo3 or numpy.

#![warn(missing_docs)]

pub mod check;
pub mod control;
pub mod episode;
pub mod error;
pub mod filter;
pub mod model;
pub mod named;
pub mod plant;
pub mod pool;
pub mod rng;

#[cfg(feature = "python")]
mod python;

pub use error::{Error, Result};
