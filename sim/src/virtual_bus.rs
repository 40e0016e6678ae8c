//! [`VirtualArxBus`]: an in-process CAN bus with virtual ARX motors behind it, for running the
//! real driver (`copre_robot::arx::ArxDriver`) without hardware.
//!
//! The driver talks to it through the robot crate's `CanBus` trait, so the driver's code is the
//! code that runs on a real arm; the trait lives in `robot` and this bus in `sim` because the
//! motors behind it are the simulator's: each virtual motor decodes the MIT frames it receives
//! exactly as the firmware does ([`ArxMotor::receive_frame`]), runs the simulator's motor model
//! on the same plant in the same rapier scene as [`crate::SimArm`] ([`ArmWorld`]: the ARX L5 with
//! ARX's inertials, armature, friction with its load-dependent part, the table and whatever objects
//! a task puts there) at 1 kHz, and answers every command with a feedback frame built by the
//! simulator's readout model ([`ArxReadout`]: hidden per-joint gain, noise of the robot's realism
//! setting, offsets, the 12-bit field). Damiao motors answer
//! on master id 0 with their id in D0, Encos motors on their own id, `latency_secs` after the
//! command (0.2 ms by default; the SDK README states ~0.4 ms for a round trip).
//!
//! Special frames work as on the motors: enable (Damiao `…FC`, Encos response mode), disable
//! (the motor goes passive and reports state 0), set zero (the reported position is shifted so
//! that the current position reads 0), clear error.
//!
//! Time is simulated: it advances only when the driver waits ([`CanBus::sleep_until`],
//! [`CanBus::recv`] with a timeout), so a run is deterministic and as fast as the machine. Faults
//! to test the driver's reactions: silence a motor ([`VirtualArxBus::set_silent`]), make it
//! report an error code ([`VirtualArxBus::set_motor_error`]); and a push: an external wrench on
//! the end effector ([`VirtualArxBus::set_external_wrench`]).
//!
//! The gripper motor lets go of what the world's grasp holds ([`ArmWorld::set_grasp`]) once it
//! has opened [`RELEASE_OPENING_RAD`] beyond where it was when the grasp was set: a parallel
//! gripper's fingers part and the object is free.
//!
//! The X5's plant is the L5's (no X5 model is shipped; the kinematics are the same and the
//! inertials differ by a few percent, robots.md §1.7); its joints 1–3 speak the Encos frames.

use std::collections::{BTreeSet, VecDeque};

use copre_robot::arx::frames::{DM_MASTER_ID, SpecialCommand, parse_special};
use copre_robot::arx::{
    ArxModel, CanBus, CanFrame, GRIPPER_MOTOR, GRIPPER_MOTOR_ID, JOINT_MOTOR_IDS,
};
use copre_robot::motor_codec::{DmFeedback, MotorKind, pack_dm_feedback};
use copre_robot::{Error as RobotError, Wrench};

use crate::motor::{ArxMotor, JointDrive};
use crate::readout::{ArxReadout, ReadoutConfig};
use crate::world::{ArmWorld, WorldConfig};
use crate::{Error, Result, RobotKind, SimArmConfig};

/// The gripper's reflected inertia, kg·m² (J4310 rotor 1.8·10⁻⁵ × 10²) and viscous friction,
/// N·m·s/rad (the OpenArm gripper's Fv 0.084 rounded, robots.md §3.4).
const GRIPPER_INERTIA_KG_M2: f64 = 1.8e-3;
const GRIPPER_VISCOUS_NM_S: f64 = 0.08;

/// How far the gripper motor must open beyond its position when the grasp was set before the
/// held object is free, rad (about 5 mm of the L5's 88 mm stroke over 5.03 rad, robots.md §1.4;
/// an assumption: the fingers clear a held object once they part by a few millimetres).
pub const RELEASE_OPENING_RAD: f64 = 0.3;

/// Settings of a [`VirtualArxBus`].
#[derive(Clone, Debug, PartialEq)]
pub struct VirtualArxBusConfig {
    /// Which arm (motor types on the bus).
    pub model: ArxModel,
    /// The robot instance: friction, readout gains.
    pub instance_seed: u64,
    /// This run: readout noise and offsets, thermal state.
    pub run_seed: u64,
    /// Start position of the joints, rad (at rest).
    pub q0_rad: Vec<f64>,
    /// Start position of the gripper motor, rad; `None`: no gripper on the bus.
    pub gripper_q0_rad: Option<f64>,
    /// Delay from a command frame to the motor's feedback frame, s.
    pub latency_secs: f64,
    /// The plant in its scene: the ARX's realism defaults (noise, gearbox loss), the scene, a
    /// payload; its `q0_rad`, seeds and step are this bus's.
    pub world: WorldConfig,
    /// Multiplies the readout's current-noise σ (1: the readout's own σ).
    pub noise_scale: f64,
}

impl VirtualArxBusConfig {
    /// An arm of `model` at `q0_rad` with a gripper at 0, 0.2 ms latency, a 1 kHz plant on an
    /// empty table, with the ARX's realism defaults ([`crate::realism::Realism::for_robot`]),
    /// the same as [`SimArmConfig::new`]'s.
    pub fn new(model: ArxModel, instance_seed: u64, run_seed: u64, q0_rad: Vec<f64>) -> Self {
        let sim = SimArmConfig::new(RobotKind::Arx, instance_seed, run_seed, q0_rad.clone());
        Self {
            model,
            instance_seed,
            run_seed,
            q0_rad,
            gripper_q0_rad: Some(0.0),
            latency_secs: 2e-4,
            noise_scale: sim.noise_scale,
            // The links' clearance every 2 ms, the SDK's cycle.
            world: sim.world_config(2),
        }
    }
}

#[derive(Clone, Debug)]
struct VirtualMotor {
    id: u8,
    motor: ArxMotor,
    enabled: bool,
    zero_offset_rad: f64,
    error: Option<u8>,
}

#[derive(Clone, Debug)]
struct VirtualGripper {
    motor: VirtualMotor,
    q_rad: f64,
    qd_rad_s: f64,
}

/// The virtual bus (see the module docs).
pub struct VirtualArxBus {
    config: VirtualArxBusConfig,
    world: ArmWorld,
    motors: Vec<VirtualMotor>,
    gripper: Option<VirtualGripper>,
    /// The gripper's position when the grasp was set, rad (`None`: nothing held).
    grasped_at_rad: Option<f64>,
    readout: ArxReadout,
    drives: Vec<JointDrive>,
    t_secs: f64,
    inbox: VecDeque<(f64, CanFrame)>,
    silent: BTreeSet<u8>,
    log: Option<Vec<(f64, CanFrame)>>,
}

impl VirtualArxBus {
    /// A bus with the arm at rest at `config.q0_rad`, every motor disabled until the driver
    /// enables it.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] for a start position without six joints,
    /// [`Error::InvalidParameter`] for a non-positive step or a negative latency.
    pub fn new(config: VirtualArxBusConfig) -> Result<Self> {
        if config.q0_rad.len() != 6 {
            return Err(Error::DimensionMismatch {
                what: "q0_rad",
                expected: 6,
                got: config.q0_rad.len(),
            });
        }
        if !(config.latency_secs.is_finite() && config.latency_secs >= 0.0) {
            return Err(Error::InvalidParameter {
                name: "latency_secs",
                value: config.latency_secs,
                expected: "a finite value ≥ 0",
            });
        }
        let world = ArmWorld::new(WorldConfig {
            robot: RobotKind::Arx,
            instance_seed: config.instance_seed,
            run_seed: config.run_seed,
            q0_rad: config.q0_rad.clone(),
            ..config.world.clone()
        })?;
        let kinds = config.model.joint_motors();
        let readout = ArxReadout::new(
            &kinds,
            &JOINT_MOTOR_IDS,
            &ReadoutConfig::ARX.with_noise_scale(config.noise_scale),
            config.instance_seed,
        )?
        .with_noise_seed(config.run_seed);
        let readout = match &config.world.session {
            Some(s) => readout.in_session(s, config.instance_seed),
            None => readout,
        };
        let motors = kinds
            .iter()
            .zip(JOINT_MOTOR_IDS)
            .map(|(&kind, id)| VirtualMotor {
                id,
                motor: ArxMotor::new(kind),
                enabled: false,
                zero_offset_rad: 0.0,
                error: None,
            })
            .collect();
        let gripper = config.gripper_q0_rad.map(|q| VirtualGripper {
            motor: VirtualMotor {
                id: GRIPPER_MOTOR_ID,
                motor: ArxMotor::new(GRIPPER_MOTOR),
                enabled: false,
                zero_offset_rad: 0.0,
                error: None,
            },
            q_rad: q,
            qd_rad_s: 0.0,
        });
        Ok(Self {
            world,
            motors,
            gripper,
            grasped_at_rad: None,
            readout,
            drives: vec![JointDrive::ZERO; 6],
            t_secs: 0.0,
            inbox: VecDeque::new(),
            silent: BTreeSet::new(),
            log: None,
            config,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &VirtualArxBusConfig {
        &self.config
    }

    /// The plant in its scene, with the ground truth.
    pub fn world(&self) -> &ArmWorld {
        &self.world
    }

    /// The plant in its scene, to add objects or push. A grasp set here is let go when the
    /// gripper opens: use [`VirtualArxBus::set_grasp`].
    pub fn world_mut(&mut self) -> &mut ArmWorld {
        &mut self.world
    }

    /// Sets what the gripper holds (see [`ArmWorld::set_grasp`]); the gripper lets go of it when
    /// it opens [`RELEASE_OPENING_RAD`] beyond where it is now.
    ///
    /// # Errors
    /// A scene failure.
    pub fn set_grasp(&mut self, grasp: Option<crate::world::Grasp>) -> Result<()> {
        self.grasped_at_rad = grasp
            .as_ref()
            .and_then(|_| self.gripper.as_ref().map(|g| g.q_rad));
        self.world.set_grasp(grasp)
    }

    /// The gripper's true position, rad (`None` without a gripper).
    pub fn gripper_q_rad(&self) -> Option<f64> {
        self.gripper.as_ref().map(|g| g.q_rad)
    }

    /// Whether the motor with CAN id `id` is enabled.
    pub fn is_enabled(&self, id: u8) -> bool {
        self.motor(id).is_some_and(|m| m.enabled)
    }

    /// The setpoint the motor with CAN id `id` applies (decoded from its last frame).
    pub fn applied(&self, id: u8) -> Option<crate::motor::MitSetpoint> {
        self.motor(id).map(|m| *m.motor.applied())
    }

    /// Silences (or un-silences) the motor with CAN id `id`: it neither takes frames nor
    /// answers, as with a broken wire.
    pub fn set_silent(&mut self, id: u8, silent: bool) {
        if silent {
            self.silent.insert(id);
        } else {
            self.silent.remove(&id);
        }
    }

    /// Makes the motor with CAN id `id` report `code` in its feedback (DM: the D0 high nibble,
    /// EC: the low 5 bits), `None` to report normally.
    pub fn set_motor_error(&mut self, id: u8, code: Option<u8>) {
        if let Some(m) = self.motor_mut(id) {
            m.error = code;
        }
    }

    /// Applies an external wrench to the end effector (world frame, about the tip origin; a
    /// push), or none.
    pub fn set_external_wrench(&mut self, wrench: Option<Wrench>) {
        self.world.set_external_wrench(wrench);
    }

    /// Starts (or stops) logging every frame the driver sends, with its time.
    pub fn log_frames(&mut self, on: bool) {
        self.log = on.then(Vec::new);
    }

    /// The frames sent since logging started.
    pub fn sent_frames(&self) -> &[(f64, CanFrame)] {
        self.log.as_deref().unwrap_or(&[])
    }

    fn motor(&self, id: u8) -> Option<&VirtualMotor> {
        self.motors
            .iter()
            .chain(self.gripper.as_ref().map(|g| &g.motor))
            .find(|m| m.id == id)
    }

    fn motor_mut(&mut self, id: u8) -> Option<&mut VirtualMotor> {
        self.motors
            .iter_mut()
            .chain(self.gripper.as_mut().map(|g| &mut g.motor))
            .find(|m| m.id == id)
    }

    fn robot_err(&self, e: Error) -> RobotError {
        RobotError::Can {
            interface: "virtual".into(),
            message: format!("the simulated arm failed: {e}"),
        }
    }

    /// Steps the plant (and the gripper) up to `t_secs`.
    fn advance_to(&mut self, t_secs: f64) -> Result<()> {
        let h = self.world.dt_secs();
        while (self.world.steps() + 1) as f64 * h <= t_secs + 1e-12 {
            let plant = self.world.plant();
            let (q, qd) = (plant.q_rad(), plant.qd_rad_s());
            for (j, m) in self.motors.iter().enumerate() {
                self.drives[j] = if m.enabled {
                    m.motor.drive(q[j] - m.zero_offset_rad, qd[j])
                } else {
                    JointDrive::ZERO
                };
            }
            self.world.step(&self.drives)?;
            if let Some(g) = &mut self.gripper {
                let tau = if g.motor.enabled {
                    g.motor
                        .motor
                        .torque_nm(g.q_rad - g.motor.zero_offset_rad, g.qd_rad_s)
                } else {
                    0.0
                };
                g.qd_rad_s += h * (tau - GRIPPER_VISCOUS_NM_S * g.qd_rad_s) / GRIPPER_INERTIA_KG_M2;
                g.q_rad += h * g.qd_rad_s;
                if let Some(at) = self.grasped_at_rad
                    && (g.q_rad - at).abs() > RELEASE_OPENING_RAD
                {
                    self.grasped_at_rad = None;
                    self.world.release_grasp()?;
                }
            }
        }
        self.t_secs = self.t_secs.max(t_secs);
        Ok(())
    }

    /// The feedback frame motor `id` sends now.
    fn feedback(&mut self, id: u8) -> Option<CanFrame> {
        if let Some(j) = self.motors.iter().position(|m| m.id == id) {
            let m = &self.motors[j];
            let q = self.world.plant().q_rad()[j] - m.zero_offset_rad;
            let qd = self.world.plant().qd_rad_s()[j];
            let tau = if m.enabled {
                m.motor.torque_nm(q, qd)
            } else {
                0.0
            };
            let (kind, enabled, error) = (m.motor.kind(), m.enabled, m.error);
            let mut data = self.readout.feedback_frame(j, q, qd, tau);
            if kind.is_damiao() {
                let state = error.unwrap_or(u8::from(enabled));
                data[0] = (data[0] & 0x0F) | ((state & 0x0F) << 4);
                Some(CanFrame::new(DM_MASTER_ID, &data))
            } else {
                data[0] = (data[0] & 0xE0) | (error.unwrap_or(0) & 0x1F);
                Some(CanFrame::new(u16::from(id), &data))
            }
        } else {
            let g = self.gripper.as_ref().filter(|g| g.motor.id == id)?;
            let q = g.q_rad - g.motor.zero_offset_rad;
            let tau = if g.motor.enabled {
                g.motor.motor.torque_nm(q, g.qd_rad_s)
            } else {
                0.0
            };
            let factor = f64::from(MotorKind::DmJ4310.sdk_feedback_factor());
            let data = pack_dm_feedback(
                &DmFeedback {
                    motor_id: id,
                    error: g.motor.error.unwrap_or(u8::from(g.motor.enabled)),
                    q_rad: q as f32,
                    qd_rad_s: g.qd_rad_s as f32,
                    tau: (tau / factor) as f32,
                    t_mos_c: 35,
                    t_rotor_c: 40,
                },
                &MotorKind::DmJ4310.ranges(),
            );
            Some(CanFrame::new(DM_MASTER_ID, &data))
        }
    }

    fn true_q(&self, id: u8) -> f64 {
        match self.motors.iter().position(|m| m.id == id) {
            Some(j) => self.world.plant().q_rad()[j],
            None => self.gripper.as_ref().map_or(0.0, |g| g.q_rad),
        }
    }

    fn take(&mut self, frame: &CanFrame) -> bool {
        if let Some((id, cmd)) = parse_special(frame) {
            if self.silent.contains(&id) {
                return false;
            }
            let q = self.true_q(id);
            let Some(m) = self.motor_mut(id) else {
                return false;
            };
            match cmd {
                SpecialCommand::Enable => m.enabled = true,
                SpecialCommand::Disable => {
                    m.enabled = false;
                    m.motor.command(&crate::motor::MitSetpoint::PASSIVE);
                }
                SpecialCommand::SetZero => m.zero_offset_rad = q,
                SpecialCommand::ClearError => m.error = None,
            }
            return matches!(cmd, SpecialCommand::Enable);
        }
        let Ok(id) = u8::try_from(frame.id) else {
            return false;
        };
        if self.silent.contains(&id) || frame.len != 8 {
            return false;
        }
        let Some(m) = self.motor_mut(id) else {
            return false;
        };
        // A disabled motor still answers (reporting state 0) but applies nothing.
        let taken = m.motor.receive_frame(&frame.data);
        taken && (m.enabled || m.motor.kind().is_damiao())
    }
}

impl CanBus for VirtualArxBus {
    fn interface(&self) -> &str {
        "virtual"
    }

    fn send(&mut self, frame: &CanFrame) -> copre_robot::Result<()> {
        if let Some(log) = &mut self.log {
            log.push((self.t_secs, *frame));
        }
        if self.take(frame) {
            let id = parse_special(frame).map_or(frame.id as u8, |(id, _)| id);
            if let Some(reply) = self.feedback(id) {
                let at = self.t_secs + self.config.latency_secs;
                self.inbox.push_back((at, reply));
            }
        }
        Ok(())
    }

    fn recv(&mut self, timeout_secs: f64) -> copre_robot::Result<Option<CanFrame>> {
        let deadline = self.t_secs + timeout_secs.max(0.0);
        match self.inbox.front() {
            Some(&(at, _)) if at <= deadline + 1e-12 => {
                if at > self.t_secs {
                    self.advance_to(at).map_err(|e| self.robot_err(e))?;
                }
                Ok(self.inbox.pop_front().map(|(_, f)| f))
            }
            _ => {
                self.advance_to(deadline).map_err(|e| self.robot_err(e))?;
                Ok(None)
            }
        }
    }

    fn now_secs(&self) -> f64 {
        self.t_secs
    }

    fn sleep_until(&mut self, t_secs: f64) -> copre_robot::Result<()> {
        if t_secs > self.t_secs {
            self.advance_to(t_secs).map_err(|e| self.robot_err(e))?;
        }
        Ok(())
    }
}
