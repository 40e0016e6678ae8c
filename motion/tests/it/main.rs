//! The motion stack end to end on the shipped arm models: a streamed path reproduces its poses,
//! and a path too fast for a joint is refused instead of being followed late.

use copre_motion::{CartesianPath, Error, IkConfig, IkSolver, JointStreamer, TimeScaling};
use copre_robot::math::Isometry3;
use copre_robot::models::{arx_l5, g1_right_arm};

fn start_pose(chain: &copre_robot::Chain, q: &[f64]) -> Isometry3 {
    chain.tool_pose(q)
}

#[test]
fn streamed_commands_put_the_tool_on_the_path_within_the_speed_bounds() {
    for (chain, q0) in [
        (arx_l5().unwrap(), vec![1.57, 1.57, 0.91, -0.91, 0.0, 1.57]),
        (
            g1_right_arm().unwrap(),
            vec![0.1, -0.84, 0.71, -0.04, 0.63, -0.56, -0.55],
        ),
    ] {
        let a = start_pose(&chain, &q0);
        let b = Isometry3::translation(0.04, -0.03, 0.02) * a;
        let mut path = CartesianPath::new(a);
        path.move_to(b, 1.5, TimeScaling::MinJerk)
            .move_at_speed(a, 0.05, 0.15);
        let solver = IkSolver::new(&chain, IkConfig::default()).with_posture(&q0);
        let n = chain.dof();
        let mut streamer =
            JointStreamer::new(solver.clone(), &q0, vec![10.0; n], vec![1.0; n], 0.0);
        let mut t = 0.0;
        while t <= path.duration_secs() {
            let cmd = streamer.command(&path, t).unwrap();
            let tool = chain.tool_pose(&cmd.q_rad);
            let want = path.pose_at(t);
            assert!((tool.translation.vector - want.translation.vector).norm() < 1e-4);
            for (qd, lim) in cmd.qd_rad_s.iter().zip(solver.speed_limits_rad_s()) {
                assert!(qd.abs() <= *lim);
            }
            t += 0.032;
        }
    }
}

#[test]
fn a_path_too_fast_for_a_joint_is_refused_naming_it() {
    let chain = arx_l5().unwrap();
    let q0 = vec![1.57, 1.57, 0.91, -0.91, 0.0, 1.57];
    let a = chain.tool_pose(&q0);
    // A radian about the tool's axis in 0.1 s: half of it in the first 0.05 s, 10 rad/s of the
    // tool, more than any one joint's 5–5.5 rad/s.
    let b = a * Isometry3::rotation(copre_robot::math::Vector3::new(0.0, 0.0, 1.0));
    let mut path = CartesianPath::new(a);
    path.move_to(b, 0.1, TimeScaling::MinJerk);
    let solver = IkSolver::new(&chain, IkConfig::default()).with_posture(&q0);
    let mut streamer = JointStreamer::new(solver, &q0, vec![10.0; 6], vec![1.0; 6], 0.0);
    streamer.command(&path, 0.0).unwrap();
    let err = streamer.command(&path, 0.05).unwrap_err();
    match err {
        Error::TooFast {
            joint,
            speed_rad_s,
            limit_rad_s,
        } => {
            assert!(speed_rad_s > limit_rad_s, "{speed_rad_s} {limit_rad_s}");
            assert!(chain.joint_names().contains(&joint));
        }
        other => panic!("expected TooFast, got {other:?}"),
    }
    // The refused step left the stream where it was: a slow path from there still works.
    streamer.restart_at();
    let mut slow = CartesianPath::new(a);
    slow.hold(0.5);
    streamer.command(&slow, 0.0).unwrap();
}
