//! Runs the bootstrap filter on a 2-D linear-Gaussian model (as the criterion
//! bench does), for `perf record` and quick A/B timings: `cargo run --release
//! --example profile_bootstrap -- K REPS [ESS_THRESHOLD]`. Prints the fastest and median time per
//! particle-step, and a hash of every output (means, covariances, ESS, resampling
//! flags, log-likelihood: variants must agree bit for bit).
use nalgebra::{DMatrix, DVector};
use pfpendulum::filter::{BootstrapConfig, BootstrapFilter};
use pfpendulum::model::LinearGaussianModel;
fn main() {
    let arg = |i: usize, d: usize| {
        std::env::args()
            .nth(i)
            .map(|s| s.parse().unwrap())
            .unwrap_or(d)
    };
    let (k, reps) = (arg(1, 100_000), arg(2, 15));
    let ess_threshold: f64 = std::env::args()
        .nth(3)
        .map(|s| s.parse().unwrap())
        .unwrap_or(1.0);
    let steps = 100;
    let model = LinearGaussianModel::new(
        DMatrix::from_row_slice(2, 2, &[1.0, 0.1, 0.0, 1.0]),
        DMatrix::identity(2, 2),
        DMatrix::from_row_slice(1, 2, &[1.0, 0.0]),
        DMatrix::from_row_slice(2, 2, &[0.01, 0.0, 0.0, 0.01]),
        DMatrix::from_row_slice(1, 1, &[0.25]),
        DVector::zeros(2),
        DMatrix::identity(2, 2),
    )
    .unwrap();
    let (_, ys) = model
        .simulate(steps, &mut pfpendulum::rng::from_seed(9))
        .unwrap();
    let filter = BootstrapFilter::new(
        model,
        BootstrapConfig {
            n_particles: k,
            ess_threshold,
            ..BootstrapConfig::default()
        },
    )
    .unwrap();
    let mut times = vec![];
    let mut hash = 0u64;
    for _ in 0..reps {
        let t0 = std::time::Instant::now();
        let out = filter.run(&ys, &mut pfpendulum::rng::from_seed(1)).unwrap();
        times.push(t0.elapsed().as_secs_f64() * 1e9 / (k * steps) as f64);
        // FNV-1a over every output's bits: variants must agree exactly.
        hash = 0xcbf2_9ce4_8422_2325;
        let m = &out.moments;
        let values = m
            .mean
            .iter()
            .chain(&m.cov)
            .chain(&out.ess)
            .chain([&m.loglik]);
        let bits = values
            .map(|v| v.to_bits())
            .chain(out.resampled.iter().map(|&r| r as u64));
        for b in bits {
            hash = (hash ^ b).wrapping_mul(0x0100_0000_01b3);
        }
    }
    times.sort_by(f64::total_cmp);
    println!(
        "k={k}: min {:.2} ns/particle-step, median {:.2} (outputs {hash:016x})",
        times[0],
        times[reps / 2]
    );
}
