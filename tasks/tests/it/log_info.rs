//! `copre log info` on a recording written by `copre_robot::recording::RecordingWriter`.

// clippy.toml allows unwrap inside #[test] functions only; the helpers here are test code too.
#![allow(clippy::unwrap_used)]

use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Output};

use copre_robot::recording::{RecordingMeta, RecordingWriter};
use copre_robot::{JointCommand, JointState, Sample};

fn log_info(file: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_copre"))
        .args(["log", "info"])
        .arg(file)
        .output()
        .unwrap()
}

fn text(out: &[u8]) -> String {
    String::from_utf8_lossy(out).into_owned()
}

/// 41 samples at 100 Hz: a 50 ms gap before sample 20, and sample 27 repeats the time of 26.
fn write_recording(path: &Path) {
    let meta = RecordingMeta {
        robot: "arx_l5".into(),
        joint_names: (1..=6).map(|i| format!("joint{i}")).collect(),
        sample_period_secs: 0.01,
        producer: "log_info test".into(),
        extra: BTreeMap::from([("seed".into(), "17".into())]),
    };
    let mut w = RecordingWriter::create(path, &meta, Some("<robot name=\"arx_l5\"/>")).unwrap();
    let mut steps: Vec<usize> = (0..20).chain(24..44).collect();
    steps.insert(27, 30);
    for &k in &steps {
        let t = k as f64 * 0.01;
        let q = vec![0.1 * t; 6];
        let state = JointState {
            t_secs: t,
            q_rad: q.clone(),
            qd_rad_s: vec![0.1; 6],
            tau_nm: vec![0.5; 6],
        };
        let command = JointCommand::hold(q, vec![20.0; 6], vec![1.0; 6]);
        w.write_sample(&Sample { state, command }).unwrap();
    }
    w.write_contact_wrench(0.2, "world", [1.5, 0.0, 0.0], [0.0; 3])
        .unwrap();
    w.finish().unwrap();
}

#[test]
fn log_info_prints_channels_metadata_and_timing() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    write_recording(&path);
    let out = log_info(&path);
    let stdout = text(&out.stdout);
    assert!(out.status.success(), "stderr: {}", text(&out.stderr));
    for want in [
        "run.mcap",
        "/joint_states",
        "/joint_commands",
        "/joint_command_gains",
        "/robot_description",
        "/ground_truth/contact_wrench",
        "sensor_msgs/msg/JointState",
        "geometry_msgs/msg/WrenchStamped",
        "metadata `copre`",
        "arx_l5",
        "log_info test",
        "seed",
        "41 samples of 6 joints",
        "commands: recorded with gains",
        "median period 10.000 ms (100.00 Hz)",
        "gaps (> 1.5 × median): 1",
        "before sample 20 (t = 0.240000 s): 50.000 ms",
        "duplicate timestamps: 1",
        "sample 27 (t = 0.300000 s)",
        "timestamps going back: none",
    ] {
        assert!(stdout.contains(want), "missing {want:?} in\n{stdout}");
    }
    // The states' row: 41 messages from 0 to 0.43 s.
    let row = stdout
        .lines()
        .find(|l| l.trim_start().starts_with("/joint_states "))
        .unwrap();
    let cols: Vec<&str> = row.split_whitespace().collect();
    assert_eq!(cols[2..5], ["41", "0.000", "0.430"], "{row}");
}

#[test]
fn log_info_on_a_bad_or_missing_file_exits_2_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cut.mcap");
    write_recording(&path);
    let bytes = std::fs::read(&path).unwrap();
    std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
    let out = log_info(&path);
    assert_eq!(out.status.code(), Some(2), "stdout: {}", text(&out.stdout));
    let stderr = text(&out.stderr);
    assert!(
        stderr.contains("cut.mcap") && stderr.contains("MCAP"),
        "{stderr}"
    );
    let out = log_info(&dir.path().join("missing.mcap"));
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("missing.mcap"));
}
