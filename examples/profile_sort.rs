//! Sorts the shared filter's real step-3 input repeatedly: `cargo run --release
//! --example profile_sort -- K REPS`. Prints the fastest and median time.
use pfpendulum::filter::sort::{sort_ascending, SortScratch};
use rand_distr::{Distribution, StandardNormal};
fn main() {
    let k: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse().unwrap())
        .unwrap_or(1_000_000);
    let reps: usize = std::env::args()
        .nth(2)
        .map(|s| s.parse().unwrap())
        .unwrap_or(50);
    let mut r = pfpendulum::rng::from_seed(1);
    // A resampled, sorted set (copies of a Gaussian cloud) plus the step-2 noise.
    let mut cloud: Vec<f64> = (0..k)
        .map(|_| {
            let e: f64 = StandardNormal.sample(&mut r);
            0.25 + 0.01 * e
        })
        .collect();
    cloud.sort_unstable_by(f64::total_cmp);
    let base: Vec<f64> = cloud
        .iter()
        .map(|&c| {
            let e: f64 = StandardNormal.sample(&mut r);
            c + 0.01 * e
        })
        .collect();
    let mut scratch = SortScratch::default();
    let mut spare = Vec::new();
    let mut times = vec![];
    let mut v = base.clone();
    for _ in 0..reps {
        v.copy_from_slice(&base);
        let t0 = std::time::Instant::now();
        sort_ascending(&mut v, &mut scratch, &mut spare);
        times.push(t0.elapsed().as_secs_f64());
    }
    assert!(v.windows(2).all(|p| p[0] <= p[1]));
    times.sort_by(f64::total_cmp);
    println!(
        "k={k}: min {:.3} us/sort ({:.2} ns/value), median {:.3} us",
        times[0] * 1e6,
        times[0] * 1e9 / k as f64,
        times[reps / 2] * 1e6
    );
}
