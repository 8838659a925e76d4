//! Bindings of `crate::model::compiled`: the kernel of a
//! `pfpendulum.CompiledModel`, three numba `cfunc`s of the core's ABI.
//!
//! `_CompiledKernel` is private: `pfpendulum.CompiledModel` builds it from the
//! `cfunc`s it compiled itself, whose signatures it knows. It keeps them
//! alive, so that their addresses stay valid while a filter holds the kernel.

use pyo3::prelude::*;
use pyo3::types::PyTuple;

use super::error::{self, IntoPy};
use crate::model::compiled::{
    Callbacks, InitialFn, LogLikelihoodFn, Noise, TransitionFn, MAX_NOISE,
};

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<CompiledKernel>()?;
    m.add("MAX_NOISE", MAX_NOISE)?;
    Ok(())
}

/// The compiled callbacks of a ``CompiledModel`` (private: built by it).
#[pyclass(module = "pfpendulum._core", name = "_CompiledKernel", frozen)]
pub struct CompiledKernel {
    pub callbacks: Callbacks,
    /// The three ``cfunc`` objects, whose code the callbacks point into.
    cfuncs: Py<PyTuple>,
}

/// The address of a numba ``cfunc``, checked to be one of the expected
/// signature (its ``_sig``'s text).
fn address(cfunc: &Bound<'_, PyAny>, what: &str, signature: &str) -> PyResult<usize> {
    let class = cfunc.get_type();
    let qualified = format!("{}.{}", class.module()?, class.name()?);
    if qualified != "numba.core.ccallback.CFunc" {
        return Err(error::type_error(format!(
            "{what}: must be a numba cfunc, got {qualified}"
        )));
    }
    let sig = cfunc.getattr("_sig")?.str()?.to_string();
    if sig != signature {
        return Err(error::type_error(format!(
            "{what}: the cfunc's signature is {sig}, not the core's {signature}"
        )));
    }
    let address: usize = cfunc.getattr("address")?.extract()?;
    if address == 0 {
        return Err(error::value_error(format!(
            "{what}: the cfunc has no address"
        )));
    }
    Ok(address)
}

const INITIAL_SIG: &str = "(int64, float64*, int64, float64*, int64, \
                           float64*, int64, float64*, int64) -> int64";
const TRANSITION_SIG: &str = "(int64, int64, float64*, float64*, int64, \
                              float64*, int64, float64*, int64, \
                              float64*, int64) -> int64";
const LOG_LIKELIHOOD_SIG: &str = "(int64, int64, float64*, int64, float64*, \
                                  int64, float64*, int64, float64*) -> int64";

#[pymethods]
impl CompiledKernel {
    #[new]
    #[pyo3(signature = (
        initial, transition, log_likelihood, state_dim, initial_noise, noise, observation_dim = 0
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        initial: &Bound<'_, PyAny>,
        transition: &Bound<'_, PyAny>,
        log_likelihood: &Bound<'_, PyAny>,
        state_dim: usize,
        initial_noise: (usize, usize),
        noise: (usize, usize),
        observation_dim: usize,
    ) -> PyResult<Self> {
        let a = address(initial, "initial", INITIAL_SIG)?;
        let b = address(transition, "transition", TRANSITION_SIG)?;
        let c = address(log_likelihood, "log_likelihood", LOG_LIKELIHOOD_SIG)?;
        let noise_of = |(normals, uniforms)| Noise { normals, uniforms };
        // SAFETY: each address is that of a numba cfunc whose signature was
        // just checked to be the ABI's; numba's code is thread-safe for
        // functions that keep no global state (CompiledModel's docs require
        // it), and the cfunc objects are kept for the kernel's lifetime.
        let callbacks = unsafe {
            Callbacks::new(
                std::mem::transmute::<usize, InitialFn>(a),
                std::mem::transmute::<usize, TransitionFn>(b),
                std::mem::transmute::<usize, LogLikelihoodFn>(c),
                state_dim,
                noise_of(initial_noise),
                noise_of(noise),
            )
        }
        .py()?
        .with_observation_dim((observation_dim > 0).then_some(observation_dim));
        let cfuncs = PyTuple::new(py, [initial, transition, log_likelihood])?.unbind();
        Ok(Self { callbacks, cfuncs })
    }

    /// The three cfuncs.
    #[getter]
    fn cfuncs(&self, py: Python<'_>) -> Py<PyTuple> {
        self.cfuncs.clone_ref(py)
    }
}
