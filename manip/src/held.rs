//! What the arm carries, as the robot believes it: the object's size and where it sits in the
//! tool frame.

use copre_robot::math::{Isometry3, UnitQuaternion, Vector3};

use crate::{Error, Result};

/// A held box (a block, a book).
#[derive(Clone, Debug, PartialEq)]
pub struct HeldObject {
    /// Half extents along the object's x, y, z, m.
    pub half_extents_m: [f64; 3],
    /// Where the object's centre is in the tool (tip) frame.
    pub tip_from_object: Isometry3,
}

impl HeldObject {
    /// The tool pose with orientation `rotation` that puts the object's centre at `center_m`
    /// (world).
    pub fn tip_for(&self, rotation: &UnitQuaternion, center_m: &Vector3) -> Isometry3 {
        let world_from_tip_rot =
            Isometry3::from_parts(nalgebra::Translation3::identity(), *rotation);
        let offset = (world_from_tip_rot * self.tip_from_object)
            .translation
            .vector;
        Isometry3::from_parts((center_m - offset).into(), *rotation)
    }

    /// Checks the sizes are finite and positive.
    ///
    /// # Errors
    /// [`Error::InvalidTask`] naming the bad value.
    pub fn check(&self) -> Result<()> {
        if self
            .half_extents_m
            .iter()
            .any(|h| !(h.is_finite() && *h > 0.0))
        {
            return Err(Error::InvalidTask {
                field: "held.half_extents_m",
                problem: format!(
                    "is ({}) m, expected three finite half extents > 0 m",
                    self.half_extents_m.map(|h| h.to_string()).join(", ")
                ),
            });
        }
        Ok(())
    }
}
