//! The QP differential IK on the ARX L5 and the G1 right arm.

use copre_planner::{DiffIk, DiffIkConfig, IkTarget};
use copre_robot::Chain;
use copre_robot::math::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const ARX_HOME: [f64; 6] = [0.0, 1.0, 1.0, 0.0, 0.0, 0.0];
const G1_HOME: [f64; 7] = [0.2, -0.3, 0.0, 1.0, 0.0, 0.0, 0.0];

/// A configuration within ±`spread_rad` of `home`, kept 0.1 rad inside the limits.
fn near(chain: &Chain, home: &[f64], spread_rad: f64, rng: &mut ChaCha8Rng) -> Vec<f64> {
    let limits = chain.limits();
    home.iter()
        .zip(&limits.joints)
        .map(|(h, l)| {
            (h + rng.random_range(-spread_rad..spread_rad))
                .clamp(l.lower_rad + 0.1, l.upper_rad - 0.1)
        })
        .collect()
}

/// Every configuration of the outcome lies within the URDF limits.
fn assert_within_limits(chain: &Chain, trajectory: &[Vec<f64>]) {
    let limits = chain.limits();
    for q in trajectory {
        for (qi, l) in q.iter().zip(&limits.joints) {
            assert!(
                *qi >= l.lower_rad && *qi <= l.upper_rad,
                "{} = {qi} outside [{}, {}]",
                l.name,
                l.lower_rad,
                l.upper_rad
            );
        }
    }
}

fn reaches_targets(chain: &Chain, home: &[f64], seed: u64, with_orientation: bool) {
    let ik = DiffIk::new(chain, DiffIkConfig::default()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for trial in 0..10 {
        let q_goal = near(chain, home, 0.6, &mut rng);
        let pose = chain.tool_pose(&q_goal);
        let target = if with_orientation {
            IkTarget::pose(&pose)
        } else {
            IkTarget::position(pose.translation.vector)
        };
        let out = ik.drive_to(home, &target, None).unwrap();
        assert!(
            out.converged,
            "trial {trial}: error {} m after {} steps",
            out.position_error_m, out.iterations
        );
        let reached = chain.tool_pose(&out.q_rad);
        let err = (reached.translation.vector - pose.translation.vector).norm();
        assert!(err < 1e-3, "trial {trial}: {err} m");
        if with_orientation {
            assert!(
                reached.rotation.angle_to(&pose.rotation) < 5e-3,
                "trial {trial}"
            );
        }
        assert_within_limits(chain, &out.trajectory_rad);
    }
}

#[test]
fn reaches_reachable_targets_on_the_arx_within_a_millimetre() {
    let chain = copre_robot::models::arx_l5().unwrap();
    reaches_targets(&chain, &ARX_HOME, 1, false);
    reaches_targets(&chain, &ARX_HOME, 2, true);
}

#[test]
fn reaches_reachable_targets_on_the_g1_within_a_millimetre() {
    let chain = copre_robot::models::g1_right_arm().unwrap();
    reaches_targets(&chain, &G1_HOME, 3, false);
    reaches_targets(&chain, &G1_HOME, 4, true);
}

#[test]
fn a_target_behind_a_joint_limit_leaves_the_joint_at_its_bound() {
    let chain = copre_robot::models::arx_l5().unwrap();
    let ik = DiffIk::new(&chain, DiffIkConfig::default()).unwrap();
    let limits = chain.limits();
    // Joint 5 (index 4) 0.4 rad past its upper limit; the rest at home.
    let mut q_goal = ARX_HOME.to_vec();
    q_goal[4] = limits.joints[4].upper_rad + 0.4;
    let target = IkTarget::pose(&chain.tool_pose(&q_goal));
    let out = ik.drive_to(&ARX_HOME, &target, None).unwrap();
    assert!(!out.converged, "error {} m", out.position_error_m);
    assert_within_limits(&chain, &out.trajectory_rad);
    let (_, upper) = ik.position_bounds_rad();
    for q in &out.trajectory_rad {
        for i in 0..6 {
            assert!(
                q[i] <= upper[i] + 1e-9,
                "joint {i} crossed its margined bound: {}",
                q[i]
            );
        }
    }
    // The IK leans on the bound rather than stopping short of it.
    assert!((out.q_rad[4] - upper[4]).abs() < 0.02, "{}", out.q_rad[4]);
}

#[test]
fn a_target_out_of_reach_ends_near_the_boundary_within_limits() {
    for (chain, home) in [
        (copre_robot::models::arx_l5().unwrap(), ARX_HOME.to_vec()),
        (
            copre_robot::models::g1_right_arm().unwrap(),
            G1_HOME.to_vec(),
        ),
    ] {
        let ik = DiffIk::new(&chain, DiffIkConfig::default()).unwrap();
        let base_to_home = chain.tool_pose(&home).translation.vector;
        let far = base_to_home.normalize() * 2.0;
        let out = ik.drive_to(&home, &IkTarget::position(far), None).unwrap();
        assert!(!out.converged);
        assert_within_limits(&chain, &out.trajectory_rad);
        // Brute force: the closest any of 20 000 random in-limit configurations gets.
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let limits = chain.limits();
        let best = (0..20_000)
            .map(|_| {
                let q: Vec<f64> = limits
                    .joints
                    .iter()
                    .map(|l| rng.random_range(l.lower_rad..l.upper_rad))
                    .collect();
                (chain.tool_pose(&q).translation.vector - far).norm()
            })
            .fold(f64::INFINITY, f64::min);
        assert!(
            out.position_error_m <= best + 0.005,
            "{}: IK ends {} m away, sampling found {best}",
            chain.robot_name(),
            out.position_error_m
        );
        let start = (base_to_home - far).norm();
        assert!(out.position_error_m < start - 0.05);
    }
}

#[test]
fn speeds_stay_within_the_velocity_limits_along_a_long_move() {
    let chain = copre_robot::models::g1_right_arm().unwrap();
    let config = DiffIkConfig {
        velocity_limit_fraction: 0.05,
        ..DiffIkConfig::default()
    };
    let ik = DiffIk::new(&chain, config).unwrap();
    let dt = ik.config().dt_secs;
    let target = chain.tool_pose(&G1_HOME).translation.vector + Vector3::new(0.1, -0.1, 0.15);
    let out = ik
        .drive_to(&G1_HOME, &IkTarget::position(target), None)
        .unwrap();
    let mut prev = G1_HOME.to_vec();
    for q in &out.trajectory_rad {
        for i in 0..7 {
            let speed = (q[i] - prev[i]).abs() / dt;
            assert!(
                speed <= ik.speed_limits_rad_s()[i] + 1e-9,
                "joint {i}: {speed} rad/s"
            );
        }
        prev.clone_from(q);
    }
    assert!(out.converged, "error {} m", out.position_error_m);
}

#[test]
fn an_approach_and_place_become_joint_targets_that_track_every_waypoint() {
    use copre_planner::primitives::{MotionPrimitive, PrimitiveConfig};
    use copre_robot::math::Isometry3;
    let chain = copre_robot::models::arx_l5().unwrap();
    let ik = DiffIk::new(&chain, DiffIkConfig::default()).unwrap();
    let prim = PrimitiveConfig::default();
    let start = chain.tool_pose(&ARX_HOME);
    let spot = Isometry3::translation(0.05, 0.03, -0.08) * start;
    let approach = MotionPrimitive::approach(
        &start,
        &MotionPrimitive::pre_place_pose(&spot, &prim),
        &prim,
    )
    .unwrap();
    let place = MotionPrimitive::place(&spot, &prim).unwrap();
    let a = approach.joint_targets(&ik, &ARX_HOME).unwrap();
    let last = a.q_rad.last().unwrap().clone();
    let p = place.joint_targets(&ik, &last).unwrap();
    assert!(a.reached && p.reached);
    for (prim, path) in [(&approach, &a), (&place, &p)] {
        assert_eq!(path.q_rad.len(), prim.waypoints.len());
        assert_within_limits(&chain, &path.q_rad);
        for (q, w) in path.q_rad.iter().zip(&prim.waypoints) {
            let got = chain.tool_pose(q);
            assert!((got.translation.vector - w.translation.vector).norm() < 1e-3);
            assert!(got.rotation.angle_to(&w.rotation) < 5e-3);
        }
    }
}
