//! The geometry that touches or sweeps the workspace: a rigid set of primitive shapes (the end
//! effector's collision elements, a held object) fixed in one body frame.
//!
//! Shapes are handed to parry in centimetres. parry 0.31.1's f32 GJK misjudges centimetre-sized
//! convex pairs given in metres: of 5000 random poses of a 12 mm × 30 mm cylinder near a 1 cm cell,
//! 180 (3.6 %) were reported intersecting while more than 1.5 mm apart (checked against a dense
//! point sampling), and none at centimetre scale (the measurement that chose this; box–box and
//! ball tests were exact at both scales). A uniform change of units leaves every test's answer
//! the same in exact arithmetic.

use copre_robot::Geometry;
use copre_robot::math::{Isometry3, Vector3};
use parry3d::bounding_volume::{Aabb, BoundingVolume};
use parry3d::math::{Pose, Rotation, Vector};
use parry3d::shape::{Shape, SharedShape};

use crate::{Error, Result};

/// parry units per metre: every shape and pose goes to parry in centimetres.
pub(crate) const PARRY_PER_M: f64 = 100.0;

/// Converts an f64 pose in metres to parry's f32 pose in centimetres.
pub(crate) fn to_parry_pose(iso: &Isometry3) -> Pose {
    let t = iso.translation.vector * PARRY_PER_M;
    let q = iso.rotation.quaternion();
    Pose::from_parts(
        Vector::new(t.x as f32, t.y as f32, t.z as f32),
        Rotation::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32).normalize(),
    )
}

/// A point in metres as parry's f32 vector in centimetres.
pub(crate) fn to_parry_point(p_m: &Vector3) -> Vector {
    let p = p_m * PARRY_PER_M;
    Vector::new(p.x as f32, p.y as f32, p.z as f32)
}

/// A parry box (centimetres) as metres: `(mins, maxs)`.
pub(crate) fn aabb_in_m(aabb: &Aabb) -> (Vector3, Vector3) {
    let m = |v: Vector| Vector3::new(f64::from(v.x), f64::from(v.y), f64::from(v.z)) / PARRY_PER_M;
    (m(aabb.mins), m(aabb.maxs))
}

/// A convex primitive shape, sizes in metres. Cylinders and capsules lie along their own z axis
/// and are centred on their origin, as in URDF.
#[derive(Clone, Debug, PartialEq)]
pub enum Primitive {
    /// A box.
    Cuboid {
        /// Half edge lengths along x, y, z, m.
        half_extents_m: Vector3,
    },
    /// A sphere.
    Ball {
        /// Radius, m.
        radius_m: f64,
    },
    /// A cylinder along z.
    Cylinder {
        /// Half its length along z, m.
        half_height_m: f64,
        /// Radius, m.
        radius_m: f64,
    },
    /// A capsule along z: a cylinder of length `2·half_height_m` capped by two hemispheres.
    Capsule {
        /// Half the length of the cylindrical part, m.
        half_height_m: f64,
        /// Radius, m.
        radius_m: f64,
    },
    /// The convex hull of points (m, shape frame).
    ConvexHull {
        /// The points; at least four, not all in one plane.
        points_m: Vec<Vector3>,
    },
}

impl Primitive {
    /// The primitive of a URDF collision geometry; `None` for meshes (copre loads none) and for
    /// geometries this version does not know.
    pub fn from_geometry(geometry: &Geometry) -> Option<Primitive> {
        match geometry {
            Geometry::Box { size_m } => Some(Primitive::Cuboid {
                half_extents_m: size_m / 2.0,
            }),
            Geometry::Cylinder { radius_m, length_m } => Some(Primitive::Cylinder {
                half_height_m: length_m / 2.0,
                radius_m: *radius_m,
            }),
            Geometry::Capsule { radius_m, length_m } => Some(Primitive::Capsule {
                half_height_m: length_m / 2.0,
                radius_m: *radius_m,
            }),
            Geometry::Sphere { radius_m } => Some(Primitive::Ball {
                radius_m: *radius_m,
            }),
            _ => None,
        }
    }

    /// The parry shape in centimetres and the pose of parry's shape in this primitive's frame.
    fn to_parry(&self) -> Result<(SharedShape, Pose)> {
        let s = PARRY_PER_M;
        let check = |v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok((v * s) as f32)
            } else {
                Err(Error::InvalidShape {
                    reason: "sizes must be finite and >= 0",
                })
            }
        };
        Ok(match self {
            Primitive::Cuboid { half_extents_m: h } => (
                SharedShape::cuboid(check(h.x)?, check(h.y)?, check(h.z)?),
                Pose::IDENTITY,
            ),
            Primitive::Ball { radius_m } => (SharedShape::ball(check(*radius_m)?), Pose::IDENTITY),
            Primitive::Cylinder {
                half_height_m,
                radius_m,
            } => (
                SharedShape::cylinder(check(*half_height_m)?, check(*radius_m)?),
                // parry's cylinder lies along y; +90° about x takes y onto z.
                Pose::from_rotation(Rotation::from_rotation_x(std::f32::consts::FRAC_PI_2)),
            ),
            Primitive::Capsule {
                half_height_m,
                radius_m,
            } => (
                SharedShape::capsule_z(check(*half_height_m)?, check(*radius_m)?),
                Pose::IDENTITY,
            ),
            Primitive::ConvexHull { points_m } => {
                if !points_m.iter().all(|p| p.iter().all(|v| v.is_finite())) {
                    return Err(Error::InvalidShape {
                        reason: "hull points must be finite",
                    });
                }
                if !spans_volume(points_m) {
                    return Err(Error::InvalidShape {
                        reason: "the hull points span no volume",
                    });
                }
                let pts: Vec<Vector> = points_m.iter().map(to_parry_point).collect();
                let hull = SharedShape::convex_hull(&pts).ok_or(Error::InvalidShape {
                    reason: "the hull points span no volume",
                })?;
                (hull, Pose::IDENTITY)
            }
        })
    }
}

/// Whether points spread in all three directions: the smallest eigenvalue of their covariance
/// exceeds (1 µm)².
fn spans_volume(points_m: &[Vector3]) -> bool {
    if points_m.len() < 4 {
        return false;
    }
    let mean = points_m.iter().sum::<Vector3>() / points_m.len() as f64;
    let cov = points_m
        .iter()
        .map(|p| (p - mean) * (p - mean).transpose())
        .sum::<copre_robot::math::Matrix3>()
        / points_m.len() as f64;
    cov.symmetric_eigenvalues().min() > 1e-12
}

/// One shape of a [`RigidGeometry`] and where it sits in the body frame.
#[derive(Clone)]
struct Part {
    primitive: Primitive,
    body_from_shape: Isometry3,
    parry: SharedShape,
    /// `body_from_parry` in centimetres.
    body_from_parry: Pose,
}

/// A rigid body's collision geometry: primitive shapes fixed in one body frame. Poses passed to
/// the belief are `world_from_body`, metres.
#[derive(Clone, Default)]
pub struct RigidGeometry {
    parts: Vec<Part>,
}

impl std::fmt::Debug for RigidGeometry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list()
            .entries(
                self.parts
                    .iter()
                    .map(|p| (&p.primitive, &p.body_from_shape)),
            )
            .finish()
    }
}

impl RigidGeometry {
    /// A geometry with no shapes yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// A box of half extents `half_extents_m` (m) centred on the body origin.
    ///
    /// # Errors
    /// [`Error::InvalidShape`] for a negative or non-finite size.
    pub fn cuboid(half_extents_m: &Vector3) -> Result<Self> {
        Self::new().with(
            Primitive::Cuboid {
                half_extents_m: *half_extents_m,
            },
            &Isometry3::identity(),
        )
    }

    /// A sphere of radius `radius_m` (m) centred on the body origin.
    ///
    /// # Errors
    /// [`Error::InvalidShape`] for a negative or non-finite radius.
    pub fn ball(radius_m: f64) -> Result<Self> {
        Self::new().with(Primitive::Ball { radius_m }, &Isometry3::identity())
    }

    /// Adds a primitive placed at `body_from_shape`.
    ///
    /// # Errors
    /// As [`RigidGeometry::push`].
    pub fn with(mut self, primitive: Primitive, body_from_shape: &Isometry3) -> Result<Self> {
        self.push(primitive, body_from_shape)?;
        Ok(self)
    }

    /// Adds a primitive placed at `body_from_shape`.
    ///
    /// # Errors
    /// [`Error::InvalidShape`] for a negative or non-finite size or a flat hull;
    /// [`Error::NotFinite`] for a non-finite pose.
    pub fn push(&mut self, primitive: Primitive, body_from_shape: &Isometry3) -> Result<()> {
        crate::overlap::check_pose(body_from_shape, "body_from_shape")?;
        let (parry, shape_from_parry) = primitive.to_parry()?;
        self.parts.push(Part {
            body_from_parry: to_parry_pose(body_from_shape) * shape_from_parry,
            parry,
            primitive,
            body_from_shape: *body_from_shape,
        });
        Ok(())
    }

    /// Adds every shape of `other`, whose body frame sits at `self_from_other` in this one (a held
    /// object in the gripper, for example).
    ///
    /// # Errors
    /// [`Error::NotFinite`] for a non-finite pose.
    pub fn with_geometry(
        mut self,
        other: &RigidGeometry,
        self_from_other: &Isometry3,
    ) -> Result<Self> {
        for part in &other.parts {
            self.push(
                part.primitive.clone(),
                &(self_from_other * part.body_from_shape),
            )?;
        }
        Ok(self)
    }

    /// The collision elements of a chain body (for example the last link's `collisions()`), each
    /// at its `body_from_shape`. Returns the geometry and how many elements were skipped (meshes,
    /// which copre does not load).
    ///
    /// # Errors
    /// As [`RigidGeometry::push`].
    pub fn from_collision_shapes(shapes: &[copre_robot::CollisionShape]) -> Result<(Self, usize)> {
        let mut g = Self::new();
        let mut skipped = 0;
        for s in shapes {
            match Primitive::from_geometry(&s.geometry) {
                Some(p) => g.push(p, &s.body_from_shape)?,
                None => skipped += 1,
            }
        }
        Ok((g, skipped))
    }

    /// Number of shapes.
    pub fn len(&self) -> usize {
        self.parts.len()
    }

    /// Whether there are no shapes.
    pub fn is_empty(&self) -> bool {
        self.parts.is_empty()
    }

    /// Each primitive with its `body_from_shape` (for display).
    pub fn parts(&self) -> impl Iterator<Item = (&Primitive, &Isometry3)> + '_ {
        self.parts
            .iter()
            .map(|p| (&p.primitive, &p.body_from_shape))
    }

    /// Each parry shape with its `world_from_shape` (centimetres) when the body is at
    /// `world_from_body` (parry pose, centimetres).
    pub(crate) fn placed(
        &self,
        world_from_body: &Pose,
    ) -> impl Iterator<Item = (&dyn Shape, Pose)> + '_ {
        let w = *world_from_body;
        self.parts
            .iter()
            .map(move |p| (p.parry.as_ref(), w * p.body_from_parry))
    }

    /// The largest distance from the body origin to any point of the geometry, m (from the
    /// shapes' bounding boxes, so an upper bound). Bounds how far a point moves under a rotation.
    pub fn bounding_radius_m(&self) -> f64 {
        self.parts
            .iter()
            .map(|p| {
                let a = p.parry.compute_aabb(&p.body_from_parry);
                let far = a.mins.abs().max(a.maxs.abs());
                f64::from(far.length()) / PARRY_PER_M
            })
            .fold(0.0, f64::max)
    }

    /// The world bounding box (parry, centimetres) of the whole geometry at `world_from_body`
    /// (parry, centimetres), or `None` when empty.
    pub(crate) fn world_aabb(&self, world_from_body: &Pose) -> Option<Aabb> {
        self.placed(world_from_body)
            .map(|(s, p)| s.compute_aabb(&p))
            .reduce(|a, b| a.merged(&b))
    }

    /// The world bounding box `(min, max)` of the geometry at `world_from_body`, m, or `None` when
    /// empty.
    pub fn aabb_m(&self, world_from_body: &Isometry3) -> Option<(Vector3, Vector3)> {
        self.world_aabb(&to_parry_pose(world_from_body))
            .map(|a| aabb_in_m(&a))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use copre_robot::CollisionShape;

    #[test]
    fn pose_conversion_maps_points_like_nalgebra_in_centimetres() {
        let iso = Isometry3::new(Vector3::new(0.1, -0.2, 0.3), Vector3::new(0.4, -0.5, 0.6));
        let p = to_parry_pose(&iso);
        let x = Vector3::new(0.05, 0.07, -0.02);
        let want = (iso * nalgebra::Point3::from(x)).coords * PARRY_PER_M;
        let got = p.transform_point(to_parry_point(&x));
        for a in 0..3 {
            assert!(
                (f64::from(got[a]) - want[a]).abs() < 1e-4,
                "{got:?} {want:?}"
            );
        }
    }

    #[test]
    fn cylinders_lie_along_z() {
        let g = RigidGeometry::new()
            .with(
                Primitive::Cylinder {
                    half_height_m: 0.1,
                    radius_m: 0.01,
                },
                &Isometry3::identity(),
            )
            .unwrap();
        let (lo, hi) = g.aabb_m(&Isometry3::identity()).unwrap();
        assert!(
            (hi.z - 0.1).abs() < 1e-6 && (lo.z + 0.1).abs() < 1e-6,
            "{lo} {hi}"
        );
        assert!(
            (hi.x - 0.01).abs() < 1e-6 && (hi.y - 0.01).abs() < 1e-6,
            "{hi}"
        );
    }

    #[test]
    fn collision_shapes_skip_meshes_and_bound_the_radius() {
        let shapes = vec![
            CollisionShape {
                source_link: "a".into(),
                body_from_shape: Isometry3::translation(0.1, 0.0, 0.0),
                geometry: Geometry::Sphere { radius_m: 0.02 },
            },
            CollisionShape {
                source_link: "a".into(),
                body_from_shape: Isometry3::identity(),
                geometry: Geometry::Mesh {
                    filename: "x.stl".into(),
                    scale: Vector3::new(1.0, 1.0, 1.0),
                },
            },
        ];
        let (g, skipped) = RigidGeometry::from_collision_shapes(&shapes).unwrap();
        assert_eq!((g.len(), skipped), (1, 1));
        let r = g.bounding_radius_m();
        assert!((0.12 - 1e-6..0.13).contains(&r), "{r}");
    }

    #[test]
    fn bad_shapes_are_refused() {
        assert!(matches!(
            RigidGeometry::ball(-0.1),
            Err(Error::InvalidShape { .. })
        ));
        let flat = Primitive::ConvexHull {
            points_m: vec![Vector3::zeros(), Vector3::x(), Vector3::y()],
        };
        assert!(
            RigidGeometry::new()
                .with(flat, &Isometry3::identity())
                .is_err()
        );
        let tetra = Primitive::ConvexHull {
            points_m: vec![Vector3::zeros(), Vector3::x(), Vector3::y(), Vector3::z()],
        };
        assert!(
            RigidGeometry::new()
                .with(tetra, &Isometry3::identity())
                .is_ok()
        );
    }
}
