//! The linear-Gaussian state-space model, eqs (1)-(2) of the paper:
//!
//! ```text
//! x_t = F x_{t-1} + G v_t,   v_t ~ N(0, Q)        (1)
//! y_t = H x_t + w_t,         w_t ~ N(0, R)        (2)
//! x_0 ~ N(m0, P0)
//! ```
//!
//! `y_0` observes `x_0`: there is no transition before the first observation.
//! F, G, H are time-invariant here (the paper writes `F_t`, `G_t`, `H_t`).

use nalgebra::{DMatrix, DVector};
use rand::Rng;
use rand_distr::StandardNormal;

use super::StateSpaceModel;
use crate::{Error, Result};

/// Eqs (1)-(2) with matrices of any dimension. Build with [`LinearGaussianModel::new`].
#[derive(Debug, Clone)]
pub struct LinearGaussianModel {
    pub(crate) f: DMatrix<f64>,
    pub(crate) g: DMatrix<f64>,
    pub(crate) h: DMatrix<f64>,
    pub(crate) q: DMatrix<f64>,
    pub(crate) r: DMatrix<f64>,
    pub(crate) m0: DVector<f64>,
    pub(crate) p0: DMatrix<f64>,
    // Row-major copies and factors for the particle loops.
    f_rows: Vec<f64>,
    /// `G S` with `S S^T = Q`, n x q, row-major: the noise map from iid N(0, 1).
    gs_rows: Vec<f64>,
    h_rows: Vec<f64>,
    /// `S0` with `S0 S0^T = P0`, row-major.
    p0_sqrt_rows: Vec<f64>,
    /// `L` with `L L^T = R`, row-major lower-triangular.
    r_chol_rows: Vec<f64>,
    /// `L^{-1}`, row-major lower-triangular.
    r_chol_inv_rows: Vec<f64>,
    /// `-(d/2) ln 2 pi - (1/2) ln det R`.
    log_norm: f64,
}

fn rows(m: &DMatrix<f64>) -> Vec<f64> {
    m.transpose().as_slice().to_vec()
}

fn check_all_finite(argument: &str, m: &DMatrix<f64>) -> Result<()> {
    match m.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(Error::invalid(
            argument,
            format!(
                "must be finite, got {} at ({}, {})",
                m[i],
                i % m.nrows(),
                i / m.nrows()
            ),
        )),
    }
}

fn check_shape(argument: &str, m: &DMatrix<f64>, rows: usize, cols: usize) -> Result<()> {
    if m.shape() == (rows, cols) {
        Ok(())
    } else {
        Err(Error::shape(
            argument,
            format!(
                "expected ({rows}, {cols}), got {:?} (n is F's size, q G's columns, d H's rows)",
                m.shape()
            ),
        ))
    }
}

/// A factor `S` with `S S^T = A` of a symmetric positive semidefinite `A`.
fn psd_sqrt(argument: &str, a: &DMatrix<f64>) -> Result<DMatrix<f64>> {
    let scale = a.iter().fold(1.0_f64, |m, v| m.max(v.abs()));
    if (a - a.transpose()).iter().any(|v| v.abs() > 1e-9 * scale) {
        return Err(Error::invalid(argument, "must be symmetric"));
    }
    let eig = a.clone().symmetric_eigen();
    let min = eig.eigenvalues.min();
    if min < -1e-9 * scale {
        return Err(Error::invalid(
            argument,
            format!("must be positive semidefinite, has eigenvalue {min}"),
        ));
    }
    let mut s = eig.eigenvectors;
    for (j, lambda) in eig.eigenvalues.iter().enumerate() {
        let root = lambda.max(0.0).sqrt();
        s.column_mut(j).scale_mut(root);
    }
    Ok(s)
}

impl LinearGaussianModel {
    /// Builds the model and validates it once.
    ///
    /// Shapes: `F` (n, n), `G` (n, q), `H` (d, n), `Q` (q, q), `R` (d, d), `m0` (n),
    /// `P0` (n, n). `Q` and `P0` must be symmetric positive semidefinite, `R`
    /// symmetric positive definite (the observation density needs its inverse).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        f: DMatrix<f64>,
        g: DMatrix<f64>,
        h: DMatrix<f64>,
        q: DMatrix<f64>,
        r: DMatrix<f64>,
        m0: DVector<f64>,
        p0: DMatrix<f64>,
    ) -> Result<Self> {
        let n = f.nrows();
        if n == 0 {
            return Err(Error::shape("F", "must be at least 1 x 1"));
        }
        check_shape("F", &f, n, n)?;
        let qd = g.ncols();
        if qd == 0 {
            return Err(Error::shape("G", "must have at least one column"));
        }
        check_shape("G", &g, n, qd)?;
        let d = h.nrows();
        if d == 0 {
            return Err(Error::shape("H", "must have at least one row"));
        }
        check_shape("H", &h, d, n)?;
        check_shape("Q", &q, qd, qd)?;
        check_shape("R", &r, d, d)?;
        if m0.len() != n {
            return Err(Error::shape(
                "m0",
                format!("expected ({n},), got ({},)", m0.len()),
            ));
        }
        check_shape("P0", &p0, n, n)?;
        for (name, m) in [
            ("F", &f),
            ("G", &g),
            ("H", &h),
            ("Q", &q),
            ("R", &r),
            ("P0", &p0),
        ] {
            check_all_finite(name, m)?;
        }
        if let Some(v) = m0.iter().find(|v| !v.is_finite()) {
            return Err(Error::invalid("m0", format!("must be finite, got {v}")));
        }
        let q_sqrt = psd_sqrt("Q", &q)?;
        let p0_sqrt = psd_sqrt("P0", &p0)?;
        let scale = r.iter().fold(1.0_f64, |m, v| m.max(v.abs()));
        if (&r - r.transpose()).iter().any(|v| v.abs() > 1e-9 * scale) {
            return Err(Error::invalid("R", "must be symmetric"));
        }
        let chol = r
            .clone()
            .cholesky()
            .ok_or_else(|| Error::invalid("R", "must be positive definite"))?;
        let l = chol.l();
        let log_det: f64 = 2.0 * l.diagonal().iter().map(|v| v.ln()).sum::<f64>();
        let l_inv = l
            .clone()
            .try_inverse()
            .ok_or_else(|| Error::invalid("R", "must be positive definite"))?;
        let log_norm = -0.5 * (d as f64 * (2.0 * std::f64::consts::PI).ln() + log_det);
        if !log_norm.is_finite() {
            return Err(Error::invalid("R", "is too close to singular"));
        }
        let gs = &g * &q_sqrt;
        // The factors drive every draw: one that overflowed (Q or P0 near the
        // largest float, whose square root's eigen-decomposition overflows, or
        // G times that root) would make simulate and the filters return NaN.
        for (name, factor, what) in [
            ("Q", &q_sqrt, "its square root"),
            ("G", &gs, "G times the square root of Q"),
            ("P0", &p0_sqrt, "its square root"),
            ("R", &l, "its Cholesky factor"),
            ("R", &l_inv, "the inverse of its Cholesky factor"),
        ] {
            if let Some(v) = factor.iter().find(|v| !v.is_finite()) {
                return Err(Error::invalid(
                    name,
                    format!("is too large: {what} overflows (holds {v})"),
                ));
            }
        }
        Ok(Self {
            f_rows: rows(&f),
            gs_rows: rows(&gs),
            h_rows: rows(&h),
            p0_sqrt_rows: rows(&p0_sqrt),
            r_chol_rows: rows(&l),
            r_chol_inv_rows: rows(&l_inv),
            log_norm,
            f,
            g,
            h,
            q,
            r,
            m0,
            p0,
        })
    }

    /// [`StateSpaceModel::predict`] for any dimensions.
    fn predict_general<R: Rng + ?Sized>(&self, previous: &[f64], rng: &mut R, next: &mut [f64]) {
        let n = self.state_dim();
        let qd = self.noise_dim();
        let mut z = vec![0.0; qd];
        for (x, out) in previous.chunks_exact(n).zip(next.chunks_exact_mut(n)) {
            z.iter_mut().for_each(|v| *v = rng.sample(StandardNormal));
            for ((o, f_row), gs_row) in out
                .iter_mut()
                .zip(self.f_rows.chunks_exact(n))
                .zip(self.gs_rows.chunks_exact(qd))
            {
                let fx: f64 = f_row.iter().zip(x).map(|(a, b)| a * b).sum();
                let gv: f64 = gs_row.iter().zip(&z).map(|(a, b)| a * b).sum();
                *o = fx + gv;
            }
        }
    }

    /// [`StateSpaceModel::log_likelihood`] for any dimensions.
    fn log_likelihood_general(&self, y: &[f64], particles: &[f64], out: &mut [f64]) {
        let n = self.state_dim();
        let d = self.observation_dim();
        let mut e = vec![0.0; d];
        for (x, lw) in particles.chunks_exact(n).zip(out.iter_mut()) {
            for i in 0..d {
                let hx: f64 = self.h_rows[i * n..(i + 1) * n]
                    .iter()
                    .zip(x)
                    .map(|(a, b)| a * b)
                    .sum();
                e[i] = y[i] - hx;
            }
            // Mahalanobis norm through the lower-triangular L^{-1}.
            let mut quad = 0.0;
            for i in 0..d {
                let zi: f64 = (0..=i)
                    .map(|j| self.r_chol_inv_rows[i * d + j] * e[j])
                    .sum();
                quad += zi * zi;
            }
            *lw = self.log_norm - 0.5 * quad;
        }
    }

    /// [`StateSpaceModel::predict`] for `N` states and `Q` noise inputs.
    // Index loops, as in the general version (which they must match bit for
    // bit), read more plainly than iterator chains here.
    #[allow(clippy::needless_range_loop)]
    fn predict_fixed<const N: usize, const Q: usize, R: Rng + ?Sized>(
        &self,
        previous: &[f64],
        rng: &mut R,
        next: &mut [f64],
    ) {
        let f: [[f64; N]; N] =
            std::array::from_fn(|i| std::array::from_fn(|j| self.f_rows[i * N + j]));
        let g: [[f64; Q]; N] =
            std::array::from_fn(|i| std::array::from_fn(|j| self.gs_rows[i * Q + j]));
        for (x, out) in previous.chunks_exact(N).zip(next.chunks_exact_mut(N)) {
            let z: [f64; Q] = std::array::from_fn(|_| rng.sample(StandardNormal));
            for i in 0..N {
                let fx: f64 = f[i].iter().zip(x).map(|(a, b)| a * b).sum();
                let gv: f64 = g[i].iter().zip(&z).map(|(a, b)| a * b).sum();
                out[i] = fx + gv;
            }
        }
    }

    /// [`StateSpaceModel::log_likelihood`] for `N` states and `D` observations.
    #[allow(clippy::needless_range_loop)]
    fn log_likelihood_fixed<const N: usize, const D: usize>(
        &self,
        y: &[f64],
        particles: &[f64],
        out: &mut [f64],
    ) {
        let h: [[f64; N]; D] =
            std::array::from_fn(|i| std::array::from_fn(|j| self.h_rows[i * N + j]));
        let l: [[f64; D]; D] =
            std::array::from_fn(|i| std::array::from_fn(|j| self.r_chol_inv_rows[i * D + j]));
        for (x, lw) in particles.chunks_exact(N).zip(out.iter_mut()) {
            let e: [f64; D] = std::array::from_fn(|i| {
                let hx: f64 = h[i].iter().zip(x).map(|(a, b)| a * b).sum();
                y[i] - hx
            });
            let mut quad = 0.0;
            for i in 0..D {
                let zi: f64 = (0..=i).map(|j| l[i][j] * e[j]).sum();
                quad += zi * zi;
            }
            *lw = self.log_norm - 0.5 * quad;
        }
    }

    /// The dimension q of the system noise `v_t`.
    pub fn noise_dim(&self) -> usize {
        self.g.ncols()
    }

    /// Simulates a trajectory of `steps` states and observations. Returns
    /// `(xs, ys)`, row-major `(steps, n)` and `(steps, d)`.
    ///
    /// # Errors
    /// If the arrays cannot be allocated (`steps` absurdly large), or if a
    /// state or observation overflows f64 (an explosive `F`, such as
    /// `[[1e200]]`): named `model`, never a NaN or infinite output.
    pub fn simulate<R: Rng + ?Sized>(
        &self,
        steps: usize,
        rng: &mut R,
    ) -> Result<(Vec<f64>, Vec<f64>)> {
        let (n, d) = (self.state_dim(), self.observation_dim());
        let mut xs =
            crate::error::try_vec("steps", crate::error::checked_size("steps", steps, n)?, 0.0)?;
        let mut ys =
            crate::error::try_vec("steps", crate::error::checked_size("steps", steps, d)?, 0.0)?;
        let mut x = vec![0.0; n];
        for t in 0..steps {
            if t == 0 {
                self.sample_initial(rng, &mut x);
            } else {
                let prev = x.clone();
                self.predict(t, &prev, rng, &mut x);
            }
            xs[t * n..(t + 1) * n].copy_from_slice(&x);
            let y = &mut ys[t * d..(t + 1) * d];
            for (i, yi) in y.iter_mut().enumerate() {
                let hx: f64 = (0..n).map(|j| self.h_rows[i * n + j] * x[j]).sum();
                *yi = hx;
            }
            let noise: Vec<f64> = (0..d).map(|_| rng.sample(StandardNormal)).collect();
            for (i, yi) in y.iter_mut().enumerate() {
                *yi += (0..=i)
                    .map(|j| self.r_chol_rows[i * d + j] * noise[j])
                    .sum::<f64>();
            }
            if let Some(v) = x.iter().chain(y.iter()).find(|v| !v.is_finite()) {
                return Err(Error::invalid(
                    "model",
                    format!(
                        "the simulated state or observation became {v} at step {t}: \
                         the model's states overflow"
                    ),
                ));
            }
        }
        Ok((xs, ys))
    }
}

impl StateSpaceModel for LinearGaussianModel {
    fn state_dim(&self) -> usize {
        self.f.nrows()
    }

    fn observation_dim(&self) -> usize {
        self.h.nrows()
    }

    fn sample_initial<R: Rng + ?Sized>(&self, rng: &mut R, particles: &mut [f64]) {
        let n = self.state_dim();
        let mut z = vec![0.0; n];
        for x in particles.chunks_exact_mut(n) {
            z.iter_mut().for_each(|v| *v = rng.sample(StandardNormal));
            for ((xi, row), m) in x
                .iter_mut()
                .zip(self.p0_sqrt_rows.chunks_exact(n))
                .zip(self.m0.iter())
            {
                *xi = m + row.iter().zip(&z).map(|(a, b)| a * b).sum::<f64>();
            }
        }
    }

    fn predict<R: Rng + ?Sized>(&self, _t: usize, previous: &[f64], rng: &mut R, next: &mut [f64]) {
        let n = self.state_dim();
        let qd = self.noise_dim();
        // Small dimensions get loops of fixed length, which the compiler unrolls
        // into registers; the arithmetic, and so every bit, is that of the
        // general loop (`predict_general`; tested bit for bit).
        macro_rules! fixed {
            ($($n:literal, $q:literal);*) => {
                match (n, qd) {
                    $(($n, $q) => return self.predict_fixed::<$n, $q, R>(previous, rng, next),)*
                    _ => {}
                }
            };
        }
        fixed!(1, 1; 1, 2; 1, 3; 1, 4; 2, 1; 2, 2; 2, 3; 2, 4; 3, 1; 3, 2; 3, 3; 3, 4; 4, 1; 4, 2; 4, 3; 4, 4);
        self.predict_general(previous, rng, next);
    }

    fn log_likelihood(&self, _t: usize, y: &[f64], particles: &[f64], out: &mut [f64]) {
        let n = self.state_dim();
        let d = self.observation_dim();
        macro_rules! fixed {
            ($($n:literal, $d:literal);*) => {
                match (n, d) {
                    $(($n, $d) => return self.log_likelihood_fixed::<$n, $d>(y, particles, out),)*
                    _ => {}
                }
            };
        }
        fixed!(1, 1; 1, 2; 1, 3; 1, 4; 2, 1; 2, 2; 2, 3; 2, 4; 3, 1; 3, 2; 3, 3; 3, 4; 4, 1; 4, 2; 4, 3; 4, 4);
        self.log_likelihood_general(y, particles, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng;
    use nalgebra::{DMatrix, DVector};

    fn model(n: usize, q: usize, d: usize, r: &mut crate::rng::Rng) -> LinearGaussianModel {
        let mut m = |rows, cols| DMatrix::from_fn(rows, cols, |_, _| r.random::<f64>() - 0.5);
        let (f, g, h) = (m(n, n), m(n, q), m(d, n));
        // Positive-definite Q and R: A Aᵀ + I.
        let (a, b) = (m(q, q), m(d, d));
        let q_cov = &a * a.transpose() + DMatrix::identity(q, q);
        let r_cov = &b * b.transpose() + DMatrix::identity(d, d);
        LinearGaussianModel::new(
            f,
            g,
            h,
            q_cov,
            r_cov,
            DVector::zeros(n),
            DMatrix::identity(n, n),
        )
        .unwrap()
    }

    /// The fixed-size loops for small dimensions must give the general loops'
    /// bits: same draws, same products, same order of sums.
    #[test]
    fn fixed_dimension_loops_match_the_general_ones_bit_for_bit() {
        let mut r = rng::from_seed(11);
        for n in 1..=5 {
            for q in 1..=5 {
                for d in 1..=5 {
                    let m = model(n, q, d, &mut r);
                    let k = 37;
                    let prev: Vec<f64> =
                        (0..k * n).map(|_| r.random::<f64>() * 4.0 - 2.0).collect();
                    let (mut a, mut b) = (vec![0.0; k * n], vec![0.0; k * n]);
                    m.predict(1, &prev, &mut rng::from_seed(5), &mut a);
                    m.predict_general(&prev, &mut rng::from_seed(5), &mut b);
                    assert_eq!(a, b, "predict, n={n} q={q}");
                    let y: Vec<f64> = (0..d).map(|_| r.random::<f64>()).collect();
                    let (mut a, mut b) = (vec![0.0; k], vec![0.0; k]);
                    m.log_likelihood(1, &y, &prev, &mut a);
                    m.log_likelihood_general(&y, &prev, &mut b);
                    assert_eq!(a, b, "log_likelihood, n={n} d={d}");
                }
            }
        }
    }
}
