//! Benches of the state estimators (issue 22): one control step's update of
//! the Kalman filter and of the bootstrap particle filter against K, the
//! particle filter's model alone (its floor: K × 4 RK4 evaluations of eqs
//! (3)-(4) and the noise draws), and whole 20 s episodes of the LQR on the
//! bootstrap filter (K = 1000) on both plants, beside the LQR on the true
//! state (the peer in the same run).
//!
//! Episode throughput is in control steps (dt = 20 ms): the real-time factor,
//! simulated seconds per wall second, is `elem/s × 0.02`.
//!
//! `CARGO_BUILD_JOBS=1 cargo bench --bench estimators`

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use pfpendulum::control::estimate::CartPoleModel;
use pfpendulum::control::{
    Estimator, KalmanConfig, KalmanEstimator, ParticleConfig, ParticleEstimator,
};
use pfpendulum::episode::{run_episode, EstimatorKind, PlantKind, Scenario};
use pfpendulum::filter::Scheme;
use pfpendulum::model::BatchedModel;
use pfpendulum::plant::{CartPoleParams, Integrator};
use pfpendulum::rng;

const DT: f64 = 0.02;
const START: [f64; 4] = [0.0, 0.0, 0.1, 0.0];
const Q: [f64; 4] = [1e-3, 1e-2, 1e-3, 1e-2];

fn particle_config(k: usize) -> ParticleConfig {
    ParticleConfig {
        n_particles: k,
        integrator: Integrator::Rk4,
        substeps: 1,
        process_std: Q,
        measurement_std: [0.001, 0.005],
        initial_std: [0.01; 4],
        jump_probability: 0.0,
        jump_std: [0.1, 1.0],
        scheme: Scheme::Systematic,
        ess_threshold: 0.5,
    }
}

/// A measurement sequence near upright: what the estimators update on.
fn measurements(n: usize) -> Vec<[f64; 2]> {
    (0..n)
        .map(|k| {
            let t = k as f64 * DT;
            [0.01 * t.sin(), 0.1 * (-t).exp() * (5.0 * t).cos()]
        })
        .collect()
}

/// 100 updates (2 s of control steps).
fn updates(c: &mut Criterion) {
    let ys = measurements(100);
    let mut group = c.benchmark_group("estimator_update");
    group.throughput(Throughput::Elements(ys.len() as u64));
    let params = CartPoleParams::default();
    group.bench_function("kalman", |b| {
        let config = KalmanConfig {
            process_std: Q,
            measurement_std: [0.001, 0.005],
            initial_std: [0.01; 4],
        };
        b.iter_batched(
            || KalmanEstimator::new(&params, DT, START, &config).unwrap(),
            |mut e| run(&mut e, &ys),
            BatchSize::SmallInput,
        );
    });
    for k in [100usize, 1000, 10_000] {
        group.bench_function(format!("bootstrap_{k}"), |b| {
            b.iter_batched(
                || ParticleEstimator::new(&params, DT, START, &particle_config(k), 1).unwrap(),
                |mut e| run(&mut e, &ys),
                BatchSize::SmallInput,
            );
        });
    }
    // The floor: the model's transition alone (integration and noise), K = 1000.
    group.bench_function("bootstrap_1000_model_transition_only", |b| {
        let mut model = CartPoleModel::new(params, DT, START, particle_config(1000));
        let mut r = rng::from_seed(2);
        let (x, _) = model.initial(1000, &mut r).unwrap();
        let mut next = x.clone();
        b.iter(|| {
            for _ in 0..ys.len() {
                model.force = 1.0;
                model.transition(1, &x, &mut r, &mut next).unwrap();
            }
            black_box(next[0])
        });
    });
    group.finish();
}

fn run(e: &mut dyn Estimator, ys: &[[f64; 2]]) -> f64 {
    let mut force = None;
    let mut last = 0.0;
    for y in ys {
        last = e.update(*y, force).unwrap()[2];
        force = Some(1.0);
    }
    black_box(last)
}

/// `s` over 2.5 mm pieces on the fixed plant of the report's LQR baseline.
fn surviving(s: Scenario) -> Scenario {
    Scenario {
        debris_size: 0.0025,
        hinge_damping: 0.2,
        track_half_length: 1e6,
        ..s
    }
}

/// Whole 20 s episodes (1000 control steps) of the LQR on the bootstrap
/// filter, K = 1000, and the LQR on the true state beside them.
fn episodes(c: &mut Criterion) {
    let mut group = c.benchmark_group("estimator_episode");
    group.sample_size(10);
    group.throughput(Throughput::Elements(1000));
    let lqr = |plant: PlantKind, estimator: EstimatorKind| Scenario {
        plant,
        controller: pfpendulum::episode::ControllerKind::Lqr,
        estimator,
        estimator_process_std: (Q[0], Q[1], Q[2], Q[3]),
        sensor_noise: 0.005,
        position_noise: 0.001,
        debris_layout: pfpendulum::plant::DebrisLayout::Endless,
        ..Scenario::default()
    };
    for (name, s) in [
        (
            "analytic_lqr_true_state",
            lqr(PlantKind::Analytic, EstimatorKind::None),
        ),
        (
            "analytic_lqr_bootstrap_1000",
            lqr(PlantKind::Analytic, EstimatorKind::Bootstrap),
        ),
        (
            "analytic_lqg",
            lqr(PlantKind::Analytic, EstimatorKind::Kalman),
        ),
        (
            "world_endless_lqr_true_state",
            lqr(PlantKind::World, EstimatorKind::None),
        ),
        (
            "world_endless_lqr_bootstrap_1000",
            lqr(PlantKind::World, EstimatorKind::Bootstrap),
        ),
        // An episode that runs its 20 s over the field, so that the
        // real-time factor of the world with the filter is measured, not
        // added up: 2.5 mm pieces on the report's LQR plant (hinge damping
        // 0.2, an unbounded track), where seed 0 holds the pole.
        (
            "world_endless_2_5mm_lqr_true_state",
            surviving(lqr(PlantKind::World, EstimatorKind::None)),
        ),
        (
            "world_endless_2_5mm_lqr_bootstrap_1000",
            surviving(lqr(PlantKind::World, EstimatorKind::Bootstrap)),
        ),
    ] {
        // Steps per episode differ when it falls: report the rows run.
        let rows = run_episode(&s).unwrap().len();
        eprintln!("{name}: {rows} rows a run");
        group.bench_function(name, |b| {
            b.iter(|| black_box(run_episode(&s).unwrap().len()))
        });
    }
    group.finish();
}

criterion_group!(benches, updates, episodes);
criterion_main!(benches);
