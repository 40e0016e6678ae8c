//! Collision shapes carried from the URDF `<collision>` elements, for the simulator and viewer.

use crate::math::{Isometry3, Vector3};

/// The shape of one collision element, in the URDF's conventions: cylinders and capsules lie
/// along their own z axis and are centred on their origin.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum Geometry {
    /// A box with full edge lengths along x, y, z, m.
    Box {
        /// Full edge lengths, m.
        size_m: Vector3,
    },
    /// A cylinder along z.
    Cylinder {
        /// Radius, m.
        radius_m: f64,
        /// Full length along z, m.
        length_m: f64,
    },
    /// A capsule along z: a cylinder of `length_m` capped by two hemispheres.
    Capsule {
        /// Radius, m.
        radius_m: f64,
        /// Length of the cylindrical part along z, m.
        length_m: f64,
    },
    /// A sphere.
    Sphere {
        /// Radius, m.
        radius_m: f64,
    },
    /// A mesh file, as the URDF names it (copre does not load meshes; consumers may skip these).
    Mesh {
        /// The file name or package URI, as written in the URDF.
        filename: String,
        /// Scale along x, y, z.
        scale: Vector3,
    },
}

/// One collision element of a chain body, placed in the body's frame.
#[derive(Clone, Debug, PartialEq)]
pub struct CollisionShape {
    /// The URDF link the element was declared in (a fixed child merged into the body keeps its
    /// own name here).
    pub source_link: String,
    /// Pose of the shape in the frame of the chain body that carries it.
    pub body_from_shape: Isometry3,
    /// The shape.
    pub geometry: Geometry,
}

impl CollisionShape {
    /// The same element seen from another frame: `a_from_body` maps the current holder's
    /// coordinates to the new one's.
    pub fn transformed(&self, a_from_body: &Isometry3) -> Self {
        Self {
            source_link: self.source_link.clone(),
            body_from_shape: a_from_body * self.body_from_shape,
            geometry: self.geometry.clone(),
        }
    }
}

impl Geometry {
    /// Builds the shape from a URDF geometry element, refusing negative or non-finite sizes.
    pub(crate) fn from_urdf(g: &urdf_rs::Geometry) -> Result<Self, String> {
        let check = |name: &str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(v)
            } else {
                Err(format!("collision {name} = {v} must be finite and >= 0"))
            }
        };
        Ok(match g {
            urdf_rs::Geometry::Box { size } => Self::Box {
                size_m: Vector3::new(
                    check("size", size[0])?,
                    check("size", size[1])?,
                    check("size", size[2])?,
                ),
            },
            urdf_rs::Geometry::Cylinder { radius, length } => Self::Cylinder {
                radius_m: check("radius", *radius)?,
                length_m: check("length", *length)?,
            },
            urdf_rs::Geometry::Capsule { radius, length } => Self::Capsule {
                radius_m: check("radius", *radius)?,
                length_m: check("length", *length)?,
            },
            urdf_rs::Geometry::Sphere { radius } => Self::Sphere {
                radius_m: check("radius", *radius)?,
            },
            urdf_rs::Geometry::Mesh { filename, scale } => {
                let s = scale.map(|s| s.0).unwrap_or([1.0; 3]);
                Self::Mesh {
                    filename: filename.clone(),
                    scale: Vector3::new(s[0], s[1], s[2]),
                }
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_negative_sizes() {
        let g = urdf_rs::Geometry::Sphere { radius: -1.0 };
        assert!(Geometry::from_urdf(&g).is_err());
        let g = urdf_rs::Geometry::Cylinder {
            radius: 0.1,
            length: f64::NAN,
        };
        assert!(Geometry::from_urdf(&g).is_err());
    }

    #[test]
    fn keeps_box_sizes() {
        let g = urdf_rs::Geometry::Box {
            size: urdf_rs::Vec3([0.1, 0.2, 0.3]),
        };
        assert_eq!(
            Geometry::from_urdf(&g),
            Ok(Geometry::Box {
                size_m: Vector3::new(0.1, 0.2, 0.3)
            })
        );
    }

    #[test]
    fn transforming_composes_poses() {
        let s = CollisionShape {
            source_link: "a".into(),
            body_from_shape: Isometry3::translation(0.1, 0.0, 0.0),
            geometry: Geometry::Sphere { radius_m: 0.01 },
        };
        let t = s.transformed(&Isometry3::translation(0.0, 0.2, 0.0));
        assert!(
            (t.body_from_shape.translation.vector - Vector3::new(0.1, 0.2, 0.0)).norm() < 1e-15
        );
    }
}
