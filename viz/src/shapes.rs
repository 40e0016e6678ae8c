//! Convex shapes as Rerun archetypes: boxes, cylinders, capsules and spheres, each centred on its
//! entity's origin, cylinders and capsules along the entity's z (the URDF convention).

use crate::rr::{Boxes3D, Capsules3D, Color, Cylinders3D, Ellipsoids3D, FillMode, RecordingStream};
use copre_robot::Geometry;

/// A shape to draw, sizes in metres, centred on its frame's origin.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum ObjectShape {
    /// A box.
    Box {
        /// Half edge lengths along x, y, z, m.
        half_extents_m: [f64; 3],
    },
    /// A cylinder along z.
    Cylinder {
        /// Radius, m.
        radius_m: f64,
        /// Half its length along z, m.
        half_height_m: f64,
    },
    /// A capsule along z: a cylinder of length `2·half_height_m` capped by hemispheres.
    Capsule {
        /// Radius, m.
        radius_m: f64,
        /// Half the length of the cylindrical part, m.
        half_height_m: f64,
    },
    /// A sphere.
    Sphere {
        /// Radius, m.
        radius_m: f64,
    },
}

/// The drawable shape of a URDF collision geometry; `None` for meshes (copre loads none).
pub fn object_shape_of(geometry: &Geometry) -> Option<ObjectShape> {
    match geometry {
        Geometry::Box { size_m } => Some(ObjectShape::Box {
            half_extents_m: [0.5 * size_m.x, 0.5 * size_m.y, 0.5 * size_m.z],
        }),
        Geometry::Cylinder { radius_m, length_m } => Some(ObjectShape::Cylinder {
            radius_m: *radius_m,
            half_height_m: 0.5 * length_m,
        }),
        Geometry::Capsule { radius_m, length_m } => Some(ObjectShape::Capsule {
            radius_m: *radius_m,
            half_height_m: 0.5 * length_m,
        }),
        Geometry::Sphere { radius_m } => Some(ObjectShape::Sphere {
            radius_m: *radius_m,
        }),
        _ => None,
    }
}

/// Logs `shape` at `path` (centred on the entity's origin) with `color`, solid.
pub(crate) fn log_shape(
    rec: &RecordingStream,
    path: &str,
    shape: &ObjectShape,
    color: Color,
    is_static: bool,
) -> crate::Result<()> {
    let f = |v: f64| v as f32;
    let log = |a: &dyn crate::rr::AsComponents| {
        if is_static {
            rec.log_static(path, a)
        } else {
            rec.log(path, a)
        }
    };
    match shape {
        ObjectShape::Box { half_extents_m: h } => {
            log(&Boxes3D::from_half_sizes([[f(h[0]), f(h[1]), f(h[2])]])
                .with_colors([color])
                .with_fill_mode(FillMode::Solid))?
        }
        ObjectShape::Cylinder {
            radius_m,
            half_height_m,
        } => log(
            &Cylinders3D::from_lengths_and_radii([f(2.0 * half_height_m)], [f(*radius_m)])
                .with_colors([color])
                .with_fill_mode(FillMode::Solid),
        )?,
        // Rerun's capsule runs from its origin to +z·length; centre it.
        ObjectShape::Capsule {
            radius_m,
            half_height_m,
        } => log(
            &Capsules3D::from_lengths_and_radii([f(2.0 * half_height_m)], [f(*radius_m)])
                .with_translations([[0.0, 0.0, -f(*half_height_m)]])
                .with_colors([color]),
        )?,
        ObjectShape::Sphere { radius_m } => log(&Ellipsoids3D::from_radii([f(*radius_m)])
            .with_colors([color])
            .with_fill_mode(FillMode::Solid))?,
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use copre_robot::math::Vector3;

    #[test]
    fn urdf_sizes_become_half_sizes_and_meshes_are_skipped() {
        let b = object_shape_of(&Geometry::Box {
            size_m: Vector3::new(0.2, 0.4, 0.6),
        });
        assert_eq!(
            b,
            Some(ObjectShape::Box {
                half_extents_m: [0.1, 0.2, 0.3]
            })
        );
        let c = object_shape_of(&Geometry::Capsule {
            radius_m: 0.02,
            length_m: 0.1,
        });
        assert_eq!(
            c,
            Some(ObjectShape::Capsule {
                radius_m: 0.02,
                half_height_m: 0.05
            })
        );
        let m = Geometry::Mesh {
            filename: "x.stl".into(),
            scale: Vector3::new(1.0, 1.0, 1.0),
        };
        assert_eq!(object_shape_of(&m), None);
    }
}
