//! Debris in the rapier world: it is not tunnelled through, and it disturbs.

use pfpendulum::plant::world::{CART_HALF_HEIGHT, SKID_OFFSET, SKID_RADIUS};
use pfpendulum::plant::{BodyKind, DebrisConfig, DebrisTouch, Plant, World, WorldBuilder};

/// `builder`'s world with one piece of side `side` at x = 0.5 m.
fn one_piece(builder: WorldBuilder, side: f64) -> World {
    builder
        .debris_config(DebrisConfig {
            count: 1,
            side,
            spread: (0.5, 0.5 + side),
            ..DebrisConfig::default()
        })
        .build()
        .unwrap()
}

/// Tunnelling check. One piece lies at x = 0.5 m; the cart coasts into it at
/// 0.5, 1.5 or 3 m/s with no force. A skid that meets a piece either climbs it
/// (the skid rises by about the side) or shoves it ahead (the piece moves by
/// more than its side). A tunnelled piece does neither: the skid passes through
/// and the piece stays put (or is kicked backward). This test caught two
/// versions of the world that tunnelled: one with 4 cm skids, debris friction
/// 0.5 and one substep (a 3 m/s skid passed a 5 mm piece), and one that started
/// the pieces asleep (rapier woke them a step late; they tunnelled at 1.5 and
/// 3 m/s). The present world does not tunnel even at 8 m/s with one substep.
#[test]
fn small_debris_is_climbed_or_shoved_never_tunnelled() {
    for side in [0.005, 0.01] {
        for speed in [0.5, 1.5, 3.0] {
            let mut world = one_piece(
                WorldBuilder::new().initial_state([0.0, speed, 0.0, 0.0]),
                side,
            );
            let x0 = world.poses()[2].x;
            let mut lift: f64 = 0.0;
            let mut touched = false;
            for _ in 0..50 {
                world.step(0.0, 0.02);
                let cart = world.poses()[0];
                let (s, c) = cart.angle.sin_cos();
                let skid_bottom = cart.y + s * SKID_OFFSET - c * CART_HALF_HEIGHT - SKID_RADIUS;
                lift = lift.max(skid_bottom);
                touched |= world.debris_contacts() > 0;
            }
            let piece = world.poses()[2];
            assert_eq!(piece.kind, BodyKind::Debris);
            let shoved = piece.x - x0;
            println!(
                "side {side} m at {speed} m/s: skid lift {lift:.4} m, piece moved {shoved:.4} m"
            );
            assert!(touched, "no contact at all");
            assert!(
                lift > 0.5 * side || shoved > side,
                "tunnelled: lift {lift}, shove {shoved}"
            );
        }
    }
}

/// The crossing counter of [`Plant::debris_touch`] tells a tunnel from a hit.
/// The cart coasts over one 5 mm piece. At 16 substeps and 1.5 m/s the skids
/// climb or shove it: no crossing tunnels. At 1 substep and 20 m/s the cart
/// moves 0.4 m a rapier step against a 2 cm contact prediction: a skid passes
/// through the piece without touching it, and the counter says so, while the
/// piece stays where it lay (the test above's own sign of a tunnel).
#[test]
fn the_crossing_counter_tells_a_tunnel_from_a_hit() {
    let coast = |substeps: usize, speed: f64| {
        let mut world = one_piece(
            WorldBuilder::new()
                .substeps(substeps)
                .initial_state([0.0, speed, 0.0, 0.0]),
            0.005,
        );
        let x0 = world.poses()[2].x;
        let mut total = DebrisTouch::default();
        for _ in 0..25 {
            world.step(0.0, 0.02);
            let t = world.debris_touch();
            total.crossings += t.crossings;
            total.tunnelled += t.tunnelled;
            total.contacts += t.contacts;
            total.penetration = total.penetration.max(t.penetration);
            assert!(t.penetration.is_finite() && t.penetration >= 0.0);
            assert!(t.tunnelled <= t.crossings);
        }
        (total, world.poses()[2].x - x0)
    };
    let (hit, _) = coast(16, 1.5);
    println!("16 substeps, 1.5 m/s: {hit:?}");
    assert!(hit.contacts > 0 && hit.tunnelled == 0, "{hit:?}");
    let (tunnel, moved) = coast(1, 20.0);
    println!("1 substep, 20 m/s: {tunnel:?}, piece moved {moved} m");
    assert!(tunnel.tunnelled >= 1, "{tunnel:?}");
    assert!(
        moved.abs() < 0.005,
        "a tunnelled piece stays put: moved {moved} m"
    );
}

/// Rapier puts a resting body to sleep after 2 s. Pieces started asleep were
/// tunnelled through (see above); this checks that pieces which fell asleep
/// during an episode are still hit: the cart waits 3 s at rest, is kicked to
/// 1.5 or 3 m/s in one step, and must climb or shove the 5 mm piece ahead.
#[test]
fn debris_that_fell_asleep_is_not_tunnelled() {
    for speed in [1.5, 3.0] {
        let mut world = one_piece(WorldBuilder::new(), 0.005);
        for _ in 0..150 {
            world.step(0.0, 0.02);
        }
        let x0 = world.poses()[2].x;
        // One step of M v / dt gives the cart-pole about `speed`.
        world.step(speed * 3.3 / 0.02, 0.02);
        let mut lift: f64 = 0.0;
        for _ in 0..25 {
            world.step(0.0, 0.02);
            let cart = world.poses()[0];
            let (s, c) = cart.angle.sin_cos();
            lift = lift.max(cart.y + s * SKID_OFFSET - c * CART_HALF_HEIGHT - SKID_RADIUS);
        }
        let shoved = world.poses()[2].x - x0;
        println!("after 3 s asleep, at {speed} m/s: lift {lift:.4} m, shove {shoved:.4} m");
        assert!(
            lift > 0.0025 || shoved > 0.005,
            "tunnelled: {lift}, {shoved}"
        );
    }
}

/// 22 pieces of 5 mm (experiment 1) in the cart's path: the cart coasts over
/// them at 1 m/s with the pole balanced exactly upright. Without debris nothing
/// disturbs that balance (φ stays below 1e-4 rad: 3e-5 measured, from the skid contacts
/// settling); with them the cart touches
/// debris and the pole is knocked off balance by more than 0.01 rad within 1 s.
#[test]
fn debris_disturbs_the_cart_pole() {
    let run = |count: usize| {
        let mut world = WorldBuilder::new()
            .initial_state([0.0, 1.0, 0.0, 0.0])
            .debris(count, 0.005)
            .seed(7)
            .build()
            .unwrap();
        let mut contacts = 0;
        let mut trajectory = Vec::new();
        for _ in 0..50 {
            world.step(0.0, 0.02);
            contacts += world.debris_contacts();
            trajectory.push(world.state());
        }
        (contacts, trajectory)
    };
    let (clean_contacts, clean) = run(0);
    let (contacts, rough) = run(22);
    assert_eq!(clean_contacts, 0);
    let clean_phi = clean.iter().fold(0.0f64, |a, s| a.max(s[2].abs()));
    let diff_phi = clean
        .iter()
        .zip(&rough)
        .fold(0.0f64, |a, (c, r)| a.max((c[2] - r[2]).abs()));
    let diff_v = clean
        .iter()
        .zip(&rough)
        .fold(0.0f64, |a, (c, r)| a.max((c[1] - r[1]).abs()));
    println!(
        "contacts {contacts}, clean max|φ| {clean_phi:e}, max|Δφ| {diff_phi}, max|Δṗ| {diff_v}"
    );
    assert!(clean_phi < 1e-4, "{clean_phi}");
    assert!(contacts > 0);
    assert!(diff_phi > 0.01, "{diff_phi}");
}

#[test]
fn layouts_are_seeded_and_poses_cover_every_body() {
    let a = WorldBuilder::new()
        .debris(22, 0.005)
        .seed(3)
        .build()
        .unwrap();
    let b = WorldBuilder::new()
        .debris(22, 0.005)
        .seed(3)
        .build()
        .unwrap();
    let c = WorldBuilder::new()
        .debris(22, 0.005)
        .seed(4)
        .build()
        .unwrap();
    assert_eq!(a.poses().len(), 24);
    assert_eq!(a.poses(), b.poses());
    assert_ne!(a.poses(), c.poses());
    assert_eq!(a.poses()[1].kind, BodyKind::Pole);
}

#[test]
fn bad_world_settings_are_refused_by_name() {
    let cases: Vec<(WorldBuilder, &str)> = vec![
        (WorldBuilder::new().cart_mass(0.0), "cart_mass"),
        (
            WorldBuilder::new().pole_half_length(-1.0),
            "pole_half_length",
        ),
        (WorldBuilder::new().gravity(f64::NAN), "gravity"),
        (WorldBuilder::new().debris(2000, 0.005), "debris_count"),
        (WorldBuilder::new().debris(3, 0.0), "debris_size"),
        (WorldBuilder::new().substeps(0), "substeps"),
        (
            WorldBuilder::new().initial_state([0.0, 0.0, 2.0, 0.0]),
            "initial_angle",
        ),
        (
            WorldBuilder::new().initial_state([0.0, f64::NAN, 0.0, 0.0]),
            "initial_state[1]",
        ),
    ];
    for (builder, name) in cases {
        let e = builder.build().unwrap_err().to_string();
        assert!(e.starts_with(name), "{name}: {e}");
    }
}
