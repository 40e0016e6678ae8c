//! Contact-guided insertion: push a held book into a gap between standing books whose position
//! the robot knows only to within about a centimetre.
//!
//! One attempt: a free transfer to the pre-insertion pose (the book's front
//! [`InsertTask::pre_insert_m`] before the spines, at the candidate's lateral offset), a settle,
//! a small guarded correction that puts the *measured* tool pose on the candidate's line (the
//! gearboxes' friction leaves a soft position loop millimetres short of its command), then the
//! guarded push along +x to depth. A confirmed contact stops the arm; it retreats along the path
//! it came, the belief takes the contact and the contact-free path, and the planner ranks the
//! remaining lateral offsets. A push that ends short of its depth by the measured tool pose (the
//! book jammed against a spine, no detector to say so) aborts the task.

use copre_belief::{BeliefConfig, BeliefGrid, GridConfig};
use copre_detector::StreamingDetector;
use copre_planner::candidates::{InsertionConfig, insertion_poses};
use copre_planner::primitives::PrimitiveConfig;
use copre_planner::rank::RankConfig;
use copre_planner::{
    Candidate, Event, MotionPrimitive, OffsetBelief, RetryMachine, State, TaskKind,
};
use copre_robot::Arm;
use copre_robot::math::{Isometry3, UnitQuaternion, Vector3};
use rand::{Rng as _, SeedableRng as _};
use rand_chacha::ChaCha8Rng;

use crate::attempts::{Attempts, on_motion};
use crate::episode::{ArmSetup, ContactStop, Episode, Outcome};
use crate::held::HeldObject;
use crate::observer::{LoopEvent, Observer};
use crate::report::{EpisodeReport, LoopSettings, close_episode, retry_machine, start_and_warm_up};
use crate::{Error, Result};

/// What the robot believes about the insertion: where the gap is, where the spines are, what it
/// holds and how it moves. Nothing about where the gap really is.
#[derive(Clone, Debug, PartialEq)]
pub struct InsertTask {
    /// Where the gap's centre is believed to be, world y, m.
    pub believed_gap_y_m: f64,
    /// x of the standing books' front faces (their spines), m.
    pub front_x_m: f64,
    /// How far past the spines the held book's front must go, m.
    pub insert_depth_m: f64,
    /// Height of the table top, world z, m.
    pub table_top_z_m: f64,
    /// Height of the held book's bottom above the table while inserting, m.
    pub clearance_m: f64,
    /// The held book (x along the insertion, y its thickness, z up).
    pub held: HeldObject,
    /// Orientation of the tool while inserting (the fingers pointing down).
    pub tool_rotation: UnitQuaternion,
    /// Where each insertion starts: the held book's front this far before the spines, m.
    pub pre_insert_m: f64,
    /// The lateral offsets tried, m (the first is tried first).
    pub lateral_offsets_m: Vec<f64>,
    /// Speeds of the motions (transfer, insert, retreat, depart), m/s; the retreat's distance.
    pub primitives: PrimitiveConfig,
    /// How long the arm settles at the pre-insertion pose before it reads where its tool is, s.
    pub settle_secs: f64,
    /// Largest position correction applied from the measured tool pose, m (a larger error is
    /// left as it is: something other than friction is wrong).
    pub max_correction_m: f64,
    /// Speed of the correcting move, m/s.
    pub correct_speed_m_s: f64,
    /// A push that ends more than this short of its depth has jammed, m.
    pub depth_tolerance_m: f64,
    /// How high the tool lifts after the release, m.
    pub depart_m: f64,
    /// How a push goes on through a light contact at the row's entrance (none: every confirmed
    /// contact stops the push).
    pub entry: Option<CompliantEntry>,
    /// What the robot believes of the gap besides its centre (none: the occupancy grid ranks
    /// the retries).
    pub gap: Option<GapPrior>,
}

/// What the robot believes of the gap besides where its centre is: with it the retries are
/// ranked by a [`copre_planner::OffsetBelief`] over the gap's offset (the row has one gap, so a
/// blocked push makes its neighbours likelier), not by the grid's independent cells.
#[derive(Clone, Debug, PartialEq)]
pub struct GapPrior {
    /// The gap's believed width, m (wider than the held book).
    pub width_m: f64,
    /// How far the gap's centre may be from where it is believed, m.
    pub half_range_m: f64,
    /// The probability that a push that fits is blocked anyway, in (0, 1).
    pub blocked_when_fitting: f64,
}

impl GapPrior {
    /// The belief over the gap's offset before any push, for a held book of half thickness
    /// `half_thickness_m`.
    fn belief(&self, half_thickness_m: f64) -> Result<OffsetBelief> {
        let fit_m = 0.5 * self.width_m - half_thickness_m;
        if !(fit_m.is_finite() && fit_m > 0.0) {
            return Err(Error::InvalidTask {
                field: "gap.width_m",
                problem: format!(
                    "is {} m, expected more than the held book's thickness {} m",
                    self.width_m,
                    2.0 * half_thickness_m
                ),
            });
        }
        Ok(OffsetBelief::uniform(
            self.half_range_m,
            fit_m,
            self.blocked_when_fitting,
        )?)
    }
}

/// A compliant entry: a contact confirmed while the held book's front is at the row's entrance
/// may be a near-fit's graze, the book rubbing a neighbour's corner and sliding in, or a jam
/// against a spine. The push goes on in short probes, each kept only while the *measured* book
/// advances by at least `min_progress` of what was commanded (a blocked book stops advancing, a
/// grazing one, pressed a little harder, slides in) and the detector's normalised score stays
/// under `score_cap`; the probe that fails is the contact that stops the attempt, and the arm
/// backs off to where that probe began. A blocked probe presses at most its length into the
/// position loop's stiffness.
#[derive(Clone, Debug, PartialEq)]
pub struct CompliantEntry {
    /// A contact confirmed with the book's measured front within this distance of the spines
    /// (before or past them) is felt through, m; anywhere else it stops the push.
    pub entry_window_m: f64,
    /// Length of each probe, m.
    pub probe_m: f64,
    /// Least fraction of a probe's commanded advance the measured book must make, in (0, 1].
    pub min_progress: f64,
    /// A normalised score (score / γ) at or above this stops the push at once, > 1.
    pub score_cap: f64,
    /// Where a blocked probe searches sideways before the attempt gives up, m across the row
    /// (world y) from the blocked line, in the order tried (empty: no search). The book backs
    /// off by `side_backoff_m`, moves across, comes back and probes again; the first side step
    /// whose probe advances carries the push on from there.
    pub side_steps_m: Vec<f64>,
    /// How far the book backs off along the push before a side step, m.
    pub side_backoff_m: f64,
}

impl CompliantEntry {
    fn check(&self) -> Result<()> {
        let bad = |field, problem: String| Err(Error::InvalidTask { field, problem });
        if !(self.entry_window_m.is_finite() && self.entry_window_m >= 0.0) {
            return bad(
                "entry.entry_window_m",
                format!("is {}, expected a finite value ≥ 0", self.entry_window_m),
            );
        }
        if !(self.probe_m.is_finite() && self.probe_m > 0.0) {
            return bad(
                "entry.probe_m",
                format!("is {}, expected a finite value > 0", self.probe_m),
            );
        }
        if !(self.min_progress > 0.0 && self.min_progress <= 1.0) {
            return bad(
                "entry.min_progress",
                format!("is {}, expected a value in (0, 1]", self.min_progress),
            );
        }
        if !(self.score_cap.is_finite() && self.score_cap > 1.0) {
            return bad(
                "entry.score_cap",
                format!("is {}, expected a finite value > 1", self.score_cap),
            );
        }
        if let Some(v) = self
            .side_steps_m
            .iter()
            .find(|v| !(v.is_finite() && v.abs() < 0.05))
        {
            return bad(
                "entry.side_steps_m",
                format!("holds {v}, expected finite steps under 0.05 m"),
            );
        }
        if !(self.side_backoff_m.is_finite() && self.side_backoff_m > 0.0) {
            return bad(
                "entry.side_backoff_m",
                format!("is {}, expected a finite value > 0", self.side_backoff_m),
            );
        }
        Ok(())
    }
}

/// The slot frame of the planner's insertion candidates: x across the row (world +y, the
/// lateral offsets), z up, at the held book's fully inserted centre.
fn slot_rotation() -> UnitQuaternion {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_2)
}

impl InsertTask {
    /// The held book's centre height while inserting, world z, m.
    pub fn held_center_z_m(&self) -> f64 {
        self.table_top_z_m + self.clearance_m + self.held.half_extents_m[2]
    }

    /// The held book's centre, fully inserted into the gap where it is believed, world.
    pub fn believed_inserted_center_m(&self) -> Vector3 {
        Vector3::new(
            self.front_x_m + self.insert_depth_m - self.held.half_extents_m[0],
            self.believed_gap_y_m,
            self.held_center_z_m(),
        )
    }

    /// x of the held book's centre at the pre-insertion pose, m.
    fn pre_x_m(&self) -> f64 {
        self.front_x_m - self.pre_insert_m - self.held.half_extents_m[0]
    }

    /// Where the arm starts: 3 cm before the pre-insertion pose and 2 cm above it, in line with
    /// the believed gap.
    pub fn start_tip(&self) -> Isometry3 {
        let c = self.believed_inserted_center_m();
        self.held.tip_for(
            &self.tool_rotation,
            &Vector3::new(self.pre_x_m() - 0.03, c.y, c.z + 0.02),
        )
    }

    /// The held book's pose at candidate `c` with its centre at `x_m`.
    fn book_pose(&self, c: &Candidate, x_m: f64) -> Isometry3 {
        let w = c.world_from_target * slot_rotation().inverse();
        let mut t = w.translation.vector;
        t.x = x_m;
        Isometry3::from_parts(t.into(), w.rotation)
    }

    /// The tool pose with the held book at candidate `c`, its centre at `x_m`.
    fn tip_at(&self, c: &Candidate, x_m: f64) -> Isometry3 {
        let p = self.book_pose(c, x_m).translation.vector;
        self.held.tip_for(&self.tool_rotation, &p)
    }

    fn check(&self) -> Result<()> {
        for (field, v) in [
            ("believed_gap_y_m", self.believed_gap_y_m),
            ("front_x_m", self.front_x_m),
            ("insert_depth_m", self.insert_depth_m),
            ("table_top_z_m", self.table_top_z_m),
            ("clearance_m", self.clearance_m),
            ("pre_insert_m", self.pre_insert_m),
            ("settle_secs", self.settle_secs),
            ("max_correction_m", self.max_correction_m),
            ("correct_speed_m_s", self.correct_speed_m_s),
            ("depth_tolerance_m", self.depth_tolerance_m),
            ("depart_m", self.depart_m),
        ] {
            if !v.is_finite() {
                return Err(Error::InvalidTask {
                    field,
                    problem: format!("is {v}, expected a finite value"),
                });
            }
        }
        if self.lateral_offsets_m.is_empty() {
            return Err(Error::InvalidTask {
                field: "lateral_offsets_m",
                problem: "is empty, expected at least one offset".into(),
            });
        }
        self.held.check()?;
        self.primitives.validate()?;
        if let Some(e) = &self.entry {
            e.check()?;
        }
        Ok(())
    }

    /// The belief's region: the shelf's front around the believed gap, 5 mm cells.
    fn belief(&self) -> Result<BeliefGrid> {
        let c = self.believed_inserted_center_m();
        let hx = self.held.half_extents_m[0];
        let top = self.table_top_z_m;
        Ok(BeliefGrid::new(BeliefConfig {
            grid: GridConfig {
                min_corner_m: [self.pre_x_m() - hx - 0.02, c.y - 0.06, top],
                max_corner_m: [self.front_x_m + 0.06, c.y + 0.06, top + 0.12],
                resolution_m: 0.005,
                ..GridConfig::default()
            },
            ..BeliefConfig::default()
        })?)
    }
}

/// Runs one insertion episode on `arm`, resting at `q_start_rad`, with `detector` (none: the arm
/// never stops for a contact), told to `observer`. The arm must hold the book.
///
/// # Errors
/// A failure of the arm, the detector, the motion, the belief, the planner or the observer (not
/// a failed task: that is the report's final state).
pub fn run_insert<A: Arm + ?Sized, O: Observer<A> + ?Sized>(
    arm: &mut A,
    observer: &mut O,
    setup: &ArmSetup,
    q_start_rad: &[f64],
    detector: Option<StreamingDetector>,
    task: &InsertTask,
    settings: &LoopSettings,
) -> Result<EpisodeReport> {
    task.check()?;
    let mut stop_rng = ChaCha8Rng::seed_from_u64(settings.rehearsal_seed ^ 0x5709_0000_0000_0002);
    let mut ep = Episode::new(arm, observer, setup, q_start_rad, detector)?;
    let believed = task.believed_inserted_center_m();
    let pre_x = task.pre_x_m();
    let world_from_slot = Isometry3::from_parts(believed.into(), slot_rotation());
    let candidates = insertion_poses(
        &world_from_slot,
        &InsertionConfig {
            lateral_offsets_m: task.lateral_offsets_m.clone(),
            yaws_rad: vec![0.0],
        },
    )?;
    let approach_of = |c: &Candidate| {
        copre_belief::densify_path(
            &[task.book_pose(c, pre_x), task.book_pose(c, believed.x)],
            0.003,
            0.03,
        )
    };
    let mut machine = retry_machine(TaskKind::Insert, settings)?;
    let start_tip = task.start_tip();
    start_and_warm_up(
        &mut ep,
        &start_tip,
        "start: holding the book, detector warming up",
    )?;
    // Failures count only for offsets within 3 mm: the belief carries the rest.
    let rank_config = RankConfig {
        failure_length_m: 0.003,
        ..RankConfig::default()
    };
    let mut att = Attempts::first(
        task.belief()?,
        &task.held,
        candidates,
        rank_config,
        task.primitives.clone(),
        0.01,
        start_tip,
        "lateral_offsets_m",
    )?;
    att.offset_belief = task
        .gap
        .as_ref()
        .map(|g| g.belief(task.held.half_extents_m[1]))
        .transpose()?;
    // The commanded offset that brings the measured tool onto the candidate's line.
    let mut correction = Vector3::zeros();
    let ranked = att.rank(&approach_of)?;
    ep.event(&LoopEvent::Candidates(&ranked))?;
    let mut released = false;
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
                let (outcome, c) = approach(&mut ep, &mut att, task, pre_x)?;
                correction = c;
                on_motion(outcome, &mut att, &mut machine, Event::ApproachDone)?;
            }
            State::Insert => {
                let aim = task.tip_at(&att.current, believed.x);
                let goal = Isometry3::from_parts(
                    (aim.translation.vector + correction).into(),
                    aim.rotation,
                );
                let push = MotionPrimitive::insert_from(&att.here, &goal, &task.primitives)?
                    .path_from(&att.here);
                // Rehearsals stop their first pushes at a seeded point.
                let planned = settings
                    .rehearse(machine.attempts())
                    .then(|| stop_rng.random_range(0.3..0.95) * push.duration_secs());
                let first = ep.run_until(&push, true, planned)?;
                let (outcome, goal) = match (&task.entry, first) {
                    (Some(entry), Outcome::Contact(stop)) if planned.is_none() => {
                        feel_through(&mut ep, task, entry, stop, &goal)?
                    }
                    (_, other) => (other, goal),
                };
                match outcome {
                    Outcome::Completed => {
                        att.traversed.push(goal);
                        att.here = goal;
                        released = finish_push(&mut ep, &mut machine, task, &goal)?;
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

/// The transfer to the pre-insertion pose, the settle, and the guarded correction from the
/// measured tool pose. Returns how the motions ended and the correction applied.
fn approach<A: Arm + ?Sized, O: Observer<A> + ?Sized>(
    ep: &mut Episode<'_, A, O>,
    att: &mut Attempts,
    task: &InsertTask,
    pre_x: f64,
) -> Result<(Outcome, Vector3)> {
    let pre = task.tip_at(&att.current, pre_x);
    att.traversed.clear();
    let transfer = MotionPrimitive::transfer(&att.here, &pre, &task.primitives)?;
    let mut outcome = ep.run(&transfer.path_from(&att.here), true)?;
    let mut correction = Vector3::zeros();
    if matches!(outcome, Outcome::Completed) {
        att.traversed.extend([att.here, pre]);
        att.here = pre;
        // Settle, read where the tool is, and move the command by the error.
        ep.hold(&pre, task.settle_secs)?;
        let err = pre.translation.vector - ep.measured_tip().translation.vector;
        if err.norm() <= task.max_correction_m {
            correction = err;
        }
        let corrected =
            Isometry3::from_parts((pre.translation.vector + correction).into(), pre.rotation);
        let correct = MotionPrimitive::approach(&pre, &corrected, &task.primitives)?
            .at_speed(task.correct_speed_m_s)?;
        outcome = ep.run(&correct.path_from(&pre), true)?;
        if matches!(outcome, Outcome::Completed) {
            att.traversed.push(corrected);
            att.here = corrected;
        }
    }
    Ok((outcome, correction))
}

/// The x of the held book's front with the tool at `world_from_tip`, m.
fn book_front_x(task: &InsertTask, world_from_tip: &Isometry3) -> f64 {
    (world_from_tip * task.held.tip_from_object).translation.x + task.held.half_extents_m[0]
}

/// A push stopped by `stop`, confirmed on the way to `goal`: goes on through it in probes when
/// the book is at the row's entrance (see [`CompliantEntry`]). Returns how the push ended: run
/// to its goal (possibly moved sideways by a side step: the goal reached is returned with it),
/// or the contact that stops the attempt (with the whole push's traversed poses).
fn feel_through<A: Arm + ?Sized, O: Observer<A> + ?Sized>(
    ep: &mut Episode<'_, A, O>,
    task: &InsertTask,
    entry: &CompliantEntry,
    stop: ContactStop,
    goal: &Isometry3,
) -> Result<(Outcome, Isometry3)> {
    let front = book_front_x(task, &stop.world_from_tip_measured);
    if (front - task.front_x_m).abs() > entry.entry_window_m {
        return Ok((Outcome::Contact(stop), *goal));
    }
    ep.note(&format!(
        "contact at the row's entrance ({:+.1} mm from the spines): pushing on while the book \
         advances",
        1e3 * (front - task.front_x_m)
    ))?;
    let mut goal = *goal;
    let mut here = stop.world_from_tip_cmd;
    let mut traversed = stop.traversed.clone();
    let mut side_searched = false;
    loop {
        let to_goal = goal.translation.vector - here.translation.vector;
        let left = to_goal.norm();
        if left < 1e-6 {
            return Ok((Outcome::Completed, goal));
        }
        let to = Isometry3::from_parts(
            (here.translation.vector + to_goal * (left.min(entry.probe_m) / left)).into(),
            goal.rotation,
        );
        match probe(ep, task, entry, &here, &to)? {
            Probe::Advanced => {
                traversed.push(to);
                here = to;
            }
            Probe::Blocked if !side_searched && !entry.side_steps_m.is_empty() => {
                side_searched = true;
                if let Some(shift) = side_search(ep, task, entry, &here, &to)? {
                    let moved = |p: &Isometry3| {
                        Isometry3::from_parts((p.translation.vector + shift).into(), p.rotation)
                    };
                    // The way the book went: back off, across, forward (a retreat follows it).
                    let back = Isometry3::from_parts(
                        (here.translation.vector - Vector3::x() * entry.side_backoff_m).into(),
                        here.rotation,
                    );
                    traversed.extend([back, moved(&back), moved(&to)]);
                    here = moved(&to);
                    goal = moved(&goal);
                    continue;
                }
                return Ok((blocked_stop(ep, here, traversed, stop), goal));
            }
            Probe::Blocked => {
                back_off(ep, task, &to, &here)?;
                return Ok((blocked_stop(ep, here, traversed, stop), goal));
            }
            Probe::Stopped(out) => match *out {
                Outcome::Contact(mut s) => {
                    ep.note("the contact grew past the light-contact cap")?;
                    traversed.append(&mut s.traversed);
                    s.traversed = traversed;
                    s.f_hat_n = s.f_hat_n.or(stop.f_hat_n);
                    return Ok((Outcome::Contact(s), goal));
                }
                other => return Ok((other, goal)),
            },
        }
    }
}

/// How one probe of the compliant entry ended.
enum Probe {
    /// The measured book advanced enough; the arm is at the probe's end.
    Advanced,
    /// The probe ran to its end but the measured book did not advance; the arm presses there.
    Blocked,
    /// The score passed the cap or the detector faulted (boxed: a contact's stop carries its
    /// traversed path).
    Stopped(Box<Outcome>),
}

/// One probe from `from` to `to` at the insertion speed, judged by the measured book's advance.
fn probe<A: Arm + ?Sized, O: Observer<A> + ?Sized>(
    ep: &mut Episode<'_, A, O>,
    task: &InsertTask,
    entry: &CompliantEntry,
    from: &Isometry3,
    to: &Isometry3,
) -> Result<Probe> {
    let step = (to.translation.vector - from.translation.vector).x;
    let motion = MotionPrimitive::approach(from, to, &task.primitives)?
        .at_speed(task.primitives.insert_speed_m_s)?;
    let before = book_front_x(task, &ep.measured_tip());
    let out = ep.run_capped(&motion.path_from(from), entry.score_cap)?;
    let advance = book_front_x(task, &ep.measured_tip()) - before;
    Ok(match out {
        Outcome::Completed if advance < entry.min_progress * step => {
            ep.note(&format!(
                "the book advanced {:.1} mm of {:.1} mm: blocked",
                1e3 * advance,
                1e3 * step
            ))?;
            Probe::Blocked
        }
        Outcome::Completed => Probe::Advanced,
        other => Probe::Stopped(Box::new(other)),
    })
}

/// Moves the book back from `from` to `to` at the insertion speed, unwatched (the arm stops
/// pressing on what held it up).
fn back_off<A: Arm + ?Sized, O: Observer<A> + ?Sized>(
    ep: &mut Episode<'_, A, O>,
    task: &InsertTask,
    from: &Isometry3,
    to: &Isometry3,
) -> Result<()> {
    let back = MotionPrimitive::approach(from, to, &task.primitives)?
        .at_speed(task.primitives.insert_speed_m_s)?;
    ep.run(&back.path_from(from), false)?;
    Ok(())
}

/// The contact that stops an attempt after a blocked probe: the arm rests at `here` (where the
/// probe began), with the push's `traversed` poses and the first confirmed contact's f̂.
fn blocked_stop<A: Arm + ?Sized, O: Observer<A> + ?Sized>(
    ep: &mut Episode<'_, A, O>,
    here: Isometry3,
    traversed: Vec<Isometry3>,
    stop: ContactStop,
) -> Outcome {
    Outcome::Contact(ContactStop {
        t_secs: ep.t_secs(),
        world_from_tip_cmd: here,
        world_from_tip_measured: ep.measured_tip(),
        traversed,
        ..stop
    })
}

/// After a probe from `here` to `to` was blocked: backs off, and for each side step (in the
/// listed order) moves across, comes back level with `here` and probes again. Returns the shift
/// (world) of the first side step whose probe advanced, with the arm at the end of that probe;
/// or none, with the arm back at `here`.
fn side_search<A: Arm + ?Sized, O: Observer<A> + ?Sized>(
    ep: &mut Episode<'_, A, O>,
    task: &InsertTask,
    entry: &CompliantEntry,
    here: &Isometry3,
    to: &Isometry3,
) -> Result<Option<Vector3>> {
    let at = |p: &Isometry3, dx: f64, dy: f64| {
        Isometry3::from_parts(
            (p.translation.vector + Vector3::new(dx, dy, 0.0)).into(),
            p.rotation,
        )
    };
    let back = at(here, -entry.side_backoff_m, 0.0);
    back_off(ep, task, to, &back)?;
    let mut from = back;
    for &dy in &entry.side_steps_m {
        ep.note(&format!(
            "blocked: searching {:+.1} mm across the row",
            1e3 * dy
        ))?;
        let beside = at(&back, 0.0, dy);
        back_off(ep, task, &from, &beside)?;
        let level = at(here, 0.0, dy);
        let forward = MotionPrimitive::approach(&beside, &level, &task.primitives)?
            .at_speed(task.primitives.insert_speed_m_s)?;
        let out = ep.run_capped(&forward.path_from(&beside), entry.score_cap)?;
        if matches!(out, Outcome::Completed) {
            let ahead = at(to, 0.0, dy);
            match probe(ep, task, entry, &level, &ahead)? {
                Probe::Advanced => {
                    ep.note(&format!("the book advances {:+.1} mm across", 1e3 * dy))?;
                    return Ok(Some(Vector3::new(0.0, dy, 0.0)));
                }
                Probe::Blocked => back_off(ep, task, &ahead, &beside)?,
                Probe::Stopped(_) => back_off(ep, task, &level, &beside)?,
            }
        } else {
            back_off(ep, task, &level, &beside)?;
        }
        from = beside;
    }
    back_off(ep, task, &from, here)?;
    Ok(None)
}

/// After a push that ran to its end: check the depth by the measured tool pose; release and lift
/// away, or abort as jammed. Returns whether the book was released.
fn finish_push<A: Arm + ?Sized, O: Observer<A> + ?Sized>(
    ep: &mut Episode<'_, A, O>,
    machine: &mut RetryMachine,
    task: &InsertTask,
    goal: &Isometry3,
) -> Result<bool> {
    ep.hold(goal, 0.3)?;
    let front_x = book_front_x(task, &ep.measured_tip());
    let want = task.front_x_m + task.insert_depth_m;
    if front_x < want - task.depth_tolerance_m {
        ep.note(&format!(
            "jammed: the book's front at {:.1} mm of {:.1} mm past the spines (measured)",
            1e3 * (front_x - task.front_x_m),
            1e3 * task.insert_depth_m
        ))?;
        machine.on_event(Event::Abort("the book jammed short of its depth".into()))?;
        return Ok(false);
    }
    ep.release()?;
    ep.note("inserted to depth, released the book")?;
    let up = Isometry3::translation(0.0, 0.0, task.depart_m) * goal;
    let lift = MotionPrimitive::depart(goal, &up, &task.primitives)?;
    ep.run(&lift.path_from(goal), false)?;
    ep.hold(&up, 0.5)?;
    machine.on_event(Event::TaskDone)?;
    Ok(true)
}
