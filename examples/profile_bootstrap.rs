//! Runs the bootstrap filter on a 2-D linear-Gaussian model (as the criterion
//! bench does), for `perf record` and quick A/B timings: `cargo run --release
//! --example profile_bootstrap -- K REPS [ESS_THRESHOLD]`. Prints the fastest and median time per
//! particle-step, and a hash of every output (means, covariances, ESS, resampling
//! flags, log-likelihood: variants must agree bit for bit).
use pfpendulum::filter::{BootstrapConfig, BootstrapFilter};

#[path = "../benches/support/lg_model.rs"]
mod lg_model;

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
    let (model, ys) = lg_model::model_and_observations(steps);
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
