//! The bootstrap particle filter on the nonlinear cart-pole: eqs (3)-(4) with
//! their damping terms, the applied force as input, Gaussian process noise and
//! an optional jump that models a debris hit; the measurement `y = [p̃, φ̃]`
//! with Gaussian noise.
//!
//! It is the crate's bootstrap core ([`BootstrapState`]: its resampling
//! schemes, ESS threshold, weights and log-likelihood) over
//! [`CartPoleModel`]. The model's transition, for each particle:
//!
//! 1. integrate eqs (3)-(4) over dt with the force held, by its own
//!    integrator and substeps (an estimator does not know how the plant
//!    integrates: by default RK4 with one step a control period, so its cost
//!    is K times 4 evaluations of eqs (3)-(4));
//! 2. add `N(0, process_std²)` to each state;
//! 3. with probability `jump_probability`, add `N(0, jump_std²)` to ṗ and φ̇:
//!    a hit's impulse.
//!
//! The particle loops work on an array of each state component (not a row a
//! particle), and `sin`/`cos` are the crate's own branch-free ones
//! ([`super::trig`]), so that the compiler vectorises the integration.
//! Every draw comes from the estimator's own stream, particle by particle, in
//! a fixed order: a run is a pure function of the configuration and the seed.

use rand_distr::{Distribution, StandardNormal};

use super::trig::{sin_cos, REDUCED_RANGE};
use super::{check_initial, check_update, Estimator, KalmanConfig};
use crate::check::check_non_negative;
use crate::filter::{BootstrapConfig, BootstrapState, Scheme};
use crate::model::BatchedModel;
use crate::plant::{CartPoleParams, Integrator, State};
use crate::rng::{self, Rng};
use crate::{error, Error, Result};

/// The settings of a [`ParticleEstimator`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParticleConfig {
    /// K, at least 1.
    pub n_particles: usize,
    /// The model's integrator of eqs (3)-(4).
    pub integrator: Integrator,
    /// The model's integration steps a control period, at least 1.
    pub substeps: usize,
    /// Process-noise standard deviations on `[p, ṗ, φ, φ̇]` over one control
    /// period, each >= 0.
    pub process_std: [f64; 4],
    /// Measurement-noise standard deviations on `[p̃, φ̃]`, each > 0.
    pub measurement_std: [f64; 2],
    /// The initial particles' spread about the initial state, each >= 0.
    pub initial_std: [f64; 4],
    /// The per-step probability of a jump, in [0, 1] (0: a Gaussian filter).
    pub jump_probability: f64,
    /// The jump's standard deviations on `[ṗ, φ̇]`, each >= 0.
    pub jump_std: [f64; 2],
    /// The resampling scheme.
    pub scheme: Scheme,
    /// Resample when `ESS < ess_threshold · K`, in [0, 1].
    pub ess_threshold: f64,
}

impl ParticleConfig {
    /// Checks every setting, naming the scenario field it comes from.
    ///
    /// # Errors
    /// As said in each field's doc.
    pub fn validate(&self) -> Result<()> {
        if self.n_particles == 0 {
            return Err(Error::invalid(
                "estimator_particles",
                "must be at least 1, got 0",
            ));
        }
        if self.substeps == 0 {
            return Err(Error::invalid(
                "estimator_substeps",
                "must be at least 1, got 0",
            ));
        }
        // The noise model it shares with the Kalman filter, by the same rules.
        KalmanConfig {
            process_std: self.process_std,
            measurement_std: self.measurement_std,
            initial_std: self.initial_std,
        }
        .validate()?;
        if !(0.0..=1.0).contains(&self.jump_probability) {
            return Err(Error::invalid(
                "estimator_jump_probability",
                format!("must lie in [0, 1], got {}", self.jump_probability),
            ));
        }
        for v in self.jump_std {
            check_non_negative("estimator_jump_std", v)?;
        }
        if !(0.0..=1.0).contains(&self.ess_threshold) {
            return Err(Error::invalid(
                "estimator_ess_threshold",
                format!("must lie in [0, 1], got {}", self.ess_threshold),
            ));
        }
        Ok(())
    }

    fn bootstrap(&self) -> BootstrapConfig {
        BootstrapConfig {
            n_particles: self.n_particles,
            scheme: self.scheme,
            ess_threshold: self.ess_threshold,
        }
    }
}

/// The cart-pole as a state-space model of the bootstrap core (module doc).
#[derive(Debug, Clone)]
pub struct CartPoleModel {
    params: CartPoleParams,
    config: ParticleConfig,
    dt: f64,
    initial: State,
    /// The force held over the period the next transition integrates, N.
    pub force: f64,
    /// Scratch: the particles by component.
    soa: [Vec<f64>; 4],
}

impl CartPoleModel {
    /// The model of `params` at control period `dt`, its particles drawn
    /// about `initial`.
    pub fn new(params: CartPoleParams, dt: f64, initial: State, config: ParticleConfig) -> Self {
        Self {
            params,
            config,
            dt,
            initial,
            force: 0.0,
            soa: Default::default(),
        }
    }

    /// Integrates the particles in `self.soa` over dt with `self.force` held.
    fn integrate(&mut self) {
        let model = Dynamics::new(&self.params, self.force);
        let (h, n) = (self.dt / self.config.substeps as f64, self.config.substeps);
        let integrator = self.config.integrator;
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2, checked just above.
                unsafe { integrate_avx2(&model, integrator, h, n, &mut self.soa) };
                return;
            }
        }
        integrate_portable(&model, integrator, h, n, &mut self.soa);
    }
}

/// [`integrate_portable`] compiled for AVX2 (four particles an instruction
/// instead of SSE2's two). Rust fuses no multiply and add on its own, so
/// both give the same bits.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn integrate_avx2(
    model: &Dynamics,
    integrator: Integrator,
    h: f64,
    substeps: usize,
    soa: &mut [Vec<f64>; 4],
) {
    integrate_portable(model, integrator, h, substeps, soa);
}

/// `substeps` steps of `h` of every particle of `soa` (one array a state).
#[inline(always)]
fn integrate_portable(
    model: &Dynamics,
    integrator: Integrator,
    h: f64,
    substeps: usize,
    soa: &mut [Vec<f64>; 4],
) {
    let [p, v, a, w] = soa;
    // The polynomial sin_cos is accurate up to REDUCED_RANGE; a particle
    // beyond it (a wild one) sends the whole step to the C library's.
    // (NaN counts as wide.)
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    let wide = a
        .iter()
        .fold(false, |any, x| any | !(x.abs() <= REDUCED_RANGE));
    let n = p.len();
    let (p, v, a, w) = (&mut p[..n], &mut v[..n], &mut a[..n], &mut w[..n]);
    // A loop a case, its step written out in the loop's body (a closure
    // called per particle is not inlined, and the loop would not vectorise).
    macro_rules! each {
        ($s:ident => $step:expr) => {
            for i in 0..n {
                let $s = [p[i], v[i], a[i], w[i]];
                let [np, nv, na, nw] = $step;
                p[i] = np;
                v[i] = nv;
                a[i] = na;
                w[i] = nw;
            }
        };
    }
    for _ in 0..substeps {
        match (integrator, wide) {
            (Integrator::Rk4, false) => each!(s => model.rk4(s, h, sin_cos)),
            (Integrator::Rk4, true) => each!(s => model.rk4(s, h, f64::sin_cos)),
            (Integrator::Euler, false) => each!(s => model.euler(s, h, sin_cos)),
            (Integrator::Euler, true) => each!(s => model.euler(s, h, f64::sin_cos)),
            (Integrator::SemiImplicit, false) => each!(s => model.semi_implicit(s, h, sin_cos)),
            (Integrator::SemiImplicit, true) => {
                each!(s => model.semi_implicit(s, h, f64::sin_cos))
            }
        }
    }
}

/// Eqs (3)-(4) with damping, the force held: the plant's derivatives
/// (`plant::analytic::derivatives`), with the constants hoisted.
#[derive(Debug, Clone, Copy)]
struct Dynamics {
    m: f64,
    l: f64,
    g: f64,
    total: f64,
    ml: f64,
    bc: f64,
    bh: f64,
    force: f64,
}

impl Dynamics {
    fn new(params: &CartPoleParams, force: f64) -> Self {
        let (m, l) = (params.pole_mass, params.pole_half_length);
        Self {
            m,
            l,
            g: params.gravity,
            total: params.total_mass(),
            ml: m * l,
            bc: params.cart_damping,
            bh: params.hinge_damping,
            force,
        }
    }

    #[inline(always)]
    fn derivatives(&self, s: [f64; 4], trig: impl Fn(f64) -> (f64, f64)) -> [f64; 4] {
        let [_, p_dot, phi, phi_dot] = s;
        let (sn, c) = trig(phi);
        let f = self.force - self.bc * p_dot;
        let temp = (f + self.ml * phi_dot * phi_dot * sn) / self.total;
        let phi_acc = (self.g * sn - c * temp - self.bh * phi_dot / self.ml)
            / (self.l * (4.0 / 3.0 - self.m * c * c / self.total));
        let p_acc = temp - self.ml * phi_acc * c / self.total;
        [p_dot, p_acc, phi_dot, phi_acc]
    }

    #[inline(always)]
    fn rk4(&self, s: [f64; 4], h: f64, trig: impl Fn(f64) -> (f64, f64) + Copy) -> [f64; 4] {
        let at = |k: &[f64; 4], c: f64| -> [f64; 4] { std::array::from_fn(|i| s[i] + c * k[i]) };
        let k1 = self.derivatives(s, trig);
        let k2 = self.derivatives(at(&k1, 0.5 * h), trig);
        let k3 = self.derivatives(at(&k2, 0.5 * h), trig);
        let k4 = self.derivatives(at(&k3, h), trig);
        std::array::from_fn(|i| s[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
    }

    #[inline(always)]
    fn euler(&self, s: [f64; 4], h: f64, trig: impl Fn(f64) -> (f64, f64)) -> [f64; 4] {
        let d = self.derivatives(s, trig);
        std::array::from_fn(|i| s[i] + h * d[i])
    }

    #[inline(always)]
    fn semi_implicit(&self, s: [f64; 4], h: f64, trig: impl Fn(f64) -> (f64, f64)) -> [f64; 4] {
        let d = self.derivatives(s, trig);
        let p_dot = s[1] + h * d[1];
        let phi_dot = s[3] + h * d[3];
        [s[0] + h * p_dot, p_dot, s[2] + h * phi_dot, phi_dot]
    }
}

impl BatchedModel for CartPoleModel {
    fn observation_dim(&self) -> usize {
        2
    }

    fn initial<R: rand::Rng + ?Sized>(
        &mut self,
        k: usize,
        rng: &mut R,
    ) -> Result<(Vec<f64>, usize)> {
        let mut x = error::try_vec(
            "estimator_particles",
            error::checked_size("estimator_particles", k, 4)?,
            0.0,
        )?;
        for soa in &mut self.soa {
            *soa = error::try_vec("estimator_particles", k, 0.0)?;
        }
        let spread = self.config.initial_std;
        for row in x.chunks_exact_mut(4) {
            for i in 0..4 {
                row[i] = self.initial[i] + spread[i] * normal(rng, spread[i]);
            }
        }
        Ok((x, 4))
    }

    fn transition<R: rand::Rng + ?Sized>(
        &mut self,
        _t: usize,
        previous: &[f64],
        rng: &mut R,
        next: &mut [f64],
    ) -> Result<()> {
        {
            let [p, v, a, w] = &mut self.soa;
            for (k, row) in previous.chunks_exact(4).enumerate() {
                p[k] = row[0];
                v[k] = row[1];
                a[k] = row[2];
                w[k] = row[3];
            }
        }
        self.integrate();
        let (q, jump, jump_std) = (
            self.config.process_std,
            self.config.jump_probability,
            self.config.jump_std,
        );
        let [p, v, a, w] = &self.soa;
        for (k, row) in next.chunks_exact_mut(4).enumerate() {
            row[0] = p[k] + q[0] * normal(rng, q[0]);
            row[1] = v[k] + q[1] * normal(rng, q[1]);
            row[2] = a[k] + q[2] * normal(rng, q[2]);
            row[3] = w[k] + q[3] * normal(rng, q[3]);
            if jump > 0.0 && rng.random::<f64>() < jump {
                row[1] += jump_std[0] * normal(rng, jump_std[0]);
                row[3] += jump_std[1] * normal(rng, jump_std[1]);
            }
        }
        Ok(())
    }

    fn log_likelihood(
        &mut self,
        _t: usize,
        y: &[f64],
        particles: &[f64],
        out: &mut [f64],
    ) -> Result<()> {
        let [sp, sa] = self.config.measurement_std;
        let (ip, ia) = (1.0 / sp, 1.0 / sa);
        // The constant -ln(2π σ_p σ_φ) keeps the log-likelihood estimate a
        // density of y.
        let c = -(2.0 * std::f64::consts::PI * sp * sa).ln();
        for (o, row) in out.iter_mut().zip(particles.chunks_exact(4)) {
            let dp = (y[0] - row[0]) * ip;
            let da = (y[1] - row[2]) * ia;
            *o = c - 0.5 * (dp * dp + da * da);
        }
        Ok(())
    }
}

/// A standard normal draw, or none (0) when it would be scaled by 0: a
/// noise that is off draws nothing.
#[inline(always)]
fn normal<R: rand::Rng + ?Sized>(rng: &mut R, scale: f64) -> f64 {
    if scale == 0.0 {
        0.0
    } else {
        StandardNormal.sample(rng)
    }
}

/// The bootstrap particle filter of the cart-pole as an [`Estimator`]; the
/// estimate is the particles' weighted mean after weighting.
#[derive(Debug, Clone)]
pub struct ParticleEstimator {
    config: ParticleConfig,
    model: CartPoleModel,
    /// The particles and the stream as drawn at t = 0, for a reset.
    start: (BootstrapState, Rng),
    rng: Rng,
    particles: BootstrapState,
    ess: f64,
    /// The step an update failed at (its particles overflowed): the
    /// estimator then refuses every update until a reset.
    failed: Option<usize>,
}

impl ParticleEstimator {
    /// The filter of the plant `params` at control period `dt`, its particles
    /// drawn about `initial`, every draw from the stream of `seed`.
    ///
    /// # Errors
    /// For a bad `config` (named by its field), an `initial` state that is
    /// not finite, or particles that cannot be allocated.
    pub fn new(
        params: &CartPoleParams,
        dt: f64,
        initial: State,
        config: &ParticleConfig,
        seed: u64,
    ) -> Result<Self> {
        config.validate()?;
        check_initial(&initial)?;
        let mut model = CartPoleModel::new(*params, dt, initial, *config);
        let mut rng = rng::from_seed(seed);
        let particles = BootstrapState::start(&config.bootstrap(), &mut model, &mut rng)?;
        Ok(Self {
            config: *config,
            model,
            start: (particles.clone(), rng.clone()),
            rng,
            particles,
            ess: f64::NAN,
            failed: None,
        })
    }

    /// The particles, row-major (K, 4), and their weights after the last update.
    pub fn particles(&self) -> (&[f64], &[f64]) {
        (self.particles.particles(), self.particles.weights())
    }
}

impl Estimator for ParticleEstimator {
    fn update(&mut self, y: [f64; 2], force: Option<f64>) -> Result<State> {
        if let Some(t) = self.failed {
            return Err(Error::invalid(
                "update",
                format!("the estimator failed at step {t} (its particles overflowed); reset() starts it again"),
            ));
        }
        check_update(self.particles.steps() == 0, y, force)?;
        self.model.force = force.unwrap_or(0.0);
        let t = self.particles.steps();
        let result = self
            .particles
            .step(&self.config.bootstrap(), &mut self.model, &y, &mut self.rng)
            .and_then(|r| r.check(t, &y).map(|()| r));
        let mut mean = [0.0; 4];
        self.particles.mean_into(&mut mean);
        match result {
            Ok(r) if mean.iter().all(|v| v.is_finite()) => {
                self.ess = r.ess;
                Ok(mean)
            }
            Ok(_) => {
                self.failed = Some(t);
                Err(Error::invalid(
                    "y",
                    format!("the particles' mean overflowed at step {t}"),
                ))
            }
            Err(e) => {
                self.failed = Some(t);
                Err(e)
            }
        }
    }

    fn reset(&mut self) {
        (self.particles, self.rng) = self.start.clone();
        self.ess = f64::NAN;
        self.failed = None;
    }

    fn ess(&self) -> f64 {
        self.ess
    }

    fn covariance(&self) -> [[f64; 4]; 4] {
        let c = self.particles.covariance();
        std::array::from_fn(|i| std::array::from_fn(|j| c[4 * i + j]))
    }
}
