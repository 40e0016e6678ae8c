//! copre's contact-guided manipulation loop, on any `copre_robot::Arm`: the simulator, the ARX
//! driver (over a real or a virtual CAN bus), or a test arm.
//!
//! An episode streams tool paths to the arm ([`episode`]); every sample goes through the
//! streaming detector; a confirmed contact stops the arm, which holds, retreats along the path
//! it came, raises the obstruction belief ahead of what it carries and lowers it along the
//! contact-free part of the path; the planner ranks the remaining candidates by the belief, their
//! distance from the goal and the failures so far, and the retry state machine bounds the
//! attempts ([`attempts`]). Two tasks: [`place`] (put a block down where something unseen may
//! block it) and [`insert`] (push a book into a gap that is not quite where it is believed).
//!
//! The loop knows only what a robot knows: the arm's samples, its nominal model, the detector's
//! outputs, the belief, and the task's believed geometry ([`PlaceTask`], [`InsertTask`]). Ground
//! truth, recordings and displays are the [`Observer`]'s, which sees every tick and event and
//! never feeds anything back.
//!
//! This crate depends on `copre_robot`, `copre_motion`, `copre_detector`, `copre_belief` and
//! `copre_planner`; never on the simulator, the physics engine, the viewer or the command line.

pub mod attempts;
pub mod episode;
mod error;
pub mod held;
pub mod insert;
pub mod observer;
pub mod place;
pub mod report;

pub use self::episode::{ArmSetup, ContactStop, DetectorStats, Episode, Outcome};
pub use self::error::{Error, Result};
pub use self::held::HeldObject;
pub use self::insert::{CompliantEntry, GapPrior, InsertTask, run_insert};
pub use self::observer::{LoopEvent, NoObserver, Observer, ObserverError, Tick};
pub use self::place::{PlaceTask, run_place};
pub use self::report::{EpisodeReport, LoopSettings};
