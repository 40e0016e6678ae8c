//! copre's simulator: a rapier scene of a table, book stacks and the robot's end effector; the
//! paper's sliding-resistance gauge; and the models that make simulated proprioception as flawed as
//! the real one (joint friction, the motors' MIT law and readouts, the ARX SDK controller).
//!
//! This crate depends on `copre_robot` and the physics engine (rapier3d, parry3d). Nothing below it
//! (robot, detector) may depend on it; the command-line layer (`copre sim ...`) sits above it.
//! Everything random is seeded ([`rng`]): the same seed gives identical numbers.

pub mod bench;
mod books;
pub mod controller;
mod ee_shape;
mod error;
pub mod friction;
pub mod gauge;
pub mod ik;
pub mod motor;
pub mod plant;
pub mod readout;
pub mod rng;
mod robot_kind;
mod scene;
pub mod sdk;
pub mod sway;

pub use self::books::{
    BOOK_FOOTPRINT_M, BookStack, PAPER_DENSITY_KG_M3, PAPER_SLIDING_RESISTANCE_N,
    PAPER_STACK_MASSES_KG, coulomb_corner_factor, paper_stacks,
};
pub use self::ee_shape::EeShape;
pub use self::error::{Error, Result};
pub use self::robot_kind::RobotKind;
pub use self::scene::{
    BoxObject, ContactWrench, EeContact, ObjectId, ProbeId, Scene, SceneConfig, from_pose, to_pose,
};
