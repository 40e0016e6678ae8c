//! copre's simulator: the ARX L5 and the Unitree G1 right arm as plants coupled to a rapier scene
//! of a table and book stacks, with the proprioceptive flaws of the real stacks (joint friction,
//! the motors' MIT law, the ARX SDK, quantised and mis-scaled torque readings), the paper's
//! sliding-resistance gauge, the motions and the recorded data protocol.
//!
//! This crate depends on `copre_robot`, `copre_motion` and the physics engine (rapier3d, parry3d). Nothing below it
//! (robot, detector) may depend on it; the command-line layer (`copre sim ...`) sits above it.
//! Everything random is seeded ([`rng`]): the same seed gives identical numbers and files.
//!
//! # Design
//! - **Own arm dynamics, co-simulated with the engine** ([`plant`], [`kernel`]). The plant model
//!   (ARX: `arx_l5_official.urdf`; G1: the arm with seeded ±3 % link masses and a perturbed hand)
//!   is integrated at 1 kHz, semi-implicitly: the motors' PD slopes, viscous friction, a Dahl
//!   presliding spring for Coulomb friction (stiction hysteresis), the end stops and the pushed
//!   object's mass are taken at the new state, so the light wrist links and the contact are stable.
//!   Reflected rotor inertia (armature) is added per joint (DM-J4340 2.0·10⁻⁵·40², DM-J4310
//!   1.8·10⁻⁵·10², G1 0.0036 and 0.00425 kg·m²). Why not a rapier multibody: its motor impulses
//!   cannot be read, the motor torque has to come from the project's motor model anyway, and the
//!   implicit PD is what keeps 4·10⁻³ kg·m² wrist joints stable at 1 kHz.
//! - **Contact through the engine.** The end effector's collision shape ([`EeShape`]) is a
//!   kinematic rapier body set to the plant's forward kinematics every step; the engine's normal
//!   and Coulomb impulses on it, as a wrench at the tip origin, act on the arm in the next step,
//!   with the touched object's mass as an added mass (`J_cᵀ m n nᵀ J_c`) so that the one-step lag
//!   stays stable. The engine is skipped while nothing movable is within 1 cm of the end
//!   effector and every object sleeps. The engine does not resist kinematic-against-fixed
//!   contact, so table contact is checked geometrically (end effector and every link's URDF
//!   collision shape) and must not happen: motions are planned to stay clear.
//! - **What the user sees believes the nominal model** (`arx_l5.urdf`, the unperturbed G1 with
//!   upright gravity): the SDK's gravity compensation, the G1's feed-forward, the inverse
//!   kinematics.
//! - **ARX loop** ([`controller`], [`sdk`], [`motor`], [`readout`]): the motors run the MIT law at
//!   the plant rate with the setpoints the SDK sends every 2 ms through the real CAN frame; the
//!   user loop polls every 32 ms ± 3 ms (seeded) and gets the SDK's latest reading; each command is
//!   `set_joint_cmd` timestamped one period ahead, which the SDK reaches by linear interpolation
//!   from its current output (arx5-sdk's timestamped command semantics).
//! - **G1 loop**: motor PD on board at the plant rate with the deploy gains (kp 100, 100, 50,
//!   50, 20, 20, 20; kd 2, 2, 2, 2, 1, 1, 1), commands at 50 Hz (20 ms ± 1 ms) held between
//!   (zero-order hold), gravity compensation as feed-forward from the nominal model, `tau_est` a
//!   float with gain error and noise. The torso sways ([`sway`]): seeded tilts of 0.5–1.5°
//!   (three sinusoids per axis, 0.2–2 Hz) turn gravity in the arm's frame; the plant feels it, the
//!   feed-forward assumes an upright torso.
//! - **[`SimArm`] implements `robot::Arm`**: `send_command` validates against the nominal joint
//!   limits and hands the command to the controller; `read_state` advances the physics to the next
//!   polling time and returns the reading; ground truth (contact wrench, tip and shape poses,
//!   object poses, clearances) is available beside.
//! - **Motions** ([`workcell`], [`broad`], and the workspace's one motion stack, `copre_motion`):
//!   Cartesian paths (minimum-jerk moves, constant-speed pushes) turned into streamed `q_cmd`,
//!   `q̇_cmd` by damped-least-squares IK with limit clamping and a null-space posture. The push: approach, push 70 mm at 0.02,
//!   0.04 or 0.06 m/s, stop, retreat; its twin without the stack; broad motions of random
//!   waypoints with stops and reversals, checked reachable and clear of the table.
//! - **Protocol** ([`protocol`], [`trial`], [`stats`]): `copre sim record` writes the paper's
//!   runs as MCAP files with ground truth (engine contact wrench, `t_ref`, contact onset, push
//!   end, contact labels) and writes `manifest.json` last, atomically.

pub mod bench;
mod books;
pub mod broad;
pub mod controller;
pub mod cup;
mod ee_shape;
mod error;
pub mod friction;
pub mod gauge;
pub mod kernel;
pub mod motor;
pub mod plant;
pub mod protocol;
pub mod readout;
pub mod realism;
pub mod rng;
mod robot_kind;
mod scene;
pub mod sdk;
pub mod session;
pub mod shelf;
pub mod sim_arm;
pub mod stats;
pub mod sway;
pub mod trial;
pub mod virtual_bus;
pub mod workcell;
pub mod world;

pub use self::books::{
    BOOK_FOOTPRINT_M, BookStack, PAPER_DENSITY_KG_M3, PAPER_SLIDING_RESISTANCE_N,
    PAPER_STACK_MASSES_KG, coulomb_corner_factor, paper_boxes, paper_stacks,
};
pub use self::ee_shape::EeShape;
pub use self::error::{Error, Result};
pub use self::robot_kind::RobotKind;
pub use self::scene::{
    BoxObject, ContactWrench, EeContact, ObjectId, ProbeId, Scene, SceneConfig, from_pose, to_pose,
};
pub use self::sim_arm::{SimArm, SimArmConfig};
pub use self::world::{ArmWorld, Grasp, GroundTruth, WorldConfig};
