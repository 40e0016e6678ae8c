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
use std::time::Instant;

use anyhow::Context as _;
use copre_belief::{BeliefConfig, BeliefGrid, ContactObservation, GridConfig, RigidGeometry};
use copre_planner::candidates::{PlacementConfig, SpotPattern, placement_spots};
use copre_planner::primitives::PrimitiveConfig;
use copre_planner::rank::{RankConfig, rank};
use copre_planner::{
    Candidate, Event, FailedAttempt, MotionPrimitive, RetryMachine, RetryPolicy, State, TaskKind,
};
use copre_robot::math::{Isometry3, UnitQuaternion, Vector3};
use copre_sim::RobotKind;
use copre_sim::cup::{CupScene, tilt_rad};
use copre_sim::workcell::Workcell;
use copre_viz::{BeliefCell, ObjectShape};
use rand::{Rng as _, SeedableRng as _};
use rand_chacha::ChaCha8Rng;

use super::detector::{DetectorChoice, LoadedModel};
use super::exec::{ContactStop, Episode, EpisodeStart, Outcome, Watched, corners, trim_end};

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
    /// How the retry machine ended.
    pub outcome: String,
    /// Simulated time, s.
    pub sim_secs: f64,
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
             cup tilt: {:.2} deg{}\nblock offset from goal: {}\nfirst true contact: {}\n\
             first detection: {}\noutcome: {}\nsimulated time: {:.3} s\n",
            self.detector.name(),
            self.seed,
            self.attempts,
            self.contacts,
            self.placed,
            self.success,
            self.cup_max_tilt_deg,
            if self.cup_tipped() { " (tipped)" } else { "" },
            opt(self.block_offset_m, "m"),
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

/// The cells worth drawing: above the prior.
fn belief_cells(belief: &BeliefGrid) -> Vec<BeliefCell> {
    belief
        .cells_above(0.3)
        .map(|c| BeliefCell {
            center_m: c.center_m,
            probability: c.probability,
        })
        .collect()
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
    let mut belief = BeliefGrid::new(BeliefConfig {
        grid: GridConfig {
            min_corner_m: [gx - 0.25, gy - 0.15, top],
            max_corner_m: [gx + 0.15, gy + 0.15, top + 0.14],
            ..GridConfig::default()
        },
        ..BeliefConfig::default()
    })?;
    let geometry = RigidGeometry::cuboid(&Vector3::new(bx, by, bz))?;
    let mut candidates: Vec<Candidate> = placement_spots(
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
    let mut failures: Vec<FailedAttempt> = Vec::new();
    let rank_config = RankConfig::default();
    let mut machine = RetryMachine::new(TaskKind::Place, RetryPolicy { max_attempts })?;

    // Warm the detector up holding still (L + H samples), then go.
    ep.note("start: holding the block, detector warming up")?;
    ep.hold(&start_tip, 1.5)?;
    let mut current = candidates
        .iter()
        .find(|c| c.id == 0)
        .cloned()
        .context("the goal spot is not reachable")?;
    let mut here = start_tip;
    let mut placed_block: Option<copre_sim::ObjectId> = None;
    let mut traversed: Vec<Isometry3> = Vec::new();
    let mut last_stop: Option<ContactStop> = None;
    let retreat_config = PrimitiveConfig {
        retreat_m: 0.06,
        retreat_speed_m_s: RETREAT_SPEED_M_S,
        ..PrimitiveConfig::default()
    };
    let ranked = rank(
        &candidates,
        &belief,
        &geometry,
        approach_of,
        &failures,
        &rank_config,
    )?;
    ep.log_candidates(&ranked)?;
    loop {
        let state = machine.state().clone();
        match state {
            State::Approach => {
                let t = current.world_from_target.translation.vector;
                ep.note(&format!(
                    "attempt {}: spot #{} at ({:.3}, {:.3}) m",
                    machine.attempts(),
                    current.id,
                    t.x,
                    t.y
                ))?;
                let a =
                    cup.tip_for_block(&rot, &Vector3::new(t.x - APPROACH_RUN_M, t.y, z_transport));
                let b = cup.tip_for_block(&rot, &Vector3::new(t.x, t.y, z_transport));
                let transfer = Episode::through(&here, &[a], TRANSFER_SPEED_M_S);
                let approach = Episode::line(&a, &b, APPROACH_SPEED_M_S);
                // Without the cup, the first attempts stop at a seeded point of their approach.
                let planned = (!setup.with_cup && machine.attempts() <= setup.planned_stops)
                    .then(|| stop_rng.random_range(0.3..0.95) * approach.duration_secs());
                traversed.clear();
                let mut outcome = ep.run(&transfer, true)?;
                if let Outcome::Contact(s) = &outcome {
                    traversed.extend(s.traversed.iter().copied());
                } else {
                    traversed.extend([here, a]);
                    outcome = ep.run_until(&approach, true, planned)?;
                    if let Outcome::Contact(s) = &outcome {
                        traversed.extend(s.traversed.iter().copied());
                    } else {
                        traversed.push(b);
                    }
                }
                match outcome {
                    Outcome::Completed => {
                        here = b;
                        machine.on_event(Event::ApproachDone)?;
                    }
                    Outcome::Contact(s) => {
                        here = s.world_from_tip_cmd;
                        last_stop = Some(s);
                        machine.on_event(Event::Contact)?;
                    }
                }
            }
            State::Place => {
                let t = current.world_from_target.translation.vector;
                let down = cup.tip_for_block(&rot, &t);
                match ep.run(&Episode::line(&here, &down, PLACE_SPEED_M_S), true)? {
                    Outcome::Completed => {
                        traversed.push(down);
                        here = down;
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
                            &Episode::through(&here, &[up], PLACE_SPEED_M_S * 2.0),
                            false,
                        )?;
                        here = up;
                        ep.hold(&here, 0.5)?;
                        machine.on_event(Event::TaskDone)?;
                    }
                    Outcome::Contact(s) => {
                        traversed.extend(s.traversed.iter().copied());
                        here = s.world_from_tip_cmd;
                        last_stop = Some(s);
                        machine.on_event(Event::Contact)?;
                    }
                }
            }
            State::Stopped => {
                if let Some(s) = &last_stop {
                    let p = (s.world_from_tip_measured * cup.tip_from_block)
                        .translation
                        .vector
                        + s.motion_dir * bx;
                    ep.note_contact(&s.clone(), &p)?;
                }
                ep.hold(&here, 0.3)?;
                machine.on_event(Event::Halted)?;
            }
            State::Retreat => {
                let back = MotionPrimitive::retreat(&traversed, &retreat_config)?;
                let corners = corners(&back.waypoints);
                let path = Episode::through(&here, &corners, RETREAT_SPEED_M_S);
                ep.run(&path, false)?;
                here = corners.last().copied().unwrap_or(here);
                machine.on_event(Event::RetreatDone)?;
            }
            State::UpdateBelief => {
                if let Some(s) = last_stop.take() {
                    // Free evidence: the path up to 3 cm before the confirmed contact.
                    let free = trim_end(&traversed, 0.03);
                    if free.len() >= 2 {
                        let poses: Vec<Isometry3> =
                            free.iter().map(|p| p * cup.tip_from_block).collect();
                        belief.observe_free_path(&geometry, &poses)?;
                    }
                    let body = s.world_from_tip_measured * cup.tip_from_block;
                    let mut obs = ContactObservation::new(&geometry, body, s.motion_dir);
                    if let Some(f) = s.f_hat_n.filter(|f| f.norm() > 1e-6) {
                        obs = obs.with_force(f);
                    }
                    belief.observe_contact(&obs)?;
                    failures.push(FailedAttempt {
                        world_from_target: current.world_from_target,
                    });
                }
                if let Some(v) = ep.viz.as_ref() {
                    v.log_belief(belief.resolution_m(), &belief_cells(&belief))?;
                }
                machine.on_event(Event::BeliefUpdated)?;
            }
            State::SelectNext => {
                candidates.retain(|c| c.id != current.id);
                let ranked = rank(
                    &candidates,
                    &belief,
                    &geometry,
                    approach_of,
                    &failures,
                    &rank_config,
                )?;
                ep.log_candidates(&ranked)?;
                match ranked.first() {
                    Some(best) => {
                        current = best.candidate.clone();
                        machine.on_event(Event::CandidateSelected)?;
                    }
                    None => {
                        machine.on_event(Event::NoCandidates)?;
                    }
                }
            }
            State::Done(_) | State::Failed(_) => break,
            other => anyhow::bail!("the placement reached the state {other:?}"),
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

/// One row of the `--trials` table.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialRow {
    /// The detector.
    pub detector: DetectorChoice,
    /// Scenes run.
    pub trials: usize,
    /// Scenes that succeeded.
    pub successes: usize,
    /// Scenes where the cup tipped.
    pub tipped: usize,
    /// Mean attempts per scene.
    pub mean_attempts: f64,
    /// Mean simulated time per scene, s.
    pub mean_sim_secs: f64,
    /// Wall time of all scenes, s.
    pub wall_secs: f64,
}

/// Runs `trials` randomised scenes (seeds `base.seed`, `base.seed + 1`, …; the cup placed by
/// [`CupScene::randomized`] when `base.with_cup`) with `model`.
///
/// # Errors
/// As [`run_place`].
pub fn run_trials(
    model: &LoadedModel,
    base: &PlaceSetup,
    trials: usize,
    mut each: impl FnMut(&PlaceSummary),
) -> anyhow::Result<TrialRow> {
    let start = Instant::now();
    let mut row = TrialRow {
        detector: model.choice(),
        trials,
        successes: 0,
        tipped: 0,
        mean_attempts: 0.0,
        mean_sim_secs: 0.0,
        wall_secs: 0.0,
    };
    for k in 0..trials {
        let s = base.seed + k as u64;
        let setup = PlaceSetup {
            cup: CupScene::randomized(s),
            seed: s,
            ..base.clone()
        };
        let summary = run_place(&setup, model, &Outputs::default())?;
        each(&summary);
        row.successes += usize::from(summary.success);
        row.tipped += usize::from(summary.cup_tipped());
        row.mean_attempts += summary.attempts as f64;
        row.mean_sim_secs += summary.sim_secs;
    }
    if trials > 0 {
        row.mean_attempts /= trials as f64;
        row.mean_sim_secs /= trials as f64;
    }
    row.wall_secs = start.elapsed().as_secs_f64();
    Ok(row)
}
