//! The part of the retry loop both tasks share: after a confirmed contact, hold, retreat along
//! the traversed path, feed the attempt's contact and its free path into the belief, and rank
//! the remaining candidates for the next attempt. Each task runs its own approach and its own
//! place or insert motion and hands every other state of the [`RetryMachine`] to
//! [`Attempts::step`].

use copre_belief::{BeliefGrid, ContactObservation, RigidGeometry};
use copre_planner::primitives::PrimitiveConfig;
use copre_planner::rank::{RankConfig, rank};
use copre_planner::{
    Candidate, Event, FailedAttempt, MotionPrimitive, OffsetBelief, RankedCandidate, RetryMachine,
    State,
};
use copre_robot::Arm;
use copre_robot::math::{Isometry3, Vector3};

use crate::episode::{ContactStop, Episode, Outcome};
use crate::held::HeldObject;
use crate::observer::{LoopEvent, Observer};
use crate::report::fault_abort;
use crate::{Error, Result};

/// How long the arm holds still after a stop, s.
pub const HOLD_AFTER_STOP_SECS: f64 = 0.3;

/// The attempts of one episode: the belief, the candidates and where the arm is.
pub struct Attempts {
    /// The occupancy belief.
    pub belief: BeliefGrid,
    /// The held object's geometry (body frame = its centre).
    pub geometry: RigidGeometry,
    /// Where the held object is in the tip frame.
    pub tip_from_held: Isometry3,
    /// Candidates not tried yet (the current one included until it fails).
    pub candidates: Vec<Candidate>,
    /// The candidate of this attempt.
    pub current: Candidate,
    /// Failed attempts so far.
    pub failures: Vec<FailedAttempt>,
    /// The ranking's weights.
    pub rank_config: RankConfig,
    /// The primitives' speeds and distances (the retreat's among them).
    pub primitives: PrimitiveConfig,
    /// The traversed path's last stretch before a contact that is not free evidence, m.
    pub free_trim_m: f64,
    /// How far ahead of the held object's centre a contact is drawn, along the motion, m.
    pub contact_reach_m: f64,
    /// Tool poses this attempt commanded, in order.
    pub traversed: Vec<Isometry3>,
    /// The contact that stopped the attempt, until the belief takes it.
    pub last_stop: Option<ContactStop>,
    /// The tool pose the arm is commanded to now.
    pub here: Isometry3,
    /// A belief over the candidates' lateral offset (`offset_in_goal_m.x`) that ranks them
    /// instead of the grid (the grid still takes every observation); none: the grid ranks.
    pub offset_belief: Option<OffsetBelief>,
}

/// `path` without its last `trim_m` of translation.
pub fn trim_end(path: &[Isometry3], trim_m: f64) -> Vec<Isometry3> {
    let mut left = trim_m;
    let mut end = path.len();
    while end >= 2 && left > 0.0 {
        let d = (path[end - 1].translation.vector - path[end - 2].translation.vector).norm();
        left -= d;
        end -= 1;
    }
    path[..end].to_vec()
}

impl Attempts {
    /// The first attempt of an episode whose arm is commanded to `here`: at the candidate with
    /// id 0 (the believed goal), carrying `held`, with an untouched `belief`; contacts are drawn
    /// the held object's half depth ahead of its centre.
    ///
    /// # Errors
    /// [`Error::InvalidTask`] naming `goal_field` when no candidate has id 0; a degenerate
    /// held object.
    #[allow(clippy::too_many_arguments)]
    pub fn first(
        belief: BeliefGrid,
        held: &HeldObject,
        candidates: Vec<Candidate>,
        rank_config: RankConfig,
        primitives: PrimitiveConfig,
        free_trim_m: f64,
        here: Isometry3,
        goal_field: &'static str,
    ) -> Result<Self> {
        let current = candidates
            .iter()
            .find(|c| c.id == 0)
            .cloned()
            .ok_or_else(|| Error::InvalidTask {
                field: goal_field,
                problem: "gives no candidate to try first".into(),
            })?;
        let [hx, hy, hz] = held.half_extents_m;
        Ok(Self {
            belief,
            geometry: RigidGeometry::cuboid(&Vector3::new(hx, hy, hz))?,
            tip_from_held: held.tip_from_object,
            candidates,
            current,
            failures: Vec::new(),
            rank_config,
            primitives,
            free_trim_m,
            contact_reach_m: hx,
            traversed: Vec::new(),
            last_stop: None,
            here,
            offset_belief: None,
        })
    }

    /// Ranks the remaining candidates (best first) with `approach_of` giving each one's held
    /// object poses along its approach.
    ///
    /// # Errors
    /// The planner's errors.
    pub fn rank(
        &self,
        approach_of: &impl Fn(&Candidate) -> Vec<Isometry3>,
    ) -> Result<Vec<RankedCandidate>> {
        if let Some(b) = &self.offset_belief {
            return Ok(b.rank(&self.candidates, |c| c.features.offset_in_goal_m.x));
        }
        Ok(rank(
            &self.candidates,
            &self.belief,
            &self.geometry,
            approach_of,
            &self.failures,
            &self.rank_config,
        )?)
    }

    /// Records that the attempt ended in `stop` at the commanded pose it stopped at.
    pub fn stopped(&mut self, stop: ContactStop) {
        self.traversed.extend(stop.traversed.iter().copied());
        self.here = stop.world_from_tip_cmd;
        self.last_stop = Some(stop);
    }

    /// Runs one of the shared states — stopped, retreat, update-belief, select-next — and
    /// reports its event to `machine`.
    ///
    /// # Errors
    /// [`Error::InvalidTask`] for any other state; the arm's, belief's, planner's or observer's
    /// failures.
    pub fn step<A: Arm + ?Sized, O: Observer<A> + ?Sized>(
        &mut self,
        state: &State,
        ep: &mut Episode<'_, A, O>,
        machine: &mut RetryMachine,
        approach_of: &impl Fn(&Candidate) -> Vec<Isometry3>,
    ) -> Result<()> {
        match state {
            State::Stopped => self.on_stopped(ep, machine),
            State::Retreat => self.on_retreat(ep, machine),
            State::UpdateBelief => self.on_update_belief(ep, machine),
            State::SelectNext => self.on_select_next(ep, machine, approach_of),
            other => Err(Error::InvalidTask {
                field: "state",
                problem: format!("{} is not a shared retry state", other.name()),
            }),
        }
    }

    fn on_stopped<A: Arm + ?Sized, O: Observer<A> + ?Sized>(
        &mut self,
        ep: &mut Episode<'_, A, O>,
        machine: &mut RetryMachine,
    ) -> Result<()> {
        if let Some(s) = &self.last_stop {
            let point_m = (s.world_from_tip_measured * self.tip_from_held)
                .translation
                .vector
                + s.motion_dir * self.contact_reach_m;
            let stop = s.clone();
            ep.event(&LoopEvent::Contact {
                stop: &stop,
                point_m,
            })?;
        }
        ep.hold(&self.here, HOLD_AFTER_STOP_SECS)?;
        machine.on_event(Event::Halted)?;
        Ok(())
    }

    fn on_retreat<A: Arm + ?Sized, O: Observer<A> + ?Sized>(
        &mut self,
        ep: &mut Episode<'_, A, O>,
        machine: &mut RetryMachine,
    ) -> Result<()> {
        let back = MotionPrimitive::retreat(&self.traversed, &self.primitives)?;
        let path = back.path_from(&self.here);
        ep.run(&path, false)?;
        self.here = path.end_pose();
        machine.on_event(Event::RetreatDone)?;
        Ok(())
    }

    fn on_update_belief<A: Arm + ?Sized, O: Observer<A> + ?Sized>(
        &mut self,
        ep: &mut Episode<'_, A, O>,
        machine: &mut RetryMachine,
    ) -> Result<()> {
        if let Some(s) = self.last_stop.take() {
            // Free evidence: the path up to `free_trim_m` before the confirmed contact.
            let free = trim_end(&self.traversed, self.free_trim_m);
            if free.len() >= 2 {
                let poses: Vec<Isometry3> = free.iter().map(|p| p * self.tip_from_held).collect();
                self.belief.observe_free_path(&self.geometry, &poses)?;
            }
            let body = s.world_from_tip_measured * self.tip_from_held;
            let mut obs = ContactObservation::new(&self.geometry, body, s.motion_dir);
            // f̂ explains the measured-minus-predicted torque: it is the force the arm applies,
            // pointing at what it presses on. The belief takes the force on the robot: −f̂.
            if let Some(f) = s.f_hat_n.filter(|f| f.norm() > 1e-6) {
                obs = obs.with_force(-f);
            }
            self.belief.observe_contact(&obs)?;
            if let Some(b) = &mut self.offset_belief {
                b.observe_blocked(self.current.features.offset_in_goal_m.x);
            }
            self.failures.push(FailedAttempt {
                world_from_target: self.current.world_from_target,
            });
        }
        ep.event(&LoopEvent::Belief(&self.belief))?;
        machine.on_event(Event::BeliefUpdated)?;
        Ok(())
    }

    fn on_select_next<A: Arm + ?Sized, O: Observer<A> + ?Sized>(
        &mut self,
        ep: &mut Episode<'_, A, O>,
        machine: &mut RetryMachine,
        approach_of: &impl Fn(&Candidate) -> Vec<Isometry3>,
    ) -> Result<()> {
        let id = self.current.id;
        self.candidates.retain(|c| c.id != id);
        let ranked = self.rank(approach_of)?;
        ep.event(&LoopEvent::Candidates(&ranked))?;
        match ranked.first() {
            Some(best) => {
                self.current = best.candidate.clone();
                machine.on_event(Event::CandidateSelected)?;
            }
            None => {
                machine.on_event(Event::NoCandidates)?;
            }
        }
        Ok(())
    }
}

/// Reports a guarded motion's end to `machine`: `done` when it completed, a contact, or an abort
/// for a detector fault.
pub(crate) fn on_motion(
    outcome: Outcome,
    att: &mut Attempts,
    machine: &mut RetryMachine,
    done: Event,
) -> Result<()> {
    match outcome {
        Outcome::Completed => {
            machine.on_event(done)?;
        }
        Outcome::Contact(s) => {
            att.stopped(s);
            machine.on_event(Event::Contact)?;
        }
        Outcome::Fault(s, kind) => {
            att.here = s.world_from_tip_cmd;
            machine.on_event(fault_abort(kind))?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trimming_drops_the_last_stretch_of_translation() {
        let p = |x: f64, y: f64| Isometry3::translation(x, y, 0.0);
        let path = [p(0.0, 0.0), p(0.1, 0.0), p(0.2, 0.0), p(0.2, 0.1)];
        assert_eq!(trim_end(&path, 0.05).len(), 3);
        assert_eq!(trim_end(&path, 0.15).len(), 2);
        assert_eq!(trim_end(&path, 0.0).len(), 4);
    }
}
