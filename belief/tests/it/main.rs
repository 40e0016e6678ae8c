//! Belief invariants, checked against brute force and over seeded random update sequences.

// clippy.toml allows unwrap inside #[test] functions only; the helpers here are test code too.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use copre_belief::{BeliefConfig, BeliefGrid, ContactObservation, Primitive, RigidGeometry};
use copre_robot::math::{Isometry3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A 16 cm × 16 cm × 12 cm grid at 1 cm around the origin.
fn small_grid(mut config: BeliefConfig) -> BeliefGrid {
    config.grid.min_corner_m = [-0.08, -0.08, -0.06];
    config.grid.max_corner_m = [0.08, 0.08, 0.06];
    BeliefGrid::new(config).unwrap()
}

fn random_vec(rng: &mut ChaCha8Rng, half: f64) -> Vector3 {
    Vector3::new(
        rng.random_range(-half..half),
        rng.random_range(-half..half),
        rng.random_range(-half..half),
    )
}

fn random_pose(rng: &mut ChaCha8Rng) -> Isometry3 {
    Isometry3::new(random_vec(rng, 0.06), random_vec(rng, 3.0))
}

/// A block held under a gripper-like pair of shapes: a box, a cylinder and a capsule.
fn gripper_with_block() -> RigidGeometry {
    RigidGeometry::cuboid(&Vector3::new(0.015, 0.02, 0.01))
        .unwrap()
        .with(
            Primitive::Cylinder {
                half_height_m: 0.012,
                radius_m: 0.008,
            },
            &Isometry3::new(Vector3::new(0.0, 0.0, 0.02), Vector3::new(0.0, 0.4, 0.0)),
        )
        .unwrap()
        .with(
            Primitive::Capsule {
                half_height_m: 0.01,
                radius_m: 0.004,
            },
            &Isometry3::new(Vector3::new(0.0, 0.015, 0.012), Vector3::new(1.2, 0.0, 0.0)),
        )
        .unwrap()
}

fn random_geometry(rng: &mut ChaCha8Rng) -> RigidGeometry {
    match rng.random_range(0..3) {
        0 => RigidGeometry::ball(rng.random_range(0.003..0.03)).unwrap(),
        1 => RigidGeometry::cuboid(&Vector3::new(
            rng.random_range(0.002..0.03),
            rng.random_range(0.002..0.03),
            rng.random_range(0.002..0.03),
        ))
        .unwrap(),
        _ => gripper_with_block(),
    }
}

fn log_odds(g: &BeliefGrid) -> Vec<f64> {
    (0..g.len()).map(|i| g.log_odds(i)).collect()
}

fn changed(before: &[f64], g: &BeliefGrid) -> Vec<usize> {
    (0..g.len())
        .filter(|&i| g.log_odds(i) != before[i])
        .collect()
}

#[test]
fn probabilities_stay_strictly_inside_0_1_under_any_update_sequence() {
    for (seed, clamp, hit) in [(1u64, 6.0, 2.5), (2, 15.0, 40.0)] {
        let mut config = BeliefConfig::default();
        config.grid.min_log_odds = -clamp;
        config.grid.max_log_odds = clamp;
        config.contact.hit_log_odds = hit;
        config.free.miss_log_odds = hit / 3.0;
        let mut g = small_grid(config);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for step in 0..120 {
            let geom = random_geometry(&mut rng);
            if rng.random_bool(0.5) {
                let mut obs = ContactObservation::new(
                    &geom,
                    random_pose(&mut rng),
                    random_vec(&mut rng, 1.0),
                );
                if rng.random_bool(0.5) {
                    obs = obs.with_force(random_vec(&mut rng, 1.0));
                }
                // A zero motion and no force is refused, never a panic.
                let _ = g.observe_contact(&obs);
            } else {
                let path = [random_pose(&mut rng), random_pose(&mut rng)];
                g.observe_free_path(&geom, &path).unwrap();
            }
            for i in 0..g.len() {
                let p = g.probability(i);
                assert!(
                    p > 0.0 && p < 1.0,
                    "seed {seed} step {step} cell {i}: p = {p}"
                );
                assert!(g.log_odds(i).abs() <= clamp, "cell {i}: {}", g.log_odds(i));
            }
        }
        assert!(
            g.cells_above(0.99).count() > 0,
            "seed {seed}: no cell saturated high"
        );
        assert!(
            g.cells_above(0.0).any(|c| c.probability < 0.01),
            "seed {seed}: none low"
        );
    }
}

#[test]
fn repeated_free_evidence_never_raises_a_cell() {
    let mut g = small_grid(BeliefConfig::default());
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let geom = gripper_with_block();
    // Some contact evidence first, so raised cells are tested too.
    for _ in 0..5 {
        let obs = ContactObservation::new(&geom, random_pose(&mut rng), random_vec(&mut rng, 1.0));
        g.observe_contact(&obs).unwrap();
    }
    let paths: Vec<[Isometry3; 3]> = (0..4)
        .map(|_| {
            [
                random_pose(&mut rng),
                random_pose(&mut rng),
                random_pose(&mut rng),
            ]
        })
        .collect();
    for round in 0..30 {
        for path in &paths {
            let before = log_odds(&g);
            g.observe_free_path(&geom, path).unwrap();
            for (i, b) in before.iter().enumerate() {
                assert!(g.log_odds(i) <= *b, "round {round}: cell {i} rose");
            }
        }
    }
    // After 30 passes the swept cells sit at the floor.
    let floor = g.config().grid.min_log_odds;
    for i in g.swept_cells(&geom, &paths[0]).unwrap() {
        assert_eq!(g.log_odds(i), floor);
    }
}

#[test]
fn free_update_changes_exactly_the_cells_the_swept_geometry_overlaps() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for _ in 0..4 {
        let mut g = small_grid(BeliefConfig::default());
        let geom = random_geometry(&mut rng);
        let path = [random_pose(&mut rng), random_pose(&mut rng)];
        let before = log_odds(&g);
        let report = g.observe_free_path(&geom, &path).unwrap();
        let samples = g.sweep_samples(&geom, &path);
        // Brute force: every cell against every sample, no prefilter.
        let brute: Vec<usize> = (0..g.len())
            .filter(|&i| {
                samples
                    .iter()
                    .any(|s| g.cell_overlaps(i, &geom, s).unwrap())
            })
            .collect();
        assert_eq!(changed(&before, &g), brute);
        assert_eq!(report.cells_changed, brute.len());
        assert!(!brute.is_empty());
    }
}

#[test]
fn contact_update_changes_exactly_the_cells_its_swept_copies_overlap() {
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    for _ in 0..3 {
        let mut g = small_grid(BeliefConfig::default());
        let geom = random_geometry(&mut rng);
        let at = Isometry3::new(random_vec(&mut rng, 0.03), random_vec(&mut rng, 3.0));
        let obs = ContactObservation::new(&geom, at, random_vec(&mut rng, 1.0))
            .with_force(random_vec(&mut rng, 1.0));
        let before = log_odds(&g);
        g.observe_contact(&obs).unwrap();
        let samples = g.contact_samples(&obs).unwrap();
        let brute: Vec<usize> = (0..g.len())
            .filter(|&i| {
                !g.cell_inside(i, &geom, &at).unwrap()
                    && samples
                        .iter()
                        .any(|s| g.cell_overlaps(i, &geom, &s.world_from_body).unwrap())
            })
            .collect();
        assert_eq!(changed(&before, &g), brute);
        assert!(brute.len() > 10);
    }
}

#[test]
fn contact_raises_cells_ahead_of_a_rotated_box_and_leaves_those_behind() {
    let mut g = small_grid(BeliefConfig::default());
    let half = Vector3::new(0.02, 0.015, 0.01);
    let geom = RigidGeometry::cuboid(&half).unwrap();
    let at = Isometry3::new(Vector3::new(-0.02, 0.0, 0.0), Vector3::new(0.0, 0.0, 0.5));
    // Moving along the box's own +x.
    let dir = at.rotation * Vector3::x();
    let before = log_odds(&g);
    g.observe_contact(&ContactObservation::new(&geom, at, dir))
        .unwrap();
    let face_center = at * nalgebra::Point3::new(half.x, 0.0, 0.0);
    let ahead = g
        .cell_containing(&(face_center.coords + dir * 0.012))
        .unwrap();
    assert!(g.probability(ahead) > 0.7, "{}", g.probability(ahead));
    let cell_radius = g.resolution_m() * 3f64.sqrt() / 2.0;
    let back = (at.translation.vector - dir * half.x).dot(&dir);
    let mut behind = 0;
    for (i, b) in before.iter().enumerate() {
        let along = g.cell_center_m(i).dot(&dir);
        if along < back - cell_radius {
            behind += 1;
            assert_eq!(g.log_odds(i), *b, "cell {i} behind the box changed");
        }
        assert!(g.log_odds(i) >= *b, "contact lowered cell {i}");
    }
    assert!(behind > 100);
}

#[test]
fn path_free_probability_falls_with_contact_on_the_path_and_rises_with_free_evidence() {
    let mut g = small_grid(BeliefConfig::default());
    let geom = gripper_with_block();
    let path = [
        Isometry3::translation(-0.05, 0.0, 0.0),
        Isometry3::translation(0.05, 0.0, 0.0),
    ];
    let elsewhere = [
        Isometry3::translation(-0.05, -0.062, 0.0),
        Isometry3::translation(0.05, -0.062, 0.0),
    ];
    let p0 = g.path_free_probability(&geom, &path).unwrap();
    let e0 = g.path_occupancy(&geom, &elsewhere).unwrap();
    let ball = RigidGeometry::ball(0.01).unwrap();
    let obs = ContactObservation::new(&ball, Isometry3::translation(0.0, 0.0, 0.03), -Vector3::z());
    g.observe_contact(&obs).unwrap();
    let p1 = g.path_free_probability(&geom, &path).unwrap();
    assert!(p1 < p0, "{p1} !< {p0}");
    let occ = g.path_occupancy(&geom, &path).unwrap();
    assert!(occ.log_free_vs_prior() < -1.0);
    assert!(occ.obstruction_nats > 1.0);
    // The parallel path 6.2 cm to the side was not touched by the contact.
    assert_eq!(g.path_occupancy(&geom, &elsewhere).unwrap(), e0);
    g.observe_free_path(&geom, &path).unwrap();
    let p2 = g.path_free_probability(&geom, &path).unwrap();
    assert!(p2 > p1, "{p2} !> {p1}");
}

#[test]
fn the_same_updates_give_bitwise_the_same_grid() {
    let run = || {
        let mut g = small_grid(BeliefConfig::default());
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for _ in 0..10 {
            let geom = random_geometry(&mut rng);
            let obs =
                ContactObservation::new(&geom, random_pose(&mut rng), random_vec(&mut rng, 1.0));
            g.observe_contact(&obs).unwrap();
            g.observe_free_path(&geom, &[random_pose(&mut rng), random_pose(&mut rng)])
                .unwrap();
        }
        let occ = g
            .path_occupancy(
                &gripper_with_block(),
                &[random_pose(&mut rng), random_pose(&mut rng)],
            )
            .unwrap();
        (log_odds(&g), occ.log_free.to_bits())
    };
    assert_eq!(run(), run());
}

#[test]
fn the_arx_end_effector_geometry_loads_and_sweeps() {
    let chain = copre_robot::models::arx_l5().unwrap();
    let last = chain.links().last().unwrap();
    let (geom, skipped) = RigidGeometry::from_collision_shapes(last.collisions()).unwrap();
    assert!(
        !geom.is_empty(),
        "the ARX tip link has no primitive collision shapes"
    );
    assert_eq!(skipped, 0);
    let mut config = BeliefConfig::default();
    config.grid.min_corner_m = [0.0, -0.3, -0.1];
    config.grid.max_corner_m = [0.6, 0.3, 0.5];
    let mut g = BeliefGrid::new(config).unwrap();
    let q = vec![0.0, 1.0, 1.0, 0.0, 0.0, 0.0];
    let world_from_link = *chain.link_poses(&q).last().unwrap();
    let report = g
        .observe_free_path(
            &geom,
            &[
                world_from_link,
                Isometry3::translation(0.0, 0.0, -0.05) * world_from_link,
            ],
        )
        .unwrap();
    assert!(report.cells_changed > 20, "{report:?}");
}
