//! The loop's observer in the application: the Rerun recording (the arm, the scene's objects, the
//! belief at every update, the ranked candidates at every replan, contacts with f̂, the
//! detector's score, the driver's signals), the MCAP recording (the arm's signals and the
//! episode's events), and the episode's log lines on stderr. It reads the simulated world to draw
//! it; nothing it sees goes back to the loop.

use std::path::PathBuf;

use anyhow::Context as _;
use copre_belief::BeliefGrid;
use copre_manip::{LoopEvent, Observer, ObserverError, Tick};
use copre_planner::RankedCandidate;
use copre_robot::Chain;
use copre_robot::math::Isometry3;
use copre_robot::recording::{RecordingMeta, RecordingWriter};
use copre_sim::ObjectId;
use copre_viz::{BeliefCell, CandidateMark, EpisodeRecorder, ObjectShape};

use super::arms::AppArm;

/// Belief cells above this probability are drawn.
const BELIEF_DRAW_FLOOR: f64 = 0.3;

/// A scene object drawn in the recording.
#[derive(Clone, Debug)]
pub struct Drawn {
    /// The object.
    pub id: ObjectId,
    /// Its name in the recording (`/world/objects/NAME`).
    pub name: String,
    /// Its drawn shape.
    pub shape: ObjectShape,
    /// Its colour.
    pub color: [u8; 3],
}

/// What the arm holds, as drawn: its shape, pose in the tip frame, and the name and colour it
/// takes in the scene once released.
#[derive(Clone, Debug)]
pub struct DrawnHeld {
    /// Its drawn shape.
    pub shape: ObjectShape,
    /// Where it is in the tip frame.
    pub tip_from_held: Isometry3,
    /// Its name once released.
    pub released_name: String,
}

/// Where an episode's outputs go.
#[derive(Clone, Debug, Default)]
pub struct Outputs {
    /// A Rerun recording to write.
    pub rrd: Option<PathBuf>,
    /// An MCAP recording to write.
    pub mcap: Option<PathBuf>,
    /// Print the episode's log lines to stderr as they happen.
    pub echo: bool,
}

/// The MCAP recording's description.
pub struct McapMeta {
    /// The producer line (the command that made it).
    pub producer: String,
    /// Extra metadata entries (scene, detector, arm).
    pub extra: Vec<(String, String)>,
}

/// The application's observer (see the module docs).
pub struct Recorder {
    chain: Chain,
    viz: Option<EpisodeRecorder>,
    mcap: Option<RecordingWriter>,
    echo: bool,
    drawn: Vec<Drawn>,
    held: Option<DrawnHeld>,
    released_drawn: bool,
    samples: i64,
}

impl Recorder {
    /// A recorder for an arm with nominal model `chain`, sampled every `sample_period_secs`,
    /// resting at `q_start_rad`, on a table drawn from `table` (`(centre, half extents)` of its
    /// slab, m).
    ///
    /// # Errors
    /// A file that cannot be created, a recording failure.
    pub fn new(
        outputs: &Outputs,
        app_id: &'static str,
        chain: &Chain,
        sample_period_secs: f64,
        meta: McapMeta,
        table: ([f64; 3], [f64; 3]),
    ) -> anyhow::Result<Self> {
        let mut viz = match &outputs.rrd {
            Some(p) => Some(EpisodeRecorder::to_file(app_id, p)?),
            None => None,
        };
        if let Some(v) = viz.as_mut() {
            v.log_arm_geometry(chain)?;
            let ([x, y, z], h) = table;
            v.set_time(0.0, 0);
            v.log_object(
                "table",
                &ObjectShape::Box { half_extents_m: h },
                &Isometry3::translation(x, y, z - h[2]),
                [120, 120, 115],
            )?;
        }
        let mcap = match &outputs.mcap {
            Some(p) => {
                let meta = RecordingMeta {
                    robot: chain.robot_name().to_string(),
                    joint_names: chain.joint_names(),
                    sample_period_secs,
                    producer: meta.producer,
                    extra: meta.extra.into_iter().collect(),
                };
                Some(
                    RecordingWriter::create(p, &meta, Some(chain.urdf_text()))
                        .with_context(|| format!("creating {}", p.display()))?,
                )
            }
            None => None,
        };
        Ok(Self {
            chain: chain.clone(),
            viz,
            mcap,
            echo: outputs.echo,
            drawn: Vec::new(),
            held: None,
            released_drawn: false,
            samples: 0,
        })
    }

    /// Records the command in force before the first sample (the hold at the start), at time 0.
    ///
    /// # Errors
    /// A recording failure.
    pub fn start_command(&mut self, cmd: &copre_robot::JointCommand) -> anyhow::Result<()> {
        if let Some(w) = self.mcap.as_mut() {
            w.write_command(0.0, cmd)?;
        }
        Ok(())
    }

    /// Draws `object` from now on.
    pub fn draw(&mut self, object: Drawn) {
        self.drawn.push(object);
    }

    /// Draws what the arm holds until it is released.
    pub fn draw_held(&mut self, held: DrawnHeld) {
        self.held = Some(held);
    }

    /// Closes the recordings.
    ///
    /// # Errors
    /// A recording failure.
    pub fn finish(mut self) -> anyhow::Result<()> {
        if let Some(v) = self.viz.as_mut() {
            v.log_ee_path()?;
            v.finish()?;
        }
        if let Some(w) = self.mcap.take() {
            w.finish()?;
        }
        Ok(())
    }

    /// After a release: once the world has put the released object into the scene, draw it under
    /// its name and stop drawing what the arm holds.
    fn follow_release<A: AppArm + ?Sized>(&mut self, arm: &A) {
        if self.released_drawn {
            return;
        }
        let Some(world) = arm.world() else {
            return;
        };
        if let (Some(id), Some(h)) = (world.truth().released, self.held.as_ref()) {
            let (shape, name) = (h.shape.clone(), h.released_name.clone());
            self.drawn.push(Drawn {
                id,
                name,
                shape,
                color: [200, 140, 60],
            });
            self.held = None;
            self.released_drawn = true;
        }
    }

    fn log_tick<A: AppArm + ?Sized>(&mut self, arm: &A, tick: &Tick<'_>) -> anyhow::Result<()> {
        let state = &tick.sample.state;
        if let Some(w) = self.mcap.as_mut() {
            w.write_state(state)?;
            w.write_command(arm.command_t_secs(), tick.command)?;
        }
        self.follow_release(arm);
        let Some(v) = self.viz.as_mut() else {
            return Ok(());
        };
        v.set_time(state.t_secs, self.samples);
        v.log_arm_pose(&self.chain, &state.q_rad)?;
        if self.samples % 4 == 0 {
            v.log_ee_path()?;
        }
        v.log_detector(tick.output.and_then(|o| o.normalized))?;
        if let Some(world) = arm.world() {
            for d in &self.drawn {
                let pose = world.world_from_object(d.id)?;
                v.log_object(&d.name, &d.shape, &pose, d.color)?;
            }
        }
        if let Some(h) = &self.held {
            let pose = tick.world_from_tip_measured * h.tip_from_held;
            v.log_object("held", &h.shape, &pose, [200, 140, 60])?;
        }
        for (name, value) in arm.driver_signals() {
            v.log_signal(name, value)?;
        }
        for (j, name) in self.chain.joint_names().iter().enumerate() {
            v.log_signal(&format!("tau_nm/{name}"), state.tau_nm[j])?;
        }
        Ok(())
    }

    fn log_note(&mut self, t: f64, text: &str) -> anyhow::Result<()> {
        if self.echo {
            eprintln!("[{t:7.3} s] {text}");
        }
        if let Some(v) = self.viz.as_ref() {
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

    fn log_contact(
        &mut self,
        t: f64,
        stop: &copre_manip::ContactStop,
        point_m: &copre_robot::math::Vector3,
    ) -> anyhow::Result<()> {
        let text = format!(
            "contact confirmed at {:.2} s{}",
            stop.t_secs,
            stop.f_hat_n
                .map(|f| format!(
                    ", estimated end-effector force f̂ = ({:+.2}, {:+.2}, {:+.2}) N, |f̂| = {:.2} N",
                    f.x,
                    f.y,
                    f.z,
                    f.norm()
                ))
                .unwrap_or_else(|| " (a planned stop: no force estimate)".into())
        );
        if self.echo {
            eprintln!("[{t:7.3} s] {text}");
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

    fn log_belief(&mut self, t: f64, belief: &BeliefGrid) -> anyhow::Result<()> {
        let cells: Vec<BeliefCell> = belief
            .cells_above(BELIEF_DRAW_FLOOR)
            .map(|c| BeliefCell {
                center_m: c.center_m,
                probability: c.probability,
            })
            .collect();
        if let Some(v) = self.viz.as_ref() {
            v.log_belief(belief.resolution_m(), &cells)?;
        }
        if let Some(w) = self.mcap.as_mut() {
            w.write_event(
                t,
                &serde_json::json!({
                    "kind": "belief_updated",
                    "t_secs": t,
                    "cells_above_0_3": cells.len(),
                }),
            )?;
        }
        Ok(())
    }

    fn log_candidates(&mut self, ranked: &[RankedCandidate]) -> anyhow::Result<()> {
        if let Some(v) = self.viz.as_ref() {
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
}

impl<A: AppArm + ?Sized> Observer<A> for Recorder {
    fn on_tick(&mut self, arm: &A, tick: &Tick<'_>) -> Result<(), ObserverError> {
        self.samples += 1;
        self.log_tick(arm, tick).map_err(ObserverError::from)
    }

    fn on_event(
        &mut self,
        arm: &A,
        t_secs: f64,
        event: &LoopEvent<'_>,
    ) -> Result<(), ObserverError> {
        let r = match event {
            LoopEvent::Note(text) => self.log_note(t_secs, text),
            LoopEvent::Contact { stop, point_m } => self.log_contact(t_secs, stop, point_m),
            LoopEvent::Belief(b) => self.log_belief(t_secs, b),
            LoopEvent::Candidates(c) => self.log_candidates(c),
            LoopEvent::Released => {
                // A simulated release shows when the world lets go; a real one at once.
                if arm.world().is_none() {
                    self.held = None;
                }
                Ok(())
            }
        };
        r.map_err(ObserverError::from)
    }
}
