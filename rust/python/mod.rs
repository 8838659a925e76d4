//! The Python extension `pfpendulum._core`: the only pyo3 and numpy code of the crate.
//!
//! One file per area of the core, mirroring its modules. A wrapper owns one core
//! value and does three things: convert the arguments, call the core, convert
//! the results. Errors map to Python exceptions in `error.rs` alone.

use pyo3::prelude::*;

mod control;
mod convert;
mod episode;
mod error;
mod field;
mod filter;
mod model;
mod plant;
mod python_model;
mod sim;

/// The compiled core of pfpendulum.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    filter::register(m)?;
    model::register(m)?;
    plant::register(m)?;
    episode::register(m)?;
    control::register(m)?;
    sim::register(m)?;
    Ok(())
}
