//! copre's one motion stack: how a tool path becomes joint commands, for every user of motion in
//! the workspace (the simulator's protocol runs, the planner's motion primitives and the
//! manipulation loop).
//!
//! - [`path`]: Cartesian tool paths through time (minimum-jerk moves, constant-speed moves with
//!   ramps, holds, named marks), their poses and twists.
//! - [`ik`]: damped-least-squares inverse kinematics on a `copre_robot::Chain` with joint position
//!   limits (never crossed), speed limits and a null-space posture term.
//! - [`streamer`]: the user loop's command generator, a path sampled at the loop's times, solved
//!   warm-started and checked against the speed limits, with the velocity feed-forward.
//!
//! Frames: poses are `base_from_tool` (the arm's base frame; the demos call it the world),
//! metres, radians, seconds. This crate depends on `copre_robot` and nalgebra only; it never
//! depends on the simulator, the physics engine, the viewer or the command line.

mod error;
pub mod ik;
pub mod path;
pub mod streamer;

pub use self::error::{Error, Result};
pub use self::ik::{IkConfig, IkSolution, IkSolver, pose_error};
pub use self::path::{CartesianPath, Segment, TimeScaling};
pub use self::streamer::JointStreamer;
