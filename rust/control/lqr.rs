//! A full-state linear-quadratic regulator: the textbook controller, to show
//! what the plant allows. It reads the true state `[p, ṗ, φ, φ̇]`.
//!
//! 1. Linearise eqs (3)-(4) (with their damping terms) about upright at rest:
//!    `ẋ = A x + B f`.
//! 2. Discretise exactly for the zero-order hold of one control period dt:
//!    `[A_d B_d; 0 1] = exp([A B; 0 0] dt)` (nalgebra's Padé scaling and
//!    squaring), refusing an exponent too large to compute in bounded time.
//! 3. Solve the discrete algebraic Riccati equation
//!    `P = Q + A_dᵀ P A_d − A_dᵀ P B_d (R + B_dᵀ P B_d)⁻¹ B_dᵀ P A_d` by the
//!    structure-preserving doubling algorithm (Chu, Fan, Lin & Wang 2004; see
//!    [`dare`]): quadratic convergence, so at most [`MAX_DOUBLINGS`] steps at
//!    any dt, until the relative change is below 1e-12.
//! 4. `f = −K x` with `K = (R + B_dᵀ P B_d)⁻¹ B_dᵀ P A_d`, refused unless the
//!    closed loop `A_d − B_d K` is stable (spectral radius < 1): weights that
//!    leave the fall from upright unpenalised (`lqr_q` all zero) would give K = 0.
//!
//! Default weights (SI units): `Q = diag(1, 1, 10, 1)` and `R = 0.1`. They
//! weigh one radian of lean like √10 ≈ 3 m of cart offset, and one newton of
//! force like 0.3 m: at dt = 0.02 the gain is `K ≈ [−2.87, −6.58, −92.3, −23.6]`
//! (N/m, N·s/m, N/rad, N·s/rad), so a 0.1 rad lean asks for about 9 N.

use nalgebra::{Matrix4, Matrix5, RowVector4, Vector4};

use super::{clip, Controller, Observation};
use crate::check::{check_non_negative, check_positive};
use crate::plant::CartPoleParams;
use crate::{Error, Result};

/// The LQR weights. [`Default`]: `Q = diag(1, 1, 10, 1)`, `R = 0.1`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LqrConfig {
    /// The diagonal of Q for `[p, ṗ, φ, φ̇]`, each >= 0, in 1/m², s²/m², 1/rad²,
    /// s²/rad².
    pub q: [f64; 4],
    /// R, > 0, in 1/N².
    pub r: f64,
}

impl Default for LqrConfig {
    fn default() -> Self {
        Self {
            q: [1.0, 1.0, 10.0, 1.0],
            r: 0.1,
        }
    }
}

/// `(A, B)` of the plant linearised about upright at rest.
pub fn linearise(params: &CartPoleParams) -> (Matrix4<f64>, Vector4<f64>) {
    let (m, l, g) = (params.pole_mass, params.pole_half_length, params.gravity);
    let (bc, bh) = (params.cart_damping, params.hinge_damping);
    let total = params.total_mass();
    let big_l = l * (4.0 / 3.0 - m / total);
    let ratio = m * l / total;
    // φ̈ = [g φ − (f − b_c ṗ)/M − b_h φ̇/(m l)] / L;  p̈ = (f − b_c ṗ)/M − (m l/M) φ̈.
    let phi_row = [0.0, bc / (total * big_l), g / big_l, -bh / (m * l * big_l)];
    let phi_b = -1.0 / (total * big_l);
    #[rustfmt::skip]
    let a = Matrix4::new(
        0.0, 1.0, 0.0, 0.0,
        0.0, -bc / total - ratio * phi_row[1], -ratio * phi_row[2], -ratio * phi_row[3],
        0.0, 0.0, 0.0, 1.0,
        phi_row[0], phi_row[1], phi_row[2], phi_row[3],
    );
    let b = Vector4::new(0.0, 1.0 / total - ratio * phi_b, 0.0, phi_b);
    (a, b)
}

/// The largest 1-norm of the exponent `[A B; 0 0]·dt` that [`discretise`]
/// accepts. Beyond it the Padé scaling and squaring of nalgebra's `exp` is not
/// bounded: it sizes its squarings from the norms of powers up to `M¹⁰`, and
/// once those overflow the count of squarings becomes `u64::MAX` (this
/// module's own series did the same with `i32::MAX`: about 96 s at dt = 1e308).
/// Up to 1e30, `M¹⁰` stays below 1e300 and `exp` takes at most about a hundred
/// squarings. Any realistic plant is far inside: the paper's has a norm of
/// about 0.4 at dt = 20 ms.
pub const MAX_EXPONENT_NORM: f64 = 1e30;

/// The exact zero-order-hold discretisation of `(a, b)` over `dt` seconds:
/// `[A_d B_d; 0 1] = exp([A B; 0 0] dt)`, by nalgebra's Padé scaling and
/// squaring.
///
/// # Errors
/// If the exponent has a non-finite entry or a 1-norm above
/// [`MAX_EXPONENT_NORM`] (checked before `exp` runs), or if `(A_d, B_d)`
/// overflows (a growing mode that gains more than 1e308 over `dt`); both are
/// reported against `dt`.
pub fn discretise(
    a: &Matrix4<f64>,
    b: &Vector4<f64>,
    dt: f64,
) -> Result<(Matrix4<f64>, Vector4<f64>)> {
    let mut m = Matrix5::zeros();
    m.fixed_view_mut::<4, 4>(0, 0).copy_from(&(a * dt));
    m.fixed_view_mut::<4, 1>(0, 4).copy_from(&(b * dt));
    // The 1-norm (largest column sum).
    let norm = m.abs().row_sum().max();
    if !(m.iter().all(|v| v.is_finite()) && norm <= MAX_EXPONENT_NORM) {
        return Err(Error::invalid(
            "dt",
            format!(
                "dt = {dt:e} s is too long for this plant: the exponent [A B; 0 0]·dt of its \
                 discretisation has norm {norm:e}, above {MAX_EXPONENT_NORM:e}"
            ),
        ));
    }
    let e = m.exp();
    if !e.iter().all(|v| v.is_finite()) {
        return Err(Error::invalid(
            "dt",
            format!(
                "dt = {dt:e} s is too long for this plant: its unstable mode grows beyond \
                 the largest float over one period (exp([A B; 0 0]·dt) overflows)"
            ),
        ));
    }
    Ok((
        e.fixed_view::<4, 4>(0, 0).into_owned(),
        e.fixed_view::<4, 1>(0, 4).into_owned(),
    ))
}

/// `params` with one parameter put back to its default, for each parameter
/// in turn (the dampings first: they are the likeliest to be extreme).
fn parameter_candidates(params: &CartPoleParams) -> [(&'static str, CartPoleParams); 6] {
    let d = CartPoleParams::default();
    [
        (
            "cart_damping",
            CartPoleParams {
                cart_damping: d.cart_damping,
                ..*params
            },
        ),
        (
            "hinge_damping",
            CartPoleParams {
                hinge_damping: d.hinge_damping,
                ..*params
            },
        ),
        (
            "gravity",
            CartPoleParams {
                gravity: d.gravity,
                ..*params
            },
        ),
        (
            "cart_mass",
            CartPoleParams {
                cart_mass: d.cart_mass,
                ..*params
            },
        ),
        (
            "pole_mass",
            CartPoleParams {
                pole_mass: d.pole_mass,
                ..*params
            },
        ),
        (
            "pole_half_length",
            CartPoleParams {
                pole_half_length: d.pole_half_length,
                ..*params
            },
        ),
    ]
}

/// Checks that the linearisation `(a, b)` of `params` is finite; if it is not,
/// names the parameter whose default value would make it so (extreme damping
/// against a light cart, for example), else `pole_half_length`.
fn check_linearisation(params: &CartPoleParams, a: &Matrix4<f64>, b: &Vector4<f64>) -> Result<()> {
    let finite =
        |(a, b): (Matrix4<f64>, Vector4<f64>)| a.iter().chain(b.iter()).all(|v| v.is_finite());
    if finite((*a, *b)) {
        return Ok(());
    }
    let culprit = parameter_candidates(params)
        .iter()
        .find(|(_, p)| finite(linearise(p)))
        .map_or("pole_half_length", |(name, _)| *name);
    Err(Error::invalid(
        culprit,
        format!(
            "the plant's linearisation about upright overflows for {params:?}: \
             the LQR cannot be designed"
        ),
    ))
}

/// The most doublings [`dare`] performs. Step k sums the cost over a horizon of
/// 2^k periods and the error then falls like `ρ^(2^k)` (ρ the closed loop's
/// spectral radius), so 60 doublings cover 1e18 periods: enough for any ρ
/// further than 1e-16 from 1. The defaults take about 10 at dt = 0.02 and 20
/// at dt = 1e-5.
pub const MAX_DOUBLINGS: usize = 60;

/// The weights' matrices `(Q, B_d R⁻¹ B_dᵀ)`; the second must be finite (an
/// `lqr_r` that underflows its reciprocal is refused).
fn weight_matrices(bd: &Vector4<f64>, config: &LqrConfig) -> Result<(Matrix4<f64>, Matrix4<f64>)> {
    let q = Matrix4::from_diagonal(&Vector4::from(config.q));
    let g = bd * bd.transpose() / config.r;
    if !all_finite(&g) {
        return Err(Error::invalid(
            "lqr_r",
            format!(
                "lqr_r = {:e} is too small for this plant and dt: B_d R⁻¹ B_dᵀ overflows",
                config.r
            ),
        ));
    }
    Ok((q, g))
}

fn all_finite(m: &Matrix4<f64>) -> bool {
    m.iter().all(|v| v.is_finite())
}

/// The error of a Riccati solution that could not be computed. Q, R and the
/// plant's discretisation (dt) decide together; [`LqrController::new`] finds
/// which one to blame.
fn riccati_failure(config: &LqrConfig, why: &str) -> Error {
    Error::invalid(
        "lqr_q",
        format!(
            "the Riccati equation has no computable stabilising solution for lqr_q = {:?}, \
             lqr_r = {:e} and this plant and dt: {why}",
            config.q, config.r
        ),
    )
}

/// The stabilising solution P of the discrete algebraic Riccati equation
/// `P = Q + A_dᵀ P A_d − A_dᵀ P B_d (R + B_dᵀ P B_d)⁻¹ B_dᵀ P A_d`
/// (step 3 of the module docs), for the weights `config`, by the
/// structure-preserving doubling algorithm (Chu, Fan, Lin & Wang 2004): with
/// `A₀ = A_d`, `G₀ = B_d R⁻¹ B_dᵀ`, `H₀ = Q` and `W = I + G_k H_k`,
///
/// `A_{k+1} = A_k W⁻¹ A_k`, `G_{k+1} = G_k + A_k W⁻¹ G_k A_kᵀ`,
/// `H_{k+1} = H_k + A_kᵀ H_k W⁻¹ A_k`,
///
/// and `H_k → P` quadratically. It stops when a doubling changes H by at most
/// 1e-12 of its size (max norms), after at most [`MAX_DOUBLINGS`]. Unlike the
/// fixed-point iteration `P ← Ricc(P)`, whose error falls only like `ρ^(2k)` and
/// so needs about 1/(1 − ρ) steps (millions for the defaults at dt = 1e-4),
/// its cost does not grow as dt shrinks.
///
/// P is the stabilising solution only if the weights detect every unstable
/// mode; [`dlqr`] checks the closed loop it gives.
///
/// # Errors
/// If `B_d R⁻¹ B_dᵀ` overflows (named `lqr_r`), or if the doubling turns
/// non-finite, meets a singular `W` or does not converge in [`MAX_DOUBLINGS`]
/// (named `lqr_q`; the message gives `lqr_q` and `lqr_r`).
pub fn dare(ad: &Matrix4<f64>, bd: &Vector4<f64>, config: &LqrConfig) -> Result<Matrix4<f64>> {
    let (q, g0) = weight_matrices(bd, config)?;
    let (mut a, mut g, mut h) = (*ad, g0, q);
    for _ in 0..MAX_DOUBLINGS {
        // G, H ⪰ 0, so G H has no negative eigenvalue and W is invertible in
        // exact arithmetic. W can still be badly scaled (G grows like the
        // controllability Gramian of an unstable plant over 2^k periods): full
        // pivoting solves cases where partial pivoting hits an exact zero pivot
        // (lqr_q = [1e-12, 0, 0, 0] at dt = 0.02; the defaults at dt = 10).
        let lu = (Matrix4::identity() + g * h).full_piv_lu();
        let (Some(wa), Some(wg)) = (lu.solve(&a), lu.solve(&g)) else {
            return Err(riccati_failure(config, "I + G H became singular"));
        };
        let next_h = h + a.transpose() * h * wa;
        let next_g = g + a * wg * a.transpose();
        a *= wa;
        // G and H are symmetric in exact arithmetic; keep them so.
        let next_h = (next_h + next_h.transpose()) * 0.5;
        g = (next_g + next_g.transpose()) * 0.5;
        if !(all_finite(&next_h) && all_finite(&g) && all_finite(&a)) {
            return Err(riccati_failure(config, "the doubling overflowed"));
        }
        let change = (next_h - h).abs().max();
        h = next_h;
        if change <= 1e-12 * h.abs().max() {
            return Ok(h);
        }
    }
    Err(riccati_failure(
        config,
        &format!("the doubling did not converge in {MAX_DOUBLINGS} steps"),
    ))
}

/// The spectral radius of `m` (largest eigenvalue modulus), from nalgebra's
/// real Schur form; None if its QR iteration does not converge in a bounded
/// number of sweeps (only for a non-finite or pathological `m`).
pub fn spectral_radius(m: &Matrix4<f64>) -> Option<f64> {
    if !all_finite(m) {
        return None;
    }
    let schur = nalgebra::linalg::Schur::try_new(*m, f64::EPSILON, 10_000)?;
    Some(
        schur
            .complex_eigenvalues()
            .iter()
            .fold(0.0f64, |r, e| r.max(e.norm())),
    )
}

/// The discrete LQR gain K (`f = −K x`) of `(ad, bd)` with weights `config`:
/// `K = (R + B_dᵀ P B_d)⁻¹ B_dᵀ P A_d` with P from [`dare`], checked to
/// stabilise: the closed loop `A_d − B_d K` must have spectral radius < 1.
///
/// # Errors
/// As [`dare`]; and, named `lqr_q`, if the closed loop is not stable. Then Q
/// leaves an unstable (or marginal) mode of the plant unpenalised, so the
/// cheapest policy lets it run: with `lqr_q` all zero, for example, K = 0 and
/// the pole falls. `(A_d, Q^½)` is not detectable.
pub fn dlqr(ad: &Matrix4<f64>, bd: &Vector4<f64>, config: &LqrConfig) -> Result<RowVector4<f64>> {
    let p = dare(ad, bd, config)?;
    let pb = p * bd;
    let s = config.r + (bd.transpose() * pb)[0];
    let k = (pb.transpose() * ad) / s;
    let radius = spectral_radius(&(ad - bd * k));
    match radius {
        Some(r) if r < 1.0 => Ok(k),
        _ => Err(Error::invalid(
            "lqr_q",
            format!(
                "lqr_q = {:?} and lqr_r = {:e} do not stabilise this plant at this dt: the \
                 closed loop A_d − B_d K has spectral radius {} (must be < 1), so Q leaves a \
                 mode that is unstable or marginal without control (the fall from upright, \
                 or the cart's drift) unpenalised: (A_d, Q^½) is not detectable",
                config.q,
                config.r,
                radius.map_or("undefined".to_string(), |r| format!("{r}")),
            ),
        )),
    }
}

/// Renames a failure of [`dlqr`] (reported against `lqr_q`) after the input
/// that, put back to its default, makes the design succeed: `lqr_r`, then
/// `lqr_q`, then `dt` (0.02 s), then the plant's parameters in the order of
/// [`check_linearisation`]. The message, which already lists Q and R, is kept.
/// At most nine more designs, each bounded, and only on the error path.
fn blame(params: &CartPoleParams, dt: f64, config: &LqrConfig, error: Error) -> Error {
    let d = LqrConfig::default();
    let designs = |p: &CartPoleParams, dt: f64, c: &LqrConfig| {
        let (a, b) = linearise(p);
        check_linearisation(p, &a, &b).is_ok()
            && discretise(&a, &b, dt).is_ok_and(|(ad, bd)| dlqr(&ad, &bd, c).is_ok())
    };
    let weights = [
        ("lqr_r", LqrConfig { r: d.r, ..*config }),
        ("lqr_q", LqrConfig { q: d.q, ..*config }),
        ("lqr_q", d),
    ];
    if let Some((name, _)) = weights.iter().find(|(_, c)| designs(params, dt, c)) {
        return error.renamed(name);
    }
    if designs(params, 0.02, config) {
        return error.renamed("dt");
    }
    match parameter_candidates(params)
        .iter()
        .find(|(_, p)| designs(p, dt, config))
    {
        Some((name, _)) => error.renamed(name),
        None => error,
    }
}

/// The LQR controller.
#[derive(Debug, Clone)]
pub struct LqrController {
    gain: RowVector4<f64>,
    force_limit: f64,
}

impl LqrController {
    /// The regulator of the plant `params` sampled every `dt` seconds with
    /// weights `config`, its force clipped to `force_limit` N (may be infinite).
    /// Steps 1-4 of the module docs; in bounded time (tens of microseconds).
    ///
    /// # Errors
    /// A parameter, `dt`, `lqr_q[i]` or `lqr_r` out of its domain; a `dt` or
    /// plant whose discretisation cannot be computed ([`discretise`]); weights
    /// that do not stabilise the plant (lqr_q all zero, say) or a Riccati
    /// equation that cannot be solved ([`dlqr`]). A design failure is reported
    /// against the first of `lqr_r`, `lqr_q`, `dt` and the plant's parameters
    /// whose default value would let the design succeed.
    pub fn new(
        params: &CartPoleParams,
        dt: f64,
        config: &LqrConfig,
        force_limit: f64,
    ) -> Result<Self> {
        params.validate()?;
        check_positive("dt", dt)?;
        for (i, &q) in config.q.iter().enumerate() {
            check_non_negative(&format!("lqr_q[{i}]"), q)?;
        }
        check_positive("lqr_r", config.r)?;
        let (a, b) = linearise(params);
        // Both checked before `exp` runs, so that every accepted input takes
        // bounded time (see MAX_EXPONENT_NORM).
        check_linearisation(params, &a, &b)?;
        let (ad, bd) = discretise(&a, &b, dt)?;
        let gain = dlqr(&ad, &bd, config).map_err(|e| blame(params, dt, config, e))?;
        Ok(Self { gain, force_limit })
    }

    /// K, in N/m, N·s/m, N/rad, N·s/rad.
    pub fn gain(&self) -> [f64; 4] {
        [self.gain[0], self.gain[1], self.gain[2], self.gain[3]]
    }
}

impl Controller for LqrController {
    fn force(&mut self, obs: &Observation) -> f64 {
        let x = Vector4::from(obs.state);
        clip(-(self.gain * x)[0], self.force_limit)
    }
}
