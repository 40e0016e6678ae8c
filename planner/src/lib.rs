//! copre's contact-guided manipulation planner: where to try next, how to get there, and what to
//! do when a contact stops the arm.
//!
//! - [`candidates`]: placement spots around a goal and insertion poses around a nominal slot.
//! - [`rank`]: candidates ordered by their estimated feasibility in the belief, their distance
//!   to the goal and the failures seen near them, as the CoPRE paper's planner does.
//! - [`offset`]: a belief over one lateral offset (where a gap really is), for a task whose
//!   structure the occupancy grid's independent cells cannot hold.
//! - [`primitives`]: transfer, approach, stop, retreat along the traversed path, place, insert and
//!   depart as data, timed as tool paths and solved by the workspace's one IK (`copre_motion`).
//! - [`retry`]: the retry policy as an explicit state machine with a bounded number of attempts.
//!
//! Frames: poses are `world_from_tool` (or `world_from_target`), metres and radians; the arm's
//! base frame is the world frame unless a caller composes one in. This crate depends on
//! `copre_robot`, `copre_motion`, `copre_belief` and nalgebra; it must never depend on the simulator,
//! the viewer or command-line crates (rapier, rerun, clap, anyhow).

pub mod candidates;
mod error;
pub mod offset;
pub mod primitives;
pub mod rank;
pub mod retry;

pub use self::candidates::{Candidate, CandidateFeatures, CandidateKind};
pub use self::error::{Error, Result};
pub use self::offset::OffsetBelief;
pub use self::primitives::{MotionPrimitive, PrimitiveKind, Profile};
pub use self::rank::{FailedAttempt, RankConfig, RankedCandidate, ScoreTerms};
pub use self::retry::{Event, FailureReason, RetryMachine, RetryPolicy, State, Success, TaskKind};
