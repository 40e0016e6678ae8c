//! [`ArxDriver`]: the ARX L5 / X5 behind [`Arm`], running the SDK's 500 Hz loop over a
//! [`CanBus`].
//!
//! # One cycle ([`ArxDriver::cycle`], every `sdk.dt_secs` = 2 ms on the bus clock)
//! 1. Wait for the cycle's deadline. A cycle that starts more than one period late counts as a
//!    missed deadline, and the schedule restarts from now (no burst of catch-up cycles).
//! 2. The reading is the latest feedback of every motor. A motor without fresh feedback for more
//!    than `max_missed_cycles` cycles (stale or lost), or one reporting a fault code, puts the
//!    arm into damping ([`DampingCause::LostFeedback`], [`DampingCause::MotorFault`]).
//! 3. Gravity compensation from the URDF at the measured position (`τ_g = g(q)`, RNEA with zero
//!    velocity and acceleration), then the SDK step ([`ArxSdk::step`]: over-current counter,
//!    sanity check, interpolation, position clipping and rate limiting, torque clipping, damping
//!    gains).
//! 4. One MIT frame per motor, joints 1–6 then the gripper, spaced `frame_spacing_secs` (150 µs,
//!    arx5-sdk `communicate_sleep_us`) apart; every feedback frame that arrives meanwhile is
//!    routed by motor id. After the last frame the driver waits up to `reply_timeout_secs`
//!    (300 µs, the SDK's `recv_()` spacing) for the remaining replies.
//!
//! # The user side
//! [`Arm::read_state`] runs cycles until the next sample time (every `sample_period_secs`,
//! 32 ms by default, the paper's ARX interval) and returns the latest reading, stamped with the
//! bus time of the cycle that completed it. [`Arm::send_command`] validates the command against
//! the joint limits ([`JointLimits::validate_command`]; nothing is sent when it fails), refuses
//! commands while in damping, applies new gains through the SDK's `set_gain` guard, and sets the
//! target timestamped one sample period ahead, which the SDK reaches by linear interpolation
//! (the same semantics as the simulator's `SimArm`). The loop runs only while the caller is in
//! `read_state` or `cycle`: a caller must come back within a few cycles or the stale-feedback
//! check damps the arm when it does.

use crate::motor_codec::MotorKind;
use crate::{Arm, Chain, Error, JointCommand, JointLimits, JointState, Result};

use super::frames::{
    DM_MASTER_ID, MotorFeedback, SpecialCommand, command_frame, decode_feedback, feedback_motor_id,
    special_frame,
};
use super::model::{
    GRIPPER_DEFAULT_GAINS, GRIPPER_MOTOR, GRIPPER_MOTOR_ID, GRIPPER_TORQUE_MAX_NM, JOINT_MOTOR_IDS,
};
use super::{
    ArxModel, ArxSdk, ArxSdkConfig, CanBus, DampingCause, MitSetpoint, SdkCommand, SdkMode,
};

/// Settings of an [`ArxDriver`].
#[derive(Clone, Debug, PartialEq)]
pub struct ArxDriverConfig {
    /// Which arm (motor types).
    pub model: ArxModel,
    /// The SDK's limits, gains and period.
    pub sdk: ArxSdkConfig,
    /// Time between two samples [`Arm::read_state`] returns, s (a whole number of cycles).
    pub sample_period_secs: f64,
    /// Time between two command frames within a cycle, s.
    pub frame_spacing_secs: f64,
    /// How long to wait for the last replies after the last frame of a cycle, s.
    pub reply_timeout_secs: f64,
    /// Consecutive cycles a motor may go without fresh feedback before the arm is damped.
    pub max_missed_cycles: u32,
    /// Whether the gripper motor (id 8) is on the bus and driven.
    pub gripper: bool,
    /// The gripper's gains `(kp, kd)`.
    pub gripper_gains: (f64, f64),
    /// The gripper motor's position when fully open, rad (arx5-sdk `gripper_open_readout`:
    /// 5.03 on the L5 and the older X5, robots.md §1.4; negative on the newer reversed grippers).
    pub gripper_open_rad: f64,
    /// The fastest the gripper's setpoint moves toward its target, rad/s (the SDK's
    /// `gripper_vel_max`, 0.3 m/s of the 0.088 m stroke over 5.03 rad: 17.1 rad/s).
    pub gripper_speed_rad_s: f64,
    /// How long [`ArxDriver::connect`] waits for every motor's first feedback, s.
    pub connect_timeout_secs: f64,
}

impl ArxDriverConfig {
    /// The SDK's defaults for `model`: 500 Hz, 150 µs frame spacing, 300 µs reply wait, damping
    /// after 5 cycles (10 ms) without feedback, the gripper on, 32 ms samples.
    pub fn new(model: ArxModel) -> Self {
        Self {
            model,
            sdk: model.sdk_config(),
            sample_period_secs: 0.032,
            frame_spacing_secs: 150e-6,
            reply_timeout_secs: 300e-6,
            max_missed_cycles: 5,
            gripper: true,
            gripper_gains: GRIPPER_DEFAULT_GAINS,
            gripper_open_rad: 5.03,
            gripper_speed_rad_s: 0.3 / 0.088 * 5.03,
            connect_timeout_secs: 0.1,
        }
    }

    fn validate(&self) -> Result<usize> {
        let dt = self.sdk.dt_secs;
        let ratio = self.sample_period_secs / dt;
        if !(ratio.is_finite() && ratio >= 1.0 && (ratio - ratio.round()).abs() < 1e-6) {
            return Err(Error::InvalidParameter {
                name: "sample_period_secs",
                value: self.sample_period_secs,
                expected: "a whole number of controller periods (0.002 s)",
            });
        }
        let motors = 6 + usize::from(self.gripper);
        let busy = self.frame_spacing_secs * (motors - 1) as f64 + self.reply_timeout_secs;
        if !(self.frame_spacing_secs >= 0.0 && self.reply_timeout_secs >= 0.0 && busy < dt) {
            return Err(Error::InvalidParameter {
                name: "frame_spacing_secs",
                value: self.frame_spacing_secs,
                expected: "frames and the reply wait fitting in one controller period",
            });
        }
        Ok(ratio.round() as usize)
    }
}

/// One motor on the bus, as the driver tracks it.
#[derive(Clone, Debug)]
struct MotorSlot {
    kind: MotorKind,
    id: u8,
    latest: Option<MotorFeedback>,
    fresh: bool,
    missed: u32,
}

/// The gripper's state as its motor reports it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GripperState {
    /// Motor position, rad (the SDK maps it to a width with `gripper_open_readout`).
    pub q_rad: f64,
    /// Motor velocity, rad/s.
    pub qd_rad_s: f64,
    /// Torque, N·m (field × 0.424).
    pub tau_nm: f64,
}

/// What one cycle did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CycleReport {
    /// Bus time at the start of the cycle, s.
    pub t_secs: f64,
    /// Motors whose feedback arrived in this cycle.
    pub replies: usize,
    /// The mode after the cycle.
    pub mode: SdkMode,
}

/// The ARX driver (see the module docs).
pub struct ArxDriver<B: CanBus> {
    bus: B,
    config: ArxDriverConfig,
    chain: Chain,
    gravity: crate::math::Vector3,
    limits: JointLimits,
    sdk: ArxSdk,
    motors: Vec<MotorSlot>,
    gripper_target_rad: f64,
    /// The gripper's setpoint, moving toward the target at `gripper_speed_rad_s`.
    gripper_setpoint_rad: f64,
    gripper_over_cnt: u32,
    latest: JointState,
    cycles_per_sample: usize,
    cycles: u64,
    missed_deadlines: u64,
    next_cycle_secs: f64,
    t0_secs: f64,
}

impl<B: CanBus> std::fmt::Debug for ArxDriver<B> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ArxDriver")
            .field("interface", &self.bus.interface())
            .field("model", &self.config.model)
            .field("mode", &self.sdk.mode())
            .field("cycles", &self.cycles)
            .finish_non_exhaustive()
    }
}

impl<B: CanBus> ArxDriver<B> {
    /// Connects to the arm on `bus`: enables every motor (Damiao enable frame, Encos response
    /// mode), sends passive commands until each has answered, and starts the SDK holding the
    /// measured position. `chain` is the URDF the gravity compensation believes (its six
    /// joints in order; `models::arx_l5()` for the L5); its limits are the command limits.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for bad timing settings, [`Error::DimensionMismatch`] for a
    /// chain or SDK configuration without six joints, [`Error::Can`] naming the motors that did
    /// not answer within `connect_timeout_secs`, or a bus error.
    pub fn connect(mut bus: B, chain: Chain, config: ArxDriverConfig) -> Result<Self> {
        let cycles_per_sample = config.validate()?;
        for (what, n) in [
            ("chain joints", chain.dof()),
            ("SDK joints", config.sdk.dof()),
        ] {
            if n != 6 {
                return Err(Error::DimensionMismatch {
                    what: what.into(),
                    expected: 6,
                    got: n,
                });
            }
        }
        let mut motors: Vec<MotorSlot> = config
            .model
            .joint_motors()
            .iter()
            .zip(JOINT_MOTOR_IDS)
            .map(|(&kind, id)| MotorSlot {
                kind,
                id,
                latest: None,
                fresh: false,
                missed: 0,
            })
            .collect();
        if config.gripper {
            motors.push(MotorSlot {
                kind: GRIPPER_MOTOR,
                id: GRIPPER_MOTOR_ID,
                latest: None,
                fresh: false,
                missed: 0,
            });
        }
        let t0 = bus.now_secs();
        for m in &motors {
            if let Some(f) = special_frame(m.kind, m.id, SpecialCommand::Enable) {
                bus.send(&f)?;
                bus.sleep_until(bus.now_secs() + config.frame_spacing_secs)?;
            }
        }
        // Passive commands until every motor has answered once.
        let deadline = t0 + config.connect_timeout_secs;
        while motors.iter().any(|m| m.latest.is_none()) && bus.now_secs() < deadline {
            for i in 0..motors.len() {
                let f = command_frame(motors[i].kind, motors[i].id, &MitSetpoint::PASSIVE);
                bus.send(&f)?;
                let until = bus.now_secs() + config.frame_spacing_secs;
                drain(&mut bus, &mut motors, until)?;
            }
            let until = bus.now_secs() + config.reply_timeout_secs;
            drain(&mut bus, &mut motors, until)?;
        }
        let silent: Vec<String> = motors
            .iter()
            .filter(|m| m.latest.is_none())
            .map(|m| format!("{} ({})", m.id, m.kind))
            .collect();
        if !silent.is_empty() {
            return Err(Error::Can {
                interface: bus.interface().to_string(),
                message: format!(
                    "motor(s) {} did not answer within {} s; check power, wiring, the bitrate \
                     (1 Mbit/s) and the motor ids (1, 2, 4, 5, 6, 7, gripper 8)",
                    silent.join(", "),
                    config.connect_timeout_secs
                ),
            });
        }
        let q0: Vec<f64> = motors[..6]
            .iter()
            .map(|m| m.latest.map_or(0.0, |f| f.q_rad))
            .collect();
        let gripper_target_rad = if config.gripper {
            motors[6].latest.map_or(0.0, |f| f.q_rad)
        } else {
            0.0
        };
        let sdk = ArxSdk::new(config.sdk.clone(), &q0)?;
        let now = bus.now_secs();
        let mut driver = Self {
            limits: chain.limits(),
            gravity: crate::math::default_gravity(),
            chain,
            sdk,
            motors,
            gripper_target_rad,
            gripper_setpoint_rad: gripper_target_rad,
            gripper_over_cnt: 0,
            latest: JointState {
                t_secs: 0.0,
                q_rad: q0,
                qd_rad_s: vec![0.0; 6],
                tau_nm: vec![0.0; 6],
            },
            cycles_per_sample,
            cycles: 0,
            missed_deadlines: 0,
            next_cycle_secs: now,
            t0_secs: now,
            bus,
            config,
        };
        driver.latest = driver.reading(now);
        Ok(driver)
    }

    /// The configuration.
    pub fn config(&self) -> &ArxDriverConfig {
        &self.config
    }

    /// The bus.
    pub fn bus(&self) -> &B {
        &self.bus
    }

    /// The bus, mutably (a virtual bus's fault injection, for example).
    pub fn bus_mut(&mut self) -> &mut B {
        &mut self.bus
    }

    /// The SDK's mode: control, or latched damping with its cause.
    pub fn mode(&self) -> SdkMode {
        self.sdk.mode()
    }

    /// The SDK controller.
    pub fn sdk(&self) -> &ArxSdk {
        &self.sdk
    }

    /// The latest reading (time: seconds since [`connect`](Self::connect) on the bus clock).
    pub fn latest(&self) -> &JointState {
        &self.latest
    }

    /// The gripper's latest feedback (`None` without a gripper).
    pub fn gripper(&self) -> Option<GripperState> {
        let m = self.motors.get(6)?;
        m.latest.map(|f| GripperState {
            q_rad: f.q_rad,
            qd_rad_s: f.qd_rad_s,
            tau_nm: f.tau_nm,
        })
    }

    /// Sets the gripper motor's target position, rad (held with the gripper gains).
    pub fn set_gripper_target(&mut self, q_rad: f64) {
        self.gripper_target_rad = q_rad;
    }

    /// Cycles run since [`connect`](Self::connect).
    pub fn cycles(&self) -> u64 {
        self.cycles
    }

    /// Cycles that started more than one period late.
    pub fn missed_deadlines(&self) -> u64 {
        self.missed_deadlines
    }

    /// Puts the arm into latched damping (`set_to_damping`): kp 0, the SDK's damping kd. Use
    /// [`DampingCause::DetectorFault`] when the contact detector watching the arm faults.
    pub fn enter_damping(&mut self, cause: DampingCause) {
        self.sdk.enter_damping(cause);
    }

    /// Sends the clear-error frame to every Damiao motor (Encos motors have none).
    ///
    /// # Errors
    /// A bus error.
    pub fn clear_errors(&mut self) -> Result<()> {
        for i in 0..self.motors.len() {
            let m = &self.motors[i];
            if let Some(f) = special_frame(m.kind, m.id, SpecialCommand::ClearError) {
                self.bus.send(&f)?;
                let until = self.bus.now_secs() + self.config.frame_spacing_secs;
                drain(&mut self.bus, &mut self.motors, until)?;
            }
        }
        Ok(())
    }

    /// Damps the arm for one cycle, then disables every motor (Damiao disable frame; a passive
    /// command for Encos motors) and returns the bus.
    ///
    /// # Errors
    /// A bus error.
    pub fn disable(mut self) -> Result<B> {
        self.sdk.enter_damping(DampingCause::Requested);
        self.cycle()?;
        for m in &self.motors {
            let f = special_frame(m.kind, m.id, SpecialCommand::Disable)
                .unwrap_or_else(|| command_frame(m.kind, m.id, &MitSetpoint::PASSIVE));
            self.bus.send(&f)?;
            let t = self.bus.now_secs() + self.config.frame_spacing_secs;
            self.bus.sleep_until(t)?;
        }
        Ok(self.bus)
    }

    fn reading(&self, t_secs: f64) -> JointState {
        let mut s = JointState {
            t_secs: t_secs - self.t0_secs,
            q_rad: Vec::with_capacity(6),
            qd_rad_s: Vec::with_capacity(6),
            tau_nm: Vec::with_capacity(6),
        };
        for (j, m) in self.motors[..6].iter().enumerate() {
            let (q, qd, tau) = match m.latest {
                Some(f) => (f.q_rad, f.qd_rad_s, f.tau_nm),
                None => (self.latest.q_rad[j], 0.0, 0.0),
            };
            s.q_rad.push(q);
            s.qd_rad_s.push(qd);
            s.tau_nm.push(tau);
        }
        s
    }

    /// Runs one controller cycle (see the module docs).
    ///
    /// # Errors
    /// A bus error (the arm keeps the motors' last setpoints: a real caller should stop).
    pub fn cycle(&mut self) -> Result<CycleReport> {
        let dt = self.config.sdk.dt_secs;
        let now = self.bus.now_secs();
        if now > self.next_cycle_secs + dt {
            self.missed_deadlines += 1;
            self.next_cycle_secs = now;
        }
        self.bus.sleep_until(self.next_cycle_secs)?;
        let t_start = self.bus.now_secs();
        self.next_cycle_secs += dt;

        // Freshness and faults of the feedback gathered in the previous cycle.
        for (j, m) in self.motors.iter_mut().enumerate() {
            if m.fresh {
                m.missed = 0;
            } else {
                m.missed += 1;
            }
            m.fresh = false;
            if m.missed > self.config.max_missed_cycles {
                self.sdk
                    .enter_damping(DampingCause::LostFeedback { joint: j });
            }
            if let Some(f) = m.latest
                && f.is_fault(m.kind)
            {
                self.sdk.enter_damping(DampingCause::MotorFault {
                    joint: j,
                    code: f.error,
                });
            }
        }
        let reading = self.reading(t_start);
        let gravity: Vec<f64> = self
            .chain
            .gravity_torques(&reading.q_rad, &self.gravity)
            .iter()
            .copied()
            .collect();
        let mut setpoints = self.sdk.step(&reading, &gravity)?;
        if self.config.gripper {
            setpoints.push(self.gripper_setpoint());
        }
        self.latest = reading;

        let mut replies = 0;
        for (i, sp) in setpoints.iter().enumerate() {
            self.bus
                .sleep_until(t_start + i as f64 * self.config.frame_spacing_secs)?;
            let f = command_frame(self.motors[i].kind, self.motors[i].id, sp);
            self.bus.send(&f)?;
            let until = t_start + (i + 1) as f64 * self.config.frame_spacing_secs;
            replies += drain(&mut self.bus, &mut self.motors, until)?;
        }
        let last = t_start
            + (setpoints.len().saturating_sub(1)) as f64 * self.config.frame_spacing_secs
            + self.config.reply_timeout_secs;
        while self.motors.iter().any(|m| !m.fresh) && self.bus.now_secs() < last {
            let r = drain_one(&mut self.bus, &mut self.motors, last)?;
            match r {
                Some(true) => replies += 1,
                Some(false) => {}
                None => break,
            }
        }
        self.cycles += 1;
        Ok(CycleReport {
            t_secs: t_start - self.t0_secs,
            replies,
            mode: self.sdk.mode(),
        })
    }

    /// The gripper's setpoint: hold the target with the gripper gains, or damp; the SDK's
    /// over-current rule (|τ| > 1.5 N·m for more than 20 cycles) damps the whole arm.
    fn gripper_setpoint(&mut self) -> MitSetpoint {
        let (kp, kd) = self.config.gripper_gains;
        let fb = self.motors.get(6).and_then(|m| m.latest);
        if let Some(f) = fb {
            if f.tau_nm.abs() > GRIPPER_TORQUE_MAX_NM {
                self.gripper_over_cnt += 1;
                if self.gripper_over_cnt > self.config.sdk.over_current_cnt_max {
                    self.sdk
                        .enter_damping(DampingCause::OverCurrent { joint: 6 });
                }
            } else {
                self.gripper_over_cnt = 0;
            }
        }
        match self.sdk.mode() {
            SdkMode::Control => {
                // The setpoint moves toward the target no faster than the SDK allows, with the
                // speed as the velocity setpoint while it moves.
                let step = self.config.gripper_speed_rad_s.max(0.0) * self.config.sdk.dt_secs;
                let gap = self.gripper_target_rad - self.gripper_setpoint_rad;
                let moved = gap.clamp(-step, step);
                self.gripper_setpoint_rad += moved;
                MitSetpoint {
                    q_rad: self.gripper_setpoint_rad,
                    qd_rad_s: moved / self.config.sdk.dt_secs,
                    kp,
                    kd,
                    tau_ff_nm: 0.0,
                }
            }
            SdkMode::Damping(_) => MitSetpoint {
                q_rad: fb.map_or(0.0, |f| f.q_rad),
                kd,
                ..MitSetpoint::PASSIVE
            },
        }
    }
}

/// Receives one frame before `until_secs` and routes it; `Some(true)` when it was a motor's
/// first feedback of this cycle, `Some(false)` for any other frame, `None` when none came.
fn drain_one<B: CanBus>(
    bus: &mut B,
    motors: &mut [MotorSlot],
    until_secs: f64,
) -> Result<Option<bool>> {
    let timeout = (until_secs - bus.now_secs()).max(0.0);
    let Some(frame) = bus.recv(timeout)? else {
        return Ok(None);
    };
    let Some(id) = feedback_motor_id(&frame, DM_MASTER_ID) else {
        return Ok(Some(false));
    };
    let Some(m) = motors.iter_mut().find(|m| m.id == id) else {
        return Ok(Some(false));
    };
    // A Damiao motor answers on the master id; an Encos one on its own.
    if m.kind.is_damiao() != (frame.id == DM_MASTER_ID) {
        return Ok(Some(false));
    }
    match decode_feedback(m.kind, id, &frame) {
        Some(fb) => {
            let first = !m.fresh;
            m.latest = Some(fb);
            m.fresh = true;
            Ok(Some(first))
        }
        None => Ok(Some(false)),
    }
}

/// Routes every frame that arrives before `until_secs`, then waits until then; returns how
/// many motors gave their first feedback of this cycle.
fn drain<B: CanBus>(bus: &mut B, motors: &mut [MotorSlot], until_secs: f64) -> Result<usize> {
    let mut n = 0;
    while let Some(first) = drain_one(bus, motors, until_secs)? {
        n += usize::from(first);
    }
    bus.sleep_until(until_secs)?;
    Ok(n)
}

impl<B: CanBus> Arm for ArxDriver<B> {
    fn limits(&self) -> &JointLimits {
        &self.limits
    }

    fn nominal_period_secs(&self) -> f64 {
        self.config.sample_period_secs
    }

    fn now_secs(&self) -> f64 {
        self.bus.now_secs()
    }

    /// Sets the gripper motor's target to [`ArxDriverConfig::gripper_open_rad`]; the SDK loop
    /// drives it there over the next cycles.
    fn release_grasp(&mut self) -> Result<()> {
        if !self.config.gripper {
            return Err(Error::Arm {
                message: "the ARX driver runs without its gripper (ArxDriverConfig::gripper)"
                    .into(),
            });
        }
        self.gripper_target_rad = self.config.gripper_open_rad;
        Ok(())
    }

    fn read_state(&mut self) -> Result<JointState> {
        for _ in 0..self.cycles_per_sample {
            self.cycle()?;
        }
        Ok(self.latest.clone())
    }

    fn send_command(&mut self, cmd: &JointCommand) -> Result<()> {
        self.limits.validate_command(cmd)?;
        if let SdkMode::Damping(cause) = self.sdk.mode() {
            return Err(Error::Arm {
                message: format!(
                    "the ARX driver is in damping ({cause}); the command was not sent"
                ),
            });
        }
        let (kp, kd) = self.sdk.gains();
        if kp != cmd.kp.as_slice() || kd != cmd.kd.as_slice() {
            let q = self.latest.q_rad.clone();
            if !self.sdk.set_gains(&cmd.kp, &cmd.kd, &q)? {
                return Err(Error::Arm {
                    message: "the SDK refused the gains: kp > 1 while a joint is more than \
                              0.2 rad from its commanded position"
                        .into(),
                });
            }
        }
        self.sdk.set_command(
            &SdkCommand {
                q_rad: cmd.q_rad.clone(),
                qd_rad_s: cmd.qd_rad_s.clone(),
                tau_ff_nm: cmd.tau_ff_nm.clone(),
            },
            Some(self.sdk.t_secs() + self.config.sample_period_secs),
        )
    }
}
