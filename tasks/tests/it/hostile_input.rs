//! Issue 15's findings on recordings, manifests and flags, one regression test each, run as a
//! user runs `copre`: each bad input is refused with exit code 2 and a message naming the file
//! (and the entry, message or flag) and what was expected; or, where the input is legal but
//! suspicious (NaN samples), reported.

#![allow(clippy::unwrap_used)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use copre_robot::recording::{RecordingMeta, RecordingWriter};
use copre_robot::{JointCommand, JointState, models};
use serde_json::json;

use super::{copre, refused, s, text};

/// The shipped ARX model (calibrated).
fn arx_model() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/arx-copre")
}

/// An ARX recording of `n` samples at 50 Hz (holding still, τ constant), with `edit` applied
/// to each state; and, when `contact_from` is given, a contact label that turns 1 then.
fn write_arx(
    path: &Path,
    n: usize,
    contact_from: Option<f64>,
    edit: impl Fn(usize, &mut JointState),
) {
    write_arx_at(path, 0.02, n, contact_from, edit);
}

/// [`write_arx`] with a sample period of `period` s.
fn write_arx_at(
    path: &Path,
    period: f64,
    n: usize,
    contact_from: Option<f64>,
    edit: impl Fn(usize, &mut JointState),
) {
    let chain = models::arx_l5().unwrap();
    write_arx_described(path, chain.urdf_text(), period, n, contact_from, edit);
}

/// [`write_arx_at`] with `urdf` as the recording's `/robot_description`.
fn write_arx_described(
    path: &Path,
    urdf: &str,
    period: f64,
    n: usize,
    contact_from: Option<f64>,
    edit: impl Fn(usize, &mut JointState),
) {
    let chain = models::arx_l5().unwrap();
    let meta = RecordingMeta {
        robot: "arx_l5".into(),
        joint_names: chain.joint_names(),
        sample_period_secs: period,
        producer: "hostile_input test".into(),
        extra: BTreeMap::new(),
    };
    let mut w = RecordingWriter::create(path, &meta, Some(urdf)).unwrap();
    // A command at time 0 even without states, so that the recording has commands.
    w.write_command(
        0.0,
        &JointCommand::hold(vec![0.0; 6], vec![10.0; 6], vec![1.0; 6]),
    )
    .unwrap();
    for i in 0..n {
        let t = i as f64 * period;
        let mut state = JointState {
            t_secs: t,
            q_rad: vec![0.0; 6],
            qd_rad_s: vec![0.0; 6],
            tau_nm: vec![0.5; 6],
        };
        edit(i, &mut state);
        w.write_state(&state).unwrap();
        if let Some(t0) = contact_from {
            w.write_contact_label(t, t >= t0).unwrap();
        }
    }
    w.finish().unwrap();
}

// ---- MCAP ----

/// Regression: NaN values passed `copre log info` without a word (the detector flags them as
/// faults, but the summary gave no hint). They are now listed, sample, field and joint.
#[test]
fn log_info_reports_nan_values() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("nan.mcap");
    write_arx(&path, 20, None, |i, st| {
        if i == 7 {
            st.tau_nm[2] = f64::NAN;
        }
    });
    let out = copre(&["log", "info", s(&path)]);
    let stdout = text(&out.stdout);
    assert!(out.status.success(), "{}", text(&out.stderr));
    for want in [
        "samples with NaN or infinite values: 1",
        "sample 7 (t = 0.140000 s): tau of joint 3 (`joint3`) is NaN",
    ] {
        assert!(stdout.contains(want), "{want:?} missing in:\n{stdout}");
    }
    let clean = dir.path().join("clean.mcap");
    write_arx(&clean, 20, None, |_, _| {});
    let stdout = text(&copre(&["log", "info", s(&clean)]).stdout);
    assert!(
        stdout.contains("samples with NaN or infinite values: none"),
        "{stdout}"
    );
}

/// Regression: recordings of 0, 1 or 2 samples gave "0 contact event(s)" with exit code 0, as
/// if a clean run had been watched. They are now "too short", naming the minimum.
#[test]
fn detect_refuses_recordings_too_short_to_confirm_a_contact() {
    let dir = tempfile::tempdir().unwrap();
    let model = arx_model();
    for n in [0, 1, 2] {
        let path = dir.path().join(format!("short{n}.mcap"));
        write_arx(&path, n, None, |_, _| {});
        refused(
            &["detect", "--model", s(&model), s(&path)],
            &[
                &format!("short{n}.mcap: too short: {n} sample(s)"),
                "the model needs at least",
            ],
        );
    }
}

/// Regression: a state stamped before time zero was dropped from `copre detect`'s output
/// without a word. The recording is now refused, naming the message and its time.
#[test]
fn detect_refuses_a_negative_stamp() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("negative.mcap");
    write_negative_stamp(&path);
    refused(
        &["detect", "--model", s(&arx_model()), s(&path)],
        &[
            "negative.mcap",
            "`/joint_states` message 1 is stamped -0.25 s",
            "expected a time at or after 0",
        ],
    );
}

/// Writes, with the mcap crate as another tool would, copre metadata for the ARX joints and
/// three `/joint_states`, the second stamped −0.25 s.
fn write_negative_stamp(path: &Path) {
    let names: Vec<String> = models::arx_l5().unwrap().joint_names();
    let file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .create(file)
        .unwrap();
    w.write_metadata(&mcap::records::Metadata {
        name: "copre".into(),
        metadata: BTreeMap::from([
            ("format_version".into(), "1".into()),
            ("robot".into(), "arx_l5".into()),
            ("joint_names".into(), serde_json::to_string(&names).unwrap()),
            ("sample_period_secs".into(), "0.02".into()),
            ("producer".into(), "test".into()),
        ]),
    })
    .unwrap();
    let schema = w
        .add_schema("sensor_msgs/msg/JointState", "ros2msg", b"")
        .unwrap();
    let ch = w
        .add_channel(schema, "/joint_states", "cdr", &BTreeMap::new())
        .unwrap();
    for (i, (sec, nanosec)) in [(0i32, 0u32), (-1, 750_000_000), (0, 40_000_000)]
        .into_iter()
        .enumerate()
    {
        let header = mcap::records::MessageHeader {
            channel_id: ch,
            sequence: i as u32,
            log_time: i as u64 * 20_000_000,
            publish_time: i as u64 * 20_000_000,
        };
        w.write_to_known_channel(&header, &cdr_joint_state(sec, nanosec, &names))
            .unwrap();
    }
    w.finish().unwrap();
}

/// A little-endian CDR JointState with zeros for every joint.
fn cdr_joint_state(sec: i32, nanosec: u32, names: &[String]) -> Vec<u8> {
    let mut b = vec![0u8, 1, 0, 0];
    let pad = |b: &mut Vec<u8>, n: usize| {
        while !(b.len() - 4).is_multiple_of(n) {
            b.push(0)
        }
    };
    let u32_ = |b: &mut Vec<u8>, x: u32| {
        pad(b, 4);
        b.extend_from_slice(&x.to_le_bytes())
    };
    u32_(&mut b, sec as u32);
    u32_(&mut b, nanosec);
    u32_(&mut b, 1);
    b.push(0);
    u32_(&mut b, names.len() as u32);
    for n in names {
        u32_(&mut b, n.len() as u32 + 1);
        b.extend_from_slice(n.as_bytes());
        b.push(0);
    }
    for _ in 0..3 {
        u32_(&mut b, names.len() as u32);
        for _ in names {
            pad(&mut b, 8);
            b.extend_from_slice(&0f64.to_le_bytes());
        }
    }
    b
}

// ---- manifests ----

/// A log folder `dir/logs` with a manifest of `entries` (JSON), and the `benchmark --logs`
/// arguments for it.
fn logs_folder(dir: &Path, manifest: serde_json::Value) -> (PathBuf, Vec<String>) {
    let logs = dir.join("logs");
    std::fs::create_dir_all(&logs).unwrap();
    std::fs::write(logs.join("manifest.json"), manifest.to_string()).unwrap();
    let args = [
        "benchmark",
        "--logs",
        s(&logs),
        "--profile",
        "tiny",
        "--out",
        s(&dir.join("out")),
    ]
    .map(str::to_owned)
    .to_vec();
    (logs, args)
}

fn refused_owned(args: &[String], want: &[&str]) {
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    refused(&args, want);
}

/// Regression: an entry `../x.mcap` or an absolute path was read from outside the folder. It
/// is now refused naming the manifest, the entry and what a path must be.
#[test]
fn a_manifest_entry_outside_the_folder_is_refused() {
    for path in ["../elsewhere.mcap", "/etc/hostname", "a/../../b.mcap"] {
        let dir = tempfile::tempdir().unwrap();
        let (_, args) = logs_folder(
            dir.path(),
            json!({"files": [
                {"path": "fine.mcap", "role": "train"},
                {"path": path, "role": "validation"}
            ]}),
        );
        refused_owned(
            &args,
            &[
                "manifest.json",
                &format!("files[1] (`{path}`)"),
                "leaves the manifest's folder",
                "without `..`",
            ],
        );
    }
}

/// Regression: 3,000 copies of one entry ran past two minutes, each trained on again. A
/// repeated entry is now refused at once, naming both entries.
#[test]
fn a_duplicate_manifest_entry_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let files: Vec<_> = (0..3000)
        .map(|_| json!({"path": "run.mcap", "role": "train"}))
        .collect();
    let (_, args) = logs_folder(dir.path(), json!({ "files": files }));
    refused_owned(
        &args,
        &[
            "manifest.json",
            "files[1] (`run.mcap`) names the recording files[0] names, both as train",
            "expected each recording once",
        ],
    );
}

/// Regression: one file as both train and validation (checkpoints chosen on the training
/// data), or as calibration and contact (γ set on the evaluation data), or spelled `./a.mcap`
/// and `a.mcap`, was accepted. It is now refused naming both roles.
#[test]
fn one_file_in_two_roles_is_refused() {
    for (a, b, path_b, roles) in [
        (
            "train",
            "validation",
            "a.mcap",
            "as train and as validation",
        ),
        (
            "calibration",
            "contact",
            "./a.mcap",
            "as calibration and as contact",
        ),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let (_, args) = logs_folder(
            dir.path(),
            json!({"files": [
                {"path": "a.mcap", "role": a},
                {"path": path_b, "role": b}
            ]}),
        );
        refused_owned(
            &args,
            &[
                "manifest.json",
                &format!("files[1] (`{path_b}`) names the recording files[0] names, {roles}"),
            ],
        );
    }
}

/// Regression: a contact trial given the role `train` was trained on (the detector learns
/// contact as normal). A recording whose contact label marks contact is now refused in every
/// contact-free role, naming the entry and when the contact starts.
#[test]
fn a_contact_trial_as_training_data_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let (logs, args) = logs_folder(
        dir.path(),
        json!({"files": [
            {"path": "clean.mcap", "role": "train"},
            {"path": "bump.mcap", "role": "train"},
            {"path": "clean2.mcap", "role": "validation"}
        ]}),
    );
    write_arx(&logs.join("clean.mcap"), 60, Some(100.0), |_, _| {});
    write_arx(&logs.join("bump.mcap"), 60, Some(0.5), |_, _| {});
    write_arx(&logs.join("clean2.mcap"), 60, Some(100.0), |_, _| {});
    refused_owned(
        &args,
        &[
            "manifest.json",
            "files[1]",
            "bump.mcap",
            "role train",
            "marks contact from t = 0.500 s",
            "expected a contact-free recording",
        ],
    );
}

/// Regression: unknown keys (a typo such as `"rol"`, or a key copre does not read) were
/// ignored. They are now refused naming the key and its line.
#[test]
fn unknown_manifest_keys_are_refused() {
    for (manifest, key) in [
        (
            json!({"files": [{"path": "a.mcap", "role": "train", "weight": 2}]}),
            "unknown field `weight`",
        ),
        (
            json!({"files": [], "comment": "mine"}),
            "unknown field `comment`",
        ),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let (_, args) = logs_folder(dir.path(), manifest);
        refused_owned(
            &args,
            &["manifest.json", "not a data manifest", key, "line 1"],
        );
    }
}

/// Regression: with a folder named `manifest.json`, `copre train --data DIR` fell back to
/// every .mcap of the folder, contact trials included, and `benchmark --logs` said "not
/// found". Both now say the manifest is not a file.
#[test]
fn a_folder_named_manifest_json_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    std::fs::create_dir_all(data.join("manifest.json")).unwrap();
    write_arx(&data.join("run.mcap"), 60, None, |_, _| {});
    refused(
        &[
            "train",
            "--data",
            s(&data),
            "--out",
            s(&dir.path().join("model")),
        ],
        &["manifest.json", "is not a file"],
    );
    refused(
        &[
            "benchmark",
            "--logs",
            s(&data),
            "--out",
            s(&dir.path().join("out")),
        ],
        &["manifest.json", "is not a file"],
    );
}

// ---- flags ----

/// Regression: `--grace-secs inf` (and `nan`, `-1`) was accepted and every late alarm counted
/// as a detection. Such values are now refused naming the flag and the range.
#[test]
fn non_finite_or_negative_seconds_are_refused_naming_the_flag() {
    for (flag, value) in [
        ("--grace-secs", "inf"),
        ("--grace-secs", "nan"),
        ("--merge-secs", "-1"),
        ("--grace-secs", "1e300"),
    ] {
        refused(
            &["eval", "--model", s(&arx_model()), flag, value, "run.mcap"],
            &[flag, "expected seconds from 0 to 3600", value],
        );
        refused(
            &["benchmark", "--logs", "logs", "--out", "out", flag, value],
            &[flag, "expected seconds from 0 to 3600"],
        );
    }
}

/// Regression: `--x -1` was rejected by the parser as "unexpected argument '-1'"; only
/// `--x=-1` reached the flag's own check, which names the range. A negative number is now the
/// flag's value either way.
#[test]
fn a_negative_number_is_a_flag_value() {
    for args in [
        ["sim", "gauge", "--robot", "arx", "--speed-m-s", "-1"],
        ["sim", "gauge", "--robot", "arx", "--speed-m-s=-1", "--"],
    ] {
        let args: Vec<&str> = args.into_iter().filter(|a| *a != "--").collect();
        refused(&args, &["--speed-m-s must be in (0, 0.05] m/s", "got -1"]);
    }
    refused(
        &["train", "--data", "x", "--out", "y", "--seed", "-1"],
        &["invalid value '-1' for '--seed <SEED>'"],
    );
}

/// A URDF that fails the physical checks (a negative moment of inertia) is refused with a hint at
/// `--allow-nonphysical`, which loads it on purpose.
#[test]
fn allow_nonphysical_loads_a_nonphysical_urdf_on_purpose() {
    let dir = tempfile::tempdir().unwrap();
    let urdf = dir.path().join("bad.urdf");
    let good = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../robot/models/arx_l5.urdf"),
    )
    .unwrap();
    // A negative moment of inertia on the third link (a negative mass is refused outright).
    let (i, _) = good.match_indices("ixx=\"").nth(2).unwrap();
    let at = i + "ixx=\"".len();
    let bad = format!("{}-{}", &good[..at], &good[at..]);
    std::fs::write(&urdf, bad).unwrap();
    refused(
        &["model", "check", s(&urdf)],
        &[
            "bad.urdf",
            "inertia",
            "--allow-nonphysical accepts it on purpose",
        ],
    );
    let out = copre(&["model", "check", s(&urdf), "--allow-nonphysical"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(text(&out.stdout).contains("base_link -> eef_link, 6 joints"));
    // The CSV import reads the arm's URDF the same way.
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let map = root.join("examples/import/arm_map.toml");
    let csv = root.join("examples/import/arm_log.csv");
    let out_mcap = dir.path().join("arm.mcap");
    let import = |extra: &[&str]| {
        let mut args = vec!["import", "csv", "--map", s(&map), "--urdf", s(&urdf)];
        args.extend_from_slice(extra);
        args.extend([s(&csv), "--out", s(&out_mcap)]);
        copre(&args)
    };
    let out = import(&[]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    assert!(
        text(&out.stderr).contains("--allow-nonphysical"),
        "{}",
        text(&out.stderr)
    );
    assert!(!out_mcap.exists());
    let out = import(&["--allow-nonphysical"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(out_mcap.is_file());
}

// ---- interrupted writes ----

/// The hidden temporary recordings (`.NAME.*.partial`) in `dir`.
fn partials(dir: &Path) -> Vec<PathBuf> {
    std::fs::read_dir(dir)
        .map(|rd| {
            rd.flatten()
                .map(|e| e.path())
                .filter(|p| p.to_string_lossy().ends_with(".partial"))
                .collect()
        })
        .unwrap_or_default()
}

/// Regression: Ctrl-C during `copre sim record` (or `import csv`) left the hidden
/// `.NAME.*.partial` file of the recording being written, and then the finished recordings
/// without their manifest. The binaries' interrupt handler now removes the folder and exits
/// with 130.
#[test]
fn ctrl_c_removes_the_recording_being_written() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("rec");
    let mut child = Command::new(env!("CARGO_BIN_EXE_copre"))
        .args([
            "sim",
            "record",
            "--robot",
            "arx",
            "--profile",
            "quick",
            "--jobs",
            "1",
        ])
        .arg("--out")
        .arg(&out)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait, boundedly, until a recording is being written.
    let mut seen = Vec::new();
    for _ in 0..1200 {
        seen = partials(&out);
        if !seen.is_empty() || child.try_wait().unwrap().is_some() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    assert!(!seen.is_empty(), "no recording was being written");
    let pid = child.id().to_string();
    assert!(
        Command::new("kill")
            .args(["-INT", &pid])
            .status()
            .unwrap()
            .success()
    );
    let result = child.wait_with_output().unwrap();
    let stderr = text(&result.stderr);
    assert_eq!(result.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("interrupted: removed"), "{stderr}");
    assert_eq!(partials(&out), Vec::<PathBuf>::new(), "{stderr}");
    // The unfinished folder goes whole: its finished recordings without a manifest were read
    // by `copre train` as a finished set (outside hostile pass, P2).
    assert!(!out.exists(), "the unfinished folder is left: {stderr}");
}

/// The second hostile run's findings on outputs (H01, H02, H03): `train --out` the data
/// folder, or a folder of the user's, deleted everything in it; an output named like an input
/// overwrote the input; an output over a symbolic link replaced the link. Each is refused with
/// exit 2 before anything is written, and the inputs are intact.
#[test]
fn an_output_never_replaces_an_input_a_users_folder_or_a_link() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    std::fs::create_dir(&data).unwrap();
    // Two recordings, not copies (a copy is refused as one recording given twice).
    for (name, n) in [("a.mcap", 200), ("b.mcap", 201)] {
        write_arx(&data.join(name), n, None, |_, _| {});
    }
    std::fs::write(data.join("notes.txt"), "mine").unwrap();
    refused(
        &[
            "train",
            "--data",
            s(&data),
            "--out",
            s(&data),
            "--epochs",
            "1",
        ],
        &["--out", "holds the input"],
    );
    let user = dir.path().join("user");
    std::fs::create_dir(&user).unwrap();
    std::fs::write(user.join("notes.txt"), "mine").unwrap();
    refused(
        &[
            "train",
            "--data",
            s(&data),
            "--out",
            s(&user),
            "--epochs",
            "1",
        ],
        &["notes.txt", "not a model's file"],
    );
    assert!(data.join("a.mcap").is_file() && data.join("notes.txt").is_file());
    assert!(user.join("notes.txt").is_file());

    let rec = data.join("a.mcap");
    let before = std::fs::read(&rec).unwrap();
    refused(
        &["log", "export", s(&rec), "--out", s(&rec)],
        &["--out", "same file as the input"],
    );
    let copy = dir.path().join("copy.mcap");
    refused(
        &[
            "detect",
            "--model",
            s(&arx_model()),
            s(&rec),
            "--out",
            s(&rec),
        ],
        &["same file as the input"],
    );
    #[cfg(unix)]
    {
        let target = dir.path().join("target.csv");
        std::fs::write(&target, "x").unwrap();
        let link = dir.path().join("link.csv");
        std::os::unix::fs::symlink(&target, &link).unwrap();
        refused(
            &["log", "export", s(&rec), "--out", s(&link)],
            &["symbolic link"],
        );
        assert!(
            std::fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink()
        );
    }
    assert_eq!(std::fs::read(&rec).unwrap(), before, "the input changed");
    assert!(!copy.exists());
}

/// H31, H19: training data with a reading the arm cannot produce (a 1e20 N·m torque in one
/// sample) broke the normaliser with exit 1 and a message about `normalizer.x_std`; it is
/// refused naming the file, the sample and the joint. `fa-budget=1` read as 100 %.
#[test]
fn an_impossible_training_reading_and_a_budget_without_percent_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let (bad, good) = (dir.path().join("bad.mcap"), dir.path().join("good.mcap"));
    write_arx(&bad, 200, None, |i, st| {
        if i == 50 {
            st.tau_nm[2] = 1e20;
        }
    });
    write_arx(&good, 200, None, |_, _| {});
    let out = dir.path().join("m");
    refused(
        &[
            "train",
            "--data",
            s(&bad),
            s(&good),
            "--out",
            s(&out),
            "--epochs",
            "1",
        ],
        &[
            "bad.mcap",
            "sample 50",
            "joint 3's torque",
            "beyond the arm's bound",
        ],
    );
    assert!(!out.exists());
    refused(
        &[
            "calibrate",
            "--model",
            s(&out),
            "--data",
            s(&good),
            "--rule",
            "fa-budget=1",
        ],
        &["fa-budget=1%"],
    );
    refused(
        &[
            "calibrate",
            "--model",
            s(&out),
            "--data",
            s(&good),
            "--rule",
            "fa-budget=60%",
        ],
        &["up to (not including) 50 %"],
    );
    refused(
        &[
            "train",
            "--data",
            s(&good),
            s(&good),
            "--out",
            s(&out),
            "--epochs",
            "0",
        ],
        &["--epochs 0"],
    );
}

/// H20: calibration logs unlike the training runs (here one joint's torque swinging ±3 N·m
/// about its reading, as a wrong scale or another arm's logs do) raised γ without a word; the
/// calibration goes on (the logs may be right) but warns, naming the file and the joint.
#[test]
fn calibration_runs_unlike_the_training_runs_are_warned_of() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("model");
    std::fs::create_dir(&model).unwrap();
    for f in ["config.json", "weights.safetensors"] {
        std::fs::copy(arx_model().join(f), model.join(f)).unwrap();
    }
    let calm = dir.path().join("calm.mcap");
    let swinging = dir.path().join("swinging.mcap");
    // Holding still, each joint reads the torque that holds the arm against gravity.
    let chain = models::arx_l5().unwrap();
    let hold = chain.gravity_torques(&[0.0; 6], &copre_robot::math::default_gravity());
    // At the shipped model's rate.
    let period = 0.032;
    write_arx_at(&calm, period, 600, None, |_, st| {
        st.tau_nm = hold.iter().copied().collect();
    });
    write_arx_at(&swinging, period, 600, None, |i, st| {
        st.tau_nm = hold.iter().copied().collect();
        st.tau_nm[1] += if i % 2 == 0 { 3.0 } else { -3.0 };
    });
    let calibrate = |data: &Path| {
        let out = copre(&["calibrate", "--model", s(&model), "--data", s(data)]);
        assert!(out.status.success(), "{}", text(&out.stderr));
        text(&out.stderr)
    };
    let name = &chain.joint_names()[1];
    let warned = calibrate(&swinging);
    assert!(
        warned.contains("warning: ")
            && warned.contains("swinging.mcap")
            && warned.contains(&format!("{name}'s residuals spread")),
        "{warned}"
    );
    let quiet = calibrate(&calm);
    assert!(
        !quiet.contains(&format!("{name}'s residuals spread")),
        "{quiet}"
    );
}

/// Regression: a file name with a terminal escape was printed raw in the error, where it acts
/// on the user's terminal. Errors show control characters escaped.
#[test]
fn a_file_name_with_a_control_character_is_shown_escaped() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("a\u{1b}[2Jb.mcap");
    std::fs::write(&path, b"not a recording").unwrap();
    refused(&["log", "info", s(&path)], &[r"a\u{1b}[2Jb.mcap"]);
    let out = copre(&["log", "info", s(&path)]);
    assert!(!out.stderr.contains(&0x1b), "a raw escape in the error");
}

/// Outside hostile pass (P14): the G1's model given to the simulated ARX was refused as a
/// sampling-rate problem of the model folder. It is refused as another arm's model.
#[test]
fn another_arms_model_is_named_as_such() {
    let out = super::tasks(&[
        "place",
        "--scene",
        "cup",
        "--arm",
        "sim",
        "--detector",
        "copre",
        "--model",
        "copre=models/g1-copre",
        "--seed",
        "1",
    ]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("models/g1-copre") && stderr.contains("is for the arm"),
        "{stderr}"
    );
    assert!(!stderr.contains("sampled at"), "{stderr}");
}

/// Outside hostile pass (P15): `detect` ignored a recording's `/robot_description` that was
/// garbage or another arm's, where `log check` refuses such files. It notes it (the model's URDF
/// is what it uses) and goes on.
#[test]
fn detect_notes_a_robot_description_that_is_not_the_models() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("other_urdf.mcap");
    write_arx_described(&path, "<robot name=\"x\"/>", 0.032, 200, None, |_, _| {});
    let out = copre(&["detect", "--model", s(&arx_model()), s(&path)]);
    let stderr = text(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("other_urdf.mcap's /robot_description is not a URDF of this arm")
            && stderr.contains("the model's URDF is used"),
        "{stderr}"
    );
}
