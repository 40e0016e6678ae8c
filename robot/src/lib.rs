//! copre's robot layer: URDF models loaded into serial chains, forward kinematics and Jacobians,
//! recursive Newton–Euler dynamics, the [`Arm`] interface every robot implements, and MCAP
//! recordings of robot signals.
//!
//! This crate is the foundation every other copre crate stands on. It must never depend on the
//! simulator, the viewer, or command-line crates (rapier, rerun, clap, anyhow): the detector uses it
//! on real robots.

mod arm;
pub mod arx;
mod chain;
mod chain_urdf;
mod collision;
mod dynamics;
mod error;
mod inertia;
pub mod input;
mod kinematics;
pub mod math;
pub mod models;
pub mod motor_codec;
pub mod output;
mod payload;
mod physical;
pub mod recording;
pub mod replay;
pub mod staging;
mod urdf_text;
pub mod words;

pub use self::arm::{Arm, JointCommand, JointLimit, JointLimits, JointState, Sample};
pub use self::chain::{Chain, ChainJoint, ChainLink, JointKind, MAX_DOF};
pub use self::collision::{CollisionShape, Geometry};
pub use self::dynamics::Wrench;
pub use self::error::{Error, Result};
pub use self::inertia::RigidInertia;
pub use self::payload::Payload;
pub use self::physical::ChainOptions;
pub use self::urdf_text::MAX_URDF_DEPTH;
