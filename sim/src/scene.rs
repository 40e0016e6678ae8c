//! The rapier world: a fixed table, dynamic objects on it, and the bodies the simulator drives
//! into them (a kinematic end effector whose pose the caller sets every step, and compliant force
//! probes). Contact forces are read from the engine's solver impulses, normal and Coulomb friction
//! both, so the wrench on the end effector is what the engine actually applied.
//!
//! The API is `f64` nalgebra (like `copre_robot`); rapier works in `f32` and the conversion happens
//! here. Engine settings that matter where forces are read: [`FrictionModel::Coulomb`] (the default
//! `Simplified` model writes no per-contact tangent impulse) and `contact_recycling = false` (a
//! recycled contact can be stale by up to 5 cm · length unit; crates.md §1).

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use parry3d::bounding_volume::BoundingVolume;
use parry3d::shape::SharedShape;
use rapier3d::math::{Pose, Rotation, Vector};
use rapier3d::prelude::{
    BroadPhaseBvh, CCDSolver, CoefficientCombineRule, ColliderBuilder, ColliderHandle, ColliderSet,
    FrictionModel, ImpulseJointSet, IntegrationParameters, IslandManager, MultibodyJointSet,
    NarrowPhase, PhysicsPipeline, RigidBodyBuilder, RigidBodyHandle, RigidBodySet, SoftBodySet,
};
use rapier3d::utils::OrthonormalBasis;

use crate::{Error, Result};

/// Engine and table settings of a [`Scene`].
#[derive(Clone, Debug, PartialEq)]
pub struct SceneConfig {
    /// Physics step, s. The arm plant runs at 1 kHz, so the default is 0.001.
    pub dt_secs: f64,
    /// rapier's `num_solver_iterations` (substeps of its soft-TGS solver). The default is 2,
    /// not rapier's 4: the gauge reads every stack within 0.002 N of its 4-iteration reading, and
    /// the step is 30 % cheaper.
    pub solver_iterations: usize,
    /// Magnitude of gravity, m/s², acting along −z.
    pub gravity_m_s2: f64,
    /// Half extents of the table top slab, m.
    pub table_half_extents_m: [f64; 3],
    /// Centre of the table top surface in the world, m (the top is at `table_top_m[2]`).
    pub table_top_m: [f64; 3],
    /// The table collider's friction coefficient. Objects combine with it by their own rule
    /// (book stacks use `Multiply`, so with the default 1.0 their own coefficient is the pair's).
    pub table_friction: f64,
}

impl Default for SceneConfig {
    fn default() -> Self {
        Self {
            dt_secs: 0.001,
            solver_iterations: 2,
            gravity_m_s2: 9.81,
            table_half_extents_m: [0.6, 0.6, 0.02],
            table_top_m: [0.0, 0.0, 0.0],
            table_friction: 1.0,
        }
    }
}

/// A dynamic box-shaped object (a book stack, later a box or a cup's bounding block).
#[derive(Clone, Debug, PartialEq)]
pub struct BoxObject {
    /// Name for reports.
    pub name: String,
    /// Half extents along the object's x, y, z axes, m.
    pub half_extents_m: [f64; 3],
    /// Mass, kg (uniform density).
    pub mass_kg: f64,
    /// The collider's friction coefficient.
    pub friction: f64,
    /// How it combines with the other collider's coefficient (higher priority wins; crates.md §1).
    pub friction_rule: CoefficientCombineRule,
}

/// Handle of an object in a [`Scene`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ObjectId(usize);

impl ObjectId {
    /// Index of the object in insertion order.
    pub fn index(self) -> usize {
        self.0
    }
}

/// Handle of a compliant probe in a [`Scene`] (see [`Scene::add_probe`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ProbeId(usize);

/// The contact wrench on one body, summed over all its contacts in the last step, world frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactWrench {
    /// Total force on the body (normal + friction), N.
    pub force_n: Vector3<f64>,
    /// Total torque on the body about the reference point named by the accessor, N·m.
    pub torque_nm: Vector3<f64>,
    /// Sum of the normal-force magnitudes, N (≥ 0; zero means no load-bearing contact).
    pub normal_force_n: f64,
    /// Number of solver contact points that contributed.
    pub n_points: usize,
}

impl ContactWrench {
    /// No contact.
    pub const ZERO: Self = Self {
        force_n: Vector3::new(0.0, 0.0, 0.0),
        torque_nm: Vector3::new(0.0, 0.0, 0.0),
        normal_force_n: 0.0,
        n_points: 0,
    };
}

struct Object {
    body: RigidBodyHandle,
    collider: ColliderHandle,
    spec: BoxObject,
}

struct Probe {
    body: RigidBodyHandle,
    collider: ColliderHandle,
    axis: Vector3<f64>,
}

struct EndEffector {
    body: RigidBodyHandle,
    collider: ColliderHandle,
}

/// A kinematic body carrying one arm link's collision shapes (other than the end effector's).
struct LinkBody {
    body: RigidBodyHandle,
    collider: ColliderHandle,
}

/// One object the end effector touched in the last step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EeContact {
    /// The object touched (`None`: the table or another non-object collider).
    pub object: Option<ObjectId>,
    /// Mass of the touched body, kg (infinite for a fixed or kinematic one).
    pub mass_kg: f64,
    /// Mean contact normal pointing from the end effector into the object, world frame.
    pub normal: Vector3<f64>,
    /// Sum of the normal-force magnitudes of this pair, N.
    pub normal_force_n: f64,
    /// Mean contact point, world frame, m.
    pub point_m: Vector3<f64>,
}

/// A rapier world holding the table, the objects, an optional kinematic end effector and probes.
pub struct Scene {
    config: SceneConfig,
    params: IntegrationParameters,
    gravity: Vector,
    pipeline: PhysicsPipeline,
    islands: IslandManager,
    broad_phase: BroadPhaseBvh,
    narrow_phase: NarrowPhase,
    bodies: RigidBodySet,
    colliders: ColliderSet,
    impulse_joints: ImpulseJointSet,
    multibody_joints: MultibodyJointSet,
    soft_bodies: SoftBodySet,
    ccd: CCDSolver,
    table_collider: ColliderHandle,
    objects: Vec<Object>,
    probes: Vec<Probe>,
    ee: Option<EndEffector>,
    links: Vec<LinkBody>,
    t_secs: f64,
    steps: u64,
    /// Whether the last call to [`Scene::step_or_skip`] skipped the engine.
    skipped_last: bool,
    /// Steps the engine actually ran.
    engine_steps: u64,
}

/// `f64` nalgebra pose → rapier pose.
pub fn to_pose(iso: &Isometry3<f64>) -> Pose {
    let t = iso.translation.vector;
    let q = iso.rotation.quaternion();
    Pose::from_parts(
        Vector::new(t.x as f32, t.y as f32, t.z as f32),
        Rotation::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32).normalize(),
    )
}

/// rapier pose → `f64` nalgebra pose.
pub fn from_pose(pose: &Pose) -> Isometry3<f64> {
    let t = pose.translation;
    let r = pose.rotation;
    Isometry3::from_parts(
        Translation3::new(f64::from(t.x), f64::from(t.y), f64::from(t.z)),
        UnitQuaternion::new_normalize(Quaternion::new(
            f64::from(r.w),
            f64::from(r.x),
            f64::from(r.y),
            f64::from(r.z),
        )),
    )
}

fn to_vec(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x as f32, v.y as f32, v.z as f32)
}

fn from_vec(v: Vector) -> Vector3<f64> {
    Vector3::new(f64::from(v.x), f64::from(v.y), f64::from(v.z))
}

fn check_positive(name: &'static str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(Error::InvalidParameter {
            name,
            value,
            expected: "a finite value > 0",
        })
    }
}

fn check_friction(name: &'static str, value: f64) -> Result<()> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(Error::InvalidParameter {
            name,
            value,
            expected: "a finite coefficient ≥ 0",
        })
    }
}

impl Scene {
    /// An empty scene with its table. Fails on a non-positive step, zero solver iterations, or
    /// non-positive table extents.
    pub fn new(config: &SceneConfig) -> Result<Self> {
        check_positive("dt_secs", config.dt_secs)?;
        if config.solver_iterations == 0 {
            return Err(Error::InvalidParameter {
                name: "solver_iterations",
                value: 0.0,
                expected: "at least 1",
            });
        }
        for &h in &config.table_half_extents_m {
            check_positive("table_half_extents_m", h)?;
        }
        check_friction("table_friction", config.table_friction)?;
        if !config.gravity_m_s2.is_finite() {
            return Err(Error::InvalidParameter {
                name: "gravity_m_s2",
                value: config.gravity_m_s2,
                expected: "a finite value",
            });
        }

        let params = IntegrationParameters {
            dt: config.dt_secs as f32,
            num_solver_iterations: config.solver_iterations,
            friction_model: FrictionModel::Coulomb,
            contact_recycling: false,
            ..IntegrationParameters::default()
        };

        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let [hx, hy, hz] = config.table_half_extents_m;
        let [tx, ty, tz] = config.table_top_m;
        let table = bodies.insert(RigidBodyBuilder::fixed().translation(Vector::new(
            tx as f32,
            ty as f32,
            (tz - hz) as f32,
        )));
        let table_collider = colliders.insert_with_parent(
            ColliderBuilder::cuboid(hx as f32, hy as f32, hz as f32)
                .friction(config.table_friction as f32)
                .friction_combine_rule(CoefficientCombineRule::Average),
            table,
            &mut bodies,
        );

        Ok(Self {
            config: config.clone(),
            params,
            gravity: Vector::new(0.0, 0.0, -(config.gravity_m_s2 as f32)),
            pipeline: PhysicsPipeline::new(),
            islands: IslandManager::new(),
            broad_phase: BroadPhaseBvh::new(),
            narrow_phase: NarrowPhase::new(),
            bodies,
            colliders,
            impulse_joints: ImpulseJointSet::new(),
            multibody_joints: MultibodyJointSet::new(),
            soft_bodies: SoftBodySet::new(),
            ccd: CCDSolver::new(),
            table_collider,
            objects: Vec::new(),
            probes: Vec::new(),
            ee: None,
            links: Vec::new(),
            t_secs: 0.0,
            steps: 0,
            skipped_last: false,
            engine_steps: 0,
        })
    }

    /// The configuration the scene was built with.
    pub fn config(&self) -> &SceneConfig {
        &self.config
    }

    /// Height of the table top, m.
    pub fn table_top_z_m(&self) -> f64 {
        self.config.table_top_m[2]
    }

    /// Simulated time, s (steps × dt).
    pub fn t_secs(&self) -> f64 {
        self.t_secs
    }

    /// Physics step, s.
    pub fn dt_secs(&self) -> f64 {
        self.config.dt_secs
    }

    /// Adds a dynamic box at `world_from_object` (its centre). Fails on non-positive extents or
    /// mass, or a negative friction coefficient.
    pub fn add_object(
        &mut self,
        spec: &BoxObject,
        world_from_object: &Isometry3<f64>,
    ) -> Result<ObjectId> {
        let [hx, hy, hz] = spec.half_extents_m;
        let shape = SharedShape::cuboid(hx as f32, hy as f32, hz as f32);
        self.add_object_with_shape(spec, shape, world_from_object)
    }

    /// Adds a dynamic object of any convex `shape` (object frame = its centre) at
    /// `world_from_object`, with the mass, friction and name of `spec`; `spec.half_extents_m`
    /// describes its bounding box for reports (a cup: a cylinder). Fails as
    /// [`Scene::add_object`].
    pub fn add_object_with_shape(
        &mut self,
        spec: &BoxObject,
        shape: SharedShape,
        world_from_object: &Isometry3<f64>,
    ) -> Result<ObjectId> {
        for &h in &spec.half_extents_m {
            check_positive("half_extents_m", h)?;
        }
        check_positive("mass_kg", spec.mass_kg)?;
        check_friction("friction", spec.friction)?;
        Ok(self.push_object(
            spec,
            RigidBodyBuilder::dynamic().pose(to_pose(world_from_object)),
            ColliderBuilder::new(shape).mass(spec.mass_kg as f32),
        ))
    }

    /// Inserts `body` with `collider` (given `spec`'s friction) as the next object.
    fn push_object(
        &mut self,
        spec: &BoxObject,
        body: RigidBodyBuilder,
        collider: ColliderBuilder,
    ) -> ObjectId {
        let body = self.bodies.insert(body);
        let collider = self.colliders.insert_with_parent(
            collider
                .friction(spec.friction as f32)
                .friction_combine_rule(spec.friction_rule),
            body,
            &mut self.bodies,
        );
        self.objects.push(Object {
            body,
            collider,
            spec: spec.clone(),
        });
        ObjectId(self.objects.len() - 1)
    }

    /// Adds a fixed box (a shelf's back board, a wall) at `world_from_object`: it never moves,
    /// `spec.mass_kg` is ignored. Fails as [`Scene::add_object`] for bad sizes or friction.
    pub fn add_fixed_object(
        &mut self,
        spec: &BoxObject,
        world_from_object: &Isometry3<f64>,
    ) -> Result<ObjectId> {
        for &h in &spec.half_extents_m {
            check_positive("half_extents_m", h)?;
        }
        check_friction("friction", spec.friction)?;
        let [hx, hy, hz] = spec.half_extents_m;
        Ok(self.push_object(
            spec,
            RigidBodyBuilder::fixed().pose(to_pose(world_from_object)),
            ColliderBuilder::cuboid(hx as f32, hy as f32, hz as f32),
        ))
    }

    fn object(&self, id: ObjectId) -> Result<&Object> {
        self.objects.get(id.0).ok_or(Error::UnknownObject {
            index: id.0,
            count: self.objects.len(),
        })
    }

    /// The object's description.
    pub fn object_spec(&self, id: ObjectId) -> Result<&BoxObject> {
        Ok(&self.object(id)?.spec)
    }

    /// Pose of the object's centre in the world.
    pub fn world_from_object(&self, id: ObjectId) -> Result<Isometry3<f64>> {
        let o = self.object(id)?;
        Ok(from_pose(self.bodies[o.body].position()))
    }

    /// Linear velocity of the object's centre of mass, world frame, m/s.
    pub fn object_linvel_m_s(&self, id: ObjectId) -> Result<Vector3<f64>> {
        let o = self.object(id)?;
        Ok(from_vec(self.bodies[o.body].linvel()))
    }

    /// Sets the object's linear velocity, m/s, world frame (waking it up).
    pub fn set_object_linvel_m_s(&mut self, id: ObjectId, linvel_m_s: &Vector3<f64>) -> Result<()> {
        let body = self.object(id)?.body;
        self.bodies[body].set_linvel(to_vec(linvel_m_s), true);
        Ok(())
    }

    /// Contact wrench on the object from everything touching it, with the torque about its centre
    /// of mass.
    pub fn object_contact_wrench(&self, id: ObjectId) -> Result<ContactWrench> {
        let o = self.object(id)?;
        let com = self.bodies[o.body].center_of_mass();
        Ok(self.contact_wrench_on(o.collider, com, None))
    }

    /// Contact wrench on the object from the table alone, torque about its centre of mass.
    pub fn object_table_wrench(&self, id: ObjectId) -> Result<ContactWrench> {
        let o = self.object(id)?;
        let com = self.bodies[o.body].center_of_mass();
        Ok(self.contact_wrench_on(o.collider, com, Some(self.table_collider)))
    }

    /// Sets (or replaces) the end effector: a kinematic, position-based body carrying `shape`
    /// (in the end-effector frame) at `world_from_ee`. `friction` is its collider's coefficient,
    /// combined with the object's by the object's rule.
    pub fn set_end_effector(
        &mut self,
        shape: SharedShape,
        friction: f64,
        world_from_ee: &Isometry3<f64>,
    ) -> Result<()> {
        self.set_end_effector_at(shape, &Isometry3::identity(), friction, world_from_ee)
    }

    /// As [`Scene::set_end_effector`], with the shape placed at `ee_from_shape` in the
    /// end-effector frame (the arm's tip frame: wrenches are then about the tip origin).
    pub fn set_end_effector_at(
        &mut self,
        shape: SharedShape,
        ee_from_shape: &Isometry3<f64>,
        friction: f64,
        world_from_ee: &Isometry3<f64>,
    ) -> Result<()> {
        check_friction("friction", friction)?;
        if let Some(old) = self.ee.take() {
            self.bodies.remove(
                old.body,
                &mut self.islands,
                &mut self.colliders,
                &mut self.impulse_joints,
                &mut self.multibody_joints,
                &mut self.soft_bodies,
                true,
            );
        }
        let body = self
            .bodies
            .insert(RigidBodyBuilder::kinematic_position_based().pose(to_pose(world_from_ee)));
        let collider = self.colliders.insert_with_parent(
            ColliderBuilder::new(shape)
                .position(to_pose(ee_from_shape))
                .friction(friction as f32),
            body,
            &mut self.bodies,
        );
        self.ee = Some(EndEffector { body, collider });
        Ok(())
    }

    /// Moves the end effector to `world_from_ee` at once, with no velocity and no contact
    /// (for steps the engine skips; see [`Scene::step_or_skip`]).
    pub fn teleport_ee(&mut self, world_from_ee: &Isometry3<f64>) -> Result<()> {
        let ee = self.ee.as_ref().ok_or(Error::NoEndEffector)?;
        self.bodies[ee.body].set_position(to_pose(world_from_ee), false);
        Ok(())
    }

    /// Whether every dynamic object is asleep and `world_from_ee` keeps the end effector's shape
    /// more than `margin_m` from every object's bounding box: then a step would change nothing.
    pub fn is_idle_with_ee_at(&self, world_from_ee: &Isometry3<f64>, margin_m: f64) -> bool {
        self.is_idle_at(world_from_ee, &[], margin_m)
    }

    /// As [`Scene::is_idle_with_ee_at`], with the link bodies at `world_from_links` (one pose
    /// per link body, in [`Scene::add_link_body`] order) kept clear as well.
    pub fn is_idle_at(
        &self,
        world_from_ee: &Isometry3<f64>,
        world_from_links: &[Isometry3<f64>],
        margin_m: f64,
    ) -> bool {
        let asleep = self
            .objects
            .iter()
            .all(|o| self.bodies[o.body].is_fixed() || self.bodies[o.body].is_sleeping());
        if !asleep {
            return false;
        }
        let clear = |collider: ColliderHandle, world_from_body: &Isometry3<f64>| {
            let col = &self.colliders[collider];
            let Some(rel) = col.position_wrt_parent() else {
                return false;
            };
            let pose = to_pose(world_from_body) * *rel;
            let aabb = col.shape().compute_aabb(&pose).loosened(margin_m as f32);
            self.objects
                .iter()
                .all(|o| !self.colliders[o.collider].compute_aabb().intersects(&aabb))
        };
        if let Some(ee) = self.ee.as_ref()
            && !clear(ee.collider, world_from_ee)
        {
            return false;
        }
        self.links
            .iter()
            .zip(world_from_links)
            .all(|(l, pose)| clear(l.collider, pose))
    }

    /// Adds a kinematic body carrying an arm link's collision `shape` (in the link's frame) at
    /// `world_from_link`; returns its index. Like the end effector, it touches objects only
    /// (kinematic bodies meet neither the table nor each other in rapier).
    ///
    /// # Errors
    /// A bad friction coefficient.
    pub fn add_link_body(
        &mut self,
        shape: SharedShape,
        friction: f64,
        world_from_link: &Isometry3<f64>,
    ) -> Result<usize> {
        check_friction("friction", friction)?;
        let body = self
            .bodies
            .insert(RigidBodyBuilder::kinematic_position_based().pose(to_pose(world_from_link)));
        let collider = self.colliders.insert_with_parent(
            ColliderBuilder::new(shape).friction(friction as f32),
            body,
            &mut self.bodies,
        );
        self.links.push(LinkBody { body, collider });
        Ok(self.links.len() - 1)
    }

    fn link(&self, k: usize) -> Result<&LinkBody> {
        self.links.get(k).ok_or(Error::InvalidParameter {
            name: "link body",
            value: k as f64,
            expected: "an index below the number of link bodies",
        })
    }

    /// The contact wrench on link body `k` in the last step, world frame, torque about
    /// `about_m` (world frame). Zero after a skipped step.
    ///
    /// # Errors
    /// An unknown link body.
    pub fn link_contact_wrench(&self, k: usize, about_m: &Vector3<f64>) -> Result<ContactWrench> {
        let l = self.link(k)?;
        if self.skipped_last {
            return Ok(ContactWrench::ZERO);
        }
        Ok(self.contact_wrench_on(l.collider, to_vec(about_m), None))
    }

    /// Every object link body `k` touched in the last step (as [`Scene::ee_contacts`]).
    ///
    /// # Errors
    /// An unknown link body.
    pub fn link_contacts(&self, k: usize) -> Result<Vec<EeContact>> {
        let l = self.link(k)?;
        Ok(self.contacts_of(l.collider))
    }

    /// The distance from link body `k`'s shape to `shape` at `world_from_shape`, m (zero when
    /// they touch or overlap).
    ///
    /// # Errors
    /// An unknown link body, or a shape pair parry cannot measure.
    pub fn link_distance_m(
        &self,
        k: usize,
        shape: &SharedShape,
        world_from_shape: &Isometry3<f64>,
    ) -> Result<f64> {
        let l = self.link(k)?;
        let col = &self.colliders[l.collider];
        parry3d::query::distance(
            col.position(),
            col.shape(),
            &to_pose(world_from_shape),
            shape.as_ref(),
        )
        .map(|d| f64::from(d.distance))
        .map_err(|_| Error::InvalidParameter {
            name: "shape",
            value: f64::NAN,
            expected: "a shape parry measures distances to",
        })
    }

    /// Engine steps actually run (excluding those [`Scene::step_or_skip`] skipped).
    pub fn engine_steps(&self) -> u64 {
        self.engine_steps
    }

    /// Every object (or the table) the end effector touched in the last step, with the mass the
    /// end effector had to move, in contact-pair order. Empty after a skipped step.
    pub fn ee_contacts(&self) -> Result<Vec<EeContact>> {
        let ee = self.ee.as_ref().ok_or(Error::NoEndEffector)?;
        Ok(self.contacts_of(ee.collider))
    }

    /// The contacts of one collider in the last step (see [`Scene::ee_contacts`]).
    fn contacts_of(&self, collider: ColliderHandle) -> Vec<EeContact> {
        let mut out = Vec::new();
        if self.skipped_last {
            return out;
        }
        for pair in self.narrow_phase.contact_pairs_with(collider) {
            if !pair.has_any_active_contact() {
                continue;
            }
            let (partner, sign) = if pair.collider1 == collider {
                (pair.collider2, 1.0f32)
            } else {
                (pair.collider1, -1.0f32)
            };
            let (Some(c1), Some(c2)) = (
                self.colliders.get(pair.collider1),
                self.colliders.get(pair.collider2),
            ) else {
                continue;
            };
            let mut normal = Vector::ZERO;
            let mut point = Vector::ZERO;
            let mut force = 0.0f32;
            let mut count = 0usize;
            for m in pair.solver_manifolds() {
                for sc in m.data.solver_contacts.iter() {
                    let Some(pt) = m.points.get(sc.contact_indices()[0] as usize) else {
                        continue;
                    };
                    let p = 0.5
                        * (c1.position().transform_point(pt.local_p1)
                            + c2.position().transform_point(pt.local_p2));
                    normal += m.data.normal * sign;
                    point += p;
                    force += pt.data.impulse / self.params.dt;
                    count += 1;
                }
            }
            if count == 0 {
                continue;
            }
            let object = self
                .objects
                .iter()
                .position(|o| o.collider == partner)
                .map(ObjectId);
            let mass_kg = self
                .colliders
                .get(partner)
                .and_then(|c| c.parent())
                .and_then(|b| self.bodies.get(b))
                .filter(|b| b.is_dynamic())
                .map_or(f64::INFINITY, |b| f64::from(b.mass()));
            let normal = from_vec(normal)
                .try_normalize(1e-9)
                .unwrap_or_else(Vector3::zeros);
            out.push(EeContact {
                object,
                mass_kg,
                normal,
                normal_force_n: f64::from(force),
                point_m: from_vec(point / count as f32),
            });
        }
        out
    }

    /// Sets the pose the end effector reaches at the end of the next [`Scene::step`]. rapier
    /// derives its velocity from the pose change, so objects it touches are pushed consistently.
    pub fn set_ee_pose(&mut self, world_from_ee: &Isometry3<f64>) -> Result<()> {
        let ee = self.ee.as_ref().ok_or(Error::NoEndEffector)?;
        self.bodies[ee.body].set_next_kinematic_position(to_pose(world_from_ee));
        Ok(())
    }

    /// Current pose of the end effector.
    pub fn world_from_ee(&self) -> Result<Isometry3<f64>> {
        let ee = self.ee.as_ref().ok_or(Error::NoEndEffector)?;
        Ok(from_pose(self.bodies[ee.body].position()))
    }

    /// Contact wrench on the end effector in the last step, world frame, torque about the
    /// end-effector origin. This is the force the arm must feel.
    pub fn ee_contact_wrench(&self) -> Result<ContactWrench> {
        let ee = self.ee.as_ref().ok_or(Error::NoEndEffector)?;
        if self.skipped_last {
            return Ok(ContactWrench::ZERO);
        }
        let origin = self.bodies[ee.body].position().translation;
        Ok(self.contact_wrench_on(ee.collider, origin, None))
    }

    /// Adds a compliant probe tip: a dynamic body of `mass_kg` carrying `shape`, free to translate
    /// only along the world direction `axis` (no rotation, no gravity: it rides on a guide). The
    /// caller applies the force of whatever holds it with [`Scene::set_probe_force`].
    pub fn add_probe(
        &mut self,
        shape: SharedShape,
        friction: f64,
        mass_kg: f64,
        world_from_probe: &Isometry3<f64>,
        axis: Vector3<f64>,
    ) -> Result<ProbeId> {
        check_positive("mass_kg", mass_kg)?;
        check_friction("friction", friction)?;
        let axis = axis.try_normalize(1e-9).ok_or(Error::InvalidParameter {
            name: "axis",
            value: 0.0,
            expected: "a non-zero vector",
        })?;
        // Only world-axis-aligned guides are expressible with rapier's locked translations.
        let enabled = [
            axis.x.abs() > 1e-9,
            axis.y.abs() > 1e-9,
            axis.z.abs() > 1e-9,
        ];
        if enabled.iter().filter(|&&e| e).count() != 1 {
            return Err(Error::InvalidParameter {
                name: "axis",
                value: f64::NAN,
                expected: "a world axis (±x, ±y or ±z)",
            });
        }
        let body = self.bodies.insert(
            RigidBodyBuilder::dynamic()
                .pose(to_pose(world_from_probe))
                .enabled_translations(enabled[0], enabled[1], enabled[2])
                .lock_rotations()
                .gravity_scale(0.0)
                .can_sleep(false),
        );
        let collider = self.colliders.insert_with_parent(
            ColliderBuilder::new(shape)
                .mass(mass_kg as f32)
                .friction(friction as f32),
            body,
            &mut self.bodies,
        );
        self.probes.push(Probe {
            body,
            collider,
            axis,
        });
        Ok(ProbeId(self.probes.len() - 1))
    }

    fn probe(&self, id: ProbeId) -> Result<&Probe> {
        self.probes.get(id.0).ok_or(Error::UnknownProbe {
            index: id.0,
            count: self.probes.len(),
        })
    }

    /// Sets the external force on the probe along its axis for the coming steps, N.
    pub fn set_probe_force(&mut self, id: ProbeId, force_n: f64) -> Result<()> {
        let (body, axis) = {
            let p = self.probe(id)?;
            (p.body, p.axis)
        };
        let rb = &mut self.bodies[body];
        rb.reset_forces(true);
        rb.add_force(to_vec(&(axis * force_n)), true);
        Ok(())
    }

    /// Probe position along its axis, m (world coordinate of its origin projected on the axis).
    pub fn probe_position_m(&self, id: ProbeId) -> Result<f64> {
        let p = self.probe(id)?;
        Ok(from_vec(self.bodies[p.body].translation()).dot(&p.axis))
    }

    /// Probe velocity along its axis, m/s.
    pub fn probe_velocity_m_s(&self, id: ProbeId) -> Result<f64> {
        let p = self.probe(id)?;
        Ok(from_vec(self.bodies[p.body].linvel()).dot(&p.axis))
    }

    /// Contact wrench on the probe in the last step, torque about its origin.
    pub fn probe_contact_wrench(&self, id: ProbeId) -> Result<ContactWrench> {
        let p = self.probe(id)?;
        let origin = self.bodies[p.body].position().translation;
        Ok(self.contact_wrench_on(p.collider, origin, None))
    }

    /// Advances the world by one step, or, when [`Scene::is_idle_with_ee_at`] holds for the end
    /// effector's next pose with `margin_m`, only moves the end effector there
    /// ([`Scene::teleport_ee`]) and advances the clock: nothing could have moved. Returns whether
    /// the engine ran. Call [`Scene::set_ee_pose`] first either way.
    pub fn step_or_skip(
        &mut self,
        world_from_ee_next: &Isometry3<f64>,
        margin_m: f64,
    ) -> Result<bool> {
        self.step_or_skip_with_links(world_from_ee_next, &[], margin_m)
    }

    /// As [`Scene::step_or_skip`], moving the link bodies to `world_from_links_next` too (one
    /// pose per link body; the idle test keeps them clear as well).
    ///
    /// # Errors
    /// No end effector, or another number of poses than link bodies.
    pub fn step_or_skip_with_links(
        &mut self,
        world_from_ee_next: &Isometry3<f64>,
        world_from_links_next: &[Isometry3<f64>],
        margin_m: f64,
    ) -> Result<bool> {
        if !world_from_links_next.is_empty() && world_from_links_next.len() != self.links.len() {
            return Err(Error::InvalidParameter {
                name: "link poses",
                value: world_from_links_next.len() as f64,
                expected: "one pose per link body",
            });
        }
        let idle = self.is_idle_at(world_from_ee_next, world_from_links_next, margin_m);
        for (l, pose) in self.links.iter().zip(world_from_links_next) {
            let body = &mut self.bodies[l.body];
            if idle {
                body.set_position(to_pose(pose), false);
            } else {
                body.set_next_kinematic_position(to_pose(pose));
            }
        }
        if idle {
            self.teleport_ee(world_from_ee_next)?;
            self.steps += 1;
            self.t_secs = self.steps as f64 * self.config.dt_secs;
            self.skipped_last = true;
            Ok(false)
        } else {
            self.set_ee_pose(world_from_ee_next)?;
            self.step();
            Ok(true)
        }
    }

    /// Advances the world by one step of `dt_secs`.
    pub fn step(&mut self) {
        self.pipeline.step(
            self.gravity,
            &self.params,
            &mut self.islands,
            &mut self.broad_phase,
            &mut self.narrow_phase,
            &mut self.bodies,
            &mut self.colliders,
            &mut self.impulse_joints,
            &mut self.multibody_joints,
            &mut self.soft_bodies,
            &mut self.ccd,
            &(),
            &(),
        );
        self.steps += 1;
        self.engine_steps += 1;
        self.skipped_last = false;
        self.t_secs = self.steps as f64 * self.config.dt_secs;
    }

    /// Sums the solver impulses of every contact of `collider` (only those with `other` when
    /// given) into the force and torque it received, divided by dt.
    ///
    /// rapier applies each contact's normal impulse `λ` to the first collider's body along
    /// `−n` (n = manifold normal, from collider 1 to 2) and its Coulomb friction impulse
    /// `(τ₁, τ₂)` along the tangent basis `t₁ = (−n).orthonormal_vector()`, `t₂ = (−n) × t₁`
    /// (`contact_with_coulomb_friction.rs`); the second body receives the opposite.
    fn contact_wrench_on(
        &self,
        collider: ColliderHandle,
        about: Vector,
        other: Option<ColliderHandle>,
    ) -> ContactWrench {
        let inv_dt = 1.0 / self.params.dt;
        let mut force = Vector::ZERO;
        let mut torque = Vector::ZERO;
        let mut normal = 0.0f32;
        let mut n_points = 0;
        for pair in self.narrow_phase.contact_pairs_with(collider) {
            if !pair.has_any_active_contact() {
                continue;
            }
            let partner = if pair.collider1 == collider {
                pair.collider2
            } else {
                pair.collider1
            };
            if other.is_some_and(|o| o != partner) {
                continue;
            }
            let sign = if pair.collider1 == collider {
                1.0
            } else {
                -1.0
            };
            let (Some(c1), Some(c2)) = (
                self.colliders.get(pair.collider1),
                self.colliders.get(pair.collider2),
            ) else {
                continue;
            };
            for m in pair.solver_manifolds() {
                let dir1 = -m.data.normal;
                let t1 = dir1.orthonormal_vector();
                let t2 = dir1.cross(t1);
                for sc in m.data.solver_contacts.iter() {
                    let Some(pt) = m.points.get(sc.contact_indices()[0] as usize) else {
                        continue;
                    };
                    let d = &pt.data;
                    let impulse =
                        dir1 * d.impulse + t1 * d.tangent_impulse.x + t2 * d.tangent_impulse.y;
                    let f = impulse * (sign * inv_dt);
                    let p = 0.5
                        * (c1.position().transform_point(pt.local_p1)
                            + c2.position().transform_point(pt.local_p2));
                    force += f;
                    torque += (p - about).cross(f);
                    normal += d.impulse * inv_dt;
                    n_points += 1;
                }
            }
        }
        ContactWrench {
            force_n: from_vec(force),
            torque_nm: from_vec(torque),
            normal_force_n: f64::from(normal),
            n_points,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn crate_box(mass_kg: f64, friction: f64) -> BoxObject {
        BoxObject {
            name: "box".into(),
            half_extents_m: [0.05, 0.05, 0.05],
            mass_kg,
            friction,
            friction_rule: CoefficientCombineRule::Multiply,
        }
    }

    #[test]
    fn pose_conversion_round_trips() {
        let iso = Isometry3::new(Vector3::new(0.1, -0.2, 0.3), Vector3::new(0.3, -0.1, 0.7));
        let back = from_pose(&to_pose(&iso));
        assert!((back.translation.vector - iso.translation.vector).norm() < 1e-6);
        assert!(back.rotation.angle_to(&iso.rotation) < 1e-6);
    }

    #[test]
    fn table_carries_a_resting_box_with_its_weight() {
        let mut scene = Scene::new(&SceneConfig::default()).unwrap();
        let id = scene
            .add_object(
                &crate_box(0.5, 0.4),
                &Isometry3::translation(0.0, 0.0, 0.05),
            )
            .unwrap();
        for _ in 0..300 {
            scene.step();
        }
        let w = scene.object_table_wrench(id).unwrap();
        assert!(
            (w.force_n.z - 0.5 * 9.81).abs() < 0.01 * 0.5 * 9.81,
            "{:?}",
            w.force_n
        );
        assert!(w.force_n.xy().norm() < 1e-3, "{:?}", w.force_n);
        assert!((w.normal_force_n - 0.5 * 9.81).abs() < 0.05);
    }

    #[test]
    fn friction_on_a_pushed_box_opposes_its_motion_and_equals_kappa_mu_n() {
        // A frictionless kinematic plate pushes a 0.5 kg cube (μ = 0.4 with the table's 1.0,
        // Multiply) along +x at 3 cm/s. The plate's push (its normal force) and the table's
        // friction read from the tangent impulses must agree, and equal κ·μ·m·g: rapier's Coulomb
        // solver tilts each corner's friction (see `books`), κ = 0.9363 for a cube.
        let mut scene = Scene::new(&SceneConfig::default()).unwrap();
        let id = scene
            .add_object(
                &crate_box(0.5, 0.4),
                &Isometry3::translation(0.0, 0.0, 0.05),
            )
            .unwrap();
        let plate = SharedShape::cuboid(0.01, 0.04, 0.03);
        let x0 = -0.05 - 0.01 - 0.002;
        scene
            .set_end_effector(plate, 0.0, &Isometry3::translation(x0, 0.0, 0.035))
            .unwrap();
        let v = 0.03;
        let mut push = Vec::new();
        let mut fric = Vec::new();
        for k in 1..=2000 {
            let x = x0 + v * k as f64 * 0.001;
            scene
                .set_ee_pose(&Isometry3::translation(x, 0.0, 0.035))
                .unwrap();
            scene.step();
            if k > 1000 {
                push.push(-scene.ee_contact_wrench().unwrap().force_n.x);
                fric.push(scene.object_table_wrench(id).unwrap().force_n.x);
            }
        }
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let kappa = crate::coulomb_corner_factor([0.05; 3], nalgebra::Vector2::new(1.0, 0.0));
        let expected = kappa * 0.4 * 0.5 * 9.81;
        assert!(
            (mean(&push) - expected).abs() < 0.005 * expected,
            "push {}",
            mean(&push)
        );
        assert!(
            (mean(&fric) + expected).abs() < 0.005 * expected,
            "friction {}",
            mean(&fric)
        );
        let vel = scene.object_linvel_m_s(id).unwrap();
        assert!((vel.x - v).abs() < 1e-3, "{vel:?}");
    }

    #[test]
    fn bad_configuration_is_an_error() {
        let config = SceneConfig {
            dt_secs: 0.0,
            ..SceneConfig::default()
        };
        assert!(matches!(
            Scene::new(&config),
            Err(Error::InvalidParameter {
                name: "dt_secs",
                ..
            })
        ));
        let mut scene = Scene::new(&SceneConfig::default()).unwrap();
        assert!(matches!(
            scene.ee_contact_wrench(),
            Err(Error::NoEndEffector)
        ));
        assert!(
            scene
                .add_object(&crate_box(-1.0, 0.4), &Isometry3::identity())
                .is_err()
        );
    }
}
