//! Benches of the cart-pole: the rapier world's control step with 0, 22 and
//! 200 debris pieces, the endless field's step standing and at 30 m/s, and
//! whole 20 s episodes (over the patch and over the endless field).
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
use pfpendulum::plant::{CartPoleParams, DebrisConfig, DebrisLayout, Plant, World, WorldBuilder};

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
                            position: state[0],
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

/// An endless field of 11 pieces of 5 mm a metre, under a weak gravity (so
/// that the pole, which nothing balances here, stays up and out of the debris).
fn endless_world(v0: f64) -> World {
    WorldBuilder::new()
        .gravity(1e-3)
        .initial_state([0.0, v0, 0.0, 0.0])
        .debris_config(DebrisConfig {
            layout: DebrisLayout::Endless,
            per_metre: 11.0,
            ..DebrisConfig::default()
        })
        .seed(1)
        .build()
        .unwrap()
}

/// A control step holding the cart at `speed` m/s with a velocity loop.
fn hold_speed(world: &mut World, speed: f64) {
    let v = world.state()[1];
    world.step(40.0 * (speed - v), DT);
}

/// The endless field's cost per control step does not grow with the distance
/// travelled: 100 steps of a cart standing over the field, against 100 steps
/// at 30 m/s after 30 m and after 300 m (about 3 300 pieces passed and
/// stored). The window is stretched ahead by 2 |v| h, 0.3 m at 30 m/s, so the
/// moving cart has a few more pieces live, and it hits about five a control
/// step, which the standing cart does not; the bar is 1.2× the standing cart's
/// cost, and the two moving cases show what the distance itself costs.
fn endless_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("endless_step");
    group.throughput(Throughput::Elements(STEPS));
    group.sample_size(30);
    for (name, speed, warm_up) in [
        ("standing", 0.0, 50),
        ("30_m_per_s_after_30_m", 30.0, 50),
        ("30_m_per_s_after_300_m", 30.0, 500),
    ] {
        group.bench_function(name, |b| {
            b.iter_batched(
                || {
                    let mut world = endless_world(speed);
                    for _ in 0..warm_up {
                        hold_speed(&mut world, speed);
                    }
                    world
                },
                |mut world| {
                    for _ in 0..STEPS {
                        hold_speed(&mut world, speed);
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

    // The same pf variant over the endless field of 11 pieces a metre: it
    // cannot outrun the debris, and it falls (seed 0 at 6.7 s, as most seeds
    // do; docs/reproduction.md), so the throughput counts the steps it runs:
    // the real-time factor is elem/s x dt either way.
    let endless = Scenario {
        debris_layout: DebrisLayout::Endless,
        debris_per_metre: 11.0,
        ..pf
    };
    let steps = run_episode(&endless).unwrap().len() as u64 - 1;
    let mut group = c.benchmark_group("episode_endless");
    group.sample_size(10);
    group.throughput(Throughput::Elements(steps));
    group.bench_function(format!("world_pf_k500_11_per_metre_{steps}_steps"), |b| {
        b.iter(|| run_episode(black_box(&endless)).unwrap())
    });
    group.finish();
}

criterion_group!(benches, world_step, endless_step, episodes);
criterion_main!(benches);
