//! copre's robot layer: URDF models loaded into serial chains, forward kinematics and Jacobians,
//! recursive Newton–Euler dynamics, the [`Arm`] interface every robot implements, and MCAP
//! recordings of robot signals.
//!
//! This crate is the foundation every other copre crate stands on. It must never depend on the
//! simulator, the viewer, or command-line crates (rapier, rerun, clap, anyhow): the detector uses it
//! on real robots.

mod arm;
mod error;
pub mod math;

pub use self::arm::{Arm, JointCommand, JointLimit, JointLimits, JointState, Sample};
pub use self::error::{Error, Result};
