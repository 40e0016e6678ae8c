//! `copre insert-book`: push a held book into a gap between standing books whose position the
//! robot knows only to within about a centimetre, with the contact detector in the loop.
//!
//! One attempt: move (minimum jerk) to the pre-insert pose, the held book's front 3 cm before
//! the spines at the candidate's lateral position, then push along +x at 2 cm/s until its front
//! is [`ShelfScene::insert_depth_m`] past the spines. A confirmed contact stops the arm (hold
//! 0.3 s); it retreats along the path it came, the belief takes the contact (obstruction raised
//! ahead of the book) and the contact-free part of the path, and the planner ranks the remaining
//! lateral offsets by the belief, their distance from the believed gap and the failures so far.
//! An insertion that ends short of its depth (the book jammed against a spine, no detector to
//! say so) fails the task. Success: the book inserted to depth and released, every standing
//! book still upright (tilt under 10°).

use anyhow::Context as _;
use copre_belief::{BeliefConfig, BeliefGrid, GridConfig, RigidGeometry};
use copre_planner::candidates::{InsertionConfig, insertion_poses};
use copre_planner::primitives::PrimitiveConfig;
use copre_planner::rank::RankConfig;
use copre_planner::{Candidate, Event, RetryMachine, RetryPolicy, State, TaskKind};
use copre_robot::math::{Isometry3, UnitQuaternion, Vector3};
use copre_sim::RobotKind;
use copre_sim::cup::tilt_rad;
use copre_sim::shelf::ShelfScene;
use copre_sim::workcell::Workcell;
use copre_viz::ObjectShape;
use rand::{Rng as _, SeedableRng as _};
use rand_chacha::ChaCha8Rng;

use super::attempts::Attempts;
use super::detector::{DetectorChoice, LoadedModel};
use super::exec::{Episode, EpisodeStart, Outcome, Watched};
use super::place::Outputs;
use super::trials::TaskSummary;

/// Speeds of the demo, m/s.
const TRANSFER_SPEED_M_S: f64 = 0.05;
const INSERT_SPEED_M_S: f64 = 0.01;
const RETREAT_SPEED_M_S: f64 = 0.03;
/// Where each insertion starts: the held book's front this far before the spines, m.
const PRE_INSERT_M: f64 = 0.03;
/// How long the arm settles at the pre-insertion pose before it reads where its tip is, s.
const SETTLE_SECS: f64 = 0.3;
/// Largest position correction applied from the measured tip, m (a larger error is left as it
/// is: something other than friction is wrong).
const MAX_CORRECTION_M: f64 = 0.015;
/// Speed of the correcting move, m/s.
const CORRECT_SPEED_M_S: f64 = 0.01;
/// An insertion that ends more than this short of its depth has jammed, m.
const DEPTH_TOLERANCE_M: f64 = 0.005;
/// A standing book tilted more than this fails the task, rad.
const UPRIGHT_RAD: f64 = 10.0 * std::f64::consts::PI / 180.0;

/// What one insertion episode runs.
#[derive(Clone, Debug, PartialEq)]
pub struct InsertSetup {
    /// The shelf.
    pub shelf: ShelfScene,
    /// Whether the standing books are there; without them the episode is contact-free and
    /// `planned_stops` attempts stop on their way in as if a contact had been confirmed.
    pub with_books: bool,
    /// Attempts (without the books) that stop at a seeded point.
    pub planned_stops: usize,
    /// The scene's seed.
    pub seed: u64,
    /// The simulated robot instance's seed.
    pub instance_seed: u64,
    /// Attempts allowed.
    pub max_attempts: usize,
}

/// What one insertion episode did.
#[derive(Clone, Debug, PartialEq)]
pub struct InsertSummary {
    /// The detector.
    pub detector: DetectorChoice,
    /// The scene's seed.
    pub seed: u64,
    /// Attempts started.
    pub attempts: usize,
    /// Contacts the detector confirmed.
    pub contacts: usize,
    /// The book reached its depth and was released.
    pub inserted: bool,
    /// The task succeeded (inserted, every standing book upright).
    pub success: bool,
    /// Where the gap really was, relative to where the robot believed it, m.
    pub gap_offset_m: f64,
    /// The lateral offset of the insertion that succeeded, m.
    pub inserted_offset_m: Option<f64>,
    /// The largest tilt of any standing book, degrees.
    pub books_max_tilt_deg: f64,
    /// The largest contact force on the arm (engine truth), N.
    pub peak_contact_force_n: f64,
    /// When the held book first touched anything (engine truth), s.
    pub first_true_contact_secs: Option<f64>,
    /// When the detector first confirmed a contact, s.
    pub first_detection_secs: Option<f64>,
    /// How the retry machine ended.
    pub outcome: String,
    /// Simulated time, s.
    pub sim_secs: f64,
}

impl TaskSummary for InsertSummary {
    fn success(&self) -> bool {
        self.success
    }

    fn harmed(&self) -> bool {
        self.books_max_tilt_deg >= UPRIGHT_RAD.to_degrees()
    }

    fn attempts(&self) -> usize {
        self.attempts
    }

    fn peak_contact_force_n(&self) -> f64 {
        self.peak_contact_force_n
    }

    fn line(&self) -> String {
        format!(
            "seed {} {}: success {} attempts {} contacts {} gap offset {:+.1} mm peak force {:.2} N",
            self.seed,
            self.detector.name(),
            self.success,
            self.attempts,
            self.contacts,
            1e3 * self.gap_offset_m,
            self.peak_contact_force_n
        )
    }
}

impl InsertSummary {
    /// The summary as printed, one `key: value` per line (same seed → same text).
    pub fn text(&self) -> String {
        let opt = |v: Option<f64>, unit: &str, scale: f64| match v {
            Some(x) => format!("{:.3} {unit}", x * scale),
            None => "-".to_owned(),
        };
        format!(
            "detector: {}\nseed: {}\nattempts: {}\ncontacts: {}\ninserted: {}\nsuccess: {}\n\
             gap offset: {:.1} mm\ninserted at offset: {}\nbooks tilt: {:.2} deg\n\
             peak contact force: {:.2} N\nfirst true contact: {}\nfirst detection: {}\n\
             outcome: {}\nsimulated time: {:.3} s\n",
            self.detector.name(),
            self.seed,
            self.attempts,
            self.contacts,
            self.inserted,
            self.success,
            1e3 * self.gap_offset_m,
            opt(self.inserted_offset_m, "mm", 1e3),
            self.books_max_tilt_deg,
            self.peak_contact_force_n,
            opt(self.first_true_contact_secs, "s", 1.0),
            opt(self.first_detection_secs, "s", 1.0),
            self.outcome,
            self.sim_secs,
        )
    }
}

/// The slot frame of the planner's insertion candidates: x across the row (world +y, the
/// lateral offsets), z up, at the held book's fully inserted centre.
fn slot_rotation() -> UnitQuaternion {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_2)
}

/// Runs one insertion episode of `setup` with `model`'s detector.
///
/// # Errors
/// A simulator, detector, planner or output failure (not a failed task: that is the summary's
/// `success`).
pub fn run_insert(
    setup: &InsertSetup,
    model: &LoadedModel,
    outputs: &Outputs,
) -> anyhow::Result<InsertSummary> {
    let shelf = &setup.shelf;
    let seed = setup.seed;
    let mut stop_rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5709_0000_0000_0002);
    let robot = RobotKind::Arx;
    let cell = Workcell::of(robot);
    let rot = cell.push_rotation;
    let top = cell.table_top_z_m();
    let z = shelf.held_center_z_m(top);
    let hx = shelf.held_half_extents_m[0];
    let pre_x = shelf.front_x_m - PRE_INSERT_M - hx;
    let believed = shelf.inserted_center_m(top, shelf.believed_gap_y_m);
    let start_center = Vector3::new(pre_x - 0.03, believed.y, z + 0.02);
    let start_tip = shelf.tip_for_held(&rot, &start_center);
    let scene_name = if setup.with_books { "books" } else { "free" };
    let (mut ep, _, _) = Episode::start(
        &EpisodeStart {
            robot,
            instance_seed: setup.instance_seed,
            seed,
            world_from_tip: start_tip,
            app_id: "copre_insert_book",
            producer: format!(
                "copre insert-book --scene {scene_name} --seed {seed} --instance-seed {}",
                setup.instance_seed
            ),
            scene: scene_name,
        },
        model,
        outputs,
    )?;
    let mut books = Vec::new();
    if setup.with_books {
        for (o, p) in shelf.book_objects(top) {
            let id = ep.arm.add_object(&o, &p)?;
            books.push((id, p));
            ep.watched.push(Watched {
                id,
                name: o.name.clone(),
                shape: ObjectShape::Box {
                    half_extents_m: o.half_extents_m,
                },
                color: [90, 110, 170],
                max_tilt_rad: 0.0,
            });
        }
        for (o, p) in shelf.fixed_objects(top) {
            let id = ep.arm.add_fixed_object(&o, &p)?;
            ep.watched.push(Watched {
                id,
                name: o.name.replace(' ', "_"),
                shape: ObjectShape::Box {
                    half_extents_m: o.half_extents_m,
                },
                color: [150, 120, 90],
                max_tilt_rad: 0.0,
            });
        }
    }
    ep.arm
        .set_held_object(Some((shelf.held_shape(), shelf.tip_from_held)))?;
    let held_draw = ObjectShape::Box {
        half_extents_m: shelf.held_half_extents_m,
    };
    ep.held = Some((held_draw.clone(), shelf.tip_from_held));

    // The belief over the shelf's front, 5 mm cells, and the candidates.
    let belief = BeliefGrid::new(BeliefConfig {
        grid: GridConfig {
            min_corner_m: [pre_x - hx - 0.02, believed.y - 0.06, top],
            max_corner_m: [shelf.front_x_m + 0.06, believed.y + 0.06, top + 0.12],
            resolution_m: 0.005,
            ..GridConfig::default()
        },
        ..BeliefConfig::default()
    })?;
    let [bx, by, bz] = shelf.held_half_extents_m;
    let geometry = RigidGeometry::cuboid(&Vector3::new(bx, by, bz))?;
    let world_from_slot = Isometry3::from_parts(believed.into(), slot_rotation());
    let book_from_slot = slot_rotation().inverse();
    let candidates: Vec<Candidate> = insertion_poses(
        &world_from_slot,
        &InsertionConfig {
            lateral_offsets_m: vec![0.0, -0.006, 0.006, -0.012, 0.012],
            yaws_rad: vec![0.0],
        },
    )?;
    let book_pose = |c: &Candidate, x: f64| {
        let w = c.world_from_target * book_from_slot;
        let mut t = w.translation.vector;
        t.x = x;
        Isometry3::from_parts(t.into(), w.rotation)
    };
    let approach_of = |c: &Candidate| {
        copre_belief::densify_path(
            &[book_pose(c, pre_x), book_pose(c, believed.x)],
            0.003,
            0.03,
        )
    };
    let mut machine = RetryMachine::new(
        TaskKind::Insert,
        RetryPolicy {
            max_attempts: setup.max_attempts,
        },
    )?;

    ep.note("start: holding the book, detector warming up")?;
    ep.hold(&start_tip, 1.5)?;
    let current = candidates
        .iter()
        .find(|c| c.id == 0)
        .cloned()
        .context("no insertion candidate")?;
    let mut att = Attempts {
        belief,
        geometry,
        tip_from_held: shelf.tip_from_held,
        candidates,
        current,
        failures: Vec::new(),
        // Five offsets 6 mm apart cover a gap up to 15 mm off when the clearance is at least
        // 3.5 mm a side (a 22 mm gap for the 15 mm book). Failures count only for offsets within
        // 3 mm: the belief carries the rest.
        rank_config: RankConfig {
            failure_length_m: 0.003,
            ..RankConfig::default()
        },
        retreat: PrimitiveConfig {
            retreat_m: 0.05,
            retreat_speed_m_s: RETREAT_SPEED_M_S,
            ..PrimitiveConfig::default()
        },
        free_trim_m: 0.01,
        contact_reach_m: hx,
        traversed: Vec::new(),
        last_stop: None,
        here: start_tip,
    };
    let mut inserted_offset_m = None;
    // The commanded offset that brings the measured tip onto the candidate's line: the
    // gearboxes' friction leaves the L5's soft position loop millimetres short of a command.
    let mut correction = Vector3::zeros();
    let ranked = att.rank(&approach_of)?;
    ep.log_candidates(&ranked)?;
    let tip_at = |c: &Candidate, x: f64| {
        let p = book_pose(c, x).translation.vector;
        shelf.tip_for_held(&rot, &p)
    };
    loop {
        let state = machine.state().clone();
        match state {
            State::Approach => {
                let off = att.current.features.offset_in_goal_m.x;
                ep.note(&format!(
                    "attempt {}: lateral offset {:+.1} mm",
                    machine.attempts(),
                    1e3 * off
                ))?;
                let pre = tip_at(&att.current, pre_x);
                att.traversed.clear();
                let transfer = Episode::through(&att.here, &[pre], TRANSFER_SPEED_M_S);
                let mut outcome = ep.run(&transfer, true)?;
                if matches!(outcome, Outcome::Completed) {
                    att.traversed.extend([att.here, pre]);
                    att.here = pre;
                    // Settle, read where the tip is, and move the command by the error.
                    ep.hold(&pre, SETTLE_SECS)?;
                    let err = pre.translation.vector - ep.measured_tip().translation.vector;
                    correction = if err.norm() <= MAX_CORRECTION_M {
                        err
                    } else {
                        Vector3::zeros()
                    };
                    let corrected = Isometry3::from_parts(
                        (pre.translation.vector + correction).into(),
                        pre.rotation,
                    );
                    outcome = ep.run(&Episode::line(&pre, &corrected, CORRECT_SPEED_M_S), true)?;
                    if matches!(outcome, Outcome::Completed) {
                        att.traversed.push(corrected);
                        att.here = corrected;
                    }
                }
                match outcome {
                    Outcome::Completed => {
                        machine.on_event(Event::ApproachDone)?;
                    }
                    Outcome::Contact(s) => {
                        att.stopped(s);
                        machine.on_event(Event::Contact)?;
                    }
                }
            }
            State::Insert => {
                let aim = tip_at(&att.current, believed.x);
                let goal = Isometry3::from_parts(
                    (aim.translation.vector + correction).into(),
                    aim.rotation,
                );
                let push = Episode::line(&att.here, &goal, INSERT_SPEED_M_S);
                let planned = (!setup.with_books && machine.attempts() <= setup.planned_stops)
                    .then(|| stop_rng.random_range(0.3..0.95) * push.duration_secs());
                match ep.run_until(&push, true, planned)? {
                    Outcome::Completed => {
                        att.traversed.push(goal);
                        att.here = goal;
                        ep.hold(&goal, 0.3)?;
                        let reached = (ep.arm.world_from_tip() * shelf.tip_from_held)
                            .translation
                            .x
                            + hx;
                        let want = shelf.front_x_m + shelf.insert_depth_m;
                        if reached < want - DEPTH_TOLERANCE_M {
                            ep.note(&format!(
                                "jammed: the book's front at {:.1} mm of {:.1} mm",
                                1e3 * (reached - shelf.front_x_m),
                                1e3 * shelf.insert_depth_m
                            ))?;
                            machine.on_event(Event::Abort("jammed short of depth".into()))?;
                        } else {
                            // Release: the book becomes a dynamic box where it is held.
                            let world_from_book = ep.arm.world_from_tip() * shelf.tip_from_held;
                            ep.arm.set_held_object(None)?;
                            let id = ep.arm.add_object(&shelf.held_object(), &world_from_book)?;
                            ep.held = None;
                            ep.watched.push(Watched {
                                id,
                                name: "inserted_book".into(),
                                shape: held_draw.clone(),
                                color: [200, 140, 60],
                                max_tilt_rad: 0.0,
                            });
                            inserted_offset_m = Some(att.current.features.offset_in_goal_m.x);
                            ep.note("inserted to depth, released the book")?;
                            let up = Isometry3::translation(0.0, 0.0, 0.04) * goal;
                            ep.run(&Episode::through(&goal, &[up], 0.03), false)?;
                            att.here = up;
                            ep.hold(&up, 0.5)?;
                            machine.on_event(Event::TaskDone)?;
                        }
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
    let mut books_tilt: f64 = 0.0;
    for (id, _) in &books {
        let w = ep.watched.iter().find(|w| w.id == *id);
        let now = tilt_rad(&ep.arm.world_from_object(*id)?);
        books_tilt = books_tilt.max(now).max(w.map_or(0.0, |w| w.max_tilt_rad));
    }
    let inserted = inserted_offset_m.is_some();
    let success = matches!(machine.state(), State::Done(_)) && inserted && books_tilt < UPRIGHT_RAD;
    let summary = InsertSummary {
        detector: model.choice(),
        seed,
        attempts: machine.attempts(),
        contacts: machine.contacts(),
        inserted,
        success,
        gap_offset_m: shelf.gap_y_m - shelf.believed_gap_y_m,
        inserted_offset_m,
        books_max_tilt_deg: books_tilt.to_degrees(),
        peak_contact_force_n: ep.peak_contact_force_n,
        first_true_contact_secs: ep.first_true_contact_secs,
        first_detection_secs: ep.first_detection_secs,
        outcome: format!("{:?}", machine.state()),
        sim_secs: ep.t_secs(),
    };
    ep.note(&format!(
        "{}: {} attempt(s), peak contact force {:.1} N",
        if success { "success" } else { "failure" },
        summary.attempts,
        summary.peak_contact_force_n
    ))?;
    ep.finish()?;
    Ok(summary)
}
