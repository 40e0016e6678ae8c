//! Identities that tie RNEA, CRBA, the Jacobian and forward dynamics together, on every model.

use crate::common::{Rng, all_models};
use copre_robot::Wrench;
use copre_robot::math::{DVector, Matrix3, Vector3};

fn gravity(rng: &mut Rng) -> Vector3 {
    // A tilted base: gravity is whatever the base frame sees.
    Vector3::new(rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0), -9.0)
}

#[test]
fn rnea_equals_mass_matrix_times_qdd_plus_bias() {
    let mut rng = Rng::new(1);
    for (file, c) in all_models() {
        let n = c.dof();
        for _ in 0..6 {
            let (q, qd, qdd) = (
                rng.vec(n, -2.5, 2.5),
                rng.vec(n, -3.0, 3.0),
                rng.vec(n, -5.0, 5.0),
            );
            let g = gravity(&mut rng);
            let full = c.rnea(&q, &qd, &qdd, &g, None);
            let bias = c.bias_torques(&q, &qd, &g);
            let m = c.mass_matrix(&q);
            let err = (&full - (&m * DVector::from_column_slice(&qdd) + &bias))
                .abs()
                .max();
            assert!(err < 1e-10 * (1.0 + full.abs().max()), "{file}: {err:e}");
            assert!(
                (&m - m.transpose()).abs().max() < 1e-14,
                "{file}: M not symmetric"
            );
            assert!(
                m.clone().cholesky().is_some(),
                "{file}: M not positive definite"
            );
        }
    }
}

#[test]
fn tool_wrench_response_is_minus_jacobian_transpose_times_wrench() {
    // Sign convention: the wrench is what the environment applies to the tool, so the joints
    // must supply τ = RNEA(q, q̇, q̈, g) − Jᵀ [f; τ_env].
    let mut rng = Rng::new(2);
    for (file, c) in all_models() {
        let n = c.dof();
        for _ in 0..6 {
            let q = rng.vec(n, -2.5, 2.5);
            let w = Wrench {
                force_n: Vector3::new(
                    rng.uniform(-5.0, 5.0),
                    rng.uniform(-5.0, 5.0),
                    rng.uniform(-5.0, 5.0),
                ),
                torque_nm: Vector3::new(
                    rng.uniform(-1.0, 1.0),
                    rng.uniform(-1.0, 1.0),
                    rng.uniform(-1.0, 1.0),
                ),
            };
            let zero = vec![0.0; n];
            let response = c.rnea(&q, &zero, &zero, &Vector3::zeros(), Some(&w));
            let mut stacked = DVector::zeros(6);
            stacked.fixed_rows_mut::<3>(0).copy_from(&w.force_n);
            stacked.fixed_rows_mut::<3>(3).copy_from(&w.torque_nm);
            let jt_f = c.jacobian(&q).transpose() * stacked;
            let err = (&response + &jt_f).abs().max();
            assert!(err < 1e-12, "{file}: |τ + Jᵀw| = {err:e}");
            // With motion and gravity the wrench term simply adds.
            let (qd, qdd, g) = (
                rng.vec(n, -2.0, 2.0),
                rng.vec(n, -2.0, 2.0),
                gravity(&mut rng),
            );
            let with = c.rnea(&q, &qd, &qdd, &g, Some(&w));
            let without = c.rnea(&q, &qd, &qdd, &g, None);
            assert!(
                (with - without + jt_f).abs().max() < 1e-12,
                "{file}: superposition"
            );
        }
    }
}

#[test]
fn forward_dynamics_inverts_rnea() {
    let mut rng = Rng::new(4);
    for (file, c) in all_models() {
        let n = c.dof();
        for _ in 0..6 {
            let (q, qd, qdd) = (
                rng.vec(n, -2.5, 2.5),
                rng.vec(n, -3.0, 3.0),
                rng.vec(n, -5.0, 5.0),
            );
            let g = gravity(&mut rng);
            let w = Wrench {
                force_n: Vector3::new(1.0, -2.0, 3.0),
                torque_nm: Vector3::new(0.1, 0.2, -0.3),
            };
            let tau = c.rnea(&q, &qd, &qdd, &g, Some(&w));
            let back = c
                .forward_dynamics(&q, &qd, tau.as_slice(), &g, Some(&w))
                .unwrap();
            let err = (back - DVector::from_column_slice(&qdd)).abs().max();
            assert!(err < 1e-7, "{file}: |q̈ − FD(RNEA(q̈))| = {err:e}");
        }
    }
}

#[test]
fn kinetic_energy_is_half_qd_m_qd() {
    let mut rng = Rng::new(6);
    for (file, c) in all_models() {
        let n = c.dof();
        let (q, qd) = (rng.vec(n, -2.5, 2.5), rng.vec(n, -3.0, 3.0));
        let qdv = DVector::from_column_slice(&qd);
        let want = 0.5 * (qdv.transpose() * c.mass_matrix(&q) * &qdv)[(0, 0)];
        let got = c.kinetic_energy(&q, &qd);
        assert!(
            (got - want).abs() < 1e-12 * (1.0 + want),
            "{file}: {got} vs {want}"
        );
    }
}

#[test]
fn gravity_torques_are_the_gradient_of_potential_energy() {
    let mut rng = Rng::new(8);
    for (file, c) in all_models() {
        let n = c.dof();
        let q = rng.vec(n, -2.5, 2.5);
        let g = gravity(&mut rng);
        let tau = c.gravity_torques(&q, &g);
        for i in 0..n {
            let h = 1e-6;
            let (mut qp, mut qm) = (q.clone(), q.clone());
            qp[i] += h;
            qm[i] -= h;
            let dv = (c.potential_energy(&qp, &g) - c.potential_energy(&qm, &g)) / (2.0 * h);
            assert!(
                (dv - tau[i]).abs() < 1e-7,
                "{file} joint {i}: dV/dq {dv} vs g(q) {}",
                tau[i]
            );
        }
    }
}

#[test]
fn payload_equals_gravity_of_the_extra_mass() {
    // A point payload at the tip weighs as a wrench m g applied by the environment at the tip.
    let mut rng = Rng::new(9);
    for (file, c) in all_models() {
        let q = rng.vec(c.dof(), -2.0, 2.0);
        let g = Vector3::new(0.0, 0.0, -9.81);
        let heavy = c.with_tip_payload(0.4, Vector3::zeros(), Matrix3::zeros());
        let w = Wrench {
            force_n: g * 0.4,
            torque_nm: Vector3::zeros(),
        };
        let want = c.rnea(&q, &vec![0.0; c.dof()], &vec![0.0; c.dof()], &g, Some(&w));
        let err = (heavy.gravity_torques(&q, &g) - want).abs().max();
        assert!(err < 1e-12, "{file}: {err:e}");
    }
}

#[test]
fn scaling_every_mass_scales_every_torque() {
    let mut rng = Rng::new(10);
    for (file, c) in all_models() {
        let n = c.dof();
        let (q, qd, qdd) = (
            rng.vec(n, -2.0, 2.0),
            rng.vec(n, -2.0, 2.0),
            rng.vec(n, -2.0, 2.0),
        );
        let g = Vector3::new(0.0, 0.0, -9.81);
        let scaled = c.with_scaled_link_masses(&vec![1.3; n]);
        let want = c.rnea(&q, &qd, &qdd, &g, None) * 1.3;
        let err = (scaled.rnea(&q, &qd, &qdd, &g, None) - want).abs().max();
        assert!(err < 1e-12, "{file}: {err:e}");
    }
}
