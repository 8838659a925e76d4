//! The Python extension `pfpendulum._core`: the only pyo3 and numpy code of the crate.
//!
//! One file per area of the core, mirroring its modules:
//!
//! * `filter.rs`: `crate::filter` (resampling, the bootstrap and shared filters);
//! * `model.rs`, `python_model.rs`: `crate::model`, and a model written in Python;
//! * `plant.rs`: `crate::plant` (the analytic cart-pole, the debris layout, poses);
//! * `control.rs`: `crate::control` (f1, the pole offset, `Controller`, and a
//!   Python controller as a core one);
//! * `scenario.rs`, `episode.rs`, `run.rs`, `sim.rs`, `vector.rs`:
//!   `crate::episode`'s scenario, recorder, run and batch, simulator and vector
//!   of simulators;
//! * the plumbing: `convert.rs` (arguments), `field.rs` (a Scenario field's
//!   Python type), `cell.rs` (a core value behind a mutex), `error.rs`.
//!
//! A wrapper owns one core value and does three things: convert the arguments,
//! call the core, convert the results. Every Python exception is made in
//! `error.rs`.

use pyo3::prelude::*;

mod cell;
mod compiled;
mod control;
mod convert;
mod episode;
mod error;
mod field;
mod filter;
mod model;
mod plant;
mod python_model;
mod run;
mod scenario;
mod sim;
mod vector;

/// The compiled core of pfpendulum.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    filter::register(m)?;
    compiled::register(m)?;
    model::register(m)?;
    plant::register(m)?;
    scenario::register(m)?;
    episode::register(m)?;
    run::register(m)?;
    control::register(m)?;
    sim::register(m)?;
    vector::register(m)?;
    Ok(())
}
