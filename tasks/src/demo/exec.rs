//! Running Cartesian motions on the simulated arm with the detector watching: one user-loop
//! tick per sample (read the state, score it, command the path's next pose), the Rerun and MCAP
//! outputs, and the ground truth the summary reports (true contacts, object tilts).

use anyhow::Context as _;
use copre_detector::{Decision, DetectorOutput};
use copre_robot::math::{Isometry3, Vector3};
use copre_robot::recording::{RecordingMeta, RecordingWriter};
use copre_robot::{Arm, Chain, JointCommand, Sample};
use copre_sim::ik::{IkConfig, IkSolver};
use copre_sim::motion::{CartesianPath, JointStreamer, TimeScaling};
use copre_sim::trial::start_configuration;
use copre_sim::workcell::Workcell;
use copre_sim::{ObjectId, RobotKind, SimArm, SimArmConfig};
use copre_viz::{CandidateMark, EpisodeRecorder, ObjectShape};

use super::detector::{EpisodeDetector, LoadedModel};
use super::place::Outputs;

/// A scene object drawn in the recording and watched for tilt.
#[derive(Clone, Debug)]
pub struct Watched {
    /// The object.
    pub id: ObjectId,
    /// Its name in the recording.
    pub name: String,
    /// Its drawn shape.
    pub shape: ObjectShape,
    /// Its colour.
    pub color: [u8; 3],
    /// Largest tilt seen, rad.
    pub max_tilt_rad: f64,
}

/// How a motion ended.
#[derive(Clone, Debug)]
pub enum Outcome {
    /// The path ran to its end.
    Completed,
    /// The detector confirmed a contact.
    Contact(ContactStop),
}

/// A confirmed contact that stopped a motion.
#[derive(Clone, Debug)]
pub struct ContactStop {
    /// The sample's time, s.
    pub t_secs: f64,
    /// The tool pose commanded when the contact was confirmed (where the arm stops).
    pub world_from_tip_cmd: Isometry3,
    /// The tool pose measured (nominal forward kinematics of the measured q).
    pub world_from_tip_measured: Isometry3,
    /// The path's direction of motion then (unit, world).
    pub motion_dir: Vector3,
    /// The detector's force estimate on the robot, N, world frame.
    pub f_hat_n: Option<Vector3>,
    /// Commanded tool poses of this motion up to the contact, in order.
    pub traversed: Vec<Isometry3>,
}

/// Everything an episode needs while it runs.
pub struct Episode {
    /// The simulated arm.
    pub arm: SimArm,
    /// The nominal chain (what the robot believes).
    pub chain: Chain,
    streamer: JointStreamer,
    detector: EpisodeDetector,
    last_cmd: JointCommand,
    /// The joint positions of the last sample read, rad.
    last_q_rad: Vec<f64>,
    /// The Rerun recording, if any.
    pub viz: Option<EpisodeRecorder>,
    /// The MCAP recording, if any.
    pub mcap: Option<RecordingWriter>,
    /// Objects drawn and watched.
    pub watched: Vec<Watched>,
    /// What the arm holds: its drawn shape and pose in the tip frame.
    pub held: Option<(ObjectShape, Isometry3)>,
    samples: i64,
    /// Time of the first engine contact of the end effector, s.
    pub first_true_contact_secs: Option<f64>,
    /// Time of the first confirmed detection, s.
    pub first_detection_secs: Option<f64>,
    /// Samples the detector scored.
    pub scored: usize,
    /// Largest normalised score seen during watched motion.
    pub max_normalized: f64,
    /// Largest contact force on the end effector and what it holds (engine truth), averaged
    /// over each sample period, N.
    pub peak_contact_force_n: f64,
    /// Whether the episode's notes are printed to stderr as they happen.
    pub echo: bool,
}

fn tilt_rad(pose: &Isometry3) -> f64 {
    (pose.rotation * Vector3::z()).z.clamp(-1.0, 1.0).acos()
}

/// Where and how an episode starts.
#[derive(Clone, Debug)]
pub struct EpisodeStart {
    /// The robot.
    pub robot: RobotKind,
    /// The simulated instance's seed.
    pub instance_seed: u64,
    /// The run's seed (noise, jitter).
    pub seed: u64,
    /// The tool pose the arm starts at rest in.
    pub world_from_tip: Isometry3,
    /// The Rerun application id.
    pub app_id: &'static str,
    /// The MCAP recording's producer line.
    pub producer: String,
    /// The scene's name (an MCAP metadata entry).
    pub scene: &'static str,
}

impl Episode {
    /// Builds the work cell's arm at rest at `start.world_from_tip` (empty table), the
    /// outputs and `model`'s detector. Returns the episode, the IK solver (posture: the start
    /// configuration) and the start configuration.
    ///
    /// # Errors
    /// An unreachable start pose, a simulator, detector or output failure.
    pub fn start(
        start: &EpisodeStart,
        model: &LoadedModel,
        outputs: &Outputs,
    ) -> anyhow::Result<(Self, IkSolver, Vec<f64>)> {
        let cell = Workcell::of(start.robot);
        let nominal = copre_sim::sim_arm::nominal_chain(start.robot)?;
        let base_solver = IkSolver::new(&nominal, IkConfig::default());
        let q0 = start_configuration(&cell, &base_solver, &start.world_from_tip)?;
        let solver = base_solver.with_posture(&q0);
        let mut config =
            SimArmConfig::new(start.robot, start.instance_seed, start.seed, q0.clone());
        config.scene = cell.scene_config(&config.scene);
        let sample_period_secs = config.user_period_secs;
        let arm = SimArm::new(config)?;
        let viz = match &outputs.rrd {
            Some(p) => Some(EpisodeRecorder::to_file(start.app_id, p)?),
            None => None,
        };
        let mcap = match &outputs.mcap {
            Some(p) => {
                let meta = RecordingMeta {
                    robot: nominal.robot_name().to_string(),
                    joint_names: nominal.joint_names(),
                    sample_period_secs,
                    producer: start.producer.clone(),
                    extra: [
                        ("scene".to_string(), start.scene.to_string()),
                        ("detector".to_string(), model.choice().name().to_string()),
                    ]
                    .into_iter()
                    .collect(),
                };
                Some(RecordingWriter::create(
                    p,
                    &meta,
                    Some(nominal.urdf_text()),
                )?)
            }
            None => None,
        };
        let streamer = JointStreamer::new(
            solver.clone(),
            &q0,
            cell.kp.clone(),
            cell.kd.clone(),
            cell.command_lead_secs,
        );
        let detector = model.detector(&nominal)?;
        let mut ep = Self::new(
            arm,
            streamer,
            detector,
            viz,
            mcap,
            cell.kp.clone(),
            cell.kd.clone(),
        )?;
        ep.echo = outputs.echo;
        if let Some(v) = ep.viz.as_mut() {
            let [x, y, z] = cell.table_top_m;
            let h = cell.table_half_extents_m;
            v.set_time(0.0, 0);
            v.log_object(
                "table",
                &ObjectShape::Box { half_extents_m: h },
                &Isometry3::translation(x, y, z - h[2]),
                [120, 120, 115],
            )?;
        }
        Ok((ep, solver, q0))
    }

    /// Logs the ranked candidates (best first) in the recording, if any.
    ///
    /// # Errors
    /// Output failures.
    pub fn log_candidates(
        &mut self,
        ranked: &[copre_planner::RankedCandidate],
    ) -> anyhow::Result<()> {
        if let Some(v) = self.viz.as_mut() {
            let marks: Vec<CandidateMark> = ranked
                .iter()
                .enumerate()
                .map(|(r, rc)| CandidateMark {
                    id: rc.candidate.id,
                    world_from_target: rc.candidate.world_from_target,
                    score: rc.terms.score,
                    rank: r,
                })
                .collect();
            v.log_candidates(&marks)?;
        }
        Ok(())
    }

    /// An episode on `arm`, starting from its current position.
    pub fn new(
        arm: SimArm,
        streamer: JointStreamer,
        detector: EpisodeDetector,
        viz: Option<EpisodeRecorder>,
        mcap: Option<RecordingWriter>,
        kp: Vec<f64>,
        kd: Vec<f64>,
    ) -> anyhow::Result<Self> {
        let chain = arm.nominal_chain().clone();
        let last_cmd = JointCommand::hold(streamer.q_rad().to_vec(), kp, kd);
        let last_q_rad = streamer.q_rad().to_vec();
        let mut e = Self {
            arm,
            chain,
            streamer,
            detector,
            last_cmd,
            last_q_rad,
            viz,
            mcap,
            watched: Vec::new(),
            held: None,
            samples: 0,
            first_true_contact_secs: None,
            first_detection_secs: None,
            scored: 0,
            max_normalized: 0.0,
            peak_contact_force_n: 0.0,
            echo: false,
        };
        if let Some(v) = e.viz.as_mut() {
            v.log_arm_geometry(&e.chain)?;
        }
        if let Some(w) = e.mcap.as_mut() {
            w.write_command(0.0, &e.last_cmd)?;
        }
        Ok(e)
    }

    /// Simulated time, s.
    pub fn t_secs(&self) -> f64 {
        self.arm.t_secs()
    }

    /// One user-loop tick: read the state, score it, log it; then command `path` at
    /// `path_t_secs` after the tick. Returns the detector's output.
    fn tick(
        &mut self,
        path: &CartesianPath,
        path_t0_secs: f64,
    ) -> anyhow::Result<Option<DetectorOutput>> {
        let mut first_contact = self.first_true_contact_secs;
        // The contact force averaged over the tick's plant steps: a 1 ms impact impulse would
        // otherwise read as tens of newtons.
        let (mut force_sum, mut steps) = (0.0, 0usize);
        let mut tilts: Vec<f64> = vec![0.0; self.watched.len()];
        let ids: Vec<ObjectId> = self.watched.iter().map(|w| w.id).collect();
        let state = self.arm.read_state_observed(&mut |a: &SimArm| {
            let f = a.contact_wrench().normal_force_n;
            force_sum += f;
            steps += 1;
            if first_contact.is_none() && f > 0.01 {
                first_contact = Some(a.t_secs());
            }
            for (t, id) in tilts.iter_mut().zip(&ids) {
                if let Ok(p) = a.world_from_object(*id) {
                    *t = t.max(tilt_rad(&p));
                }
            }
        })?;
        self.first_true_contact_secs = first_contact;
        if steps > 0 {
            self.peak_contact_force_n = self.peak_contact_force_n.max(force_sum / steps as f64);
        }
        for (w, t) in self.watched.iter_mut().zip(tilts) {
            w.max_tilt_rad = w.max_tilt_rad.max(t);
        }
        self.samples += 1;
        self.last_q_rad.clone_from(&state.q_rad);
        let sample = Sample {
            state: state.clone(),
            command: self.last_cmd.clone(),
        };
        let out = self.detector.push(&sample)?;
        if let Some(o) = &out
            && o.normalized.is_some()
        {
            self.scored += 1;
        }
        if let Some(w) = self.mcap.as_mut() {
            w.write_state(&state)?;
        }
        if let Some(v) = self.viz.as_mut() {
            v.set_time(state.t_secs, self.samples);
            v.log_arm_pose(&self.chain, &state.q_rad)?;
            if self.samples % 4 == 0 {
                v.log_ee_path()?;
            }
            v.log_detector(out.and_then(|o| o.normalized))?;
            for w in &self.watched {
                let pose = self.arm.world_from_object(w.id)?;
                v.log_object(&w.name, &w.shape, &pose, w.color)?;
            }
            if let Some((shape, tip_from_held)) = &self.held {
                let pose = self.chain.tool_pose(&state.q_rad) * tip_from_held;
                v.log_object("held", shape, &pose, [200, 140, 60])?;
            }
        }
        let cmd = self
            .streamer
            .command(path, self.arm.t_secs() - path_t0_secs)
            .context("commanding the path")?;
        self.arm.send_command(&cmd)?;
        if let Some(w) = self.mcap.as_mut() {
            w.write_command(self.arm.command_t_secs(), &cmd)?;
        }
        self.last_cmd = cmd;
        Ok(out)
    }

    /// Runs `path` to its end, or, when `watch`, until the detector confirms a contact.
    ///
    /// # Errors
    /// An unreachable pose, a simulator, detector or output failure.
    pub fn run(&mut self, path: &CartesianPath, watch: bool) -> anyhow::Result<Outcome> {
        self.run_until(path, watch, None)
    }

    /// As [`Episode::run`], and when `planned_stop_secs` is given, stops there as if a
    /// contact had been confirmed (without a force estimate): the contact-free `free` scene
    /// uses it to record the stop, retreat and retry motions without touching anything.
    ///
    /// # Errors
    /// As [`Episode::run`].
    pub fn run_until(
        &mut self,
        path: &CartesianPath,
        watch: bool,
        planned_stop_secs: Option<f64>,
    ) -> anyhow::Result<Outcome> {
        let t0 = self.arm.t_secs();
        let mut traversed = vec![*path.start()];
        loop {
            let out = self.tick(path, t0)?;
            let tp = self.arm.t_secs() - t0;
            traversed.push(path.pose_at(tp));
            let mut stop: Option<(f64, Option<Vector3>)> = None;
            if watch && let Some(o) = out {
                if let Some(n) = o.normalized {
                    self.max_normalized = self.max_normalized.max(n);
                }
                if o.decision == Decision::Contact {
                    self.first_detection_secs.get_or_insert(o.t_secs);
                    stop = Some((
                        o.t_secs,
                        o.force_world_n.map(|f| Vector3::new(f[0], f[1], f[2])),
                    ));
                }
            }
            if stop.is_none() && planned_stop_secs.is_some_and(|t| tp >= t) {
                stop = Some((self.arm.t_secs(), None));
            }
            if let Some((t_secs, f_hat_n)) = stop {
                let q = self.arm.controller().latest().q_rad.clone();
                let (v, _) = path.velocity_at(tp);
                let motion_dir = v.try_normalize(1e-9).unwrap_or_else(Vector3::x);
                return Ok(Outcome::Contact(ContactStop {
                    t_secs,
                    world_from_tip_cmd: path.pose_at(tp + 0.032),
                    world_from_tip_measured: self.chain.tool_pose(&q),
                    motion_dir,
                    f_hat_n,
                    traversed,
                }));
            }
            if tp >= path.duration_secs() {
                return Ok(Outcome::Completed);
            }
        }
    }

    /// The tip pose the last sample's measured joint positions give through the nominal model
    /// (what the robot itself can know of where its tip is).
    pub fn measured_tip(&self) -> Isometry3 {
        self.chain.tool_pose(&self.last_q_rad)
    }

    /// Holds `pose` for `secs` (detector not watched).
    ///
    /// # Errors
    /// As [`Episode::run`].
    pub fn hold(&mut self, pose: &Isometry3, secs: f64) -> anyhow::Result<()> {
        let mut p = CartesianPath::new(*pose);
        p.hold(secs);
        self.run(&p, false).map(|_| ())
    }

    /// A straight move from `from` to `to` at `speed_m_s` with 0.15 s ramps.
    pub fn line(from: &Isometry3, to: &Isometry3, speed_m_s: f64) -> CartesianPath {
        let mut p = CartesianPath::new(*from);
        p.move_at_speed(*to, speed_m_s, 0.15);
        p
    }

    /// A smooth (minimum-jerk) move through `waypoints` at about `speed_m_s`, each leg at
    /// least 0.4 s.
    pub fn through(from: &Isometry3, waypoints: &[Isometry3], speed_m_s: f64) -> CartesianPath {
        let mut p = CartesianPath::new(*from);
        let mut at = *from;
        for w in waypoints {
            let d = (w.translation.vector - at.translation.vector).norm()
                + 0.05 * at.rotation.angle_to(&w.rotation);
            // A minimum-jerk leg peaks at 1.875× its mean speed.
            let secs = (1.875 * d / speed_m_s).max(0.4);
            p.move_to(*w, secs, TimeScaling::MinJerk);
            at = *w;
        }
        p
    }

    /// Logs a contact (point, f̂) and an event line in the recording, and an MCAP event.
    ///
    /// # Errors
    /// Output failures.
    pub fn note_contact(&mut self, stop: &ContactStop, point_m: &Vector3) -> anyhow::Result<()> {
        let text = format!(
            "contact confirmed at {:.2} s{}",
            stop.t_secs,
            stop.f_hat_n
                .map(|f| format!(", |f̂| = {:.2} N", f.norm()))
                .unwrap_or_default()
        );
        if self.echo {
            eprintln!("[{:7.3} s] {text}", self.arm.t_secs());
        }
        if let Some(v) = self.viz.as_mut() {
            v.log_contact(point_m, stop.f_hat_n.as_ref(), &text)?;
        }
        if let Some(w) = self.mcap.as_mut() {
            let f = stop.f_hat_n.map(|f| [f.x, f.y, f.z]);
            w.write_event(
                stop.t_secs,
                &serde_json::json!({"kind": "contact_detected", "t_secs": stop.t_secs, "f_hat_n": f}),
            )?;
        }
        Ok(())
    }

    /// Logs an event line (Rerun and MCAP).
    ///
    /// # Errors
    /// Output failures.
    pub fn note(&mut self, text: &str) -> anyhow::Result<()> {
        let t = self.arm.t_secs();
        if self.echo {
            eprintln!("[{t:7.3} s] {text}");
        }
        if let Some(v) = self.viz.as_mut() {
            v.log_info(text)?;
        }
        if let Some(w) = self.mcap.as_mut() {
            w.write_event(
                t,
                &serde_json::json!({"kind": "note", "t_secs": t, "text": text}),
            )?;
        }
        Ok(())
    }

    /// Closes the outputs.
    ///
    /// # Errors
    /// Output failures.
    pub fn finish(&mut self) -> anyhow::Result<()> {
        if let Some(v) = self.viz.as_mut() {
            v.log_ee_path()?;
            v.finish()?;
        }
        if let Some(w) = self.mcap.take() {
            w.finish()?;
        }
        Ok(())
    }
}

/// The poses of `path` where its direction changes (and its last pose).
pub fn corners(path: &[Isometry3]) -> Vec<Isometry3> {
    let mut out: Vec<Isometry3> = Vec::new();
    let mut dir: Option<Vector3> = None;
    for w in path.windows(2) {
        let d = w[1].translation.vector - w[0].translation.vector;
        let Some(u) = d.try_normalize(1e-9) else {
            continue;
        };
        if let Some(prev) = dir
            && prev.dot(&u) < 0.999
        {
            out.push(w[0]);
        }
        dir = Some(u);
    }
    if let Some(last) = path.last() {
        out.push(*last);
    }
    out
}

/// `path` without its last `trim_m` of translation.
pub fn trim_end(path: &[Isometry3], trim_m: f64) -> Vec<Isometry3> {
    let mut left = trim_m;
    let mut end = path.len();
    while end >= 2 && left > 0.0 {
        let d = (path[end - 1].translation.vector - path[end - 2].translation.vector).norm();
        left -= d;
        end -= 1;
    }
    path[..end].to_vec()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn corners_keep_turns_and_the_end() {
        let p = |x: f64, y: f64| Isometry3::translation(x, y, 0.0);
        let path = [p(0.0, 0.0), p(0.1, 0.0), p(0.2, 0.0), p(0.2, 0.1)];
        let c = corners(&path);
        assert_eq!(c.len(), 2);
        assert!((c[0].translation.x - 0.2).abs() < 1e-12);
        assert!((c[1].translation.y - 0.1).abs() < 1e-12);
        let t = trim_end(&path, 0.05);
        assert_eq!(t.len(), 3);
    }
}
