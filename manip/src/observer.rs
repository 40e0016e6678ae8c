//! What the loop tells whoever watches it (a recording, a display, an evaluator): every tick and
//! every event, with the arm, so that an observer that knows the arm's concrete type (a
//! simulator) can look at what only it has. The loop never reads anything back.

use copre_belief::BeliefGrid;
use copre_detector::DetectorOutput;
use copre_planner::RankedCandidate;
use copre_robot::math::{Isometry3, Vector3};
use copre_robot::{JointCommand, Sample};

use crate::episode::ContactStop;

/// The error an observer may return: the loop stops with [`crate::Error::Observer`].
pub type ObserverError = Box<dyn std::error::Error + Send + Sync>;

/// One user-loop tick.
#[derive(Clone, Copy, Debug)]
pub struct Tick<'t> {
    /// The sample read (the state, with the command in force when it was measured).
    pub sample: &'t Sample,
    /// The detector's output for it (`None` without a detector).
    pub output: Option<&'t DetectorOutput>,
    /// The command sent after it.
    pub command: &'t JointCommand,
    /// The tool pose of the measured joints through the nominal model (base frame).
    pub world_from_tip_measured: &'t Isometry3,
}

/// Something the loop did or decided.
#[derive(Clone, Copy, Debug)]
pub enum LoopEvent<'e> {
    /// A line of the episode's log.
    Note(&'e str),
    /// A confirmed contact stopped the arm; `point_m` is where the loop places it (world).
    Contact {
        /// The stop.
        stop: &'e ContactStop,
        /// The contact's estimated point, world, m.
        point_m: Vector3,
    },
    /// The belief after an update.
    Belief(&'e BeliefGrid),
    /// The remaining candidates, best first, after a (re)ranking.
    Candidates(&'e [RankedCandidate]),
    /// The gripper was told to let go.
    Released,
}

/// Watches a loop on an arm of type `A`.
pub trait Observer<A: ?Sized> {
    /// Called after each tick's command was sent.
    ///
    /// # Errors
    /// Whatever the observer cannot do; the loop stops.
    fn on_tick(&mut self, arm: &A, tick: &Tick<'_>) -> Result<(), ObserverError>;

    /// Called for each event, at the arm's time `t_secs`.
    ///
    /// # Errors
    /// Whatever the observer cannot do; the loop stops.
    fn on_event(
        &mut self,
        arm: &A,
        t_secs: f64,
        event: &LoopEvent<'_>,
    ) -> Result<(), ObserverError>;
}

/// An observer that watches nothing.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoObserver;

impl<A: ?Sized> Observer<A> for NoObserver {
    fn on_tick(&mut self, _: &A, _: &Tick<'_>) -> Result<(), ObserverError> {
        Ok(())
    }

    fn on_event(&mut self, _: &A, _: f64, _: &LoopEvent<'_>) -> Result<(), ObserverError> {
        Ok(())
    }
}
