//! The CAN frames the ARX driver exchanges with its motors (robots.md §1.6): [`CanFrame`], MIT
//! command and feedback frames in physical units (the SDK's torque factors applied), and the
//! special frames (DM enable, disable, set zero, clear error; EC `MotorSetting`).
//!
//! The bit layouts themselves are [`crate::motor_codec`]'s. Routing: a command goes to CAN id =
//! motor id; a Damiao motor answers on its master id (0 on ARX arms, S6) with the motor id in the
//! low nibble of D0, an Encos motor answers on CAN id = motor id.

use crate::motor_codec::{
    MitCommand, MotorKind, pack_dm_command, pack_ec_command, unpack_dm_command, unpack_dm_feedback,
    unpack_ec_command, unpack_ec_feedback,
};

use super::MitSetpoint;

/// The master id Damiao motors answer on in ARX arms.
pub const DM_MASTER_ID: u16 = 0;
/// The CAN id of Encos `MotorSetting` frames.
pub const EC_SETTING_ID: u16 = 0x7FF;
/// The last byte of the Damiao enable frame `FF FF FF FF FF FF FF FC`.
pub const DM_ENABLE_BYTE: u8 = 0xFC;
/// The last byte of the Damiao disable frame `FF … FD`.
pub const DM_DISABLE_BYTE: u8 = 0xFD;
/// The last byte of the Damiao set-zero frame `FF … FE`.
pub const DM_SET_ZERO_BYTE: u8 = 0xFE;
/// The last byte of the Damiao clear-error frame `FF … FB`.
pub const DM_CLEAR_ERROR_BYTE: u8 = 0xFB;

/// A classic CAN frame: standard 11-bit id, up to 8 data bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct CanFrame {
    /// The 11-bit identifier.
    pub id: u16,
    /// Number of data bytes, 0–8.
    pub len: u8,
    /// The data; bytes past `len` are 0.
    pub data: [u8; 8],
}

impl CanFrame {
    /// A frame of `id` carrying `payload` (at most 8 bytes; more are cut off, the id is masked
    /// to 11 bits).
    pub fn new(id: u16, payload: &[u8]) -> Self {
        let len = payload.len().min(8);
        let mut data = [0u8; 8];
        data[..len].copy_from_slice(&payload[..len]);
        Self {
            id: id & 0x7FF,
            len: len as u8,
            data,
        }
    }

    /// The data bytes actually carried.
    pub fn payload(&self) -> &[u8] {
        &self.data[..usize::from(self.len.min(8))]
    }
}

/// A state change sent outside the MIT command stream.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SpecialCommand {
    /// Damiao: enable (`…FC`). Encos: switch to response mode (`MotorSetting` cmd 2), in which
    /// the motor answers every command with a feedback frame.
    Enable,
    /// Damiao: disable (`…FD`). Encos motors have no disable frame; a passive MIT command
    /// (all gains and torque 0) stands in for it.
    Disable,
    /// Set the current position as zero (Damiao `…FE`, Encos `MotorSetting` cmd 3).
    SetZero,
    /// Damiao: clear the error state (`…FB`). Encos: none.
    ClearError,
}

/// The frame carrying `cmd` to the motor `motor_id` of type `kind`; `None` where the motor type
/// has no such frame (Encos disable and clear error).
pub fn special_frame(kind: MotorKind, motor_id: u8, cmd: SpecialCommand) -> Option<CanFrame> {
    if kind.is_damiao() {
        let last = match cmd {
            SpecialCommand::Enable => DM_ENABLE_BYTE,
            SpecialCommand::Disable => DM_DISABLE_BYTE,
            SpecialCommand::SetZero => DM_SET_ZERO_BYTE,
            SpecialCommand::ClearError => DM_CLEAR_ERROR_BYTE,
        };
        let mut d = [0xFF; 8];
        d[7] = last;
        return Some(CanFrame::new(u16::from(motor_id), &d));
    }
    let setting = match cmd {
        SpecialCommand::Enable => 2,
        SpecialCommand::SetZero => 3,
        SpecialCommand::Disable | SpecialCommand::ClearError => return None,
    };
    let id = u16::from(motor_id);
    Some(CanFrame::new(
        EC_SETTING_ID,
        &[(id >> 8) as u8, (id & 0xFF) as u8, 0x00, setting],
    ))
}

/// Recognises a special frame: `(motor_id, command)` for a Damiao `FF…Fx` frame (any 8-byte
/// frame of seven 0xFF and a known last byte, to CAN id = motor id) or an Encos `MotorSetting`
/// frame with cmd 2 or 3.
pub fn parse_special(frame: &CanFrame) -> Option<(u8, SpecialCommand)> {
    let d = frame.payload();
    if frame.id == EC_SETTING_ID && d.len() == 4 && d[2] == 0 {
        let id = u8::try_from((u16::from(d[0]) << 8) | u16::from(d[1])).ok()?;
        return match d[3] {
            2 => Some((id, SpecialCommand::Enable)),
            3 => Some((id, SpecialCommand::SetZero)),
            _ => None,
        };
    }
    if d.len() == 8 && d[..7].iter().all(|&b| b == 0xFF) {
        let id = u8::try_from(frame.id).ok()?;
        let cmd = match d[7] {
            DM_ENABLE_BYTE => SpecialCommand::Enable,
            DM_DISABLE_BYTE => SpecialCommand::Disable,
            DM_SET_ZERO_BYTE => SpecialCommand::SetZero,
            DM_CLEAR_ERROR_BYTE => SpecialCommand::ClearError,
            _ => return None,
        };
        return Some((id, cmd));
    }
    None
}

/// The MIT command frame the SDK sends to motor `motor_id` for `sp`: the torque field carries
/// `τ_ff / k` with the SDK's command factor `k` (J4340 1.0, J4310 0.424, EC 1.4); the gains go
/// into their fields as they are. Values outside the motor's ranges are clamped by the packing.
pub fn command_frame(kind: MotorKind, motor_id: u8, sp: &MitSetpoint) -> CanFrame {
    let ranges = kind.ranges();
    let factor = f64::from(kind.sdk_command_factor());
    let cmd = MitCommand {
        q_rad: sp.q_rad as f32,
        qd_rad_s: sp.qd_rad_s as f32,
        kp: sp.kp as f32,
        kd: sp.kd as f32,
        tau: (sp.tau_ff_nm / factor) as f32,
    };
    let data = if kind.is_damiao() {
        pack_dm_command(&cmd, &ranges)
    } else {
        pack_ec_command(&cmd, &ranges)
    };
    CanFrame::new(u16::from(motor_id), &data)
}

/// What a motor decodes from an MIT command frame, in physical units (the torque field × the
/// SDK's command factor). `None` for a frame that is not an 8-byte MIT command of `kind` (an
/// Encos frame of another command type, a special frame).
pub fn decode_command(kind: MotorKind, frame: &CanFrame) -> Option<MitSetpoint> {
    if frame.len != 8 || parse_special(frame).is_some() {
        return None;
    }
    let ranges = kind.ranges();
    let c = if kind.is_damiao() {
        unpack_dm_command(&frame.data, &ranges)
    } else {
        unpack_ec_command(&frame.data, &ranges)?
    };
    let factor = f64::from(kind.sdk_command_factor());
    Some(MitSetpoint {
        q_rad: f64::from(c.q_rad),
        qd_rad_s: f64::from(c.qd_rad_s),
        kp: f64::from(c.kp),
        kd: f64::from(c.kd),
        tau_ff_nm: f64::from(c.tau) * factor,
    })
}

/// A motor's feedback as the SDK reports it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotorFeedback {
    /// The motor's CAN id.
    pub motor_id: u8,
    /// Position, rad.
    pub q_rad: f64,
    /// Velocity, rad/s.
    pub qd_rad_s: f64,
    /// Torque, N·m: the frame's torque (DM) or current (EC) field × the SDK's feedback factor
    /// (J4340 1.0, J4310 0.424, EC 1.96).
    pub tau_nm: f64,
    /// The error code: DM the high nibble of D0 (0 disabled, 1 enabled, 8–E faults), EC the low
    /// 5 bits of D0.
    pub error: u8,
    /// Temperature, °C (DM: the rotor's, D7; EC: `(D6 − 50)/2`).
    pub temperature_c: f64,
}

impl MotorFeedback {
    /// Whether the error code is a fault: DM 8 and above (over/under-voltage, over-current,
    /// over-temperature, lost communication, overload), EC any bit set.
    pub fn is_fault(&self, kind: MotorKind) -> bool {
        if kind.is_damiao() {
            self.error >= 8
        } else {
            self.error != 0
        }
    }
}

/// The motor id a feedback frame comes from, if it is one: a DM frame on `dm_master_id` names
/// it in the low nibble of D0; any other id is the motor's own (EC).
pub fn feedback_motor_id(frame: &CanFrame, dm_master_id: u16) -> Option<u8> {
    if frame.len != 8 {
        return None;
    }
    if frame.id == dm_master_id {
        Some(frame.data[0] & 0x0F)
    } else {
        u8::try_from(frame.id).ok()
    }
}

/// Decodes a feedback frame of a motor of type `kind` as the SDK does (`DM_can_data_repack`,
/// `RV_can_data_repack` acknowledgement type 1). `None` for a frame of another shape (not 8
/// bytes, an EC acknowledgement of another type).
pub fn decode_feedback(kind: MotorKind, motor_id: u8, frame: &CanFrame) -> Option<MotorFeedback> {
    if frame.len != 8 {
        return None;
    }
    let ranges = kind.ranges();
    let factor = f64::from(kind.sdk_feedback_factor());
    if kind.is_damiao() {
        let fb = unpack_dm_feedback(&frame.data, &ranges);
        Some(MotorFeedback {
            motor_id,
            q_rad: f64::from(fb.q_rad),
            qd_rad_s: f64::from(fb.qd_rad_s),
            tau_nm: f64::from(fb.tau) * factor,
            error: fb.error,
            temperature_c: f64::from(fb.t_rotor_c),
        })
    } else {
        let fb = unpack_ec_feedback(&frame.data, &ranges)?;
        Some(MotorFeedback {
            motor_id,
            q_rad: f64::from(fb.q_rad),
            qd_rad_s: f64::from(fb.qd_rad_s),
            tau_nm: f64::from(fb.current_a) * factor,
            error: fb.error,
            temperature_c: f64::from(fb.temperature_c),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motor_codec::{DmFeedback, EcFeedback, pack_dm_feedback, pack_ec_feedback};

    #[test]
    fn special_frames_are_the_protocols() {
        let dm = MotorKind::DmJ4340;
        let en = special_frame(dm, 4, SpecialCommand::Enable).unwrap();
        assert_eq!(en.id, 4);
        assert_eq!(
            en.payload(),
            &[0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFC]
        );
        for (cmd, last) in [
            (SpecialCommand::Disable, 0xFD),
            (SpecialCommand::SetZero, 0xFE),
            (SpecialCommand::ClearError, 0xFB),
        ] {
            let f = special_frame(MotorKind::DmJ4310, 7, cmd).unwrap();
            assert_eq!((f.id, f.data[7]), (7, last));
            assert_eq!(parse_special(&f), Some((7, cmd)));
        }
        // Encos MotorSetting: ID 0x7FF, DLC 4, [id>>8, id&0xFF, 0x00, cmd].
        let ec = special_frame(MotorKind::EcA4310, 2, SpecialCommand::Enable).unwrap();
        assert_eq!(
            (ec.id, ec.payload()),
            (0x7FF, &[0x00, 0x02, 0x00, 0x02][..])
        );
        let zero = special_frame(MotorKind::EcA4310, 1, SpecialCommand::SetZero).unwrap();
        assert_eq!(zero.payload(), &[0x00, 0x01, 0x00, 0x03]);
        assert_eq!(parse_special(&zero), Some((1, SpecialCommand::SetZero)));
        assert!(special_frame(MotorKind::EcA4310, 1, SpecialCommand::Disable).is_none());
        assert_eq!(parse_special(&en), Some((4, SpecialCommand::Enable)));
    }

    #[test]
    fn command_frames_apply_the_sdk_factor() {
        // J4310, τ_ff 1.0 N·m → field 1/0.424 = 2.3585 → (2.3585 + 18)·4095/36 = 2315.8 → 2315
        // = 0x90B: D6 low nibble 0x9, D7 0x0B. pos 0 → 0x7FFF, vel 0 → 0x7FF, kp 30 →
        // 30·4095/500 = 245.7 → 0x0F5, kd 1 → 819 = 0x333.
        let sp = MitSetpoint {
            q_rad: 0.0,
            qd_rad_s: 0.0,
            kp: 30.0,
            kd: 1.0,
            tau_ff_nm: 1.0,
        };
        let f = command_frame(MotorKind::DmJ4310, 5, &sp);
        assert_eq!(f.id, 5);
        assert_eq!(f.data, [0x7F, 0xFF, 0x7F, 0xF0, 0xF5, 0x33, 0x39, 0x0B]);
        let back = decode_command(MotorKind::DmJ4310, &f).unwrap();
        assert!((back.tau_ff_nm - (2315.0 * 36.0 / 4095.0 - 18.0) * 0.424).abs() < 1e-5);
        // EC: τ_ff 2.8 N·m → 2.0 A → (32)·4095/60 = 2184 = 0x888, as motor_codec's vector.
        let ec = command_frame(
            MotorKind::EcA4310,
            1,
            &MitSetpoint {
                q_rad: 0.0,
                qd_rad_s: 1.0,
                kp: 80.0,
                kd: 2.0,
                tau_ff_nm: 2.8,
            },
        );
        assert_eq!(ec.data, [0x05, 0x1E, 0xCC, 0x7F, 0xFF, 0x87, 0x18, 0x88]);
        assert!(decode_command(MotorKind::EcA4310, &CanFrame::new(1, &[0x20; 8])).is_none());
    }

    #[test]
    fn feedback_frames_route_and_scale() {
        let dm = MotorKind::DmJ4310.ranges();
        let data = pack_dm_feedback(
            &DmFeedback {
                motor_id: 6,
                error: 1,
                q_rad: 0.5,
                qd_rad_s: 0.0,
                tau: 2.0,
                t_mos_c: 30,
                t_rotor_c: 41,
            },
            &dm,
        );
        let f = CanFrame::new(DM_MASTER_ID, &data);
        assert_eq!(feedback_motor_id(&f, DM_MASTER_ID), Some(6));
        let fb = decode_feedback(MotorKind::DmJ4310, 6, &f).unwrap();
        // Field 2.0 → (20)·4095/36 = 2275 → 2275·36/4095 − 18 = 2.0, × 0.424.
        assert!((fb.tau_nm - 0.848).abs() < 1e-5, "{}", fb.tau_nm);
        assert_eq!((fb.error, fb.temperature_c), (1, 41.0));
        assert!(!fb.is_fault(MotorKind::DmJ4310));
        let ec = MotorKind::EcA4310.ranges();
        let data = pack_ec_feedback(
            &EcFeedback {
                error: 0,
                q_rad: 0.0,
                qd_rad_s: 0.0,
                current_a: 1.0,
                temperature_c: 30.0,
            },
            &ec,
        );
        let f = CanFrame::new(2, &data);
        assert_eq!(feedback_motor_id(&f, DM_MASTER_ID), Some(2));
        let fb = decode_feedback(MotorKind::EcA4310, 2, &f).unwrap();
        // 1 A → (31)·4095/60 = 2115.75 → 2115 → 0.98901 A, × 1.96 (1.4 applied twice).
        let want = (2115.0 * 60.0 / 4095.0 - 30.0) * 1.96;
        assert!((fb.tau_nm - want).abs() < 1e-4, "{}", fb.tau_nm);
    }
}
