//! The ARX SDK's joint controller (arx5-sdk `Arx5JointController`, robots.md §1.2), one 500 Hz
//! cycle at a time: the robot crate's implementation ([`copre_robot::arx::sdk`]), which the real
//! ARX driver runs too, so the simulated and the real loop are one code.

pub use copre_robot::arx::sdk::{ArxSdk, ArxSdkConfig, DampingCause, SdkCommand, SdkMode};
