//! What an episode reports from the robot's side (the retry machine's end, the detector's
//! statistics), the settings every task shares, and the start every task makes.

use copre_detector::FaultKind;
use copre_planner::{Event, MotionPrimitive, RetryMachine, RetryPolicy, State, TaskKind};
use copre_robot::Arm;
use copre_robot::math::Isometry3;

use crate::Result;
use crate::episode::{DetectorStats, Episode};
use crate::observer::Observer;

/// How long the arm holds still at the start while the detector fills its history, s (L + H
/// samples at 31 Hz take 0.74 s; the rest lets the arm settle).
pub const WARM_UP_SECS: f64 = 1.5;

/// Settings every task's loop takes.
#[derive(Clone, Debug, PartialEq)]
pub struct LoopSettings {
    /// Attempts allowed.
    pub max_attempts: usize,
    /// A contact-free rehearsal: this many first attempts stop at a seeded point of their
    /// guarded motion as if a contact had been confirmed, to record the stop, retreat and retry
    /// motions of the task for training and calibration (0: a real run).
    pub rehearsal_stops: usize,
    /// The seed of the rehearsal's stop points.
    pub rehearsal_seed: u64,
}

impl LoopSettings {
    /// A real run of at most `max_attempts` attempts.
    pub fn new(max_attempts: usize) -> Self {
        Self {
            max_attempts,
            rehearsal_stops: 0,
            rehearsal_seed: 0,
        }
    }

    /// Whether attempt `attempt` (1-based) stops at a planned point.
    pub fn rehearse(&self, attempt: usize) -> bool {
        attempt <= self.rehearsal_stops
    }
}

/// What the robot knows of how an episode went.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeReport {
    /// The retry machine's final state.
    pub final_state: State,
    /// Attempts started.
    pub attempts: usize,
    /// Contacts the detector confirmed.
    pub contacts: usize,
    /// Whether the gripper let go of the object at its goal.
    pub released: bool,
    /// What the detector did.
    pub detector: DetectorStats,
    /// The arm's clock at the end, s.
    pub end_secs: f64,
}

impl EpisodeReport {
    /// The report of `machine`'s end.
    pub fn new(
        machine: &RetryMachine,
        released: bool,
        detector: DetectorStats,
        end_secs: f64,
    ) -> Self {
        Self {
            final_state: machine.state().clone(),
            attempts: machine.attempts(),
            contacts: machine.contacts(),
            released,
            detector,
            end_secs,
        }
    }

    /// Whether the retry machine ended done.
    pub fn done(&self) -> bool {
        matches!(self.final_state, State::Done(_))
    }

    /// The episode's last log line.
    pub fn closing_line(&self) -> String {
        format!("the task is {}", self.final_state)
    }
}

/// Ends an episode: the report of `machine`'s end, and its last log line.
///
/// # Errors
/// The observer's failure.
pub fn close_episode<A: Arm + ?Sized, O: Observer<A> + ?Sized>(
    ep: &mut Episode<'_, A, O>,
    machine: &RetryMachine,
    released: bool,
) -> Result<EpisodeReport> {
    let report = EpisodeReport::new(machine, released, ep.stats().clone(), ep.t_secs());
    ep.note(&report.closing_line())?;
    Ok(report)
}

/// A retry machine for `task` bounded by `settings`' attempts.
///
/// # Errors
/// The planner's refusal of the policy (no attempts).
pub fn retry_machine(task: TaskKind, settings: &LoopSettings) -> Result<RetryMachine> {
    Ok(RetryMachine::new(
        task,
        RetryPolicy {
            max_attempts: settings.max_attempts,
        },
    )?)
}

/// The abort event for a detector fault.
pub fn fault_abort(kind: FaultKind) -> Event {
    Event::Abort(format!(
        "the detector could not use a sample ({kind}); the arm stopped, since it cannot feel \
         contact while the signal is bad"
    ))
}

/// The start every task makes: a note, a free move to `start_tip` if the arm is not there, and a
/// hold while the detector warms up.
///
/// # Errors
/// As [`Episode::run`].
pub fn start_and_warm_up<A: Arm + ?Sized, O: Observer<A> + ?Sized>(
    ep: &mut Episode<'_, A, O>,
    start_tip: &Isometry3,
    note: &str,
) -> Result<()> {
    ep.note(note)?;
    let here = ep.measured_tip();
    let off_m = (here.translation.vector - start_tip.translation.vector).norm();
    if off_m > 1e-3 || here.rotation.angle_to(&start_tip.rotation) > 1e-2 {
        let config = copre_planner::primitives::PrimitiveConfig::default();
        let to_start = MotionPrimitive::transfer(&here, start_tip, &config)?;
        ep.run(&to_start.path_from(&here), false)?;
    }
    ep.hold(start_tip, WARM_UP_SECS)
}
