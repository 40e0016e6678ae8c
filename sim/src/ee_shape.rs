//! The contact geometry of each robot's end effector: what touches the book when the arm pushes.
//!
//! The shape's own frame has x along the pushing direction (the contact face's outward normal)
//! and z up while pushing; [`EeShape::tip_from_shape`] places it in the arm's tip frame. Both
//! shapes are rounded boxes with a flat front face, so a push on a stack's side has no downward
//! component (a round tip touching a thin book's top edge would press it into the table and raise
//! its friction). The ARX pushes with the side of its closed fingers, pointing straight down; the
//! G1 pushes with the fingertip end of its hand, pointing forward, thumb up.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use parry3d::shape::SharedShape;

use crate::RobotKind;

/// A rounded-box contact shape in the end-effector frame, with its friction coefficient.
#[derive(Clone, Debug, PartialEq)]
pub struct EeShape {
    /// Name for reports.
    pub name: &'static str,
    /// Half extents of the inner box, m (the border adds `border_radius_m` on every side).
    pub half_extents_m: [f64; 3],
    /// Rounding radius of the edges, m.
    pub border_radius_m: f64,
    /// Friction coefficient of its surface (combined with a stack's by the stack's `Multiply`
    /// rule, so the pair coefficient is the product). Kept low on purpose: a side contact with
    /// friction makes the stack's support statically indeterminate, and rapier's Gauss–Seidel
    /// solve then lets the finger carry up to `μ_pair·F_n` of the stack's weight, lowering the
    /// push it needs (measured: −15 % with a pair coefficient of 0.3, −1 to −3 % with ≈0.05).
    pub friction: f64,
    /// Pose of the shape in the arm's tip frame (the URDF tip link: `eef_link`,
    /// `right_rubber_hand`), where the URDF's collision geometry of the fingers or hand is.
    pub tip_from_shape: Isometry3<f64>,
}

/// A rotation from the shape's axes written in the tip frame.
fn axes(x: Vector3<f64>, y: Vector3<f64>, z: Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(Matrix3::from_columns(
        &[x, y, z],
    )))
}

impl EeShape {
    /// The end-effector contact shape of `robot`:
    /// - ARX L5: the closed parallel gripper's fingertips, 30 mm along the push, 50 mm wide, 60 mm
    ///   tall.
    /// - G1: the rubber hand (0.170 kg), the URDF's 100 × 30 × 70 mm box; it pushes with its
    ///   fingertip end (a 30 × 70 mm face), the hand pointing forward with the thumb up.
    ///
    /// Both get a surface coefficient of 0.1 (pair ≈ 0.04–0.06 with a stack; see `friction`).
    ///
    /// Placement in the tip frame (from the URDF collision geometry): ARX: the jaws span
    /// `eef_link` x from −0.055 to +0.005 (link6 x 0.10–0.16) and are 30 mm thick along link6 z,
    /// so the shape's centre is at x = −0.025, its up axis is −x (fingers pointing down) and its
    /// pushing axis is +z. G1: the hand box spans `right_rubber_hand` x 0.005–0.105, y ±0.015
    /// and z ±0.035 about (0.055, 0.003, 0); the shape is that box with the tip's axes (x along
    /// the fingers, the pushing direction; z across the hand, up when the thumb is up).
    pub fn of(robot: RobotKind) -> Self {
        match robot {
            RobotKind::Arx => Self {
                name: "arx-gripper-fingertips",
                half_extents_m: [0.013, 0.023, 0.028],
                border_radius_m: 0.002,
                friction: 0.1,
                tip_from_shape: Isometry3::from_parts(
                    Translation3::new(-0.025, 0.0, 0.0),
                    axes(Vector3::z(), Vector3::y(), -Vector3::x()),
                ),
            },
            RobotKind::G1 => Self {
                name: "g1-rubber-hand",
                half_extents_m: [0.045, 0.010, 0.030],
                border_radius_m: 0.005,
                friction: 0.1,
                tip_from_shape: Isometry3::from_parts(
                    Translation3::new(0.055, 0.003, 0.0),
                    UnitQuaternion::identity(),
                ),
            },
        }
    }

    /// The lowest point of the shape at `world_from_shape`, world z, m.
    pub fn lowest_z_m(&self, world_from_shape: &Isometry3<f64>) -> f64 {
        let r = world_from_shape.rotation.to_rotation_matrix();
        let m = r.matrix();
        let h = self.half_extents_m;
        world_from_shape.translation.z
            - (m[(2, 0)].abs() * h[0] + m[(2, 1)].abs() * h[1] + m[(2, 2)].abs() * h[2])
            - self.border_radius_m
    }

    /// The shape's furthest extent along the world direction `dir` (unit), m: `max p·dir` over
    /// the shape at `world_from_shape` (its support function).
    pub fn support_m(&self, world_from_shape: &Isometry3<f64>, dir: &Vector3<f64>) -> f64 {
        let local = world_from_shape.rotation.inverse() * dir;
        let h = self.half_extents_m;
        world_from_shape.translation.vector.dot(dir)
            + local.x.abs() * h[0]
            + local.y.abs() * h[1]
            + local.z.abs() * h[2]
            + self.border_radius_m * dir.norm()
    }

    /// Outer half extents (inner box plus border), m.
    pub fn outer_half_extents_m(&self) -> [f64; 3] {
        self.half_extents_m.map(|h| h + self.border_radius_m)
    }

    /// The collision shape (parry round cuboid) in the end-effector frame.
    pub fn shared_shape(&self) -> SharedShape {
        let [hx, hy, hz] = self.half_extents_m;
        SharedShape::round_cuboid(hx as f32, hy as f32, hz as f32, self.border_radius_m as f32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use parry3d::math::Pose;

    #[test]
    fn placement_is_a_proper_rotation_and_support_matches_the_aabb() {
        for robot in [RobotKind::Arx, RobotKind::G1] {
            let ee = EeShape::of(robot);
            let r = ee.tip_from_shape.rotation.to_rotation_matrix();
            assert!((r.matrix().determinant() - 1.0).abs() < 1e-12);
            // ARX: the shape's up axis is the tip's −x (fingers pointing along tip x); G1: the
            // shape pushes along the tip's x (the fingers).
            match robot {
                RobotKind::Arx => assert!((r * Vector3::z() + Vector3::x()).norm() < 1e-12),
                RobotKind::G1 => assert!((r * Vector3::x() - Vector3::x()).norm() < 1e-12),
            }
            let pose = Isometry3::new(Vector3::new(0.1, 0.2, 0.3), Vector3::new(0.2, -0.4, 0.9));
            let aabb = ee.shared_shape().compute_aabb(&crate::to_pose(&pose));
            let top = ee.support_m(&pose, &Vector3::z());
            let low = ee.lowest_z_m(&pose);
            assert!(
                (top - f64::from(aabb.maxs.z)).abs() < 1e-5,
                "{top} {:?}",
                aabb.maxs
            );
            assert!(
                (low - f64::from(aabb.mins.z)).abs() < 1e-5,
                "{low} {:?}",
                aabb.mins
            );
        }
    }

    #[test]
    fn shape_bounds_match_the_outer_extents() {
        for robot in [RobotKind::Arx, RobotKind::G1] {
            let ee = EeShape::of(robot);
            let aabb = ee.shared_shape().compute_aabb(&Pose::IDENTITY);
            let outer = ee.outer_half_extents_m();
            let maxs = [aabb.maxs.x, aabb.maxs.y, aabb.maxs.z];
            for (i, (m, o)) in maxs.iter().zip(outer).enumerate() {
                assert!((f64::from(*m) - o).abs() < 1e-6, "{robot:?} axis {i}");
            }
        }
    }
}
