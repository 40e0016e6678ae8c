//! What the controllers read back: joint position, velocity and the current-derived torque, with
//! the flaws of the real stacks.
//!
//! # ARX (robots.md §1.4, §1.6)
//! Per joint: the motor's true torque `τ` × an unknown calibration gain `g` (seeded, 1 ± 10 %) ÷ the
//! SDK factor = the firmware's torque field, plus current-sensing noise (white, Gaussian, σ in
//! field units); the field is packed into the 12-bit DM feedback field over ±18 (saturating
//! there) and the SDK multiplies the decoded value by its factor. Position and velocity go through
//! the same frame (16 bits over ±12.5 rad, 12 bits over ±45 rad/s, truncating). The EC-A4310 frame
//! is modelled too (current over ±30 A, SDK factor 1.96 on feedback).
//!
//! The noise level is not published for any of these motors (robots.md §3.5). The default,
//! σ = 0.02 field units (2.3 LSB; 0.02 N·m on a J4340, 0.0085 N·m on a J4310), is an assumption.
//!
//! # Per-run offset
//! A motor driver zeroes its current sensors when it powers up; what is left is an offset that
//! differs from one power cycle (one run) to the next. Each run draws one per joint, uniform in
//! ±0.05 field units (ARX: ±0.05 N·m on a J4340, ±0.021 N·m on a J4310) or ±0.03 N·m (G1), from
//! its [`Stream::ReadoutOffset`] stream ([`ArxReadout::with_noise_seed`]); an instance built
//! without a run seed has none. The magnitudes are assumptions (no source gives them).
//!
//! # G1 (robots.md §2.4)
//! `tau_est` is an `f32` with no fixed quantisation: `g·τ + noise`, with `g` seeded (1 ± 10 %)
//! and σ = 0.03 N·m by default (assumed); `q` and `dq` are `f32`.

use copre_robot::JointState;
use copre_robot::motor_codec::{
    DmFeedback, EcFeedback, MotorKind, pack_dm_feedback, pack_ec_feedback, unpack_dm_feedback,
    unpack_ec_feedback,
};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use crate::rng::{Stream, stream_rng};
use crate::session::LaterSession;
use crate::{Error, Result};

/// Settings of a readout model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReadoutConfig {
    /// Half-width of the uniform per-joint gain spread (0.10: gains in [0.9, 1.1]).
    pub gain_spread: f64,
    /// Noise standard deviation: ARX in torque-field units, G1 in N·m.
    pub noise_sigma: f64,
    /// Half-width of the uniform per-run offset: ARX in torque-field units, G1 in N·m.
    pub offset_spread: f64,
}

impl ReadoutConfig {
    /// This configuration with its noise σ multiplied by `scale`.
    pub fn with_noise_scale(self, scale: f64) -> Self {
        Self {
            noise_sigma: self.noise_sigma * scale,
            ..self
        }
    }

    /// The ARX default: ±10 % gain, σ = 0.02 field units, ±0.05 field units of per-run offset.
    pub const ARX: Self = Self {
        gain_spread: 0.10,
        noise_sigma: 0.02,
        offset_spread: 0.05,
    };
    /// The G1 default: ±10 % gain, σ = 0.03 N·m, ±0.03 N·m of per-run offset.
    pub const G1: Self = Self {
        gain_spread: 0.10,
        noise_sigma: 0.03,
        offset_spread: 0.03,
    };
}

fn check_config(config: &ReadoutConfig) -> Result<()> {
    if !(config.gain_spread.is_finite() && (0.0..1.0).contains(&config.gain_spread)) {
        return Err(Error::InvalidParameter {
            name: "gain_spread",
            value: config.gain_spread,
            expected: "a fraction in [0, 1)",
        });
    }
    if !(config.offset_spread.is_finite() && config.offset_spread >= 0.0) {
        return Err(Error::InvalidParameter {
            name: "offset_spread",
            value: config.offset_spread,
            expected: "a finite value ≥ 0",
        });
    }
    if !(config.noise_sigma.is_finite() && config.noise_sigma >= 0.0) {
        return Err(Error::InvalidParameter {
            name: "noise_sigma",
            value: config.noise_sigma,
            expected: "a finite value ≥ 0",
        });
    }
    Ok(())
}

/// Per-joint gains `1 + U(−spread, spread)` from the instance's gain stream.
fn draw_gains(dof: usize, spread: f64, seed: u64) -> Vec<f64> {
    let mut rng = stream_rng(seed, Stream::ReadoutGain);
    (0..dof)
        .map(|_| {
            if spread > 0.0 {
                1.0 + rng.random_range(-spread..=spread)
            } else {
                1.0
            }
        })
        .collect()
}

/// Per-joint offsets `U(−spread, spread)` from the run's offset stream.
fn draw_offsets(dof: usize, spread: f64, run_seed: u64) -> Vec<f64> {
    let mut rng = stream_rng(run_seed, Stream::ReadoutOffset);
    (0..dof)
        .map(|_| {
            if spread > 0.0 {
                rng.random_range(-spread..=spread)
            } else {
                0.0
            }
        })
        .collect()
}

/// One zero-mean Gaussian sample of standard deviation `sigma`.
fn gaussian(rng: &mut ChaCha8Rng, sigma: f64) -> f64 {
    let z: f64 = rng.sample(StandardNormal);
    sigma * z
}

fn check_len(what: &'static str, expected: usize, got: usize) -> Result<()> {
    if expected == got {
        Ok(())
    } else {
        Err(Error::DimensionMismatch {
            what,
            expected,
            got,
        })
    }
}

/// The ARX SDK's view of its motors.
#[derive(Clone, Debug)]
pub struct ArxReadout {
    kinds: Vec<MotorKind>,
    motor_ids: Vec<u8>,
    gains: Vec<f64>,
    noise_sigma: f64,
    offset_spread: f64,
    offsets: Vec<f64>,
    rng: ChaCha8Rng,
}

impl ArxReadout {
    /// The L5's motors (J4340 × 3, J4310 × 3) with CAN ids 1, 2, 4, 5, 6, 7.
    pub const L5_MOTORS: [MotorKind; 6] = [
        MotorKind::DmJ4340,
        MotorKind::DmJ4340,
        MotorKind::DmJ4340,
        MotorKind::DmJ4310,
        MotorKind::DmJ4310,
        MotorKind::DmJ4310,
    ];
    /// CAN ids of the L5's joints.
    pub const L5_MOTOR_IDS: [u8; 6] = [1, 2, 4, 5, 6, 7];

    /// A readout of `kinds` (CAN ids `motor_ids`) for the robot instance `seed`: gains from
    /// [`Stream::ReadoutGain`], noise from [`Stream::ReadoutNoise`].
    pub fn new(
        kinds: &[MotorKind],
        motor_ids: &[u8],
        config: &ReadoutConfig,
        seed: u64,
    ) -> Result<Self> {
        check_len("motor_ids", kinds.len(), motor_ids.len())?;
        check_config(config)?;
        Ok(Self::build(kinds, motor_ids, config, seed))
    }

    fn build(kinds: &[MotorKind], motor_ids: &[u8], config: &ReadoutConfig, seed: u64) -> Self {
        Self {
            kinds: kinds.to_vec(),
            motor_ids: motor_ids.to_vec(),
            gains: draw_gains(kinds.len(), config.gain_spread, seed),
            noise_sigma: config.noise_sigma,
            offset_spread: config.offset_spread,
            offsets: vec![0.0; kinds.len()],
            rng: stream_rng(seed, Stream::ReadoutNoise),
        }
    }

    /// The L5 with the default configuration ([`ReadoutConfig::ARX`]).
    pub fn l5(seed: u64) -> Self {
        Self::build(
            &Self::L5_MOTORS,
            &Self::L5_MOTOR_IDS,
            &ReadoutConfig::ARX,
            seed,
        )
    }

    /// The per-joint calibration gains this instance hides.
    pub fn gains(&self) -> &[f64] {
        &self.gains
    }

    /// The same instance (same gains) in the run `run_seed`: noise from its
    /// [`Stream::ReadoutNoise`] stream and per-joint offsets from its [`Stream::ReadoutOffset`]
    /// stream, so that runs of one robot differ in noise and offsets only.
    pub fn with_noise_seed(mut self, run_seed: u64) -> Self {
        self.rng = stream_rng(run_seed, Stream::ReadoutNoise);
        self.offsets = draw_offsets(self.kinds.len(), self.offset_spread, run_seed);
        self
    }

    /// This run's per-joint offsets, field units.
    pub fn offsets(&self) -> &[f64] {
        &self.offsets
    }

    /// The same readout in a run of a later session ([`crate::session`]): offsets from the
    /// session's power cycle and each gain times the warm motor's reading factor.
    pub fn in_session(mut self, session: &LaterSession, instance_seed: u64) -> Self {
        self.offsets = draw_offsets(self.kinds.len(), self.offset_spread, session.session_seed);
        let factors = session.reading_factors(instance_seed, self.kinds.len());
        for (g, f) in self.gains.iter_mut().zip(factors) {
            *g *= f;
        }
        self
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.kinds.len()
    }

    /// The frame motor `joint` sends for true state `(q, qd)` and true torque `tau_nm`, drawing
    /// one noise sample. Panics if `joint ≥ dof()` (a programming error).
    pub fn feedback_frame(
        &mut self,
        joint: usize,
        q_rad: f64,
        qd_rad_s: f64,
        tau_nm: f64,
    ) -> [u8; 8] {
        let kind = self.kinds[joint];
        let ranges = kind.ranges();
        let field = tau_nm * self.gains[joint] / f64::from(kind.sdk_command_factor())
            + self.offsets[joint]
            + gaussian(&mut self.rng, self.noise_sigma);
        if kind.is_damiao() {
            pack_dm_feedback(
                &DmFeedback {
                    motor_id: self.motor_ids[joint],
                    error: 1,
                    q_rad: q_rad as f32,
                    qd_rad_s: qd_rad_s as f32,
                    tau: field as f32,
                    t_mos_c: 35,
                    t_rotor_c: 40,
                },
                &ranges,
            )
        } else {
            pack_ec_feedback(
                &EcFeedback {
                    error: 0,
                    q_rad: q_rad as f32,
                    qd_rad_s: qd_rad_s as f32,
                    current_a: field as f32,
                    temperature_c: 35.0,
                },
                &ranges,
            )
        }
    }

    /// Decodes a feedback frame of `joint` as the SDK does: `(q, qd, τ = field · factor)`; NaNs for
    /// an EC frame of another type. Panics if `joint ≥ dof()`.
    pub fn decode(&self, joint: usize, frame: &[u8; 8]) -> (f64, f64, f64) {
        let kind = self.kinds[joint];
        let ranges = kind.ranges();
        let factor = f64::from(kind.sdk_feedback_factor());
        if kind.is_damiao() {
            let fb = unpack_dm_feedback(frame, &ranges);
            (
                f64::from(fb.q_rad),
                f64::from(fb.qd_rad_s),
                f64::from(fb.tau) * factor,
            )
        } else {
            match unpack_ec_feedback(frame, &ranges) {
                Some(fb) => (
                    f64::from(fb.q_rad),
                    f64::from(fb.qd_rad_s),
                    f64::from(fb.current_a) * factor,
                ),
                None => (f64::NAN, f64::NAN, f64::NAN),
            }
        }
    }

    /// The SDK's joint state at `t_secs` for the true state and motor torques (one value per
    /// joint each).
    pub fn read(
        &mut self,
        t_secs: f64,
        q_rad: &[f64],
        qd_rad_s: &[f64],
        tau_nm: &[f64],
    ) -> Result<JointState> {
        let n = self.dof();
        check_len("q_rad", n, q_rad.len())?;
        check_len("qd_rad_s", n, qd_rad_s.len())?;
        check_len("tau_nm", n, tau_nm.len())?;
        let mut state = JointState {
            t_secs,
            q_rad: Vec::with_capacity(n),
            qd_rad_s: Vec::with_capacity(n),
            tau_nm: Vec::with_capacity(n),
        };
        for j in 0..n {
            let frame = self.feedback_frame(j, q_rad[j], qd_rad_s[j], tau_nm[j]);
            let (q, qd, tau) = self.decode(j, &frame);
            state.q_rad.push(q);
            state.qd_rad_s.push(qd);
            state.tau_nm.push(tau);
        }
        Ok(state)
    }
}

/// The G1's `LowState` view of the right arm's motors.
#[derive(Clone, Debug)]
pub struct G1Readout {
    gains: Vec<f64>,
    noise_sigma: f64,
    offset_spread: f64,
    offsets: Vec<f64>,
    rng: ChaCha8Rng,
}

impl G1Readout {
    /// A readout of `dof` joints for the robot instance `seed`.
    pub fn new(dof: usize, config: &ReadoutConfig, seed: u64) -> Result<Self> {
        check_config(config)?;
        Ok(Self {
            gains: draw_gains(dof, config.gain_spread, seed),
            noise_sigma: config.noise_sigma,
            offset_spread: config.offset_spread,
            offsets: vec![0.0; dof],
            rng: stream_rng(seed, Stream::ReadoutNoise),
        })
    }

    /// The per-joint gains this instance hides.
    pub fn gains(&self) -> &[f64] {
        &self.gains
    }

    /// The same instance (same gains) in the run `run_seed`: noise and per-joint offsets (N·m)
    /// from its streams.
    pub fn with_noise_seed(mut self, run_seed: u64) -> Self {
        self.rng = stream_rng(run_seed, Stream::ReadoutNoise);
        self.offsets = draw_offsets(self.gains.len(), self.offset_spread, run_seed);
        self
    }

    /// This run's per-joint offsets, N·m.
    pub fn offsets(&self) -> &[f64] {
        &self.offsets
    }

    /// The same readout in a run of a later session ([`crate::session`]): offsets from the
    /// session's power cycle and each gain times the warm motor's reading factor.
    pub fn in_session(mut self, session: &LaterSession, instance_seed: u64) -> Self {
        self.offsets = draw_offsets(self.gains.len(), self.offset_spread, session.session_seed);
        let factors = session.reading_factors(instance_seed, self.gains.len());
        for (g, f) in self.gains.iter_mut().zip(factors) {
            *g *= f;
        }
        self
    }

    /// The `LowState` joint state at `t_secs`: `q`, `dq` and `tau_est` as `f32`.
    pub fn read(
        &mut self,
        t_secs: f64,
        q_rad: &[f64],
        qd_rad_s: &[f64],
        tau_nm: &[f64],
    ) -> Result<JointState> {
        let n = self.gains.len();
        check_len("q_rad", n, q_rad.len())?;
        check_len("qd_rad_s", n, qd_rad_s.len())?;
        check_len("tau_nm", n, tau_nm.len())?;
        let f = |x: f64| f64::from(x as f32);
        let tau = (0..n)
            .map(|j| {
                f(self.gains[j] * tau_nm[j]
                    + self.offsets[j]
                    + gaussian(&mut self.rng, self.noise_sigma))
            })
            .collect();
        Ok(JointState {
            t_secs,
            q_rad: q_rad.iter().map(|&q| f(q)).collect(),
            qd_rad_s: qd_rad_s.iter().map(|&v| f(v)).collect(),
            tau_nm: tau,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn noiseless(kinds: &[MotorKind]) -> ArxReadout {
        let ids: Vec<u8> = (1..=kinds.len() as u8).collect();
        ArxReadout::new(
            kinds,
            &ids,
            &ReadoutConfig {
                gain_spread: 0.0,
                noise_sigma: 0.0,
                offset_spread: 0.0,
            },
            0,
        )
        .unwrap()
    }

    #[test]
    fn j4310_torque_goes_through_the_field_and_the_factor() {
        // τ = 1.0 N·m on a J4310: field 1/0.424 = 2.35849; (2.35849 + 18)·4095/36 = 2315.78 → 2315;
        // decoded 2315·36/4095 − 18 = 2.35165; × 0.424 = 0.99710 N·m. LSB = 36/4095·0.424 = 3.73 mN·m.
        let mut r = noiseless(&[MotorKind::DmJ4310]);
        let s = r.read(0.0, &[0.0], &[0.0], &[1.0]).unwrap();
        let expected = (2315.0 * 36.0 / 4095.0 - 18.0) * 0.424;
        assert!(
            (s.tau_nm[0] - expected).abs() < 1e-5,
            "{} vs {expected}",
            s.tau_nm[0]
        );
        // One LSB more torque moves the reading by exactly one LSB.
        let lsb = 36.0 / 4095.0 * 0.424;
        let s2 = r.read(0.0, &[0.0], &[0.0], &[1.0 + lsb]).unwrap();
        assert!((s2.tau_nm[0] - s.tau_nm[0] - lsb).abs() < 1e-5);
        // The field saturates at ±18: a J4310 never reads more than 18·0.424 = 7.632 N·m.
        let s3 = r.read(0.0, &[0.0], &[0.0], &[20.0]).unwrap();
        assert!((s3.tau_nm[0] - 18.0 * 0.424).abs() < 1e-5);
    }

    #[test]
    fn position_and_velocity_are_quantised_as_the_dm_frame() {
        let mut r = noiseless(&[MotorKind::DmJ4340]);
        // q = 0.3: (12.8)·65535/25 = 33553.92 → 33553 → 33553·25/65535 − 12.5 = 0.29965 rad.
        // qd = 0.3: (45.3)·4095/90 = 2061.15 → 2061 → 2061·90/4095 − 45 = 0.29670 rad/s.
        let s = r.read(0.0, &[0.3], &[0.3], &[0.0]).unwrap();
        assert!((s.q_rad[0] - (33553.0 * 25.0 / 65535.0 - 12.5)).abs() < 1e-5);
        assert!((s.qd_rad_s[0] - (2061.0 * 90.0 / 4095.0 - 45.0)).abs() < 1e-5);
    }

    #[test]
    fn ec_reading_applies_the_double_factor() {
        // τ = 2.8 N·m: current 2.8/1.4 = 2 A → (32)·4095/60 = 2184 → 2.0 A → × 1.96 = 3.92 N·m.
        let mut r = noiseless(&[MotorKind::EcA4310]);
        let s = r.read(0.0, &[0.0], &[0.0], &[2.8]).unwrap();
        assert!(
            (s.tau_nm[0] - (2184.0 * 60.0 / 4095.0 - 30.0) * 1.96).abs() < 1e-4,
            "{}",
            s.tau_nm[0]
        );
    }

    #[test]
    fn gains_and_noise_are_seeded() {
        let a = ArxReadout::l5(5);
        assert!(a.gains().iter().all(|g| (0.9..=1.1).contains(g)));
        let (mut a, mut b) = (ArxReadout::l5(5), ArxReadout::l5(5));
        let z = [0.1; 6];
        let sa = a.read(0.0, &z, &z, &[1.0; 6]).unwrap();
        let sb = b.read(0.0, &z, &z, &[1.0; 6]).unwrap();
        assert_eq!(sa, sb);
        let sc = ArxReadout::l5(6).read(0.0, &z, &z, &[1.0; 6]).unwrap();
        assert_ne!(sa.tau_nm, sc.tau_nm);
        // Noise std over many reads is close to σ·factor (J4340: 0.02 N·m).
        let mut r = ArxReadout::new(
            &[MotorKind::DmJ4340],
            &[1],
            &ReadoutConfig {
                gain_spread: 0.0,
                noise_sigma: 0.02,
                offset_spread: 0.0,
            },
            9,
        )
        .unwrap();
        let xs: Vec<f64> = (0..4000)
            .map(|_| r.read(0.0, &[0.0], &[0.0], &[1.0]).unwrap().tau_nm[0])
            .collect();
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        let sd = (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / xs.len() as f64).sqrt();
        assert!((sd - 0.02).abs() < 0.003, "{sd}");
        assert!((mean - 1.0).abs() < 0.01, "{mean}");
    }

    #[test]
    fn runs_differ_by_their_offsets_only() {
        let a = ArxReadout::l5(5).with_noise_seed(100);
        let b = ArxReadout::l5(5).with_noise_seed(101);
        assert_eq!(a.gains(), b.gains());
        assert_ne!(a.offsets(), b.offsets());
        assert!(a.offsets().iter().all(|o| o.abs() <= 0.05));
        assert!(ArxReadout::l5(5).offsets().iter().all(|&o| o == 0.0));
        // The offset shifts a J4340 reading by the offset (factor 1.0), up to one LSB.
        let mut r = ArxReadout::new(
            &[MotorKind::DmJ4340],
            &[1],
            &ReadoutConfig {
                gain_spread: 0.0,
                noise_sigma: 0.0,
                offset_spread: 0.05,
            },
            0,
        )
        .unwrap()
        .with_noise_seed(9);
        let o = r.offsets()[0];
        let s = r.read(0.0, &[0.0], &[0.0], &[1.0]).unwrap();
        assert!(
            (s.tau_nm[0] - 1.0 - o).abs() < 36.0 / 4095.0,
            "{} {o}",
            s.tau_nm[0]
        );
    }

    /// In a later session the gains are the instance's times the warm motors' factors, and the
    /// offsets are the session's, the same in each of its runs.
    #[test]
    fn a_later_session_reads_warm_motors_with_the_sessions_offsets() {
        let session = LaterSession {
            after_secs: 3600.0,
            session_seed: 77,
        };
        let factors = session.reading_factors(5, 7);
        let base = G1Readout::new(7, &ReadoutConfig::G1, 5).unwrap();
        let a = base.clone().with_noise_seed(1).in_session(&session, 5);
        let b = base.clone().with_noise_seed(2).in_session(&session, 5);
        for ((g, g0), f) in a.gains().iter().zip(base.gains()).zip(&factors) {
            assert!((g - g0 * f).abs() < 1e-15);
        }
        assert_eq!(a.offsets(), b.offsets());
        assert_ne!(a.offsets(), base.clone().with_noise_seed(1).offsets());
        let arx = ArxReadout::l5(5).with_noise_seed(1);
        let warm = arx.clone().in_session(&session, 5);
        assert!(warm.gains().iter().zip(arx.gains()).all(|(w, c)| w > c));
    }

    #[test]
    fn g1_reading_is_float_with_gain_and_noise() {
        let mut r = G1Readout::new(
            7,
            &ReadoutConfig {
                gain_spread: 0.0,
                noise_sigma: 0.0,
                offset_spread: 0.0,
            },
            1,
        )
        .unwrap();
        let s = r.read(1.0, &[0.1; 7], &[0.2; 7], &[1.2345678; 7]).unwrap();
        assert_eq!(s.tau_nm[0], f64::from(1.2345678f32));
        assert!(r.read(1.0, &[0.1; 6], &[0.2; 7], &[1.0; 7]).is_err());
        let g = G1Readout::new(7, &ReadoutConfig::G1, 3).unwrap();
        assert!(g.gains().iter().all(|x| (0.9..=1.1).contains(x)));
    }
}
