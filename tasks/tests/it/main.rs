//! Integration tests of the `copre` and `tasks` binaries, run as a user would run them.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn copre(args: &[&str]) -> Output {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    Command::new(env!("CARGO_BIN_EXE_copre"))
        .args(args)
        .current_dir(root)
        .output()
        .expect("the copre binary runs")
}

/// Runs `tasks ARGS` in `dir` (the repository root when `None`).
fn tasks_in(dir: Option<&Path>, args: &[&str]) -> Output {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    Command::new(env!("CARGO_BIN_EXE_tasks"))
        .args(args)
        .current_dir(dir.unwrap_or(&root))
        .output()
        .expect("the tasks binary runs")
}

fn tasks(args: &[&str]) -> Output {
    tasks_in(None, args)
}

fn text(out: &[u8]) -> String {
    String::from_utf8_lossy(out).into_owned()
}

/// Runs `copre ARGS`, asserts exit code 2 (a usage error), no panic, and that stderr holds
/// every one of `want`.
fn refused(args: &[&str], want: &[&str]) {
    let out = copre(args);
    let stderr = text(&out.stderr);
    assert_eq!(
        out.status.code(),
        Some(2),
        "copre {args:?}\nstdout: {}\nstderr: {stderr}",
        text(&out.stdout)
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    for w in want {
        assert!(stderr.contains(w), "{w:?} missing in: {stderr}");
    }
}

/// A path as the `&str` a command line takes.
fn s(p: &Path) -> &str {
    p.to_str().expect("a UTF-8 path")
}

/// Runs `copre ARGS` and returns its stdout and stderr together, failing the test with both when
/// it fails.
fn copre_ok(args: &[&str]) -> String {
    let out = copre(args);
    let both = format!("{}{}", text(&out.stdout), text(&out.stderr));
    assert!(out.status.success(), "copre {args:?} failed:\n{both}");
    both
}

/// Records the quick ARX protocol into `dir/data` (seed 1), trains CoPRE on it for `epochs`
/// epochs into `dir/model` and calibrates it under zero alarms, as a user runs it. Returns the
/// data and model folders and the outputs of `train` and `calibrate`.
fn quick_arx_model(dir: &Path, epochs: usize) -> (PathBuf, PathBuf, String, String) {
    let data = dir.join("data");
    let model = dir.join("model");
    let (data_s, model_s) = (
        data.to_str().expect("a UTF-8 path"),
        model.to_str().expect("a UTF-8 path"),
    );
    copre_ok(&[
        "sim",
        "record",
        "--robot",
        "arx",
        "--out",
        data_s,
        "--seed",
        "1",
        "--profile",
        "quick",
    ]);
    let epochs = epochs.to_string();
    let train = copre_ok(&[
        "train", "--data", data_s, "--out", model_s, "--epochs", &epochs,
    ]);
    let calibrate = copre_ok(&[
        "calibrate",
        "--model",
        model_s,
        "--data",
        data_s,
        "--rule",
        "zero-alarm",
    ]);
    (data, model, train, calibrate)
}

#[test]
fn model_check_prints_the_arx_l5() {
    let out = copre(&["model", "check", "robot/models/arx_l5.urdf"]);
    let stdout = text(&out.stdout);
    assert!(out.status.success(), "stderr: {}", text(&out.stderr));
    for want in [
        "joint1",
        "joint6",
        "revolute",
        "base_link -> eef_link",
        "total mass",
        "tool pose",
        "gravity torques",
    ] {
        assert!(stdout.contains(want), "missing {want:?} in\n{stdout}");
    }
    // The zero-pose tool position of robots.md §1.7(e).
    assert!(stdout.contains("(0.25270, 0.00005, 0.16350)"), "{stdout}");
}

#[test]
fn model_check_takes_base_tip_and_q() {
    let out = copre(&[
        "model",
        "check",
        "robot/models/g1_right_arm.urdf",
        "--base",
        "torso_link",
        "--tip",
        "right_wrist_yaw_link",
        "--q",
        "-1.57,0,0,0,0,0,0",
    ]);
    let stdout = text(&out.stdout);
    assert!(out.status.success(), "stderr: {}", text(&out.stderr));
    assert!(
        stdout.contains("torso_link -> right_wrist_yaw_link, 7 joints"),
        "{stdout}"
    );
    assert!(
        stdout.contains("-4.5323"),
        "shoulder pitch holding torque at sp = -1.57:\n{stdout}"
    );
}

#[test]
fn garbage_urdf_exits_2_and_names_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let bad: PathBuf = dir.path().join("garbage.urdf");
    std::fs::write(&bad, "<robot name='x'><link name=").unwrap();
    let out = copre(&["model", "check", bad.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2), "stdout: {}", text(&out.stdout));
    let stderr = text(&out.stderr);
    assert!(stderr.contains("garbage.urdf"), "{stderr}");
}

#[test]
fn bad_link_or_q_exits_2() {
    let out = copre(&[
        "model",
        "check",
        "robot/models/arx_l5.urdf",
        "--tip",
        "hand",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("`hand` is not in the model"));
    let out = copre(&["model", "check", "robot/models/arx_l5.urdf", "--q", "0,1"]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = text(&out.stderr);
    assert!(
        stderr.contains("arx_l5.urdf") && stderr.contains("expected 6 values, got 2"),
        "{stderr}"
    );
    let out = copre(&["model", "check", "robot/models/missing.urdf"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("missing.urdf"));
}
mod arx_driver_detector;
mod benchmark_mini;
mod demo_place;
mod detect_cli;
mod fuzz_cli;
mod fuzz_import;
mod hostile_input;
mod hostile_outputs;
mod import_csv;
mod log_check;
mod log_info;
mod logs_benchmark;
mod payload;
mod shipped_models;
mod sim_to_detector;
mod windows_in_seconds;
