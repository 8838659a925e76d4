//! A state-space model made of three compiled C callbacks, each called over a
//! block of particles: what `pfpendulum.CompiledModel` hands the core (numba
//! `cfunc`s), and what a Rust caller can build from `extern "C"` functions.
//!
//! # The callbacks' signatures (the ABI)
//!
//! Every array is row-major float64; `n` is the block's number of particles
//! (rows), `d` the state dimension, `p` the length of the parameter vector.
//!
//! ```text
//! int64 initial(int64 n, double *x, int64 d, const double *params, int64 p,
//!               const double *z, int64 nz, const double *u, int64 nu)
//! int64 transition(int64 t, int64 n, const double *x_prev, double *x, int64 d,
//!                  const double *params, int64 p,
//!                  const double *z, int64 nz, const double *u, int64 nu)
//! int64 log_likelihood(int64 t, int64 n, const double *x, int64 d,
//!                      const double *y, int64 dy, const double *params, int64 p,
//!                      double *out)
//! ```
//!
//! `initial` writes x_0 into the `n × d` rows of `x`; `transition` writes x_t
//! into `x` given x_{t-1} in `x_prev`; `log_likelihood` writes log p(y_t | x_t)
//! into `out` (`n` values). `z` holds `nz` standard normals a particle and `u`
//! `nu` uniforms on [0, 1) a particle (`n × nz` and `n × nu`, row-major), drawn
//! by the filter from its own seeded streams: a callback draws no random
//! number of its own, so that a run is a pure function of (model, parameters,
//! seed), whatever the number of threads. A callback returns 0, or `i + 1`
//! when its computation for the block's particle `i` failed (a numba
//! exception); it must be safe to call from several threads at once, on
//! disjoint blocks.

use crate::{Error, Result};

/// `initial`'s C signature (see the module).
pub type InitialFn = unsafe extern "C" fn(
    n: i64,
    x: *mut f64,
    d: i64,
    params: *const f64,
    p: i64,
    z: *const f64,
    nz: i64,
    u: *const f64,
    nu: i64,
) -> i64;

/// `transition`'s C signature (see the module).
pub type TransitionFn = unsafe extern "C" fn(
    t: i64,
    n: i64,
    x_prev: *const f64,
    x: *mut f64,
    d: i64,
    params: *const f64,
    p: i64,
    z: *const f64,
    nz: i64,
    u: *const f64,
    nu: i64,
) -> i64;

/// `log_likelihood`'s C signature (see the module).
pub type LogLikelihoodFn = unsafe extern "C" fn(
    t: i64,
    n: i64,
    x: *const f64,
    d: i64,
    y: *const f64,
    dy: i64,
    params: *const f64,
    p: i64,
    out: *mut f64,
) -> i64;

/// The most noise values of either kind a particle may declare for one call
/// (a block of 2048 particles then holds 16 MiB of each kind, a thread).
pub const MAX_NOISE: usize = 1 << 10;

/// How many standard normals and uniforms a callback receives a particle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Noise {
    /// Standard normals a particle.
    pub normals: usize,
    /// Uniforms on [0, 1) a particle.
    pub uniforms: usize,
}

impl Noise {
    fn check(&self, argument: &str) -> Result<()> {
        for (what, v) in [("normals", self.normals), ("uniforms", self.uniforms)] {
            if v > MAX_NOISE {
                return Err(Error::invalid(
                    format!("{argument}{what}"),
                    format!("must be at most {MAX_NOISE} a particle, got {v}"),
                ));
            }
        }
        Ok(())
    }
}

/// One of the three callbacks, for errors.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// The initial draw.
    Initial,
    /// The transition.
    Transition,
    /// The observation's log-density.
    LogLikelihood,
}

impl Method {
    /// The method's name, as the Python model names it.
    pub fn name(self) -> &'static str {
        match self {
            Method::Initial => "initial",
            Method::Transition => "transition",
            Method::LogLikelihood => "log_likelihood",
        }
    }
}

/// The three callbacks and what they declare.
#[derive(Debug, Clone, Copy)]
pub struct Callbacks {
    initial: InitialFn,
    transition: TransitionFn,
    log_likelihood: LogLikelihoodFn,
    state_dim: usize,
    initial_noise: Noise,
    noise: Noise,
    observation_dim: Option<usize>,
}

impl Callbacks {
    /// The callbacks of a model with states of `state_dim` values, whose
    /// initial draw takes `initial_noise` and whose transition takes `noise`.
    ///
    /// # Safety
    /// Each function has the signature of the module's ABI, keeps to the
    /// arrays it is given (their sizes are as the ABI says), is safe to call
    /// from several threads at once on disjoint outputs, and stays valid for
    /// as long as any copy of these callbacks (or a model holding them) is
    /// used.
    ///
    /// # Errors
    /// If `state_dim` is 0 or a noise count exceeds [`MAX_NOISE`].
    pub unsafe fn new(
        initial: InitialFn,
        transition: TransitionFn,
        log_likelihood: LogLikelihoodFn,
        state_dim: usize,
        initial_noise: Noise,
        noise: Noise,
    ) -> Result<Self> {
        if state_dim == 0 {
            return Err(Error::invalid("state_dim", "must be at least 1, got 0"));
        }
        initial_noise.check("initial_")?;
        noise.check("")?;
        Ok(Self {
            initial,
            transition,
            log_likelihood,
            state_dim,
            initial_noise,
            noise,
            observation_dim: None,
        })
    }

    /// The same callbacks, accepting only observations of `dim` values a
    /// row (None: any).
    #[must_use]
    pub fn with_observation_dim(mut self, dim: Option<usize>) -> Self {
        self.observation_dim = dim;
        self
    }

    /// The row length of the observations accepted (None: any).
    pub fn observation_dim(&self) -> Option<usize> {
        self.observation_dim
    }

    /// The state dimension d.
    pub fn state_dim(&self) -> usize {
        self.state_dim
    }

    /// The noise of the initial draw, a particle.
    pub fn initial_noise(&self) -> Noise {
        self.initial_noise
    }

    /// The noise of a transition, a particle.
    pub fn noise(&self) -> Noise {
        self.noise
    }

    /// `initial` over the rows of `x`; its status.
    pub(crate) fn initial(&self, x: &mut [f64], params: &[f64], z: &[f64], u: &[f64]) -> i64 {
        let (d, nz) = (self.state_dim, self.initial_noise);
        debug_assert_eq!(x.len() % d, 0);
        // SAFETY: the promise of `new`; the slices have the ABI's sizes.
        unsafe {
            (self.initial)(
                (x.len() / d) as i64,
                x.as_mut_ptr(),
                d as i64,
                params.as_ptr(),
                params.len() as i64,
                z.as_ptr(),
                nz.normals as i64,
                u.as_ptr(),
                nz.uniforms as i64,
            )
        }
    }

    /// `transition` from the rows of `x_prev` into those of `x`; its status.
    pub(crate) fn transition(
        &self,
        t: usize,
        x_prev: &[f64],
        x: &mut [f64],
        params: &[f64],
        z: &[f64],
        u: &[f64],
    ) -> i64 {
        let (d, nz) = (self.state_dim, self.noise);
        debug_assert_eq!(x_prev.len(), x.len());
        // SAFETY: the promise of `new`; the slices have the ABI's sizes.
        unsafe {
            (self.transition)(
                t as i64,
                (x.len() / d) as i64,
                x_prev.as_ptr(),
                x.as_mut_ptr(),
                d as i64,
                params.as_ptr(),
                params.len() as i64,
                z.as_ptr(),
                nz.normals as i64,
                u.as_ptr(),
                nz.uniforms as i64,
            )
        }
    }

    /// `log_likelihood` of `y` for the rows of `x` into `out`; its status.
    pub(crate) fn log_likelihood(
        &self,
        t: usize,
        x: &[f64],
        y: &[f64],
        params: &[f64],
        out: &mut [f64],
    ) -> i64 {
        let d = self.state_dim;
        debug_assert_eq!(x.len(), out.len() * d);
        // SAFETY: the promise of `new`; the slices have the ABI's sizes.
        unsafe {
            (self.log_likelihood)(
                t as i64,
                out.len() as i64,
                x.as_ptr(),
                d as i64,
                y.as_ptr(),
                y.len() as i64,
                params.as_ptr(),
                params.len() as i64,
                out.as_mut_ptr(),
            )
        }
    }
}

/// A compiled model: its callbacks and its parameter vector.
#[derive(Debug, Clone)]
pub struct CompiledModel {
    callbacks: Callbacks,
    params: Vec<f64>,
}

impl CompiledModel {
    /// The model of `callbacks` at `params`.
    ///
    /// # Errors
    /// If a parameter is NaN or infinite (named `params[i]`).
    pub fn new(callbacks: Callbacks, params: Vec<f64>) -> Result<Self> {
        if let Some(i) = params.iter().position(|v| !v.is_finite()) {
            return Err(Error::invalid(
                format!("params[{i}]"),
                format!("must be finite, got {}", params[i]),
            ));
        }
        Ok(Self { callbacks, params })
    }

    /// The callbacks.
    pub fn callbacks(&self) -> &Callbacks {
        &self.callbacks
    }

    /// The parameter vector.
    pub fn params(&self) -> &[f64] {
        &self.params
    }
}

/// A callback that reported a failure for one particle: where, and the
/// inputs it had, so that the caller can run the same computation again
/// where its error can be seen (numba's exception, in Python).
#[derive(Debug, Clone, PartialEq)]
pub struct CallbackFailure {
    /// The callback.
    pub method: Method,
    /// The step (0 for the initial draw).
    pub step: usize,
    /// The particle's index in the whole array.
    pub particle: usize,
    /// The particle's previous state (empty for the initial draw), or its
    /// state for the log-likelihood.
    pub state: Vec<f64>,
    /// The observation (log-likelihood only).
    pub y: Vec<f64>,
    /// The particle's normals and uniforms (initial draw and transition).
    pub normals: Vec<f64>,
    /// See `normals`.
    pub uniforms: Vec<f64>,
}

/// Why a compiled run stopped.
#[derive(Debug, Clone, PartialEq)]
pub enum CompiledError {
    /// An error of the core's kind (a bad value, an overflow, an interrupt).
    Core(Error),
    /// A callback reported a failure for one particle.
    Callback(Box<CallbackFailure>),
}

impl From<Error> for CompiledError {
    fn from(e: Error) -> Self {
        CompiledError::Core(e)
    }
}

impl std::fmt::Display for CompiledError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CompiledError::Core(e) => e.fmt(f),
            CompiledError::Callback(c) => write!(
                f,
                "model.{}: failed for particle {} at step {}",
                c.method.name(),
                c.particle,
                c.step
            ),
        }
    }
}

impl std::error::Error for CompiledError {}
