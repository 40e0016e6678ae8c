//! The real ARX driver (`copre_robot::arx::ArxDriver`) over the virtual bus: the SDK loop holds a
//! pose and tracks a trajectory through the MIT frames, the frames are spaced as the SDK spaces
//! them, and the safety paths (lost feedback, motor faults, refused commands, gripper over-current,
//! a silent motor at connect, a missing interface) end where they must.

// clippy.toml allows unwrap inside #[test] functions only; the helpers here are test code too.
#![allow(clippy::unwrap_used)]

use copre_robot::arx::frames::decode_command;
use copre_robot::arx::{
    ArxDriver, ArxDriverConfig, ArxModel, DampingCause, SdkMode, open_socketcan,
};
use copre_robot::motor_codec::MotorKind;
use copre_robot::{Arm, Error, JointCommand, models};
use copre_sim::virtual_bus::{VirtualArxBus, VirtualArxBusConfig};

/// A pose of the ARX workcell's hover height, away from the joint limits.
const Q0: [f64; 6] = [0.0, 0.9, 0.7, -1.0, 0.0, 0.0];

fn driver(model: ArxModel, q0: &[f64]) -> ArxDriver<VirtualArxBus> {
    let bus = VirtualArxBus::new(VirtualArxBusConfig::new(model, 3, 4, q0.to_vec())).unwrap();
    ArxDriver::connect(bus, models::arx_l5().unwrap(), ArxDriverConfig::new(model)).unwrap()
}

fn hold(q: &[f64]) -> JointCommand {
    let c = ArxModel::L5.sdk_config();
    JointCommand::hold(q.to_vec(), c.default_kp, c.default_kd)
}

/// Holding the start pose for 3 s with the SDK's default gains: every joint stays within
/// 0.01 rad of it (the nominal model's gravity error and friction over kp 30–80; measured
/// 0.0013 rad), all seven motors answer every cycle, and no deadline is missed on the
/// simulated clock. Both arms: the L5 (Damiao frames) and the X5 (Encos frames on joints 1–3).
#[test]
fn driver_holds_a_pose_over_the_virtual_bus() {
    for model in [ArxModel::L5, ArxModel::X5] {
        let mut arm = driver(model, &Q0);
        let cmd = hold(&Q0);
        let wall = std::time::Instant::now();
        let mut worst: f64 = 0.0;
        while arm.latest().t_secs < 3.0 {
            let s = arm.read_state().unwrap();
            arm.send_command(&cmd).unwrap();
            for (q, q0) in s.q_rad.iter().zip(Q0) {
                worst = worst.max((q - q0).abs());
            }
        }
        let per_cycle_us = wall.elapsed().as_secs_f64() / arm.cycles() as f64 * 1e6;
        println!(
            "{model:?}: worst hold error {worst:.5} rad over {} cycles, {per_cycle_us:.1} µs wall \
             per 2 ms cycle (driver + virtual bus + plant)",
            arm.cycles()
        );
        assert!(worst < 0.01, "{model:?}: hold error {worst} rad");
        assert_eq!(arm.mode(), SdkMode::Control);
        assert_eq!(arm.missed_deadlines(), 0);
        let report = arm.cycle().unwrap();
        assert_eq!(report.replies, 7, "{model:?}");
        assert!(arm.bus().is_enabled(8));
        // The true plant agrees with the reading to the readout's quantisation.
        let truth = arm.bus().world().plant().q_rad().to_vec();
        for (t, r) in truth.iter().zip(&arm.latest().q_rad) {
            assert!(
                (t - r).abs() < 2e-3,
                "{truth:?} vs {:?}",
                arm.latest().q_rad
            );
        }
    }
}

/// A 0.5 Hz sine of 0.2 rad on joints 1 and 2, streamed every 32 ms with its velocity: the
/// measured joints follow the command with an RMS error below 0.02 rad (the SDK reaches each
/// target one period after it was sent, 0.2·π·32 ms ≈ 0.02 rad of lag at the fastest, plus
/// the PD's own lag; measured ≈ 0.01 rad).
#[test]
fn driver_tracks_a_trajectory() {
    let mut arm = driver(ArxModel::L5, &Q0);
    let w = std::f64::consts::PI;
    let mut sq = 0.0;
    let mut n = 0;
    let mut cmd = hold(&Q0);
    while arm.latest().t_secs < 4.0 {
        let s = arm.read_state().unwrap();
        if s.t_secs > 1.0 {
            for j in 0..2 {
                let e = s.q_rad[j] - cmd.q_rad[j];
                sq += e * e;
                n += 1;
            }
        }
        let t = s.t_secs + arm.nominal_period_secs();
        for (j, q0) in Q0.iter().enumerate().take(2) {
            cmd.q_rad[j] = q0 + 0.2 * (w * t).sin();
            cmd.qd_rad_s[j] = 0.2 * w * (w * t).cos();
        }
        arm.send_command(&cmd).unwrap();
    }
    let rms = (sq / n as f64).sqrt();
    assert!(rms < 0.02, "tracking RMS {rms} rad");
    assert_eq!(arm.mode(), SdkMode::Control);
}

/// One cycle on the bus: seven MIT frames to ids 1, 2, 4, 5, 6, 7, 8 in that order, 150 µs
/// apart, each cycle 2 ms after the last; the frames carry the SDK's output (the hold position,
/// kp 80 on joint 1 through the 12-bit field: 80·4095/500 = 655.2 → 655).
#[test]
fn frames_are_spaced_as_the_sdk_spaces_them() {
    let mut arm = driver(ArxModel::L5, &Q0);
    arm.send_command(&hold(&Q0)).unwrap();
    arm.cycle().unwrap();
    arm.bus_mut().log_frames(true);
    arm.cycle().unwrap();
    arm.cycle().unwrap();
    let frames = arm.bus().sent_frames().to_vec();
    assert_eq!(frames.len(), 14);
    let ids: Vec<u16> = frames[..7].iter().map(|(_, f)| f.id).collect();
    assert_eq!(ids, [1, 2, 4, 5, 6, 7, 8]);
    for k in 1..7 {
        let dt = frames[k].0 - frames[k - 1].0;
        assert!((dt - 150e-6).abs() < 1e-9, "frame {k}: {dt}");
    }
    assert!((frames[7].0 - frames[0].0 - 0.002).abs() < 1e-9);
    let sp = decode_command(MotorKind::DmJ4340, &frames[0].1).unwrap();
    assert!((sp.kp - 655.0 * 500.0 / 4095.0).abs() < 1e-3, "{}", sp.kp);
    assert!((sp.q_rad - Q0[0]).abs() < 25.0 / 65535.0);
}

/// A motor that stops answering (joint 3, CAN id 4) damps the arm once more than
/// `max_missed_cycles` (5) cycles pass without its feedback: the 6th cycle after the silence
/// trips, and every motor then gets kp 0 with the SDK's damping kd (joint 2: 2 × 3 = 6, which
/// the DM frame's 0..5 kd range clamps to 5, as on the real arm).
#[test]
fn lost_feedback_puts_the_arm_into_damping() {
    let mut arm = driver(ArxModel::L5, &Q0);
    arm.send_command(&hold(&Q0)).unwrap();
    for _ in 0..10 {
        arm.cycle().unwrap();
    }
    arm.bus_mut().set_silent(4, true);
    let mut tripped = None;
    for k in 1..=10 {
        let r = arm.cycle().unwrap();
        if tripped.is_none() && r.mode != SdkMode::Control {
            tripped = Some(k);
        }
    }
    assert_eq!(tripped, Some(7), "cycle of the trip");
    assert_eq!(
        arm.mode(),
        SdkMode::Damping(DampingCause::LostFeedback { joint: 2 })
    );
    let sp = arm.bus().applied(2).unwrap();
    assert_eq!(sp.kp, 0.0);
    assert_eq!(sp.kd, 5.0);
    // Commands are refused in damping; nothing is sent.
    let e = arm.send_command(&hold(&Q0)).unwrap_err();
    assert!(matches!(e, Error::Arm { .. }), "{e}");
}

/// A motor reporting a fault code (DM 0xA, over-current) damps the arm in the next cycle.
#[test]
fn motor_fault_code_puts_the_arm_into_damping() {
    let mut arm = driver(ArxModel::L5, &Q0);
    arm.cycle().unwrap();
    arm.bus_mut().set_motor_error(6, Some(0xA));
    arm.cycle().unwrap();
    arm.cycle().unwrap();
    assert_eq!(
        arm.mode(),
        SdkMode::Damping(DampingCause::MotorFault {
            joint: 4,
            code: 0xA
        })
    );
}

/// A command outside the limits is refused with the joint and the limit named, and nothing
/// reaches the motors: the SDK's target and the applied setpoints stay as they were.
#[test]
fn out_of_limit_commands_are_refused_and_not_sent() {
    let mut arm = driver(ArxModel::L5, &Q0);
    arm.send_command(&hold(&Q0)).unwrap();
    arm.read_state().unwrap();
    let before = arm.bus().applied(1).unwrap();
    let mut bad = hold(&Q0);
    bad.q_rad[1] = 3.6; // joint2 upper limit 3.50
    match arm.send_command(&bad) {
        Err(Error::OutOfLimit { joint, field, .. }) => {
            assert_eq!((joint.as_str(), field), ("joint2", "q_rad"));
        }
        other => panic!("expected OutOfLimit, got {other:?}"),
    }
    let mut nan = hold(&Q0);
    nan.tau_ff_nm[0] = f64::NAN;
    assert!(matches!(
        arm.send_command(&nan),
        Err(Error::NotFinite { .. })
    ));
    arm.read_state().unwrap();
    let after = arm.bus().applied(2).unwrap();
    assert!((after.q_rad - Q0[1]).abs() < 1e-3, "{after:?}");
    assert_eq!(before.kp, arm.bus().applied(1).unwrap().kp);
}

/// The gripper held 5 rad away from where it is saturates its torque (kp 5 × 5 rad = 25 field
/// units, clamped at 18 → 7.6 N·m read, above 1.5 N·m): the SDK's over-current rule damps the
/// arm after more than 20 consecutive cycles over the limit (the reading lags its cycle by one).
/// The driver's gripper speed limit is lifted here so that the target jumps at once.
#[test]
fn gripper_over_current_damps_after_20_cycles() {
    let bus =
        VirtualArxBus::new(VirtualArxBusConfig::new(ArxModel::L5, 3, 4, Q0.to_vec())).unwrap();
    let config = ArxDriverConfig {
        gripper_speed_rad_s: f64::INFINITY,
        ..ArxDriverConfig::new(ArxModel::L5)
    };
    let mut arm = ArxDriver::connect(bus, models::arx_l5().unwrap(), config).unwrap();
    arm.send_command(&hold(&Q0)).unwrap();
    arm.cycle().unwrap();
    arm.set_gripper_target(5.0);
    let mut tripped = None;
    for k in 1..=40 {
        let r = arm.cycle().unwrap();
        if tripped.is_none() && r.mode != SdkMode::Control {
            tripped = Some(k);
        }
    }
    let k = tripped.expect("damping");
    assert!((21..=23).contains(&k), "tripped at cycle {k}");
    assert_eq!(
        arm.mode(),
        SdkMode::Damping(DampingCause::OverCurrent { joint: 6 })
    );
}

/// Opening the gripper to let go of a grasp goes at the SDK's gripper speed: no over-current, the
/// arm stays in control, and the gripper reaches the open position.
#[test]
fn releasing_a_grasp_opens_the_gripper_without_tripping_the_arm() {
    let mut arm = driver(ArxModel::L5, &Q0);
    arm.send_command(&hold(&Q0)).unwrap();
    arm.read_state().unwrap();
    arm.release_grasp().unwrap();
    while arm.latest().t_secs < 1.0 {
        arm.read_state().unwrap();
        arm.send_command(&hold(&Q0)).unwrap();
    }
    assert_eq!(arm.mode(), SdkMode::Control);
    let g = arm.gripper().unwrap();
    assert!((g.q_rad - 5.03).abs() < 0.1, "{g:?}");
}

/// A motor that never answers makes `connect` fail naming it; a missing interface names the
/// interface and how to bring it up.
#[test]
fn connect_names_silent_motors_and_missing_interfaces() {
    let mut bus =
        VirtualArxBus::new(VirtualArxBusConfig::new(ArxModel::L5, 1, 1, Q0.to_vec())).unwrap();
    bus.set_silent(5, true);
    let e = ArxDriver::connect(
        bus,
        models::arx_l5().unwrap(),
        ArxDriverConfig::new(ArxModel::L5),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("motor(s) 5 (Damiao DM-J4310)") && e.contains("did not answer"),
        "{e}"
    );
    let e = open_socketcan("copre_nocan0").err().unwrap().to_string();
    assert!(
        e.contains("`copre_nocan0`") && e.contains("no such network interface"),
        "{e}"
    );
}

/// Disabling damps for one cycle, then sends the Damiao disable frame: the motors go passive.
#[test]
fn disable_leaves_the_motors_passive() {
    let arm = driver(ArxModel::L5, &Q0);
    let bus = arm.disable().unwrap();
    for id in [1, 2, 4, 5, 6, 7, 8] {
        assert!(!bus.is_enabled(id), "motor {id}");
    }
}
