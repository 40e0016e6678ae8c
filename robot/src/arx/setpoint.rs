//! [`MitSetpoint`]: one joint's MIT setpoint in physical units, what the SDK computes each cycle
//! and what a motor applies.

/// One joint's MIT setpoint in physical units: the motor runs
/// `τ = kp (q_rad − q) + kd (qd_rad_s − qd) + tau_ff_nm` on board.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MitSetpoint {
    /// Desired position, rad.
    pub q_rad: f64,
    /// Desired velocity, rad/s.
    pub qd_rad_s: f64,
    /// Position gain, N·m/rad (ARX Damiao motors: in the firmware's unit, see
    /// [`crate::motor_codec`]).
    pub kp: f64,
    /// Velocity gain, N·m·s/rad (ARX Damiao motors: in the firmware's unit).
    pub kd: f64,
    /// Feed-forward torque, N·m.
    pub tau_ff_nm: f64,
}

impl MitSetpoint {
    /// A passive setpoint: no gains, no feed-forward (the motor produces no torque).
    pub const PASSIVE: Self = Self {
        q_rad: 0.0,
        qd_rad_s: 0.0,
        kp: 0.0,
        kd: 0.0,
        tau_ff_nm: 0.0,
    };
}
