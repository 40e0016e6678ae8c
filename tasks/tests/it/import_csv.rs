//! `copre import csv`: the shipped example imports with its units and signs applied and its
//! contact labels kept as ground truth; bad maps and rows are refused naming the file, the
//! file's line and the column (exit 2, nothing written); `copre train` takes imported files.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use copre_robot::recording::{CommandSource, read_ground_truth, read_recording};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn copre(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_copre"))
        .args(args)
        .current_dir(root())
        .output()
        .expect("the copre binary runs")
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn import(map: &str, csv: &[&str], out: &Path) -> Output {
    let mut args = vec![
        "import",
        "csv",
        "--map",
        map,
        "--urdf",
        "robot/models/arx_l5.urdf",
        "--out",
        out.to_str().expect("a UTF-8 path"),
    ];
    args.extend_from_slice(csv);
    copre(&args)
}

/// The example: degrees → rad, ms → s, joint 3's sign flipped, commands without gains, labels
/// on `/ground_truth/contact_label` (rows 6–8 in contact).
#[test]
fn example_log_imports_with_units_and_signs() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("arm_log.mcap");
    let o = import(
        "examples/import/arm_map.toml",
        &["examples/import/arm_log.csv"],
        &out,
    );
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("imported 12 rows of 6 joints"),
        "{}",
        text(&o)
    );
    let rec = read_recording(&out).unwrap();
    assert_eq!(rec.samples.len(), 12);
    assert_eq!(rec.command_source, CommandSource::RecordedWithoutGains);
    assert_eq!(rec.meta.robot, "arx_l5");
    assert!((rec.meta.sample_period_secs - 0.032).abs() < 1e-12);
    let deg = std::f64::consts::PI / 180.0;
    let s1 = &rec.samples[1];
    assert!((s1.state.t_secs - 0.032).abs() < 1e-9);
    assert!((s1.state.q_rad[0] - 1.0036 * deg).abs() < 1e-12);
    assert!((s1.state.q_rad[1] - 51.57 * deg).abs() < 1e-12);
    // Joint 3 is logged the other way round: -40.11° → +0.70 rad; its torque too.
    assert!((s1.state.q_rad[2] - 40.11 * deg).abs() < 1e-12);
    assert!((s1.state.tau_nm[2] - 5.53).abs() < 1e-12);
    assert!((s1.state.qd_rad_s[0] - 31.2573 * deg).abs() < 1e-12);
    assert!((s1.command.q_rad[0] - 1.9971 * deg).abs() < 1e-12);
    assert!((s1.command.qd_rad_s[0] - 30.7831 * deg).abs() < 1e-12);
    assert_eq!(s1.command.kp, vec![0.0; 6]);
    let gt = read_ground_truth(&out).unwrap();
    let labels: Vec<bool> = gt.contact_label.iter().map(|(_, c)| *c).collect();
    let want: Vec<bool> = (0..12).map(|k| (6..=8).contains(&k)).collect();
    assert_eq!(labels, want);
    assert!(rec.urdf_text.unwrap().contains("joint6"));

    // Without the q_cmd columns the position command is the measured position, not 0 rad; an
    // absent q̇_cmd is 0.
    let map = std::fs::read_to_string(root().join("examples/import/arm_map.toml")).unwrap();
    let cut: String = map
        .lines()
        .filter(|l| !l.starts_with("q_cmd") && !l.starts_with("qd_cmd"))
        .map(|l| format!("{l}\n"))
        .collect();
    let cut = cut.replace(
        "[columns]\n",
        "[columns]\nqd_cmd = [\"dq1_cmd\", \"dq2_cmd\", \"dq3_cmd\", \"dq4_cmd\", \"dq5_cmd\", \"dq6_cmd\"]\n",
    );
    let map_path = dir.path().join("no_q_cmd.toml");
    std::fs::write(&map_path, cut).unwrap();
    let out2 = dir.path().join("no_q_cmd.mcap");
    let o = import(
        map_path.to_str().unwrap(),
        &["examples/import/arm_log.csv"],
        &out2,
    );
    assert!(o.status.success(), "{}", text(&o));
    let rec2 = read_recording(&out2).unwrap();
    for s in &rec2.samples {
        assert_eq!(s.command.q_rad, s.state.q_rad);
    }
    assert!((rec2.samples[1].command.qd_rad_s[0] - 30.7831 * deg).abs() < 1e-12);
}

#[test]
fn bad_rows_and_maps_name_file_row_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let example = std::fs::read_to_string(root().join("examples/import/arm_log.csv")).unwrap();
    let mut lines: Vec<String> = example.lines().map(str::to_string).collect();
    // Line 3 of the file (the second data row): column q2 is not a number.
    let mut cells: Vec<String> = lines[2].split(',').map(str::to_string).collect();
    cells[2] = "abc".into();
    lines[2] = cells.join(",");
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, lines.join("\n")).unwrap();
    let out = dir.path().join("out.mcap");
    let o = import(
        "examples/import/arm_map.toml",
        &[bad.to_str().unwrap()],
        &out,
    );
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let t = text(&o);
    assert!(
        t.contains("bad.csv") && t.contains("line 3") && t.contains("column `q2` (#2)"),
        "{t}"
    );
    assert!(!out.exists(), "a failed import leaves no file");

    // A label that is not 0/1.
    let mut lines: Vec<String> = example.lines().map(str::to_string).collect();
    lines[5] = format!("{}2", lines[5].strip_suffix('0').unwrap());
    let bad = dir.path().join("label.csv");
    std::fs::write(&bad, lines.join("\n")).unwrap();
    let o = import(
        "examples/import/arm_map.toml",
        &[bad.to_str().unwrap()],
        &out,
    );
    assert_eq!(o.status.code(), Some(2));
    let t = text(&o);
    assert!(
        t.contains("line 6") && t.contains("`in_contact`") && t.contains("expected 0 or 1"),
        "{t}"
    );

    // A map naming a column the file lacks, and a map with a joint list of the wrong length.
    let map = std::fs::read_to_string(root().join("examples/import/arm_map.toml")).unwrap();
    let missing = dir.path().join("missing.toml");
    std::fs::write(&missing, map.replace("\"tau6\"", "\"torque6\"")).unwrap();
    let o = import(
        missing.to_str().unwrap(),
        &["examples/import/arm_log.csv"],
        &out,
    );
    assert_eq!(o.status.code(), Some(2));
    let t = text(&o);
    assert!(
        t.contains("arm_log.csv") && t.contains("no column named `torque6`"),
        "{t}"
    );
    let short = dir.path().join("short.toml");
    std::fs::write(
        &short,
        map.replace("sign = [1, 1, -1, 1, 1, 1]", "sign = [1, -1]"),
    )
    .unwrap();
    let o = import(
        short.to_str().unwrap(),
        &["examples/import/arm_log.csv"],
        &out,
    );
    assert_eq!(o.status.code(), Some(2));
    let t = text(&o);
    assert!(
        t.contains("short.toml") && t.contains("`joints.sign`") && t.contains("6 joints"),
        "{t}"
    );
    assert!(!out.exists());
}

/// Two imported logs of a slow sweep with gravity torques from the URDF (rad, fixed rate, gains
/// given): `copre train` reads them, splits them into training and validation, and trains.
#[test]
fn train_accepts_imported_logs() {
    let dir = tempfile::tempdir().unwrap();
    let chain = copre_robot::models::arx_l5().unwrap();
    let g = copre_robot::math::default_gravity();
    let map = dir.path().join("map.toml");
    let cols = |p: &str| {
        format!(
            "[{}]",
            (1..=6)
                .map(|j| format!("\"{p}{j}\""))
                .collect::<Vec<_>>()
                .join(", ")
        )
    };
    std::fs::write(
        &map,
        format!(
            "[time]\nrate_hz = 31.25\n[columns]\nq = {}\nqd = {}\ntau = {}\nq_cmd = {}\n\
             qd_cmd = {}\n[gains]\nkp = [80, 70, 70, 30, 30, 20]\nkd = [2, 2, 2, 1, 1, 0.7]\n",
            cols("q"),
            cols("qd"),
            cols("tau"),
            cols("qc"),
            cols("qdc")
        ),
    )
    .unwrap();
    let mut outs = Vec::new();
    for (f, phase) in [("a", 0.0), ("b", 1.0)] {
        let mut csv = String::new();
        let head: Vec<String> = ["q", "qd", "tau", "qc", "qdc"]
            .iter()
            .flat_map(|p| (1..=6).map(move |j| format!("{p}{j}")))
            .collect();
        csv.push_str(&head.join(","));
        csv.push('\n');
        for k in 0..400 {
            let t = k as f64 / 31.25;
            let w = 0.7;
            let q: Vec<f64> = (0..6)
                .map(|j| {
                    [0.0, 0.9, 0.7, -1.0, 0.0, 0.0][j] + 0.2 * (w * t + phase + j as f64).sin()
                })
                .collect();
            let qd: Vec<f64> = (0..6)
                .map(|j| 0.2 * w * (w * t + phase + j as f64).cos())
                .collect();
            let tau = chain.gravity_torques(&q, &g);
            let row: Vec<String> = q
                .iter()
                .chain(&qd)
                .chain(tau.iter())
                .chain(&q)
                .chain(&qd)
                .map(|x| format!("{x:.6}"))
                .collect();
            csv.push_str(&row.join(","));
            csv.push('\n');
        }
        let path = dir.path().join(format!("{f}.csv"));
        std::fs::write(&path, csv).unwrap();
        let out = dir.path().join(format!("{f}.mcap"));
        let o = import(map.to_str().unwrap(), &[path.to_str().unwrap()], &out);
        assert!(o.status.success(), "{}", text(&o));
        assert_eq!(
            read_recording(&out).unwrap().command_source,
            CommandSource::Recorded
        );
        outs.push(out);
    }
    let model = dir.path().join("model");
    let o = copre(&[
        "train",
        "--data",
        outs[0].to_str().unwrap(),
        outs[1].to_str().unwrap(),
        "--out",
        model.to_str().unwrap(),
        "--epochs",
        "1",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("model written"), "{}", text(&o));
}

/// The example with line `line` (1-based, the header is line 1) replaced by `f(cells)`.
fn example_with(line: usize, f: impl Fn(&mut Vec<String>)) -> String {
    let example =
        std::fs::read_to_string(root().join("examples/import/arm_log.csv")).expect("test set-up");
    let mut lines: Vec<String> = example.lines().map(str::to_string).collect();
    let mut cells: Vec<String> = lines[line - 1].split(',').map(str::to_string).collect();
    f(&mut cells);
    lines[line - 1] = cells.join(",");
    lines.join("\n") + "\n"
}

/// Imports `csv_text` (as `name`) with the example's map edited by `map_edit`; expects exit 2
/// with every one of `want` in the message and the output file named nowhere.
fn refused(name: &str, csv_text: &str, map_edit: impl Fn(String) -> String, want: &[&str]) {
    let dir = tempfile::tempdir().expect("test set-up");
    let csv = dir.path().join(name);
    std::fs::write(&csv, csv_text).expect("test set-up");
    let map =
        std::fs::read_to_string(root().join("examples/import/arm_map.toml")).expect("test set-up");
    let map_path = dir.path().join("map.toml");
    std::fs::write(&map_path, map_edit(map)).expect("test set-up");
    let out = dir.path().join("written.mcap");
    let o = import(
        map_path.to_str().expect("test set-up"),
        &[csv.to_str().expect("test set-up")],
        &out,
    );
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    for w in want {
        assert!(t.contains(w), "missing {w:?} in: {t}");
    }
    assert!(!t.contains("written.mcap"), "names the output: {t}");
    assert!(!out.exists(), "a refused import leaves no file");
}

/// Issue 15: a row with one cell more than the header was read with `flexible` on, so the
/// later columns shifted silently (the label column then read the extra cell).
#[test]
fn row_with_an_extra_cell_is_refused() {
    let csv = example_with(5, |c| c.insert(3, "0".into()));
    refused(
        "extra.csv",
        &csv,
        |m| m,
        &[
            "extra.csv, line 5",
            "33 cells: expected 32",
            "the header (line 1)",
        ],
    );
}

/// Issue 15: sign and scale were applied after the finiteness check, so a huge scale turned a
/// torque into inf and the import wrote it.
#[test]
fn value_that_becomes_infinite_after_the_scale_is_refused() {
    refused(
        "inf.csv",
        &example_with(2, |_| {}),
        |m| {
            m.replace(
                "scale = [1, 1, 1, 1, 1, 1]",
                "scale = [1, 1, 1e308, 1, 1, 1]",
            )
        },
        &[
            "inf.csv, line 2, column `tau3` (#15)",
            "inf after the unit, sign, scale and offset of `tau` joint 3",
            "expected a finite value",
        ],
    );
}

/// Issue 15: a row repeating the previous row's time was imported (two samples at one time).
#[test]
fn duplicate_time_stamp_is_refused() {
    let csv = example_with(6, |c| c[0] = "96".into());
    refused(
        "dup.csv",
        &csv,
        |m| m,
        &[
            "dup.csv, line 6, column `time_ms` (#0)",
            "time 0.096 s repeats the previous row's 0.096 s (line 5)",
            "expected strictly increasing times",
        ],
    );
}

/// Issue 15: time going backwards was refused only when it went before the first row, and then
/// as "row 7 of the input" where the file's line is 8 (the index of the data row, counted from
/// 1); the message now gives the file and its own line.
#[test]
fn time_going_back_names_the_file_and_its_line() {
    let csv = example_with(8, |c| c[0] = "100".into());
    refused(
        "back.csv",
        &csv,
        |m| m,
        &[
            "back.csv, line 8, column `time_ms` (#0)",
            "time 0.1 s goes back from the previous row's 0.16 s (line 7)",
        ],
    );
}

/// Issue 15: a second file whose times restart at 0 was appended, its samples stamped before
/// the first file's end.
#[test]
fn second_file_restarting_at_zero_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let second = dir.path().join("second.csv");
    std::fs::copy(root().join("examples/import/arm_log.csv"), &second).unwrap();
    let out = dir.path().join("written.mcap");
    let o = import(
        "examples/import/arm_map.toml",
        &["examples/import/arm_log.csv", second.to_str().unwrap()],
        &out,
    );
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(
        t.contains(
            "second.csv, line 2, column `time_ms` (#0): time 0 s goes back from the last \
                    time of the previous file, 0.352 s (examples/import/arm_log.csv, line 13)"
        ),
        "{t}"
    );
    assert!(!out.exists());
}

/// Issue 15: `rate_hz = 1e300` stamped every sample at the same nanosecond, `1e-300` gave
/// periods past any clock; both were accepted.
#[test]
fn absurd_fixed_rates_are_refused() {
    for rate in ["1e300", "1e-300"] {
        refused(
            "rate.csv",
            &example_with(2, |_| {}),
            |m| {
                m.replace("column = \"time_ms\"", &format!("rate_hz = {rate}"))
                    .replace("unit = \"ms\"", "")
            },
            &[
                "map.toml: `time.rate_hz`",
                "expected a rate from 0.1 to 100000 Hz",
            ],
        );
    }
}

/// Issue 15: a sign of 0.5 was read as its signum, +1.
#[test]
fn fractional_sign_is_refused() {
    refused(
        "sign.csv",
        &example_with(2, |_| {}),
        |m| m.replace("sign = [1, 1, -1, 1, 1, 1]", "sign = [1, 1, -1, 1, 0.5, 1]"),
        &["map.toml: `joints.sign`: joint 5: 0.5: expected 1 or -1"],
    );
}

/// Issue 16: a driver whose torque counts the other way round from its position on one joint
/// could not be mapped (`[joints] sign` flips q, q̇ and τ together). `[signals.*]` give each
/// signal its own sign, scale and offset; a list that contradicts `[joints]` is refused.
#[test]
fn signal_tables_map_each_signal_on_its_own() {
    let dir = tempfile::tempdir().unwrap();
    let map = std::fs::read_to_string(root().join("examples/import/arm_map.toml")).unwrap();
    let per_signal = map.replace(
        "[joints]\n",
        "[signals.q]\nsign = [1, 1, -1, 1, 1, 1]\n[signals.qd]\nsign = [1, 1, -1, 1, 1, 1]\n\
         [signals.tau]\nsign = [1, 1, 1, 1, 1, 1]\nscale = [1, 2, 1, 1, 1, 1]\n\
         offset = [0, 0.5, 0, 0, 0, 0]\n[unused_joints]\n",
    );
    // `[unused_joints]` would be refused: drop the `[joints]` table and its two lists.
    let per_signal: String = per_signal
        .split("[unused_joints]\n")
        .next()
        .unwrap()
        .to_owned()
        + "\n";
    let map_path = dir.path().join("signals.toml");
    std::fs::write(&map_path, &per_signal).unwrap();
    let out = dir.path().join("signals.mcap");
    let o = import(
        map_path.to_str().unwrap(),
        &["examples/import/arm_log.csv"],
        &out,
    );
    assert!(o.status.success(), "{}", text(&o));
    let rec = read_recording(&out).unwrap();
    let deg = std::f64::consts::PI / 180.0;
    let s1 = &rec.samples[1];
    // Joint 3's position is flipped, its torque not; joint 2's torque doubled and offset.
    assert!((s1.state.q_rad[2] - 40.11 * deg).abs() < 1e-12);
    assert!((s1.state.tau_nm[2] + 5.53).abs() < 1e-12);
    assert!((s1.state.tau_nm[1] - (2.0 * -1.95 + 0.5)).abs() < 1e-12);
    // The commands follow their signal's sign: q3_cmd is flipped like q3.
    assert!((s1.command.q_rad[2] - 40.11 * deg).abs() < 1e-12);

    // A torque sign in `[signals.tau]` that contradicts `[joints]` is refused.
    let clash = dir.path().join("clash.toml");
    std::fs::write(
        &clash,
        map.replace(
            "[joints]\n",
            "[signals.tau]\nsign = [1, 1, 1, 1, 1, 1]\n[joints]\n",
        ),
    )
    .unwrap();
    let o = import(
        clash.to_str().unwrap(),
        &["examples/import/arm_log.csv"],
        &out,
    );
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let t = text(&o);
    assert!(
        t.contains("clash.toml: `signals.tau.sign`: joint 3: 1 here but -1 in `joints.sign`"),
        "{t}"
    );
}
