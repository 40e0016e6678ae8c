//! `copre import csv`: the shipped example imports with its units and signs applied and its
//! contact labels kept as ground truth; bad maps and rows are refused naming the file, the
//! file's line and the column (exit 2, nothing written); `copre train` takes imported files;
//! `--check` finds a flipped torque sign and a scale error on a simulated log.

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

pub(crate) fn text(o: &Output) -> String {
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
/// given) in `dir`, joint `flip`'s torque negated (`usize::MAX`: none).
fn imported_sweeps(dir: &tempfile::TempDir, flip: usize) -> Vec<PathBuf> {
    imported_sweeps_at(dir.path(), flip, 31.25, None)
}

/// Two imported logs of 12.8 s of slow gravity-loaded sweeps of the ARX L5 sampled at
/// `rate_hz`, named `robot` (default: the URDF's stem, `arx_l5`), joint `flip`'s torque sign
/// flipped (none when `flip` ≥ 6), in `dir`.
pub(crate) fn imported_sweeps_at(
    dir: &Path,
    flip: usize,
    rate_hz: f64,
    robot: Option<&str>,
) -> Vec<PathBuf> {
    let chain = copre_robot::models::arx_l5().expect("test set-up");
    let g = copre_robot::math::default_gravity();
    let map = dir.join("map.toml");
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
            "{}[time]\nrate_hz = {rate_hz}\n[columns]\nq = {}\nqd = {}\ntau = {}\nq_cmd = {}\n\
             qd_cmd = {}\n[gains]\nkp = [80, 70, 70, 30, 30, 20]\nkd = [2, 2, 2, 1, 1, 0.7]\n",
            robot
                .map(|r| format!("robot = \"{r}\"\n"))
                .unwrap_or_default(),
            cols("q"),
            cols("qd"),
            cols("tau"),
            cols("qc"),
            cols("qdc")
        ),
    )
    .expect("test set-up");
    let mut outs = Vec::new();
    for (f, phase) in [("a", 0.0), ("b", 1.0)] {
        let mut csv = String::new();
        let head: Vec<String> = ["q", "qd", "tau", "qc", "qdc"]
            .iter()
            .flat_map(|p| (1..=6).map(move |j| format!("{p}{j}")))
            .collect();
        csv.push_str(&head.join(","));
        csv.push('\n');
        let rows = (12.8 * rate_hz).round() as usize;
        for k in 0..rows {
            let t = k as f64 / rate_hz;
            let w = 0.7;
            let q: Vec<f64> = (0..6)
                .map(|j| {
                    [0.0, 0.9, 0.7, -1.0, 0.0, 0.0][j] + 0.2 * (w * t + phase + j as f64).sin()
                })
                .collect();
            let qd: Vec<f64> = (0..6)
                .map(|j| 0.2 * w * (w * t + phase + j as f64).cos())
                .collect();
            let mut tau = chain.gravity_torques(&q, &g);
            if flip < 6 {
                tau[flip] = -tau[flip];
            }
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
        let path = dir.join(format!("{f}.csv"));
        std::fs::write(&path, csv).expect("test set-up");
        let out = dir.join(format!("{f}.mcap"));
        let o = import(
            map.to_str().expect("test set-up"),
            &[path.to_str().expect("test set-up")],
            &out,
        );
        assert!(o.status.success(), "{}", text(&o));
        assert_eq!(
            read_recording(&out).expect("test set-up").command_source,
            CommandSource::Recorded
        );
        outs.push(out);
    }
    outs
}

/// `copre train` reads imported logs, splits them into training and validation, and trains.
#[test]
fn train_accepts_imported_logs() {
    let dir = tempfile::tempdir().unwrap();
    let outs = imported_sweeps(&dir, usize::MAX);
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

/// Issue 16: a training run on logs whose torque reads against the model's gravity says so
/// before it trains: refused (exit 2) naming the joint, unless `--ignore-model-check`.
#[test]
fn train_refuses_logs_whose_torque_reads_against_gravity() {
    let dir = tempfile::tempdir().unwrap();
    let outs = imported_sweeps(&dir, 2);
    let model = dir.path().join("model");
    let train = |extra: &[&str]| {
        let mut args = vec![
            "train",
            "--data",
            outs[0].to_str().unwrap(),
            outs[1].to_str().unwrap(),
            "--out",
            model.to_str().unwrap(),
            "--epochs",
            "1",
        ];
        args.extend_from_slice(extra);
        copre(&args)
    };
    let o = train(&[]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(
        t.contains("read against the robot model on joint3") && t.contains("--ignore-model-check"),
        "{t}"
    );
    assert!(!model.exists());
    let o = train(&["--ignore-model-check"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("training anyway"), "{}", text(&o));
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

/// Records a broad contact-free run of the simulated ARX (instance `instance`, run `run`) of
/// `secs` into `path`, with an optional payload only the plant knows.
pub(crate) fn sim_broad(
    path: &Path,
    instance: u64,
    run: u64,
    secs: f64,
    payload: Option<copre_robot::Payload>,
) {
    use copre_sim::trial::{TrialKind, TrialSpec, run_trial};
    let robot = copre_sim::RobotKind::Arx;
    let nominal = copre_sim::sim_arm::nominal_chain(robot).expect("test set-up");
    let mut spec = TrialSpec::new(
        robot,
        TrialKind::Broad {
            duration_secs: secs,
        },
        instance,
        run,
    );
    spec.payload = payload;
    let meta = copre_robot::recording::RecordingMeta {
        robot: nominal.robot_name().to_string(),
        joint_names: nominal.joint_names(),
        sample_period_secs: 0.032,
        producer: "import_csv test".into(),
        extra: Default::default(),
    };
    let mut w =
        copre_robot::recording::RecordingWriter::create(path, &meta, Some(nominal.urdf_text()))
            .expect("test set-up");
    run_trial(&spec, Some(&mut w)).expect("test set-up");
    w.finish().expect("test set-up");
}

/// A `[signals.tau]` list printed by `--check` (`sign`, `scale` or `offset`).
pub(crate) fn printed_list(out: &str, key: &str) -> Vec<f64> {
    let tail = &out[out.rfind("[signals.tau]").expect("map lines printed")..];
    let line = tail
        .lines()
        .find(|l| l.starts_with(&format!("{key} = [")))
        .expect("the list");
    line[key.len() + 4..line.len() - 1]
        .split(", ")
        .map(|x| x.parse().expect("test set-up"))
        .collect()
}

/// The goal of issue 16: a simulated log exported to CSV, then joint 2's torque column negated
/// and joint 3's read 10 % high (as a driver with another sign convention and a wrong current
/// constant would log it), and joint 5's velocity negated (issue 15, H09). `--check` on the
/// exported map flags all three, and the `[signals.*]` lines it prints, added to the map, make
/// the check pass. A velocity logged in deg/s is found too, and the torques are still checked. On the clean export the fitted gains
/// match the simulated readout's hidden per-joint gains.
#[test]
fn check_finds_a_flipped_torque_sign_and_a_scale_error() {
    let dir = tempfile::tempdir().unwrap();
    let mcap = dir.path().join("broad.mcap");
    let instance = 3;
    sim_broad(&mcap, instance, 11, 90.0, None);
    let csv = dir.path().join("broad.csv");
    let o = copre(&[
        "log",
        "export",
        mcap.to_str().unwrap(),
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let map = dir.path().join("broad.csv.map.toml");
    let check = |map: &Path, csv: &Path| {
        copre(&[
            "import",
            "csv",
            "--check",
            "--map",
            map.to_str().unwrap(),
            "--urdf",
            "robot/models/arx_l5.urdf",
            csv.to_str().unwrap(),
        ])
    };
    let clean = check(&map, &csv);
    let clean_text = text(&clean);
    println!("{clean_text}");
    let clean_scale = printed_list(&clean_text, "scale");
    let hidden = copre_sim::readout::ArxReadout::l5(instance)
        .gains()
        .to_vec();
    println!("hidden readout gains: {hidden:?}");

    // Corrupt the torque columns: tau2 negated, tau3 × 1.1; and dq5 negated.
    let text_in = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text_in.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let (c2, c3, v4, v5) = (col("tau2"), col("tau3"), col("dq4"), col("dq5"));
    let mut out = header.join(",") + "\n";
    let mut degrees = out.clone();
    for l in lines {
        let mut cells: Vec<String> = l.split(',').map(str::to_string).collect();
        let v2: f64 = cells[c2].parse().unwrap();
        let v3: f64 = cells[c3].parse().unwrap();
        cells[c2] = format!("{}", -v2);
        cells[c3] = format!("{}", v3 * 1.1);
        let w5: f64 = cells[v5].parse().unwrap();
        cells[v5] = format!("{}", -w5);
        out += &cells.join(",");
        out.push('\n');
        let mut cells: Vec<String> = l.split(',').map(str::to_string).collect();
        let w4: f64 = cells[v4].parse().unwrap();
        cells[v4] = format!("{}", w4.to_degrees());
        degrees += &cells.join(",");
        degrees.push('\n');
    }
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, out).unwrap();
    let in_degrees = dir.path().join("degrees.csv");
    std::fs::write(&in_degrees, degrees).unwrap();
    let o = check(&map, &in_degrees);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    let deg_row = t
        .lines()
        .find(|l| l.trim_start().starts_with("joint4") && l.contains("position's rate"))
        .unwrap_or_else(|| panic!("{t}"));
    assert!(deg_row.contains("looks like deg/s"), "{t}");
    // Δq/Δt stood in for the velocity: the torques (which are right) still agree.
    assert!(
        !t.contains("FLIPPED") && t.contains("agrees with the model"),
        "{t}"
    );
    let o = check(&map, &bad);
    let t = text(&o);
    println!("{t}");
    assert_eq!(o.status.code(), Some(1), "{t}");
    let row = |name: &str| {
        t.lines()
            .find(|l| l.trim_start().starts_with(name))
            .unwrap()
            .to_owned()
    };
    assert!(row("joint2").contains("SIGN FLIPPED"), "{t}");
    assert!(row("joint3").contains("SCALE"), "{t}");
    let velocity_row = |name: &str| {
        t.lines()
            .find(|l| l.trim_start().starts_with(name) && l.contains("position's rate"))
            .unwrap_or_else(|| panic!("no velocity row for {name} in {t}"))
            .to_owned()
    };
    assert!(velocity_row("joint5").contains("SIGN FLIPPED"), "{t}");
    for j in ["joint1", "joint2", "joint3", "joint4", "joint6"] {
        assert!(velocity_row(j).contains("agrees"), "{t}");
    }
    let sign = printed_list(&t, "sign");
    let scale = printed_list(&t, "scale");
    assert_eq!(sign, vec![1.0, -1.0, 1.0, 1.0, 1.0, 1.0], "{t}");
    // Joint 3's correction is the clean one divided by 1.1; the others are the clean ones.
    assert!(
        (scale[2] * 1.1 / clean_scale[2] - 1.0).abs() < 0.005,
        "{scale:?}"
    );
    for j in [1, 3, 4] {
        assert!((scale[j] / clean_scale[j] - 1.0).abs() < 0.005, "{scale:?}");
    }
    // Where gravity determines the gain, the clean fit finds the readout's hidden gain, within
    // what the nominal model's own error allows (its link 3 is 81 g lighter than the plant's,
    // which joints 2 and 3 carry).
    for j in 1..4 {
        let ratio = 1.0 / clean_scale[j] / hidden[j];
        assert!(
            (ratio - 1.0).abs() < 0.1,
            "joint {}: fitted {} vs hidden {}",
            j + 1,
            1.0 / clean_scale[j],
            hidden[j]
        );
    }

    // The printed lines, added to the map, make the check pass.
    let lines = &t[t.rfind("[signals.q]\n").unwrap()..];
    let fixed = dir.path().join("fixed.toml");
    std::fs::write(
        &fixed,
        std::fs::read_to_string(&map).unwrap() + "\n" + lines,
    )
    .unwrap();
    let o = check(&fixed, &bad);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        !text(&o).contains("FLIPPED") && !text(&o).contains("SCALE"),
        "{}",
        text(&o)
    );
}

/// Regression: `/dev/zero` (or a huge binary file) given as a CSV was read as one endless row
/// until the process ran out of memory (killed, no message). A line longer than a log's rows
/// can be is refused, naming the file.
#[test]
fn a_device_without_line_breaks_is_refused_not_read_into_memory() {
    let dir = tempfile::tempdir().expect("test set-up");
    let map =
        std::fs::read_to_string(root().join("examples/import/arm_map.toml")).expect("test set-up");
    let map_path = dir.path().join("map.toml");
    std::fs::write(&map_path, map).expect("test set-up");
    let out = dir.path().join("written.mcap");
    let o = import(
        map_path.to_str().expect("test set-up"),
        &["/dev/zero"],
        &out,
    );
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(t.contains("/dev/zero") && t.contains("longer than"), "{t}");
    assert!(!out.exists());
}
