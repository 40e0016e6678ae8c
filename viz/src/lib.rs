//! copre's Rerun recordings: an episode of the arm in its scene written as Rerun archetypes, for
//! the Rerun viewer (`rerun episode.rrd`).
//!
//! - [`EpisodeRecorder`]: the arm's geometry from its URDF collision shapes (boxes, cylinders,
//!   capsules, spheres, posed by forward kinematics), scene objects, the belief map's cells
//!   coloured by probability, the planner's candidates with their scores, the end effector's
//!   path, contact events with the estimated force f̂, and the detector's normalised score
//!   against its threshold as time series, on the `sim_time` (seconds) and `sample` timelines.
//! - [`default_blueprint`]: the viewer layout (3D scene beside the detector plot and the event
//!   log), sent with every recording.
//!
//! Entity paths are fixed ([`paths`]), so tests and users can find the data. Frames: poses are
//! `world_from_*` in metres, f64 nalgebra as in `copre_robot`; they are converted to arrays here
//! (rerun's glam is not the physics stack's).
//!
//! This crate depends on `copre_robot` and the Rerun SDK only (no viewer, no importers); it must
//! never depend on the simulator, the detector, the belief or the planner: callers pass plain
//! values ([`BeliefCell`], [`CandidateMark`]) so the viewer layer stays a leaf.

mod blueprint;
mod colors;
mod error;
pub mod paths;
mod recorder;
mod rr;
mod shapes;

pub use self::blueprint::default_blueprint;
pub use self::colors::{probability_color, rank_color};
pub use self::error::{Error, Result};
pub use self::recorder::{BeliefCell, CandidateMark, EpisodeRecorder};
pub use self::shapes::{ObjectShape, object_shape_of};

/// The memory sink's storage (re-exported so callers need not depend on rerun to read it).
pub use crate::rr::sink::MemorySinkStorage;
