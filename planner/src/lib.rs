//! copre's contact-guided manipulation planner: where to try next, how to get there, and what to
//! do when a contact stops the arm.
//!
//! - [`candidates`]: placement spots around a goal and insertion poses around a nominal slot.
//! - [`rank`]: candidates ordered by their estimated feasibility in the belief, their distance
//!   to the goal and the failures seen near them, as the CoPRE paper's planner does.
//! - [`diff_ik`]: differential inverse kinematics as a QP (clarabel) with joint position and
//!   velocity limits and a posture term.
//! - [`primitives`]: approach, stop, retreat along the traversed path, place and insert as data.
//! - [`retry`]: the retry policy as an explicit state machine with a bounded number of attempts.
//!
//! Frames: poses are `world_from_tool` (or `world_from_target`), metres and radians; the arm's
//! base frame is the world frame unless a caller composes one in. This crate depends on
//! `copre_robot`, `copre_belief`, nalgebra and clarabel; it must never depend on the simulator,
//! the viewer or command-line crates (rapier, rerun, clap, anyhow).

pub mod candidates;
pub mod diff_ik;
mod error;
pub mod primitives;
pub mod rank;
pub mod retry;

pub use self::candidates::{Candidate, CandidateFeatures, CandidateKind};
pub use self::diff_ik::{DiffIk, DiffIkConfig, IkOutcome, IkTarget};
pub use self::error::{Error, Result};
pub use self::primitives::{MotionPrimitive, PrimitiveKind};
pub use self::rank::{FailedAttempt, RankConfig, RankedCandidate, ScoreTerms};
pub use self::retry::{Event, FailureReason, RetryMachine, RetryPolicy, State, Success, TaskKind};
