//! Closed-loop episodes: LQR holds the pole, runs are deterministic, bad
//! configurations are refused by name and blow-ups end the episode.

use pfpendulum::control::{ForceSign, PositionSignal};
use pfpendulum::episode::*;

fn lqr(plant: PlantKind, debris: usize) -> Scenario {
    Scenario {
        plant,
        controller: ControllerKind::Lqr,
        debris_count: debris,
        ..Scenario::default()
    }
}

/// The LQR holds the pole for the full 20 s on the analytic plant and on the
/// world, also with experiment 1's 22 pieces of debris under the cart.
#[test]
fn lqr_holds_the_pole_on_both_plants() {
    for (plant, debris) in [
        (PlantKind::Analytic, 0),
        (PlantKind::World, 0),
        (PlantKind::World, 22),
    ] {
        let e = run_episode(&lqr(plant, debris)).unwrap();
        let max_phi = e.angle.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let late = e.angle[e.len() - 100..]
            .iter()
            .fold(0.0f64, |a, v| a.max(v.abs()));
        let contacts: u32 = e.debris_contacts.iter().sum();
        println!("{plant} with {debris} debris: {:?}, max|φ| {max_phi:.3}, last 2 s max|φ| {late:.4}, contacts {contacts}", e.end_reason);
        assert_eq!(e.end_reason, Some(EndReason::Duration));
        assert_eq!(e.len(), 1001);
        if debris == 0 {
            assert!(max_phi <= 0.1 + 1e-9, "{max_phi}");
            // From 0.1 rad the closed loop's slowest mode (|λ| ≈ 0.98 a step)
            // has decayed by far more than a factor 100 after 18 s.
            assert!(late < 1e-3, "{late}");
        } else {
            // Debris shoved into a pile can hold the cart against a steady
            // push, and an LQR without integral action then holds the pole at
            // a steady lean (0.13 rad measured with seed 0); it must stay up.
            assert!(contacts > 0);
            assert!(max_phi < 0.5, "{max_phi}");
        }
    }
}

#[test]
fn uncontrolled_pole_falls_at_the_predicted_time() {
    // Linearised, φ(t) = 0.1 cosh(λ t) with λ = sqrt(g / (l (4/3 − m/M))) = 3.97/s
    // reaches π/2 at t ≈ 0.86 s; the nonlinear fall is a little slower.
    let s = Scenario {
        plant: PlantKind::Analytic,
        controller: ControllerKind::None,
        ..Scenario::default()
    };
    let e = run_episode(&s).unwrap();
    assert!(e.fallen());
    let t = e.fall_time().unwrap();
    assert!((0.86..1.0).contains(&t), "{t}");
    assert!(e.force.last().unwrap().is_nan());
    assert!(e.force[0] == 0.0);
}

fn bits(e: &Episode) -> Vec<Vec<u64>> {
    [
        &e.time,
        &e.cart_position,
        &e.cart_velocity,
        &e.angle,
        &e.angular_velocity,
        &e.observed_angle,
        &e.force,
        &e.angle_estimate,
        &e.force_estimate,
    ]
    .iter()
    .map(|v| v.iter().map(|x| x.to_bits()).collect())
    .collect()
}

/// Same scenario and seed, bit-identical episode; another seed, another
/// episode. Also through the parallel batch entry point.
#[test]
fn episodes_are_deterministic() {
    let s = Scenario {
        duration: 3.0,
        sensor_noise: 0.01,
        seed: 5,
        force_sign: ForceSign::Flipped,
        ..Scenario::default()
    };
    let a = run_episode(&s).unwrap();
    let b = run_episode(&s).unwrap();
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(a.debris_contacts, b.debris_contacts);
    assert_eq!(a.end_reason, b.end_reason);
    let other = run_episode(&Scenario {
        seed: 6,
        ..s.clone()
    })
    .unwrap();
    assert_ne!(bits(&a), bits(&other));
    let batch = run_episodes(&[s.clone(), lqr(PlantKind::World, 22), s.clone()], Some(2)).unwrap();
    assert_eq!(bits(batch[0].as_ref().unwrap()), bits(&a));
    assert_eq!(bits(batch[2].as_ref().unwrap()), bits(&a));
    assert_eq!(
        bits(batch[1].as_ref().unwrap()),
        bits(&run_episode(&lqr(PlantKind::World, 22)).unwrap())
    );
}

/// Regression: this test said the literal laws fall but asserted only that
/// an episode recorded two rows. Read literally (p the cart's position, the
/// paper's f as our force), neither law holds the pole on either plant:
/// docs/interpretation.md measures why. Each falls well before the 20 s.
#[test]
fn literal_laws_fall_on_both_plants() {
    for plant in [PlantKind::Analytic, PlantKind::World] {
        for controller in [ControllerKind::Eom, ControllerKind::Pf] {
            let s = Scenario {
                plant,
                controller,
                position_signal: PositionSignal::Cart,
                ..Scenario::default()
            };
            let e = run_episode(&s).unwrap();
            println!(
                "{plant} {controller}: {:?} at {:?}",
                e.end_reason,
                e.fall_time()
            );
            assert_eq!(
                e.end_reason,
                Some(EndReason::Fallen),
                "{plant} {controller}"
            );
            assert!(e.fall_time().unwrap() < 10.0);
            let has_filter = controller == ControllerKind::Pf;
            assert_eq!(e.angle_estimate[0].is_finite(), has_filter);
            assert_eq!(e.force_estimate[0].is_finite(), has_filter);
        }
    }
}

#[test]
fn bad_scenarios_are_refused_by_name() {
    let base = Scenario::default;
    let mut cases: Vec<(Scenario, &str)> = vec![
        (Scenario { dt: 0.0, ..base() }, "dt"),
        (
            Scenario {
                dt: f64::NAN,
                ..base()
            },
            "dt",
        ),
        (
            Scenario {
                duration: -1.0,
                ..base()
            },
            "duration",
        ),
        (
            Scenario {
                duration: 1e9,
                ..base()
            },
            "duration",
        ),
        (
            Scenario {
                initial_angle: 2.0,
                ..base()
            },
            "initial_angle",
        ),
        (
            Scenario {
                initial_angle: f64::NAN,
                ..base()
            },
            "initial_angle",
        ),
        (
            Scenario {
                sensor_noise: -0.1,
                ..base()
            },
            "sensor_noise",
        ),
        (
            Scenario {
                track_half_length: 0.0,
                ..base()
            },
            "track_half_length",
        ),
        (
            Scenario {
                substeps: Some(0),
                ..base()
            },
            "substeps",
        ),
    ];
    cases.extend([
        (
            Scenario {
                cart_mass: 0.0,
                ..base()
            },
            "cart_mass",
        ),
        (
            Scenario {
                pole_half_length: f64::NAN,
                ..base()
            },
            "pole_half_length",
        ),
        (
            Scenario {
                debris_size: 0.0,
                ..base()
            },
            "debris_size",
        ),
        (
            Scenario {
                debris_count: 5000,
                ..base()
            },
            "debris_count",
        ),
        (
            Scenario {
                n_particles: 0,
                ..base()
            },
            "n_particles",
        ),
        (
            Scenario {
                pf_observation_std: -1.0,
                ..base()
            },
            "pf_observation_std",
        ),
        (
            Scenario {
                force_limit: Some(0.0),
                ..base()
            },
            "force_limit",
        ),
        (
            Scenario {
                lqr_r: 0.0,
                ..base()
            },
            "lqr_r",
        ),
    ]);
    for (s, name) in cases {
        let e = run_episode(&s).unwrap_err().to_string();
        assert!(e.starts_with(name), "{name}: {e}");
    }
}

/// A force of 1e300 N breaks any integrator. The episode ends with a reason
/// (the state goes non-finite, or the pole is flung past π/2), never an error
/// or a panic; an infinite force ends it as non-finite at once.
#[test]
fn blow_ups_end_the_episode_with_a_reason() {
    for plant in [PlantKind::Analytic, PlantKind::World] {
        let mut s = Scenario {
            plant,
            controller: ControllerKind::Eom,
            force_scale: 1e300,
            ..Scenario::default()
        };
        let e = run_episode(&s).unwrap();
        println!("{plant}: {:?} after {} rows", e.end_reason, e.len());
        assert_ne!(e.end_reason, Some(EndReason::Duration));
        s.force_scale = 1e308;
        s.initial_angle = 0.5;
        let e = run_episode(&s).unwrap();
        // Eq (6) gives 0 N at rest (φ̇ = 0), then an infinite force.
        assert_eq!(e.end_reason, Some(EndReason::NonFinite));
        assert_eq!(e.len(), 2);
        assert!(e.force[1].is_infinite());
    }
}

/// Frames every 10 steps (and at the last row): every body, consistent with the
/// recorded state, on either plant.
#[test]
fn poses_are_recorded_every_n_steps() {
    use pfpendulum::plant::BodyKind;
    for plant in [PlantKind::Analytic, PlantKind::World] {
        let s = Scenario {
            plant,
            controller: ControllerKind::Lqr,
            duration: 1.0,
            pose_every: 10,
            ..Scenario::default()
        };
        let e = run_episode(&s).unwrap();
        assert_eq!(e.pose_time.len(), 6);
        let n = e.bodies_per_frame();
        assert_eq!(n, if plant == PlantKind::World { 24 } else { 2 });
        for (f, &t) in e.pose_time.iter().enumerate() {
            let k = (t / 0.02).round() as usize;
            let frame = &e.poses[f * n..(f + 1) * n];
            assert_eq!(frame[0].kind, BodyKind::Cart);
            assert_eq!(frame[1].kind, BodyKind::Pole);
            assert!((frame[0].x - e.cart_position[k]).abs() < 1e-9);
            // The pole's centre is l from the pivot, along the rod: φ = −angle.
            assert!((frame[1].angle + e.angle[k]).abs() < 1e-9);
            if plant == PlantKind::World {
                assert_eq!(frame[2].kind, BodyKind::Debris);
            }
        }
    }
}

/// Regression (fuzzing): an episode ending non_finite between two frames of
/// `pose_every` recorded no frame at its last row.
#[test]
fn the_last_row_has_a_frame_however_the_episode_ends() {
    for plant in [PlantKind::Analytic, PlantKind::World] {
        let s = Scenario {
            plant,
            controller: ControllerKind::Eom,
            duration: 0.1,
            debris_count: 5,
            pose_every: 3,
            force_scale: 1e308,
            ..Scenario::default()
        };
        let e = run_episode(&s).unwrap();
        assert_eq!(e.pose_time.last(), e.time.last(), "{plant:?}");
        assert_eq!(e.poses.len(), e.pose_time.len() * e.bodies_per_frame());
        assert!(e.poses.iter().all(|b| b.x.is_finite() && b.y.is_finite()));
        e.validate().unwrap();
    }
}

/// The core's equality is bit for bit: an episode equals itself (its last
/// row's force is NaN) and a rerun, and differs from a copy with one bit flipped.
#[test]
fn episodes_compare_bit_for_bit() {
    let s = Scenario {
        plant: PlantKind::Analytic,
        duration: 0.2,
        pose_every: 2,
        ..Scenario::default()
    };
    let e = run_episode(&s).unwrap();
    assert!(e.force.last().unwrap().is_nan());
    assert_eq!(e, e.clone());
    assert_eq!(e, run_episode(&s).unwrap());
    let mut flipped = e.clone();
    flipped.angle[0] = -flipped.angle[0];
    assert_ne!(e, flipped);
    let mut moved = e.clone();
    moved.poses[1].angle = f64::from_bits(moved.poses[1].angle.to_bits() ^ 1);
    assert_ne!(e, moved);
    let mut short = e.clone();
    short.force.pop();
    assert!(short.validate().is_err());
}

/// A law that panics at its third step: the episode ends engine_panic, and
/// the row it was recorded for still gets its frame.
struct PanicsAtStep3(usize);

impl pfpendulum::control::Controller for PanicsAtStep3 {
    fn force(&mut self, _: &pfpendulum::control::Observation) -> f64 {
        self.0 += 1;
        assert!(self.0 < 3, "a law's bug");
        0.0
    }
}

#[test]
fn a_panicking_law_ends_the_episode_with_a_frame_at_its_last_row() {
    for plant in [PlantKind::Analytic, PlantKind::World] {
        let s = Scenario {
            plant,
            duration: 1.0,
            pose_every: 5,
            ..Scenario::default()
        };
        let cancel = std::sync::atomic::AtomicBool::new(false);
        let e = run_episode_with(&s, &mut PanicsAtStep3(0), &cancel).unwrap();
        assert_eq!(e.end_reason, Some(EndReason::EnginePanic), "{plant:?}");
        assert_eq!(e.len(), 3);
        assert_eq!(e.pose_time, [0.0, e.time[2]]);
        e.validate().unwrap();
    }
}
