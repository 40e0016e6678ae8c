//! [`RigidInertia`]: the mass, centre of mass and rotational inertia of one rigid body.

use crate::math::{Isometry3, Matrix3, Vector3};

/// Mass properties of a rigid body, expressed in the frame of the body that holds them (a chain
/// link's frame, unless a doc says otherwise).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidInertia {
    /// Mass, kg.
    pub mass_kg: f64,
    /// Centre of mass in the holding frame, m.
    pub com_m: Vector3,
    /// Rotational inertia about the centre of mass, axes of the holding frame, kg·m².
    pub inertia_at_com_kg_m2: Matrix3,
}

impl RigidInertia {
    /// A massless body.
    pub fn zero() -> Self {
        Self {
            mass_kg: 0.0,
            com_m: Vector3::zeros(),
            inertia_at_com_kg_m2: Matrix3::zeros(),
        }
    }

    /// The same body seen from frame `a` when it is given in frame `b` (`a_from_b` maps `b` to
    /// `a` coordinates): the centre of mass is moved and the tensor rotated, `R I Rᵀ`.
    pub fn transformed(&self, a_from_b: &Isometry3) -> Self {
        let r = a_from_b.rotation.to_rotation_matrix().into_inner();
        Self {
            mass_kg: self.mass_kg,
            com_m: a_from_b.transform_point(&self.com_m.into()).coords,
            inertia_at_com_kg_m2: r * self.inertia_at_com_kg_m2 * r.transpose(),
        }
    }

    /// The two bodies rigidly joined (both in the same frame): masses add, the centre of mass
    /// is the mass-weighted mean, and each tensor is shifted to the new centre of mass with the
    /// parallel-axis theorem. Two massless bodies keep their summed tensors at the origin.
    pub fn combined(&self, other: &Self) -> Self {
        let mass_kg = self.mass_kg + other.mass_kg;
        if mass_kg <= 0.0 {
            return Self {
                mass_kg,
                com_m: Vector3::zeros(),
                inertia_at_com_kg_m2: self.inertia_at_com_kg_m2 + other.inertia_at_com_kg_m2,
            };
        }
        let com_m = (self.com_m * self.mass_kg + other.com_m * other.mass_kg) / mass_kg;
        let shifted = |b: &Self| {
            let d = b.com_m - com_m;
            b.inertia_at_com_kg_m2
                + (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * b.mass_kg
        };
        Self {
            mass_kg,
            com_m,
            inertia_at_com_kg_m2: shifted(self) + shifted(other),
        }
    }

    /// The body with mass and inertia multiplied by `scale` (same centre of mass): a body of
    /// the same shape and a uniformly scaled density.
    pub fn scaled(&self, scale: f64) -> Self {
        Self {
            mass_kg: self.mass_kg * scale,
            com_m: self.com_m,
            inertia_at_com_kg_m2: self.inertia_at_com_kg_m2 * scale,
        }
    }

    /// Rotational inertia about the holding frame's origin (not the centre of mass), kg·m².
    pub fn inertia_at_origin_kg_m2(&self) -> Matrix3 {
        let c = self.com_m;
        self.inertia_at_com_kg_m2
            + (Matrix3::identity() * c.norm_squared() - c * c.transpose()) * self.mass_kg
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::UnitQuaternion;

    fn point(mass: f64, x: f64, y: f64, z: f64) -> RigidInertia {
        RigidInertia {
            mass_kg: mass,
            com_m: Vector3::new(x, y, z),
            inertia_at_com_kg_m2: Matrix3::zeros(),
        }
    }

    #[test]
    fn two_point_masses_make_a_dumbbell() {
        // 1 kg at x = ±0.5: CoM at 0, I = diag(0, 0.5, 0.5).
        let d = point(1.0, 0.5, 0.0, 0.0).combined(&point(1.0, -0.5, 0.0, 0.0));
        assert_eq!(d.mass_kg, 2.0);
        assert!(d.com_m.norm() < 1e-15);
        let want = Matrix3::from_diagonal(&Vector3::new(0.0, 0.5, 0.5));
        assert!((d.inertia_at_com_kg_m2 - want).norm() < 1e-15);
    }

    #[test]
    fn combining_is_independent_of_the_frame() {
        let a = RigidInertia {
            mass_kg: 0.7,
            com_m: Vector3::new(0.1, -0.2, 0.05),
            inertia_at_com_kg_m2: Matrix3::new(
                0.02, 0.001, 0.0, 0.001, 0.03, -0.002, 0.0, -0.002, 0.01,
            ),
        };
        let b = point(0.3, -0.05, 0.1, 0.2);
        let t = Isometry3::from_parts(
            Vector3::new(0.3, 0.1, -0.4).into(),
            UnitQuaternion::from_euler_angles(0.3, -1.1, 2.0),
        );
        let combined_then_moved = a.combined(&b).transformed(&t);
        let moved_then_combined = a.transformed(&t).combined(&b.transformed(&t));
        assert!((combined_then_moved.com_m - moved_then_combined.com_m).norm() < 1e-14);
        let di =
            combined_then_moved.inertia_at_com_kg_m2 - moved_then_combined.inertia_at_com_kg_m2;
        assert!(di.norm() < 1e-14);
    }

    #[test]
    fn inertia_at_origin_matches_the_parallel_axis_theorem() {
        let p = point(2.0, 0.0, 0.0, 0.3);
        let i = p.inertia_at_origin_kg_m2();
        assert!((i[(0, 0)] - 0.18).abs() < 1e-15 && (i[(2, 2)]).abs() < 1e-15);
    }
}
