//! Bindings of `crate::filter`: resampling, the ESS, and the two filters.

use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use pyo3::{PyTraverseError, PyVisit};

use super::compiled::CompiledKernel;
use super::convert;
use super::error::{self, IntoPy};
use super::model::{model_repr, FilterResult, LinearGaussianModel};
use super::python_model::{self, PythonModel};
use crate::filter::compiled::{CompiledRun, Threads};
use crate::filter::{self, weights, BootstrapConfig, Scheme, SharedOptions, SharedState};
use crate::model::compiled::{CompiledError, CompiledModel};
use crate::rng;

/// A resampling scheme named by a str argument.
fn scheme_arg(argument: &str, value: &Bound<'_, PyAny>) -> PyResult<Scheme> {
    Scheme::parse_named(argument, &convert::text(argument, value)?).py()
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(resample, m)?)?;
    m.add_function(wrap_pyfunction!(effective_sample_size, m)?)?;
    m.add_class::<SharedLikelihoodFilter>()?;
    m.add_class::<BootstrapFilter>()?;
    m.add("RESAMPLING_SCHEMES", Scheme::NAMES.to_vec())?;
    Ok(())
}

/// Ancestor indices drawn with probabilities proportional to ``weights``.
///
/// ``weights`` (1-D, finite, non-negative, positive sum) need not be normalised,
/// and are only read (a contiguous float64 array is not copied).
/// ``scheme`` is one of ``RESAMPLING_SCHEMES``. With ``uniforms`` given, no
/// randomness is drawn: systematic takes one ``u`` in [0, 1) and uses the
/// positions (u + i)/K; stratified takes K values and uses (u_i + i)/K;
/// multinomial takes K values (sorted); residual takes K values and uses the first
/// R of them, R being the remainder after the deterministic copies. Otherwise
/// uniforms come from ``seed`` (fresh OS entropy when None). The chosen index for
/// a position s is the first j whose cumulative weight exceeds s times the sum
/// of the weights: the same as normalising them first. Returns an int64 array of
/// K non-decreasing indices.
#[pyfunction]
#[pyo3(signature = (weights, scheme = None, *, uniforms = None, seed = None))]
fn resample<'py>(
    py: Python<'py>,
    weights: &Bound<'py, PyAny>,
    scheme: Option<&Bound<'py, PyAny>>,
    uniforms: Option<&Bound<'py, PyAny>>,
    seed: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyArray1<i64>>> {
    let scheme = match scheme {
        Some(s) => scheme_arg("scheme", s)?,
        None => Scheme::Systematic,
    };
    // The weights are only read: no copy of a float64 array, and no
    // normalised copy unless their sum is extreme (the core decides).
    convert::with_slice1("weights", weights, |w| {
        let w = weights::checked_for_resampling("weights", w).py()?;
        let mut ancestors = convert::try_with_capacity("weights", w.len())?;
        ancestors.resize(w.len(), 0i64);
        match (uniforms, seed) {
            (Some(_), Some(_)) => {
                return Err(error::value_error(
                    "uniforms: give either uniforms or seed, not both",
                ))
            }
            (Some(u), None) => {
                let u = convert::vec1("uniforms", u)?;
                filter::resample_from_uniforms(scheme, &w, &u, &mut ancestors).py()?;
            }
            (None, seed) => {
                let mut r = match seed {
                    Some(s) => rng::from_seed(convert::seed("seed", s)?),
                    None => rng::from_entropy().py()?,
                };
                filter::resample(scheme, &w, &mut r, &mut ancestors).py()?;
            }
        }
        Ok(ancestors.into_pyarray(py))
    })
}

/// The effective sample size (sum w)^2 / sum w^2 of 1-D non-negative weights
/// (normalised or not). It lies in [1, K].
#[pyfunction]
fn effective_sample_size(weights: &Bound<'_, PyAny>) -> PyResult<f64> {
    convert::with_slice1("weights", weights, |w| {
        weights::check_weights("weights", w).py()?;
        Ok(weights::effective_sample_size(w))
    })
}

/// The likelihood-sharing filter of Saito & Kobayashi (WCECS 2013), section IV.
///
/// Set 0 is observed; every other set is hidden and receives set 0's weights by
/// rank (steps 3 and 6). ``ranges`` are the uniform initial ranges (eqs 7-8),
/// ``process_std`` the per-step random-walk standard deviation of each set,
/// ``observation_std`` that of the Gaussian likelihood. Defaults: the paper's
/// K = 500 and ranges [(0, 0.5), (0, 10)]; process_std (0.01, 0.2) and
/// observation_std 0.02, which the paper leaves open (process_std must be
/// given for other than two ranges). ``seed`` None draws a fresh seed from the
/// OS; ``seed`` names it. A filter pickles (and copies) with its whole state,
/// generator included, and continues exactly where it stopped.
#[pyclass(module = "pfpendulum._core")]
pub struct SharedLikelihoodFilter {
    inner: filter::SharedLikelihoodFilter,
    seed: u64,
}

/// The version of the pickled state of a SharedLikelihoodFilter.
const SHARED_STATE_FORMAT: u64 = 1;

#[pymethods]
impl SharedLikelihoodFilter {
    #[new]
    #[pyo3(signature = (
        n_particles = None,
        ranges = None,
        process_std = None,
        observation_std = None,
        resampling = None,
        seed = None,
    ))]
    fn new(
        n_particles: Option<&Bound<'_, PyAny>>,
        ranges: Option<&Bound<'_, PyAny>>,
        process_std: Option<&Bound<'_, PyAny>>,
        observation_std: Option<&Bound<'_, PyAny>>,
        resampling: Option<&Bound<'_, PyAny>>,
        seed: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let config = SharedOptions {
            n_particles: n_particles
                .map(|n| convert::count("n_particles", n, 1))
                .transpose()?,
            ranges: ranges.map(|r| convert::pairs("ranges", r)).transpose()?,
            process_std: process_std
                .map(|p| convert::vec1("process_std", p))
                .transpose()?,
            observation_std: observation_std
                .map(|v| convert::real("observation_std", v))
                .transpose()?,
            scheme: resampling
                .map(|r| scheme_arg("resampling", r))
                .transpose()?,
        }
        .into_config()
        .py()?;
        let seed = convert::seed_or_entropy("seed", seed)?;
        let inner = filter::SharedLikelihoodFilter::new(config, seed).py()?;
        Ok(Self { inner, seed })
    }

    /// One step of section IV (steps 2-7) for observation ``y`` of set 0 (NaN:
    /// missing). Returns the estimate of every set, shape (n_sets,).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        y: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let y = convert::real("y", y)?;
        Ok(self.inner.step(y).py()?.to_vec().into_pyarray(py))
    }

    /// ``step`` over every observation of the 1-D ``ys``, in Rust with the GIL
    /// released. Returns the estimates, shape (T, n_sets). The filter continues
    /// from its current state, exactly as repeated ``step`` calls would. Ctrl-C
    /// stops it between chunks of steps (about 20 ms of work), leaving the
    /// filter after its last whole step.
    fn run<'py>(
        &mut self,
        py: Python<'py>,
        ys: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let ys = convert::vec1("ys", ys)?;
        // Refuse bad input before any step runs, then run in chunks of about
        // 2^20 particle-steps (some 20 ms) with the GIL released, checking for
        // Ctrl-C between chunks: an interrupt leaves the filter after its last
        // whole step.
        filter::shared::check_observations(&ys).py()?;
        let n = self.inner.n_sets();
        let len = crate::error::checked_size("ys", ys.len(), n).py()?;
        let mut out = convert::try_with_capacity("ys", len)?;
        let chunk = ((1usize << 20) / self.inner.n_particles()).max(1);
        for part in ys.chunks(chunk) {
            let inner = &mut self.inner;
            out.extend(py.detach(|| inner.run(part)).py()?);
            py.check_signals()?;
        }
        out.into_pyarray(py).reshape([ys.len(), n])
    }

    /// A copy of the particles, shape (K, n_sets). After a step every column is
    /// sorted ascending and ``weights`` are their weights.
    #[getter]
    fn particles<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let sets = self.inner.particles();
        let k = self.inner.n_particles();
        let len = crate::error::checked_size("particles", k, sets.len()).py()?;
        let mut rows = convert::try_with_capacity("particles", len)?;
        for i in 0..k {
            rows.extend(sets.iter().map(|s| s[i]));
        }
        rows.into_pyarray(py).reshape([k, sets.len()])
    }

    /// The normalised weights of ``particles``, shape (K,).
    #[getter]
    fn weights<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let k = self.inner.n_particles();
        let mut w = convert::try_with_capacity("weights", k)?;
        w.resize(k, 0.0);
        self.inner.weights_into(&mut w);
        Ok(w.into_pyarray(py))
    }

    /// The estimate of every set at the last step, shape (n_sets,).
    #[getter]
    fn estimate<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner.estimate().to_vec().into_pyarray(py)
    }

    /// The log-likelihood estimate of the observations so far. It is -inf,
    /// and stays so, once an observation lies so far from every particle
    /// (beyond about 1e154 observation_std) that its likelihood underflows to
    /// 0: that observation is impossible under the filter, and the step falls
    /// back to uniform weights rather than produce NaN.
    #[getter]
    fn loglik(&self) -> f64 {
        self.inner.loglik()
    }

    /// Particles per set, K.
    #[getter]
    fn n_particles(&self) -> usize {
        self.inner.n_particles()
    }

    /// Number of sets (1 observed + hidden).
    #[getter]
    fn n_sets(&self) -> usize {
        self.inner.n_sets()
    }

    /// Steps taken so far.
    #[getter]
    fn steps(&self) -> u64 {
        self.inner.steps()
    }

    /// The seed of the filter's generator (drawn from the OS when None was given).
    #[getter]
    fn seed(&self) -> u64 {
        self.seed
    }

    /// The construction, as Python: evaluated, it gives this filter before its
    /// first step (``steps`` says how far this one has gone).
    fn __repr__(&self) -> String {
        let c = self.inner.config();
        format!(
            "SharedLikelihoodFilter(n_particles={}, ranges={}, process_std={}, observation_std={}, resampling='{}', seed={})",
            c.n_particles,
            convert::py_pairs(&c.ranges),
            convert::py_floats(&c.process_std),
            convert::py_float(c.observation_std),
            c.scheme.name(),
            self.seed
        )
    }

    /// Pickling: the construction, then the state between steps (particles,
    /// weights, pending ancestors, estimate, log-likelihood, step count and the
    /// generator's state), so that the copy continues bit for bit.
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>, Bound<'py, PyDict>)> {
        let py = slf.py();
        let this = slf.borrow();
        let c = this.inner.config();
        let args = PyTuple::new(
            py,
            [
                c.n_particles.into_pyobject(py)?.into_any(),
                c.ranges.clone().into_pyobject(py)?.into_any(),
                c.process_std.clone().into_pyobject(py)?.into_any(),
                c.observation_std.into_pyobject(py)?.into_any(),
                c.scheme.name().into_pyobject(py)?.into_any(),
                this.seed.into_pyobject(py)?.into_any(),
            ],
        )?;
        let state = this.inner.state().py()?;
        let n_sets = state.sets.len();
        let k = this.inner.n_particles();
        let mut sets = convert::try_with_capacity("particles", k.saturating_mul(n_sets))?;
        for set in &state.sets {
            sets.extend_from_slice(set);
        }
        let d = PyDict::new(py);
        d.set_item("format", SHARED_STATE_FORMAT)?;
        d.set_item("sets", sets.into_pyarray(py).reshape([n_sets, k])?)?;
        d.set_item("weights", state.weights.into_pyarray(py))?;
        d.set_item("ancestors", state.ancestors.map(|a| a.into_pyarray(py)))?;
        d.set_item("estimate", state.estimate.into_pyarray(py))?;
        d.set_item("loglik", state.loglik)?;
        d.set_item("steps", state.steps)?;
        d.set_item("rng", PyTuple::new(py, state.rng)?)?;
        Ok((slf.get_type().into_any(), args, d))
    }

    /// Restores the state ``__reduce__`` saved; everything in it is checked
    /// against the filter's settings.
    fn __setstate__(&mut self, state: &Bound<'_, PyAny>) -> PyResult<()> {
        let d = state.cast::<PyDict>().map_err(|_| {
            error::type_error(format!(
                "state: must be a dict, got {}",
                convert::type_name(state)
            ))
        })?;
        let item = |key: &str| -> PyResult<Bound<'_, PyAny>> {
            d.get_item(key)?.ok_or_else(|| {
                error::value_error(format!("state: missing {key:?} (not a saved filter)"))
            })
        };
        let format = convert::seed("state.format", &item("format")?)?;
        if format != SHARED_STATE_FORMAT {
            return Err(error::value_error(format!(
                "state.format: this version reads format {SHARED_STATE_FORMAT}, got {format}"
            )));
        }
        let (sets, n_sets, k) = convert::rows2("state.sets", &item("sets")?)?;
        let sets = if k == 0 {
            vec![Vec::new(); n_sets]
        } else {
            sets.chunks_exact(k).map(<[f64]>::to_vec).collect()
        };
        let ancestors = item("ancestors")?;
        let ancestors = if ancestors.is_none() {
            None
        } else {
            let a = ancestors
                .extract::<PyReadonlyArray1<'_, u32>>()
                .map_err(|_| {
                    error::type_error(format!(
                        "state.ancestors: must be None or a 1-D uint32 array, got {}",
                        convert::type_name(&ancestors)
                    ))
                })?;
            Some(a.as_array().to_vec())
        };
        let rng_words = item("rng")?;
        let words: Vec<Bound<'_, PyAny>> = rng_words
            .extract()
            .map_err(|_| error::type_error("state.rng: must be a sequence of 4 ints"))?;
        let words: [Bound<'_, PyAny>; 4] = words
            .try_into()
            .map_err(|_| error::value_error("state.rng: must hold 4 ints"))?;
        let mut rng_state = [0u64; 4];
        for (w, v) in rng_state.iter_mut().zip(&words) {
            *w = convert::seed("state.rng", v)?;
        }
        let state = SharedState {
            sets,
            weights: convert::vec1("state.weights", &item("weights")?)?,
            ancestors,
            estimate: convert::vec1("state.estimate", &item("estimate")?)?,
            loglik: convert::real("state.loglik", &item("loglik")?)?,
            steps: convert::seed("state.steps", &item("steps")?)?,
            rng: rng_state,
        };
        self.inner =
            filter::SharedLikelihoodFilter::from_state(self.inner.config().clone(), state).py()?;
        Ok(())
    }
}

/// The bootstrap particle filter (section III) over a ``LinearGaussianModel``
/// (all in Rust), over any state-space model written in Python
/// (``pfpendulum.StateSpaceModel``: methods ``initial(rng, n)``,
/// ``transition(t, x, rng)`` and ``log_likelihood(t, x, y)``, each called with
/// the whole particle array once a step), or over a ``pfpendulum.CompiledModel``
/// (numba-compiled per-particle functions, called from Rust over blocks of
/// particles with the GIL released); the weights, ESS, resampling, moments and
/// log-likelihood are computed in Rust in every case.
///
/// Resamples when ESS < ``ess_threshold`` · K; 1.0 (the default) means every
/// step and 0.0 never. ``run`` is a pure function of (model, settings, seed, ys):
/// each call starts afresh from ``seed`` (drawn from the OS once, at
/// construction, when None is given). A Python model's ``rng`` is
/// ``numpy.random.default_rng(seed)``, made afresh for each run. ``threads``
/// (a CompiledModel only; None: one a core) splits a run's blocks of 2048
/// particles across threads, with the same bits for any count.
#[pyclass(module = "pfpendulum._core", frozen)]
pub struct BootstrapFilter {
    model: FilterModel,
    config: BootstrapConfig,
    seed: u64,
    /// The threads asked for (None: one a core; only a compiled model uses
    /// more than one).
    threads: Option<usize>,
}

/// The kinds of model a BootstrapFilter runs.
enum FilterModel {
    /// The Rust fast path (boxed: its matrices dwarf a Python reference).
    Linear(Box<filter::BootstrapFilter<crate::model::LinearGaussianModel>>),
    /// An object with the protocol's methods (checked at construction).
    Python(Py<PyAny>),
    /// A `pfpendulum.CompiledModel` (the object, its kernel, and the core's
    /// model of that kernel at the object's parameters).
    Compiled {
        object: Py<PyAny>,
        kernel: Py<CompiledKernel>,
        model: Box<CompiledModel>,
    },
}

/// The attribute by which a `pfpendulum.CompiledModel` hands over its kernel.
const KERNEL_ATTRIBUTE: &str = "_compiled_kernel";

/// The kernel and parameters of `model` when it is a CompiledModel.
fn compiled_of(model: &Bound<'_, PyAny>) -> PyResult<Option<(Py<CompiledKernel>, Vec<f64>)>> {
    let py = model.py();
    let kernel = match model.getattr(KERNEL_ATTRIBUTE) {
        Ok(k) => k,
        Err(e) if e.is_instance_of::<pyo3::exceptions::PyAttributeError>(py) => return Ok(None),
        Err(e) => return Err(e),
    };
    let Ok(kernel) = kernel.cast_into::<CompiledKernel>() else {
        return Ok(None);
    };
    let params = convert::vec1("model.params", &model.getattr("params")?)?;
    Ok(Some((kernel.unbind(), params)))
}

#[pymethods]
impl BootstrapFilter {
    /// The Python model is visible to the garbage collector, so that a model
    /// holding its own filter (`model.filter = BootstrapFilter(model)`) is
    /// freed; the model's own clearing breaks such a cycle.
    fn __traverse__(&self, visit: PyVisit<'_>) -> Result<(), PyTraverseError> {
        match &self.model {
            FilterModel::Python(model) => visit.call(model)?,
            FilterModel::Compiled { object, kernel, .. } => {
                visit.call(object)?;
                visit.call(kernel)?;
            }
            FilterModel::Linear(_) => {}
        }
        Ok(())
    }

    #[new]
    #[pyo3(signature = (
        model, n_particles = None, resampling = None, ess_threshold = None, seed = None,
        threads = None,
    ))]
    fn new(
        model: &Bound<'_, PyAny>,
        n_particles: Option<&Bound<'_, PyAny>>,
        resampling: Option<&Bound<'_, PyAny>>,
        ess_threshold: Option<&Bound<'_, PyAny>>,
        seed: Option<&Bound<'_, PyAny>>,
        threads: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let linear = model.cast::<LinearGaussianModel>().ok();
        let compiled = match linear {
            Some(_) => None,
            None => compiled_of(model)?,
        };
        if linear.is_none() && compiled.is_none() {
            python_model::check_protocol(model)?;
        }
        let threads = threads
            .filter(|t| !t.is_none())
            .map(|t| convert::count("threads", t, 1))
            .transpose()?;
        if compiled.is_some() {
            Threads::new(threads).py()?;
        } else if threads.is_some_and(|t| t > 1) {
            return Err(error::value_error(format!(
                "threads: only a CompiledModel runs on several threads (a LinearGaussianModel \
                 draws from one stream, a Python model holds the GIL); got {}",
                threads.unwrap_or(1)
            )));
        }
        let defaults = BootstrapConfig::default();
        let config = BootstrapConfig {
            n_particles: match n_particles {
                Some(n) => convert::count("n_particles", n, 1)?,
                None => defaults.n_particles,
            },
            scheme: match resampling {
                Some(r) => scheme_arg("resampling", r)?,
                None => defaults.scheme,
            },
            ess_threshold: convert::real_or(
                "ess_threshold",
                ess_threshold,
                defaults.ess_threshold,
            )?,
        };
        config.check().py()?;
        let seed = convert::seed_or_entropy("seed", seed)?;
        let model = match (linear, compiled) {
            (Some(m), _) => FilterModel::Linear(Box::new(
                filter::BootstrapFilter::new(m.get().inner.clone(), config).py()?,
            )),
            (None, Some((kernel, params))) => {
                let callbacks = kernel.get().callbacks;
                FilterModel::Compiled {
                    object: model.clone().unbind(),
                    kernel,
                    model: Box::new(CompiledModel::new(callbacks, params).py()?),
                }
            }
            (None, None) => FilterModel::Python(model.clone().unbind()),
        };
        Ok(Self {
            model,
            config,
            seed,
            threads,
        })
    }

    /// Filters ``ys`` of shape (T, d) (or (T,) when d = 1; a row holding a NaN
    /// is missing: the particles are predicted and not weighed). Returns a
    /// ``FilterResult`` with ``mean`` (T, n), ``cov`` (T, n, n), ``loglik``,
    /// ``ess`` (T,) and ``resampled`` (T,). A Python model's ``y`` is ``ys[t]``:
    /// a float when ``ys`` is 1-D, else a 1-D array; an exception raised in
    /// one of its methods propagates as it is.
    fn run(&self, py: Python<'_>, ys: &Bound<'_, PyAny>) -> PyResult<FilterResult> {
        let mut r = rng::from_seed(self.seed);
        let out = match &self.model {
            FilterModel::Linear(inner) => {
                use crate::model::StateSpaceModel;
                let ys = convert::observations(ys, inner.model().observation_dim())?;
                py.detach(|| inner.run(&ys, &mut r)).py()?
            }
            FilterModel::Python(model) => {
                let (ys, d, flat) = python_model::observations(ys)?;
                let mut m = PythonModel::new(model.bind(py), self.seed, d, flat)?;
                match filter::run_batched(&self.config, &mut m, &ys, &mut r) {
                    Ok(out) => out,
                    Err(e) => return Err(m.into_error(e)),
                }
            }
            FilterModel::Compiled { object, model, .. } => {
                let (ys, d, _) = python_model::observations(ys)?;
                self.run_compiled(py, object.bind(py), model, &ys, d)?
            }
        };
        FilterResult::new(py, out.moments, Some((out.ess, out.resampled)))
    }

    /// Particles, K.
    #[getter]
    fn n_particles(&self) -> usize {
        self.config.n_particles
    }

    /// The model filtered: a ``LinearGaussianModel`` or the Python model given.
    #[getter]
    fn model(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        Ok(match &self.model {
            FilterModel::Linear(inner) => {
                Py::new(py, LinearGaussianModel::from(inner.model().clone()))?.into_any()
            }
            FilterModel::Python(model) => model.clone_ref(py),
            FilterModel::Compiled { object, .. } => object.clone_ref(py),
        })
    }

    /// The threads a run of a CompiledModel uses (None: one a core).
    #[getter]
    fn threads(&self) -> Option<usize> {
        self.threads
    }

    /// The seed every ``run`` starts from.
    #[getter]
    fn seed(&self) -> u64 {
        self.seed
    }

    /// The construction, as Python (evaluated, it gives an equal filter; for a
    /// Python model, as far as the model's own repr does).
    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let c = &self.config;
        let model = match &self.model {
            FilterModel::Linear(inner) => model_repr(inner.model()),
            FilterModel::Python(model) => model.bind(py).repr()?.to_string(),
            FilterModel::Compiled { object, .. } => object.bind(py).repr()?.to_string(),
        };
        // The default (None, one thread a core) is left out.
        let threads = self
            .threads
            .map_or_else(String::new, |t| format!(", threads={t}"));
        Ok(format!(
            "BootstrapFilter({model}, n_particles={}, resampling='{}', ess_threshold={}, \
             seed={}{threads})",
            c.n_particles,
            c.scheme.name(),
            convert::py_float(c.ess_threshold),
            self.seed
        ))
    }

    /// Pickling: the construction (the filter keeps no state between runs; a
    /// Python model must pickle itself).
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let py = slf.py();
        let this = slf.get();
        let c = &this.config;
        let args = PyTuple::new(
            py,
            [
                this.model(py)?.into_bound(py),
                c.n_particles.into_pyobject(py)?.into_any(),
                c.scheme.name().into_pyobject(py)?.into_any(),
                c.ess_threshold.into_pyobject(py)?.into_any(),
                this.seed.into_pyobject(py)?.into_any(),
                this.threads.into_pyobject(py)?.into_any(),
            ],
        )?;
        Ok((slf.get_type().into_any(), args))
    }
}

impl BootstrapFilter {
    /// A run over a compiled model: chunks of about 2^20 particle-steps with
    /// the GIL released, Ctrl-C checked between them. A callback's failure
    /// is raised by the model itself, which runs the failing particle's
    /// computation again in Python, where numba's exception can be seen.
    fn run_compiled(
        &self,
        py: Python<'_>,
        object: &Bound<'_, PyAny>,
        model: &CompiledModel,
        ys: &[f64],
        d: usize,
    ) -> PyResult<filter::BootstrapOutput> {
        let threads = Threads::new(self.threads).py()?;
        let mut run = CompiledRun::new(self.config, model, ys, d, self.seed, threads).py()?;
        let chunk = ((1usize << 20) / self.config.n_particles).max(1);
        while !run.done() {
            match py.detach(|| run.advance(chunk)) {
                Ok(()) => {}
                Err(CompiledError::Core(e)) => return Err(e).py(),
                Err(CompiledError::Callback(f)) => {
                    // The parameters the run used (the object's may have
                    // been replaced since the filter was built).
                    object.call_method1(
                        "_raise_failure",
                        (
                            f.method.name(),
                            f.step,
                            f.particle,
                            f.state,
                            f.y,
                            f.normals,
                            f.uniforms,
                            model.params().to_vec(),
                        ),
                    )?;
                    return Err(error::runtime_error(format!(
                        "model.{}: the compiled callback failed for particle {} at step {}, \
                         but the same computation run again from Python did not",
                        f.method.name(),
                        f.particle,
                        f.step
                    )));
                }
            }
            py.check_signals()?;
        }
        Ok(run.finish())
    }
}
