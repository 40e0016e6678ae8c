//! `copre place --scene cup`: put a carried block down on a spot that a cup the robot cannot see
//! may block, with the contact detector in the loop.
//!
//! One attempt: move (minimum jerk) to 15 cm before the candidate spot at transport height,
//! approach it along +x at 3 cm/s, lower the block onto it at 2 cm/s, release. A confirmed
//! contact stops the arm (hold 0.3 s), which then retreats 6 cm back along the path it came;
//! the belief map takes the contact (obstruction raised ahead of the block along the motion and
//! −f̂) and the contact-free part of the path (lowered), and the planner ranks the remaining
//! placement spots by the belief, their distance to the goal and the failures so far. The retry
//! state machine bounds the attempts. Success: the block released on the table upright, and the
//! cup never tilted past 10°.

use std::path::PathBuf;

use anyhow::Context as _;
use copre_belief::{BeliefConfig, BeliefGrid, GridConfig, RigidGeometry};
use copre_planner::candidates::{PlacementConfig, SpotPattern, placement_spots};
use copre_planner::primitives::PrimitiveConfig;
use copre_planner::rank::RankConfig;
use copre_planner::{Candidate, Event, RetryMachine, RetryPolicy, State, TaskKind};
use copre_robot::math::{Isometry3, UnitQuaternion, Vector3};
use copre_sim::RobotKind;
use copre_sim::cup::{CupScene, tilt_rad};
use copre_sim::workcell::Workcell;
use copre_viz::ObjectShape;
use rand::{Rng as _, SeedableRng as _};
use rand_chacha::ChaCha8Rng;

use super::attempts::Attempts;
use super::detector::{DetectorChoice, LoadedModel};
use super::exec::{Episode, EpisodeStart, Outcome, Watched};
use super::trials::TaskSummary;

/// Speeds of the demo, m/s.
const TRANSFER_SPEED_M_S: f64 = 0.06;
const APPROACH_SPEED_M_S: f64 = 0.03;
const PLACE_SPEED_M_S: f64 = 0.02;
const RETREAT_SPEED_M_S: f64 = 0.04;
/// How far before the spot each approach starts, along −x, m.
const APPROACH_RUN_M: f64 = 0.10;
/// A cup tilted more than this at any time is "tipped", rad.
pub const TIPPED_RAD: f64 = 0.35;
/// A cup or block tilted more than this fails the task, rad.
const UPRIGHT_RAD: f64 = 10.0 * std::f64::consts::PI / 180.0;

/// What one episode did.
#[derive(Clone, Debug, PartialEq)]
pub struct PlaceSummary {
    /// The detector.
    pub detector: DetectorChoice,
    /// The scene's seed.
    pub seed: u64,
    /// Attempts started.
    pub attempts: usize,
    /// Contacts the detector confirmed.
    pub contacts: usize,
    /// The block was released on the table.
    pub placed: bool,
    /// The task succeeded (placed, block and cup upright).
    pub success: bool,
    /// The cup's largest tilt, degrees.
    pub cup_max_tilt_deg: f64,
    /// The placed block's distance from the goal spot, m.
    pub block_offset_m: Option<f64>,
    /// When the block first touched anything (engine truth), s.
    pub first_true_contact_secs: Option<f64>,
    /// When the detector first confirmed a contact, s.
    pub first_detection_secs: Option<f64>,
    /// The largest contact force on the arm and the block (engine truth), N.
    pub peak_contact_force_n: f64,
    /// How the retry machine ended.
    pub outcome: String,
    /// Simulated time, s.
    pub sim_secs: f64,
}

impl TaskSummary for PlaceSummary {
    fn success(&self) -> bool {
        self.success
    }

    fn harmed(&self) -> bool {
        self.cup_tipped()
    }

    fn attempts(&self) -> usize {
        self.attempts
    }

    fn peak_contact_force_n(&self) -> f64 {
        self.peak_contact_force_n
    }

    fn line(&self) -> String {
        format!(
            "seed {} {}: success {} attempts {} contacts {} cup tilt {:.1} deg peak force {:.2} N",
            self.seed,
            self.detector.name(),
            self.success,
            self.attempts,
            self.contacts,
            self.cup_max_tilt_deg,
            self.peak_contact_force_n
        )
    }
}

impl PlaceSummary {
    /// Whether the cup tipped (tilted past [`TIPPED_RAD`]).
    pub fn cup_tipped(&self) -> bool {
        self.cup_max_tilt_deg > TIPPED_RAD.to_degrees()
    }

    /// The summary as printed, one `key: value` per line (no wall time: same seed → same
    /// text).
    pub fn text(&self) -> String {
        let opt = |v: Option<f64>, unit: &str| match v {
            Some(x) => format!("{x:.3} {unit}"),
            None => "-".to_owned(),
        };
        format!(
            "detector: {}\nseed: {}\nattempts: {}\ncontacts: {}\nplaced: {}\nsuccess: {}\n\
             cup tilt: {:.2} deg{}\nblock offset from goal: {}\npeak contact force: {:.2} N\n\
             first true contact: {}\nfirst detection: {}\noutcome: {}\nsimulated time: {:.3} s\n",
            self.detector.name(),
            self.seed,
            self.attempts,
            self.contacts,
            self.placed,
            self.success,
            self.cup_max_tilt_deg,
            if self.cup_tipped() { " (tipped)" } else { "" },
            opt(self.block_offset_m, "m"),
            self.peak_contact_force_n,
            opt(self.first_true_contact_secs, "s"),
            opt(self.first_detection_secs, "s"),
            self.outcome,
            self.sim_secs,
        )
    }
}

/// Outputs of one episode.
#[derive(Clone, Debug, Default)]
pub struct Outputs {
    /// A Rerun recording to write.
    pub rrd: Option<PathBuf>,
    /// An MCAP recording to write.
    pub mcap: Option<PathBuf>,
    /// Print the episode's notes (attempts, contacts) to stderr as they happen.
    pub echo: bool,
}

fn block_pose(cup: &CupScene, rot: &UnitQuaternion, center: Vector3) -> Isometry3 {
    cup.tip_for_block(rot, &center) * cup.tip_from_block
}

/// What one episode runs.
#[derive(Clone, Debug, PartialEq)]
pub struct PlaceSetup {
    /// The scene's geometry (cup, block, spot).
    pub cup: CupScene,
    /// Whether the cup stands on the table; without it the episode is contact-free, and
    /// `planned_stops` attempts stop on their approach as if a contact had been confirmed.
    pub with_cup: bool,
    /// Attempts (without the cup) that stop on their approach, at a seeded random point.
    pub planned_stops: usize,
    /// The scene's seed (sensor noise, jitter; and the planned stops).
    pub seed: u64,
    /// The simulated robot instance's seed (friction, readout gains, plant perturbation): the
    /// detector's training data must come from the same instance.
    pub instance_seed: u64,
    /// Attempts allowed.
    pub max_attempts: usize,
}

/// The robot instance the shipped models were recorded on (`copre sim record`'s default seed).
pub const DEFAULT_INSTANCE_SEED: u64 = 7;

/// Runs one placement episode of `setup` with `model`'s detector.
///
/// # Errors
/// A simulator, detector, planner or output failure (not a failed task: that is the summary's
/// `success`).
pub fn run_place(
    setup: &PlaceSetup,
    model: &LoadedModel,
    outputs: &Outputs,
) -> anyhow::Result<PlaceSummary> {
    let cup = &setup.cup;
    let seed = setup.seed;
    let max_attempts = setup.max_attempts;
    let mut stop_rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5709_0000_0000_0001);
    let robot = RobotKind::Arx;
    let cell = Workcell::of(robot);
    let rot = cell.push_rotation;
    let top = cell.table_top_z_m();
    let z_transport = cup.block_center_z_m(top, cup.transport_clearance_m);
    let z_release = cup.block_center_z_m(top, cup.release_clearance_m);
    let [gx, gy] = cup.goal_xy_m;
    let goal = Isometry3::translation(gx, gy, z_release);
    let start_center = Vector3::new(gx - APPROACH_RUN_M - 0.03, gy, z_transport);
    let start_tip = cup.tip_for_block(&rot, &start_center);

    let (mut ep, solver, q0) = Episode::start(
        &EpisodeStart {
            robot,
            instance_seed: setup.instance_seed,
            seed,
            world_from_tip: start_tip,
            app_id: "copre_place_cup",
            producer: format!(
                "copre place --scene {} --seed {seed} --instance-seed {}",
                if setup.with_cup { "cup" } else { "free" },
                setup.instance_seed
            ),
            scene: if setup.with_cup { "cup" } else { "free" },
        },
        model,
        outputs,
    )?;
    let cup_id = if setup.with_cup {
        Some(ep.arm.add_object_with_shape(
            &cup.cup_object(),
            cup.cup_shape(),
            &cup.cup_pose(top),
        )?)
    } else {
        None
    };
    ep.arm
        .set_held_object(Some((cup.block_shape(), cup.tip_from_block)))?;
    let [bx, by, bz] = cup.block_half_extents_m;
    let block_draw = ObjectShape::Box {
        half_extents_m: [bx, by, bz],
    };
    ep.held = Some((block_draw.clone(), cup.tip_from_block));
    if let Some(id) = cup_id {
        ep.watched.push(Watched {
            id,
            name: "cup".into(),
            shape: ObjectShape::Cylinder {
                radius_m: cup.cup_radius_m,
                half_height_m: 0.5 * cup.cup_height_m,
            },
            color: [235, 235, 225],
            max_tilt_rad: 0.0,
        });
    }

    // The belief over the table in front of the arm, and the candidates.
    let belief = BeliefGrid::new(BeliefConfig {
        grid: GridConfig {
            min_corner_m: [gx - 0.25, gy - 0.15, top],
            max_corner_m: [gx + 0.15, gy + 0.15, top + 0.14],
            ..GridConfig::default()
        },
        ..BeliefConfig::default()
    })?;
    let geometry = RigidGeometry::cuboid(&Vector3::new(bx, by, bz))?;
    let candidates: Vec<Candidate> = placement_spots(
        &goal,
        &PlacementConfig {
            include_goal: true,
            pattern: SpotPattern::Rings {
                radii_m: vec![0.05, 0.09],
                per_ring: 8,
            },
        },
    )?
    .into_iter()
    .filter(|c| {
        // Keep the spots the arm can reach along the whole attempt.
        let t = c.world_from_target.translation.vector;
        [
            Vector3::new(t.x - APPROACH_RUN_M, t.y, z_transport),
            Vector3::new(t.x, t.y, z_transport),
            t,
        ]
        .iter()
        .all(|p| {
            let s = solver.solve(&cup.tip_for_block(&rot, p), &q0);
            s.within(1e-4, 1e-3)
        })
    })
    .collect();
    let approach_of = |c: &Candidate| {
        let t = c.world_from_target.translation.vector;
        copre_belief::densify_path(
            &[
                block_pose(
                    cup,
                    &rot,
                    Vector3::new(t.x - APPROACH_RUN_M, t.y, z_transport),
                ),
                block_pose(cup, &rot, Vector3::new(t.x, t.y, z_transport)),
                block_pose(cup, &rot, t),
            ],
            0.005,
            0.03,
        )
    };
    let mut machine = RetryMachine::new(TaskKind::Place, RetryPolicy { max_attempts })?;

    // Warm the detector up holding still (L + H samples), then go.
    ep.note("start: holding the block, detector warming up")?;
    ep.hold(&start_tip, 1.5)?;
    let current = candidates
        .iter()
        .find(|c| c.id == 0)
        .cloned()
        .context("the goal spot is not reachable")?;
    let mut att = Attempts {
        belief,
        geometry,
        tip_from_held: cup.tip_from_block,
        candidates,
        current,
        failures: Vec::new(),
        rank_config: RankConfig::default(),
        retreat: PrimitiveConfig {
            retreat_m: 0.06,
            retreat_speed_m_s: RETREAT_SPEED_M_S,
            ..PrimitiveConfig::default()
        },
        free_trim_m: 0.03,
        contact_reach_m: bx,
        traversed: Vec::new(),
        last_stop: None,
        here: start_tip,
    };
    let mut placed_block: Option<copre_sim::ObjectId> = None;
    let ranked = att.rank(&approach_of)?;
    ep.log_candidates(&ranked)?;
    loop {
        let state = machine.state().clone();
        match state {
            State::Approach => {
                let t = att.current.world_from_target.translation.vector;
                ep.note(&format!(
                    "attempt {}: spot #{} at ({:.3}, {:.3}) m",
                    machine.attempts(),
                    att.current.id,
                    t.x,
                    t.y
                ))?;
                let a =
                    cup.tip_for_block(&rot, &Vector3::new(t.x - APPROACH_RUN_M, t.y, z_transport));
                let b = cup.tip_for_block(&rot, &Vector3::new(t.x, t.y, z_transport));
                let transfer = Episode::through(&att.here, &[a], TRANSFER_SPEED_M_S);
                let approach = Episode::line(&a, &b, APPROACH_SPEED_M_S);
                // Without the cup, the first attempts stop at a seeded point of their approach.
                let planned = (!setup.with_cup && machine.attempts() <= setup.planned_stops)
                    .then(|| stop_rng.random_range(0.3..0.95) * approach.duration_secs());
                att.traversed.clear();
                let mut outcome = ep.run(&transfer, true)?;
                if matches!(outcome, Outcome::Completed) {
                    att.traversed.extend([att.here, a]);
                    outcome = ep.run_until(&approach, true, planned)?;
                    if matches!(outcome, Outcome::Completed) {
                        att.traversed.push(b);
                    }
                }
                match outcome {
                    Outcome::Completed => {
                        att.here = b;
                        machine.on_event(Event::ApproachDone)?;
                    }
                    Outcome::Contact(s) => {
                        att.stopped(s);
                        machine.on_event(Event::Contact)?;
                    }
                }
            }
            State::Place => {
                let t = att.current.world_from_target.translation.vector;
                let down = cup.tip_for_block(&rot, &t);
                match ep.run(&Episode::line(&att.here, &down, PLACE_SPEED_M_S), true)? {
                    Outcome::Completed => {
                        att.traversed.push(down);
                        // Release: the block becomes a dynamic box where it is held.
                        let world_from_block = ep.arm.world_from_tip() * cup.tip_from_block;
                        ep.arm.set_held_object(None)?;
                        let id = ep.arm.add_object(&cup.block_object(), &world_from_block)?;
                        ep.held = None;
                        ep.watched.push(Watched {
                            id,
                            name: "block".into(),
                            shape: block_draw.clone(),
                            color: [200, 140, 60],
                            max_tilt_rad: 0.0,
                        });
                        placed_block = Some(id);
                        ep.note("released the block")?;
                        let up = Isometry3::translation(0.0, 0.0, 0.05) * down;
                        ep.run(
                            &Episode::through(&down, &[up], PLACE_SPEED_M_S * 2.0),
                            false,
                        )?;
                        att.here = up;
                        ep.hold(&up, 0.5)?;
                        machine.on_event(Event::TaskDone)?;
                    }
                    Outcome::Contact(s) => {
                        att.stopped(s);
                        machine.on_event(Event::Contact)?;
                    }
                }
            }
            State::Done(_) | State::Failed(_) => break,
            other => att.step(&other, &mut ep, &mut machine, &approach_of)?,
        }
    }
    let outcome = format!("{:?}", machine.state());
    let cup_tilt = match cup_id {
        Some(id) => ep
            .watched
            .iter()
            .find(|w| w.id == id)
            .map_or(0.0, |w| w.max_tilt_rad)
            .max(tilt_rad(&ep.arm.world_from_object(id)?)),
        None => 0.0,
    };
    let (placed, block_upright, block_offset_m) = match placed_block {
        Some(id) => {
            let p = ep.arm.world_from_object(id)?;
            let off = (p.translation.vector.xy() - goal.translation.vector.xy()).norm();
            (true, tilt_rad(&p) < UPRIGHT_RAD, Some(off))
        }
        None => (false, false, None),
    };
    let success = matches!(machine.state(), State::Done(_))
        && placed
        && block_upright
        && cup_tilt < UPRIGHT_RAD;
    let summary = PlaceSummary {
        detector: model.choice(),
        seed,
        attempts: machine.attempts(),
        contacts: machine.contacts(),
        placed,
        success,
        cup_max_tilt_deg: cup_tilt.to_degrees(),
        block_offset_m,
        first_true_contact_secs: ep.first_true_contact_secs,
        first_detection_secs: ep.first_detection_secs,
        peak_contact_force_n: ep.peak_contact_force_n,
        outcome,
        sim_secs: ep.t_secs(),
    };
    ep.note(&format!(
        "{}: {} attempt(s), cup tilt {:.1} deg",
        if success { "success" } else { "failure" },
        summary.attempts,
        summary.cup_max_tilt_deg
    ))?;
    ep.finish()?;
    Ok(summary)
}
