//! The ARX L5 and X5 over CAN: the motors' MIT frames with the SDK's factors ([`frames`]), the
//! SDK's 500 Hz joint controller ([`sdk`], shared with the simulator), the transport trait
//! ([`CanBus`]) and the driver that implements [`crate::Arm`] ([`ArxDriver`]).
//!
//! Transports: SocketCAN on Linux behind the cargo feature `socketcan` ([`open_socketcan`]); the
//! simulator crate provides a virtual bus whose virtual motors answer the same frames, driven by
//! its motor model and plant (`copre_sim::virtual_bus`), so the whole driver is tested without
//! hardware. The bus owns the clock: real time over SocketCAN, simulated time over the virtual
//! bus (deterministic and fast).
//!
//! Protocol facts: robots.md §1.2 (SDK loop), §1.5 (motors and ids), §1.6 (frames).

mod bus;
mod driver;
pub mod frames;
mod interface;
mod model;
pub mod sdk;
mod setpoint;
#[cfg(all(feature = "socketcan", target_os = "linux"))]
mod socketcan_bus;

pub use self::bus::CanBus;
pub use self::driver::{ArxDriver, ArxDriverConfig, CycleReport, GripperState};
pub use self::frames::{CanFrame, MotorFeedback, SpecialCommand};
pub use self::interface::{check_interface, open_socketcan};
pub use self::model::{
    ArxModel, GRIPPER_DEFAULT_GAINS, GRIPPER_MOTOR, GRIPPER_MOTOR_ID, GRIPPER_TORQUE_MAX_NM,
    JOINT_MOTOR_IDS,
};
pub use self::sdk::{ArxSdk, ArxSdkConfig, DampingCause, SdkCommand, SdkMode};
pub use self::setpoint::MitSetpoint;
#[cfg(all(feature = "socketcan", target_os = "linux"))]
pub use self::socketcan_bus::SocketCanBus;
