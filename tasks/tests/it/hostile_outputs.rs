//! Issue 15's fourth hostile pass (an outside tester's report of 2026-12-25), one regression
//! test per finding fixed: outputs checked before the work (a missing folder, two flags naming
//! one file, a report folder holding its inputs), files written together or not at all, import
//! maps that read one column twice or a time column in the wrong unit, and numbers no model
//! may hold.

#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};

use super::{copre, refused, s, text};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// A copy of the example map with `edit` applied, in `dir`.
fn map_with(dir: &Path, name: &str, edit: impl Fn(&str) -> String) -> PathBuf {
    let text = std::fs::read_to_string(root().join("examples/import/arm_map.toml")).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, edit(&text)).unwrap();
    p
}

/// The `copre import csv` arguments of `csv` with `map` into `out`, on the ARX's URDF.
fn import_args<'a>(map: &'a Path, csv: &'a Path, out: &'a Path, urdf: &'a Path) -> Vec<&'a str> {
    vec![
        "import",
        "csv",
        "--map",
        s(map),
        "--urdf",
        s(urdf),
        s(csv),
        "--out",
        s(out),
    ]
}

/// Imports `csv` with `map` into `out`, which must succeed.
fn import_ok(map: &Path, csv: &Path, out: &Path) {
    let urdf = root().join("robot/models/arx_l5.urdf");
    let o = copre(&import_args(map, csv, out, &urdf));
    assert!(o.status.success(), "{}", text(&o.stderr));
}

/// `copre import csv` of `csv` with `map` into `dir/out.mcap`, expected refused with `want`.
fn import_refused(dir: &Path, map: &Path, csv: &Path, want: &[&str]) {
    let urdf = root().join("robot/models/arx_l5.urdf");
    let out = dir.join("out.mcap");
    refused(&import_args(map, csv, &out, &urdf), want);
    assert!(!out.exists());
}

#[test]
fn bench_joints_beyond_a_chain_are_refused_by_the_parser() {
    refused(
        &["bench", "detector", "--joints", "4000000000"],
        &["--joints"],
    );
}

#[test]
fn outputs_are_checked_before_the_work_and_written_together() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let rec = root().join("examples/import/arm_log.csv");
    // A recording to export: the example log imported.
    let mcap = d.join("log.mcap");
    import_ok(&root().join("examples/import/arm_map.toml"), &rec, &mcap);
    // The map's folder does not exist: refused before the CSV is written.
    let csv = d.join("x.csv");
    let nodir = d.join("nodir/x.toml");
    let export = |map: &Path| -> Vec<String> {
        ["log", "export", s(&mcap), "--out", s(&csv), "--map", s(map)]
            .map(str::to_owned)
            .to_vec()
    };
    let refused_export = |map: &Path, want: &[&str]| {
        let args = export(map);
        refused(&args.iter().map(String::as_str).collect::<Vec<_>>(), want);
    };
    refused_export(&nodir, &["--map", "does not exist"]);
    assert!(!csv.exists(), "the CSV was written without its map");
    // Two outputs naming one file are two outputs, not an input.
    refused_export(&csv, &["--out and --map name the same file"]);
    // A folder given as an output file.
    let folder = format!("{}/", d.join("newdir").display());
    refused(
        &["log", "export", s(&mcap), "--out", &folder],
        &["names a folder"],
    );
    // The same recording twice would be counted twice.
    let model = root().join("models/arx-copre");
    refused(&["log", "check", s(&mcap), s(&mcap)], &["given twice"]);
    refused(
        &["eval", "--model", s(&model), s(&mcap), s(&mcap)],
        &["given twice"],
    );
    // A report folder that is (or holds) the input folder.
    refused(
        &[
            "benchmark",
            "--logs",
            s(d),
            "--profile",
            "tiny",
            "--out",
            s(d),
        ],
        &["holds the input folder"],
    );
}

#[test]
fn a_recording_without_commands_exports_none() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let map = map_with(d, "nocmd.toml", |t| {
        t.lines()
            .filter(|l| !l.starts_with("q_cmd") && !l.starts_with("qd_cmd"))
            .collect::<Vec<_>>()
            .join("\n")
    });
    let mcap = d.join("states.mcap");
    import_ok(&map, &root().join("examples/import/arm_log.csv"), &mcap);
    let csv = d.join("states.csv");
    let out = copre(&["log", "export", s(&mcap), "--out", s(&csv)]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let header = std::fs::read_to_string(&csv).unwrap();
    let header = header.lines().next().unwrap();
    assert!(header.starts_with("time_s,q1,"), "{header}");
    assert!(
        !header.contains("cmd") && !header.contains("tau_ff"),
        "{header}"
    );
    let written = std::fs::read_to_string(d.join("states.csv.map.toml")).unwrap();
    assert!(
        !written.contains("[gains]") && !written.contains("q_cmd"),
        "{written}"
    );
}

#[test]
fn maps_that_read_a_column_twice_or_time_in_the_wrong_unit_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let csv = root().join("examples/import/arm_log.csv");
    let m = map_with(d, "ns.toml", |t| {
        t.replace("unit = \"ms\"", "unit = \"ns\"")
    });
    import_refused(d, &m, &csv, &["time.unit", "Hz"]);
    let m = map_with(d, "dup.toml", |t| {
        t.replace("q = [\"q1\", \"q2\"", "q = [\"q1\", \"q1\"")
    });
    import_refused(
        d,
        &m,
        &csv,
        &["mapped twice", "q of joint 1", "q of joint 2"],
    );
    let m = map_with(d, "qt.toml", |t| {
        t.replace("q = [\"q1\", ", "q = [\"time_ms\", ")
    });
    import_refused(d, &m, &csv, &["mapped twice", "as time"]);
    // Another robot's name on this URDF.
    let m = map_with(d, "g1.toml", |t| {
        t.replace("robot = \"arx_l5\"", "robot = \"g1_right_arm\"")
    });
    import_refused(d, &m, &csv, &["g1_right_arm", "7 joints"]);
    let m = map_with(d, "empty.toml", |t| {
        t.replace("robot = \"arx_l5\"", "robot = \" \"")
    });
    import_refused(d, &m, &csv, &["`robot`"]);
    // A header naming one column twice, a delimiter that is not the map's, an empty file.
    let plain = root().join("examples/import/arm_map.toml");
    let log = std::fs::read_to_string(&csv).unwrap();
    let dup = d.join("dup.csv");
    std::fs::write(&dup, log.replacen(",q2_cmd,", ",q1,", 1)).unwrap();
    let m = map_with(d, "dupcol.toml", |t| t.replace("\"q2_cmd\"", "\"q2\""));
    import_refused(d, &m, &dup, &["2 columns are named `q1`"]);
    let semi = d.join("semi.csv");
    std::fs::write(&semi, log.replace(',', ";")).unwrap();
    import_refused(d, &plain, &semi, &["csv.delimiter"]);
    let empty = d.join("empty.csv");
    std::fs::write(&empty, "").unwrap();
    import_refused(d, &plain, &empty, &["the file is empty"]);
}

#[test]
fn a_threshold_no_contact_can_reach_is_refused_in_exponent_form() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("model");
    std::fs::create_dir(&model).unwrap();
    let src = root().join("models/arx-copre");
    for f in ["config.json", "weights.safetensors"] {
        std::fs::copy(src.join(f), model.join(f)).unwrap();
    }
    let cfg = model.join("config.json");
    let mut c: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&cfg).unwrap()).unwrap();
    c["calibration"]["gamma"] = serde_json::json!(1e308);
    std::fs::write(&cfg, serde_json::to_string(&c).unwrap()).unwrap();
    let rec = root().join("examples/import/arm_log.csv");
    refused(
        &["detect", "--model", s(&model), s(&rec)],
        &["calibration.gamma", "1e308", "at most 1e6"],
    );
}

#[test]
fn trials_flags_and_realism_flags_are_checked_in_their_own_words() {
    for (args, want) in [
        (
            &["place", "--scene", "cup", "--trials", "4000000000"][..],
            "expected 1 to 100000",
        ),
        (
            &["place", "--detector", "copre,copre", "--trials", "1"][..],
            "names copre twice",
        ),
        (
            &["place", "--seed", "18446744073709551615", "--trials", "2"][..],
            "would run past",
        ),
    ] {
        let out = super::tasks(args);
        let stderr = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "tasks {args:?}: {stderr}");
        assert!(stderr.contains(want), "tasks {args:?}: {stderr}");
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("rec");
    for (flag, value, want) in [
        ("--noise-scale", "NaN", &["--noise-scale NaN"][..]),
        (
            "--broad-max-speed",
            "0.001",
            &["--broad-max-speed 0.001", "0.03 m/s"][..],
        ),
    ] {
        let args = [
            "sim",
            "record",
            "--robot",
            "arx",
            "--out",
            s(&out),
            flag,
            value,
        ];
        refused(&args, want);
    }
    assert!(!out.exists(), "a refused recording made its folder");
}

#[test]
fn a_pose_outside_the_limits_is_noted_by_model_check() {
    let urdf = root().join("robot/models/arx_l5.urdf");
    let out = copre(&["model", "check", s(&urdf), "--q", "100,0,0,0,0,0"]);
    let stdout = text(&out.stdout);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(
        stdout.contains("joint 1 (joint1) 100 rad, outside its limits"),
        "{stdout}"
    );
    let out = copre(&["model", "check", s(&urdf), "--q", "0,1,1,0,0,0"]);
    assert!(!text(&out.stdout).contains("outside its limits"));
}

#[test]
fn degrees_imported_as_radians_are_noted_at_import() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let csv = root().join("examples/import/arm_log.csv");
    let urdf = root().join("robot/models/arx_l5.urdf");
    let rad = map_with(d, "rad.toml", |t| {
        t.replace("position = \"deg\"", "position = \"rad\"")
    });
    let o = copre(&import_args(&rad, &csv, &d.join("rad.mcap"), &urdf));
    assert!(o.status.success(), "{}", text(&o.stderr));
    let stderr = text(&o.stderr);
    assert!(
        stderr.contains("joint 2 (joint2) reads 51.570 to 51.570 rad, beyond its limits"),
        "{stderr}"
    );
    assert!(stderr.contains("units.position"), "{stderr}");
    let plain = root().join("examples/import/arm_map.toml");
    let o = copre(&import_args(&plain, &csv, &d.join("deg.mcap"), &urdf));
    assert!(!text(&o.stderr).contains("beyond its limits"));
}
