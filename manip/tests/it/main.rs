//! The loop on an arm that is nothing but `copre_robot::Arm`: a kinematic test arm that goes
//! where it is told. It compiles against the trait alone, so the loop cannot reach any ground
//! truth; rehearsal stops drive it through stop, retreat, belief update and retry.

// clippy.toml allows unwrap inside #[test] functions only; the helpers here are test code too.
#![allow(clippy::unwrap_used)]

use copre_manip::{
    ArmSetup, HeldObject, InsertTask, LoopSettings, NoObserver, PlaceTask, run_insert, run_place,
};
use copre_motion::{IkConfig, IkSolver};
use copre_planner::State;
use copre_planner::primitives::PrimitiveConfig;
use copre_robot::math::{Isometry3, Matrix3, UnitQuaternion, Vector3};
use copre_robot::{Arm, JointCommand, JointLimits, JointState};
use nalgebra::{Rotation3, Translation3};

/// An arm whose joints are wherever the last command put them, sampled every 32 ms.
struct KinematicArm {
    limits: JointLimits,
    q_rad: Vec<f64>,
    t_secs: f64,
    released: usize,
    commands: usize,
}

impl Arm for KinematicArm {
    fn limits(&self) -> &JointLimits {
        &self.limits
    }

    fn nominal_period_secs(&self) -> f64 {
        0.032
    }

    fn now_secs(&self) -> f64 {
        self.t_secs
    }

    fn read_state(&mut self) -> copre_robot::Result<JointState> {
        self.t_secs += 0.032;
        Ok(JointState {
            t_secs: self.t_secs,
            q_rad: self.q_rad.clone(),
            qd_rad_s: vec![0.0; self.q_rad.len()],
            tau_nm: vec![0.0; self.q_rad.len()],
        })
    }

    fn send_command(&mut self, cmd: &JointCommand) -> copre_robot::Result<()> {
        self.limits.validate_command(cmd)?;
        self.q_rad.clone_from(&cmd.q_rad);
        self.commands += 1;
        Ok(())
    }

    fn release_grasp(&mut self) -> copre_robot::Result<()> {
        self.released += 1;
        Ok(())
    }
}

fn fingers_down() -> UnitQuaternion {
    let x = -Vector3::z();
    let z = Vector3::x();
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(Matrix3::from_columns(
        &[x, z.cross(&x), z],
    )))
}

fn held(half_extents_m: [f64; 3], along_m: f64) -> HeldObject {
    HeldObject {
        half_extents_m,
        tip_from_object: Isometry3::from_parts(
            Translation3::new(along_m, 0.0, 0.0),
            UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
                Matrix3::from_columns(&[Vector3::z(), Vector3::y(), -Vector3::x()]),
            )),
        ),
    }
}

/// The cup scene's placement as the robot believes it: a 4 cm block carried 5.5 cm above the
/// table to (0.08, 0.25) m, two rings of alternative spots.
fn place_task() -> PlaceTask {
    PlaceTask {
        goal_xy_m: [0.08, 0.25],
        table_top_z_m: 0.0,
        held: held([0.02; 3], 0.026),
        tool_rotation: fingers_down(),
        transport_clearance_m: 0.055,
        release_clearance_m: 0.002,
        approach_run_m: 0.10,
        ring_radii_m: vec![0.05, 0.09],
        spots_per_ring: 8,
        primitives: PrimitiveConfig::default(),
        depart_m: 0.05,
    }
}

fn arm_at(start: &Isometry3) -> (KinematicArm, ArmSetup, Vec<f64>) {
    let chain = copre_robot::models::arx_l5().unwrap();
    let seed = [1.57, 1.57, 0.91, -0.91, 0.0, 1.57];
    let q0 = IkSolver::new(&chain, IkConfig::default())
        .solve(start, &seed)
        .q_rad;
    let setup = ArmSetup {
        kp: vec![80.0, 70.0, 70.0, 30.0, 30.0, 20.0],
        kd: vec![2.0, 2.0, 2.0, 1.0, 1.0, 0.7],
        command_lead_secs: 0.032,
        ik: IkConfig::default(),
        chain: chain.clone(),
    };
    let arm = KinematicArm {
        limits: chain.limits(),
        q_rad: q0.clone(),
        t_secs: 0.0,
        released: 0,
        commands: 0,
    };
    (arm, setup, q0)
}

#[test]
fn placement_retries_after_two_stops_and_places_on_a_plain_arm() {
    let task = place_task();
    let (mut arm, setup, q0) = arm_at(&task.start_tip());
    let settings = LoopSettings {
        max_attempts: 5,
        rehearsal_stops: 2,
        rehearsal_seed: 3,
    };
    let report = run_place(
        &mut arm,
        &mut NoObserver,
        &setup,
        &q0,
        None,
        &task,
        &settings,
    )
    .unwrap();
    assert!(
        matches!(report.final_state, State::Done(_)),
        "{}",
        report.final_state
    );
    assert_eq!((report.attempts, report.contacts), (3, 2));
    assert!(report.released);
    assert_eq!(arm.released, 1);
    // The third attempt went to another spot than the goal: the block ends where the arm put it.
    let tip = setup.chain.tool_pose(&arm.q_rad);
    let block = (tip * task.held.tip_from_object).translation.vector;
    let goal = task.goal().translation.vector;
    assert!((block.xy() - goal.xy()).norm() > 0.04, "{block} vs {goal}");
    assert!(arm.commands > 100);
}

#[test]
fn insertion_without_a_detector_runs_to_depth_on_a_plain_arm() {
    let task = InsertTask {
        believed_gap_y_m: 0.25,
        front_x_m: 0.06,
        insert_depth_m: 0.05,
        table_top_z_m: 0.0,
        clearance_m: 0.005,
        held: held([0.040, 0.0075, 0.045], 0.051),
        tool_rotation: fingers_down(),
        pre_insert_m: 0.03,
        lateral_offsets_m: vec![0.0, -0.006, 0.006],
        primitives: PrimitiveConfig {
            insert_speed_m_s: 0.02,
            ..PrimitiveConfig::default()
        },
        settle_secs: 0.3,
        max_correction_m: 0.015,
        correct_speed_m_s: 0.01,
        depth_tolerance_m: 0.005,
        depart_m: 0.04,
        entry: None,
        gap: None,
    };
    let (mut arm, setup, q0) = arm_at(&task.start_tip());
    let settings = LoopSettings::new(3);
    let report = run_insert(
        &mut arm,
        &mut NoObserver,
        &setup,
        &q0,
        None,
        &task,
        &settings,
    )
    .unwrap();
    assert!(
        matches!(report.final_state, State::Done(_)),
        "{}",
        report.final_state
    );
    assert_eq!((report.attempts, report.contacts, arm.released), (1, 0, 1));
    // Two rehearsal stops: the third of the three offsets is inserted.
    let (mut arm, setup, q0) = arm_at(&task.start_tip());
    let settings = LoopSettings {
        max_attempts: 3,
        rehearsal_stops: 2,
        rehearsal_seed: 1,
    };
    let report = run_insert(
        &mut arm,
        &mut NoObserver,
        &setup,
        &q0,
        None,
        &task,
        &settings,
    )
    .unwrap();
    assert!(
        matches!(report.final_state, State::Done(_)),
        "{}",
        report.final_state
    );
    assert_eq!((report.attempts, report.contacts), (3, 2));
}

#[test]
fn an_arm_without_a_gripper_stops_the_episode_with_an_error() {
    struct NoGripper(KinematicArm);
    impl Arm for NoGripper {
        fn limits(&self) -> &JointLimits {
            self.0.limits()
        }
        fn nominal_period_secs(&self) -> f64 {
            self.0.nominal_period_secs()
        }
        fn now_secs(&self) -> f64 {
            self.0.now_secs()
        }
        fn read_state(&mut self) -> copre_robot::Result<JointState> {
            self.0.read_state()
        }
        fn send_command(&mut self, cmd: &JointCommand) -> copre_robot::Result<()> {
            self.0.send_command(cmd)
        }
    }
    let task = PlaceTask {
        ring_radii_m: vec![0.05],
        spots_per_ring: 4,
        ..place_task()
    };
    let (arm, setup, q0) = arm_at(&task.start_tip());
    let mut arm = NoGripper(arm);
    let err = run_place(
        &mut arm,
        &mut NoObserver,
        &setup,
        &q0,
        None,
        &task,
        &LoopSettings::new(2),
    )
    .unwrap_err();
    // The arm's own error is the source: nothing but the arm knows what it lacks.
    let source = std::error::Error::source(&err).map(ToString::to_string);
    assert!(
        matches!(err, copre_manip::Error::Arm(_))
            && source.as_deref().is_some_and(|s| s.contains("no gripper")),
        "{err}: {source:?}"
    );
}
