//! [`SimArm`]: a simulated ARX L5 or G1 right arm behind the [`Arm`] interface: the plant, its
//! control stack, the scene it acts in, and the user loop's timing.
//!
//! # One plant step (`h` = the scene's step, 1 ms)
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
use copre_robot::{Arm, Chain, Geometry, JointCommand, JointLimits, JointState, Wrench};
use std::sync::OnceLock;

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::controller::{ArxController, Controller, G1Controller};
use crate::friction::{FrictionModel, ThermalDrift};
use crate::motor::JointDrive;
use crate::plant::{ArmPlant, ContactLoad};
use crate::readout::{ArxReadout, G1Readout, ReadoutConfig};
use crate::rng::{Stream, stream_rng};
use crate::sdk::{ArxSdkConfig, SdkMode};
use crate::sway::TorsoSway;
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

/// A mass in the gripper that the nominal model, the controller's gravity compensation and every
/// detector do not know about (a payload change): it enters the plant's last body only, as a
/// solid 4 cm cube of `mass_kg` centred at `com_in_tip_m` (tip frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TipPayload {
    /// Mass, kg (0 to 2).
    pub mass_kg: f64,
    /// Centre of mass in the tip frame, m.
    pub com_in_tip_m: [f64; 3],
}

impl TipPayload {
    /// Edge of the cube the inertia is computed for, m.
    pub const EDGE_M: f64 = 0.04;

    /// `mass_kg` centred `along_m` beyond the tip along the tip's x axis (the approach axis).
    pub fn at_tip(mass_kg: f64, along_m: f64) -> Self {
        Self {
            mass_kg,
            com_in_tip_m: [along_m, 0.0, 0.0],
        }
    }

    /// `chain` with the payload combined into its last moving body.
    ///
    /// # Errors
    /// A mass outside [0, 2] kg or a non-finite or farther than 0.3 m centre of mass.
    pub fn apply(&self, chain: &Chain) -> Result<Chain> {
        if !(self.mass_kg.is_finite() && (0.0..=2.0).contains(&self.mass_kg)) {
            return Err(Error::InvalidParameter {
                name: "payload.mass_kg",
                value: self.mass_kg,
                expected: "a mass in [0, 2] kg",
            });
        }
        let com = Vector3::new(
            self.com_in_tip_m[0],
            self.com_in_tip_m[1],
            self.com_in_tip_m[2],
        );
        let reach = com.norm();
        if !(reach.is_finite() && reach <= 0.3) {
            return Err(Error::InvalidParameter {
                name: "payload.com_in_tip_m",
                value: reach,
                expected: "a centre of mass within 0.3 m of the tip",
            });
        }
        let i = self.mass_kg * Self::EDGE_M * Self::EDGE_M / 6.0;
        Ok(chain.with_tip_payload(self.mass_kg, com, Matrix3::identity() * i))
    }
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
    pub payload: Option<TipPayload>,
    /// Multiplies the readout's current-noise σ (1: the readout's own σ).
    pub noise_scale: f64,
    /// Load-dependent gearbox friction per gear stage ([`load_friction_per_joint`]; 0: none).
    pub load_friction: f64,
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
fn lowest_link_z_at(chain: &Chain, pose_of: impl Fn(usize) -> Isometry3) -> f64 {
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
    plant: ArmPlant,
    controller: Controller,
    scene: Scene,
    ee: EeShape,
    sway: TorsoSway,
    gravity_world: Vector3,
    jitter: ChaCha8Rng,
    steps: u64,
    cycle_every: u64,
    h_secs: f64,
    next_poll_step: u64,
    last_poll_step: u64,
    drives: Vec<JointDrive>,
    tau_motor_nm: Vec<f64>,
    load: ContactLoad,
    /// The plant's tip pose after the last step.
    tip: Isometry3,
    contact: ContactWrench,
    contact_steps: u64,
    min_ee_clearance_m: f64,
    min_link_clearance_m: f64,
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
        let mut warm = stream_rng(config.run_seed, Stream::RunThermal);
        let instance = FrictionModel::sample(robot, config.instance_seed);
        let drift = ThermalDrift {
            warm_start_secs: instance.drift().warm_start_secs + warm.random_range(0.0..=1800.0),
            ..*instance.drift()
        };
        let friction = instance.with_drift(drift);
        let presliding: Vec<f64> = (0..n).map(|_| warm.random_range(-1.0..=1.0)).collect();
        let mut plant_model = plant_chain(robot, config.instance_seed)?;
        if let Some(p) = &config.payload {
            plant_model = p.apply(&plant_model)?;
        }
        let mut plant =
            ArmPlant::new(plant_model, armature_kg_m2(robot), friction, &config.q0_rad)?;
        // The run starts where the previous one left the gearboxes: at rest, each joint holds a
        // friction torque somewhere within ±Fc.
        plant.set_presliding_state(&presliding);
        plant.set_load_friction(&load_friction_per_joint(robot, config.load_friction));
        let mut controller = match robot {
            RobotKind::Arx => {
                let readout = ArxReadout::new(
                    &ArxReadout::L5_MOTORS,
                    &ArxReadout::L5_MOTOR_IDS,
                    &ReadoutConfig::ARX.with_noise_scale(config.noise_scale),
                    config.instance_seed,
                )?
                .with_noise_seed(config.run_seed);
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
        let mut scene = Scene::new(&config.scene)?;
        let ee = EeShape::of(robot);
        let tip = plant.chain().tool_pose(&config.q0_rad);
        scene.set_end_effector_at(ee.shared_shape(), &ee.tip_from_shape, ee.friction, &tip)?;
        let sway = if config.sway {
            TorsoSway::sample(config.run_seed)
        } else {
            TorsoSway::none()
        };
        let gravity_world = Vector3::new(0.0, 0.0, -config.scene.gravity_m_s2);
        let mut drives = vec![JointDrive::ZERO; n];
        controller.drives(plant.q_rad(), plant.qd_rad_s(), &mut drives);
        let tau: Vec<f64> = drives.iter().map(|d| d.tau_nm).collect();
        controller.cycle(0.0, plant.q_rad(), plant.qd_rad_s(), &tau)?;
        let jitter = stream_rng(config.run_seed, Stream::LoopJitter);
        let mut arm = Self {
            limits: nominal.limits(),
            nominal,
            plant,
            controller,
            scene,
            ee,
            sway,
            gravity_world,
            jitter,
            steps: 0,
            cycle_every: ratio.round() as u64,
            h_secs,
            next_poll_step: 0,
            last_poll_step: 0,
            drives,
            tau_motor_nm: tau,
            load: ContactLoad::none(),
            tip,
            contact: ContactWrench::ZERO,
            contact_steps: 0,
            min_ee_clearance_m: f64::INFINITY,
            min_link_clearance_m: f64::INFINITY,
            config,
        };
        arm.track_clearance(true);
        Ok(arm)
    }

    /// Adds a dynamic object to the scene (before the arm moves).
    pub fn add_object(
        &mut self,
        spec: &BoxObject,
        world_from_object: &Isometry3,
    ) -> Result<ObjectId> {
        self.scene.add_object(spec, world_from_object)
    }

    /// Adds a dynamic object of any convex shape to the scene (see
    /// [`Scene::add_object_with_shape`]).
    pub fn add_object_with_shape(
        &mut self,
        spec: &BoxObject,
        shape: parry3d::shape::SharedShape,
        world_from_object: &Isometry3,
    ) -> Result<ObjectId> {
        self.scene
            .add_object_with_shape(spec, shape, world_from_object)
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
        self.scene.add_fixed_object(spec, world_from_object)
    }

    /// Sets what the gripper holds: `Some((shape, tip_from_held))` makes the held object part of
    /// the kinematic end effector (one compound collider with the fingers), so the engine's
    /// contact force on it acts on the plant like a finger contact; `None` leaves the fingers
    /// alone. The held object's mass is not added to the plant (keep it light).
    ///
    /// # Errors
    /// A scene failure.
    pub fn set_held_object(
        &mut self,
        held: Option<(parry3d::shape::SharedShape, Isometry3)>,
    ) -> Result<()> {
        let fingers = self.ee.shared_shape();
        match held {
            None => self.scene.set_end_effector_at(
                fingers,
                &self.ee.tip_from_shape,
                self.ee.friction,
                &self.tip,
            ),
            Some((shape, tip_from_held)) => {
                let parts = vec![
                    (crate::scene::to_pose(&self.ee.tip_from_shape), fingers),
                    (crate::scene::to_pose(&tip_from_held), shape),
                ];
                self.scene.set_end_effector_at(
                    parry3d::shape::SharedShape::compound(parts),
                    &Isometry3::identity(),
                    self.ee.friction,
                    &self.tip,
                )
            }
        }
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
        &self.plant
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
        &self.scene
    }

    /// The end effector's contact shape.
    pub fn ee_shape(&self) -> &EeShape {
        &self.ee
    }

    /// The torso's sway (no sway on the ARX).
    pub fn sway(&self) -> &TorsoSway {
        &self.sway
    }

    /// Simulated time, s.
    pub fn t_secs(&self) -> f64 {
        self.steps as f64 * self.h_secs
    }

    /// The plant step, s.
    pub fn dt_secs(&self) -> f64 {
        self.h_secs
    }

    /// The time from which the last command sent acts: one plant step after the poll it
    /// answered, s. Recordings stamp commands with it, so every state recorded at or before the
    /// poll keeps the previous command.
    pub fn command_t_secs(&self) -> f64 {
        (self.last_poll_step + 1) as f64 * self.h_secs
    }

    /// True joint positions, rad.
    pub fn true_q_rad(&self) -> &[f64] {
        self.plant.q_rad()
    }

    /// True joint velocities, rad/s.
    pub fn true_qd_rad_s(&self) -> &[f64] {
        self.plant.qd_rad_s()
    }

    /// The torque each motor produces now, N·m.
    pub fn motor_torques_nm(&self) -> &[f64] {
        &self.tau_motor_nm
    }

    /// The plant's tip pose in the world (the arm's base frame is the world frame).
    pub fn world_from_tip(&self) -> Isometry3 {
        self.tip
    }

    /// The end effector's contact shape pose in the world.
    pub fn world_from_ee_shape(&self) -> Isometry3 {
        self.world_from_tip() * self.ee.tip_from_shape
    }

    /// The engine's contact wrench on the end effector in the last step: world frame, torque
    /// about the tip origin.
    pub fn contact_wrench(&self) -> &ContactWrench {
        &self.contact
    }

    /// Pose of an object in the world.
    pub fn world_from_object(&self, id: ObjectId) -> Result<Isometry3> {
        self.scene.world_from_object(id)
    }

    /// Plant steps in which the end effector touched anything.
    pub fn contact_steps(&self) -> u64 {
        self.contact_steps
    }

    /// Height of the table top, m.
    pub fn table_top_z_m(&self) -> f64 {
        self.scene.table_top_z_m()
    }

    /// The smallest height of the end effector's shape above the table since the start, m
    /// (negative: it went into the table, which the engine does not resist, both being
    /// non-dynamic).
    pub fn min_ee_clearance_m(&self) -> f64 {
        self.min_ee_clearance_m
    }

    /// The smallest height of any moving link's collision shape above the table since the start
    /// (checked every controller cycle), m.
    pub fn min_link_clearance_m(&self) -> f64 {
        self.min_link_clearance_m
    }

    /// Gravity as the plant feels it now, base frame, m/s².
    pub fn plant_gravity(&self) -> Vector3 {
        self.sway
            .gravity_in_base(self.t_secs(), &self.gravity_world)
    }

    fn track_clearance(&mut self, links: bool) {
        let top = self.scene.table_top_z_m();
        let ee = self.ee.lowest_z_m(&self.world_from_ee_shape()) - top;
        self.min_ee_clearance_m = self.min_ee_clearance_m.min(ee);
        if links {
            let plant = &self.plant;
            let lowest = lowest_link_z_at(plant.chain(), |i| plant.link_pose(i));
            self.min_link_clearance_m = self.min_link_clearance_m.min(lowest - top);
        }
    }

    /// One plant step (see the module docs).
    ///
    /// # Errors
    /// A degenerate plant matrix, or a controller failure.
    pub fn step(&mut self) -> Result<()> {
        let gravity = self.plant_gravity();
        self.controller
            .drives(self.plant.q_rad(), self.plant.qd_rad_s(), &mut self.drives);
        self.plant
            .step(&self.drives, &gravity, &self.load, self.h_secs)?;
        self.steps += 1;
        let tip = self.plant.tip_pose();
        self.tip = tip;
        self.scene.step_or_skip(&tip, self.config.skip_margin_m)?;
        self.contact = self.scene.ee_contact_wrench()?;
        self.load = if self.contact.n_points > 0 {
            self.contact_steps += 1;
            let mut inertia = Matrix3::zeros();
            let mut point = Vector3::zeros();
            let mut weight = 0.0;
            for c in self.scene.ee_contacts()? {
                if c.mass_kg.is_finite() {
                    inertia += c.normal * c.normal.transpose() * c.mass_kg;
                }
                let w = c.normal_force_n.max(1e-9);
                point += c.point_m * w;
                weight += w;
            }
            let p_world = if weight > 0.0 {
                point / weight
            } else {
                tip.translation.vector
            };
            ContactLoad {
                wrench: Wrench {
                    force_n: self.contact.force_n,
                    torque_nm: self.contact.torque_nm,
                },
                inertia_kg: inertia,
                point_in_tip_m: tip.inverse_transform_point(&p_world.into()).coords,
            }
        } else {
            ContactLoad::none()
        };
        let cycle = self.steps.is_multiple_of(self.cycle_every);
        if cycle {
            self.controller
                .drives(self.plant.q_rad(), self.plant.qd_rad_s(), &mut self.drives);
            for (t, d) in self.tau_motor_nm.iter_mut().zip(&self.drives) {
                *t = d.tau_nm;
            }
            let t = self.t_secs();
            self.controller.cycle(
                t,
                self.plant.q_rad(),
                self.plant.qd_rad_s(),
                &self.tau_motor_nm,
            )?;
        }
        self.track_clearance(cycle);
        Ok(())
    }

    /// Whether a controller cycle ran at the end of the last step (so the latest reading is of
    /// now).
    pub fn cycled_last_step(&self) -> bool {
        self.steps.is_multiple_of(self.cycle_every)
    }

    /// [`Arm::read_state`], calling `observe` after every plant step (for ground truth).
    ///
    /// # Errors
    /// As [`SimArm::step`].
    pub fn read_state_observed(&mut self, observe: &mut dyn FnMut(&SimArm)) -> Result<JointState> {
        while self.steps < self.next_poll_step {
            self.step()?;
            observe(self);
        }
        self.last_poll_step = self.steps;
        let period = self.config.user_period_secs
            + if self.config.jitter_secs > 0.0 {
                self.jitter
                    .random_range(-self.config.jitter_secs..=self.config.jitter_secs)
            } else {
                0.0
            };
        self.next_poll_step = self.steps + ((period / self.h_secs).round() as u64).max(1);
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
