//! The arm in its scene: holding, tracking, pushing, staying clear of the table, and the SDK's
//! over-current protection, through the whole loop (plant, motors, controller, engine, readout,
//! user loop).

use copre_motion::{IkConfig, IkSolver};
use copre_robot::{Arm, JointCommand, Payload};
use copre_sim::sdk::{DampingCause, SdkMode};
use copre_sim::trial::{TrialKind, TrialSpec, run_trial, start_configuration};
use copre_sim::workcell::Workcell;
use copre_sim::{PAPER_SLIDING_RESISTANCE_N, RobotKind, SimArm, SimArmConfig, paper_stacks};

/// An arm at the push path's hover pose, holding it with the cell's gains, drifts less than
/// 0.5 mm between 1 s and 5 s (after the start-up transient of the model error; measured
/// ≈ 0.1 mm), and sits within 5 mm of the commanded pose (gravity-compensation error of the
/// nominal model and friction over the joint stiffness; measured 0.5–1.5 mm). The G1's torso
/// sways meanwhile.
#[test]
fn arm_holds_a_pose_with_gravity_compensation() {
    for robot in [RobotKind::Arx, RobotKind::G1] {
        let cell = Workcell::of(robot);
        let nominal = copre_sim::sim_arm::nominal_chain(robot).unwrap();
        let solver = IkSolver::new(&nominal, IkConfig::default());
        let pose = *cell.push_path(0.04).start();
        let q0 = start_configuration(&cell, &solver, &pose).unwrap();
        let mut config = SimArmConfig::new(robot, 3, 4, q0.clone());
        config.scene = cell.scene_config(&config.scene);
        let mut arm = SimArm::new(config).unwrap();
        let cmd = JointCommand::hold(q0, cell.kp.clone(), cell.kd.clone());
        let mut at_1s = None;
        while arm.t_secs() < 5.0 {
            arm.read_state().unwrap();
            arm.send_command(&cmd).unwrap();
            if at_1s.is_none() && arm.t_secs() >= 1.0 {
                at_1s = Some(arm.world_from_tip().translation.vector);
            }
        }
        let end = arm.world_from_tip().translation.vector;
        let drift = (end - at_1s.unwrap()).norm();
        let offset = (end - pose.translation.vector).norm();
        assert!(drift < 5e-4, "{robot:?}: drifted {:.3} mm", drift * 1e3);
        assert!(
            offset < 5e-3,
            "{robot:?}: {:.2} mm off the pose",
            offset * 1e3
        );
        assert!(arm.true_qd_rad_s().iter().all(|v| v.abs() < 0.01));
    }
}

/// The task-matched path at 0.04 m/s is tracked during the push within 5 mm RMS on the ARX and
/// 3 mm on the G1 (measured 3.3 and 1.8 mm: the SDK's interpolation and the motors' PD lag, the
/// nominal model's gravity error, and on the ARX the gearboxes' load-dependent friction, which
/// the L5's soft position gains leave as lag: 1.6 mm without it, 4.8 mm at 15 % loss per
/// stage), and neither it nor a broad run touches anything: no engine contact, every link
/// and the end effector above the table (the engine does not resist the table, so this is checked
/// geometrically).
#[test]
fn contact_free_runs_track_and_touch_nothing() {
    for (robot, rms_bound) in [(RobotKind::Arx, 5e-3), (RobotKind::G1, 3e-3)] {
        let task = run_trial(
            &TrialSpec::new(robot, TrialKind::TaskMatched { speed_m_s: 0.04 }, 1, 2),
            None,
        )
        .unwrap();
        let rms = task.push_tracking_rms_m.unwrap();
        eprintln!("{robot:?}: push tracking {:.2} mm RMS", rms * 1e3);
        assert!(
            rms < rms_bound,
            "{robot:?}: tracking {:.2} mm RMS",
            rms * 1e3
        );
        let broad = run_trial(
            &TrialSpec::new(
                robot,
                TrialKind::Broad {
                    duration_secs: 20.0,
                },
                1,
                3,
            ),
            None,
        )
        .unwrap();
        for r in [&task, &broad] {
            assert_eq!(r.contact_steps, 0, "{robot:?}");
            assert!(
                r.min_ee_clearance_m > 1e-3 && r.min_link_clearance_m > 1e-3,
                "{robot:?}: {:.2} / {:.2} mm above the table",
                r.min_ee_clearance_m * 1e3,
                r.min_link_clearance_m * 1e3
            );
            assert!(!r.sdk_damping);
        }
        assert!(broad.sim_secs >= 20.0 && broad.samples > 500);
    }
}

/// Pushing the lightest and the heaviest stack at 0.04 m/s, the engine's force on the end
/// effector during the steady push is the stack's sliding resistance within 6 % (measured: ARX
/// +2 to +3 %, G1 within 1 %), the geometric contact reference precedes the engine's contact
/// onset by less than 20 ms, and the stack slides 5–8 cm without tipping (< 2°).
#[test]
fn steady_push_force_is_the_sliding_resistance() {
    let stacks = paper_stacks(9.81, 1.0).unwrap();
    for robot in [RobotKind::Arx, RobotKind::G1] {
        for i in [0, 4] {
            let stack = stacks[i].clone();
            let r = run_trial(
                &TrialSpec::new(
                    robot,
                    TrialKind::Contact {
                        stack,
                        speed_m_s: 0.04,
                    },
                    5,
                    6,
                ),
                None,
            )
            .unwrap();
            let target = PAPER_SLIDING_RESISTANCE_N[i];
            let f = r.steady_push_force_n.unwrap();
            assert!(
                (f - target).abs() < 0.06 * target,
                "{robot:?} stack {i}: push {f:.3} N vs {target} N"
            );
            let (t_ref, onset) = (r.t_ref_secs.unwrap(), r.contact_onset_secs.unwrap());
            assert!(
                (onset - t_ref).abs() < 0.02,
                "{robot:?}: t_ref {t_ref} onset {onset}"
            );
            let travel = r.stack_travel_m.unwrap();
            assert!((0.05..0.08).contains(&travel), "{robot:?}: slid {travel} m");
            assert!(r.stack_max_tilt_rad.unwrap() < 2f64.to_radians());
            assert!(r.min_ee_clearance_m > 0.0, "{robot:?}: into the table");
        }
    }
}

/// Over-current protection in the loop. The L5's readings cannot exceed its default torque
/// limits (the DM field saturates at 18 N·m on a J4340 and 7.6 N·m on a J4310), so this SDK runs
/// with the elbow's limit lowered to 3 N·m, below the ~5 N·m of gravity it holds at the hover
/// pose: the torque command is clipped, the position loop makes up the rest, the reading stays
/// over the limit, and on the 21st reading (42 ms) the SDK latches damping on the elbow: every
/// motor gets kp = 0 and the arm sinks. The same hold with the default limits never trips.
#[test]
fn over_current_enters_damping_in_the_loop() {
    let cell = Workcell::of(RobotKind::Arx);
    let nominal = copre_sim::sim_arm::nominal_chain(RobotKind::Arx).unwrap();
    let solver = IkSolver::new(&nominal, IkConfig::default());
    let pose = *cell.push_path(0.04).start();
    let q0 = start_configuration(&cell, &solver, &pose).unwrap();
    for lowered in [false, true] {
        let mut config = SimArmConfig::new(RobotKind::Arx, 1, 1, q0.clone());
        if lowered {
            config.sdk.torque_max_nm[2] = 3.0;
        }
        let mut arm = SimArm::new(config).unwrap();
        let cmd = JointCommand::hold(q0.clone(), cell.kp.clone(), cell.kd.clone());
        let mut tripped_at = None;
        while arm.t_secs() < 1.0 {
            arm.read_state().unwrap();
            arm.send_command(&cmd).unwrap();
            if tripped_at.is_none() && arm.sdk_mode() != Some(SdkMode::Control) {
                tripped_at = Some(arm.t_secs());
            }
        }
        if !lowered {
            assert_eq!(arm.sdk_mode(), Some(SdkMode::Control));
            continue;
        }
        assert_eq!(
            arm.sdk_mode(),
            Some(SdkMode::Damping(DampingCause::OverCurrent { joint: 2 }))
        );
        // 21 cycles of 2 ms after the first reading over the limit (within the first poll).
        assert!(tripped_at.unwrap() < 0.12, "{tripped_at:?}");
        let copre_sim::controller::Controller::Arx(c) = arm.controller() else {
            panic!("an ARX arm has an ARX controller");
        };
        // kp 0 exactly; no feed-forward (0 N·m is half an LSB off the 12-bit grid: 4.4 mN·m).
        assert!(
            c.motor_setpoints()
                .iter()
                .all(|sp| sp.kp == 0.0 && sp.tau_ff_nm.abs() < 0.005)
        );
        // Without position control or gravity compensation the arm has sunk.
        let sunk = pose.translation.z - arm.world_from_tip().translation.z;
        assert!(sunk > 0.01, "sank only {sunk} m");
    }
}

/// A payload the models do not know about loads the plant only: holding a pose with 0.2 kg in the
/// gripper, the motors' torque differs from the run without it by the payload's gravity torque
/// (the chain with the payload minus the chain without it) within the friction torques the
/// gearbox holds at rest in the two runs (measured: joint 2 −0.408 N·m against −0.471 N·m, the
/// gearbox holding 0.113 and 0.038 N·m) plus 5 % of the largest entry, and its mass is refused
/// outside [0, 2] kg.
#[test]
fn a_payload_adds_its_gravity_torque_to_the_plant_only() {
    let robot = RobotKind::Arx;
    let cell = Workcell::of(robot);
    let nominal = copre_sim::sim_arm::nominal_chain(robot).unwrap();
    let solver = IkSolver::new(&nominal, IkConfig::default());
    let pose = *cell.push_path(0.04).start();
    let q0 = start_configuration(&cell, &solver, &pose).unwrap();
    let payload = Payload::at_tip(0.2, 0.03);
    let held_torques = |payload: Option<Payload>| {
        let mut config = SimArmConfig::new(robot, 3, 4, q0.clone());
        config.scene = cell.scene_config(&config.scene);
        config.payload = payload;
        let mut arm = SimArm::new(config).unwrap();
        let cmd = JointCommand::hold(q0.clone(), cell.kp.clone(), cell.kd.clone());
        let mut sum = vec![0.0; q0.len()];
        let mut n = 0.0;
        while arm.t_secs() < 3.0 {
            arm.read_state().unwrap();
            arm.send_command(&cmd).unwrap();
            if arm.t_secs() > 2.0 {
                for (s, t) in sum.iter_mut().zip(arm.motor_torques_nm()) {
                    *s += t;
                }
                n += 1.0;
            }
        }
        (
            sum.iter().map(|s| s / n).collect::<Vec<f64>>(),
            arm.true_q_rad().to_vec(),
            arm.plant().coulomb_torques_nm(),
        )
    };
    let (without, _, hold0) = held_torques(None);
    let (with, q, hold1) = held_torques(Some(payload));
    let plant = copre_sim::sim_arm::plant_chain(robot, 3).unwrap();
    let g = copre_robot::math::Vector3::new(0.0, 0.0, -9.81);
    let expected: Vec<f64> = copre_sim::sim_arm::plant_with_payload(&plant, &payload)
        .unwrap()
        .gravity_torques(&q, &g)
        .iter()
        .zip(plant.gravity_torques(&q, &g).iter())
        .map(|(a, b)| a - b)
        .collect();
    let scale = expected.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    assert!(scale > 0.1, "the payload's gravity torque: {expected:?}");
    for (j, e) in expected.iter().enumerate() {
        let got = with[j] - without[j];
        assert!(
            (got - e).abs() < hold1[j].abs() + hold0[j].abs() + 0.05 * scale,
            "joint {j}: Δτ {got:.4} N·m against {e:.4} N·m (Coulomb {:.3})",
            hold1[j]
        );
    }
    for bad in [-0.1, 2.5, f64::NAN] {
        assert!(
            copre_sim::sim_arm::plant_with_payload(&plant, &Payload::at_tip(bad, 0.0)).is_err()
        );
    }
}
