//! [`Episode`]: tool paths streamed to an [`Arm`] with the detector watching, one user-loop tick
//! per sample: read the state, score it, command the path's next pose, tell the observer.
//!
//! The episode knows only what the robot knows: the samples the arm reports, the nominal model
//! (for the inverse kinematics and the measured tool pose), the detector's outputs.

use copre_detector::{Decision, DetectorOutput, FaultKind, StreamingDetector};
use copre_motion::{CartesianPath, IkConfig, IkSolver, JointStreamer};
use copre_robot::math::{Isometry3, Vector3};
use copre_robot::{Arm, Chain, JointCommand, Sample};

use crate::observer::{LoopEvent, Observer, Tick};
use crate::{Error, Result};

/// How the loop drives the arm: its nominal model, the gains it sends, and how far ahead of the
/// arm's clock it commands a path.
#[derive(Clone, Debug)]
pub struct ArmSetup {
    /// The nominal model (what the robot believes of itself).
    pub chain: Chain,
    /// Position gains sent with every command, N·m/rad.
    pub kp: Vec<f64>,
    /// Velocity gains sent with every command, N·m·s/rad.
    pub kd: Vec<f64>,
    /// How far ahead of the arm's clock a path is commanded, s (ARX: one user period, the
    /// SDK's interpolation horizon).
    pub command_lead_secs: f64,
    /// The inverse kinematics' settings.
    pub ik: IkConfig,
}

/// How a motion ended.
#[derive(Clone, Debug)]
pub enum Outcome {
    /// The path ran to its end.
    Completed,
    /// The detector confirmed a contact (or a planned stop was reached).
    Contact(ContactStop),
    /// The detector could not use a sample (a stale or broken signal): the arm cannot feel
    /// contact, so the motion stopped.
    Fault(ContactStop, FaultKind),
}

/// What stops a motion besides its end.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Watch {
    /// Nothing (faults included: the detector is not asked).
    Off,
    /// A confirmed contact or a fault.
    Confirmed,
    /// A normalised score at or above the value, or a fault.
    ScoreBelow(f64),
}

/// Where and how a motion stopped.
#[derive(Clone, Debug)]
pub struct ContactStop {
    /// The sample's time, s.
    pub t_secs: f64,
    /// The tool pose commanded when the motion stopped (where the arm comes to rest).
    pub world_from_tip_cmd: Isometry3,
    /// The tool pose of the measured joints through the nominal model.
    pub world_from_tip_measured: Isometry3,
    /// The path's direction of motion then (unit, world).
    pub motion_dir: Vector3,
    /// The detector's f̂, N, world frame: the end-effector force that explains the torque
    /// residual, that is the force the arm applies on what it touches (the residual is the
    /// measured minus the predicted torque).
    pub f_hat_n: Option<Vector3>,
    /// Commanded tool poses of this motion up to the stop, in order.
    pub traversed: Vec<Isometry3>,
}

/// What the detector did during an episode.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DetectorStats {
    /// Samples scored.
    pub scored: usize,
    /// Largest normalised score (score / γ) during watched motion.
    pub max_normalized: f64,
    /// Time of the first confirmed contact, s.
    pub first_detection_secs: Option<f64>,
}

/// Paths streamed to an arm (see the module docs).
pub struct Episode<'a, A: Arm + ?Sized, O: Observer<A> + ?Sized> {
    arm: &'a mut A,
    observer: &'a mut O,
    chain: Chain,
    streamer: JointStreamer,
    detector: Option<StreamingDetector>,
    command_lead_secs: f64,
    last_cmd: JointCommand,
    last_q_rad: Vec<f64>,
    stats: DetectorStats,
}

impl<'a, A: Arm + ?Sized, O: Observer<A> + ?Sized> Episode<'a, A, O> {
    /// An episode on `arm`, resting at `q_start_rad` (the inverse kinematics' warm start and
    /// posture), watched by `detector` (none: nothing is ever felt).
    ///
    /// # Errors
    /// [`Error::InvalidTask`] when the setup's joints are not the arm's.
    pub fn new(
        arm: &'a mut A,
        observer: &'a mut O,
        setup: &ArmSetup,
        q_start_rad: &[f64],
        detector: Option<StreamingDetector>,
    ) -> Result<Self> {
        let n = setup.chain.dof();
        if arm.joint_names() != setup.chain.joint_names() {
            return Err(Error::InvalidTask {
                field: "arm",
                problem: format!(
                    "has joints {}; the nominal model's are {}",
                    arm.joint_names().join(", "),
                    setup.chain.joint_names().join(", ")
                ),
            });
        }
        for (field, len) in [
            ("q_start_rad", q_start_rad.len()),
            ("kp", setup.kp.len()),
            ("kd", setup.kd.len()),
        ] {
            if len != n {
                return Err(Error::InvalidTask {
                    field,
                    problem: format!("has {len} values for {n} joints"),
                });
            }
        }
        let solver = IkSolver::new(&setup.chain, setup.ik.clone()).with_posture(q_start_rad);
        let streamer = JointStreamer::new(
            solver,
            q_start_rad,
            setup.kp.clone(),
            setup.kd.clone(),
            setup.command_lead_secs,
        );
        let last_cmd = JointCommand::hold(q_start_rad.to_vec(), setup.kp.clone(), setup.kd.clone());
        Ok(Self {
            arm,
            observer,
            chain: setup.chain.clone(),
            streamer,
            detector,
            command_lead_secs: setup.command_lead_secs,
            last_cmd,
            last_q_rad: q_start_rad.to_vec(),
            stats: DetectorStats::default(),
        })
    }

    /// The arm's clock, s.
    pub fn t_secs(&self) -> f64 {
        self.arm.now_secs()
    }

    /// The nominal model.
    pub fn chain(&self) -> &Chain {
        &self.chain
    }

    /// What the detector did so far.
    pub fn stats(&self) -> &DetectorStats {
        &self.stats
    }

    /// The tool pose the last sample's measured joint positions give through the nominal model
    /// (what the robot itself can know of where its tool is).
    pub fn measured_tip(&self) -> Isometry3 {
        self.chain.tool_pose(&self.last_q_rad)
    }

    /// One tick: read the state, score it, command `path` at the arm's time since `t0_secs`,
    /// tell the observer.
    fn tick(&mut self, path: &CartesianPath, t0_secs: f64) -> Result<Option<DetectorOutput>> {
        let state = self.arm.read_state()?;
        self.last_q_rad.clone_from(&state.q_rad);
        let sample = Sample {
            state,
            command: self.last_cmd.clone(),
        };
        let output = match &mut self.detector {
            Some(d) => Some(d.push(&sample)?),
            None => None,
        };
        if output.is_some_and(|o| o.normalized.is_some()) {
            self.stats.scored += 1;
        }
        let cmd = self.streamer.command(path, self.arm.now_secs() - t0_secs)?;
        self.arm.send_command(&cmd)?;
        let measured = self.chain.tool_pose(&self.last_q_rad);
        self.observer
            .on_tick(
                self.arm,
                &Tick {
                    sample: &sample,
                    output: output.as_ref(),
                    command: &cmd,
                    world_from_tip_measured: &measured,
                },
            )
            .map_err(Error::Observer)?;
        self.last_cmd = cmd;
        Ok(output)
    }

    /// Runs `path` to its end, or, when `watch`, until the detector confirms a contact or
    /// faults.
    ///
    /// # Errors
    /// The arm's, the motion's, the detector's or the observer's failure.
    pub fn run(&mut self, path: &CartesianPath, watch: bool) -> Result<Outcome> {
        self.run_until(path, watch, None)
    }

    /// As [`Episode::run`], and when `planned_stop_secs` is given, stops there as if a contact
    /// had been confirmed (without a force estimate): contact-free rehearsals use it to record
    /// the stop, retreat and retry motions of a task without touching anything.
    ///
    /// # Errors
    /// As [`Episode::run`].
    pub fn run_until(
        &mut self,
        path: &CartesianPath,
        watch: bool,
        planned_stop_secs: Option<f64>,
    ) -> Result<Outcome> {
        let watch = if watch { Watch::Confirmed } else { Watch::Off };
        self.run_watched(path, watch, planned_stop_secs)
    }

    /// Runs `path` to its end, or until the detector's normalised score reaches `score_cap`
    /// (reported as a contact) or it faults. The K-consecutive confirmation is not applied:
    /// this is for a motion that goes on through a contact already confirmed, as long as the
    /// contact stays light.
    ///
    /// # Errors
    /// As [`Episode::run`].
    pub fn run_capped(&mut self, path: &CartesianPath, score_cap: f64) -> Result<Outcome> {
        self.run_watched(path, Watch::ScoreBelow(score_cap), None)
    }

    fn run_watched(
        &mut self,
        path: &CartesianPath,
        watch: Watch,
        planned_stop_secs: Option<f64>,
    ) -> Result<Outcome> {
        let t0 = self.arm.now_secs();
        self.streamer.restart_at();
        let mut traversed = vec![*path.start()];
        loop {
            let out = self.tick(path, t0)?;
            let tp = self.arm.now_secs() - t0;
            traversed.push(path.pose_at(tp));
            let mut stop: Option<(f64, Option<Vector3>)> = None;
            let mut fault = None;
            if watch != Watch::Off
                && let Some(o) = out
            {
                if let Some(n) = o.normalized {
                    self.stats.max_normalized = self.stats.max_normalized.max(n);
                }
                let over_cap = match watch {
                    Watch::ScoreBelow(cap) => o.normalized.is_some_and(|n| n >= cap),
                    Watch::Off | Watch::Confirmed => false,
                };
                match o.decision {
                    Decision::Fault(kind) => {
                        fault = Some(kind);
                        stop = Some((o.t_secs, None));
                    }
                    Decision::Contact if watch == Watch::Confirmed => {
                        self.stats.first_detection_secs.get_or_insert(o.t_secs);
                        stop = Some((
                            o.t_secs,
                            o.force_world_n.map(|f| Vector3::new(f[0], f[1], f[2])),
                        ));
                    }
                    _ if over_cap => {
                        stop = Some((
                            o.t_secs,
                            o.force_world_n.map(|f| Vector3::new(f[0], f[1], f[2])),
                        ));
                    }
                    Decision::Contact | Decision::WarmingUp | Decision::NoContact => {}
                }
            }
            if stop.is_none() && planned_stop_secs.is_some_and(|t| tp >= t) {
                stop = Some((self.arm.now_secs(), None));
            }
            if let Some((t_secs, f_hat_n)) = stop {
                let (v, _) = path.velocity_at(tp);
                let s = ContactStop {
                    t_secs,
                    world_from_tip_cmd: path.pose_at(tp + self.command_lead_secs),
                    world_from_tip_measured: self.measured_tip(),
                    motion_dir: v.try_normalize(1e-9).unwrap_or_else(Vector3::x),
                    f_hat_n,
                    traversed,
                };
                return Ok(match fault {
                    Some(kind) => Outcome::Fault(s, kind),
                    None => Outcome::Contact(s),
                });
            }
            if tp >= path.duration_secs() {
                return Ok(Outcome::Completed);
            }
        }
    }

    /// Holds `pose` for `secs` (the detector not watched).
    ///
    /// # Errors
    /// As [`Episode::run`].
    pub fn hold(&mut self, pose: &Isometry3, secs: f64) -> Result<()> {
        let mut p = CartesianPath::new(*pose);
        p.hold(secs);
        self.run(&p, false).map(|_| ())
    }

    /// Opens the gripper and tells the observer.
    ///
    /// # Errors
    /// The arm's or the observer's failure.
    pub fn release(&mut self) -> Result<()> {
        self.arm.release_grasp()?;
        self.event(&LoopEvent::Released)
    }

    /// Tells the observer about `event`.
    ///
    /// # Errors
    /// The observer's failure.
    pub fn event(&mut self, event: &LoopEvent<'_>) -> Result<()> {
        let t = self.arm.now_secs();
        self.observer
            .on_event(self.arm, t, event)
            .map_err(Error::Observer)
    }

    /// Logs a line.
    ///
    /// # Errors
    /// The observer's failure.
    pub fn note(&mut self, text: &str) -> Result<()> {
        self.event(&LoopEvent::Note(text))
    }
}
