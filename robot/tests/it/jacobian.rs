//! Jacobians against central finite differences of forward kinematics, on every bundled model.

use crate::common::{Rng, all_models};
use copre_robot::Chain;
use copre_robot::math::{Isometry3, Matrix6xX, Vector3};

/// Central differences of the pose of the point `p_in_tip`: linear rows from its position,
/// angular rows from the rotation `R(q + h e_i) R(q − h e_i)ᵀ` as a rotation vector.
fn numeric_jacobian(c: &Chain, q: &[f64], p_in_tip: &Vector3) -> Matrix6xX {
    let h = 1e-6;
    let mut jac = Matrix6xX::zeros(c.dof());
    let point = |t: &Isometry3| t.transform_point(&(*p_in_tip).into()).coords;
    for i in 0..c.dof() {
        let (mut qp, mut qm) = (q.to_vec(), q.to_vec());
        qp[i] += h;
        qm[i] -= h;
        let (tp, tm) = (c.tool_pose(&qp), c.tool_pose(&qm));
        let v = (point(&tp) - point(&tm)) / (2.0 * h);
        let w = (tp.rotation * tm.rotation.inverse()).scaled_axis() / (2.0 * h);
        jac.fixed_view_mut::<3, 1>(0, i).copy_from(&v);
        jac.fixed_view_mut::<3, 1>(3, i).copy_from(&w);
    }
    jac
}

#[test]
fn jacobian_matches_finite_differences() {
    let mut rng = Rng::new(7);
    let mut worst = 0.0_f64;
    for (file, c) in all_models() {
        for _ in 0..8 {
            let q = rng.vec(c.dof(), -2.5, 2.5);
            let err = (c.jacobian(&q) - numeric_jacobian(&c, &q, &Vector3::zeros()))
                .abs()
                .max();
            assert!(err <= 1e-6, "{file} q={q:?}: |J − J_fd|max = {err:e}");
            worst = worst.max(err);
        }
    }
    eprintln!("worst |J − J_fd| = {worst:e}");
}

#[test]
fn jacobian_at_a_tool_point_matches_finite_differences() {
    let mut rng = Rng::new(11);
    for (file, c) in all_models() {
        for _ in 0..4 {
            let q = rng.vec(c.dof(), -2.0, 2.0);
            let p = Vector3::new(
                rng.uniform(-0.1, 0.1),
                rng.uniform(-0.1, 0.1),
                rng.uniform(-0.1, 0.1),
            );
            let err = (c.jacobian_at(&q, &p) - numeric_jacobian(&c, &q, &p))
                .abs()
                .max();
            assert!(err <= 1e-6, "{file}: |J − J_fd|max = {err:e} at p = {p:?}");
        }
    }
}

#[test]
fn translational_jacobian_is_the_top_rows() {
    let mut rng = Rng::new(3);
    for (_, c) in all_models() {
        let q = rng.vec(c.dof(), -1.0, 1.0);
        let j = c.jacobian(&q);
        assert_eq!(
            c.jacobian_translational(&q),
            j.fixed_rows::<3>(0).into_owned()
        );
    }
}

#[test]
fn tool_pose_is_the_last_link_pose_times_the_tip_offset() {
    let mut rng = Rng::new(5);
    for (_, c) in all_models() {
        let q = rng.vec(c.dof(), -1.0, 1.0);
        let poses = c.link_poses(&q);
        let want = poses[c.dof() - 1] * c.last_link_from_tip();
        let got = c.tool_pose(&q);
        assert!((want.to_homogeneous() - got.to_homogeneous()).norm() < 1e-12);
    }
}
