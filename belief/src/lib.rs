//! copre's occupancy belief: what the robot has learned about obstacles it cannot see, from the
//! contacts it detected and the space it moved through without contact.
//!
//! A [`BeliefGrid`] covers a workspace box with cubic cells, each holding the log-odds that the cell
//! is obstructed, starting from a prior. A confirmed contact ([`BeliefGrid::observe_contact`]) raises
//! the cells just ahead of the contacting geometry, swept along a blend of the motion direction and
//! the direction opposite the estimated contact force, spread by their uncertainty. A contact-free
//! path ([`BeliefGrid::observe_free_path`]) lowers every cell its swept volume overlaps. Both
//! updates and the queries ([`BeliefGrid::path_free_probability`],
//! [`BeliefGrid::most_likely_obstacle`]) test the real shapes (parry) against the cells.
//!
//! Frames: every pose and point is in the world (workspace) frame, metres, f64 nalgebra at the API;
//! parry's f32 glam types are used inside, in centimetres (see [`RigidGeometry`] for why). Cell
//! storage is f32 log-odds.
//!
//! This crate depends on `copre_robot` (collision shapes), parry3d and nalgebra only; it must never
//! depend on the simulator, the viewer or command-line crates (rapier, rerun, clap, anyhow).

mod cell_set;
mod error;
mod geometry;
mod grid;
mod overlap;
mod query;
mod sweep;
mod update;

pub use self::error::{Error, Result};
pub use self::geometry::{Primitive, RigidGeometry};
pub use self::grid::{BeliefConfig, BeliefGrid, GridConfig};
pub use self::query::{CellView, ObstacleRegion, PathOccupancy};
pub use self::sweep::densify_path;
pub use self::update::{
    ContactModel, ContactObservation, FreeSpaceModel, SweptSample, UpdateReport,
};
