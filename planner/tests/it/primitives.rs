//! The motion primitives on the shipped ARX L5: solved by the workspace's one IK they track every
//! waypoint inside the limits, and timed as tool paths they move as their profile says.

use copre_motion::{IkConfig, IkSolver};
use copre_planner::primitives::{MotionPrimitive, PrimitiveConfig, corners};
use copre_robot::math::Isometry3;

const ARX_HOME: [f64; 6] = [0.0, 1.0, 1.0, 0.0, 0.0, 0.0];

#[test]
fn an_approach_and_place_become_joint_targets_that_track_every_waypoint() {
    let chain = copre_robot::models::arx_l5().unwrap();
    let ik = IkSolver::new(&chain, IkConfig::default()).with_posture(&ARX_HOME);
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
    let limits = chain.limits();
    for (prim, path) in [(&approach, &a), (&place, &p)] {
        assert_eq!(path.q_rad.len(), prim.waypoints.len());
        for (q, w) in path.q_rad.iter().zip(&prim.waypoints) {
            for (qi, l) in q.iter().zip(&limits.joints) {
                assert!(*qi >= l.lower_rad && *qi <= l.upper_rad, "{}", l.name);
            }
            let got = chain.tool_pose(q);
            assert!((got.translation.vector - w.translation.vector).norm() < 1e-5);
            assert!(got.rotation.angle_to(&w.rotation) < 1e-4);
        }
    }
    // A start of the wrong length is refused.
    assert!(approach.joint_targets(&ik, &ARX_HOME[..5]).is_err());
}

#[test]
fn primitives_timed_as_paths_follow_their_profiles() {
    let prim = PrimitiveConfig::default();
    let a = Isometry3::translation(0.2, 0.0, 0.1);
    let b = Isometry3::translation(0.3, 0.0, 0.1);
    // A guarded approach: constant speed between 0.15 s ramps, 10 cm at 0.1 m/s.
    let approach = MotionPrimitive::approach(&a, &b, &prim)
        .unwrap()
        .path_from(&a);
    assert!((approach.duration_secs() - (0.1 / 0.1 + 0.15)).abs() < 1e-12);
    let (v, _) = approach.velocity_at(0.5);
    assert!((v.x - 0.1).abs() < 1e-9, "{v}");
    // A transfer: minimum jerk, 1.875 d / v long (at least 0.4 s), at rest at its ends.
    let transfer = MotionPrimitive::transfer(&a, &b, &prim)
        .unwrap()
        .path_from(&a);
    assert!((transfer.duration_secs() - 1.875 * 0.1 / 0.06).abs() < 1e-12);
    assert_eq!(transfer.velocity_at(0.0).0.norm(), 0.0);
    let end = transfer
        .pose_at(transfer.duration_secs())
        .translation
        .vector;
    assert!((end - b.translation.vector).norm() < 1e-12);
    // A retreat along an L-shaped traversed path goes back through its corner.
    let c = Isometry3::translation(0.3, 0.1, 0.1);
    let traversed = MotionPrimitive::transfer(&a, &b, &prim)
        .unwrap()
        .waypoints
        .into_iter()
        .chain(MotionPrimitive::transfer(&b, &c, &prim).unwrap().waypoints)
        .collect::<Vec<_>>();
    let back = MotionPrimitive::retreat(
        &traversed,
        &PrimitiveConfig {
            retreat_m: 0.15,
            ..prim.clone()
        },
    )
    .unwrap();
    let keys = corners(&back.waypoints);
    assert_eq!(keys.len(), 2, "{keys:?}");
    assert!((keys[0].translation.vector - b.translation.vector).norm() < 1e-9);
    let path = back.path_from(&c);
    assert_eq!(path.segments().len(), 2);
    // A stop stays where it is.
    let stop = MotionPrimitive::stop(&a).path_from(&a);
    assert_eq!(stop.duration_secs(), 0.0);
}
