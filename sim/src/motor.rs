//! The joint motors: the MIT law `τ = kp (q_cmd − q) + kd (qd_cmd − qd) + τ_ff` that ARX's Damiao
//! and Encos motors and Unitree's G1 motors run on board, with torque saturation, and the command
//! path from the controller into the motor.
//!
//! The motor firmware runs the law at tens of kHz; the plant evaluates [`ArxMotor::torque_nm`]
//! or [`G1Motor::torque_nm`] once per physics step (≥ 1 kHz) with the true joint state, the
//! firmware's own encoders being far finer than the CAN feedback.
//!
//! # ARX command path
//! The SDK sends each command as an 8-byte MIT frame ([`copre_robot::motor_codec`]): position,
//! velocity and gains quantised, and the torque field `τ_ff / factor` (J4340 1.0, J4310 0.424).
//! What the motor applies is the decoded frame. The firmware runs the law in its own torque unit,
//! and one unit is `factor` N·m, i.e. the SDK's factor is taken as exact on the command side (the
//! unknown gain sits in the current sensing, see `readout`). Consequently the effective stiffness
//! of a J4310 joint is `0.424·kp` N·m/rad. The output saturates at the smaller of the field's range
//! (±18 units = ±18 N·m on a J4340, ±7.63 N·m on a J4310) and the motor's peak torque (datasheet:
//! J4340 27, J4310 7 N·m; EC-A4310 36 N·m, unverified, robots.md §3.2). The Encos motor takes its
//! gains in N·m and its feed-forward as a current, `τ_ff = 1.4·I`.

use copre_robot::motor_codec::{
    MitCommand, MotorKind, pack_dm_command, pack_ec_command, unpack_dm_command, unpack_ec_command,
};

/// One joint's MIT setpoint in physical units (the robot crate's, shared with the ARX driver).
pub use copre_robot::arx::MitSetpoint;

/// A joint's motor torque at the current state together with its local slopes, so that the plant
/// can integrate the motor's stiffness and damping implicitly.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointDrive {
    /// Torque the motor applies at the current state, N·m (saturation included).
    pub tau_nm: f64,
    /// `−∂τ/∂q`, N·m/rad (0 while saturated).
    pub stiffness_nm_rad: f64,
    /// `−∂τ/∂q̇`, N·m·s/rad (0 while saturated).
    pub damping_nm_s_rad: f64,
}

impl JointDrive {
    /// No torque, no slopes.
    pub const ZERO: Self = Self {
        tau_nm: 0.0,
        stiffness_nm_rad: 0.0,
        damping_nm_s_rad: 0.0,
    };
}

/// The MIT law as a [`JointDrive`]: torque `scale·(kp(q* − q) + kd(q̇* − q̇) + ff)` saturated to
/// `±limit_nm`, slopes `scale·kp`, `scale·kd` unless saturated.
fn mit_drive(
    sp: &MitSetpoint,
    scale: f64,
    ff: f64,
    q_rad: f64,
    qd_rad_s: f64,
    limit_nm: f64,
) -> JointDrive {
    let raw = scale * (sp.kp * (sp.q_rad - q_rad) + sp.kd * (sp.qd_rad_s - qd_rad_s) + ff);
    if raw.abs() > limit_nm {
        JointDrive {
            tau_nm: raw.clamp(-limit_nm, limit_nm),
            stiffness_nm_rad: 0.0,
            damping_nm_s_rad: 0.0,
        }
    } else {
        JointDrive {
            tau_nm: raw,
            stiffness_nm_rad: scale * sp.kp,
            damping_nm_s_rad: scale * sp.kd,
        }
    }
}

/// The MIT law at the joint state `(q_rad, qd_rad_s)`, saturated to `±limit_nm`.
pub fn mit_torque_nm(sp: &MitSetpoint, q_rad: f64, qd_rad_s: f64, limit_nm: f64) -> f64 {
    let tau = sp.kp * (sp.q_rad - q_rad) + sp.kd * (sp.qd_rad_s - qd_rad_s) + sp.tau_ff_nm;
    tau.clamp(-limit_nm, limit_nm)
}

/// An ARX joint motor (Damiao DM-J4310/J4340 or Encos EC-A4310) as the SDK drives it over CAN.
#[derive(Clone, Debug, PartialEq)]
pub struct ArxMotor {
    kind: MotorKind,
    /// The command as the motor decoded it, in physical units (gains in firmware units).
    applied: MitSetpoint,
    frame: [u8; 8],
}

impl ArxMotor {
    /// A motor of `kind`, enabled with a passive command.
    pub fn new(kind: MotorKind) -> Self {
        let mut motor = Self {
            kind,
            applied: MitSetpoint::PASSIVE,
            frame: [0; 8],
        };
        motor.command(&MitSetpoint::PASSIVE);
        motor
    }

    /// The motor type.
    pub fn kind(&self) -> MotorKind {
        self.kind
    }

    /// The largest torque magnitude the motor produces, N·m (see the module docs).
    pub fn torque_limit_nm(kind: MotorKind) -> f64 {
        let field = f64::from(kind.ranges().tau_max);
        match kind {
            MotorKind::DmJ4340 => (field * f64::from(kind.sdk_command_factor())).min(27.0),
            MotorKind::DmJ4310 => (field * f64::from(kind.sdk_command_factor())).min(7.0),
            MotorKind::EcA4310 => (field * 1.4).min(36.0),
        }
    }

    /// Sends `sp` as the SDK does: the torque field is `τ_ff / factor`, the frame is packed and
    /// the motor applies what it decodes. Returns the CAN frame.
    pub fn command(&mut self, sp: &MitSetpoint) -> [u8; 8] {
        let factor = self.kind.sdk_command_factor();
        let ranges = self.kind.ranges();
        let cmd = MitCommand {
            q_rad: sp.q_rad as f32,
            qd_rad_s: sp.qd_rad_s as f32,
            kp: sp.kp as f32,
            kd: sp.kd as f32,
            tau: (sp.tau_ff_nm / f64::from(factor)) as f32,
        };
        let (frame, decoded) = if self.kind.is_damiao() {
            let frame = pack_dm_command(&cmd, &ranges);
            (frame, unpack_dm_command(&frame, &ranges))
        } else {
            let frame = pack_ec_command(&cmd, &ranges);
            // A frame packed by `pack_ec_command` always carries the MIT type bits.
            (frame, unpack_ec_command(&frame, &ranges).unwrap_or(cmd))
        };
        self.frame = frame;
        self.applied = MitSetpoint {
            q_rad: f64::from(decoded.q_rad),
            qd_rad_s: f64::from(decoded.qd_rad_s),
            kp: f64::from(decoded.kp),
            kd: f64::from(decoded.kd),
            tau_ff_nm: f64::from(decoded.tau) * f64::from(factor),
        };
        frame
    }

    /// Receives an MIT command frame from the bus as the motor firmware does: decodes it and
    /// applies it. Returns `false` (and changes nothing) for a frame that is not an MIT command
    /// of this motor type.
    pub fn receive_frame(&mut self, frame: &[u8; 8]) -> bool {
        let f = copre_robot::arx::CanFrame::new(0x001, frame);
        match copre_robot::arx::frames::decode_command(self.kind, &f) {
            Some(sp) => {
                self.frame = *frame;
                self.applied = sp;
                true
            }
            None => false,
        }
    }

    /// The command the motor is applying (decoded from the last frame).
    pub fn applied(&self) -> &MitSetpoint {
        &self.applied
    }

    /// The last CAN frame sent to the motor.
    pub fn last_frame(&self) -> [u8; 8] {
        self.frame
    }

    /// The torque the motor produces at the joint state with its slopes (see [`JointDrive`]).
    pub fn drive(&self, q_rad: f64, qd_rad_s: f64) -> JointDrive {
        let sp = &self.applied;
        let limit = Self::torque_limit_nm(self.kind);
        if self.kind.is_damiao() {
            let factor = f64::from(self.kind.sdk_command_factor());
            mit_drive(sp, factor, sp.tau_ff_nm / factor, q_rad, qd_rad_s, limit)
        } else {
            mit_drive(sp, 1.0, sp.tau_ff_nm, q_rad, qd_rad_s, limit)
        }
    }

    /// The torque the motor produces at the joint state, N·m.
    pub fn torque_nm(&self, q_rad: f64, qd_rad_s: f64) -> f64 {
        let sp = &self.applied;
        let limit = Self::torque_limit_nm(self.kind);
        if self.kind.is_damiao() {
            let factor = f64::from(self.kind.sdk_command_factor());
            // The law runs in firmware units (1 unit = `factor` N·m), saturating at the field range.
            let units = sp.kp * (sp.q_rad - q_rad)
                + sp.kd * (sp.qd_rad_s - qd_rad_s)
                + sp.tau_ff_nm / factor;
            (units * factor).clamp(-limit, limit)
        } else {
            mit_torque_nm(sp, q_rad, qd_rad_s, limit)
        }
    }
}

/// A G1 arm motor: the MIT law on board, commanded in `f32` over DDS (`MotorCmd_`), saturated at
/// the joint's effort limit (25 N·m for the 5020 joints, 5 N·m for the 4010 wrist pitch and yaw).
#[derive(Clone, Debug, PartialEq)]
pub struct G1Motor {
    limit_nm: f64,
    applied: MitSetpoint,
}

impl G1Motor {
    /// A passive motor saturating at `±limit_nm`.
    pub fn new(limit_nm: f64) -> Self {
        Self {
            limit_nm: limit_nm.abs(),
            applied: MitSetpoint::PASSIVE,
        }
    }

    /// The effort limits of the right arm's seven joints (robots.md §2.2), N·m.
    pub const RIGHT_ARM_LIMITS_NM: [f64; 7] = [25.0, 25.0, 25.0, 25.0, 25.0, 5.0, 5.0];

    /// Applies `sp`, rounded to `f32` as the DDS message carries it.
    pub fn command(&mut self, sp: &MitSetpoint) {
        let f = |x: f64| f64::from(x as f32);
        self.applied = MitSetpoint {
            q_rad: f(sp.q_rad),
            qd_rad_s: f(sp.qd_rad_s),
            kp: f(sp.kp),
            kd: f(sp.kd),
            tau_ff_nm: f(sp.tau_ff_nm),
        };
    }

    /// The command being applied.
    pub fn applied(&self) -> &MitSetpoint {
        &self.applied
    }

    /// The torque the motor produces at the joint state, N·m.
    pub fn torque_nm(&self, q_rad: f64, qd_rad_s: f64) -> f64 {
        mit_torque_nm(&self.applied, q_rad, qd_rad_s, self.limit_nm)
    }

    /// The torque the motor produces at the joint state with its slopes (see [`JointDrive`]).
    pub fn drive(&self, q_rad: f64, qd_rad_s: f64) -> JointDrive {
        let sp = &self.applied;
        mit_drive(sp, 1.0, sp.tau_ff_nm, q_rad, qd_rad_s, self.limit_nm)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mit_law_and_saturation() {
        let sp = MitSetpoint {
            q_rad: 0.5,
            qd_rad_s: 0.0,
            kp: 80.0,
            kd: 2.0,
            tau_ff_nm: 1.0,
        };
        // 80·(0.5 − 0.4) + 2·(0 − 0.5) + 1 = 8.
        assert!((mit_torque_nm(&sp, 0.4, 0.5, 30.0) - 8.0).abs() < 1e-12);
        assert_eq!(mit_torque_nm(&sp, -1.0, 0.0, 30.0), 30.0);
        assert_eq!(mit_torque_nm(&sp, 2.0, 0.0, 30.0), -30.0);
    }

    #[test]
    fn arx_motor_applies_the_quantised_frame() {
        let mut m = ArxMotor::new(MotorKind::DmJ4340);
        let sp = MitSetpoint {
            q_rad: 1.0,
            qd_rad_s: -2.0,
            kp: 30.0,
            kd: 1.0,
            tau_ff_nm: 3.0,
        };
        // Same fields as the hand-worked frame in motor_codec's tests (factor 1.0).
        assert_eq!(
            m.command(&sp),
            [0x8A, 0x3C, 0x7A, 0x40, 0xF5, 0x33, 0x39, 0x54]
        );
        let a = *m.applied();
        assert!((a.kp - 245.0 * 500.0 / 4095.0).abs() < 1e-4, "{}", a.kp);
        assert!((a.tau_ff_nm - (2388.0 * 36.0 / 4095.0 - 18.0)).abs() < 1e-4);
        // At the commanded state only the (quantised) feed-forward is left.
        let tau = m.torque_nm(a.q_rad, a.qd_rad_s);
        assert!((tau - a.tau_ff_nm).abs() < 1e-9);
        assert!((tau - 3.0).abs() < 36.0 / 4095.0);
    }

    #[test]
    fn j4310_feed_forward_goes_through_the_factor_and_saturates() {
        let mut m = ArxMotor::new(MotorKind::DmJ4310);
        m.command(&MitSetpoint {
            tau_ff_nm: 2.0,
            ..MitSetpoint::PASSIVE
        });
        // Field 2.0/0.424 = 4.717 → 12 bits over ±18 → back × 0.424 ≈ 2.0 within one LSB (3.7 mN·m).
        assert!((m.torque_nm(0.0, 0.0) - 2.0).abs() < 36.0 / 4095.0 * 0.424);
        m.command(&MitSetpoint {
            tau_ff_nm: 50.0,
            ..MitSetpoint::PASSIVE
        });
        assert_eq!(m.torque_nm(0.0, 0.0), 7.0);
        assert_eq!(ArxMotor::torque_limit_nm(MotorKind::DmJ4340), 18.0);
    }

    #[test]
    fn drive_matches_the_torque_and_its_slopes() {
        let mut m = ArxMotor::new(MotorKind::DmJ4310);
        m.command(&MitSetpoint {
            q_rad: 0.2,
            qd_rad_s: 0.1,
            kp: 30.0,
            kd: 1.0,
            tau_ff_nm: 0.5,
        });
        let d = m.drive(0.15, 0.0);
        assert!((d.tau_nm - m.torque_nm(0.15, 0.0)).abs() < 1e-12);
        // J4310: the law runs in firmware units of 0.424 N·m, so the stiffness is 0.424·kp.
        let kp = m.applied().kp;
        assert!((d.stiffness_nm_rad - 0.424 * kp).abs() < 1e-6);
        let eps = 1e-6;
        let slope = (m.torque_nm(0.15 + eps, 0.0) - m.torque_nm(0.15 - eps, 0.0)) / (2.0 * eps);
        assert!((slope + d.stiffness_nm_rad).abs() < 1e-4, "{slope}");
        // Saturated: no slopes.
        let far = m.drive(-2.0, 0.0);
        assert_eq!((far.tau_nm, far.stiffness_nm_rad), (7.0, 0.0));
    }

    #[test]
    fn g1_motor_saturates_at_its_effort() {
        let mut m = G1Motor::new(5.0);
        m.command(&MitSetpoint {
            q_rad: 1.0,
            kp: 40.0,
            kd: 1.0,
            ..MitSetpoint::PASSIVE
        });
        assert_eq!(m.torque_nm(0.0, 0.0), 5.0);
        assert!((m.torque_nm(0.95, 0.1) - (40.0 * (1.0f32 as f64 - 0.95) - 0.1)).abs() < 1e-6);
    }
}
