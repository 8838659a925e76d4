//! Runs the shared filter's step in a loop, for `perf record` and quick A/B
//! timings (prints the fastest of 15 chunks, the least noisy figure on a shared
//! machine, and the median).
use pfpendulum::filter::{SharedConfig, SharedLikelihoodFilter};
fn main() {
    let k: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse().unwrap())
        .unwrap_or(500);
    let steps: usize = std::env::args()
        .nth(2)
        .map(|s| s.parse().unwrap())
        .unwrap_or(200_000);
    let mut f = SharedLikelihoodFilter::new(
        SharedConfig {
            n_particles: k,
            ..SharedConfig::default()
        },
        1,
    )
    .unwrap();
    let mut acc = 0.0;
    let chunk = (steps / 15).max(1);
    let mut times = vec![];
    let mut t = 0;
    for _ in 0..15 {
        let t0 = std::time::Instant::now();
        for _ in 0..chunk {
            acc += f.step(0.25 + 0.2 * (t as f64 * 0.05).sin()).unwrap()[1];
            t += 1;
        }
        times.push(t0.elapsed().as_secs_f64() * 1e6 / chunk as f64);
    }
    times.sort_by(f64::total_cmp);
    println!(
        "k={k}: min {:.3} us/step, median {:.3} ({acc})",
        times[0], times[7]
    );
}
