//! Forward kinematics and Jacobians of a [`Chain`].
//!
//! Every pose is `base_from_x`: it maps coordinates in frame `x` to the chain's base frame.
//! Jacobians are geometric, expressed in the base frame, rows `[linear; angular]`, so that
//! `[v; ω] = J q̇` for the velocity of the reference point and the angular velocity of the tip.

use crate::chain::{Chain, ChainJoint, MAX_DOF};
use crate::math::{Isometry3, Matrix3, Matrix3xX, Matrix6xX, UnitQuaternion, Vector3};

/// A rigid transform as a rotation matrix and a translation, `a_from_b`: `x_a = r x_b + p`.
/// The hot paths use it instead of [`Isometry3`] (no quaternion products).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Frame {
    pub r: Matrix3,
    pub p: Vector3,
}

impl Frame {
    pub const IDENTITY: Frame = Frame {
        r: Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
        p: Vector3::new(0.0, 0.0, 0.0),
    };

    pub fn from_isometry(iso: &Isometry3) -> Self {
        Self {
            r: iso.rotation.to_rotation_matrix().into_inner(),
            p: iso.translation.vector,
        }
    }

    pub fn to_isometry(self) -> Isometry3 {
        let rot = nalgebra::Rotation3::from_matrix_unchecked(self.r);
        Isometry3::from_parts(self.p.into(), UnitQuaternion::from_rotation_matrix(&rot))
    }

    /// `self * other`: (a_from_b) · (b_from_c) = a_from_c.
    #[inline]
    pub fn then(&self, other: &Frame) -> Frame {
        Frame {
            r: self.r * other.r,
            p: self.r * other.p + self.p,
        }
    }

    #[inline]
    pub fn point(&self, x: &Vector3) -> Vector3 {
        self.r * x + self.p
    }
}

/// Reads entry `i` of a joint vector; a missing entry reads as 0 (see the chain's length policy).
#[inline]
pub(crate) fn at(x: &[f64], i: usize) -> f64 {
    x.get(i).copied().unwrap_or(0.0)
}

impl ChainJoint {
    /// `parent_from_link` at joint position `q`: the fixed origin, then the rotation about the
    /// axis (Rodrigues' formula).
    #[inline]
    pub(crate) fn frame_at(&self, q: f64) -> Frame {
        let a = self.axis.into_inner();
        let (s, c) = q.sin_cos();
        let k = 1.0 - c;
        let rot = Matrix3::new(
            c + k * a.x * a.x,
            k * a.x * a.y - s * a.z,
            k * a.x * a.z + s * a.y,
            k * a.x * a.y + s * a.z,
            c + k * a.y * a.y,
            k * a.y * a.z - s * a.x,
            k * a.x * a.z - s * a.y,
            k * a.y * a.z + s * a.x,
            c + k * a.z * a.z,
        );
        Frame {
            r: self.origin.r * rot,
            p: self.origin.p,
        }
    }
}

impl Chain {
    /// Fills `out[i]` with `base_from_link_i` for every moving body; returns the number filled.
    pub(crate) fn link_frames(&self, q: &[f64], out: &mut [Frame; MAX_DOF]) -> usize {
        debug_assert_eq!(q.len(), self.dof(), "q has the wrong length");
        let mut base_from = Frame::IDENTITY;
        for (i, joint) in self.joints.iter().enumerate() {
            base_from = base_from.then(&joint.frame_at(at(q, i)));
            out[i] = base_from;
        }
        self.dof()
    }

    /// `base_from_tip` as a frame, together with the link frames.
    fn tip_frame(&self, q: &[f64], frames: &mut [Frame; MAX_DOF]) -> Frame {
        let n = self.link_frames(q, frames);
        let last = if n == 0 {
            Frame::IDENTITY
        } else {
            frames[n - 1]
        };
        last.then(&self.last_from_tip_frame)
    }

    /// `base_from_link` of every moving body at joint positions `q` (rad).
    pub fn link_poses(&self, q: &[f64]) -> Vec<Isometry3> {
        let mut frames = [Frame::IDENTITY; MAX_DOF];
        let n = self.link_frames(q, &mut frames);
        frames[..n].iter().map(|f| f.to_isometry()).collect()
    }

    /// `base_from_tip`: the pose of the tip frame at joint positions `q` (rad).
    pub fn tool_pose(&self, q: &[f64]) -> Isometry3 {
        let mut frames = [Frame::IDENTITY; MAX_DOF];
        self.tip_frame(q, &mut frames).to_isometry()
    }

    /// The geometric Jacobian of the tip origin, base frame, rows `[linear; angular]`.
    pub fn jacobian(&self, q: &[f64]) -> Matrix6xX {
        self.jacobian_at(q, &Vector3::zeros())
    }

    /// The 3×d translational Jacobian of the tip origin, base frame.
    pub fn jacobian_translational(&self, q: &[f64]) -> Matrix3xX {
        self.jacobian_at(q, &Vector3::zeros())
            .fixed_rows::<3>(0)
            .into_owned()
    }

    /// The geometric Jacobian at a point fixed in the tip frame (`p_in_tip`, m), base frame,
    /// rows `[linear; angular]`.
    pub fn jacobian_at(&self, q: &[f64], p_in_tip: &Vector3) -> Matrix6xX {
        let mut frames = [Frame::IDENTITY; MAX_DOF];
        let tip = self.tip_frame(q, &mut frames);
        let p = tip.point(p_in_tip);
        let mut jac = Matrix6xX::zeros(self.dof());
        for (i, joint) in self.joints.iter().enumerate() {
            let z = frames[i].r * joint.axis.into_inner();
            let v = z.cross(&(p - frames[i].p));
            jac.fixed_view_mut::<3, 1>(0, i).copy_from(&v);
            jac.fixed_view_mut::<3, 1>(3, i).copy_from(&z);
        }
        jac
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PLANAR: &str = r#"<robot name="planar">
      <link name="base"/><link name="a"/><link name="b"/><link name="tool"/>
      <joint name="j1" type="continuous"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/></joint>
      <joint name="j2" type="continuous"><origin xyz="1 0 0"/><parent link="a"/><child link="b"/><axis xyz="0 0 1"/></joint>
      <joint name="t" type="fixed"><origin xyz="0.5 0 0"/><parent link="b"/><child link="tool"/></joint>
    </robot>"#;

    /// Massless on purpose (kinematics only), so the physical checks are off.
    fn planar() -> Chain {
        let options = crate::ChainOptions::default().with_allow_nonphysical(true);
        Chain::from_urdf_str_with(PLANAR, "<string>", None, None, options).unwrap()
    }

    #[test]
    fn planar_two_link_forward_kinematics() {
        let c = planar();
        let (q1, q2) = (0.3_f64, -0.8_f64);
        let p = c.tool_pose(&[q1, q2]).translation.vector;
        let want = Vector3::new(
            q1.cos() + 0.5 * (q1 + q2).cos(),
            q1.sin() + 0.5 * (q1 + q2).sin(),
            0.0,
        );
        assert!((p - want).norm() < 1e-14);
        let poses = c.link_poses(&[q1, q2]);
        assert!(
            (poses[1].translation.vector - Vector3::new(q1.cos(), q1.sin(), 0.0)).norm() < 1e-14
        );
    }

    #[test]
    fn planar_two_link_jacobian() {
        let c = planar();
        let (q1, q2) = (0.3_f64, -0.8_f64);
        let j = c.jacobian(&[q1, q2]);
        let s12 = (q1 + q2).sin();
        let c12 = (q1 + q2).cos();
        assert!((j[(0, 0)] - (-q1.sin() - 0.5 * s12)).abs() < 1e-14);
        assert!((j[(1, 0)] - (q1.cos() + 0.5 * c12)).abs() < 1e-14);
        assert!((j[(0, 1)] - (-0.5 * s12)).abs() < 1e-14);
        assert!((j[(5, 0)] - 1.0).abs() < 1e-15 && (j[(5, 1)] - 1.0).abs() < 1e-15);
        assert_eq!(
            c.jacobian_translational(&[q1, q2]),
            j.fixed_rows::<3>(0).into_owned()
        );
    }

    #[test]
    fn rodrigues_matches_nalgebra() {
        let c = planar();
        let q = 1.234;
        let f = c.joints()[1].frame_at(q);
        let want = c.joints()[1].parent_from_joint()
            * UnitQuaternion::from_axis_angle(c.joints()[1].axis(), q);
        assert!((f.to_isometry().to_homogeneous() - want.to_homogeneous()).norm() < 1e-14);
    }

    #[test]
    fn short_q_reads_missing_entries_as_zero_in_release() {
        if cfg!(debug_assertions) {
            return; // debug builds assert on the length instead
        }
        let c = planar();
        let p = c.tool_pose(&[0.0]).translation.vector;
        assert!((p - Vector3::new(1.5, 0.0, 0.0)).norm() < 1e-15);
    }
}
