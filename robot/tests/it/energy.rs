//! Passive simulation conserves energy. Integrator: classical fourth-order Runge–Kutta on
//! (q, q̇) with q̈ = forward_dynamics(q, q̇, τ = 0), dt = 1e-4 s, 10 s (100 000 steps), no
//! friction, no joint limits. Drift is measured as max_t |E(t) − E(0)| divided by the largest
//! kinetic energy reached (the energy actually exchanged between potential and kinetic form).

use crate::common::model;
use copre_robot::Chain;
use copre_robot::math::Vector3;

struct Run {
    drift: f64,
    max_kinetic: f64,
}

fn simulate(c: &Chain, q0: &[f64], qd0: &[f64], g: &Vector3, t_secs: f64, dt: f64) -> Run {
    let n = c.dof();
    let tau = vec![0.0; n];
    let accel = |q: &[f64], qd: &[f64], out: &mut [f64]| {
        c.forward_dynamics_into(q, qd, &tau, g, None, out).unwrap();
    };
    let energy = |q: &[f64], qd: &[f64]| c.kinetic_energy(q, qd) + c.potential_energy(q, g);
    let (mut q, mut qd) = (q0.to_vec(), qd0.to_vec());
    let e0 = energy(&q, &qd);
    let (mut drift, mut max_kinetic) = (0.0_f64, c.kinetic_energy(&q, &qd));
    let (mut k1, mut k2, mut k3, mut k4) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let (mut qt, mut qdt) = (vec![0.0; n], vec![0.0; n]);
    let steps = (t_secs / dt).round() as usize;
    for _ in 0..steps {
        accel(&q, &qd, &mut k1);
        for i in 0..n {
            qt[i] = q[i] + 0.5 * dt * qd[i];
            qdt[i] = qd[i] + 0.5 * dt * k1[i];
        }
        let v2 = qdt.clone();
        accel(&qt, &qdt, &mut k2);
        for i in 0..n {
            qt[i] = q[i] + 0.5 * dt * v2[i];
            qdt[i] = qd[i] + 0.5 * dt * k2[i];
        }
        let v3 = qdt.clone();
        accel(&qt, &qdt, &mut k3);
        for i in 0..n {
            qt[i] = q[i] + dt * v3[i];
            qdt[i] = qd[i] + dt * k3[i];
        }
        let v4 = qdt.clone();
        accel(&qt, &qdt, &mut k4);
        for i in 0..n {
            q[i] += dt / 6.0 * (qd[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
            qd[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        drift = drift.max((energy(&q, &qd) - e0).abs());
        max_kinetic = max_kinetic.max(c.kinetic_energy(&q, &qd));
    }
    Run {
        drift: drift / max_kinetic,
        max_kinetic,
    }
}

fn check(file: &str, q0: &[f64], qd0: &[f64], g: Vector3) {
    let c = model(file);
    let run = simulate(&c, q0, qd0, &g, 10.0, 1e-4);
    eprintln!(
        "{file}: relative energy drift {:.2e} (max kinetic {:.3} J)",
        run.drift, run.max_kinetic
    );
    assert!(run.max_kinetic > 0.1, "{file}: the arm barely moved");
    assert!(
        run.drift <= 1e-4,
        "{file}: relative energy drift {:e}",
        run.drift
    );
}

#[test]
fn arx_l5_falling_under_gravity_conserves_energy() {
    check(
        "arx_l5.urdf",
        &[0.3, 1.2, 0.8, -0.4, 0.5, 0.2],
        &[0.5, 0.0, 0.0, 0.0, -1.0, 1.0],
        Vector3::new(0.0, 0.0, -9.807),
    );
}

#[test]
fn g1_right_arm_falling_under_gravity_conserves_energy() {
    check(
        "g1_right_arm.urdf",
        &[-1.2, -0.5, 0.3, 1.0, 0.2, 0.3, -0.2],
        &[0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.5],
        Vector3::new(0.0, 0.0, -9.81),
    );
}
