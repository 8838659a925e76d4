//! A full-state linear-quadratic regulator: the textbook controller, to show
//! what the plant allows. It reads the true state `[p, ṗ, φ, φ̇]`.
//!
//! 1. Linearise eqs (3)-(4) (with their damping terms) about upright at rest:
//!    `ẋ = A x + B f`.
//! 2. Discretise exactly for the zero-order hold of one control period dt:
//!    `[A_d B_d; 0 1] = exp([A B; 0 0] dt)` (nalgebra's Padé scaling and
//!    squaring), refusing an exponent too large to compute in bounded time.
//! 3. Solve the discrete algebraic Riccati equation
//!    `P = Q + A_dᵀ P A_d − A_dᵀ P B_d (R + B_dᵀ P B_d)⁻¹ B_dᵀ P A_d` by fixed-point
//!    iteration from `P = Q` in Joseph form until the relative change is below 1e-12.
//! 4. `f = −K x` with `K = (R + B_dᵀ P B_d)⁻¹ B_dᵀ P A_d`.
//!
//! Default weights (SI units): `Q = diag(1, 1, 10, 1)` and `R = 0.1`. They
//! weigh one radian of lean like √10 ≈ 3 m of cart offset, and one newton of
//! force like 0.3 m: at dt = 0.02 the gain is `K ≈ [−2.87, −6.58, −92.3, −23.6]`
//! (N/m, N·s/m, N/rad, N·s/rad), so a 0.1 rad lean asks for about 9 N.

use nalgebra::{Matrix4, Matrix5, RowVector4, Vector4};

use super::{clip, Controller, Observation};
use crate::error::{check_non_negative, check_positive};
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

/// Checks that the linearisation `(a, b)` of `params` is finite; if it is not,
/// names the parameter whose default value would make it so (extreme damping
/// against a light cart, for example), else `pole_half_length`.
fn check_linearisation(params: &CartPoleParams, a: &Matrix4<f64>, b: &Vector4<f64>) -> Result<()> {
    let finite =
        |(a, b): (Matrix4<f64>, Vector4<f64>)| a.iter().chain(b.iter()).all(|v| v.is_finite());
    if finite((*a, *b)) {
        return Ok(());
    }
    let d = CartPoleParams::default();
    let candidates = [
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
    ];
    let culprit = candidates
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

/// The stabilising solution P of the discrete algebraic Riccati equation
/// `P = Q + A_dᵀ P A_d − A_dᵀ P B_d (R + B_dᵀ P B_d)⁻¹ B_dᵀ P A_d`
/// (step 3 of the module docs), for the weights `config`.
///
/// # Errors
/// If the iteration does not converge in 100 000 steps (the pair is not
/// stabilisable) or turns non-finite.
pub fn dare(ad: &Matrix4<f64>, bd: &Vector4<f64>, config: &LqrConfig) -> Result<Matrix4<f64>> {
    let q = Matrix4::from_diagonal(&Vector4::from(config.q));
    let mut p = q;
    for _ in 0..100_000 {
        let pb = p * bd;
        let s = config.r + (bd.transpose() * pb)[0];
        let k = (pb.transpose() * ad) / s;
        // The Joseph form, a sum of positive semi-definite terms: the textbook
        // `Q + AᵀPA − AᵀPB k` cancels catastrophically here and diverges.
        let closed = ad - bd * k;
        let next = q + k.transpose() * k * config.r + closed.transpose() * p * closed;
        let next = (next + next.transpose()) * 0.5;
        if !next.iter().all(|v| v.is_finite()) {
            break;
        }
        let change = (next - p).abs().max();
        p = next;
        if change <= 1e-12 * p.abs().max() {
            return Ok(p);
        }
    }
    // Q, R and the plant's discretisation (dt) decide together; name them all.
    Err(Error::invalid(
        "lqr_q",
        format!(
            "the Riccati iteration did not converge for lqr_q = {:?}, lqr_r = {:e} and this plant and dt",
            config.q, config.r
        ),
    ))
}

/// The discrete LQR gain K (`f = −K x`) of `(ad, bd)` with weights `config`:
/// `K = (R + B_dᵀ P B_d)⁻¹ B_dᵀ P A_d` with P from [`dare`].
///
/// # Errors
/// As [`dare`].
pub fn dlqr(ad: &Matrix4<f64>, bd: &Vector4<f64>, config: &LqrConfig) -> Result<RowVector4<f64>> {
    let p = dare(ad, bd, config)?;
    let pb = p * bd;
    let s = config.r + (bd.transpose() * pb)[0];
    Ok((pb.transpose() * ad) / s)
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
        let gain = dlqr(&ad, &bd, config)?;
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
