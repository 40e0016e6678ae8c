//! Prints how the inverse kinematics does on the manipulation loop's workload: the ARX L5's tool
//! streamed along a 10 cm transfer and a 3 cm/s guarded return, one solve every 32 ms, each
//! warm-started from the previous one; and the G1 arm on the same kind of path.
//!
//! `cargo run --release -p copre_motion --example ik_bench`

use std::time::Instant;

use copre_motion::{CartesianPath, IkConfig, IkSolver, TimeScaling};
use copre_robot::math::Isometry3;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let arms = [
        (
            copre_robot::models::arx_l5()?,
            vec![1.57, 1.57, 0.91, -0.91, 0.0, 1.57],
        ),
        (
            copre_robot::models::g1_right_arm()?,
            vec![0.1, -0.84, 0.71, -0.04, 0.63, -0.56, -0.55],
        ),
    ];
    for (chain, q0) in &arms {
        let a = chain.tool_pose(q0);
        let b = Isometry3::translation(0.10, -0.06, 0.03) * a;
        let mut path = CartesianPath::new(a);
        path.move_to(b, 3.0, TimeScaling::MinJerk)
            .move_at_speed(a, 0.03, 0.15);
        let times: Vec<f64> = (0..)
            .map(|k| k as f64 * 0.032)
            .take_while(|t| *t <= path.duration_secs())
            .collect();
        let solver = IkSolver::new(chain, IkConfig::default()).with_posture(q0);
        let reps = 20;
        let (mut worst_m, mut iterations) = (0.0f64, 0usize);
        let start = Instant::now();
        for _ in 0..reps {
            let mut q = q0.clone();
            for &t in &times {
                let s = solver.solve(&path.pose_at(t), &q);
                worst_m = worst_m.max(s.position_error_m);
                iterations += s.iterations;
                q = s.q_rad;
            }
        }
        let solves = (reps * times.len()) as f64;
        println!(
            "{}: {:.1} µs per streamed command, {:.2} iterations, worst residual {:.1e} m",
            chain.robot_name(),
            start.elapsed().as_secs_f64() / solves * 1e6,
            iterations as f64 / solves,
            worst_m
        );
    }
    Ok(())
}
