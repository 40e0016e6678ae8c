//! The CAN frames of the ARX arms' motors (Damiao DM-J4310/J4340 and Encos EC-A4310): fixed-point
//! packing, the ranges ARX flashes into the motors, the SDK's torque factors, and the 8-byte MIT
//! command and feedback frames.
//!
//! Shared by the simulator's readout model and the ARX CAN driver, so that a simulated reading is
//! quantised exactly as a real one. The arithmetic is `f32`, as in ARX's `math_ops.cpp`, so packed
//! bytes match the SDK's bit for bit. Bit layouts: robots.md §1.6 (arx5-sdk `motor.cpp`, commit
//! `9b75673`; the ranges from `arx_can.h`).

/// Packs `x` into an unsigned `bits`-bit field spanning `[min, max]`, as ARX's `float_to_uint`:
/// `x` is clamped to the range, then `(x − min)·(2^bits − 1)/(max − min)` is truncated toward zero.
///
/// `bits` must be 1..=31 and `max > min`. NaN packs to 0 (Rust's saturating float-to-int cast).
pub fn float_to_uint(x: f32, min: f32, max: f32, bits: u32) -> u32 {
    let levels = ((1u64 << bits) - 1) as f32;
    let clamped = x.clamp(min, max);
    let u = ((clamped - min) * levels / (max - min)) as u32;
    u.min(levels as u32)
}

/// Unpacks a `bits`-bit field spanning `[min, max]`, as ARX's `uint_to_float`:
/// `u·(max − min)/(2^bits − 1) + min`.
pub fn uint_to_float(u: u32, min: f32, max: f32, bits: u32) -> f32 {
    let levels = ((1u64 << bits) - 1) as f32;
    u as f32 * (max - min) / levels + min
}

/// The fixed-point ranges a motor is flashed with. Position, velocity and torque (or current) are
/// symmetric (`±max`); the gains run from 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MitRanges {
    /// Position range `±q_max_rad`, rad.
    pub q_max_rad: f32,
    /// Velocity range `±qd_max_rad_s`, rad/s.
    pub qd_max_rad_s: f32,
    /// Position gain range `0..kp_max`, field units per rad.
    pub kp_max: f32,
    /// Velocity gain range `0..kd_max`, field units per rad/s.
    pub kd_max: f32,
    /// Torque (DM) or current (EC) field range `±tau_max`, field units (DM: the firmware's
    /// torque unit; EC: A).
    pub tau_max: f32,
}

/// The motors in ARX arms (arx5-sdk `MotorType`; the DM-J8009 and the gripper are not modelled).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MotorKind {
    /// Damiao DM-J4340 (L5 joints 1–3).
    DmJ4340,
    /// Damiao DM-J4310 (L5 and X5 joints 4–6, and the gripper).
    DmJ4310,
    /// Encos EC-A4310 (X5 joints 1–3).
    EcA4310,
}

impl std::fmt::Display for MotorKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::DmJ4340 => "Damiao DM-J4340",
            Self::DmJ4310 => "Damiao DM-J4310",
            Self::EcA4310 => "Encos EC-A4310",
        })
    }
}

impl MotorKind {
    /// The ranges ARX flashes (arx5-sdk `arx_can.h`): DM P ±12.5, V ±45, KP 0..500, KD 0..5,
    /// T ±18; EC POS ±12.5, SPD ±18, KP 0..500, KD 0..5, I ±30 A.
    pub fn ranges(self) -> MitRanges {
        match self {
            Self::DmJ4340 | Self::DmJ4310 => MitRanges {
                q_max_rad: 12.5,
                qd_max_rad_s: 45.0,
                kp_max: 500.0,
                kd_max: 5.0,
                tau_max: 18.0,
            },
            Self::EcA4310 => MitRanges {
                q_max_rad: 12.5,
                qd_max_rad_s: 18.0,
                kp_max: 500.0,
                kd_max: 5.0,
                tau_max: 30.0,
            },
        }
    }

    /// The SDK's factor on the command side: the torque field sent is `τ_cmd / factor`
    /// (arx5-sdk `torque_constant_*`: J4340 1.0, J4310 0.424, EC 1.4).
    pub fn sdk_command_factor(self) -> f32 {
        match self {
            Self::DmJ4340 => 1.0,
            Self::DmJ4310 => 0.424,
            Self::EcA4310 => 1.4,
        }
    }

    /// The SDK's factor on the feedback side: the reported torque is `field · factor`. For the
    /// EC-A4310 the SDK applies 1.4 twice (1.96; arx5-sdk issues #37, #48); for DM motors it equals
    /// the command factor.
    pub fn sdk_feedback_factor(self) -> f32 {
        match self {
            Self::DmJ4340 => 1.0,
            Self::DmJ4310 => 0.424,
            Self::EcA4310 => 1.4 * 1.4,
        }
    }

    /// Whether the motor speaks the Damiao frame layout (else the Encos one).
    pub fn is_damiao(self) -> bool {
        matches!(self, Self::DmJ4340 | Self::DmJ4310)
    }
}

/// The five fields of an MIT command, `τ = kp (q − q_meas) + kd (qd − qd_meas) + tau`, in the
/// motor's field units (the SDK has already divided the torque by its factor).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MitCommand {
    /// Desired position, rad.
    pub q_rad: f32,
    /// Desired velocity, rad/s.
    pub qd_rad_s: f32,
    /// Position gain.
    pub kp: f32,
    /// Velocity gain.
    pub kd: f32,
    /// Feed-forward torque field (DM: firmware torque unit; EC: A).
    pub tau: f32,
}

/// Packs a DM MIT command (CAN id = motor id): pos 16 b, vel 12 b, kp 12 b, kd 12 b, tor 12 b as
/// `D0 = pos>>8, D1 = pos&0xFF, D2 = vel>>4, D3 = (vel&0xF)<<4 | kp>>8, D4 = kp&0xFF, D5 = kd>>4,
/// D6 = (kd&0xF)<<4 | tor>>8, D7 = tor&0xFF`. Values outside `ranges` are clamped.
pub fn pack_dm_command(cmd: &MitCommand, ranges: &MitRanges) -> [u8; 8] {
    let r = ranges;
    let pos = float_to_uint(cmd.q_rad, -r.q_max_rad, r.q_max_rad, 16);
    let vel = float_to_uint(cmd.qd_rad_s, -r.qd_max_rad_s, r.qd_max_rad_s, 12);
    let kp = float_to_uint(cmd.kp, 0.0, r.kp_max, 12);
    let kd = float_to_uint(cmd.kd, 0.0, r.kd_max, 12);
    let tor = float_to_uint(cmd.tau, -r.tau_max, r.tau_max, 12);
    [
        (pos >> 8) as u8,
        (pos & 0xFF) as u8,
        (vel >> 4) as u8,
        (((vel & 0xF) << 4) | (kp >> 8)) as u8,
        (kp & 0xFF) as u8,
        (kd >> 4) as u8,
        (((kd & 0xF) << 4) | (tor >> 8)) as u8,
        (tor & 0xFF) as u8,
    ]
}

/// Unpacks a DM MIT command frame: what the motor decodes from [`pack_dm_command`]'s bytes.
pub fn unpack_dm_command(d: &[u8; 8], ranges: &MitRanges) -> MitCommand {
    let r = ranges;
    let b = |i: usize| u32::from(d[i]);
    let pos = (b(0) << 8) | b(1);
    let vel = (b(2) << 4) | (b(3) >> 4);
    let kp = ((b(3) & 0xF) << 8) | b(4);
    let kd = (b(5) << 4) | (b(6) >> 4);
    let tor = ((b(6) & 0xF) << 8) | b(7);
    MitCommand {
        q_rad: uint_to_float(pos, -r.q_max_rad, r.q_max_rad, 16),
        qd_rad_s: uint_to_float(vel, -r.qd_max_rad_s, r.qd_max_rad_s, 12),
        kp: uint_to_float(kp, 0.0, r.kp_max, 12),
        kd: uint_to_float(kd, 0.0, r.kd_max, 12),
        tau: uint_to_float(tor, -r.tau_max, r.tau_max, 12),
    }
}

/// A DM feedback frame, decoded.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DmFeedback {
    /// Motor id (low nibble of D0; ARX indexes its table by it).
    pub motor_id: u8,
    /// Error/state nibble (high nibble of D0: 0 disabled, 1 enabled, 8.. faults).
    pub error: u8,
    /// Position, rad (16 b over `±q_max_rad`).
    pub q_rad: f32,
    /// Velocity, rad/s (12 b over `±qd_max_rad_s`).
    pub qd_rad_s: f32,
    /// Torque field (12 b over `±tau_max`), firmware units; the SDK multiplies by its factor.
    pub tau: f32,
    /// MOS temperature, °C (D6).
    pub t_mos_c: u8,
    /// Rotor temperature, °C (D7).
    pub t_rotor_c: u8,
}

/// Packs a DM feedback frame as the motor sends it: `D0 = id | err<<4, D1 = pos>>8, D2 = pos&0xFF,
/// D3 = vel>>4, D4 = (vel&0xF)<<4 | tor>>8, D5 = tor&0xFF, D6 = T_mos, D7 = T_rotor`. The id and
/// error are truncated to 4 bits.
pub fn pack_dm_feedback(fb: &DmFeedback, ranges: &MitRanges) -> [u8; 8] {
    let r = ranges;
    let pos = float_to_uint(fb.q_rad, -r.q_max_rad, r.q_max_rad, 16);
    let vel = float_to_uint(fb.qd_rad_s, -r.qd_max_rad_s, r.qd_max_rad_s, 12);
    let tor = float_to_uint(fb.tau, -r.tau_max, r.tau_max, 12);
    [
        (fb.motor_id & 0xF) | ((fb.error & 0xF) << 4),
        (pos >> 8) as u8,
        (pos & 0xFF) as u8,
        (vel >> 4) as u8,
        (((vel & 0xF) << 4) | (tor >> 8)) as u8,
        (tor & 0xFF) as u8,
        fb.t_mos_c,
        fb.t_rotor_c,
    ]
}

/// Unpacks a DM feedback frame (`DM_can_data_repack`).
pub fn unpack_dm_feedback(d: &[u8; 8], ranges: &MitRanges) -> DmFeedback {
    let r = ranges;
    let b = |i: usize| u32::from(d[i]);
    let pos = (b(1) << 8) | b(2);
    let vel = (b(3) << 4) | (b(4) >> 4);
    let tor = ((b(4) & 0xF) << 8) | b(5);
    DmFeedback {
        motor_id: d[0] & 0xF,
        error: d[0] >> 4,
        q_rad: uint_to_float(pos, -r.q_max_rad, r.q_max_rad, 16),
        qd_rad_s: uint_to_float(vel, -r.qd_max_rad_s, r.qd_max_rad_s, 12),
        tau: uint_to_float(tor, -r.tau_max, r.tau_max, 12),
        t_mos_c: d[6],
        t_rotor_c: d[7],
    }
}

/// Packs an EC-A4310 MIT command (`send_motor_ctrl_cmd`): kp 12 b, kd 9 b, pos 16 b, spd 12 b,
/// tor 12 b as `D0 = kp>>7 (top 3 bits 000 = MIT), D1 = (kp&0x7F)<<1 | (kd>>8)&1, D2 = kd&0xFF,
/// D3 = pos>>8, D4 = pos&0xFF, D5 = spd>>4, D6 = (spd&0xF)<<4 | tor>>8, D7 = tor&0xFF`. The torque
/// field is a current over `±tau_max` A.
pub fn pack_ec_command(cmd: &MitCommand, ranges: &MitRanges) -> [u8; 8] {
    let r = ranges;
    let kp = float_to_uint(cmd.kp, 0.0, r.kp_max, 12);
    let kd = float_to_uint(cmd.kd, 0.0, r.kd_max, 9);
    let pos = float_to_uint(cmd.q_rad, -r.q_max_rad, r.q_max_rad, 16);
    let spd = float_to_uint(cmd.qd_rad_s, -r.qd_max_rad_s, r.qd_max_rad_s, 12);
    let tor = float_to_uint(cmd.tau, -r.tau_max, r.tau_max, 12);
    [
        (kp >> 7) as u8,
        (((kp & 0x7F) << 1) | ((kd >> 8) & 1)) as u8,
        (kd & 0xFF) as u8,
        (pos >> 8) as u8,
        (pos & 0xFF) as u8,
        (spd >> 4) as u8,
        (((spd & 0xF) << 4) | (tor >> 8)) as u8,
        (tor & 0xFF) as u8,
    ]
}

/// Unpacks an EC-A4310 MIT command frame. `None` when the top 3 bits of D0 are not 000 (not an
/// MIT command).
pub fn unpack_ec_command(d: &[u8; 8], ranges: &MitRanges) -> Option<MitCommand> {
    if d[0] >> 5 != 0 {
        return None;
    }
    let r = ranges;
    let b = |i: usize| u32::from(d[i]);
    let kp = ((b(0) & 0x1F) << 7) | (b(1) >> 1);
    let kd = ((b(1) & 1) << 8) | b(2);
    let pos = (b(3) << 8) | b(4);
    let spd = (b(5) << 4) | (b(6) >> 4);
    let tor = ((b(6) & 0xF) << 8) | b(7);
    Some(MitCommand {
        q_rad: uint_to_float(pos, -r.q_max_rad, r.q_max_rad, 16),
        qd_rad_s: uint_to_float(spd, -r.qd_max_rad_s, r.qd_max_rad_s, 12),
        kp: uint_to_float(kp, 0.0, r.kp_max, 12),
        kd: uint_to_float(kd, 0.0, r.kd_max, 9),
        tau: uint_to_float(tor, -r.tau_max, r.tau_max, 12),
    })
}

/// An EC-A4310 feedback frame of acknowledgement type 1, decoded.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EcFeedback {
    /// Error bits (low 5 bits of D0).
    pub error: u8,
    /// Position, rad (16 b over `±q_max_rad`).
    pub q_rad: f32,
    /// Velocity, rad/s (12 b over `±qd_max_rad_s`).
    pub qd_rad_s: f32,
    /// Current, A (12 b over `±tau_max`); the SDK multiplies it by 1.96.
    pub current_a: f32,
    /// Temperature, °C: `(D6 − 50)/2`.
    pub temperature_c: f32,
}

/// Packs an EC-A4310 type-1 feedback frame (`RV_can_data_repack`, response mode):
/// `D0 = 1<<5 | error, D1 = pos>>8, D2 = pos&0xFF, D3 = spd>>4, D4 = (spd&0xF)<<4 | cur>>8,
/// D5 = cur&0xFF, D6 = 2·T + 50, D7 = 0`. The temperature is rounded and clamped to a byte.
pub fn pack_ec_feedback(fb: &EcFeedback, ranges: &MitRanges) -> [u8; 8] {
    let r = ranges;
    let pos = float_to_uint(fb.q_rad, -r.q_max_rad, r.q_max_rad, 16);
    let spd = float_to_uint(fb.qd_rad_s, -r.qd_max_rad_s, r.qd_max_rad_s, 12);
    let cur = float_to_uint(fb.current_a, -r.tau_max, r.tau_max, 12);
    let temp = (fb.temperature_c * 2.0 + 50.0).round().clamp(0.0, 255.0) as u8;
    [
        (1 << 5) | (fb.error & 0x1F),
        (pos >> 8) as u8,
        (pos & 0xFF) as u8,
        (spd >> 4) as u8,
        (((spd & 0xF) << 4) | (cur >> 8)) as u8,
        (cur & 0xFF) as u8,
        temp,
        0,
    ]
}

/// Unpacks an EC-A4310 feedback frame. `None` unless the acknowledgement type (`D0 >> 5`) is 1.
pub fn unpack_ec_feedback(d: &[u8; 8], ranges: &MitRanges) -> Option<EcFeedback> {
    if d[0] >> 5 != 1 {
        return None;
    }
    let r = ranges;
    let b = |i: usize| u32::from(d[i]);
    let pos = (b(1) << 8) | b(2);
    let spd = (b(3) << 4) | (b(4) >> 4);
    let cur = ((b(4) & 0xF) << 8) | b(5);
    Some(EcFeedback {
        error: d[0] & 0x1F,
        q_rad: uint_to_float(pos, -r.q_max_rad, r.q_max_rad, 16),
        qd_rad_s: uint_to_float(spd, -r.qd_max_rad_s, r.qd_max_rad_s, 12),
        current_a: uint_to_float(cur, -r.tau_max, r.tau_max, 12),
        temperature_c: (f32::from(d[6]) - 50.0) / 2.0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const DM: MitRanges = MitRanges {
        q_max_rad: 12.5,
        qd_max_rad_s: 45.0,
        kp_max: 500.0,
        kd_max: 5.0,
        tau_max: 18.0,
    };

    #[test]
    fn packing_truncates_and_clamps_at_the_range_limits() {
        assert_eq!(float_to_uint(-12.5, -12.5, 12.5, 16), 0);
        assert_eq!(float_to_uint(12.5, -12.5, 12.5, 16), 65535);
        assert_eq!(float_to_uint(-100.0, -12.5, 12.5, 16), 0);
        assert_eq!(float_to_uint(100.0, -12.5, 12.5, 16), 65535);
        assert_eq!(float_to_uint(f32::NAN, -18.0, 18.0, 12), 0);
        // 0 over ±18 in 12 bits: 18·4095/36 = 2047.5, truncated to 2047, so zero decodes half an
        // LSB low: 2047·36/4095 − 18 = −0.004396.
        assert_eq!(float_to_uint(0.0, -18.0, 18.0, 12), 2047);
        let zero = uint_to_float(2047, -18.0, 18.0, 12);
        assert!((zero + 18.0 / 4095.0).abs() < 1e-6, "{zero}");
        // Just below the top: (17.99 + 18)·4095/36 = 4093.86 → 4093; only +18 itself reaches 4095.
        assert_eq!(float_to_uint(17.99, -18.0, 18.0, 12), 4093);
        assert_eq!(uint_to_float(4095, -18.0, 18.0, 12), 18.0);
        assert_eq!(uint_to_float(0, -18.0, 18.0, 12), -18.0);
    }

    #[test]
    fn dm_command_bytes_match_the_layout() {
        // pos  1.0 : (1 + 12.5)·65535/25 = 35388.9 → 35388 = 0x8A3C
        // vel −2.0 : (−2 + 45)·4095/90   = 1956.5  → 1956  = 0x7A4
        // kp  30   : 30·4095/500          = 245.7   → 245   = 0x0F5
        // kd   1   : 1·4095/5             = 819     → 819   = 0x333
        // tor  3.0 : (3 + 18)·4095/36     = 2388.75 → 2388  = 0x954
        // D0 = 0x8A, D1 = 0x3C, D2 = 0x7A, D3 = 0x4<<4 | 0x0 = 0x40, D4 = 0xF5,
        // D5 = 0x33, D6 = 0x3<<4 | 0x9 = 0x39, D7 = 0x54.
        let cmd = MitCommand {
            q_rad: 1.0,
            qd_rad_s: -2.0,
            kp: 30.0,
            kd: 1.0,
            tau: 3.0,
        };
        let bytes = pack_dm_command(&cmd, &DM);
        assert_eq!(bytes, [0x8A, 0x3C, 0x7A, 0x40, 0xF5, 0x33, 0x39, 0x54]);
        let back = unpack_dm_command(&bytes, &DM);
        // Decoding loses at most one LSB per field (truncation).
        assert!((back.q_rad - 1.0).abs() <= 25.0 / 65535.0);
        assert!((back.qd_rad_s + 2.0).abs() <= 90.0 / 4095.0);
        assert!((back.kp - 30.0).abs() <= 500.0 / 4095.0);
        assert!((back.kd - 1.0).abs() <= 5.0 / 4095.0 + 1e-6);
        assert!((back.tau - 3.0).abs() <= 36.0 / 4095.0);
        assert_eq!(pack_dm_command(&back, &DM)[..7], bytes[..7]);
    }

    #[test]
    fn dm_command_of_the_default_hold_matches_the_layout() {
        // pos 0: 12.5·65535/25 = 32767.5 → 0x7FFF; vel 0: 45·4095/90 = 2047.5 → 0x7FF;
        // kp 80: 80·4095/500 = 655.2 → 0x28F; kd 2: 2·4095/5 = 1638 → 0x666; tor 0 → 0x7FF.
        // D3 = 0xF<<4 | 0x2 = 0xF2, D6 = 0x6<<4 | 0x7 = 0x67.
        let cmd = MitCommand {
            q_rad: 0.0,
            qd_rad_s: 0.0,
            kp: 80.0,
            kd: 2.0,
            tau: 0.0,
        };
        assert_eq!(
            pack_dm_command(&cmd, &DM),
            [0x7F, 0xFF, 0x7F, 0xF2, 0x8F, 0x66, 0x67, 0xFF]
        );
    }

    #[test]
    fn dm_feedback_bytes_match_the_layout() {
        // id 5, err 1 → D0 = 0x15.
        // pos −0.5: (12)·65535/25 = 31456.8 → 31456 = 0x7AE0
        // vel  0.3: (45.3)·4095/90 = 2061.15 → 2061 = 0x80D
        // tor −1.0: (17)·4095/36 = 1933.75 → 1933 = 0x78D
        // D3 = 0x80, D4 = 0xD<<4 | 0x7 = 0xD7, D5 = 0x8D; temperatures 40, 45.
        let fb = DmFeedback {
            motor_id: 5,
            error: 1,
            q_rad: -0.5,
            qd_rad_s: 0.3,
            tau: -1.0,
            t_mos_c: 40,
            t_rotor_c: 45,
        };
        let bytes = pack_dm_feedback(&fb, &DM);
        assert_eq!(bytes, [0x15, 0x7A, 0xE0, 0x80, 0xD7, 0x8D, 40, 45]);
        let back = unpack_dm_feedback(&bytes, &DM);
        assert_eq!(
            (back.motor_id, back.error, back.t_mos_c, back.t_rotor_c),
            (5, 1, 40, 45)
        );
        // 1933·36/4095 − 18 = −1.00659: one truncation step below −1.
        assert!(
            (back.tau - (1933.0 * 36.0 / 4095.0 - 18.0)).abs() < 1e-5,
            "{}",
            back.tau
        );
        assert!((back.q_rad - (31456.0 * 25.0 / 65535.0 - 12.5)).abs() < 1e-5);
        assert!((back.qd_rad_s - (2061.0 * 90.0 / 4095.0 - 45.0)).abs() < 1e-5);
    }

    #[test]
    fn ec_command_bytes_match_the_layout() {
        let ec = MotorKind::EcA4310.ranges();
        // kp 80 : 80·4095/500 = 655.2 → 655 = 0x28F (12 b); kp>>7 = 5, kp&0x7F = 0x0F
        // kd 2  : 2·511/5 = 204.4 → 204 = 0x0CC (9 b)
        // pos 0 : 32767 = 0x7FFF; spd 1.0: (19)·4095/36 = 2161.25 → 2161 = 0x871
        // tor 2.0 A: (32)·4095/60 = 2184 → 0x888
        // D0 = 0x05, D1 = 0x0F<<1 | 0 = 0x1E, D2 = 0xCC, D3 = 0x7F, D4 = 0xFF, D5 = 0x87,
        // D6 = 0x1<<4 | 0x8 = 0x18, D7 = 0x88.
        let cmd = MitCommand {
            q_rad: 0.0,
            qd_rad_s: 1.0,
            kp: 80.0,
            kd: 2.0,
            tau: 2.0,
        };
        let bytes = pack_ec_command(&cmd, &ec);
        assert_eq!(bytes, [0x05, 0x1E, 0xCC, 0x7F, 0xFF, 0x87, 0x18, 0x88]);
        let back = unpack_ec_command(&bytes, &ec).unwrap();
        assert!((back.kp - 655.0 * 500.0 / 4095.0).abs() < 1e-4);
        assert!((back.kd - 204.0 * 5.0 / 511.0).abs() < 1e-5);
        assert!((back.tau - (2184.0 * 60.0 / 4095.0 - 30.0)).abs() < 1e-5);
        assert!(unpack_ec_command(&[0x20, 0, 0, 0, 0, 0, 0, 0], &ec).is_none());
    }

    #[test]
    fn ec_feedback_bytes_match_the_layout() {
        let ec = MotorKind::EcA4310.ranges();
        // err 0 → D0 = 0x20. pos 0.25: (12.75)·65535/25 = 33422.85 → 33422 = 0x828E
        // spd −1.0: (17)·4095/36 = 1933.75 → 1933 = 0x78D
        // cur 1.5 A: (31.5)·4095/60 = 2149.875 → 2149 = 0x865
        // D3 = 0x78, D4 = 0xD<<4 | 0x8 = 0xD8, D5 = 0x65; temp 35 °C → 2·35 + 50 = 120.
        let fb = EcFeedback {
            error: 0,
            q_rad: 0.25,
            qd_rad_s: -1.0,
            current_a: 1.5,
            temperature_c: 35.0,
        };
        let bytes = pack_ec_feedback(&fb, &ec);
        assert_eq!(bytes, [0x20, 0x82, 0x8E, 0x78, 0xD8, 0x65, 120, 0]);
        let back = unpack_ec_feedback(&bytes, &ec).unwrap();
        assert!((back.current_a - (2149.0 * 60.0 / 4095.0 - 30.0)).abs() < 1e-5);
        assert_eq!(back.temperature_c, 35.0);
        assert!(unpack_ec_feedback(&[0x40, 0, 0, 0, 0, 0, 0, 0], &ec).is_none());
    }

    #[test]
    fn sdk_factors_are_the_arx5_sdk_constants() {
        assert_eq!(MotorKind::DmJ4340.sdk_command_factor(), 1.0);
        assert_eq!(MotorKind::DmJ4310.sdk_feedback_factor(), 0.424);
        assert!((MotorKind::EcA4310.sdk_feedback_factor() - 1.96).abs() < 1e-6);
        assert_eq!(MotorKind::EcA4310.sdk_command_factor(), 1.4);
        assert!(MotorKind::DmJ4310.is_damiao() && !MotorKind::EcA4310.is_damiao());
    }
}
