//! `tasks place`: the placement task on an arm: the true scene put into the simulated world (a
//! cup the robot cannot see, the carried block), what the robot believes
//! ([`copre_manip::PlaceTask`]), the loop, and the evaluation from the simulator's ground truth.
//!
//! Success: the robot's retry machine ended done, the block was released on the table upright
//! (tilt under 10°) and the cup never tilted past 10°. The cup is reported *tipped* when it
//! tilted past 20° at any time.

use copre_manip::{EpisodeReport, HeldObject, PlaceTask, run_place};
use copre_planner::primitives::PrimitiveConfig;
use copre_robot::math::Isometry3;
use copre_sim::cup::{CupScene, tilt_rad};
use copre_sim::workcell::Workcell;
use copre_sim::{ArmWorld, Grasp, ObjectId};
use copre_viz::ObjectShape;

use super::episode::{EpisodeSpec, Prepared, prepare};
use super::models::{DetectorChoice, LoadedModel};
use super::recorder::{Drawn, DrawnHeld};
use super::trials::TaskSummary;

/// A cup tilted more than this at any time is "tipped", rad (20°).
pub const TIPPED_RAD: f64 = 0.35;
/// A cup or block tilted more than this fails the task, rad (10°).
pub const UPRIGHT_RAD: f64 = 10.0 * std::f64::consts::PI / 180.0;

/// The placement scene of one episode.
#[derive(Clone, Debug, PartialEq)]
pub struct PlaceScene {
    /// The true scene's geometry (cup, block, spot).
    pub cup: CupScene,
    /// Whether the cup stands on the table (without it the episode is contact-free).
    pub with_cup: bool,
}

/// What the robot believes of `cup`'s task on `cell`: the goal, the block it holds and how it
/// moves; never where the cup is.
pub fn believed_task(cup: &CupScene, cell: &Workcell) -> PlaceTask {
    PlaceTask {
        goal_xy_m: cup.goal_xy_m,
        table_top_z_m: cell.table_top_z_m(),
        held: HeldObject {
            half_extents_m: cup.block_half_extents_m,
            tip_from_object: cup.tip_from_block,
        },
        tool_rotation: cell.push_rotation,
        transport_clearance_m: cup.transport_clearance_m,
        release_clearance_m: cup.release_clearance_m,
        approach_run_m: 0.10,
        ring_radii_m: vec![0.05, 0.09],
        spots_per_ring: 8,
        primitives: PrimitiveConfig {
            transfer_speed_m_s: 0.06,
            approach_speed_m_s: 0.03,
            place_speed_m_s: 0.02,
            retreat_speed_m_s: 0.04,
            retreat_m: 0.06,
            depart_speed_m_s: 0.04,
            ..PrimitiveConfig::default()
        },
        depart_m: 0.05,
    }
}

/// What one episode did: the robot's report and the simulator's truth.
#[derive(Clone, Debug, PartialEq)]
pub struct PlaceSummary {
    /// The detector.
    pub detector: DetectorChoice,
    /// The arm it ran on.
    pub arm: &'static str,
    /// The scene's seed.
    pub seed: u64,
    /// What the robot reports.
    pub report: EpisodeReport,
    /// The block was released on the table (truth; the robot's release on a real arm).
    pub placed: bool,
    /// The task succeeded (see the module docs).
    pub success: bool,
    /// The cup's largest tilt, degrees (truth).
    pub cup_max_tilt_deg: Option<f64>,
    /// The placed block's distance from the goal spot, m (truth).
    pub block_offset_m: Option<f64>,
    /// When the block first touched anything, s (truth).
    pub first_true_contact_secs: Option<f64>,
    /// The largest contact force on the arm and the block, averaged over 32 ms, N (truth).
    pub peak_contact_force_n: Option<f64>,
}

impl TaskSummary for PlaceSummary {
    fn success(&self) -> bool {
        self.success
    }

    fn harmed(&self) -> bool {
        self.cup_tipped()
    }

    fn attempts(&self) -> usize {
        self.report.attempts
    }

    fn peak_contact_force_n(&self) -> Option<f64> {
        self.peak_contact_force_n
    }

    fn goal_offset_m(&self) -> Option<f64> {
        self.block_offset_m
    }

    fn line(&self) -> String {
        format!(
            "seed {} {}: {} after {} attempt(s), {} contact(s), cup tilt {}, peak force {}",
            self.seed,
            self.detector.name(),
            if self.success { "success" } else { "failure" },
            self.report.attempts,
            self.report.contacts,
            opt(self.cup_max_tilt_deg, "°", 1.0, 1),
            opt(self.peak_contact_force_n, "N", 1.0, 2),
        )
    }
}

/// `v × scale` with `digits` decimals and its unit, or `-`.
pub fn opt(v: Option<f64>, unit: &str, scale: f64, digits: usize) -> String {
    match v {
        Some(x) => format!("{:.digits$} {unit}", x * scale),
        None => "-".to_owned(),
    }
}

impl PlaceSummary {
    /// Whether the cup tipped (tilted past [`TIPPED_RAD`]).
    pub fn cup_tipped(&self) -> bool {
        self.cup_max_tilt_deg
            .is_some_and(|t| t > TIPPED_RAD.to_degrees())
    }

    /// The summary as printed, one `key: value` per line (no wall time: same seed → same
    /// text).
    pub fn text(&self) -> String {
        let r = &self.report;
        format!(
            "detector: {}\narm: {}\nseed: {}\nattempts: {}\ncontacts: {}\nplaced: {}\n\
             success: {}\ncup tilt: {}{} (tipped means over 20 deg; success needs under 10)\n\
             block offset from goal: {}\npeak contact force: {} (averaged over 32 ms)\n\
             first true contact: {}\nfirst detection: {}\noutcome: {}\nsimulated time: {:.3} s\n",
            self.detector.name(),
            self.arm,
            self.seed,
            r.attempts,
            r.contacts,
            self.placed,
            self.success,
            opt(self.cup_max_tilt_deg, "deg", 1.0, 2),
            if self.cup_tipped() { ", tipped" } else { "" },
            opt(self.block_offset_m, "mm", 1e3, 1),
            opt(self.peak_contact_force_n, "N", 1.0, 2),
            opt(self.first_true_contact_secs, "s", 1.0, 3),
            opt(r.detector.first_detection_secs, "s", 1.0, 3),
            r.final_state,
            r.end_secs,
        )
    }
}

/// Puts `scene`'s cup into the world (watched for tilt) and returns it with its drawing.
fn add_cup(world: &mut ArmWorld, cup: &CupScene) -> anyhow::Result<Drawn> {
    let top = world.table_top_z_m();
    let id = world.add_object_with_shape(&cup.cup_object(), cup.cup_shape(), &cup.cup_pose(top))?;
    world.watch(id)?;
    Ok(Drawn {
        id,
        name: "cup".into(),
        shape: ObjectShape::Cylinder {
            radius_m: cup.cup_radius_m,
            half_height_m: 0.5 * cup.cup_height_m,
        },
        color: [235, 235, 225],
    })
}

/// Runs one placement episode of `scene` on the arm `spec` names with `model`'s detector.
///
/// # Errors
/// A simulator, driver, detector, loop or output failure (not a failed task: that is the
/// summary's `success`).
pub fn run(
    spec: &EpisodeSpec,
    scene: &PlaceScene,
    model: &LoadedModel,
) -> anyhow::Result<PlaceSummary> {
    let cup = &scene.cup;
    let cell = Workcell::of(copre_sim::RobotKind::Arx);
    let task = believed_task(cup, &cell);
    let scene_name = if scene.with_cup { "cup" } else { "free" };
    let mut prepared = prepare(
        spec,
        &task.start_tip(),
        "copre_place_cup",
        "place",
        scene_name,
        model,
    )?;
    let mut cup_id: Option<ObjectId> = None;
    if let Some(world) = prepared.arm.world_mut()
        && scene.with_cup
    {
        let drawn = add_cup(world, cup)?;
        cup_id = Some(drawn.id);
        prepared.recorder.draw(drawn);
    }
    let [bx, by, bz] = cup.block_half_extents_m;
    prepared.grasp(
        Grasp {
            object: cup.block_object(),
            shape: cup.block_shape(),
            tip_from_object: cup.tip_from_block,
        },
        DrawnHeld {
            shape: ObjectShape::Box {
                half_extents_m: [bx, by, bz],
            },
            tip_from_held: cup.tip_from_block,
            released_name: "block".into(),
        },
    )?;
    let Prepared {
        mut arm,
        mut recorder,
        setup,
        q_start,
    } = prepared;
    let settings = spec.loop_settings(!scene.with_cup);
    let detector = model.detector(&setup.chain, arm.nominal_period_secs())?;
    let report = run_place(
        arm.as_mut(),
        &mut recorder,
        &setup,
        &q_start,
        detector,
        &task,
        &settings,
    )?;
    recorder.finish()?;
    Ok(evaluate(
        spec,
        model,
        arm.world(),
        cup_id,
        &task.goal(),
        report,
    ))
}

/// The summary of an episode from the robot's `report` and, in simulation, the world's truth.
fn evaluate(
    spec: &EpisodeSpec,
    model: &LoadedModel,
    world: Option<&ArmWorld>,
    cup_id: Option<ObjectId>,
    goal: &Isometry3,
    report: EpisodeReport,
) -> PlaceSummary {
    let mut s = PlaceSummary {
        detector: model.choice(),
        arm: spec.arm.name(),
        seed: spec.seed,
        placed: report.released,
        success: report.done() && report.released,
        cup_max_tilt_deg: None,
        block_offset_m: None,
        first_true_contact_secs: None,
        peak_contact_force_n: None,
        report,
    };
    let Some(world) = world else {
        return s;
    };
    let truth = world.truth();
    let cup_tilt = cup_id.and_then(|id| truth.max_tilt_rad(id)).unwrap_or(0.0);
    s.cup_max_tilt_deg = Some(cup_tilt.to_degrees());
    s.first_true_contact_secs = truth.first_contact_secs;
    s.peak_contact_force_n = Some(truth.peak_contact_force_n);
    let block = truth
        .released
        .and_then(|id| world.world_from_object(id).ok());
    s.placed = s.report.released && block.is_some();
    let block_upright = block.is_some_and(|p| tilt_rad(&p) < UPRIGHT_RAD);
    s.block_offset_m =
        block.map(|p| (p.translation.vector.xy() - goal.translation.vector.xy()).norm());
    s.success = s.report.done() && s.placed && block_upright && cup_tilt < UPRIGHT_RAD;
    s
}
