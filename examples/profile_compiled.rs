//! Runs the bootstrap filter over a compiled model (StochVol, its callbacks
//! written in Rust, as the criterion bench does), for `perf record`,
//! `valgrind --tool=callgrind` and quick A/B timings: `cargo run --release
//! --example profile_compiled -- K REPS THREADS`. Prints the median time per
//! particle-step and a hash of every output (variants must agree bit for bit).
use pfpendulum::filter::compiled::{run_compiled, Threads};
use pfpendulum::filter::BootstrapConfig;
use rand::Rng;
use rand_distr::StandardNormal;

#[path = "../benches/support/stochvol.rs"]
mod stochvol;

fn main() {
    let arg = |i: usize, d: usize| {
        std::env::args()
            .nth(i)
            .map(|s| s.parse().unwrap())
            .unwrap_or(d)
    };
    let (k, reps, threads) = (arg(1, 1000), arg(2, 200), arg(3, 1));
    let steps = 100;
    let mut r = pfpendulum::rng::from_seed(3);
    let ys: Vec<f64> = (0..steps)
        .map(|_| 0.6 * r.sample::<f64, _>(StandardNormal))
        .collect();
    let model = stochvol::model();
    let config = BootstrapConfig {
        n_particles: k,
        ..BootstrapConfig::default()
    };
    let mut times = vec![];
    let mut hash = 0xcbf2_9ce4_8422_2325u64;
    for _ in 0..reps {
        let t0 = std::time::Instant::now();
        let out = run_compiled(
            config,
            &model,
            &ys,
            1,
            1,
            Threads::new(Some(threads)).unwrap(),
        )
        .unwrap();
        times.push(t0.elapsed().as_secs_f64() * 1e9 / (k * steps) as f64);
        let m = &out.moments;
        for v in m
            .mean
            .iter()
            .chain(&m.cov)
            .chain(&out.ess)
            .chain([&m.loglik])
        {
            hash = (hash ^ v.to_bits()).wrapping_mul(0x0100_0000_01b3);
        }
    }
    times.sort_by(f64::total_cmp);
    println!(
        "K = {k}, {threads} thread(s): median {:.2} ns a particle-step; hash {hash:016x}",
        times[times.len() / 2]
    );
}
