//! [`ArxModel`]: which ARX arm, its motors and their CAN ids (robots.md §1.2, §1.5).

use crate::motor_codec::MotorKind;

use super::ArxSdkConfig;

/// The CAN ids of joints 1–6 on both arms (arx5-sdk `motor_id`; there is no id 3).
pub const JOINT_MOTOR_IDS: [u8; 6] = [1, 2, 4, 5, 6, 7];
/// The CAN id of the gripper motor (`gripper_motor_id`).
pub const GRIPPER_MOTOR_ID: u8 = 8;
/// The gripper's motor type on both arms.
pub const GRIPPER_MOTOR: MotorKind = MotorKind::DmJ4310;
/// The gripper's over-current limit, N·m (`gripper_torque_max`).
pub const GRIPPER_TORQUE_MAX_NM: f64 = 1.5;
/// The SDK's default gripper gains `(kp, kd)` (`joint_controller_6`: 5.0 / 0.2).
pub const GRIPPER_DEFAULT_GAINS: (f64, f64) = (5.0, 0.2);

/// An ARX arm of the ARX5 family.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ArxModel {
    /// L5 (all black metal): DM-J4340 × 3, DM-J4310 × 3.
    L5,
    /// X5 (silver and black): EC-A4310 × 3, DM-J4310 × 3.
    X5,
}

impl ArxModel {
    /// The motor type of joints 1–6 (arx5-sdk `motor_type`).
    pub fn joint_motors(self) -> [MotorKind; 6] {
        use MotorKind::{DmJ4310, DmJ4340, EcA4310};
        match self {
            Self::L5 => [DmJ4340, DmJ4340, DmJ4340, DmJ4310, DmJ4310, DmJ4310],
            Self::X5 => [EcA4310, EcA4310, EcA4310, DmJ4310, DmJ4310, DmJ4310],
        }
    }

    /// The SDK configuration (`joint_controller_6` defaults, the model's `RobotConfig`).
    pub fn sdk_config(self) -> ArxSdkConfig {
        match self {
            Self::L5 => ArxSdkConfig::l5(),
            Self::X5 => ArxSdkConfig::x5(),
        }
    }

    /// The robot name recordings carry (`arx_l5`, `arx_x5`).
    pub fn robot_name(self) -> &'static str {
        match self {
            Self::L5 => "arx_l5",
            Self::X5 => "arx_x5",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn motor_tables_are_the_sdks() {
        assert_eq!(JOINT_MOTOR_IDS, [1, 2, 4, 5, 6, 7]);
        assert_eq!(ArxModel::L5.joint_motors()[2], MotorKind::DmJ4340);
        assert_eq!(ArxModel::X5.joint_motors()[0], MotorKind::EcA4310);
        assert_eq!(ArxModel::X5.joint_motors()[3], MotorKind::DmJ4310);
        assert_eq!(ArxModel::L5.sdk_config(), ArxModel::X5.sdk_config());
    }
}
