//! The ARX SDK's joint controller (arx5-sdk `Arx5JointController`, robots.md §1.2), one 500 Hz
//! cycle at a time. One implementation for the real driver ([`super::ArxDriver`]) and the
//! simulator (`copre_sim::sdk` re-exports it).
//!
//! Each [`ArxSdk::step`] takes the state the SDK just read (through the readout model) and the
//! nominal model's gravity torques at the measured position (computed by the caller from the URDF
//! the SDK believes), and returns the MIT setpoints to send:
//! 1. Safety checks on the reading, as `check_joint_state_sanity_` / `over_current_protection_`:
//!    if any joint's `|τ_measured| > joint_torque_max` the over-current counter is incremented,
//!    otherwise it is reset; when it exceeds `over_current_cnt_max` (20), i.e. on the **21st**
//!    consecutive cycle over the limit (42 ms), the controller enters damping. A position beyond
//!    the limits by more than π, or a torque above 100 × its limit, enters damping at once.
//! 2. The target: the user's command, interpolated linearly from where the interpolation was
//!    when it was set (its position the output's, its velocity and feed-forward the interpolated
//!    user values, gravity compensation excluded, as arx5-sdk's interpolator keeps them) to the
//!    command at its timestamp (a timestamp not in the future applies at once).
//! 3. Position: clipped to `[pos_min, pos_max]`; where `kp > 0` rate-limited against the previous
//!    output, `|Δq_cmd| ≤ joint_vel_max · dt`; where `kp = 0` replaced by the measured position.
//! 4. Torque: feed-forward plus gravity compensation, clipped to `±joint_torque_max`.
//!
//! Damping (`enter_emergency_state_`) is latched: kp = 0, kd = default_kd with `kd[1]` × 3,
//! `kd[2]` × 3, `kd[3]` × 1.5 (0-based C++ indices, i.e. joints 2 and 3 × 3 and joint 4 × 1.5),
//! velocity and torque commands 0, no gravity compensation.
//!
//! Note that on the L5 the over-current check can never fire from a reading: the DM torque field
//! saturates at ±18 units, so a J4340 reads at most 18 N·m (limits 30/40/30) and a J4310 at most
//! 7.63 N·m (limits 15/10/10).

use super::MitSetpoint;
use crate::{Error, JointState, Result};

/// The SDK's robot and controller configuration (arx5-sdk `config.h`).
#[derive(Clone, Debug, PartialEq)]
pub struct ArxSdkConfig {
    /// Controller period, s (0.002: 500 Hz).
    pub dt_secs: f64,
    /// Lower position limits, rad.
    pub pos_min_rad: Vec<f64>,
    /// Upper position limits, rad.
    pub pos_max_rad: Vec<f64>,
    /// Velocity limits used for rate limiting, rad/s.
    pub vel_max_rad_s: Vec<f64>,
    /// Torque limits (command clip and over-current threshold), N·m.
    pub torque_max_nm: Vec<f64>,
    /// Default position gains.
    pub default_kp: Vec<f64>,
    /// Default velocity gains.
    pub default_kd: Vec<f64>,
    /// Consecutive over-limit cycles tolerated before damping.
    pub over_current_cnt_max: u32,
    /// Whether gravity compensation is added.
    pub gravity_compensation: bool,
}

impl ArxSdkConfig {
    /// The L5 with `joint_controller_6` defaults.
    // −3.14 is the SDK's literal joint-1 limit, not π.
    #[allow(clippy::approx_constant)]
    pub fn l5() -> Self {
        Self {
            dt_secs: 0.002,
            pos_min_rad: vec![-3.14, -0.05, -0.1, -1.6, -1.57, -2.0],
            pos_max_rad: vec![2.618, 3.50, 3.20, 1.55, 1.57, 2.0],
            vel_max_rad_s: vec![5.0, 5.0, 5.5, 5.5, 5.0, 5.0],
            torque_max_nm: vec![30.0, 40.0, 30.0, 15.0, 10.0, 10.0],
            default_kp: vec![80.0, 70.0, 70.0, 30.0, 30.0, 20.0],
            default_kd: vec![2.0, 2.0, 2.0, 1.0, 1.0, 0.7],
            over_current_cnt_max: 20,
            gravity_compensation: true,
        }
    }

    /// The X5 with `joint_controller_6` defaults: the arx5-sdk's X5 and L5 configurations differ
    /// only in motor types and URDF (robots.md §1.2).
    pub fn x5() -> Self {
        Self::l5()
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.pos_min_rad.len()
    }

    fn validate(&self) -> Result<()> {
        let n = self.dof();
        for (what, v) in [
            ("pos_max_rad", &self.pos_max_rad),
            ("vel_max_rad_s", &self.vel_max_rad_s),
            ("torque_max_nm", &self.torque_max_nm),
            ("default_kp", &self.default_kp),
            ("default_kd", &self.default_kd),
        ] {
            if v.len() != n {
                return Err(Error::DimensionMismatch {
                    what: what.into(),
                    expected: n,
                    got: v.len(),
                });
            }
        }
        if !(self.dt_secs.is_finite() && self.dt_secs > 0.0) {
            return Err(Error::InvalidParameter {
                name: "dt_secs",
                value: self.dt_secs,
                expected: "a finite value > 0",
            });
        }
        Ok(())
    }

    /// The damping gains: kp 0, kd = default_kd with `kd[1]`, `kd[2]` × 3 and `kd[3]` × 1.5.
    pub fn damping_kd(&self) -> Vec<f64> {
        let mut kd = self.default_kd.clone();
        for (i, f) in [(1, 3.0), (2, 3.0), (3, 1.5)] {
            if let Some(k) = kd.get_mut(i) {
                *k *= f;
            }
        }
        kd
    }
}

/// A joint-space target as the user sets it (`set_joint_cmd`).
#[derive(Clone, Debug, PartialEq)]
pub struct SdkCommand {
    /// Target positions, rad.
    pub q_rad: Vec<f64>,
    /// Target velocities, rad/s.
    pub qd_rad_s: Vec<f64>,
    /// Feed-forward torques (on top of gravity compensation), N·m.
    pub tau_ff_nm: Vec<f64>,
}

/// Why the controller is in damping.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DampingCause {
    /// A joint's measured torque stayed above its limit for more than `over_current_cnt_max`
    /// consecutive cycles.
    OverCurrent {
        /// The first joint over its limit in the cycle that tripped.
        joint: usize,
    },
    /// A reading failed the sanity check (position far outside the limits, absurd torque).
    Sanity {
        /// The offending joint.
        joint: usize,
    },
    /// A motor's feedback was missing or stale for more cycles than the driver tolerates
    /// (driver only; the SDK itself never checks).
    LostFeedback {
        /// The joint (index in the arm's joint order; the gripper is the joint count).
        joint: usize,
    },
    /// A motor reported a fault in its feedback frame (DM error nibble 8–E, EC error bits).
    MotorFault {
        /// The joint (as in `LostFeedback`).
        joint: usize,
        /// The error code as the frame carries it.
        code: u8,
    },
    /// The contact detector reported a fault (its input is unusable), so it cannot watch the
    /// arm any more.
    DetectorFault,
    /// The user asked for damping (`set_to_damping`).
    Requested,
}

impl std::fmt::Display for DampingCause {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::OverCurrent { joint } => {
                write!(f, "over-current on joint {joint} (zero-based index)")
            }
            Self::Sanity { joint } => write!(f, "an implausible reading of joint {joint}"),
            Self::LostFeedback { joint } => {
                write!(f, "lost or stale feedback from the motor of joint {joint}")
            }
            Self::MotorFault { joint, code } => {
                write!(
                    f,
                    "the motor of joint {joint} reported fault code 0x{code:X}"
                )
            }
            Self::DetectorFault => write!(f, "the contact detector's input became unusable"),
            Self::Requested => write!(f, "damping was requested"),
        }
    }
}

/// The controller's mode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SdkMode {
    /// Normal position control.
    Control,
    /// Latched emergency damping.
    Damping(DampingCause),
}

/// The ARX SDK joint controller.
#[derive(Clone, Debug)]
pub struct ArxSdk {
    config: ArxSdkConfig,
    kp: Vec<f64>,
    kd: Vec<f64>,
    /// Target being interpolated towards, and the interpolation's start.
    target: SdkCommand,
    from: SdkCommand,
    from_t_secs: f64,
    target_t_secs: f64,
    /// The previous cycle's output command.
    output: SdkCommand,
    over_current_cnt: u32,
    mode: SdkMode,
    t_secs: f64,
}

impl ArxSdk {
    /// A controller holding the measured position `q_rad` with the default gains.
    pub fn new(config: ArxSdkConfig, q_rad: &[f64]) -> Result<Self> {
        config.validate()?;
        let n = config.dof();
        if q_rad.len() != n {
            return Err(Error::DimensionMismatch {
                what: "q_rad".into(),
                expected: n,
                got: q_rad.len(),
            });
        }
        let hold = SdkCommand {
            q_rad: q_rad.to_vec(),
            qd_rad_s: vec![0.0; n],
            tau_ff_nm: vec![0.0; n],
        };
        Ok(Self {
            kp: config.default_kp.clone(),
            kd: config.default_kd.clone(),
            target: hold.clone(),
            from: hold.clone(),
            from_t_secs: 0.0,
            target_t_secs: 0.0,
            output: hold,
            over_current_cnt: 0,
            mode: SdkMode::Control,
            t_secs: 0.0,
            config,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &ArxSdkConfig {
        &self.config
    }

    /// The current mode.
    pub fn mode(&self) -> SdkMode {
        self.mode
    }

    /// Consecutive cycles with a joint over its torque limit so far.
    pub fn over_current_count(&self) -> u32 {
        self.over_current_cnt
    }

    /// Controller time, s (cycles × dt).
    pub fn t_secs(&self) -> f64 {
        self.t_secs
    }

    /// The gains in force.
    pub fn gains(&self) -> (&[f64], &[f64]) {
        (&self.kp, &self.kd)
    }

    /// The previous cycle's output command.
    pub fn output(&self) -> &SdkCommand {
        &self.output
    }

    /// Enters the latched damping state now (`set_to_damping`, or a driver's safety reaction);
    /// the next [`step`](Self::step) sends the damping setpoints. A controller already in
    /// damping keeps its first cause.
    pub fn enter_damping(&mut self, cause: DampingCause) {
        if self.mode == SdkMode::Control {
            self.mode = SdkMode::Damping(cause);
        }
    }

    /// Sets the gains (`set_gain`). Ignored in damping. Like the SDK, refuses a kp above 1 while any
    /// joint is more than 0.2 rad from its commanded position (measured `q_rad`), which would jerk
    /// the arm; returns whether the gains were taken.
    pub fn set_gains(&mut self, kp: &[f64], kd: &[f64], q_rad: &[f64]) -> Result<bool> {
        let n = self.config.dof();
        for (what, v) in [("kp", kp), ("kd", kd), ("q_rad", q_rad)] {
            if v.len() != n {
                return Err(Error::DimensionMismatch {
                    what: what.into(),
                    expected: n,
                    got: v.len(),
                });
            }
        }
        if matches!(self.mode, SdkMode::Damping(_)) {
            return Ok(false);
        }
        let max_err = q_rad
            .iter()
            .zip(&self.output.q_rad)
            .map(|(q, c)| (q - c).abs())
            .fold(0.0, f64::max);
        if kp.iter().any(|&k| k > 1.0) && max_err > 0.2 {
            return Ok(false);
        }
        self.kp = kp.to_vec();
        self.kd = kd.to_vec();
        Ok(true)
    }

    /// Sets the target (`set_joint_cmd`). With `t_target_secs` in the future the output moves
    /// linearly from its current value to `cmd` by then; otherwise `cmd` applies from the next
    /// cycle. Either way the rate limit still applies.
    pub fn set_command(&mut self, cmd: &SdkCommand, t_target_secs: Option<f64>) -> Result<()> {
        let n = self.config.dof();
        for (what, v) in [
            ("q_rad", &cmd.q_rad),
            ("qd_rad_s", &cmd.qd_rad_s),
            ("tau_ff_nm", &cmd.tau_ff_nm),
        ] {
            if v.len() != n {
                return Err(Error::DimensionMismatch {
                    what: what.into(),
                    expected: n,
                    got: v.len(),
                });
            }
        }
        // Start from the interpolator's own state: the output position (clipped and
        // rate-limited), but the user-level velocity and feed-forward, without the gravity
        // compensation the output carries (starting from the output's torque would add gravity
        // twice at the start of every interpolation).
        let current = self.interpolated_target();
        self.from = SdkCommand {
            q_rad: self.output.q_rad.clone(),
            qd_rad_s: current.qd_rad_s,
            tau_ff_nm: current.tau_ff_nm,
        };
        self.from_t_secs = self.t_secs;
        self.target = cmd.clone();
        self.target_t_secs = t_target_secs.unwrap_or(self.t_secs).max(self.t_secs);
        Ok(())
    }

    fn interpolated_target(&self) -> SdkCommand {
        let span = self.target_t_secs - self.from_t_secs;
        if span <= 0.0 || self.t_secs >= self.target_t_secs {
            return self.target.clone();
        }
        let a = ((self.t_secs - self.from_t_secs) / span).clamp(0.0, 1.0);
        let lerp = |x: &[f64], y: &[f64]| x.iter().zip(y).map(|(x, y)| x + a * (y - x)).collect();
        SdkCommand {
            q_rad: lerp(&self.from.q_rad, &self.target.q_rad),
            qd_rad_s: lerp(&self.from.qd_rad_s, &self.target.qd_rad_s),
            tau_ff_nm: lerp(&self.from.tau_ff_nm, &self.target.tau_ff_nm),
        }
    }

    fn check_reading(&mut self, measured: &JointState) {
        let c = &self.config;
        for j in 0..c.dof() {
            let q = measured.q_rad[j];
            let tau = measured.tau_nm[j];
            let insane = !q.is_finite()
                || q < c.pos_min_rad[j] - std::f64::consts::PI
                || q > c.pos_max_rad[j] + std::f64::consts::PI
                || !tau.is_finite()
                || tau.abs() > 100.0 * c.torque_max_nm[j];
            if insane {
                self.mode = SdkMode::Damping(DampingCause::Sanity { joint: j });
                return;
            }
        }
        let over = (0..c.dof()).find(|&j| measured.tau_nm[j].abs() > c.torque_max_nm[j]);
        match over {
            Some(joint) => {
                self.over_current_cnt += 1;
                if self.over_current_cnt > c.over_current_cnt_max {
                    self.mode = SdkMode::Damping(DampingCause::OverCurrent { joint });
                }
            }
            None => self.over_current_cnt = 0,
        }
    }

    /// One controller cycle: checks `measured` (the SDK's reading), advances `dt`, and returns the
    /// setpoint for each motor. `gravity_nm` is the nominal model's gravity torque at
    /// `measured.q_rad` (ignored when gravity compensation is off or in damping).
    pub fn step(&mut self, measured: &JointState, gravity_nm: &[f64]) -> Result<Vec<MitSetpoint>> {
        let n = self.config.dof();
        for (what, got) in [
            ("measured.q_rad", measured.q_rad.len()),
            ("measured.qd_rad_s", measured.qd_rad_s.len()),
            ("measured.tau_nm", measured.tau_nm.len()),
            ("gravity_nm", gravity_nm.len()),
        ] {
            if got != n {
                return Err(Error::DimensionMismatch {
                    what: what.into(),
                    expected: n,
                    got,
                });
            }
        }
        if self.mode == SdkMode::Control {
            self.check_reading(measured);
        }
        self.t_secs += self.config.dt_secs;

        if let SdkMode::Damping(_) = self.mode {
            let kd = self.config.damping_kd();
            self.output = SdkCommand {
                q_rad: measured.q_rad.clone(),
                qd_rad_s: vec![0.0; n],
                tau_ff_nm: vec![0.0; n],
            };
            return Ok((0..n)
                .map(|j| MitSetpoint {
                    q_rad: measured.q_rad[j],
                    qd_rad_s: 0.0,
                    kp: 0.0,
                    kd: kd[j],
                    tau_ff_nm: 0.0,
                })
                .collect());
        }

        let c = &self.config;
        let target = self.interpolated_target();
        let mut out = SdkCommand {
            q_rad: vec![0.0; n],
            qd_rad_s: target.qd_rad_s.clone(),
            tau_ff_nm: vec![0.0; n],
        };
        let mut setpoints = Vec::with_capacity(n);
        for (j, &gravity_j) in gravity_nm.iter().enumerate() {
            let q = if self.kp[j] > 0.0 {
                let clipped = target.q_rad[j].clamp(c.pos_min_rad[j], c.pos_max_rad[j]);
                let step = c.vel_max_rad_s[j] * c.dt_secs;
                let prev = self.output.q_rad[j];
                prev + (clipped - prev).clamp(-step, step)
            } else {
                measured.q_rad[j]
            };
            let gravity = if c.gravity_compensation {
                gravity_j
            } else {
                0.0
            };
            let tau =
                (target.tau_ff_nm[j] + gravity).clamp(-c.torque_max_nm[j], c.torque_max_nm[j]);
            out.q_rad[j] = q;
            out.tau_ff_nm[j] = tau;
            setpoints.push(MitSetpoint {
                q_rad: q,
                qd_rad_s: target.qd_rad_s[j],
                kp: self.kp[j],
                kd: self.kd[j],
                tau_ff_nm: tau,
            });
        }
        self.output = out;
        Ok(setpoints)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reading(q: &[f64], tau: &[f64]) -> JointState {
        JointState {
            t_secs: 0.0,
            q_rad: q.to_vec(),
            qd_rad_s: vec![0.0; q.len()],
            tau_nm: tau.to_vec(),
        }
    }

    #[test]
    fn over_current_enters_damping_on_the_21st_consecutive_cycle() {
        let q = [0.0, 0.5, 0.5, 0.0, 0.0, 0.0];
        let mut sdk = ArxSdk::new(ArxSdkConfig::l5(), &q).unwrap();
        let g = [0.0; 6];
        let over = reading(&q, &[0.0, 41.0, 0.0, 0.0, 0.0, 0.0]);
        let fine = reading(&q, &[0.0; 6]);
        // 15 cycles over, one below (resets the count), then 20 over: still in control.
        for _ in 0..15 {
            sdk.step(&over, &g).unwrap();
        }
        sdk.step(&fine, &g).unwrap();
        assert_eq!(sdk.over_current_count(), 0);
        for k in 1..=20 {
            let sp = sdk.step(&over, &g).unwrap();
            assert_eq!(sdk.mode(), SdkMode::Control, "cycle {k}");
            assert_eq!(sp[0].kp, 80.0);
        }
        // The 21st consecutive cycle trips.
        let sp = sdk.step(&over, &g).unwrap();
        assert_eq!(
            sdk.mode(),
            SdkMode::Damping(DampingCause::OverCurrent { joint: 1 })
        );
        let kd: Vec<f64> = sp.iter().map(|s| s.kd).collect();
        assert_eq!(kd, vec![2.0, 6.0, 6.0, 1.5, 1.0, 0.7]);
        assert!(
            sp.iter()
                .all(|s| s.kp == 0.0 && s.tau_ff_nm == 0.0 && s.qd_rad_s == 0.0)
        );
        // Latched: a fine reading does not bring it back, nor do new gains.
        sdk.step(&fine, &g).unwrap();
        assert!(matches!(sdk.mode(), SdkMode::Damping(_)));
        assert!(!sdk.set_gains(&[80.0; 6], &[2.0; 6], &q).unwrap());
    }

    #[test]
    fn position_command_is_clipped_and_rate_limited() {
        let q0 = [0.0; 6];
        let mut sdk = ArxSdk::new(ArxSdkConfig::l5(), &q0).unwrap();
        let target = SdkCommand {
            q_rad: vec![1.0, 10.0, 0.0, -0.001, 0.0, 0.0],
            qd_rad_s: vec![0.0; 6],
            tau_ff_nm: vec![0.0; 6],
        };
        sdk.set_command(&target, None).unwrap();
        let r = reading(&q0, &[0.0; 6]);
        let sp = sdk.step(&r, &[0.0; 6]).unwrap();
        // Joint 1: 5 rad/s · 2 ms = 0.01 rad per cycle; joint 4: within one step, taken whole.
        assert!((sp[0].q_rad - 0.01).abs() < 1e-12);
        assert!((sp[3].q_rad + 0.001).abs() < 1e-12);
        for _ in 0..399 {
            sdk.step(&r, &[0.0; 6]).unwrap();
        }
        let out = sdk.output();
        // 400 cycles allow 4 rad of travel: joint 1 has stopped at its target (after 100 cycles)
        // joint 2 stops at its upper limit 3.50.
        assert!((out.q_rad[0] - 1.0).abs() < 1e-12);
        assert!((out.q_rad[1] - 3.50).abs() < 1e-12);
    }

    #[test]
    fn interpolates_to_a_timed_command_and_adds_clipped_gravity() {
        let q0 = [0.0; 6];
        let mut sdk = ArxSdk::new(ArxSdkConfig::l5(), &q0).unwrap();
        let target = SdkCommand {
            q_rad: vec![0.0, 0.0, 0.0, 0.1, 0.0, 0.0],
            qd_rad_s: vec![0.0; 6],
            tau_ff_nm: vec![0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
        };
        sdk.set_command(&target, Some(0.1)).unwrap();
        let r = reading(&q0, &[0.0; 6]);
        let gravity = [0.0, 50.0, -2.0, 0.0, 0.0, 0.5];
        let mut sp = Vec::new();
        for _ in 0..25 {
            sp = sdk.step(&r, &gravity).unwrap();
        }
        // At t = 50 ms the interpolation is half way: joint 4 at 0.05 rad, joint 6 ff 0.5 + 0.5.
        assert!((sp[3].q_rad - 0.05).abs() < 1e-9, "{}", sp[3].q_rad);
        assert!((sp[5].tau_ff_nm - 1.0).abs() < 1e-9);
        // Gravity 50 N·m on joint 2 is clipped to its 40 N·m limit.
        assert_eq!(sp[1].tau_ff_nm, 40.0);
        assert_eq!(sp[2].tau_ff_nm, -2.0);
    }

    /// Regression: a new command started its interpolation from the output's torque, which
    /// includes the gravity compensation, so every command of a stream re-added gravity at the
    /// start of its period (up to twice the holding torque, 2.5 N·m too much on average at the
    /// L5's elbow) and the arm rose 15 mm under a hold.
    #[test]
    fn repeated_hold_commands_keep_the_gravity_feed_forward() {
        let q0 = [0.0, 0.9, 0.7, -1.0, 0.0, 0.0];
        let mut sdk = ArxSdk::new(ArxSdkConfig::l5(), &q0).unwrap();
        let hold = SdkCommand {
            q_rad: q0.to_vec(),
            qd_rad_s: vec![0.0; 6],
            tau_ff_nm: vec![0.0, 0.0, 0.0, 0.0, 0.0, 0.2],
        };
        let r = reading(&q0, &[0.0; 6]);
        let gravity = [0.0, -0.7, 5.0, 0.6, 0.0, 0.0];
        for k in 0..200 {
            if k % 16 == 0 {
                sdk.set_command(&hold, Some(sdk.t_secs() + 0.032)).unwrap();
            }
            let sp = sdk.step(&r, &gravity).unwrap();
            if k >= 16 {
                for j in 0..6 {
                    assert!(
                        (sp[j].tau_ff_nm - gravity[j] - hold.tau_ff_nm[j]).abs() < 1e-12,
                        "cycle {k} joint {j}: {}",
                        sp[j].tau_ff_nm
                    );
                }
            }
        }
    }

    #[test]
    fn zero_kp_follows_the_measured_position_and_gains_are_guarded() {
        let q0 = [0.0; 6];
        let mut sdk = ArxSdk::new(ArxSdkConfig::l5(), &q0).unwrap();
        assert!(sdk.set_gains(&[0.0; 6], &[1.0; 6], &q0).unwrap());
        let moved = [0.3, 0.0, 0.0, 0.0, 0.0, 0.0];
        let sp = sdk.step(&reading(&moved, &[0.0; 6]), &[0.0; 6]).unwrap();
        assert_eq!(sp[0].q_rad, 0.3);
        // The output is now at 0.3; a measured 0.6 is 0.3 rad away, so kp 80 is refused.
        let far = [0.6, 0.0, 0.0, 0.0, 0.0, 0.0];
        assert!(!sdk.set_gains(&[80.0; 6], &[2.0; 6], &far).unwrap());
        assert!(sdk.set_gains(&[80.0; 6], &[2.0; 6], &moved).unwrap());
        assert!(sdk.step(&reading(&[0.0; 5], &[0.0; 5]), &[0.0; 6]).is_err());
    }
}
