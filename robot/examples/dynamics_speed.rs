//! Prints rough timings of the chain's hot paths (µs per call) for the bundled models.
//!
//! Run: `cargo run --release -p copre_robot --example dynamics_speed`

use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

use copre_robot::math::Vector3;
use copre_robot::{Chain, Wrench};

fn time(label: &str, calls: usize, mut f: impl FnMut(usize)) {
    let start = Instant::now();
    for k in 0..calls {
        f(k);
    }
    let us = start.elapsed().as_secs_f64() * 1e6 / calls as f64;
    println!("  {label:<28} {us:8.3} µs/call");
}

fn main() -> Result<(), copre_robot::Error> {
    for file in ["arx_l5.urdf", "g1_right_arm.urdf"] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("models")
            .join(file);
        let c = Chain::from_urdf_file(&path, None, None)?;
        let n = c.dof();
        let g = Vector3::new(0.0, 0.0, -9.807);
        let w = Wrench {
            force_n: Vector3::new(1.0, 2.0, 3.0),
            torque_nm: Vector3::new(0.1, 0.0, 0.2),
        };
        let qs: Vec<Vec<f64>> = (0..64)
            .map(|k| {
                (0..n)
                    .map(|i| ((k * 7 + i * 3) as f64 * 0.37).sin())
                    .collect()
            })
            .collect();
        let qd = vec![0.3; n];
        let qdd = vec![-0.2; n];
        let mut out = vec![0.0; n];
        let calls = 200_000;
        println!("{file} ({n} dof)");
        time("rnea_into (with wrench)", calls, |k| {
            c.rnea_into(&qs[k % 64], &qd, &qdd, &g, Some(&w), &mut out);
            black_box(&out);
        });
        time("rnea (allocating DVector)", calls, |k| {
            black_box(c.rnea(&qs[k % 64], &qd, &qdd, &g, None));
        });
        time("gravity_torques", calls, |k| {
            black_box(c.gravity_torques(&qs[k % 64], &g));
        });
        time("mass_matrix", calls, |k| {
            black_box(c.mass_matrix(&qs[k % 64]));
        });
        time("forward_dynamics_into", calls, |k| {
            let r = c.forward_dynamics_into(&qs[k % 64], &qd, &qdd, &g, Some(&w), &mut out);
            black_box((&r, &out));
        });
        time("jacobian", calls, |k| {
            black_box(c.jacobian(&qs[k % 64]));
        });
        time("tool_pose", calls, |k| {
            black_box(c.tool_pose(&qs[k % 64]));
        });
    }
    Ok(())
}
