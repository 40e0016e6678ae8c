//! `copre train` → `copre calibrate` → `copre detect` on small synthetic recordings.

#![allow(clippy::unwrap_used)]

use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Output};

use copre_robot::recording::{RecordingMeta, RecordingWriter, read_float64_array};
use copre_robot::{JointCommand, JointState, Sample, models};

fn copre(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_copre"))
        .args(args)
        .output()
        .unwrap()
}

fn text(out: &[u8]) -> String {
    String::from_utf8_lossy(out).into_owned()
}

/// 300 samples at 50 Hz of a lagged tracking dynamic on the ARX's six joints, with `push_nm`
/// added to every measured torque from sample 150 on.
fn write_run(path: &Path, seed: u64, push_nm: f64) {
    write_labelled_run(path, seed, push_nm, false);
}

/// As [`write_run`], and with `label` a `/ground_truth/contact_label` that is 1 where the push is.
fn write_labelled_run(path: &Path, seed: u64, push_nm: f64, label: bool) {
    let chain = models::arx_l5().unwrap();
    let meta = RecordingMeta {
        robot: "arx_l5".into(),
        joint_names: chain.joint_names(),
        sample_period_secs: 0.02,
        producer: "detect_cli test".into(),
        extra: BTreeMap::new(),
    };
    let mut w = RecordingWriter::create(path, &meta, Some(chain.urdf_text())).unwrap();
    let mut q = vec![0.0; 6];
    for i in 0..300 {
        let t = i as f64 * 0.02;
        let cmd: Vec<f64> = (0..6)
            .map(|j| 0.5 * (0.9 * t + j as f64 + seed as f64).sin())
            .collect();
        let next: Vec<f64> = q.iter().zip(&cmd).map(|(q, c)| q + 0.3 * (c - q)).collect();
        let qd: Vec<f64> = next.iter().zip(&q).map(|(a, b)| (a - b) / 0.02).collect();
        let push = if i >= 150 { push_nm } else { 0.0 };
        let tau: Vec<f64> = (0..6)
            .map(|j| 3.0 * (cmd[j] - q[j]) - 0.5 * q[j] + push)
            .collect();
        let state = JointState {
            t_secs: t,
            q_rad: q.clone(),
            qd_rad_s: qd,
            tau_nm: tau,
        };
        let command = JointCommand::hold(cmd, vec![10.0; 6], vec![1.0; 6]);
        w.write_sample(&Sample { state, command }).unwrap();
        if label {
            w.write_contact_label(t, i >= 150).unwrap();
        }
        q = next;
    }
    w.finish().unwrap();
}

#[test]
fn train_calibrate_detect_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let data = d.join("data");
    std::fs::create_dir(&data).unwrap();
    for (name, seed) in [("a.mcap", 1), ("b.mcap", 2), ("c.mcap", 3)] {
        write_run(&data.join(name), seed, 0.0);
    }
    let cal = d.join("cal.mcap");
    write_run(&cal, 4, 0.0);
    let contact = d.join("contact.mcap");
    write_run(&contact, 5, 3.0);
    let model = d.join("model");
    let s = |p: &Path| p.to_str().unwrap().to_owned();

    let out = copre(&[
        "train",
        "--data",
        &s(&data),
        "--out",
        &s(&model),
        "--epochs",
        "3",
    ]);
    assert!(out.status.success(), "stderr: {}", text(&out.stderr));
    assert!(
        text(&out.stdout).contains("3 epochs"),
        "{}",
        text(&out.stdout)
    );
    assert!(model.join("config.json").is_file() && model.join("weights.safetensors").is_file());

    // A model-based baseline is fitted, not trained by epochs: no epoch bar, no "0 epochs".
    let fitted = d.join("dynamics");
    let out = copre(&[
        "train",
        "--data",
        &s(&data),
        "--out",
        &s(&fitted),
        "--method",
        "dynamics",
    ]);
    assert!(out.status.success(), "stderr: {}", text(&out.stderr));
    let both = format!("{}{}", text(&out.stdout), text(&out.stderr));
    assert!(both.contains("fitted in"), "{both}");
    assert!(!both.contains("epoch"), "{both}");

    // Bias tracking is fitted on the training runs and stored; a bad time constant is
    // refused before anything is read.
    let tracked = d.join("tracked");
    let out = copre(&[
        "train",
        "--data",
        &s(&data),
        "--out",
        &s(&tracked),
        "--method",
        "dynamics",
        "--track-bias",
        "30",
    ]);
    assert!(out.status.success(), "stderr: {}", text(&out.stderr));
    assert!(
        text(&out.stdout).contains("bias tracking: time constant 30.0 s"),
        "{}",
        text(&out.stdout)
    );
    let config = std::fs::read_to_string(tracked.join("config.json")).unwrap();
    assert!(config.contains("\"bias_tracking\""), "{config}");
    let out = copre(&[
        "train",
        "--data",
        &s(&data),
        "--out",
        &s(&d.join("never")),
        "--track-bias",
        "-1",
    ]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    assert!(text(&out.stderr).contains("--track-bias"));
    assert!(!d.join("never").exists());

    let out = copre(&["detect", "--model", &s(&model), &s(&contact)]);
    assert_eq!(
        out.status.code(),
        Some(2),
        "uncalibrated detect must be refused"
    );
    assert!(
        text(&out.stderr).contains("copre calibrate"),
        "{}",
        text(&out.stderr)
    );

    let out = copre(&[
        "calibrate",
        "--model",
        &s(&model),
        "--data",
        &s(&cal),
        "--rule",
        "fa-budget=1%",
    ]);
    assert!(out.status.success(), "stderr: {}", text(&out.stderr));
    let stdout = text(&out.stdout);
    assert!(
        stdout.contains("threshold γ = ") && stdout.contains("FA_t"),
        "{stdout}"
    );
    // CoPRE's score is an equivalent force: γ is printed in N.
    assert!(stdout.contains(" N (rule fa-budget=1%"), "{stdout}");
    let cfg: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(model.join("config.json")).unwrap()).unwrap();
    assert!(cfg["calibration"]["gamma"].as_f64().unwrap() > 0.0);

    let written = d.join("out.mcap");
    let out = copre(&[
        "detect",
        "--model",
        &s(&model),
        &s(&contact),
        "--out",
        &s(&written),
    ]);
    assert!(out.status.success(), "stderr: {}", text(&out.stderr));
    let stdout = text(&out.stdout);
    assert!(stdout.contains("contact event(s)"), "{stdout}");
    // The summary says what separates two events and gives γ its unit.
    assert!(stdout.contains("(--merge-secs)"), "{stdout}");
    assert!(
        stdout.contains(" N; confirmations less than 0.5 s apart"),
        "{stdout}"
    );
    for line in stdout.lines().filter(|l| l.starts_with("contact ")) {
        assert!(line.contains(" N = ") && line.contains("× γ"), "{line}");
        // Each event names the link whose force explains the residual best.
        assert!(line.contains("; likely on "), "{line}");
    }
    let scores = read_float64_array(&written, "/copre/score").unwrap();
    assert_eq!(scores.len(), 300);
    assert_eq!(
        read_float64_array(&written, "/copre/decision")
            .unwrap()
            .len(),
        300
    );

    // Bad input exits 2 naming the file.
    let bad = d.join("bad.mcap");
    std::fs::write(&bad, b"not mcap").unwrap();
    let out = copre(&["detect", "--model", &s(&model), &s(&bad)]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("bad.mcap"),
        "{}",
        text(&out.stderr)
    );
    let out = copre(&[
        "calibrate",
        "--model",
        &s(&model),
        "--data",
        &s(&cal),
        "--rule",
        "sometimes",
    ]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn a_contact_trial_is_refused_as_training_and_calibration_data() {
    // A recording whose contact label says 1 from t = 3 s, among contact-free ones.
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    std::fs::create_dir(&data).unwrap();
    for (name, seed) in [("a.mcap", 1), ("b.mcap", 2), ("c.mcap", 3)] {
        write_run(&data.join(name), seed, 0.0);
    }
    let labelled = data.join("touch.mcap");
    write_labelled_run(&labelled, 5, 3.0, true);
    let s = |p: &Path| p.to_str().unwrap().to_owned();
    let model = dir.path().join("model");
    let out = copre(&["train", "--data", &s(&data), "--out", &s(&model)]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    let err = text(&out.stderr);
    assert!(
        err.contains("touch.mcap") && err.contains("t = 3.000 s"),
        "{err}"
    );
    assert!(!model.exists());
    let shipped = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/arx-copre");
    let copy = dir.path().join("copy");
    std::fs::create_dir(&copy).unwrap();
    for f in ["config.json", "weights.safetensors"] {
        std::fs::copy(Path::new(shipped).join(f), copy.join(f)).unwrap();
    }
    let before = std::fs::read(copy.join("config.json")).unwrap();
    let out = copre(&["calibrate", "--model", &s(&copy), "--data", &s(&labelled)]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    assert!(
        text(&out.stderr).contains("contact_label"),
        "{}",
        text(&out.stderr)
    );
    assert_eq!(std::fs::read(copy.join("config.json")).unwrap(), before);
}

/// Regression: `copre … | head` panicked with a backtrace when the reader closed the pipe
/// ("failed printing to stdout: Broken pipe"). It now exits quietly with 141 (128 + SIGPIPE).
#[test]
fn a_closed_stdout_pipe_ends_the_command_quietly() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let runs: [(&str, &[&str]); 2] = [
        (
            env!("CARGO_BIN_EXE_copre"),
            &["model", "check", "robot/models/arx_l5.urdf"],
        ),
        (
            env!("CARGO_BIN_EXE_tasks"),
            &[
                "place",
                "--scene",
                "free",
                "--detector",
                "none",
                "--seed",
                "1",
            ],
        ),
    ];
    for (bin, args) in runs {
        // A pipe whose reading end is closed before the child starts: its first print fails.
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        let child = std::process::Command::new(bin)
            .args(args)
            .current_dir(&root)
            .stdout(writer)
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.contains("panicked"), "{bin}: {err}");
        assert_eq!(
            out.status.code(),
            Some(141),
            "{bin} {args:?}: {:?} {err}",
            out.status
        );
    }
}
