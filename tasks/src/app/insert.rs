//! `tasks insert-book`: the insertion task on an arm: the true shelf put into the simulated world
//! (standing books, the back board and bookends, the held book), what the robot believes
//! ([`copre_manip::InsertTask`]: the gap where it thinks it is), the loop, and the evaluation from
//! the simulator's ground truth.
//!
//! Success: the robot's retry machine ended done, the released book stands in the row at its
//! depth (its front within 5 mm of the insertion depth past the spines), and every standing book
//! stayed upright (tilt under 10°).

use copre_manip::{CompliantEntry, EpisodeReport, GapPrior, HeldObject, InsertTask, run_insert};
use copre_planner::primitives::PrimitiveConfig;
use copre_sim::shelf::ShelfScene;
use copre_sim::workcell::Workcell;
use copre_sim::{ArmWorld, Grasp, ObjectId};
use copre_viz::ObjectShape;

use super::episode::{EpisodeSpec, Prepared, prepare};
use super::models::{DetectorChoice, LoadedModel};
use super::place::{UPRIGHT_RAD, opt};
use super::recorder::{Drawn, DrawnHeld};
use super::trials::TaskSummary;

/// The released book's front may end this far short of the insertion depth, m.
const DEPTH_TOLERANCE_M: f64 = 0.005;

/// The insertion scene of one episode.
#[derive(Clone, Debug, PartialEq)]
pub struct InsertScene {
    /// The shelf.
    pub shelf: ShelfScene,
    /// Whether the standing books are there (without them the episode is contact-free).
    pub with_books: bool,
}

/// What the robot believes of `shelf`'s task on `cell`: the gap where it thinks it is, the spines,
/// the book it holds and how it moves; never where the gap really is.
pub fn believed_task(shelf: &ShelfScene, cell: &Workcell) -> InsertTask {
    InsertTask {
        believed_gap_y_m: shelf.believed_gap_y_m,
        front_x_m: shelf.front_x_m,
        insert_depth_m: shelf.insert_depth_m,
        table_top_z_m: cell.table_top_z_m(),
        clearance_m: shelf.clearance_m,
        held: HeldObject {
            half_extents_m: shelf.held_half_extents_m,
            tip_from_object: shelf.tip_from_held,
        },
        tool_rotation: cell.push_rotation,
        pre_insert_m: 0.03,
        // Five offsets 6 mm apart cover a gap up to 15 mm off when the clearance is at least
        // 3.5 mm a side (a 22 mm gap for the 15 mm book).
        lateral_offsets_m: vec![0.0, -0.006, 0.006, -0.012, 0.012],
        primitives: PrimitiveConfig {
            transfer_speed_m_s: 0.05,
            insert_speed_m_s: 0.005,
            retreat_speed_m_s: 0.03,
            retreat_m: 0.05,
            depart_speed_m_s: 0.03,
            ..PrimitiveConfig::default()
        },
        settle_secs: 0.3,
        max_correction_m: 0.015,
        correct_speed_m_s: 0.01,
        depth_tolerance_m: DEPTH_TOLERANCE_M,
        depart_m: 0.04,
        // A contact confirmed within 5 mm of the spines is the row's entrance; probes of 2 mm
        // (0.4 s at the insertion speed) each keep the push going only while the measured book
        // makes half of its commanded advance, and only while the score stays under three
        // times the threshold. A blocked probe backs off 4 mm and searches 1.5 and 3 mm to
        // either side, half the candidates' 6 mm spacing and less: a neighbour turned by an
        // earlier push narrows the gap's entrance to a few millimetres more than the book.
        // Assumed values, not swept.
        entry: Some(CompliantEntry {
            entry_window_m: 0.005,
            probe_m: 0.002,
            min_progress: 0.5,
            score_cap: 3.0,
            side_steps_m: vec![0.0015, -0.0015, 0.003, -0.003],
            side_backoff_m: 0.004,
        }),
        // The robot is told the gap is 24 mm wide and within 12 mm of where it believes it
        // (the scene draws 22–26 mm and ±12 mm); one push in five that fits is assumed to be
        // stopped anyway.
        gap: Some(GapPrior {
            width_m: 0.024,
            half_range_m: 0.012,
            blocked_when_fitting: 0.2,
        }),
    }
}

/// What one insertion episode did: the robot's report and the simulator's truth.
#[derive(Clone, Debug, PartialEq)]
pub struct InsertSummary {
    /// The detector.
    pub detector: DetectorChoice,
    /// The arm it ran on.
    pub arm: &'static str,
    /// The scene's seed.
    pub seed: u64,
    /// What the robot reports.
    pub report: EpisodeReport,
    /// The book stands in the row at its depth (truth; the robot's release on a real arm).
    pub inserted: bool,
    /// The task succeeded (see the module docs).
    pub success: bool,
    /// Where the gap really was, relative to where the robot believed it, m.
    pub gap_offset_m: f64,
    /// The largest tilt of any standing book, degrees (truth).
    pub books_max_tilt_deg: Option<f64>,
    /// The largest contact force on the arm and the book, averaged over 32 ms, N (truth).
    pub peak_contact_force_n: Option<f64>,
    /// When the held book first touched anything, s (truth).
    pub first_true_contact_secs: Option<f64>,
}

impl TaskSummary for InsertSummary {
    fn success(&self) -> bool {
        self.success
    }

    fn harmed(&self) -> bool {
        self.books_max_tilt_deg
            .is_some_and(|t| t >= UPRIGHT_RAD.to_degrees())
    }

    fn attempts(&self) -> usize {
        self.report.attempts
    }

    fn peak_contact_force_n(&self) -> Option<f64> {
        self.peak_contact_force_n
    }

    fn goal_offset_m(&self) -> Option<f64> {
        None
    }

    fn line(&self) -> String {
        format!(
            "seed {} {}: {} after {} attempt(s), {} contact(s), gap {:+.1} mm from belief, \
             peak force {}",
            self.seed,
            self.detector.name(),
            if self.success { "success" } else { "failure" },
            self.report.attempts,
            self.report.contacts,
            1e3 * self.gap_offset_m,
            opt(self.peak_contact_force_n, "N", 1.0, 2)
        )
    }
}

impl InsertSummary {
    /// The summary as printed, one `key: value` per line (same seed → same text).
    pub fn text(&self) -> String {
        let r = &self.report;
        format!(
            "detector: {}\narm: {}\nseed: {}\nattempts: {}\ncontacts: {}\ninserted: {}\n\
             success: {}\ngap offset: {:.1} mm\nbooks tilt: {} (success needs under 10)\n\
             peak contact force: {} (averaged over 32 ms)\nfirst true contact: {}\n\
             first detection: {}\noutcome: {}\nsimulated time: {:.3} s\n",
            self.detector.name(),
            self.arm,
            self.seed,
            r.attempts,
            r.contacts,
            self.inserted,
            self.success,
            1e3 * self.gap_offset_m,
            opt(self.books_max_tilt_deg, "deg", 1.0, 2),
            opt(self.peak_contact_force_n, "N", 1.0, 2),
            opt(self.first_true_contact_secs, "s", 1.0, 3),
            opt(r.detector.first_detection_secs, "s", 1.0, 3),
            r.final_state,
            r.end_secs,
        )
    }
}

/// Puts the shelf's books (watched) and fixtures into the world; returns the books' ids and the
/// drawings.
fn add_shelf(
    world: &mut ArmWorld,
    shelf: &ShelfScene,
) -> anyhow::Result<(Vec<ObjectId>, Vec<Drawn>)> {
    let top = world.table_top_z_m();
    let (mut books, mut drawn) = (Vec::new(), Vec::new());
    for (o, p) in shelf.book_objects(top) {
        let id = world.add_object(&o, &p)?;
        world.watch(id)?;
        books.push(id);
        drawn.push(Drawn {
            id,
            name: o.name.clone(),
            shape: ObjectShape::Box {
                half_extents_m: o.half_extents_m,
            },
            color: [90, 110, 170],
        });
    }
    for (o, p) in shelf.fixed_objects(top) {
        let id = world.add_fixed_object(&o, &p)?;
        drawn.push(Drawn {
            id,
            name: o.name.replace(' ', "_"),
            shape: ObjectShape::Box {
                half_extents_m: o.half_extents_m,
            },
            color: [150, 120, 90],
        });
    }
    Ok((books, drawn))
}

/// Runs one insertion episode of `scene` on the arm `spec` names with `model`'s detector.
///
/// # Errors
/// A simulator, driver, detector, loop or output failure (not a failed task: that is the
/// summary's `success`).
pub fn run(
    spec: &EpisodeSpec,
    scene: &InsertScene,
    model: &LoadedModel,
) -> anyhow::Result<InsertSummary> {
    let task = believed_task(&scene.shelf, &Workcell::of(copre_sim::RobotKind::Arx));
    run_task(spec, scene, model, &task)
}

/// As [`run`], with the robot believing `task` instead of [`believed_task`]'s (another gap
/// prior, another compliant entry).
///
/// # Errors
/// As [`run`].
pub fn run_task(
    spec: &EpisodeSpec,
    scene: &InsertScene,
    model: &LoadedModel,
    task: &InsertTask,
) -> anyhow::Result<InsertSummary> {
    let shelf = &scene.shelf;
    let scene_name = if scene.with_books { "books" } else { "free" };
    let mut prepared = prepare(
        spec,
        &task.start_tip(),
        "copre_insert_book",
        "insert-book",
        scene_name,
        model,
    )?;
    let mut books = Vec::new();
    if let Some(world) = prepared.arm.world_mut()
        && scene.with_books
    {
        let (ids, drawn) = add_shelf(world, shelf)?;
        books = ids;
        for d in drawn {
            prepared.recorder.draw(d);
        }
    }
    prepared.grasp(
        Grasp {
            object: shelf.held_object(),
            shape: shelf.held_shape(),
            tip_from_object: shelf.tip_from_held,
        },
        DrawnHeld {
            shape: ObjectShape::Box {
                half_extents_m: shelf.held_half_extents_m,
            },
            tip_from_held: shelf.tip_from_held,
            released_name: "inserted_book".into(),
        },
    )?;
    let Prepared {
        mut arm,
        mut recorder,
        setup,
        q_start,
    } = prepared;
    let settings = spec.loop_settings(!scene.with_books);
    let detector = model.detector(&setup.chain, arm.nominal_period_secs())?;
    let report = run_insert(
        arm.as_mut(),
        &mut recorder,
        &setup,
        &q_start,
        detector,
        task,
        &settings,
    )?;
    recorder.finish()?;
    Ok(evaluate(spec, model, arm.world(), shelf, &books, report))
}

/// The summary of an episode from the robot's `report` and, in simulation, the world's truth.
fn evaluate(
    spec: &EpisodeSpec,
    model: &LoadedModel,
    world: Option<&ArmWorld>,
    shelf: &ShelfScene,
    books: &[ObjectId],
    report: EpisodeReport,
) -> InsertSummary {
    let mut s = InsertSummary {
        detector: model.choice(),
        arm: spec.arm.name(),
        seed: spec.seed,
        inserted: report.released,
        success: report.done() && report.released,
        gap_offset_m: shelf.gap_y_m - shelf.believed_gap_y_m,
        books_max_tilt_deg: None,
        peak_contact_force_n: None,
        first_true_contact_secs: None,
        report,
    };
    let Some(world) = world else {
        return s;
    };
    let truth = world.truth();
    let tilt = books
        .iter()
        .filter_map(|&id| truth.max_tilt_rad(id))
        .fold(0.0, f64::max);
    s.books_max_tilt_deg = Some(tilt.to_degrees());
    s.peak_contact_force_n = Some(truth.peak_contact_force_n);
    s.first_true_contact_secs = truth.first_contact_secs;
    let at_depth = truth
        .released
        .and_then(|id| world.world_from_object(id).ok())
        .is_some_and(|p| {
            p.translation.x + shelf.held_half_extents_m[0]
                >= shelf.front_x_m + shelf.insert_depth_m - DEPTH_TOLERANCE_M
        });
    s.inserted = s.report.released && at_depth;
    s.success = s.report.done() && s.inserted && tilt < UPRIGHT_RAD;
    s
}
