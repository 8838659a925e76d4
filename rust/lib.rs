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
//! * [`plant`]: the cart-pole of eqs (3)-(4) and its rapier2d world with debris;
//! * [`control`]: the laws of eqs (5)-(6) and (7)-(9), and an LQR baseline;
//! * [`episode`]: closed-loop episodes on either plant;
//! * [`rng`]: the seeded streams every random draw comes from.
//!
//! The core is plain Rust. The Python bindings live in `python/` and nowhere else.

#![warn(missing_docs)]

pub mod control;
pub mod episode;
pub mod error;
pub mod filter;
pub mod model;
pub mod plant;
pub mod rng;

mod python;

pub use error::{Error, Result};
