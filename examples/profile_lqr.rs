//! Times `LqrController::new` with the default plant and weights:
//! `cargo run --release --no-default-features --example profile_lqr -- REPS`.
//! Prints, for each dt, the fastest and median time of one construction, and
//! the time of the fixed-point Riccati iteration the doubling replaced (the
//! named peer; "cap" when it does not converge in its 100 000 steps).
use pfpendulum::control::lqr::{dare, discretise, linearise, spectral_radius, LqrConfig};
use pfpendulum::control::LqrController;
use pfpendulum::plant::CartPoleParams;
use std::time::Instant;

fn main() {
    let reps: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse().unwrap())
        .unwrap_or(2000);
    let params = CartPoleParams::default();
    let config = LqrConfig::default();
    for dt in [1e-5, 1e-4, 1e-3, 0.02, 0.1, 1.0] {
        let mut times = Vec::with_capacity(reps);
        let mut gain = [0.0; 4];
        for _ in 0..reps {
            let t = Instant::now();
            let c = LqrController::new(&params, dt, &config, f64::INFINITY).unwrap();
            times.push(t.elapsed().as_secs_f64());
            gain = std::hint::black_box(c.gain());
        }
        times.sort_by(f64::total_cmp);
        let (a, b) = linearise(&params);
        let (ad, bd) = discretise(&a, &b, dt).unwrap();
        let p = dare(&ad, &bd, &config).unwrap();
        let pb = p * bd;
        let k = (pb.transpose() * ad) / (config.r + (bd.transpose() * pb)[0]);
        let radius = spectral_radius(&(ad - bd * k)).unwrap();
        let t = Instant::now();
        let fixed = fixed_point(&ad, &bd, &config);
        let peer = t.elapsed().as_secs_f64() * 1e6;
        println!(
            "dt {dt:e}: fixed point {peer:.0} us ({fixed}); new: fastest {:.2} us, median {:.2} us; K = {gain:.4?}, rho = {radius}",
            times[0] * 1e6,
            times[reps / 2] * 1e6
        );
    }
}

/// The old solver: `P ← Ricc(P)` in Joseph form from `P = Q`, until the
/// relative change is below 1e-12, at most 100 000 steps.
fn fixed_point(
    ad: &nalgebra::Matrix4<f64>,
    bd: &nalgebra::Vector4<f64>,
    config: &LqrConfig,
) -> &'static str {
    let q = nalgebra::Matrix4::from_diagonal(&nalgebra::Vector4::from(config.q));
    let mut p = q;
    for _ in 0..100_000 {
        let pb = p * bd;
        let k = (pb.transpose() * ad) / (config.r + (bd.transpose() * pb)[0]);
        let closed = ad - bd * k;
        let next = q + k.transpose() * k * config.r + closed.transpose() * p * closed;
        let next = (next + next.transpose()) * 0.5;
        let change = (next - p).abs().max();
        p = std::hint::black_box(next);
        if change <= 1e-12 * p.abs().max() {
            return "converged";
        }
    }
    "cap"
}
