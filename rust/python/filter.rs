//! Bindings of `crate::filter`: resampling, the ESS, and the two filters.

use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use super::convert;
use super::error::IntoPy;
use super::model::{FilterResult, LinearGaussianModel};
use crate::filter::{self, weights, BootstrapConfig, Scheme, SharedConfig};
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

/// Outside this range of sums of weights, `resample` normalises a copy of the
/// weights. Below it, positions scaled by the sum, `s · sum(w)` with
/// `s >= 1/K`, could fall below the smallest normal float (about 2.2e-308) for
/// K up to 10^18 and be rounded to a few bits; above it, the walk's running sum
/// (in another order than the check's) could overflow.
const UNSCALED_SUMS: std::ops::RangeInclusive<f64> = 1e-290..=1e290;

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
    // normalised copy (the walk scales its positions by the sum instead),
    // unless the sum is extreme (see UNSCALED_SUMS).
    convert::with_slice1("weights", weights, |w| {
        let total = weights::check_weights("weights", w).py()?;
        let normalised: Option<Vec<f64>> =
            (!UNSCALED_SUMS.contains(&total)).then(|| w.iter().map(|v| v / total).collect());
        let w = normalised.as_deref().unwrap_or(w);
        let mut ancestors = vec![0i64; w.len()];
        match (uniforms, seed) {
            (Some(_), Some(_)) => {
                return Err(PyValueError::new_err(
                    "uniforms: give either uniforms or seed, not both",
                ))
            }
            (Some(u), None) => {
                let u = convert::vec1("uniforms", u)?;
                filter::resample_from_uniforms(scheme, w, &u, &mut ancestors).py()?;
            }
            (None, seed) => {
                let mut r = match seed {
                    Some(s) => rng::from_seed(convert::seed("seed", s)?),
                    None => rng::from_entropy(),
                };
                filter::resample(scheme, w, &mut r, &mut ancestors).py()?;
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
/// observation_std 0.02, which the paper leaves open.
#[pyclass(module = "pfpendulum._core")]
pub struct SharedLikelihoodFilter {
    inner: filter::SharedLikelihoodFilter,
    seed: u64,
}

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
        let defaults = SharedConfig::default();
        let ranges = ranges.map(|r| convert::pairs("ranges", r)).transpose()?;
        let config = SharedConfig {
            n_particles: match n_particles {
                Some(n) => convert::count("n_particles", n, 1)?,
                None => defaults.n_particles,
            },
            process_std: match (&process_std, &ranges) {
                (Some(p), _) => convert::vec1("process_std", p)?,
                // Other ranges than the default need their own noise levels.
                // Fewer than two ranges is the ranges' fault: the core says so.
                (None, Some(r)) if r.len() >= 2 && r.len() != defaults.ranges.len() => {
                    return Err(PyValueError::new_err(format!(
                        "process_std: must be given for {} ranges (the default has {})",
                        r.len(),
                        defaults.ranges.len()
                    )))
                }
                (None, _) => defaults.process_std.clone(),
            },
            ranges: ranges.unwrap_or(defaults.ranges),
            observation_std: match observation_std {
                Some(v) => convert::real("observation_std", v)?,
                None => defaults.observation_std,
            },
            scheme: match resampling {
                Some(r) => scheme_arg("resampling", r)?,
                None => defaults.scheme,
            },
        };
        let seed = match seed {
            Some(s) => convert::seed("seed", s)?,
            None => 0,
        };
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
        let chunk = ((1usize << 20) / self.inner.n_particles()).max(1);
        let mut out = Vec::with_capacity(ys.len() * self.inner.n_sets());
        for part in ys.chunks(chunk) {
            let inner = &mut self.inner;
            out.extend(py.detach(|| inner.run(part)).py()?);
            py.check_signals()?;
        }
        let n = self.inner.n_sets();
        out.into_pyarray(py).reshape([ys.len(), n])
    }

    /// A copy of the particles, shape (K, n_sets). After a step every column is
    /// sorted ascending and ``weights`` are their weights.
    #[getter]
    fn particles<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let sets = self.inner.particles();
        let k = self.inner.n_particles();
        let mut rows = Vec::with_capacity(k * sets.len());
        for i in 0..k {
            rows.extend(sets.iter().map(|s| s[i]));
        }
        rows.into_pyarray(py).reshape([k, sets.len()])
    }

    /// The normalised weights of ``particles``, shape (K,).
    #[getter]
    fn weights<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner.weights().into_pyarray(py)
    }

    /// The estimate of every set at the last step, shape (n_sets,).
    #[getter]
    fn estimate<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner.estimate().to_vec().into_pyarray(py)
    }

    /// The log-likelihood estimate of the observations so far.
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

    fn __repr__(&self) -> String {
        let c = self.inner.config();
        format!(
            "SharedLikelihoodFilter(n_particles={}, ranges={:?}, process_std={:?}, observation_std={:?}, resampling={:?}, seed={})",
            c.n_particles, c.ranges, c.process_std, c.observation_std, c.scheme.name(), self.seed
        )
    }
}

/// The bootstrap particle filter (section III) over a ``LinearGaussianModel``.
///
/// Resamples when ESS < ``ess_threshold`` · K; 1.0 (the default) means every
/// step and 0.0 never. ``run`` is a pure function of (model, settings, seed, ys):
/// each call starts afresh from ``seed``.
#[pyclass(module = "pfpendulum._core", frozen)]
pub struct BootstrapFilter {
    inner: filter::BootstrapFilter<crate::model::LinearGaussianModel>,
    seed: u64,
}

#[pymethods]
impl BootstrapFilter {
    #[new]
    #[pyo3(signature = (model, n_particles = None, resampling = None, ess_threshold = None, seed = None))]
    fn new(
        model: &Bound<'_, PyAny>,
        n_particles: Option<&Bound<'_, PyAny>>,
        resampling: Option<&Bound<'_, PyAny>>,
        ess_threshold: Option<&Bound<'_, PyAny>>,
        seed: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let model = model.cast::<LinearGaussianModel>().map_err(|_| {
            pyo3::exceptions::PyTypeError::new_err("model: must be a LinearGaussianModel")
        })?;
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
            ess_threshold: match ess_threshold {
                Some(v) => convert::real("ess_threshold", v)?,
                None => defaults.ess_threshold,
            },
        };
        let seed = match seed {
            Some(s) => convert::seed("seed", s)?,
            None => 0,
        };
        let inner = filter::BootstrapFilter::new(model.get().inner.clone(), config).py()?;
        Ok(Self { inner, seed })
    }

    /// Filters ``ys`` of shape (T, d) (or (T,) when d = 1; NaN rows are missing).
    /// Returns a ``FilterResult`` with ``mean`` (T, n), ``cov`` (T, n, n),
    /// ``loglik``, and ``ess`` (T,).
    fn run(&self, py: Python<'_>, ys: &Bound<'_, PyAny>) -> PyResult<FilterResult> {
        use crate::model::StateSpaceModel;
        let ys = convert::observations(ys, self.inner.model().observation_dim())?;
        let mut r = rng::from_seed(self.seed);
        let inner = &self.inner;
        let out = py.detach(|| inner.run(&ys, &mut r)).py()?;
        FilterResult::new(py, out.moments, Some(out.ess))
    }

    /// Particles, K.
    #[getter]
    fn n_particles(&self) -> usize {
        self.inner.config().n_particles
    }

    fn __repr__(&self) -> String {
        let c = self.inner.config();
        format!(
            "BootstrapFilter(n_particles={}, resampling={:?}, ess_threshold={}, seed={})",
            c.n_particles,
            c.scheme.name(),
            c.ess_threshold,
            self.seed
        )
    }
}
