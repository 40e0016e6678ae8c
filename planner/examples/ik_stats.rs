//! Prints how the QP differential IK does on the shipped arms: 100 pose targets drawn within
//! ±0.6 rad of a home configuration (seed 1), driven from home.
//!
//! `cargo run --release -p copre_planner --example ik_stats`

use std::time::Instant;

use copre_planner::{DiffIk, DiffIkConfig, IkTarget};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let arms: [(copre_robot::Chain, Vec<f64>); 2] = [
        (
            copre_robot::models::arx_l5()?,
            vec![0.0, 1.0, 1.0, 0.0, 0.0, 0.0],
        ),
        (
            copre_robot::models::g1_right_arm()?,
            vec![0.2, -0.3, 0.0, 1.0, 0.0, 0.0, 0.0],
        ),
    ];
    for (chain, home) in &arms {
        let ik = DiffIk::new(chain, DiffIkConfig::default())?;
        let limits = chain.limits();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let (mut converged, mut steps, mut worst_m, mut secs) = (0, Vec::new(), 0.0f64, 0.0);
        let trials = 100;
        for _ in 0..trials {
            let q_goal: Vec<f64> = home
                .iter()
                .zip(&limits.joints)
                .map(|(h, l)| {
                    (h + rng.random_range(-0.6f64..0.6)).clamp(l.lower_rad + 0.1, l.upper_rad - 0.1)
                })
                .collect();
            let target = IkTarget::pose(&chain.tool_pose(&q_goal));
            let t = Instant::now();
            let out = ik.drive_to(home, &target, None)?;
            secs += t.elapsed().as_secs_f64();
            converged += usize::from(out.converged);
            steps.push(out.iterations);
            worst_m = worst_m.max(out.position_error_m);
        }
        steps.sort_unstable();
        let total: usize = steps.iter().sum();
        println!(
            "{}: {converged}/{trials} converged, steps median {} max {}, worst error {:.3} mm, {:.1} µs per QP step",
            chain.robot_name(),
            steps[trials / 2],
            steps[trials - 1],
            worst_m * 1e3,
            secs / total as f64 * 1e6
        );
    }
    Ok(())
}
