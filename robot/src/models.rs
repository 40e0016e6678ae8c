//! The robot models shipped with copre, embedded so that no caller has to resolve file paths.
//!
//! The same files live in `robot/models/` for users and other tools.

use crate::{Chain, Result};

/// The ARX L5 as the arx5-sdk models it (`robot/models/arx_l5.urdf`): the nominal model the
/// controller and the baselines believe in.
pub const ARX_L5_URDF: &str = include_str!("../models/arx_l5.urdf");
/// The ARX L5 with ARX's own inertials (`robot/models/arx_l5_official.urdf`): the simulator's plant.
pub const ARX_L5_OFFICIAL_URDF: &str = include_str!("../models/arx_l5_official.urdf");
/// The Unitree G1 (rev 1.0) right arm rooted at `torso_link` (`robot/models/g1_right_arm.urdf`).
pub const G1_RIGHT_ARM_URDF: &str = include_str!("../models/g1_right_arm.urdf");

/// Tip frame of the ARX models.
pub const ARX_TIP: &str = "eef_link";
/// Base frame of the ARX models.
pub const ARX_BASE: &str = "base_link";
/// Tip frame of the G1 right arm (the rubber hand).
pub const G1_TIP: &str = "right_rubber_hand";
/// Base frame of the G1 right arm.
pub const G1_BASE: &str = "torso_link";

/// Loads `arx_l5.urdf` from `base_link` to `eef_link`.
///
/// # Errors
/// Never for the shipped file; the `Result` is the loader's.
pub fn arx_l5() -> Result<Chain> {
    Chain::from_urdf_str(ARX_L5_URDF, "arx_l5.urdf", Some(ARX_BASE), Some(ARX_TIP))
}

/// Loads `arx_l5_official.urdf` from `base_link` to `eef_link`.
///
/// # Errors
/// Never for the shipped file; the `Result` is the loader's.
pub fn arx_l5_official() -> Result<Chain> {
    Chain::from_urdf_str(
        ARX_L5_OFFICIAL_URDF,
        "arx_l5_official.urdf",
        Some(ARX_BASE),
        Some(ARX_TIP),
    )
}

/// Loads `g1_right_arm.urdf` from `torso_link` to `right_rubber_hand`.
///
/// # Errors
/// Never for the shipped file; the `Result` is the loader's.
pub fn g1_right_arm() -> Result<Chain> {
    Chain::from_urdf_str(
        G1_RIGHT_ARM_URDF,
        "g1_right_arm.urdf",
        Some(G1_BASE),
        Some(G1_TIP),
    )
}

#[cfg(test)]
mod tests {
    #[test]
    fn shipped_models_load_with_their_dof() {
        assert_eq!(super::arx_l5().unwrap().dof(), 6);
        assert_eq!(super::arx_l5_official().unwrap().dof(), 6);
        assert_eq!(super::g1_right_arm().unwrap().dof(), 7);
    }
}
