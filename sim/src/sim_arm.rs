//! [`SimArm`]: a simulated ARX L5 or G1 right arm behind the [`Arm`] interface: the plant, its
//! control stack, the scene it acts in, and the user loop's timing.
//!
//! # One plant step (`h` = the scene's step, 1 ms; steps 2 and 3 are [`crate::ArmWorld::step`],
//! which the virtual CAN bus shares)
//! 1. The motors' drives at the true state (the MIT law of the setpoints they hold).
//! 2. The plant advances under them, friction, gravity (turned by the torso's sway on the G1) and
//!    the contact load the engine computed in the previous step ([`ArmPlant::step`]).
//! 3. The end effector's collision shape is moved to the plant's new tip pose (forward
//!    kinematics); the engine steps (or skips: nothing movable within 1 cm and everything
//!    asleep), and its contact wrench on the end effector, converted to the tip origin, becomes
//!    the next step's load, with the touched object's mass as the added mass.
//! 4. Every 2 ms the controller cycles (ARX SDK / G1 `LowState`) and reads the motors.
//!
//! # The user loop
//! [`Arm::read_state`] advances to the next polling time, a nominal period (32 ms ARX, 20 ms G1)
//! plus seeded uniform jitter (±3 ms, ±1 ms), rounded to the plant step, and returns the
//! controller's latest reading (its own time stamp, on the 2 ms grid). [`Arm::send_command`]
//! validates the command against the nominal model's joint limits and hands it to the controller
//! at once; the ARX SDK interpolates to it over one nominal period, the G1 motors hold it.

use copre_robot::math::{Isometry3, Matrix3, Vector3};
use copre_robot::models::{arx_l5, arx_l5_official, g1_right_arm};
use copre_robot::{Arm, Chain, Geometry, JointCommand, JointLimits, JointState, Payload};
use std::sync::OnceLock;

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::controller::{ArxController, Controller, G1Controller};
use crate::motor::JointDrive;
use crate::plant::ArmPlant;
use crate::readout::{ArxReadout, G1Readout, ReadoutConfig};
use crate::rng::{Stream, stream_rng};
use crate::sdk::{ArxSdkConfig, SdkMode};
use crate::world::{ArmWorld, WorldConfig};
use crate::{
    BoxObject, ContactWrench, EeShape, Error, ObjectId, Result, RobotKind, Scene, SceneConfig,
};

/// Period of the controllers' cycle (ARX SDK, G1 `LowState`), s.
pub const CONTROLLER_PERIOD_SECS: f64 = 0.002;

/// Rotor inertia × gear ratio² per joint, kg·m²: DM-J4340 2.0·10⁻⁵ × 40², DM-J4310 1.8·10⁻⁵ ×
/// 10² (robots.md §3.1); G1 5020 0.0036, 4010 0.00425 (robots.md §2.3).
pub fn armature_kg_m2(robot: RobotKind) -> Vec<f64> {
    match robot {
        RobotKind::Arx => {
            let j4340 = 2.0e-5 * 40.0 * 40.0;
            let j4310 = 1.8e-5 * 10.0 * 10.0;
            vec![j4340, j4340, j4340, j4310, j4310, j4310]
        }
        RobotKind::G1 => vec![0.0036, 0.0036, 0.0036, 0.0036, 0.0036, 0.00425, 0.00425],
    }
}

/// Each joint's load-dependent friction fraction for a per-stage loss `per_stage`: a gearbox of
/// n stages, each passing `1 − per_stage` of the torque, loses `1 − (1 − per_stage)ⁿ`
/// ([`RobotKind::gear_stages`]).
pub fn load_friction_per_joint(robot: RobotKind, per_stage: f64) -> Vec<f64> {
    robot
        .gear_stages()
        .iter()
        .map(|&n| 1.0 - (1.0 - per_stage).powi(n as i32))
        .collect()
}

/// A shipped model, parsed once per process (parsing a URDF costs milliseconds; a protocol
/// builds hundreds of arms).
fn cached(
    cell: &'static OnceLock<Option<Chain>>,
    load: fn() -> copre_robot::Result<Chain>,
) -> Result<Chain> {
    match cell.get_or_init(|| load().ok()) {
        Some(c) => Ok(c.clone()),
        None => Ok(load()?),
    }
}

static ARX_NOMINAL: OnceLock<Option<Chain>> = OnceLock::new();
static ARX_PLANT: OnceLock<Option<Chain>> = OnceLock::new();
static G1_NOMINAL: OnceLock<Option<Chain>> = OnceLock::new();

/// The model everything user-side believes: `arx_l5.urdf`, or the unperturbed G1 arm.
pub fn nominal_chain(robot: RobotKind) -> Result<Chain> {
    match robot {
        RobotKind::Arx => cached(&ARX_NOMINAL, arx_l5),
        RobotKind::G1 => cached(&G1_NOMINAL, g1_right_arm),
    }
}

/// The plant model of robot instance `instance_seed`: ARX `arx_l5_official.urdf` (ARX's own
/// inertials); G1 the arm with each link's mass and inertia × U(0.97, 1.03), the last body (the
/// wrist yaw link with the hand) × U(0.92, 1.08), and 0–20 g more at the hand, 3–8 cm out
/// (a different hand, cabling), from [`Stream::Plant`].
pub fn plant_chain(robot: RobotKind, instance_seed: u64) -> Result<Chain> {
    match robot {
        RobotKind::Arx => cached(&ARX_PLANT, arx_l5_official),
        RobotKind::G1 => {
            let nominal = nominal_chain(RobotKind::G1)?;
            let mut rng = stream_rng(instance_seed, Stream::Plant);
            let n = nominal.dof();
            let scales: Vec<f64> = (0..n)
                .map(|i| {
                    if i + 1 == n {
                        rng.random_range(0.92..=1.08)
                    } else {
                        rng.random_range(0.97..=1.03)
                    }
                })
                .collect();
            let extra_kg = rng.random_range(0.0..=0.02);
            let com = Vector3::new(
                rng.random_range(0.03..=0.08),
                rng.random_range(-0.01..=0.01),
                rng.random_range(-0.01..=0.01),
            );
            Ok(nominal.with_scaled_link_masses(&scales).with_tip_payload(
                extra_kg,
                com,
                Matrix3::zeros(),
            ))
        }
    }
}

/// `chain` with `payload` combined into its last moving body: a mass in the gripper that the
/// nominal model, the controller's gravity compensation and every detector do not know about (a
/// payload change) enters the plant this way, with a 4 cm cube's inertia
/// ([`Payload::inertia_at_com`]).
///
/// # Errors
/// A mass outside [0, 2] kg or a non-finite or farther than 0.3 m centre of mass.
pub fn plant_with_payload(chain: &Chain, payload: &Payload) -> Result<Chain> {
    if !(payload.mass_kg.is_finite() && (0.0..=2.0).contains(&payload.mass_kg)) {
        return Err(Error::InvalidParameter {
            name: "payload.mass_kg",
            value: payload.mass_kg,
            expected: "a mass in [0, 2] kg",
        });
    }
    let reach = payload.com().norm();
    if !(reach.is_finite() && reach <= 0.3) {
        return Err(Error::InvalidParameter {
            name: "payload.com_in_tip_m",
            value: reach,
            expected: "a centre of mass within 0.3 m of the tip",
        });
    }
    Ok(chain.with_payload(payload))
}

/// Settings of a [`SimArm`].
#[derive(Clone, Debug, PartialEq)]
pub struct SimArmConfig {
    /// Which robot.
    pub robot: RobotKind,
    /// The robot instance: friction parameters, readout gains, plant perturbation.
    pub instance_seed: u64,
    /// This run: readout noise, loop jitter, thermal state, torso sway.
    pub run_seed: u64,
    /// The physics scene (its step is the plant's step).
    pub scene: SceneConfig,
    /// Start position, rad (at rest).
    pub q0_rad: Vec<f64>,
    /// The ARX SDK's configuration (ignored for the G1).
    pub sdk: ArxSdkConfig,
    /// Nominal user period, s.
    pub user_period_secs: f64,
    /// Half-width of the uniform jitter of each user period, s.
    pub jitter_secs: f64,
    /// Whether the torso sways (G1 only).
    pub sway: bool,
    /// Distance from every object within which the engine must step, m.
    pub skip_margin_m: f64,
    /// A payload the models do not know about (`None`: the gripper as modelled).
    pub payload: Option<Payload>,
    /// Multiplies the readout's current-noise σ (1: the readout's own σ).
    pub noise_scale: f64,
    /// Load-dependent gearbox friction per gear stage ([`load_friction_per_joint`]; 0: none).
    pub load_friction: f64,
    /// Whether the links other than the end effector are in the engine too (their URDF
    /// collision shapes as kinematic bodies), so that they can push objects and feel it
    /// ([`WorldConfig::link_colliders`]). Off by default: the tasks touch with the tool only.
    pub link_colliders: bool,
    /// A run of a later session (`None`: the calibration session): warm motors read more
    /// torque than they give, friction is lower, the offsets are the session's
    /// ([`crate::session`]).
    pub session: Option<crate::session::LaterSession>,
}

impl SimArmConfig {
    /// The defaults of `robot`: ARX 32 ms ± 3 ms user loop, SDK defaults; G1 20 ms ± 1 ms with
    /// sway; the default scene (1 kHz, 2 solver iterations); the readout noise and gearbox
    /// friction of [`crate::realism::Realism::for_robot`].
    pub fn new(robot: RobotKind, instance_seed: u64, run_seed: u64, q0_rad: Vec<f64>) -> Self {
        let (user_period_secs, jitter_secs) = match robot {
            RobotKind::Arx => (0.032, 0.003),
            RobotKind::G1 => (0.020, 0.001),
        };
        let realism = crate::realism::Realism::for_robot(robot);
        Self {
            robot,
            instance_seed,
            run_seed,
            scene: SceneConfig::default(),
            q0_rad,
            sdk: ArxSdkConfig::l5(),
            user_period_secs,
            jitter_secs,
            sway: robot == RobotKind::G1,
            skip_margin_m: 0.01,
            payload: None,
            noise_scale: realism.noise_scale,
            load_friction: realism.load_friction,
            link_colliders: false,
            session: None,
        }
    }
}

impl SimArmConfig {
    /// The physical side of these settings, with the links' clearance checked every
    /// `link_check_every` plant steps.
    pub fn world_config(&self, link_check_every: u64) -> WorldConfig {
        WorldConfig {
            robot: self.robot,
            instance_seed: self.instance_seed,
            run_seed: self.run_seed,
            scene: self.scene.clone(),
            q0_rad: self.q0_rad.clone(),
            sway: self.sway,
            skip_margin_m: self.skip_margin_m,
            payload: self.payload,
            load_friction: self.load_friction,
            link_check_every,
            link_colliders: self.link_colliders,
            session: self.session,
        }
    }
}

/// Lowest world z of a URDF collision shape at `world_from_shape`, m (`None` for a mesh).
fn lowest_z_m(geometry: &Geometry, world_from_shape: &Isometry3) -> Option<f64> {
    let r = world_from_shape.rotation.to_rotation_matrix();
    let m = r.matrix();
    let cz = world_from_shape.translation.z;
    // Row 2 of R: how the shape's axes project on world z.
    let (ax, ay, az) = (m[(2, 0)].abs(), m[(2, 1)].abs(), m[(2, 2)].abs());
    match geometry {
        Geometry::Box { size_m } => {
            Some(cz - 0.5 * (ax * size_m.x + ay * size_m.y + az * size_m.z))
        }
        Geometry::Cylinder { radius_m, length_m } => {
            Some(cz - 0.5 * az * length_m - radius_m * (1.0 - az * az).max(0.0).sqrt())
        }
        Geometry::Capsule { radius_m, length_m } => Some(cz - 0.5 * az * length_m - radius_m),
        Geometry::Sphere { radius_m } => Some(cz - radius_m),
        _ => None,
    }
}

/// Lowest world z of any moving link's collision shape of `chain` at `q_rad`, m (meshes are
/// skipped; `+∞` without shapes).
pub fn lowest_link_z_m(chain: &Chain, q_rad: &[f64]) -> f64 {
    let poses = chain.link_poses(q_rad);
    lowest_link_z_at(chain, |i| poses[i])
}

/// As [`lowest_link_z_m`], with body `i` at `pose_of(i)`.
pub(crate) fn lowest_link_z_at(chain: &Chain, pose_of: impl Fn(usize) -> Isometry3) -> f64 {
    let mut lowest = f64::INFINITY;
    for (i, link) in chain.links().iter().enumerate() {
        if link.collisions().is_empty() {
            continue;
        }
        let pose = pose_of(i);
        for shape in link.collisions() {
            if let Some(z) = lowest_z_m(&shape.geometry, &(pose * shape.body_from_shape)) {
                lowest = lowest.min(z);
            }
        }
    }
    lowest
}

/// A simulated arm in its scene.
pub struct SimArm {
    config: SimArmConfig,
    nominal: Chain,
    limits: JointLimits,
    world: ArmWorld,
    controller: Controller,
    jitter: ChaCha8Rng,
    cycle_every: u64,
    next_poll_step: u64,
    last_poll_step: u64,
    drives: Vec<JointDrive>,
    tau_motor_nm: Vec<f64>,
}

impl SimArm {
    /// Builds the arm at rest at `config.q0_rad` in a scene with its table and end effector.
    ///
    /// # Errors
    /// Bad scene settings, a start position of the wrong length, or a scene step that is not a
    /// whole fraction of the 2 ms controller period.
    pub fn new(config: SimArmConfig) -> Result<Self> {
        let robot = config.robot;
        let nominal = nominal_chain(robot)?;
        let n = nominal.dof();
        if config.q0_rad.len() != n {
            return Err(Error::DimensionMismatch {
                what: "q0_rad",
                expected: n,
                got: config.q0_rad.len(),
            });
        }
        let h_secs = config.scene.dt_secs;
        let ratio = CONTROLLER_PERIOD_SECS / h_secs;
        if !(ratio.is_finite() && ratio >= 1.0 && (ratio - ratio.round()).abs() < 1e-9) {
            return Err(Error::InvalidParameter {
                name: "scene.dt_secs",
                value: h_secs,
                expected: "0.002 s divided by a whole number (0.001 for 1 kHz)",
            });
        }
        for (name, value) in [
            ("user_period_secs", config.user_period_secs),
            ("skip_margin_m", config.skip_margin_m),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(Error::InvalidParameter {
                    name,
                    value,
                    expected: "a finite value > 0",
                });
            }
        }
        if !(config.jitter_secs.is_finite()
            && config.jitter_secs >= 0.0
            && config.jitter_secs < 0.5 * config.user_period_secs)
        {
            return Err(Error::InvalidParameter {
                name: "jitter_secs",
                value: config.jitter_secs,
                expected: "a value in [0, half the user period)",
            });
        }
        let world = ArmWorld::new(config.world_config(ratio.round() as u64))?;
        let mut controller = match robot {
            RobotKind::Arx => {
                let readout = ArxReadout::new(
                    &ArxReadout::L5_MOTORS,
                    &ArxReadout::L5_MOTOR_IDS,
                    &ReadoutConfig::ARX.with_noise_scale(config.noise_scale),
                    config.instance_seed,
                )?
                .with_noise_seed(config.run_seed);
                let readout = match &config.session {
                    Some(s) => readout.in_session(s, config.instance_seed),
                    None => readout,
                };
                Controller::Arx(Box::new(ArxController::new(
                    config.sdk.clone(),
                    readout,
                    nominal.clone(),
                    &config.q0_rad,
                )?))
            }
            RobotKind::G1 => {
                let readout = G1Readout::new(
                    n,
                    &ReadoutConfig::G1.with_noise_scale(config.noise_scale),
                    config.instance_seed,
                )?
                .with_noise_seed(config.run_seed);
                let readout = match &config.session {
                    Some(s) => readout.in_session(s, config.instance_seed),
                    None => readout,
                };
                let mut c = G1Controller::new(readout, nominal.clone(), &config.q0_rad)?;
                let (kp, kd) = G1Controller::DEPLOY_GAINS;
                c.command(&JointCommand::hold(
                    config.q0_rad.clone(),
                    kp.to_vec(),
                    kd.to_vec(),
                ));
                Controller::G1(Box::new(c))
            }
        };
        let mut drives = vec![JointDrive::ZERO; n];
        let plant = world.plant();
        controller.drives(plant.q_rad(), plant.qd_rad_s(), &mut drives);
        let tau: Vec<f64> = drives.iter().map(|d| d.tau_nm).collect();
        controller.cycle(0.0, plant.q_rad(), plant.qd_rad_s(), &tau)?;
        let jitter = stream_rng(config.run_seed, Stream::LoopJitter);
        Ok(Self {
            limits: nominal.limits(),
            nominal,
            world,
            controller,
            jitter,
            cycle_every: ratio.round() as u64,
            next_poll_step: 0,
            last_poll_step: 0,
            drives,
            tau_motor_nm: tau,
            config,
        })
    }

    /// The plant in its scene, with the ground truth.
    pub fn world(&self) -> &ArmWorld {
        &self.world
    }

    /// The plant in its scene, to add objects, grasp, release or push.
    pub fn world_mut(&mut self) -> &mut ArmWorld {
        &mut self.world
    }

    /// Adds a dynamic object to the scene (before the arm moves).
    ///
    /// # Errors
    /// Bad sizes, mass or friction.
    pub fn add_object(
        &mut self,
        spec: &BoxObject,
        world_from_object: &Isometry3,
    ) -> Result<ObjectId> {
        self.world.add_object(spec, world_from_object)
    }

    /// Adds a fixed box to the scene (see [`Scene::add_fixed_object`]).
    ///
    /// # Errors
    /// Bad sizes or friction.
    pub fn add_fixed_object(
        &mut self,
        spec: &BoxObject,
        world_from_object: &Isometry3,
    ) -> Result<ObjectId> {
        self.world.add_fixed_object(spec, world_from_object)
    }

    /// The configuration.
    pub fn config(&self) -> &SimArmConfig {
        &self.config
    }

    /// The robot.
    pub fn robot(&self) -> RobotKind {
        self.config.robot
    }

    /// The nominal model (what the user believes).
    pub fn nominal_chain(&self) -> &Chain {
        &self.nominal
    }

    /// The plant.
    pub fn plant(&self) -> &ArmPlant {
        self.world.plant()
    }

    /// The control stack.
    pub fn controller(&self) -> &Controller {
        &self.controller
    }

    /// The ARX SDK's mode (`None` on the G1).
    pub fn sdk_mode(&self) -> Option<SdkMode> {
        match &self.controller {
            Controller::Arx(c) => Some(c.mode()),
            Controller::G1(_) => None,
        }
    }

    /// The scene.
    pub fn scene(&self) -> &Scene {
        self.world.scene()
    }

    /// The end effector's contact shape.
    pub fn ee_shape(&self) -> &EeShape {
        self.world.ee_shape()
    }

    /// Simulated time, s.
    pub fn t_secs(&self) -> f64 {
        self.world.t_secs()
    }

    /// The plant step, s.
    pub fn dt_secs(&self) -> f64 {
        self.world.dt_secs()
    }

    /// The time from which the last command sent acts: one plant step after the poll it
    /// answered, s. Recordings stamp commands with it, so every state recorded at or before the
    /// poll keeps the previous command.
    pub fn command_t_secs(&self) -> f64 {
        (self.last_poll_step + 1) as f64 * self.world.dt_secs()
    }

    /// True joint positions, rad.
    pub fn true_q_rad(&self) -> &[f64] {
        self.world.plant().q_rad()
    }

    /// True joint velocities, rad/s.
    pub fn true_qd_rad_s(&self) -> &[f64] {
        self.world.plant().qd_rad_s()
    }

    /// The torque each motor produces now, N·m.
    pub fn motor_torques_nm(&self) -> &[f64] {
        &self.tau_motor_nm
    }

    /// The plant's tip pose in the world (the arm's base frame is the world frame).
    pub fn world_from_tip(&self) -> Isometry3 {
        self.world.world_from_tip()
    }

    /// The end effector's contact shape pose in the world.
    pub fn world_from_ee_shape(&self) -> Isometry3 {
        self.world.world_from_ee_shape()
    }

    /// The engine's contact wrench on the end effector in the last step: world frame, torque
    /// about the tip origin.
    pub fn contact_wrench(&self) -> &ContactWrench {
        self.world.contact_wrench()
    }

    /// Pose of an object in the world.
    ///
    /// # Errors
    /// An unknown object.
    pub fn world_from_object(&self, id: ObjectId) -> Result<Isometry3> {
        self.world.world_from_object(id)
    }

    /// Height of the table top, m.
    pub fn table_top_z_m(&self) -> f64 {
        self.world.table_top_z_m()
    }

    /// One plant step (see the module docs).
    ///
    /// # Errors
    /// A degenerate plant matrix, or a controller failure.
    pub fn step(&mut self) -> Result<()> {
        let plant = self.world.plant();
        self.controller
            .drives(plant.q_rad(), plant.qd_rad_s(), &mut self.drives);
        self.world.step(&self.drives)?;
        if self.cycled_last_step() {
            let plant = self.world.plant();
            self.controller
                .drives(plant.q_rad(), plant.qd_rad_s(), &mut self.drives);
            for (t, d) in self.tau_motor_nm.iter_mut().zip(&self.drives) {
                *t = d.tau_nm;
            }
            let t = self.world.t_secs();
            let plant = self.world.plant();
            self.controller
                .cycle(t, plant.q_rad(), plant.qd_rad_s(), &self.tau_motor_nm)?;
        }
        Ok(())
    }

    /// Whether a controller cycle ran at the end of the last step (so the latest reading is of
    /// now).
    pub fn cycled_last_step(&self) -> bool {
        self.world.steps().is_multiple_of(self.cycle_every)
    }

    /// [`Arm::read_state`], calling `observe` after every plant step (for ground truth).
    ///
    /// # Errors
    /// As [`SimArm::step`].
    pub fn read_state_observed(&mut self, observe: &mut dyn FnMut(&SimArm)) -> Result<JointState> {
        while self.world.steps() < self.next_poll_step {
            self.step()?;
            observe(self);
        }
        self.last_poll_step = self.world.steps();
        let period = self.config.user_period_secs
            + if self.config.jitter_secs > 0.0 {
                self.jitter
                    .random_range(-self.config.jitter_secs..=self.config.jitter_secs)
            } else {
                0.0
            };
        let h = self.world.dt_secs();
        self.next_poll_step = self.world.steps() + ((period / h).round() as u64).max(1);
        Ok(self.controller.latest().clone())
    }
}

impl Arm for SimArm {
    fn limits(&self) -> &JointLimits {
        &self.limits
    }

    fn nominal_period_secs(&self) -> f64 {
        self.config.user_period_secs
    }

    fn now_secs(&self) -> f64 {
        self.t_secs()
    }

    /// Lets go of the world's grasp at once ([`ArmWorld::release_grasp`]); nothing held is not
    /// an error.
    fn release_grasp(&mut self) -> copre_robot::Result<()> {
        self.world
            .release_grasp()
            .map(|_| ())
            .map_err(|e| copre_robot::Error::Arm {
                message: format!("simulator: {e}"),
            })
    }

    fn read_state(&mut self) -> copre_robot::Result<JointState> {
        self.read_state_observed(&mut |_| {})
            .map_err(|e| copre_robot::Error::Arm {
                message: format!("simulator: {e}"),
            })
    }

    fn send_command(&mut self, cmd: &JointCommand) -> copre_robot::Result<()> {
        self.limits.validate_command(cmd)?;
        let t = self.t_secs();
        let period = self.config.user_period_secs;
        let result = match &mut self.controller {
            Controller::Arx(c) => c.command(cmd, t, period),
            Controller::G1(c) => {
                c.command(cmd);
                Ok(())
            }
        };
        result.map_err(|e| copre_robot::Error::Arm {
            message: format!("simulator: {e}"),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lowest_points_of_urdf_shapes() {
        let up = Isometry3::translation(0.0, 0.0, 1.0);
        let cyl = Geometry::Cylinder {
            radius_m: 0.1,
            length_m: 0.4,
        };
        assert!((lowest_z_m(&cyl, &up).unwrap() - 0.8).abs() < 1e-12);
        // Lying on its side: the radius is what reaches down.
        let side = Isometry3::new(
            Vector3::new(0.0, 0.0, 1.0),
            Vector3::new(std::f64::consts::FRAC_PI_2, 0.0, 0.0),
        );
        assert!((lowest_z_m(&cyl, &side).unwrap() - 0.9).abs() < 1e-9);
        let bx = Geometry::Box {
            size_m: Vector3::new(0.2, 0.4, 0.6),
        };
        assert!((lowest_z_m(&bx, &up).unwrap() - 0.7).abs() < 1e-12);
    }

    #[test]
    fn armature_and_plant_models() {
        let a = armature_kg_m2(RobotKind::Arx);
        assert!((a[0] - 0.032).abs() < 1e-12 && (a[5] - 0.0018).abs() < 1e-12);
        let g1 = plant_chain(RobotKind::G1, 1).unwrap();
        let nominal = nominal_chain(RobotKind::G1).unwrap();
        let ratio = g1.total_mass_kg() / nominal.total_mass_kg();
        assert!(ratio > 0.97 && ratio < 1.04, "{ratio}");
        assert_ne!(
            plant_chain(RobotKind::G1, 1).unwrap().total_mass_kg(),
            plant_chain(RobotKind::G1, 2).unwrap().total_mass_kg()
        );
    }
}
