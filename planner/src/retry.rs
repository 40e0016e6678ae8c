//! The retry policy as an explicit state machine.
//!
//! ```text
//!              ApproachDone                  TaskDone
//!   Approach ───────────────▶ Place|Insert ───────────▶ Done(Success)
//!      │ Contact                  │ Contact
//!      ▼                          ▼
//!   Stopped ◀─────────────────────┘
//!      │ Halted
//!      ▼
//!   Retreat ──RetreatDone──▶ UpdateBelief ──BeliefUpdated──▶ SelectNext ──CandidateSelected──▶ Approach
//!                                 │ (attempts used up)            │ NoCandidates
//!                                 ▼                               ▼
//!                     Failed(AttemptsExhausted)           Failed(NoCandidates)
//! ```
//!
//! `Timeout` in a moving state (approach, place, insert, retreat) and `Abort` anywhere
//! non-terminal end in `Failed`. Any other event is refused and leaves the state as it was.
//! An attempt starts with each approach; the first is attempt 1.
//!
//! The runner decides what counts as a contact: the expected touch-down at the end of a place
//! is `TaskDone`, not `Contact`.

use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// Which task the machine runs: it decides what follows a completed approach.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum TaskKind {
    /// Place a held object on a spot.
    Place,
    /// Insert a held object into a slot.
    Insert,
}

/// How a task ended well.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Success {
    /// Attempts made, this one included.
    pub attempts: usize,
    /// Contacts detected along the way.
    pub contacts: usize,
}

/// Why a task ended badly.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum FailureReason {
    /// Every allowed attempt ended in a contact.
    AttemptsExhausted {
        /// Attempts made.
        attempts: usize,
    },
    /// The planner had no candidate left to try.
    NoCandidates,
    /// A motion took longer than the runner allows.
    Timeout {
        /// The state it timed out in.
        state: &'static str,
    },
    /// The runner aborted (a fault, an operator stop).
    Aborted {
        /// What the runner said.
        reason: String,
    },
}

/// Where the task stands.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum State {
    /// Moving toward the candidate's pre-place or pre-insert pose.
    Approach,
    /// A contact was detected; the arm is being brought to rest.
    Stopped,
    /// Going back along the traversed path.
    Retreat,
    /// Feeding the attempt's contact and free path into the belief.
    UpdateBelief,
    /// Ranking the candidates and choosing the next one.
    SelectNext,
    /// Descending onto the spot (placement task).
    Place,
    /// Pushing into the slot (insertion task).
    Insert,
    /// The task succeeded.
    Done(Success),
    /// The task failed.
    Failed(FailureReason),
}

impl State {
    /// Whether the task is over.
    pub fn is_terminal(&self) -> bool {
        matches!(self, State::Done(_) | State::Failed(_))
    }

    /// A short name (for logs and errors).
    pub fn name(&self) -> &'static str {
        match self {
            State::Approach => "approach",
            State::Stopped => "stopped",
            State::Retreat => "retreat",
            State::UpdateBelief => "update-belief",
            State::SelectNext => "select-next",
            State::Place => "place",
            State::Insert => "insert",
            State::Done(_) => "done",
            State::Failed(_) => "failed",
        }
    }
}

/// The state in words, for summaries: `done after 2 attempts (1 contact)`, `failed: all 5
/// attempts ended in a contact`, and so on; the non-terminal states by their names.
impl std::fmt::Display for State {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let plural =
            |n: usize, one: &str, many: &str| format!("{n} {}", if n == 1 { one } else { many });
        match self {
            State::Done(s) => write!(
                f,
                "done after {} ({})",
                plural(s.attempts, "attempt", "attempts"),
                plural(s.contacts, "contact", "contacts")
            ),
            State::Failed(FailureReason::AttemptsExhausted { attempts }) => write!(
                f,
                "failed: all {} ended in a contact",
                plural(*attempts, "attempt", "attempts")
            ),
            State::Failed(FailureReason::NoCandidates) => {
                write!(f, "failed: no candidate left to try")
            }
            State::Failed(FailureReason::Timeout { state }) => {
                write!(f, "failed: timed out in {state}")
            }
            State::Failed(FailureReason::Aborted { reason }) => write!(f, "aborted: {reason}"),
            other => f.write_str(other.name()),
        }
    }
}

/// What the runner reports.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Event {
    /// The approach reached its end pose.
    ApproachDone,
    /// The detector confirmed a contact.
    Contact,
    /// The arm came to rest after a stop.
    Halted,
    /// The retreat reached its end pose.
    RetreatDone,
    /// The belief has taken in the attempt's evidence.
    BeliefUpdated,
    /// A next candidate was chosen.
    CandidateSelected,
    /// No candidate is left to try.
    NoCandidates,
    /// The place or insert finished (object released at the target).
    TaskDone,
    /// The current motion ran out of time.
    Timeout,
    /// The runner stops the task.
    Abort(String),
}

/// The event in words, for errors and logs.
impl std::fmt::Display for Event {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::ApproachDone => f.write_str("approach done"),
            Self::Contact => f.write_str("contact confirmed"),
            Self::Halted => f.write_str("arm halted"),
            Self::RetreatDone => f.write_str("retreat done"),
            Self::BeliefUpdated => f.write_str("belief updated"),
            Self::CandidateSelected => f.write_str("candidate selected"),
            Self::NoCandidates => f.write_str("no candidates left"),
            Self::TaskDone => f.write_str("task done"),
            Self::Timeout => f.write_str("motion timed out"),
            Self::Abort(why) => write!(f, "aborted ({why})"),
        }
    }
}

/// The bound on attempts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct RetryPolicy {
    /// Attempts allowed, ≥ 1 (the first approach is attempt 1).
    pub max_attempts: usize,
}

impl Default for RetryPolicy {
    /// Five attempts.
    fn default() -> Self {
        Self { max_attempts: 5 }
    }
}

/// The retry state machine: its state, the attempt and contact counts, and the transitions.
#[derive(Clone, Debug, PartialEq)]
pub struct RetryMachine {
    task: TaskKind,
    policy: RetryPolicy,
    state: State,
    attempts: usize,
    contacts: usize,
}

impl RetryMachine {
    /// A machine at the start of attempt 1, approaching.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] when `policy.max_attempts` is 0.
    pub fn new(task: TaskKind, policy: RetryPolicy) -> Result<Self> {
        if policy.max_attempts == 0 {
            return Err(Error::InvalidConfig {
                field: "max_attempts",
                value: 0.0,
                reason: "must be >= 1",
            });
        }
        Ok(Self {
            task,
            policy,
            state: State::Approach,
            attempts: 1,
            contacts: 0,
        })
    }

    /// The current state.
    pub fn state(&self) -> &State {
        &self.state
    }

    /// Attempts started so far (≥ 1).
    pub fn attempts(&self) -> usize {
        self.attempts
    }

    /// Contacts reported so far.
    pub fn contacts(&self) -> usize {
        self.contacts
    }

    /// The task this machine runs.
    pub fn task(&self) -> TaskKind {
        self.task
    }

    /// Applies an event and returns the new state.
    ///
    /// # Errors
    /// [`Error::InvalidTransition`] when the current state does not accept the event (every
    /// event, in a terminal state); the state is left unchanged.
    pub fn on_event(&mut self, event: Event) -> Result<&State> {
        use State as S;
        let finish = match self.task {
            TaskKind::Place => S::Place,
            TaskKind::Insert => S::Insert,
        };
        let next = match (&self.state, event) {
            (s, _) if s.is_terminal() => None,
            (_, Event::Abort(reason)) => Some(S::Failed(FailureReason::Aborted { reason })),
            (S::Approach | S::Place | S::Insert | S::Retreat, Event::Timeout) => {
                Some(S::Failed(FailureReason::Timeout {
                    state: self.state.name(),
                }))
            }
            (S::Approach, Event::ApproachDone) => Some(finish),
            (S::Approach | S::Place | S::Insert, Event::Contact) => {
                self.contacts += 1;
                Some(S::Stopped)
            }
            (S::Place | S::Insert, Event::TaskDone) => Some(S::Done(Success {
                attempts: self.attempts,
                contacts: self.contacts,
            })),
            (S::Stopped, Event::Halted) => Some(S::Retreat),
            (S::Retreat, Event::RetreatDone) => Some(S::UpdateBelief),
            (S::UpdateBelief, Event::BeliefUpdated) => {
                if self.attempts >= self.policy.max_attempts {
                    Some(S::Failed(FailureReason::AttemptsExhausted {
                        attempts: self.attempts,
                    }))
                } else {
                    Some(S::SelectNext)
                }
            }
            (S::SelectNext, Event::CandidateSelected) => {
                self.attempts += 1;
                Some(S::Approach)
            }
            (S::SelectNext, Event::NoCandidates) => Some(S::Failed(FailureReason::NoCandidates)),
            (_, e) => {
                return Err(Error::InvalidTransition {
                    state: self.state.to_string(),
                    event: e.to_string(),
                });
            }
        };
        match next {
            Some(s) => {
                self.state = s;
                Ok(&self.state)
            }
            None => Err(Error::InvalidTransition {
                state: self.state.to_string(),
                event: "any (the task is over)".into(),
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn machine(task: TaskKind, max_attempts: usize) -> RetryMachine {
        RetryMachine::new(task, RetryPolicy { max_attempts }).unwrap()
    }

    /// Drives a machine through one failed attempt: contact, halt, retreat, belief update.
    fn fail_once(m: &mut RetryMachine) -> State {
        m.on_event(Event::Contact).unwrap();
        m.on_event(Event::Halted).unwrap();
        m.on_event(Event::RetreatDone).unwrap();
        m.on_event(Event::BeliefUpdated).unwrap().clone()
    }

    #[test]
    fn a_clean_placement_succeeds_on_the_first_attempt() {
        let mut m = machine(TaskKind::Place, 3);
        assert_eq!(m.state(), &State::Approach);
        assert_eq!(m.on_event(Event::ApproachDone).unwrap(), &State::Place);
        let done = m.on_event(Event::TaskDone).unwrap().clone();
        assert_eq!(
            done,
            State::Done(Success {
                attempts: 1,
                contacts: 0
            })
        );
        assert!(done.is_terminal());
    }

    #[test]
    fn a_contact_during_approach_stops_retreats_updates_and_selects_next() {
        let mut m = machine(TaskKind::Place, 3);
        assert_eq!(m.on_event(Event::Contact).unwrap(), &State::Stopped);
        assert_eq!(m.on_event(Event::Halted).unwrap(), &State::Retreat);
        assert_eq!(
            m.on_event(Event::RetreatDone).unwrap(),
            &State::UpdateBelief
        );
        assert_eq!(
            m.on_event(Event::BeliefUpdated).unwrap(),
            &State::SelectNext
        );
        assert_eq!(
            m.on_event(Event::CandidateSelected).unwrap(),
            &State::Approach
        );
        assert_eq!((m.attempts(), m.contacts()), (2, 1));
        m.on_event(Event::ApproachDone).unwrap();
        assert_eq!(
            m.on_event(Event::TaskDone).unwrap(),
            &State::Done(Success {
                attempts: 2,
                contacts: 1
            })
        );
    }

    #[test]
    fn a_contact_while_inserting_leads_to_a_retry() {
        let mut m = machine(TaskKind::Insert, 2);
        assert_eq!(m.on_event(Event::ApproachDone).unwrap(), &State::Insert);
        assert_eq!(fail_once(&mut m), State::SelectNext);
        m.on_event(Event::CandidateSelected).unwrap();
        assert_eq!(m.on_event(Event::ApproachDone).unwrap(), &State::Insert);
        assert!(matches!(
            m.on_event(Event::TaskDone).unwrap(),
            State::Done(_)
        ));
    }

    #[test]
    fn running_out_of_attempts_fails() {
        let mut m = machine(TaskKind::Place, 2);
        assert_eq!(fail_once(&mut m), State::SelectNext);
        m.on_event(Event::CandidateSelected).unwrap();
        assert_eq!(
            fail_once(&mut m),
            State::Failed(FailureReason::AttemptsExhausted { attempts: 2 })
        );
        assert_eq!(m.contacts(), 2);
        // A single-attempt policy fails after its first contact.
        let mut one = machine(TaskKind::Insert, 1);
        assert!(matches!(
            fail_once(&mut one),
            State::Failed(FailureReason::AttemptsExhausted { attempts: 1 })
        ));
    }

    #[test]
    fn no_candidates_timeouts_and_aborts_fail() {
        let mut m = machine(TaskKind::Place, 3);
        fail_once(&mut m);
        assert_eq!(
            m.on_event(Event::NoCandidates).unwrap(),
            &State::Failed(FailureReason::NoCandidates)
        );
        for (setup, state) in [
            (vec![], "approach"),
            (vec![Event::ApproachDone], "place"),
            (vec![Event::Contact, Event::Halted], "retreat"),
        ] {
            let mut m = machine(TaskKind::Place, 3);
            for e in setup {
                m.on_event(e).unwrap();
            }
            assert_eq!(
                m.on_event(Event::Timeout).unwrap(),
                &State::Failed(FailureReason::Timeout { state })
            );
        }
        let mut m = machine(TaskKind::Insert, 3);
        m.on_event(Event::Contact).unwrap();
        assert_eq!(
            m.on_event(Event::Abort("operator".into())).unwrap(),
            &State::Failed(FailureReason::Aborted {
                reason: "operator".into()
            })
        );
    }

    #[test]
    fn every_accepted_transition_lands_where_the_table_says() {
        use Event as E;
        use State as S;
        let failed_timeout = |state| S::Failed(FailureReason::Timeout { state });
        let aborted = S::Failed(FailureReason::Aborted { reason: "x".into() });
        let to_stopped = vec![E::Contact];
        let to_retreat = vec![E::Contact, E::Halted];
        let to_update = vec![E::Contact, E::Halted, E::RetreatDone];
        let to_select = vec![E::Contact, E::Halted, E::RetreatDone, E::BeliefUpdated];
        let to_finish = vec![E::ApproachDone];
        let cases: Vec<(TaskKind, Vec<Event>, Event, State)> = vec![
            (TaskKind::Place, vec![], E::ApproachDone, S::Place),
            (TaskKind::Insert, vec![], E::ApproachDone, S::Insert),
            (TaskKind::Place, vec![], E::Contact, S::Stopped),
            (
                TaskKind::Place,
                vec![],
                E::Timeout,
                failed_timeout("approach"),
            ),
            (
                TaskKind::Place,
                vec![],
                E::Abort("x".into()),
                aborted.clone(),
            ),
            (TaskKind::Place, to_finish.clone(), E::Contact, S::Stopped),
            (TaskKind::Insert, to_finish.clone(), E::Contact, S::Stopped),
            (
                TaskKind::Place,
                to_finish.clone(),
                E::Timeout,
                failed_timeout("place"),
            ),
            (
                TaskKind::Insert,
                to_finish.clone(),
                E::Timeout,
                failed_timeout("insert"),
            ),
            (
                TaskKind::Insert,
                to_finish.clone(),
                E::Abort("x".into()),
                aborted.clone(),
            ),
            (
                TaskKind::Place,
                to_finish.clone(),
                E::TaskDone,
                S::Done(Success {
                    attempts: 1,
                    contacts: 0,
                }),
            ),
            (
                TaskKind::Insert,
                to_finish,
                E::TaskDone,
                S::Done(Success {
                    attempts: 1,
                    contacts: 0,
                }),
            ),
            (TaskKind::Place, to_stopped.clone(), E::Halted, S::Retreat),
            (
                TaskKind::Place,
                to_stopped,
                E::Abort("x".into()),
                aborted.clone(),
            ),
            (
                TaskKind::Place,
                to_retreat.clone(),
                E::RetreatDone,
                S::UpdateBelief,
            ),
            (
                TaskKind::Place,
                to_retreat.clone(),
                E::Timeout,
                failed_timeout("retreat"),
            ),
            (
                TaskKind::Place,
                to_retreat,
                E::Abort("x".into()),
                aborted.clone(),
            ),
            (
                TaskKind::Place,
                to_update.clone(),
                E::BeliefUpdated,
                S::SelectNext,
            ),
            (
                TaskKind::Place,
                to_update,
                E::Abort("x".into()),
                aborted.clone(),
            ),
            (
                TaskKind::Place,
                to_select.clone(),
                E::CandidateSelected,
                S::Approach,
            ),
            (
                TaskKind::Place,
                to_select.clone(),
                E::NoCandidates,
                S::Failed(FailureReason::NoCandidates),
            ),
            (TaskKind::Place, to_select, E::Abort("x".into()), aborted),
        ];
        for (task, setup, event, want) in cases {
            let mut m = machine(task, 3);
            for e in setup {
                m.on_event(e).unwrap();
            }
            let from = m.state().clone();
            let got = m.on_event(event.clone()).unwrap().clone();
            assert_eq!(got, want, "{event:?} from {from:?} ({task:?})");
        }
    }

    #[test]
    fn events_a_state_does_not_accept_are_refused_without_a_change() {
        let cases: Vec<(Vec<Event>, Event)> = vec![
            (vec![], Event::Halted),
            (vec![], Event::TaskDone),
            (vec![Event::Contact], Event::Contact),
            (vec![Event::Contact], Event::Timeout),
            (vec![Event::Contact, Event::Halted], Event::Contact),
            (
                vec![Event::Contact, Event::Halted, Event::RetreatDone],
                Event::Timeout,
            ),
            (
                vec![
                    Event::Contact,
                    Event::Halted,
                    Event::RetreatDone,
                    Event::BeliefUpdated,
                ],
                Event::ApproachDone,
            ),
            (
                vec![Event::ApproachDone, Event::TaskDone],
                Event::Abort("late".into()),
            ),
            (
                vec![Event::ApproachDone, Event::TaskDone],
                Event::ApproachDone,
            ),
        ];
        for (setup, bad) in cases {
            let mut m = machine(TaskKind::Place, 3);
            for e in setup {
                m.on_event(e).unwrap();
            }
            let before = m.clone();
            let err = m.on_event(bad.clone());
            assert!(
                matches!(err, Err(Error::InvalidTransition { .. })),
                "{bad:?} in {:?}",
                before.state()
            );
            assert_eq!(m, before);
        }
        assert!(RetryMachine::new(TaskKind::Place, RetryPolicy { max_attempts: 0 }).is_err());
    }
}
