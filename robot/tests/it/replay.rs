//! `ReplayArm`: an `Arm` over a recording returns the logged samples in order, pairs each with
//! the logged command, records (and validates) what is sent, and ends with an error.

use copre_robot::models::ARX_L5_URDF;
use copre_robot::recording::{RecordingMeta, RecordingWriter};
use copre_robot::replay::ReplayArm;
use copre_robot::{Arm, Error, JointCommand, JointState};

fn meta() -> RecordingMeta {
    RecordingMeta {
        robot: "arx_l5".into(),
        joint_names: (1..=6).map(|j| format!("joint{j}")).collect(),
        sample_period_secs: 0.032,
        producer: "test".into(),
        extra: Default::default(),
    }
}

fn state(k: usize) -> JointState {
    let x = k as f64;
    JointState {
        t_secs: 0.032 * x,
        q_rad: (0..6).map(|j| 0.01 * x + j as f64 * 0.1).collect(),
        qd_rad_s: vec![0.1 * x; 6],
        tau_nm: vec![-0.5 * x; 6],
    }
}

#[test]
fn replay_returns_the_logged_samples_in_order_then_ends() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("log.mcap");
    let mut w = RecordingWriter::create(&path, &meta(), Some(ARX_L5_URDF)).unwrap();
    let cmd = |k: usize| {
        JointCommand::hold(
            vec![0.02 * k as f64; 6],
            vec![80.0; 6],
            vec![2.0 + k as f64; 6],
        )
    };
    for k in 0..5 {
        w.write_command(0.032 * k as f64, &cmd(k)).unwrap();
        w.write_state(&state(k)).unwrap();
    }
    w.finish().unwrap();

    let mut arm = ReplayArm::open(&path).unwrap();
    assert_eq!(arm.joint_names(), meta().joint_names);
    assert_eq!(arm.nominal_period_secs(), 0.032);
    assert_eq!(arm.remaining(), 5);
    // The URDF's limits: joint2 ≤ 3.50 rad.
    assert_eq!(arm.limits().joints[1].upper_rad, 3.5);
    assert!(arm.logged_command().is_none());
    for k in 0..5 {
        let s = arm.read_state().unwrap();
        assert_eq!(s, state(k));
        assert_eq!(arm.logged_command(), Some(&cmd(k)));
        // Sent commands are validated and kept with the sample time; the log is unchanged.
        arm.send_command(&cmd(9)).unwrap();
    }
    assert_eq!(arm.sent_commands().len(), 5);
    assert!((arm.sent_commands()[4].0 - 0.128).abs() < 1e-12);
    let mut bad = cmd(0);
    bad.q_rad[1] = 4.0;
    assert!(matches!(
        arm.send_command(&bad),
        Err(Error::OutOfLimit { .. })
    ));
    assert_eq!(
        arm.sent_commands().len(),
        5,
        "a refused command is not recorded"
    );
    let end = arm.read_state().unwrap_err().to_string();
    assert!(end.contains("the log has ended after 5 samples"), "{end}");
    arm.rewind();
    assert_eq!(arm.read_sample().unwrap().state, state(0));
}

#[test]
fn replay_without_a_urdf_has_unbounded_limits() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bare.mcap");
    let mut w = RecordingWriter::create(&path, &meta(), None).unwrap();
    w.write_command(
        0.0,
        &JointCommand::hold(vec![0.0; 6], vec![0.0; 6], vec![0.0; 6]),
    )
    .unwrap();
    w.write_state(&state(0)).unwrap();
    w.finish().unwrap();
    let mut arm = ReplayArm::open(&path).unwrap();
    arm.send_command(&JointCommand::hold(
        vec![100.0; 6],
        vec![1.0; 6],
        vec![1.0; 6],
    ))
    .unwrap();
    assert_eq!(arm.read_state().unwrap(), state(0));
}
