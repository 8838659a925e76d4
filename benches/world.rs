//! Benches of the cart-pole: the rapier world's control step with 0, 22 and
//! 200 debris pieces, and whole 20 s episodes.
//!
//! Throughput is in control steps (dt = 20 ms, 4 rapier substeps each): the
//! real-time factor, simulated seconds per wall second, is `elem/s × 0.02`.
//! The peer in the same run is the analytic plant under the same controller,
//! and the bar is the 20× real time for the world episode with the pf
//! law at K = 500 (the paper ran PhysX at 1×).
//!
//! `CARGO_BUILD_JOBS=1 cargo bench --bench world`

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use pfpendulum::control::lqr::LqrConfig;
use pfpendulum::control::{Controller, ForceSign, LqrController, Observation};
use pfpendulum::episode::{run_episode, ControllerKind, PlantKind, Scenario};
use pfpendulum::plant::{CartPoleParams, DebrisConfig, Plant, WorldBuilder};

const DT: f64 = 0.02;
const STEPS: u64 = 100;

/// 100 control steps (2 s) of the world under the LQR, starting at 1 m/s so
/// the cart runs over the debris field: the stepping cost with contacts active.
fn world_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("world_step");
    group.throughput(Throughput::Elements(STEPS));
    for count in [0usize, 22, 200] {
        group.bench_function(format!("{count}_debris"), |b| {
            b.iter_batched(
                || {
                    let world = WorldBuilder::new()
                        .initial_state([0.0, 1.0, 0.05, 0.0])
                        .debris_config(DebrisConfig {
                            count,
                            spread: (-3.0, 3.0),
                            ..DebrisConfig::default()
                        })
                        .seed(1)
                        .build()
                        .unwrap();
                    let lqr = LqrController::new(
                        &CartPoleParams::default(),
                        DT,
                        &LqrConfig::default(),
                        f64::INFINITY,
                    )
                    .unwrap();
                    (world, lqr)
                },
                |(mut world, mut lqr)| {
                    for _ in 0..STEPS {
                        let state = world.state();
                        let f = lqr.force(&Observation {
                            angle: state[2],
                            state,
                        });
                        world.step(f, DT);
                    }
                    black_box(world.state())
                },
                BatchSize::LargeInput,
            );
        });
    }
    group.finish();
}

/// Whole 20 s episodes. The pf law reads eqs (7)-(9) with the flipped sign
/// and 0.2 N·m·s/rad of hinge damping, the variant that keeps the pole up for
/// the 20 s (docs/interpretation.md), so each iteration really runs 1000 steps;
/// the track is unbounded so the cart never ends it early.
fn episodes(c: &mut Criterion) {
    let mut group = c.benchmark_group("episode_20s");
    group.sample_size(10);
    group.throughput(Throughput::Elements(1000));
    let pf = Scenario {
        controller: ControllerKind::Pf,
        track_half_length: 1e6,
        force_sign: ForceSign::Flipped,
        hinge_damping: 0.2,
        ..Scenario::default()
    };
    let cases = [
        ("world_pf_k500_22_debris", pf.clone()),
        (
            "analytic_pf_k500",
            Scenario {
                plant: PlantKind::Analytic,
                ..pf.clone()
            },
        ),
        (
            "world_lqr_22_debris",
            Scenario {
                controller: ControllerKind::Lqr,
                ..pf.clone()
            },
        ),
    ];
    for (name, scenario) in cases {
        let steps = run_episode(&scenario).unwrap().len();
        assert_eq!(steps, 1001, "{name} ended early");
        group.bench_function(name, |b| {
            b.iter(|| run_episode(black_box(&scenario)).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, world_step, episodes);
criterion_main!(benches);
