//! The part of the retry loop both demos share: after a confirmed contact, hold, retreat along the
//! traversed path, feed the attempt's contact and free path into the belief, and rank the
//! remaining candidates for the next attempt. Each demo runs its own approach and its own place or
//! insert motion and hands every other state of the [`RetryMachine`] to [`Attempts::step`].

use copre_belief::{BeliefGrid, ContactObservation, RigidGeometry};
use copre_planner::primitives::PrimitiveConfig;
use copre_planner::rank::{RankConfig, rank};
use copre_planner::{
    Candidate, Event, FailedAttempt, MotionPrimitive, RankedCandidate, RetryMachine, State,
};
use copre_robot::math::Isometry3;
use copre_viz::BeliefCell;

use super::exec::{ContactStop, Episode, corners, trim_end};

/// How long the arm holds still after a stop, s.
const HOLD_AFTER_STOP_SECS: f64 = 0.3;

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
    /// The retreat (distance, speed).
    pub retreat: PrimitiveConfig,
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
}

impl Attempts {
    /// Ranks the remaining candidates (best first) with `approach_of` giving each one's held
    /// object poses along its approach.
    ///
    /// # Errors
    /// The planner's errors.
    pub fn rank(
        &self,
        approach_of: &impl Fn(&Candidate) -> Vec<Isometry3>,
    ) -> anyhow::Result<Vec<RankedCandidate>> {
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
    /// Any other state; simulator, belief, planner or output failures.
    pub fn step(
        &mut self,
        state: &State,
        ep: &mut Episode,
        machine: &mut RetryMachine,
        approach_of: &impl Fn(&Candidate) -> Vec<Isometry3>,
    ) -> anyhow::Result<()> {
        match state {
            State::Stopped => {
                if let Some(s) = &self.last_stop {
                    let p = (s.world_from_tip_measured * self.tip_from_held)
                        .translation
                        .vector
                        + s.motion_dir * self.contact_reach_m;
                    ep.note_contact(&s.clone(), &p)?;
                }
                ep.hold(&self.here, HOLD_AFTER_STOP_SECS)?;
                machine.on_event(Event::Halted)?;
            }
            State::Retreat => {
                let back = MotionPrimitive::retreat(&self.traversed, &self.retreat)?;
                let corners = corners(&back.waypoints);
                let path = Episode::through(&self.here, &corners, self.retreat.retreat_speed_m_s);
                ep.run(&path, false)?;
                self.here = corners.last().copied().unwrap_or(self.here);
                machine.on_event(Event::RetreatDone)?;
            }
            State::UpdateBelief => {
                if let Some(s) = self.last_stop.take() {
                    // Free evidence: the path up to `free_trim_m` before the confirmed contact.
                    let free = trim_end(&self.traversed, self.free_trim_m);
                    if free.len() >= 2 {
                        let poses: Vec<Isometry3> =
                            free.iter().map(|p| p * self.tip_from_held).collect();
                        self.belief.observe_free_path(&self.geometry, &poses)?;
                    }
                    let body = s.world_from_tip_measured * self.tip_from_held;
                    let mut obs = ContactObservation::new(&self.geometry, body, s.motion_dir);
                    if let Some(f) = s.f_hat_n.filter(|f| f.norm() > 1e-6) {
                        obs = obs.with_force(f);
                    }
                    self.belief.observe_contact(&obs)?;
                    self.failures.push(FailedAttempt {
                        world_from_target: self.current.world_from_target,
                    });
                }
                if let Some(v) = ep.viz.as_ref() {
                    let cells: Vec<BeliefCell> = self
                        .belief
                        .cells_above(0.3)
                        .map(|c| BeliefCell {
                            center_m: c.center_m,
                            probability: c.probability,
                        })
                        .collect();
                    v.log_belief(self.belief.resolution_m(), &cells)?;
                }
                machine.on_event(Event::BeliefUpdated)?;
            }
            State::SelectNext => {
                let id = self.current.id;
                self.candidates.retain(|c| c.id != id);
                let ranked = self.rank(approach_of)?;
                ep.log_candidates(&ranked)?;
                match ranked.first() {
                    Some(best) => {
                        self.current = best.candidate.clone();
                        machine.on_event(Event::CandidateSelected)?;
                    }
                    None => {
                        machine.on_event(Event::NoCandidates)?;
                    }
                }
            }
            other => anyhow::bail!("the task reached the state {other:?}"),
        }
        Ok(())
    }
}
