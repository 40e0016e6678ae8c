//! The unmodelled load at the tool (`--check --load`), estimated by least squares on the gravity
//! torques of a simulated log's slow stretches, against the payload only the simulated plant
//! knows.

use std::path::{Path, PathBuf};

use super::copre;
use crate::import_csv::{printed_list, sim_broad, text};

/// Exports `mcap` to CSV next to it: the CSV and its map.
fn export(mcap: &Path) -> (PathBuf, PathBuf) {
    let csv = mcap.with_extension("csv");
    let o = copre(&[
        "log",
        "export",
        mcap.to_str().expect("test set-up"),
        "--out",
        csv.to_str().expect("test set-up"),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let map = PathBuf::from(format!("{}.map.toml", csv.display()));
    (csv, map)
}

fn check(map: &Path, csv: &Path, load: bool) -> String {
    let mut args = vec![
        "import",
        "csv",
        "--check",
        "--map",
        map.to_str().expect("test set-up"),
        "--urdf",
        "robot/models/arx_l5.urdf",
        csv.to_str().expect("test set-up"),
    ];
    if load {
        args.push("--load");
    }
    let o = copre(&args);
    assert!(o.status.code().is_some_and(|c| c <= 1), "{}", text(&o));
    text(&o)
}

/// `(mass, [cx, cy, cz])` from the report's load line.
fn load_of(report: &str) -> (f64, [f64; 3]) {
    let line = report
        .lines()
        .find(|l| l.trim_start().starts_with("mass "))
        .unwrap_or_else(|| panic!("no load line in: {report}"));
    let nums: Vec<f64> = line
        .split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-'))
        .filter_map(|x| x.parse().ok())
        .collect();
    // mass, ±, cx, cy, cz, ±x, ±y, ±z
    (nums[0], [nums[2], nums[3], nums[4]])
}

/// The goal of issue 16: a 200 g payload off the tool's axis, which the nominal model, the
/// controller and the readout's consumers do not know, recovered within 10 % in mass and 1 cm
/// in centre of mass. As a user would: the map is checked first on a log without the payload
/// (its `[signals.tau]` lines correct the readout's hidden per-joint gains and, in part, the
/// nominal model's error), then the load is fitted on a log with it (six minutes of broad
/// contact-free motion of the same simulated arm). Instance 3 was the first one tried; over
/// instances 3, 7, 11, 19 and 23 (README, "Checking a map") the mass came within 3.4 % and the
/// centre of mass within 2.5–11.4 mm, the along-the-tool offset of the farther loads short by
/// about 1 cm: this test holds for this instance, not for every one.
#[test]
fn load_estimate_recovers_a_simulated_payload() {
    let dir = tempfile::tempdir().unwrap();
    let bare = dir.path().join("bare.mcap");
    sim_broad(&bare, 3, 11, 90.0, None);
    let com = [0.04, 0.015, -0.01];
    let payload = copre_robot::Payload {
        mass_kg: 0.2,
        com_in_tip_m: com,
    };
    let loaded = dir.path().join("loaded.mcap");
    sim_broad(&loaded, 3, 21, 360.0, Some(payload));
    let (bare_csv, bare_map) = export(&bare);
    let (loaded_csv, loaded_map) = export(&loaded);

    // The map lines from the log without the payload, added to the loaded log's map.
    let t = check(&bare_map, &bare_csv, false);
    let lines = &t[t.rfind("[signals.tau]").unwrap()..];
    assert_eq!(printed_list(&t, "sign"), vec![1.0; 6], "{t}");
    let fixed = dir.path().join("fixed.toml");
    std::fs::write(
        &fixed,
        std::fs::read_to_string(&loaded_map).unwrap() + "\n" + lines,
    )
    .unwrap();
    let t = check(&fixed, &loaded_csv, true);
    println!("{t}");
    let (m, c) = load_of(&t);
    assert!((m - 0.2).abs() <= 0.02, "mass {m} kg vs 0.2 kg: {t}");
    let err = ((c[0] - com[0]).powi(2) + (c[1] - com[1]).powi(2) + (c[2] - com[2]).powi(2)).sqrt();
    assert!(
        err <= 0.01,
        "centre of mass {c:?} vs {com:?} ({err} m off): {t}"
    );

    // The URDF written with the load: the loaded log checked against it shows (almost) none.
    let with_tool = dir.path().join("arx_l5_with_tool.urdf");
    let o = copre(&[
        "import",
        "csv",
        "--check",
        "--load",
        "--write-urdf",
        with_tool.to_str().unwrap(),
        "--map",
        fixed.to_str().unwrap(),
        "--urdf",
        "robot/models/arx_l5.urdf",
        loaded_csv.to_str().unwrap(),
    ]);
    assert!(o.status.code().is_some_and(|c| c <= 1), "{}", text(&o));
    let tool = copre_robot::Chain::from_urdf_file(&with_tool, None, None).unwrap();
    let nominal = copre_robot::models::arx_l5().unwrap();
    assert!((tool.total_mass_kg() - nominal.total_mass_kg() - m).abs() < 1e-3);
    let o = copre(&[
        "import",
        "csv",
        "--check",
        "--load",
        "--map",
        fixed.to_str().unwrap(),
        "--urdf",
        with_tool.to_str().unwrap(),
        loaded_csv.to_str().unwrap(),
    ]);
    let (m1, _) = load_of(&text(&o));
    assert!(
        m1.abs() <= 0.02,
        "{m1} kg left with the tool in the URDF: {}",
        text(&o)
    );

    // The log without the payload, with its own lines, shows no load.
    let fixed_bare = dir.path().join("fixed_bare.toml");
    std::fs::write(
        &fixed_bare,
        std::fs::read_to_string(&bare_map).unwrap() + "\n" + lines,
    )
    .unwrap();
    let (m0, _) = load_of(&check(&fixed_bare, &bare_csv, true));
    assert!(m0.abs() <= 0.02, "{m0} kg on the bare log");
}

/// `copre log check` on a recording: the per-joint table from the recording's own URDF; a
/// missing file or a URDF of another arm is a usage error (exit 2).
#[test]
fn log_check_reads_recordings() {
    let dir = tempfile::tempdir().unwrap();
    let mcap = dir.path().join("short.mcap");
    sim_broad(&mcap, 5, 3, 30.0, None);
    let o = copre(&["log", "check", mcap.to_str().unwrap()]);
    let t = text(&o);
    assert!(o.status.code().is_some_and(|c| c <= 1), "{t}");
    assert!(t.contains("model check:") && t.contains("joint2"), "{t}");
    let o = copre(&["log", "check", "no_such.mcap"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("no_such.mcap"), "{}", text(&o));
    let o = copre(&[
        "log",
        "check",
        "--urdf",
        "robot/models/g1_right_arm.urdf",
        mcap.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
}
