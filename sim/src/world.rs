//! [`ArmWorld`]: the physical side of a simulated arm, shared by [`crate::SimArm`] (whose control
//! stack runs in-process) and [`crate::virtual_bus::VirtualArxBus`] (whose virtual motors answer
//! the real ARX driver): the plant, the rapier scene it acts in, the coupling between them, the
//! grasp, and the ground truth only a simulation has.
//!
//! # One step ([`ArmWorld::step`], `h` = the scene's step, 1 ms)
//! 1. The plant advances under the motors' drives, friction, gravity (turned by the torso's sway
//!    on the G1) and the contact load the engine computed in the previous step, plus an external
//!    wrench a test may apply ([`ArmPlant::step`]).
//! 2. The end effector's collision shape (with what it holds) is moved to the plant's new tip
//!    pose; the engine steps (or skips: nothing movable within the skip margin and everything
//!    asleep), and its contact wrench on the end effector, converted to the tip origin, becomes
//!    the next step's load, with the touched object's mass as the added mass.
//! 3. The ground truth is updated: the end effector's and the links' clearance above the table,
//!    the first contact, the contact force averaged over [`TRUTH_WINDOW_SECS`], the tilt of every
//!    watched object.
//!
//! Nothing here is visible to the robot's own software: the user side reads only what the
//! controller or the bus reports. The truth is for evaluators, tests and recordings.

use std::collections::VecDeque;

use copre_robot::math::{Isometry3, Matrix3, Vector3};
use copre_robot::{Chain, Wrench};
use parry3d::shape::SharedShape;
use rand::Rng;

use crate::cup::tilt_rad;
use crate::friction::{FrictionModel, ThermalDrift};
use crate::motor::JointDrive;
use crate::plant::{ArmPlant, ContactLoad, LinkLoad};
use crate::rng::{Stream, stream_rng};
use crate::sim_arm::{
    armature_kg_m2, load_friction_per_joint, lowest_link_z_at, plant_chain, plant_with_payload,
};
use crate::sway::TorsoSway;
use crate::{
    BoxObject, ContactWrench, EeShape, Error, ObjectId, Result, RobotKind, Scene, SceneConfig,
};

/// The window the ground truth's contact force is averaged over, s (one ARX user period: a 1 ms
/// impact impulse would otherwise read as tens of newtons).
pub const TRUTH_WINDOW_SECS: f64 = 0.032;

/// A contact force above this counts as touching, N (the protocol's threshold).
const TOUCH_N: f64 = 0.01;

/// Settings of an [`ArmWorld`].
#[derive(Clone, Debug, PartialEq)]
pub struct WorldConfig {
    /// Which robot.
    pub robot: RobotKind,
    /// The robot instance: friction parameters, plant perturbation.
    pub instance_seed: u64,
    /// This run: thermal state, presliding state, torso sway.
    pub run_seed: u64,
    /// The physics scene (its step is the plant's step).
    pub scene: SceneConfig,
    /// Start position, rad (at rest).
    pub q0_rad: Vec<f64>,
    /// Whether the torso sways (G1 only).
    pub sway: bool,
    /// Distance from every object within which the engine must step, m.
    pub skip_margin_m: f64,
    /// A payload the models do not know about (`None`: the gripper as modelled).
    pub payload: Option<copre_robot::Payload>,
    /// Load-dependent gearbox friction per gear stage ([`load_friction_per_joint`]; 0: none).
    pub load_friction: f64,
    /// Plant steps between two checks of the links' clearance (every controller cycle).
    pub link_check_every: u64,
    /// Whether every moving link but the last (which carries the end effector) is in the
    /// engine as a kinematic body with its URDF collision shapes (boxes, cylinders, capsules,
    /// spheres; meshes are skipped): the engine's contacts on them act on the plant through
    /// each link's Jacobian, and the ground truth records them.
    pub link_colliders: bool,
    /// A run of a later session (`None`: the calibration session): warmer friction
    /// ([`crate::session`]).
    pub session: Option<crate::session::LaterSession>,
}

/// Friction coefficient of the links' collision shapes (the end effector's default, an
/// assumption: painted aluminium and plastic shells).
pub const LINK_FRICTION: f64 = 0.5;

/// The engine's contact on one link in the last step, for the ground truth.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkContact {
    /// The moving body touched (index into the plant chain's links).
    pub body: usize,
    /// The engine's wrench on the link: world frame, torque about `point_m`.
    pub wrench: ContactWrench,
    /// The force-weighted contact point, world frame, m.
    pub point_m: Vector3,
}

/// What the arm holds: the object's description (for when it is let go), its collision shape and
/// where it sits in the tip frame.
#[derive(Clone)]
pub struct Grasp {
    /// The object (size, mass, friction) it becomes when released.
    pub object: BoxObject,
    /// Its collision shape (object frame).
    pub shape: SharedShape,
    /// Where it is in the tip frame.
    pub tip_from_object: Isometry3,
}

impl std::fmt::Debug for Grasp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Grasp")
            .field("object", &self.object)
            .field("tip_from_object", &self.tip_from_object)
            .finish_non_exhaustive()
    }
}

/// One object the ground truth watches.
#[derive(Clone, Debug, PartialEq)]
pub struct WatchedObject {
    /// The object.
    pub id: ObjectId,
    /// Largest tilt of its z axis from the vertical since it was watched, rad.
    pub max_tilt_rad: f64,
}

/// What only the simulation knows of an episode.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GroundTruth {
    /// Time of the end effector's (or the held object's) first contact, s.
    pub first_contact_secs: Option<f64>,
    /// Largest contact normal force on the end effector and what it holds, averaged over
    /// [`TRUTH_WINDOW_SECS`], N.
    pub peak_contact_force_n: f64,
    /// The watched objects.
    pub watched: Vec<WatchedObject>,
    /// The object the last release put into the scene.
    pub released: Option<ObjectId>,
    /// Time of the first contact of a link other than the end effector (with
    /// [`WorldConfig::link_colliders`]), s.
    pub first_link_contact_secs: Option<f64>,
    /// Largest contact normal force on each link body ever touched, by chain link index, N.
    pub peak_link_force_n: Vec<(usize, f64)>,
    window: VecDeque<f64>,
    window_sum_n: f64,
}

impl GroundTruth {
    /// The watched object `id`'s largest tilt so far, rad (`None` if not watched).
    pub fn max_tilt_rad(&self, id: ObjectId) -> Option<f64> {
        self.watched
            .iter()
            .find(|w| w.id == id)
            .map(|w| w.max_tilt_rad)
    }

    fn add_force(&mut self, force_n: f64, window_steps: usize) {
        self.window.push_back(force_n);
        self.window_sum_n += force_n;
        if self.window.len() > window_steps {
            self.window_sum_n -= self.window.pop_front().unwrap_or(0.0);
        }
        let mean = self.window_sum_n / window_steps as f64;
        self.peak_contact_force_n = self.peak_contact_force_n.max(mean);
    }
}

/// The plant in its scene (see the module docs).
pub struct ArmWorld {
    config: WorldConfig,
    plant: ArmPlant,
    scene: Scene,
    ee: EeShape,
    sway: TorsoSway,
    gravity_world: Vector3,
    steps: u64,
    h_secs: f64,
    load: ContactLoad,
    external: Option<Wrench>,
    tip: Isometry3,
    contact: ContactWrench,
    contact_steps: u64,
    min_ee_clearance_m: f64,
    min_link_clearance_m: f64,
    grasp: Option<Grasp>,
    truth: GroundTruth,
    window_steps: usize,
    /// The chain link index of each link body in the scene.
    link_bodies: Vec<usize>,
    /// The engine's contacts on links in the last step.
    link_contacts: Vec<LinkContact>,
}

impl ArmWorld {
    /// The plant of `config.robot`'s instance at rest at `config.q0_rad`, in a scene with its
    /// table and end effector. The run's thermal and presliding states are drawn from
    /// `config.run_seed`.
    ///
    /// # Errors
    /// Bad scene settings or payload, a start position of the wrong length.
    pub fn new(config: WorldConfig) -> Result<Self> {
        let robot = config.robot;
        let n = robot.dof();
        if config.q0_rad.len() != n {
            return Err(Error::DimensionMismatch {
                what: "q0_rad",
                expected: n,
                got: config.q0_rad.len(),
            });
        }
        if !(config.skip_margin_m.is_finite() && config.skip_margin_m > 0.0) {
            return Err(Error::InvalidParameter {
                name: "skip_margin_m",
                value: config.skip_margin_m,
                expected: "a finite value > 0",
            });
        }
        let mut warm = stream_rng(config.run_seed, Stream::RunThermal);
        let instance = FrictionModel::sample(robot, config.instance_seed);
        let since_power_on = warm.random_range(0.0..=1800.0);
        let drift = ThermalDrift {
            warm_start_secs: instance.drift().warm_start_secs
                + config.session.map_or(since_power_on, |s| s.after_secs),
            ..*instance.drift()
        };
        let friction = instance.with_drift(drift);
        // The run starts where the previous one left the gearboxes: at rest, each joint holds a
        // friction torque somewhere within ±Fc.
        let presliding: Vec<f64> = (0..n).map(|_| warm.random_range(-1.0..=1.0)).collect();
        let mut plant_model = plant_chain(robot, config.instance_seed)?;
        if let Some(p) = &config.payload {
            plant_model = plant_with_payload(&plant_model, p)?;
        }
        let mut plant =
            ArmPlant::new(plant_model, armature_kg_m2(robot), friction, &config.q0_rad)?;
        plant.set_presliding_state(&presliding);
        plant.set_load_friction(&load_friction_per_joint(robot, config.load_friction));
        let mut scene = Scene::new(&config.scene)?;
        let ee = EeShape::of(robot);
        let tip = plant.chain().tool_pose(&config.q0_rad);
        scene.set_end_effector_at(ee.shared_shape(), &ee.tip_from_shape, ee.friction, &tip)?;
        let sway = if config.sway {
            TorsoSway::sample(config.run_seed)
        } else {
            TorsoSway::none()
        };
        let link_bodies = if config.link_colliders {
            add_link_bodies(&mut scene, &plant)?
        } else {
            Vec::new()
        };
        let h_secs = config.scene.dt_secs;
        let window_steps = ((TRUTH_WINDOW_SECS / h_secs).round() as usize).max(1);
        let mut world = Self {
            gravity_world: Vector3::new(0.0, 0.0, -config.scene.gravity_m_s2),
            plant,
            scene,
            ee,
            sway,
            steps: 0,
            h_secs,
            load: ContactLoad::none(),
            external: None,
            tip,
            contact: ContactWrench::ZERO,
            contact_steps: 0,
            min_ee_clearance_m: f64::INFINITY,
            min_link_clearance_m: f64::INFINITY,
            grasp: None,
            truth: GroundTruth::default(),
            window_steps,
            link_bodies,
            link_contacts: Vec::new(),
            config,
        };
        world.track_clearance(true);
        Ok(world)
    }

    /// The configuration.
    pub fn config(&self) -> &WorldConfig {
        &self.config
    }

    /// The plant.
    pub fn plant(&self) -> &ArmPlant {
        &self.plant
    }

    /// The plant's model (the true arm).
    pub fn plant_chain(&self) -> &Chain {
        self.plant.chain()
    }

    /// The scene.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The end effector's contact shape.
    pub fn ee_shape(&self) -> &EeShape {
        &self.ee
    }

    /// The torso's sway (none on the ARX).
    pub fn sway(&self) -> &TorsoSway {
        &self.sway
    }

    /// Simulated time, s.
    pub fn t_secs(&self) -> f64 {
        self.steps as f64 * self.h_secs
    }

    /// Plant steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The plant step, s.
    pub fn dt_secs(&self) -> f64 {
        self.h_secs
    }

    /// The plant's tip pose in the world (the arm's base frame is the world frame).
    pub fn world_from_tip(&self) -> Isometry3 {
        self.tip
    }

    /// The end effector's contact shape pose in the world.
    pub fn world_from_ee_shape(&self) -> Isometry3 {
        self.tip * self.ee.tip_from_shape
    }

    /// The engine's contact wrench on the end effector in the last step: world frame, torque
    /// about the tip origin.
    pub fn contact_wrench(&self) -> &ContactWrench {
        &self.contact
    }

    /// Plant steps in which the end effector touched anything.
    pub fn contact_steps(&self) -> u64 {
        self.contact_steps
    }

    /// Pose of an object in the world.
    ///
    /// # Errors
    /// An unknown object.
    pub fn world_from_object(&self, id: ObjectId) -> Result<Isometry3> {
        self.scene.world_from_object(id)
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
    /// (checked every [`WorldConfig::link_check_every`] steps), m.
    pub fn min_link_clearance_m(&self) -> f64 {
        self.min_link_clearance_m
    }

    /// Gravity as the plant feels it now, base frame, m/s².
    pub fn plant_gravity(&self) -> Vector3 {
        self.sway
            .gravity_in_base(self.t_secs(), &self.gravity_world)
    }

    /// The ground truth so far.
    pub fn truth(&self) -> &GroundTruth {
        &self.truth
    }

    /// Adds a dynamic box to the scene.
    ///
    /// # Errors
    /// Bad sizes, mass or friction.
    pub fn add_object(
        &mut self,
        spec: &BoxObject,
        world_from_object: &Isometry3,
    ) -> Result<ObjectId> {
        self.scene.add_object(spec, world_from_object)
    }

    /// Adds a dynamic object of any convex shape to the scene (see
    /// [`Scene::add_object_with_shape`]).
    ///
    /// # Errors
    /// Bad mass or friction.
    pub fn add_object_with_shape(
        &mut self,
        spec: &BoxObject,
        shape: SharedShape,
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

    /// Watches object `id`'s tilt in the ground truth from now on.
    ///
    /// # Errors
    /// An unknown object.
    pub fn watch(&mut self, id: ObjectId) -> Result<()> {
        let tilt = tilt_rad(&self.scene.world_from_object(id)?);
        if !self.truth.watched.iter().any(|w| w.id == id) {
            self.truth.watched.push(WatchedObject {
                id,
                max_tilt_rad: tilt,
            });
        }
        Ok(())
    }

    /// Sets what the gripper holds: `Some` makes the held object part of the kinematic end
    /// effector (one compound collider with the fingers), so the engine's contact force on it
    /// acts on the plant like a finger contact; `None` leaves the fingers alone (the object is
    /// dropped from the scene, not released: see [`ArmWorld::release_grasp`]). The held object's
    /// mass is not added to the plant (keep it light).
    ///
    /// # Errors
    /// A scene failure.
    pub fn set_grasp(&mut self, grasp: Option<Grasp>) -> Result<()> {
        let fingers = self.ee.shared_shape();
        match &grasp {
            None => self.scene.set_end_effector_at(
                fingers,
                &self.ee.tip_from_shape,
                self.ee.friction,
                &self.tip,
            )?,
            Some(g) => {
                let parts = vec![
                    (crate::scene::to_pose(&self.ee.tip_from_shape), fingers),
                    (crate::scene::to_pose(&g.tip_from_object), g.shape.clone()),
                ];
                self.scene.set_end_effector_at(
                    SharedShape::compound(parts),
                    &Isometry3::identity(),
                    self.ee.friction,
                    &self.tip,
                )?;
            }
        }
        self.grasp = grasp;
        Ok(())
    }

    /// What the gripper holds.
    pub fn grasp(&self) -> Option<&Grasp> {
        self.grasp.as_ref()
    }

    /// Lets go of the held object: it becomes a dynamic body where it is, watched by the ground
    /// truth ([`GroundTruth::released`]). `None` when nothing was held.
    ///
    /// # Errors
    /// A scene failure.
    pub fn release_grasp(&mut self) -> Result<Option<ObjectId>> {
        let Some(g) = self.grasp.take() else {
            return Ok(None);
        };
        let world_from_object = self.tip * g.tip_from_object;
        self.set_grasp(None)?;
        let id = self
            .scene
            .add_object_with_shape(&g.object, g.shape, &world_from_object)?;
        self.watch(id)?;
        self.truth.released = Some(id);
        Ok(Some(id))
    }

    /// Applies an external wrench to the end effector (world frame, about the tip origin; a
    /// push), on top of the engine's contacts, or none.
    pub fn set_external_wrench(&mut self, wrench: Option<Wrench>) {
        self.external = wrench;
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

    /// One step under the motors' `drives` (see the module docs).
    ///
    /// # Errors
    /// A degenerate plant matrix or a scene failure.
    pub fn step(&mut self, drives: &[JointDrive]) -> Result<()> {
        let gravity = self.plant_gravity();
        // The engine's contacts, and the external wrench on top.
        let pushed;
        let load = match &self.external {
            None => &self.load,
            Some(w) => {
                pushed = ContactLoad {
                    wrench: Wrench {
                        force_n: self.load.wrench.force_n + w.force_n,
                        torque_nm: self.load.wrench.torque_nm + w.torque_nm,
                    },
                    ..self.load.clone()
                };
                &pushed
            }
        };
        self.plant.step(drives, &gravity, load, self.h_secs)?;
        self.steps += 1;
        let tip = self.plant.tip_pose();
        self.tip = tip;
        let link_poses: Vec<Isometry3> = self
            .link_bodies
            .iter()
            .map(|&i| self.plant.link_pose(i))
            .collect();
        self.scene
            .step_or_skip_with_links(&tip, &link_poses, self.config.skip_margin_m)?;
        self.contact = self.scene.ee_contact_wrench()?;
        self.load = if self.contact.n_points > 0 {
            self.contact_steps += 1;
            self.contact_load(&tip)?
        } else {
            ContactLoad::none()
        };
        self.load.links = self.link_loads()?;
        let links = self
            .steps
            .is_multiple_of(self.config.link_check_every.max(1));
        self.track_clearance(links);
        self.update_truth()
    }

    /// The engine's contacts as a load on the plant: the wrench at the tip, the touched objects'
    /// masses along their normals, the force-weighted contact point.
    fn contact_load(&self, tip: &Isometry3) -> Result<ContactLoad> {
        let (inertia, point) = pushed_mass_and_point(&self.scene.ee_contacts()?);
        let p_world = point.unwrap_or(tip.translation.vector);
        Ok(ContactLoad {
            wrench: Wrench {
                force_n: self.contact.force_n,
                torque_nm: self.contact.torque_nm,
            },
            inertia_kg: inertia,
            point_in_tip_m: tip.inverse_transform_point(&p_world.into()).coords,
            links: Vec::new(),
        })
    }

    /// The engine's contacts on the link bodies as loads on the plant (and, for the truth,
    /// [`ArmWorld::link_contacts`]): each link's wrench about its force-weighted contact point
    /// and the masses it pushes.
    fn link_loads(&mut self) -> Result<Vec<LinkLoad>> {
        self.link_contacts.clear();
        let mut loads = Vec::new();
        for (k, &body) in self.link_bodies.iter().enumerate() {
            let (inertia, point) = pushed_mass_and_point(&self.scene.link_contacts(k)?);
            let Some(point_m) = point else {
                continue;
            };
            let wrench = self.scene.link_contact_wrench(k, &point_m)?;
            if wrench.n_points == 0 {
                continue;
            }
            self.link_contacts.push(LinkContact {
                body,
                wrench,
                point_m,
            });
            loads.push(LinkLoad {
                body,
                force_n: wrench.force_n,
                torque_nm: wrench.torque_nm,
                point_m,
                inertia_kg: inertia,
            });
        }
        Ok(loads)
    }

    /// The engine's contacts on links other than the end effector in the last step.
    pub fn link_contacts(&self) -> &[LinkContact] {
        &self.link_contacts
    }

    /// The chain link index of each link body in the engine (empty without
    /// [`WorldConfig::link_colliders`]).
    pub fn link_bodies(&self) -> &[usize] {
        &self.link_bodies
    }

    fn update_truth(&mut self) -> Result<()> {
        let f = self.contact.normal_force_n;
        if self.truth.first_contact_secs.is_none() && f > TOUCH_N {
            self.truth.first_contact_secs = Some(self.t_secs());
        }
        for c in &self.link_contacts {
            let f = c.wrench.normal_force_n;
            if f <= TOUCH_N {
                continue;
            }
            if self.truth.first_link_contact_secs.is_none() {
                self.truth.first_link_contact_secs = Some(self.steps as f64 * self.h_secs);
            }
            match self
                .truth
                .peak_link_force_n
                .iter_mut()
                .find(|(b, _)| *b == c.body)
            {
                Some((_, peak)) => *peak = peak.max(f),
                None => self.truth.peak_link_force_n.push((c.body, f)),
            }
        }
        self.truth.add_force(f, self.window_steps);
        for w in &mut self.truth.watched {
            let tilt = tilt_rad(&self.scene.world_from_object(w.id)?);
            w.max_tilt_rad = w.max_tilt_rad.max(tilt);
        }
        Ok(())
    }
}

/// The mass a body pushes through its contacts (`Σ m n nᵀ` over the touched free objects, kg)
/// and the contacts' force-weighted point (`None` without contacts).
fn pushed_mass_and_point(contacts: &[crate::scene::EeContact]) -> (Matrix3, Option<Vector3>) {
    let mut inertia = Matrix3::zeros();
    let mut point = Vector3::zeros();
    let mut weight = 0.0;
    for c in contacts {
        if c.mass_kg.is_finite() {
            inertia += c.normal * c.normal.transpose() * c.mass_kg;
        }
        let w = c.normal_force_n.max(1e-9);
        point += c.point_m * w;
        weight += w;
    }
    (inertia, (weight > 0.0).then(|| point / weight))
}

/// Puts every moving link of the plant but the last (the end effector's carrier, modelled by
/// [`EeShape`]) with collision shapes into the scene as a kinematic body; returns their chain
/// link indices.
fn add_link_bodies(scene: &mut Scene, plant: &ArmPlant) -> Result<Vec<usize>> {
    let chain = plant.chain();
    let n = chain.links().len();
    let mut out = Vec::new();
    for (i, link) in chain.links().iter().enumerate().take(n.saturating_sub(1)) {
        let parts: Vec<(parry3d::math::Pose, SharedShape)> = link
            .collisions()
            .iter()
            .filter_map(|c| {
                urdf_shape(&c.geometry).map(|(along_z, shape)| {
                    (crate::scene::to_pose(&(c.body_from_shape * along_z)), shape)
                })
            })
            .collect();
        if parts.is_empty() {
            continue;
        }
        scene.add_link_body(
            SharedShape::compound(parts),
            LINK_FRICTION,
            &plant.link_pose(i),
        )?;
        out.push(i);
    }
    Ok(out)
}

/// A URDF collision geometry as a parry shape, with the rotation that turns parry's y-axis
/// cylinders and capsules onto the URDF's z axis (`None` for meshes).
fn urdf_shape(g: &copre_robot::Geometry) -> Option<(Isometry3, SharedShape)> {
    use copre_robot::Geometry;
    let y_to_z = Isometry3::rotation(Vector3::x() * std::f64::consts::FRAC_PI_2);
    match g {
        Geometry::Box { size_m } => Some((
            Isometry3::identity(),
            SharedShape::cuboid(
                (size_m.x / 2.0) as f32,
                (size_m.y / 2.0) as f32,
                (size_m.z / 2.0) as f32,
            ),
        )),
        Geometry::Cylinder { radius_m, length_m } => Some((
            y_to_z,
            SharedShape::cylinder((length_m / 2.0) as f32, *radius_m as f32),
        )),
        Geometry::Capsule { radius_m, length_m } => Some((
            y_to_z,
            SharedShape::capsule_y((length_m / 2.0) as f32, *radius_m as f32),
        )),
        Geometry::Sphere { radius_m } => {
            Some((Isometry3::identity(), SharedShape::ball(*radius_m as f32)))
        }
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_truth_averages_the_force_over_its_window() {
        let mut t = GroundTruth::default();
        // A 1 ms impulse of 32 N reads as 1 N over a 32-step window.
        t.add_force(32.0, 32);
        for _ in 0..100 {
            t.add_force(0.0, 32);
        }
        assert!((t.peak_contact_force_n - 1.0).abs() < 1e-12);
        // A steady 2 N reaches 2 N once the window is full.
        for _ in 0..32 {
            t.add_force(2.0, 32);
        }
        assert!((t.peak_contact_force_n - 2.0).abs() < 1e-9);
    }
}
