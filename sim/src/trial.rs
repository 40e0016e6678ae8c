//! One run of the protocol: a pushing trial with a stack, its task-matched twin without one, or a
//! broad contact-free motion, driven through the [`Arm`] interface by a user loop streaming IK
//! commands, optionally recorded, with its ground truth measured in the engine.
//!
//! # Recording
//! `/joint_states` gets every sample the user loop read; `/joint_commands` every command, stamped
//! one plant step after the poll it answered ([`SimArm::command_t_secs`]), preceded by the
//! SDK's hold of the start position at t = 0. Ground truth (detectors never read it):
//! - `/ground_truth/contact_label` at every sample: whether the engine's normal force on the end
//!   effector exceeded [`CONTACT_THRESHOLD_N`] at the reading's time;
//! - contact trials: `/ground_truth/contact_wrench` at 500 Hz, the engine's force on the stack
//!   from the end effector (the reaction of the wrench on the arm), frame `world`, torque about
//!   the world origin;
//! - `/ground_truth/events`: `trial` (at 0, the run's description), `push_start` and `push_end`
//!   (the commanded push segment), and for contact trials `t_ref` (the end effector's leading
//!   face crosses the plane of the stack's initial face: the geometric contact reference),
//!   `contact_onset` (first engine force above the threshold) and `contact_end`.

use copre_robot::math::Vector3;
use copre_robot::recording::RecordingWriter;
use copre_robot::{Arm, JointCommand};
use serde_json::json;

use crate::broad::broad_path;
use crate::realism::Realism;
use crate::sdk::{ArxSdkConfig, SdkMode};
use crate::workcell::Workcell;
use crate::{BookStack, Error, Result, RobotKind, SceneConfig, SimArm, SimArmConfig};
use copre_motion::{CartesianPath, JointStreamer};
use copre_motion::{IkConfig, IkSolver};

/// Normal force above which the end effector counts as in contact, N.
pub const CONTACT_THRESHOLD_N: f64 = 0.01;

/// What a run does.
#[derive(Clone, Debug, PartialEq)]
pub enum TrialKind {
    /// The pushing path without an object.
    TaskMatched {
        /// Push speed, m/s.
        speed_m_s: f64,
    },
    /// The pushing path against a book stack.
    Contact {
        /// The stack.
        stack: BookStack,
        /// Push speed, m/s.
        speed_m_s: f64,
    },
    /// The pushing path with a box beside it that a link other than the end effector sweeps
    /// into ([`Workcell::link_obstacle`]; every link is in the engine).
    LinkContact {
        /// The box (one of [`crate::paper_boxes`]).
        stack: BookStack,
        /// Push speed, m/s.
        speed_m_s: f64,
    },
    /// Broad contact-free motion.
    Broad {
        /// Length of the run, s.
        duration_secs: f64,
    },
    /// Holding the start pose (the hover pose of the push path).
    Hold {
        /// Length of the run, s.
        duration_secs: f64,
    },
}

/// A run to simulate.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialSpec {
    /// Which robot.
    pub robot: RobotKind,
    /// What the run does.
    pub kind: TrialKind,
    /// The robot instance.
    pub instance_seed: u64,
    /// This run (noise, jitter, thermal state, sway, broad waypoints).
    pub run_seed: u64,
    /// Engine settings (the work cell's table replaces the table given here).
    pub scene: SceneConfig,
    /// The ARX SDK configuration (default: the L5's).
    pub sdk: Option<ArxSdkConfig>,
    /// A payload in the gripper that the models do not know about.
    pub payload: Option<copre_robot::Payload>,
    /// The readout noise and the broad motion's envelope.
    pub realism: Realism,
    /// A run of a later session ([`crate::session`]; `None`: the calibration session).
    pub session: Option<crate::session::LaterSession>,
}

impl TrialSpec {
    /// A run of `kind` with the default engine and SDK settings and `robot`'s realism defaults.
    pub fn new(robot: RobotKind, kind: TrialKind, instance_seed: u64, run_seed: u64) -> Self {
        Self {
            robot,
            kind,
            instance_seed,
            run_seed,
            scene: SimArmConfig::new(robot, 0, 0, Vec::new()).scene,
            sdk: None,
            payload: None,
            realism: Realism::for_robot(robot),
            session: None,
        }
    }
}

/// What happened in a run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TrialReport {
    /// Samples the user loop read.
    pub samples: usize,
    /// Simulated time, s.
    pub sim_secs: f64,
    /// Plant steps in which the end effector touched anything.
    pub contact_steps: u64,
    /// Engine steps actually run (the rest were skipped: nothing near).
    pub engine_steps: u64,
    /// Smallest height of the end effector above the table, m.
    pub min_ee_clearance_m: f64,
    /// Smallest height of any link above the table, m.
    pub min_link_clearance_m: f64,
    /// Start and end of the commanded push, s.
    pub push_window_secs: Option<(f64, f64)>,
    /// Geometric contact reference, s.
    pub t_ref_secs: Option<f64>,
    /// First engine contact, s.
    pub contact_onset_secs: Option<f64>,
    /// Last engine contact, s.
    pub contact_end_secs: Option<f64>,
    /// Mean engine push force along +x from 0.25 s after the onset to 0.05 s before the push
    /// end, N.
    pub steady_push_force_n: Option<f64>,
    /// RMS distance of the true tip from the commanded path during the push, m.
    pub push_tracking_rms_m: Option<f64>,
    /// Largest distance of the true tip from the commanded path during the push, m.
    pub push_tracking_max_m: Option<f64>,
    /// How far the stack moved along x, m.
    pub stack_travel_m: Option<f64>,
    /// Largest tilt of the stack during the run, rad.
    pub stack_max_tilt_rad: Option<f64>,
    /// The links other than the end effector that touched anything, with their largest normal
    /// force, N (link-contact trials; empty otherwise).
    pub link_contacts: Vec<(String, f64)>,
    /// Whether the ARX SDK ended in damping.
    pub sdk_damping: bool,
    /// The ARX SDK's mode at the end (`None` on the G1).
    pub sdk_mode: Option<SdkMode>,
}

/// The joint configuration that holds the tool at `pose`, from the cell's seeds.
///
/// # Errors
/// [`Error::Motion`] (unreachable) if no seed converges.
pub fn start_configuration(
    cell: &Workcell,
    solver: &IkSolver,
    pose: &copre_robot::math::Isometry3,
) -> Result<Vec<f64>> {
    solver
        .solve_best_of(pose, &cell.ik_seeds, 1e-6, 1e-5)
        .map(|s| s.q_rad)
        .ok_or_else(|| {
            let s = solver.solve(pose, &cell.ik_seeds[0]);
            Error::Motion(copre_motion::Error::Unreachable {
                what: format!("the {} start pose", cell.robot.name()),
                position_error_m: s.position_error_m,
                orientation_error_rad: s.orientation_error_rad,
            })
        })
}

/// Everything the per-step observer measures.
struct Truth {
    record_wrench: bool,
    face_x_m: f64,
    /// Link-contact trials: the scene's link body that defines t_ref, and the box's initial
    /// shape and pose (`None`: the end effector's leading face defines it).
    lead_link: Option<(
        usize,
        parry3d::shape::SharedShape,
        copre_robot::math::Isometry3,
    )>,
    prev_lead: Option<(f64, f64)>,
    t_ref: Option<f64>,
    onset: Option<f64>,
    last_contact: Option<f64>,
    in_contact_at_reading: bool,
    push_window: Option<(f64, f64)>,
    steady_sum: f64,
    steady_n: usize,
    track_sq: f64,
    track_max: f64,
    track_n: usize,
    stack_tilt_max: f64,
    events: Vec<(f64, serde_json::Value)>,
    wrenches: Vec<(f64, [f64; 3], [f64; 3])>,
    error: Option<Error>,
}

impl Truth {
    fn observe(&mut self, arm: &SimArm, path: &CartesianPath, stack: Option<crate::ObjectId>) {
        let t = arm.t_secs();
        let w = arm.contact_wrench();
        let links = arm.world().link_contacts();
        let touching = w.normal_force_n > CONTACT_THRESHOLD_N
            || links
                .iter()
                .any(|c| c.wrench.normal_force_n > CONTACT_THRESHOLD_N);
        // The force on the stack is the reaction of the forces on the end effector and links.
        let tip = arm.world_from_tip().translation.vector;
        let mut f = -w.force_n;
        let mut torque_origin = -w.torque_nm + tip.cross(&(-w.force_n));
        for c in links {
            f -= c.wrench.force_n;
            torque_origin += -c.wrench.torque_nm + c.point_m.cross(&(-c.wrench.force_n));
        }
        if arm.cycled_last_step() {
            self.in_contact_at_reading = touching;
            if self.record_wrench {
                self.wrenches.push((
                    t,
                    [f.x, f.y, f.z],
                    [torque_origin.x, torque_origin.y, torque_origin.z],
                ));
            }
        }
        if touching {
            if self.onset.is_none() {
                self.onset = Some(t);
                self.events.push((
                    t,
                    json!({"kind": "contact_onset", "t_secs": t, "threshold_n": CONTACT_THRESHOLD_N}),
                ));
            }
            self.last_contact = Some(t);
        }
        if let Some((k, shape, pose)) = &self.lead_link
            && self.t_ref.is_none()
        {
            // The link's shape reaches the box's initial volume (checked every plant step).
            match arm.scene().link_distance_m(*k, shape, pose) {
                Ok(d) if d <= 0.0 => {
                    self.t_ref = Some(t);
                    self.events.push((
                        t,
                        json!({"kind": "t_ref", "t_secs": t, "face_x_m": self.face_x_m}),
                    ));
                }
                Ok(_) => {}
                Err(e) => {
                    self.error.get_or_insert(e);
                }
            }
        }
        if stack.is_some() && self.t_ref.is_none() && self.lead_link.is_none() {
            let lead = arm
                .ee_shape()
                .support_m(&arm.world_from_ee_shape(), &Vector3::x());
            if let Some((t0, l0)) = self.prev_lead
                && lead >= self.face_x_m
                && l0 < self.face_x_m
            {
                let a = (self.face_x_m - l0) / (lead - l0);
                let t_ref = t0 + a * (t - t0);
                self.t_ref = Some(t_ref);
                self.events.push((
                    t_ref,
                    json!({"kind": "t_ref", "t_secs": t_ref, "face_x_m": self.face_x_m}),
                ));
            }
            self.prev_lead = Some((t, lead));
        }
        if let Some((t0, t1)) = self.push_window {
            if t >= t0 && t <= t1 {
                let d = (arm.world_from_tip().translation.vector
                    - path.pose_at(t).translation.vector)
                    .norm();
                self.track_sq += d * d;
                self.track_max = self.track_max.max(d);
                self.track_n += 1;
            }
            if let Some(on) = self.onset
                && t >= on + 0.25
                && t <= t1 - 0.05
            {
                self.steady_sum += f.x;
                self.steady_n += 1;
            }
        }
        if let Some(id) = stack {
            match arm.world_from_object(id) {
                Ok(p) => self.stack_tilt_max = self.stack_tilt_max.max(p.rotation.angle()),
                Err(e) => {
                    self.error.get_or_insert(e);
                }
            }
        }
    }
}

/// Runs `spec`, writing it to `recorder` if given (see the module docs), and reports what
/// happened. The recorder is left open: the caller finishes it.
///
/// # Errors
/// A pose of the path the inverse kinematics cannot reach, a simulator failure, or a write
/// failure.
pub fn run_trial(
    spec: &TrialSpec,
    mut recorder: Option<&mut RecordingWriter>,
) -> Result<TrialReport> {
    let cell = Workcell::of(spec.robot);
    let nominal = crate::sim_arm::nominal_chain(spec.robot)?;
    let base_solver = IkSolver::new(&nominal, IkConfig::default());
    let (path, run_secs, stack) = match &spec.kind {
        TrialKind::TaskMatched { speed_m_s } => {
            let p = cell.push_path(*speed_m_s);
            let d = p.duration_secs();
            (p, d, None)
        }
        TrialKind::Contact { stack, speed_m_s } | TrialKind::LinkContact { stack, speed_m_s } => {
            let p = cell.push_path(*speed_m_s);
            let d = p.duration_secs();
            (p, d, Some(stack.clone()))
        }
        TrialKind::Broad { duration_secs } | TrialKind::Hold { duration_secs } => {
            let start = *cell.push_path(0.04).start();
            let mut p = CartesianPath::new(start);
            if matches!(spec.kind, TrialKind::Broad { .. }) {
                let q0 = start_configuration(&cell, &base_solver, &start)?;
                let solver = base_solver.clone().with_posture(&q0);
                p = broad_path(
                    &cell,
                    &solver,
                    &start,
                    &q0,
                    *duration_secs,
                    spec.run_seed,
                    &spec.realism.broad,
                )?;
            } else {
                p.hold(*duration_secs);
            }
            (p, *duration_secs, None)
        }
    };
    let q0 = start_configuration(&cell, &base_solver, path.start())?;
    let solver = base_solver.with_posture(&q0);
    let mut config = SimArmConfig::new(spec.robot, spec.instance_seed, spec.run_seed, q0.clone());
    config.scene = cell.scene_config(&spec.scene);
    if let Some(sdk) = &spec.sdk {
        config.sdk = sdk.clone();
    }
    config.payload = spec.payload;
    config.session = spec.session;
    config.noise_scale = spec.realism.noise_scale;
    config.load_friction = spec.realism.load_friction;
    let link_trial = matches!(spec.kind, TrialKind::LinkContact { .. });
    config.link_colliders = link_trial;
    let mut arm = SimArm::new(config)?;
    let obstacle = cell.link_obstacle.clone();
    let stack_id = match (&stack, link_trial) {
        (Some(s), false) => Some(arm.add_object(&s.object(), &cell.stack_pose(s))?),
        (Some(s), true) => {
            let pose = cell.link_obstacle_pose(s).ok_or(Error::InvalidParameter {
                name: "trial kind",
                value: f64::NAN,
                expected: "a robot with link-contact trials",
            })?;
            if let Some((centre, half)) = obstacle
                .as_ref()
                .and_then(|o| o.pedestal(cell.table_top_z_m()))
            {
                let pedestal = crate::scene::BoxObject {
                    name: "pedestal".into(),
                    half_extents_m: half,
                    mass_kg: 1.0,
                    friction: spec.scene.table_friction,
                    friction_rule: rapier3d::prelude::CoefficientCombineRule::Average,
                };
                let at = copre_robot::math::Isometry3::translation(centre[0], centre[1], centre[2]);
                arm.add_fixed_object(&pedestal, &at)?;
            }
            Some(arm.add_object(&s.object(), &pose)?)
        }
        (None, _) => None,
    };
    let (face_x_m, lead_link) = match (&obstacle, &stack, stack_id, link_trial) {
        (Some(o), Some(s), Some(id), true) => {
            let k = arm
                .world()
                .link_bodies()
                .iter()
                .position(|&b| b == o.body)
                .ok_or(Error::InvalidParameter {
                    name: "link_obstacle.body",
                    value: o.body as f64,
                    expected: "a link with collision shapes",
                })?;
            let h = s.object().half_extents_m;
            let shape = parry3d::shape::SharedShape::cuboid(h[0] as f32, h[1] as f32, h[2] as f32);
            (o.face_x_m, Some((k, shape, arm.world_from_object(id)?)))
        }
        _ => (cell.stack_face_x_m, None),
    };
    let stack_x0 = match stack_id {
        Some(id) => Some(arm.world_from_object(id)?.translation.x),
        None => None,
    };
    let push_window = match (path.mark_secs("push_start"), path.mark_secs("push_end")) {
        (Some(a), Some(b)) => Some((a, b)),
        _ => None,
    };
    let mut truth = Truth {
        record_wrench: stack.is_some(),
        face_x_m,
        lead_link,
        prev_lead: None,
        t_ref: None,
        onset: None,
        last_contact: None,
        in_contact_at_reading: false,
        push_window,
        steady_sum: 0.0,
        steady_n: 0,
        track_sq: 0.0,
        track_max: 0.0,
        track_n: 0,
        stack_tilt_max: 0.0,
        events: Vec::new(),
        wrenches: Vec::new(),
        error: None,
    };
    let mut trial_event = json!({
        "kind": "trial",
        "robot": spec.robot.name(),
        "run_seed": spec.run_seed,
        "instance_seed": spec.instance_seed,
    });
    match &spec.kind {
        TrialKind::TaskMatched { speed_m_s } => {
            trial_event["trial"] = json!("task_matched");
            trial_event["speed_m_s"] = json!(speed_m_s);
        }
        TrialKind::Contact { stack, speed_m_s } => {
            trial_event["trial"] = json!("contact");
            trial_event["speed_m_s"] = json!(speed_m_s);
            trial_event["stack"] = json!(stack.name);
            trial_event["stack_mass_kg"] = json!(stack.mass_kg);
            trial_event["f_ref_n"] = json!(stack.target_resistance_n);
        }
        TrialKind::LinkContact { stack, speed_m_s } => {
            trial_event["trial"] = json!("link_contact");
            trial_event["speed_m_s"] = json!(speed_m_s);
            trial_event["stack"] = json!(stack.name);
            trial_event["stack_mass_kg"] = json!(stack.mass_kg);
            trial_event["f_ref_n"] = json!(stack.target_resistance_n);
            if let Some(o) = &obstacle {
                trial_event["t_ref_link"] =
                    json!(arm.plant().chain().links()[o.body].name().to_owned());
            }
        }
        TrialKind::Broad { .. } => trial_event["trial"] = json!("broad"),
        TrialKind::Hold { .. } => trial_event["trial"] = json!("hold"),
    }
    truth.events.push((0.0, trial_event));
    if let Some((a, b)) = push_window {
        truth
            .events
            .push((a, json!({"kind": "push_start", "t_secs": a})));
        truth
            .events
            .push((b, json!({"kind": "push_end", "t_secs": b})));
    }
    let workcell = &cell;
    let mut streamer = JointStreamer::new(
        solver,
        &q0,
        workcell.kp.clone(),
        workcell.kd.clone(),
        workcell.command_lead_secs,
    );
    if let Some(w) = recorder.as_deref_mut() {
        w.write_command(
            0.0,
            &JointCommand::hold(q0.clone(), workcell.kp.clone(), workcell.kd.clone()),
        )?;
    }
    let mut samples = 0;
    loop {
        let state = arm.read_state_observed(&mut |a| truth.observe(a, &path, stack_id))?;
        if let Some(e) = truth.error.take() {
            return Err(e);
        }
        samples += 1;
        if let Some(w) = recorder.as_deref_mut() {
            w.write_state(&state)?;
            w.write_contact_label(state.t_secs, truth.in_contact_at_reading)?;
            for (t, f, tq) in truth.wrenches.drain(..) {
                w.write_contact_wrench(t, "world", f, tq)?;
            }
        } else {
            truth.wrenches.clear();
        }
        if arm.t_secs() >= run_secs {
            break;
        }
        let cmd = streamer.command(&path, arm.t_secs())?;
        arm.send_command(&cmd)?;
        if let Some(w) = recorder.as_deref_mut() {
            w.write_command(arm.command_t_secs(), &cmd)?;
        }
    }
    if let Some(t) = truth.last_contact {
        truth
            .events
            .push((t, json!({"kind": "contact_end", "t_secs": t})));
    }
    if let Some(w) = recorder {
        for (t, e) in &truth.events {
            w.write_event(*t, e)?;
        }
    }
    let stack_travel_m = match (stack_id, stack_x0) {
        (Some(id), Some(x0)) => Some(arm.world_from_object(id)?.translation.x - x0),
        _ => None,
    };
    Ok(TrialReport {
        samples,
        sim_secs: arm.t_secs(),
        contact_steps: arm.world().contact_steps(),
        engine_steps: arm.scene().engine_steps(),
        min_ee_clearance_m: arm.world().min_ee_clearance_m(),
        min_link_clearance_m: arm.world().min_link_clearance_m(),
        push_window_secs: push_window,
        t_ref_secs: truth.t_ref,
        contact_onset_secs: truth.onset,
        contact_end_secs: truth.last_contact,
        steady_push_force_n: (truth.steady_n > 0).then(|| truth.steady_sum / truth.steady_n as f64),
        push_tracking_rms_m: (truth.track_n > 0)
            .then(|| (truth.track_sq / truth.track_n as f64).sqrt()),
        push_tracking_max_m: (truth.track_n > 0).then_some(truth.track_max),
        stack_travel_m,
        stack_max_tilt_rad: stack_id.map(|_| truth.stack_tilt_max),
        link_contacts: arm
            .world()
            .truth()
            .peak_link_force_n
            .iter()
            .map(|&(b, f)| (arm.plant().chain().links()[b].name().to_owned(), f))
            .collect(),
        sdk_damping: matches!(arm.sdk_mode(), Some(SdkMode::Damping(_))),
        sdk_mode: arm.sdk_mode(),
    })
}
