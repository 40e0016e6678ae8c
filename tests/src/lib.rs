//! Shared helpers of copre's end-to-end scenarios (`tests/tests/e2e`).
//!
//! The scenarios exercise several crates together, headless: a simulated or synthetic arm is
//! recorded, the recording is read back, and what comes back must be what went in.

use copre_robot::{Chain, JointCommand, JointState, Sample, math::Vector3};

/// A passive arm swinging under gravity from `q0`, integrated with RK4 at `dt_secs` and sampled
/// every `every` steps: the kind of contact-free log a user records, with the commands that a
/// zero-gain MIT controller would report (kp = kd = 0, feed-forward zero).
pub fn passive_swing(
    chain: &Chain,
    q0: &[f64],
    gravity: &Vector3,
    dt_secs: f64,
    steps: usize,
    every: usize,
) -> Vec<Sample> {
    let n = chain.dof();
    let zero = vec![0.0; n];
    let accel = |q: &[f64], qd: &[f64]| -> Vec<f64> {
        match chain.forward_dynamics(q, qd, &zero, gravity, None) {
            Ok(a) => a.iter().copied().collect(),
            Err(_) => vec![f64::NAN; n],
        }
    };
    let mut q = q0.to_vec();
    let mut qd = vec![0.0; n];
    let mut out = Vec::new();
    for k in 0..=steps {
        if k % every.max(1) == 0 {
            let tau: Vec<f64> = chain.gravity_torques(&q, gravity).iter().copied().collect();
            out.push(Sample {
                state: JointState {
                    t_secs: k as f64 * dt_secs,
                    q_rad: q.clone(),
                    qd_rad_s: qd.clone(),
                    tau_nm: tau,
                },
                command: JointCommand::hold(q.clone(), zero.clone(), zero.clone()),
            });
        }
        let add = |a: &[f64], b: &[f64], h: f64| -> Vec<f64> {
            a.iter().zip(b).map(|(x, y)| x + h * y).collect()
        };
        let k1v = accel(&q, &qd);
        let k1q = qd.clone();
        let k2v = accel(
            &add(&q, &k1q, dt_secs / 2.0),
            &add(&qd, &k1v, dt_secs / 2.0),
        );
        let k2q = add(&qd, &k1v, dt_secs / 2.0);
        let k3v = accel(
            &add(&q, &k2q, dt_secs / 2.0),
            &add(&qd, &k2v, dt_secs / 2.0),
        );
        let k3q = add(&qd, &k2v, dt_secs / 2.0);
        let k4v = accel(&add(&q, &k3q, dt_secs), &add(&qd, &k3v, dt_secs));
        let k4q = add(&qd, &k3v, dt_secs);
        for i in 0..n {
            q[i] += dt_secs / 6.0 * (k1q[i] + 2.0 * k2q[i] + 2.0 * k3q[i] + k4q[i]);
            qd[i] += dt_secs / 6.0 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i]);
        }
    }
    out
}
