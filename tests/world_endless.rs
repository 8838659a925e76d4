//! The endless debris field: a pure function of (seed, x), laid out without
//! overlaps at its density, and simulated through a window whose bookkeeping
//! keeps every piece's state.

use pfpendulum::plant::debris::DebrisLayout;
use pfpendulum::plant::{skid_keep_out, DebrisConfig, Plant, World, WorldBuilder, WorldPreset};

fn endless(per_metre: f64, side: f64) -> DebrisConfig {
    DebrisConfig {
        layout: DebrisLayout::Endless,
        per_metre,
        side,
        ..DebrisConfig::default()
    }
}

#[test]
fn split_intervals_give_the_same_pieces_in_any_order() {
    let cfg = endless(11.0, 0.005);
    let keep = skid_keep_out(0.005, 0.0);
    let whole = cfg.endless_layout(7, &keep, -30.0, 40.0).unwrap();
    // Asked for in pieces, right to left, with cuts that fall inside chunks.
    let mut parts = Vec::new();
    for (a, b) in [(17.3, 40.0), (0.01, 17.3), (-12.77, 0.01), (-30.0, -12.77)] {
        let mut p = cfg.endless_layout(7, &keep, a, b).unwrap();
        p.reverse();
        parts.extend(p);
    }
    parts.reverse();
    assert_eq!(whole, parts);
    assert!(whole.windows(2).all(|w| w[0] < w[1]));
    // Another seed is another field.
    assert_ne!(whole, cfg.endless_layout(8, &keep, -30.0, 40.0).unwrap());
}

#[test]
fn the_density_over_a_kilometre_is_within_its_poisson_error() {
    for (per_metre, side) in [(11.0, 0.005), (44.0, 0.005), (5.0, 0.02), (16.0, 0.02)] {
        let cfg = endless(per_metre, side);
        for seed in 0..3 {
            let n = cfg.endless_layout(seed, &[], 0.0, 1000.0).unwrap().len() as f64;
            let mean = per_metre * 1000.0;
            // Chunk counts are Poisson, so the total over 1 km is Poisson(mean)
            // up to the chunks cut by the ends: 4.5 standard deviations.
            let z = (n - mean) / mean.sqrt();
            assert!(
                z.abs() < 4.5,
                "{per_metre}/m, {side} m, seed {seed}: {n} pieces, z = {z}"
            );
        }
    }
}

#[test]
fn pieces_never_overlap_even_across_chunk_boundaries_nor_start_under_a_skid() {
    for side in [0.001, 0.005, 0.01, 0.02, 0.15] {
        let cfg = endless(cfg_max(side), side);
        let keep = skid_keep_out(side, 0.0);
        let xs = cfg.endless_layout(3, &keep, -50.0, 50.0).unwrap();
        assert!(xs.len() > 100, "{side}: {}", xs.len());
        let gap = xs
            .windows(2)
            .map(|w| w[1] - w[0])
            .fold(f64::INFINITY, f64::min);
        assert!(gap >= 1.5 * side * (1.0 - 1e-12), "{side}: closest {gap}");
        for &x in &xs {
            for (a, b) in keep {
                assert!(
                    x + 0.5 * side <= a || x - 0.5 * side >= b,
                    "{x} under a skid"
                );
            }
        }
    }
}

/// The densest field the configuration accepts.
fn cfg_max(side: f64) -> f64 {
    endless(1.0, side).max_per_metre()
}

#[test]
fn bad_densities_and_intervals_are_refused_by_name() {
    let keep = skid_keep_out(0.005, 0.0);
    for (cfg, name) in [
        (endless(-1.0, 0.005), "debris_per_metre"),
        (endless(f64::NAN, 0.005), "debris_per_metre"),
        (endless(f64::INFINITY, 0.005), "debris_per_metre"),
        (endless(70.0, 0.005), "debris_per_metre"),
        (endless(20.0, 0.02), "debris_per_metre"),
    ] {
        let e = cfg
            .endless_layout(0, &keep, 0.0, 1.0)
            .unwrap_err()
            .to_string();
        assert!(e.starts_with(&format!("{name}:")), "{e}");
    }
    let cfg = endless(11.0, 0.005);
    for (a, b, name) in [
        (1.0, 0.0, "x_min"),
        (f64::NAN, 0.0, "x_min"),
        (0.0, f64::NAN, "x_max"),
        (0.0, f64::INFINITY, "x_max"),
        (-2e9, 0.0, "x_min"),
        (0.0, 1e7, "x_max"),
    ] {
        let e = cfg.endless_layout(0, &keep, a, b).unwrap_err().to_string();
        assert!(e.starts_with(&format!("{name}:")), "[{a}, {b}): {e}");
    }
    // An empty interval is empty, not an error.
    assert!(cfg.endless_layout(0, &keep, 2.0, 2.0).unwrap().is_empty());
}

fn world(preset: WorldPreset, per_metre: f64, v0: f64) -> World {
    WorldBuilder::new()
        // A weak gravity keeps the unheld pole up while the cart drives.
        .gravity(1e-3)
        .initial_state([0.0, v0, 0.0, 0.0])
        .debris_config(endless(per_metre, 0.005))
        .preset(preset)
        .seed(11)
        .build()
        .unwrap()
}

/// Drives the cart toward `target` (m) at `speed` (m/s) with a velocity
/// loop, then stops it there.
fn drive_to(w: &mut World, target: f64, speed: f64) {
    for _ in 0..20_000 {
        let s = w.state();
        let remaining = target - s[0];
        if remaining.abs() < 0.05 && s[1].abs() < 0.05 {
            return;
        }
        let v_target = (2.0 * remaining).clamp(-speed, speed);
        w.step(40.0 * (v_target - s[1]), 0.02);
    }
    panic!("did not reach {target}: at {:?}", w.state());
}

/// The pieces within 2 mm of x in the world's frames (live or stored).
fn pieces_near(w: &World, x: f64) -> Vec<[f64; 3]> {
    w.poses()
        .iter()
        .skip(2)
        .filter(|p| (p.x - x).abs() < 0.002)
        .map(|p| [p.x, p.y, p.angle])
        .collect()
}

#[test]
fn a_piece_shoved_left_and_revisited_is_where_it_was_left() {
    let mut w = world(WorldPreset::Rapier, 11.0, 0.0);
    // The live piece nearest 0.25 m, sent sliding away from the cart.
    let live = w.live_debris();
    let start = live
        .iter()
        .map(|p| p[0])
        .min_by(|a, b| (a - 0.25).abs().total_cmp(&(b - 0.25).abs()))
        .unwrap();
    assert!(w.shove_debris_near(start, 1.5));
    for _ in 0..100 {
        w.step(0.0, 0.02);
    }
    let moved: Vec<_> = w
        .live_debris()
        .into_iter()
        .chain(w.poses().iter().skip(2).map(|p| [p.x, p.y, 0.0, 0.0]))
        .map(|p| p[0])
        .filter(|&x| x > start + 0.05 && x < start + 0.5)
        .collect();
    assert!(!moved.is_empty(), "the piece did not slide");
    let left_at = moved[0];
    let before = pieces_near(&w, left_at);
    assert_eq!(before.len(), 1, "{before:?}");
    // Away (it leaves the simulation), and back (it comes in again).
    drive_to(&mut w, -15.0, 3.0);
    let field = w.debris_field().unwrap();
    assert!(field.stored() > 100, "stored {}", field.stored());
    assert!(w.live_debris().iter().all(|p| (p[0] - left_at).abs() > 1.0));
    drive_to(&mut w, left_at - 1.0, 3.0);
    let after = pieces_near(&w, left_at);
    println!("shoved from {start} to {left_at}: {before:?} then {after:?}");
    assert_eq!(after.len(), 1, "{after:?}");
    for (a, b) in before[0].iter().zip(after[0]) {
        assert!((a - b).abs() < 1e-6, "{before:?} then {after:?}");
    }
    // And no piece is where the shoved one started.
    assert!(pieces_near(&w, start).is_empty());
}

#[test]
fn live_bodies_stay_bounded_however_far_the_cart_drives() {
    // 30 m/s for 20 s: 600 m, about 6 600 pieces passed.
    let mut w = world(WorldPreset::Rapier, 11.0, 30.0);
    let mut most = 0;
    for _ in 0..1000 {
        // Hold 30 m/s against the debris' drag.
        let v = w.state()[1];
        w.step(40.0 * (30.0 - v), 0.02);
        most = most.max(w.debris_count());
    }
    let x = w.state()[0];
    assert!(x > 550.0, "at {x}");
    let field = w.debris_field().unwrap();
    // The window is 2 (0.2 + 0.05 + 0.0075 + 0.02) + 2·30·0.005 = 0.855 m wide,
    // about 9.4 pieces at 11 a metre, plus 2 x 0.1 m of hysteresis.
    println!("{most} live at most, {} stored, at {x} m", field.stored());
    assert!(most <= 30, "{most} pieces live at once");
    assert_eq!(field.most_live(), most.max(field.most_live()));
    assert!(field.stored() > 5000, "stored {}", field.stored());
}

#[test]
fn each_preset_sets_what_it_documents() {
    for preset in [
        WorldPreset::Rapier,
        WorldPreset::Physx2,
        WorldPreset::Physx3,
    ] {
        let s = preset.settings();
        let w = world(preset, 11.0, 0.0);
        let physics = w.physics();
        let ip = &physics.integration_parameters;
        assert_eq!(ip.num_solver_iterations, s.solver_iterations);
        assert_eq!(
            ip.num_internal_stabilization_iterations,
            s.stabilization_iterations
        );
        assert_eq!(ip.normalized_allowed_linear_error, s.allowed_penetration);
        assert_eq!(ip.normalized_prediction_distance, s.prediction_distance);
        for h in [w.cart_handle(), w.pole_handle()] {
            assert_eq!(physics.bodies[h].angular_damping(), s.angular_damping);
            assert_eq!(physics.bodies[h].linear_damping(), s.linear_damping);
        }
        let mut debris = 0;
        for (_, c) in physics.colliders.iter() {
            if c.user_data == 3 {
                debris += 1;
                assert_eq!(c.friction(), s.debris_friction);
                let b = &physics.bodies[c.parent().unwrap()];
                assert_eq!(b.angular_damping(), s.angular_damping);
            } else if c.parent().is_some_and(|p| physics.bodies[p].is_fixed()) {
                assert_eq!(c.friction(), s.ground_friction);
            }
        }
        assert!(debris > 0);
    }
    assert_eq!(WorldPreset::Physx2.settings().allowed_penetration, 0.025);
    assert_eq!(WorldPreset::Physx3.settings().solver_iterations, 4);
    assert_eq!(WorldPreset::Rapier.settings().max_angular_velocity, None);
}

#[test]
fn the_physx_presets_hold_angular_velocity_to_seven_radians_a_second() {
    for (preset, limited) in [
        (WorldPreset::Rapier, false),
        (WorldPreset::Physx2, true),
        (WorldPreset::Physx3, true),
    ] {
        let mut w = WorldBuilder::new()
            .initial_state([0.0, 0.0, 0.2, 20.0])
            .preset(preset)
            .build()
            .unwrap();
        w.step(0.0, 0.02);
        let spin = w.state()[3].abs();
        assert_eq!(spin <= 7.0, limited, "{preset}: {spin} rad/s");
    }
}

#[test]
fn an_endless_world_is_deterministic() {
    let run = || {
        let mut w = world(WorldPreset::Physx2, 22.0, 2.0);
        let mut out = Vec::new();
        for k in 0..300 {
            w.step(if k < 150 { 5.0 } else { -8.0 }, 0.02);
            out.push(w.state());
        }
        (out, w.poses())
    };
    assert_eq!(run(), run());
}
