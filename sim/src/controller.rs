//! The robots' control stacks between the user's commands and the plant: the ARX SDK with its
//! Damiao motors and CAN readout, and the G1's on-board motor PD with its `LowState` readout.
//!
//! # ARX L5 (robots.md §1.2, §1.4, §1.6)
//! Every 2 ms (500 Hz) the SDK reads each motor's feedback frame ([`ArxReadout`]: quantised
//! position and velocity, the torque through the hidden gain, quantised and scaled), computes
//! gravity compensation from the nominal model at the measured position, and sends the MIT
//! frames ([`ArxSdk`], [`ArxMotor`]); the motors apply the decoded setpoints at the plant rate.
//! A user command is `set_joint_cmd` with a timestamp one nominal user period ahead: the SDK
//! moves its output linearly from where it is to the new target over that period (arx5-sdk's
//! timestamped interpolation), so a 32 ms command stream becomes a piecewise-linear 500 Hz
//! setpoint. The user's state is the SDK's latest reading (`get_joint_state`).
//!
//! # G1 right arm (robots.md §2.4, §2.5)
//! The user's command (50 Hz) goes to the motors as is and is held until the next one (zero-order
//! hold, as `rt/arm_sdk` does); the motors run the MIT law on board at the plant rate. Gravity
//! compensation is the user side's: `τ_ff += g_nominal(q_measured)` from the unperturbed model
//! with upright gravity at each command (what deploy code sends; robots.md §4, GR00T-WBC #20).
//! The state is the latest 500 Hz `LowState` reading ([`G1Readout`]).

use copre_robot::math::Vector3;
use copre_robot::motor_codec::MotorKind;
use copre_robot::{Chain, JointCommand, JointState};

use crate::kernel::{ChainKernel, KERNEL_MAX_DOF};
use crate::motor::{ArxMotor, G1Motor, JointDrive, MitSetpoint};
use crate::readout::{ArxReadout, G1Readout};
use crate::sdk::{ArxSdk, ArxSdkConfig, SdkCommand, SdkMode};
use crate::{Error, Result};

/// The ARX SDK and motors.
#[derive(Clone, Debug)]
pub struct ArxController {
    sdk: ArxSdk,
    motors: Vec<ArxMotor>,
    readout: ArxReadout,
    nominal: ChainKernel,
    gravity_nominal: Vector3,
    latest: JointState,
}

impl ArxController {
    /// The controller of an L5 whose readout is `readout`, believing `nominal`, holding
    /// `q0_rad` (the true start position; the first reading happens at the first cycle).
    pub fn new(
        config: ArxSdkConfig,
        readout: ArxReadout,
        nominal: Chain,
        q0_rad: &[f64],
    ) -> Result<Self> {
        let n = nominal.dof();
        if readout.dof() != n || config.dof() != n || q0_rad.len() != n {
            return Err(Error::DimensionMismatch {
                what: "ARX controller joints",
                expected: n,
                got: readout.dof().min(config.dof()).min(q0_rad.len()),
            });
        }
        let sdk = ArxSdk::new(config, q0_rad)?;
        let motors = ArxReadout::L5_MOTORS
            .iter()
            .take(n)
            .map(|&k| ArxMotor::new(k))
            .collect();
        Ok(Self {
            sdk,
            motors,
            readout,
            nominal: ChainKernel::new(&nominal)?,
            gravity_nominal: copre_robot::math::default_gravity(),
            latest: JointState {
                t_secs: 0.0,
                q_rad: q0_rad.to_vec(),
                qd_rad_s: vec![0.0; n],
                tau_nm: vec![0.0; n],
            },
        })
    }

    /// One SDK cycle at `t_secs`: reads the motors at the true state and the torques they
    /// produce, runs the SDK, and sends the new frames.
    pub fn cycle(
        &mut self,
        t_secs: f64,
        q_rad: &[f64],
        qd_rad_s: &[f64],
        tau_motor_nm: &[f64],
    ) -> Result<()> {
        let reading = self.readout.read(t_secs, q_rad, qd_rad_s, tau_motor_nm)?;
        let n = self.nominal.dof();
        let mut gravity = [0.0; KERNEL_MAX_DOF];
        let frames = self.nominal.frames(&reading.q_rad);
        self.nominal
            .gravity(&frames, &self.gravity_nominal, &mut gravity[..n]);
        let setpoints = self.sdk.step(&reading, &gravity[..n])?;
        for (m, sp) in self.motors.iter_mut().zip(&setpoints) {
            m.command(sp);
        }
        self.latest = reading;
        Ok(())
    }

    /// The motors' drives at the true state.
    pub fn drives(&self, q_rad: &[f64], qd_rad_s: &[f64], out: &mut [JointDrive]) {
        for (j, (m, o)) in self.motors.iter().zip(out.iter_mut()).enumerate() {
            *o = m.drive(q_rad[j], qd_rad_s[j]);
        }
    }

    /// Takes a user command at `t_secs` to be reached `period_secs` later; new gains go
    /// through `set_gain` (which the SDK may refuse; then the old gains stay).
    pub fn command(&mut self, cmd: &JointCommand, t_secs: f64, period_secs: f64) -> Result<()> {
        let (kp, kd) = self.sdk.gains();
        if kp != cmd.kp.as_slice() || kd != cmd.kd.as_slice() {
            let q = self.latest.q_rad.clone();
            self.sdk.set_gains(&cmd.kp, &cmd.kd, &q)?;
        }
        self.sdk.set_command(
            &SdkCommand {
                q_rad: cmd.q_rad.clone(),
                qd_rad_s: cmd.qd_rad_s.clone(),
                tau_ff_nm: cmd.tau_ff_nm.clone(),
            },
            Some(t_secs + period_secs),
        )?;
        Ok(())
    }

    /// The SDK's latest reading.
    pub fn latest(&self) -> &JointState {
        &self.latest
    }

    /// The SDK's mode (control or latched damping).
    pub fn mode(&self) -> SdkMode {
        self.sdk.mode()
    }

    /// The SDK.
    pub fn sdk(&self) -> &ArxSdk {
        &self.sdk
    }

    /// The setpoints the motors apply (decoded from their last frames).
    pub fn motor_setpoints(&self) -> Vec<MitSetpoint> {
        self.motors.iter().map(|m| *m.applied()).collect()
    }

    /// The motor types.
    pub fn motor_kinds(&self) -> Vec<MotorKind> {
        self.motors.iter().map(ArxMotor::kind).collect()
    }
}

/// The G1 right arm's motors and `LowState` readout.
#[derive(Clone, Debug)]
pub struct G1Controller {
    motors: Vec<G1Motor>,
    readout: G1Readout,
    nominal: Chain,
    gravity_nominal: Vector3,
    latest: JointState,
}

impl G1Controller {
    /// The default deploy gains (unitree_rl_gym `g1.yaml`, robots.md §2.5): kp, kd.
    pub const DEPLOY_GAINS: ([f64; 7], [f64; 7]) = (
        [100.0, 100.0, 50.0, 50.0, 20.0, 20.0, 20.0],
        [2.0, 2.0, 2.0, 2.0, 1.0, 1.0, 1.0],
    );

    /// The controller of a G1 right arm whose readout is `readout`, believing `nominal`,
    /// starting passive at `q0_rad`.
    pub fn new(readout: G1Readout, nominal: Chain, q0_rad: &[f64]) -> Result<Self> {
        let n = nominal.dof();
        if readout.gains().len() != n
            || q0_rad.len() != n
            || n != G1Motor::RIGHT_ARM_LIMITS_NM.len()
        {
            return Err(Error::DimensionMismatch {
                what: "G1 controller joints",
                expected: n,
                got: readout.gains().len().min(q0_rad.len()),
            });
        }
        let motors = G1Motor::RIGHT_ARM_LIMITS_NM
            .iter()
            .map(|&l| G1Motor::new(l))
            .collect();
        Ok(Self {
            motors,
            readout,
            nominal,
            gravity_nominal: copre_robot::math::default_gravity(),
            latest: JointState {
                t_secs: 0.0,
                q_rad: q0_rad.to_vec(),
                qd_rad_s: vec![0.0; n],
                tau_nm: vec![0.0; n],
            },
        })
    }

    /// One `LowState` reading at `t_secs` of the true state and motor torques.
    pub fn cycle(
        &mut self,
        t_secs: f64,
        q_rad: &[f64],
        qd_rad_s: &[f64],
        tau_motor_nm: &[f64],
    ) -> Result<()> {
        self.latest = self.readout.read(t_secs, q_rad, qd_rad_s, tau_motor_nm)?;
        Ok(())
    }

    /// The motors' drives at the true state.
    pub fn drives(&self, q_rad: &[f64], qd_rad_s: &[f64], out: &mut [JointDrive]) {
        for (j, (m, o)) in self.motors.iter().zip(out.iter_mut()).enumerate() {
            *o = m.drive(q_rad[j], qd_rad_s[j]);
        }
    }

    /// Sends a user command to the motors, adding the nominal gravity compensation at the latest
    /// measured position.
    pub fn command(&mut self, cmd: &JointCommand) {
        let gravity = self
            .nominal
            .gravity_torques(&self.latest.q_rad, &self.gravity_nominal);
        for (j, m) in self.motors.iter_mut().enumerate() {
            m.command(&MitSetpoint {
                q_rad: cmd.q_rad[j],
                qd_rad_s: cmd.qd_rad_s[j],
                kp: cmd.kp[j],
                kd: cmd.kd[j],
                tau_ff_nm: cmd.tau_ff_nm[j] + gravity[j],
            });
        }
    }

    /// The latest reading.
    pub fn latest(&self) -> &JointState {
        &self.latest
    }
}

/// Either robot's stack.
#[derive(Clone, Debug)]
pub enum Controller {
    /// ARX L5.
    Arx(Box<ArxController>),
    /// G1 right arm.
    G1(Box<G1Controller>),
}

impl Controller {
    /// One 500 Hz cycle (SDK or `LowState`).
    pub fn cycle(
        &mut self,
        t_secs: f64,
        q_rad: &[f64],
        qd_rad_s: &[f64],
        tau_motor_nm: &[f64],
    ) -> Result<()> {
        match self {
            Self::Arx(c) => c.cycle(t_secs, q_rad, qd_rad_s, tau_motor_nm),
            Self::G1(c) => c.cycle(t_secs, q_rad, qd_rad_s, tau_motor_nm),
        }
    }

    /// The motors' drives at the true state.
    pub fn drives(&self, q_rad: &[f64], qd_rad_s: &[f64], out: &mut [JointDrive]) {
        match self {
            Self::Arx(c) => c.drives(q_rad, qd_rad_s, out),
            Self::G1(c) => c.drives(q_rad, qd_rad_s, out),
        }
    }

    /// The latest reading the user can get.
    pub fn latest(&self) -> &JointState {
        match self {
            Self::Arx(c) => c.latest(),
            Self::G1(c) => c.latest(),
        }
    }
}
