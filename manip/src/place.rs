//! Contact-guided placement: put a carried block down on a spot that something the robot cannot
//! see (a cup) may block.
//!
//! One attempt: a free transfer to [`PlaceTask::approach_run_m`] before the candidate spot at
//! transport height, a guarded approach along +x, a guarded descent onto the spot, release, and a
//! lift away. A confirmed contact stops the arm (hold 0.3 s), which then retreats along the path
//! it came; the belief takes the contact (obstruction raised ahead of the block along the motion
//! and −f̂) and the contact-free part of the path (lowered), and the planner ranks the remaining
//! spots by the belief, their distance to the goal and the failures so far. The retry state
//! machine bounds the attempts.

use copre_belief::{BeliefConfig, BeliefGrid, GridConfig};
use copre_detector::StreamingDetector;
use copre_motion::IkSolver;
use copre_planner::candidates::{PlacementConfig, SpotPattern, placement_spots};
use copre_planner::primitives::PrimitiveConfig;
use copre_planner::rank::{Evidence, RankConfig};
use copre_planner::{Candidate, Event, MotionPrimitive, State, TaskKind};
use copre_robot::Arm;
use copre_robot::math::{Isometry3, UnitQuaternion, Vector3};
use rand::{Rng as _, SeedableRng as _};
use rand_chacha::ChaCha8Rng;

use crate::attempts::{Attempts, on_motion};
use crate::episode::{ArmSetup, Episode, Outcome};
use crate::held::HeldObject;
use crate::observer::{LoopEvent, Observer};
use crate::report::{EpisodeReport, LoopSettings, close_episode, retry_machine, start_and_warm_up};
use crate::{Error, Result};

/// What the robot believes about the placement: where the block should go, what it holds and how,
/// and how it moves there. Nothing about what may be in the way.
#[derive(Clone, Debug, PartialEq)]
pub struct PlaceTask {
    /// The goal: the block's centre on the table, world x, y, m.
    pub goal_xy_m: [f64; 2],
    /// Height of the table top, world z, m.
    pub table_top_z_m: f64,
    /// The carried block.
    pub held: HeldObject,
    /// Orientation of the tool while carrying (the fingers pointing down).
    pub tool_rotation: UnitQuaternion,
    /// Height of the block's bottom above the table while carrying, m.
    pub transport_clearance_m: f64,
    /// Height of the block's bottom above the table where it is released, m.
    pub release_clearance_m: f64,
    /// How far before the spot each approach starts, along −x, m.
    pub approach_run_m: f64,
    /// Radii of the rings of alternative spots around the goal, m.
    pub ring_radii_m: Vec<f64>,
    /// Spots per ring.
    pub spots_per_ring: usize,
    /// Speeds of the motions (transfer, approach, place, retreat, depart), m/s; the retreat's
    /// distance.
    pub primitives: PrimitiveConfig,
    /// How high the block is lifted after its release, m.
    pub depart_m: f64,
}

impl PlaceTask {
    /// The block centre's height above the table for a block bottom `clearance_m` above it, m.
    pub fn block_center_z_m(&self, clearance_m: f64) -> f64 {
        self.table_top_z_m + clearance_m + self.held.half_extents_m[2]
    }

    /// The tool pose that puts the block's centre at `center_m`.
    pub fn tip_for_block(&self, center_m: &Vector3) -> Isometry3 {
        self.held.tip_for(&self.tool_rotation, center_m)
    }

    /// The goal spot: the block's pose at release.
    pub fn goal(&self) -> Isometry3 {
        let [gx, gy] = self.goal_xy_m;
        Isometry3::translation(gx, gy, self.block_center_z_m(self.release_clearance_m))
    }

    /// Where the arm starts: at transport height, 3 cm before the goal's approach run.
    pub fn start_tip(&self) -> Isometry3 {
        let [gx, gy] = self.goal_xy_m;
        self.tip_for_block(&Vector3::new(
            gx - self.approach_run_m - 0.03,
            gy,
            self.block_center_z_m(self.transport_clearance_m),
        ))
    }

    fn check(&self) -> Result<()> {
        let values = [
            ("goal_xy_m", self.goal_xy_m[0]),
            ("goal_xy_m", self.goal_xy_m[1]),
            ("table_top_z_m", self.table_top_z_m),
            ("transport_clearance_m", self.transport_clearance_m),
            ("release_clearance_m", self.release_clearance_m),
            ("approach_run_m", self.approach_run_m),
            ("depart_m", self.depart_m),
        ];
        for (field, v) in values {
            if !v.is_finite() {
                return Err(Error::InvalidTask {
                    field,
                    problem: format!("is {v}, expected a finite length in metres"),
                });
            }
        }
        self.held.check()?;
        self.primitives.validate()?;
        Ok(())
    }

    /// The three tool poses of an attempt at spot `c`: where the approach starts, above the spot,
    /// and at the spot.
    fn attempt_poses(&self, c: &Candidate) -> [Isometry3; 3] {
        let t = c.world_from_target.translation.vector;
        let z = self.block_center_z_m(self.transport_clearance_m);
        [
            self.tip_for_block(&Vector3::new(t.x - self.approach_run_m, t.y, z)),
            self.tip_for_block(&Vector3::new(t.x, t.y, z)),
            self.tip_for_block(&t),
        ]
    }

    /// The placement spots the arm can reach along the whole attempt, the goal's id 0.
    fn reachable_spots(&self, ik: &IkSolver, q_start_rad: &[f64]) -> Result<Vec<Candidate>> {
        let spots = placement_spots(
            &self.goal(),
            &PlacementConfig {
                include_goal: true,
                pattern: SpotPattern::Rings {
                    radii_m: self.ring_radii_m.clone(),
                    per_ring: self.spots_per_ring,
                },
            },
        )?;
        Ok(spots
            .into_iter()
            .filter(|c| {
                self.attempt_poses(c)
                    .iter()
                    .all(|p| ik.solve(p, q_start_rad).within(1e-4, 1e-3))
            })
            .collect())
    }

    /// The belief's region: the table in front of the arm around the goal.
    fn belief(&self) -> Result<BeliefGrid> {
        let [gx, gy] = self.goal_xy_m;
        let top = self.table_top_z_m;
        Ok(BeliefGrid::new(BeliefConfig {
            grid: GridConfig {
                min_corner_m: [gx - 0.25, gy - 0.15, top],
                max_corner_m: [gx + 0.15, gy + 0.15, top + 0.14],
                ..GridConfig::default()
            },
            ..BeliefConfig::default()
        })?)
    }
}

/// How placement spots are ranked: by the strongest obstruction evidence on each approach (a
/// contact's spread of raised cells is one obstacle, not one per cell a path sweeps), and with
/// a failure's penalty reaching the held object's half width (a spot farther from a failed one
/// than that is judged by the belief alone). With the grid's sum and a 3 cm reach, every spot of
/// the 5 cm ring beside a felt cup scored below the 9 cm ring, so the block always landed 9 cm
/// from its goal.
fn place_rank_config(held: &HeldObject) -> RankConfig {
    let [hx, hy, _] = held.half_extents_m;
    RankConfig {
        evidence: Evidence::Peak,
        failure_length_m: hx.max(hy),
        ..RankConfig::default()
    }
}

/// Runs one placement episode on `arm`, resting at `q_start_rad`, with `detector` (none: the arm
/// never stops for a contact), told to `observer`. The arm must hold the block.
///
/// # Errors
/// A failure of the arm, the detector, the motion, the belief, the planner or the observer (not
/// a failed task: that is the report's final state).
pub fn run_place<A: Arm + ?Sized, O: Observer<A> + ?Sized>(
    arm: &mut A,
    observer: &mut O,
    setup: &ArmSetup,
    q_start_rad: &[f64],
    detector: Option<StreamingDetector>,
    task: &PlaceTask,
    settings: &LoopSettings,
) -> Result<EpisodeReport> {
    task.check()?;
    let mut stop_rng = ChaCha8Rng::seed_from_u64(settings.rehearsal_seed ^ 0x5709_0000_0000_0001);
    let mut ep = Episode::new(arm, observer, setup, q_start_rad, detector)?;
    let ik = IkSolver::new(&setup.chain, setup.ik.clone()).with_posture(q_start_rad);
    let candidates = task.reachable_spots(&ik, q_start_rad)?;
    let approach_of = |c: &Candidate| {
        let [a, b, down] = task.attempt_poses(c);
        copre_belief::densify_path(
            &[a, b, down].map(|p| p * task.held.tip_from_object),
            0.005,
            0.03,
        )
    };
    let mut machine = retry_machine(TaskKind::Place, settings)?;
    let start_tip = task.start_tip();
    start_and_warm_up(
        &mut ep,
        &start_tip,
        "start: holding the block, detector warming up",
    )?;
    let mut att = Attempts::first(
        task.belief()?,
        &task.held,
        candidates,
        place_rank_config(&task.held),
        task.primitives.clone(),
        0.03,
        start_tip,
        "goal_xy_m",
    )?;
    let ranked = att.rank(&approach_of)?;
    ep.event(&LoopEvent::Candidates(&ranked))?;
    let mut released = false;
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
                // Rehearsals stop their first approaches at a seeded point.
                let planned = settings
                    .rehearse(machine.attempts())
                    .then(|| stop_rng.random_range(0.3..0.95));
                let outcome = approach(&mut ep, &mut att, task, planned)?;
                on_motion(outcome, &mut att, &mut machine, Event::ApproachDone)?;
            }
            State::Place => {
                let [_, _, down] = task.attempt_poses(&att.current);
                let p = MotionPrimitive::place_from(&att.here, &down, &task.primitives)?;
                match ep.run(&p.path_from(&att.here), true)? {
                    Outcome::Completed => {
                        att.traversed.push(down);
                        ep.release()?;
                        released = true;
                        ep.note("released the block")?;
                        let up = Isometry3::translation(0.0, 0.0, task.depart_m) * down;
                        let lift = MotionPrimitive::depart(&down, &up, &task.primitives)?;
                        ep.run(&lift.path_from(&down), false)?;
                        att.here = up;
                        ep.hold(&up, 0.5)?;
                        machine.on_event(Event::TaskDone)?;
                    }
                    other => on_motion(other, &mut att, &mut machine, Event::TaskDone)?,
                }
            }
            State::Done(_) | State::Failed(_) => break,
            other => att.step(&other, &mut ep, &mut machine, &approach_of)?,
        }
    }
    close_episode(&mut ep, &machine, released)
}

/// The transfer to the attempt's start and the guarded approach over the spot, the approach
/// stopping at `planned` of its duration in a rehearsal.
fn approach<A: Arm + ?Sized, O: Observer<A> + ?Sized>(
    ep: &mut Episode<'_, A, O>,
    att: &mut Attempts,
    task: &PlaceTask,
    planned: Option<f64>,
) -> Result<Outcome> {
    let [a, b, _] = task.attempt_poses(&att.current);
    let transfer = MotionPrimitive::transfer(&att.here, &a, &task.primitives)?.path_from(&att.here);
    let guarded = MotionPrimitive::approach(&a, &b, &task.primitives)?.path_from(&a);
    att.traversed.clear();
    let mut outcome = ep.run(&transfer, true)?;
    if matches!(outcome, Outcome::Completed) {
        att.traversed.extend([att.here, a]);
        let stop = planned.map(|f| f * guarded.duration_secs());
        outcome = ep.run_until(&guarded, true, stop)?;
        if matches!(outcome, Outcome::Completed) {
            att.traversed.push(b);
            att.here = b;
        }
    }
    Ok(outcome)
}
