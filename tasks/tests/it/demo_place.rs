//! `tasks place --scene cup` and `tasks insert-book` end to end, headless, with the shipped ARX
//! model (compiled into the binary): the detector stops the arm at the cup or at a neighbouring
//! book's spine, the arm retreats and a retry succeeds; without a detector the cup tips and the
//! book jams; the same seed gives the same summary; contact-free episodes raise no alarm; the
//! binary runs from any folder; `copre place` is the same command.

#![allow(clippy::unwrap_used)]

use std::process::Output;

use super::{copre, tasks, tasks_in, text};

/// The value of `key: value` in a summary.
fn field<'a>(summary: &'a str, key: &str) -> &'a str {
    summary
        .lines()
        .find_map(|l| l.strip_prefix(&format!("{key}: ")))
        .unwrap_or_else(|| panic!("no `{key}` in\n{summary}"))
}

fn both(out: &Output) -> String {
    format!("{}{}", text(&out.stdout), text(&out.stderr))
}

/// The number before the unit in a `value unit` field.
fn number(summary: &str, key: &str) -> f64 {
    field(summary, key)
        .split_whitespace()
        .next()
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("`{key}` is not a number in\n{summary}"))
}

#[test]
fn copre_stops_at_the_cup_retreats_and_places_beside_it() {
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("cup.rrd");
    let out = tasks(&[
        "place",
        "--scene",
        "cup",
        "--nominal-scene",
        "--seed",
        "1",
        "--rrd",
        rrd.to_str().unwrap(),
    ]);
    let s = both(&out);
    assert_eq!(out.status.code(), Some(0), "{s}");
    assert_eq!(field(&s, "success"), "true", "{s}");
    assert!(field(&s, "contacts").parse::<usize>().unwrap() >= 1, "{s}");
    assert!(field(&s, "attempts").parse::<usize>().unwrap() >= 2, "{s}");
    assert!(number(&s, "cup tilt") < 10.0, "{s}");
    // The detector confirmed the contact after the block first touched the cup.
    assert!(
        number(&s, "first detection") > number(&s, "first true contact"),
        "{s}"
    );
    assert!(s.contains("contact confirmed"), "{s}");
    let bytes = std::fs::read(&rrd).unwrap();
    assert_eq!(&bytes[..4], b"RRF2");
    rrd_has_entities(
        &rrd,
        &[
            "/world/arm/link6",
            "/world/objects/table",
            "/world/objects/cup",
            "/world/objects/held",
            "/world/objects/block",
            "/world/belief",
            "/world/candidates",
            "/world/contacts/f_hat",
            "/world/ee_path",
            "/detector/normalized_score",
            "/detector/threshold",
            "/events",
        ],
    );
}

/// Checks with the Rerun CLI (CI installs it in target/ci-venv; `COPRE_RERUN_CLI` overrides)
/// that `rrd` holds `entities`; skips with a notice when the CLI is absent.
fn rrd_has_entities(rrd: &std::path::Path, entities: &[&str]) {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let cli = std::env::var_os("COPRE_RERUN_CLI")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| root.join("target/ci-venv/bin/rerun"));
    if !cli.exists() {
        eprintln!("skipping the Rerun CLI check: {} not found", cli.display());
        return;
    }
    let out = std::process::Command::new(&cli)
        .args(["rrd", "stats"])
        .arg(rrd)
        .env("RERUN_ANALYTICS", "0")
        .output()
        .unwrap();
    let s = both(&out);
    assert!(out.status.success(), "rerun rrd stats failed:\n{s}");
    for want in entities {
        assert!(
            s.lines()
                .any(|l| l.trim_start().starts_with(&format!("{want}:"))),
            "missing {want} in\n{s}"
        );
    }
}

/// Without a detector the arm pushes the cup on: it tilts past the 10° success bound (19° in
/// this scene, where the ARX's gearbox friction leaves the tip short of its command; it tipped
/// over before the ARX had load-dependent friction).
#[test]
fn without_a_detector_the_arm_pushes_the_cup_over_the_bound() {
    let out = tasks(&[
        "place",
        "--scene",
        "cup",
        "--nominal-scene",
        "--detector",
        "none",
    ]);
    let s = both(&out);
    assert_eq!(out.status.code(), Some(1), "{s}");
    assert_eq!(field(&s, "success"), "false", "{s}");
    assert!(number(&s, "cup tilt") > 10.0, "{s}");
    assert_eq!(field(&s, "contacts"), "0", "{s}");
}

#[test]
fn the_same_seed_gives_the_same_summary() {
    let strip = |o: &Output| {
        text(&o.stdout)
            .lines()
            .filter(|l| !l.starts_with("wall time"))
            .collect::<Vec<_>>()
            .join("\n")
    };
    for cmd in ["place", "insert-book"] {
        let a = tasks(&[cmd, "--seed", "3"]);
        let b = tasks(&[cmd, "--seed", "3"]);
        assert_eq!(strip(&a), strip(&b));
        assert!(strip(&a).contains("attempts: "), "{}", both(&a));
        // `copre place` is the same command.
        let c = copre(&[cmd, "--seed", "3"]);
        assert_eq!(strip(&a), strip(&c));
    }
}

/// An installed `tasks` runs from any folder: the shipped models are compiled in.
#[test]
fn tasks_place_runs_from_a_folder_outside_the_repository() {
    let dir = tempfile::tempdir().unwrap();
    let out = tasks_in(
        Some(dir.path()),
        &["place", "--scene", "cup", "--nominal-scene", "--seed", "1"],
    );
    let s = both(&out);
    assert_eq!(out.status.code(), Some(0), "{s}");
    assert_eq!(field(&s, "success"), "true", "{s}");
    assert!(field(&s, "contacts").parse::<usize>().unwrap() >= 1, "{s}");
}

#[test]
fn copre_finds_the_gap_after_touching_a_neighbour() {
    // The gap 7 mm from where it is believed, to +y: the first insertion meets a spine. (The
    // mirrored scene, −7 mm, is one of CoPRE's insertion failures: the first push, at 0, turns
    // the neighbour it meets by a few degrees, its front then juts into the gap and blocks the
    // attempts that would fit; see the notes of issues 14 and 17.)
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("books.rrd");
    let mcap = dir.path().join("books.mcap");
    let out = tasks(&[
        "insert-book",
        "--gap-offset-mm",
        "7",
        "--seed",
        "2",
        "--rrd",
        rrd.to_str().unwrap(),
        "--mcap",
        mcap.to_str().unwrap(),
    ]);
    let s = both(&out);
    assert_eq!(out.status.code(), Some(0), "{s}");
    rrd_has_entities(
        &rrd,
        &[
            "/world/objects/book0",
            "/world/objects/back_board",
            "/world/objects/inserted_book",
            "/world/belief",
            "/world/contacts/f_hat",
        ],
    );
    // The summary names both files it wrote.
    assert!(
        s.contains(&format!("mcap recording: {}", mcap.display())),
        "{s}"
    );
    assert!(
        s.contains(&format!("rerun recording: {}", rrd.display())),
        "{s}"
    );
    // The MCAP recording reads back as a copre recording with the demo's events.
    let info = super::copre_ok(&["log", "info", mcap.to_str().unwrap()]);
    assert!(info.contains("/joint_states"), "{info}");
    assert!(info.contains("insert-book"), "{info}");
    assert_eq!(field(&s, "inserted"), "true", "{s}");
    assert!(field(&s, "contacts").parse::<usize>().unwrap() >= 1, "{s}");
    assert!(number(&s, "books tilt") < 10.0, "{s}");
    assert!(number(&s, "peak contact force") < 5.0, "{s}");
    // Without a detector the same insertion jams against the spine and pushes hard.
    let out = tasks(&[
        "insert-book",
        "--gap-offset-mm",
        "7",
        "--seed",
        "2",
        "--detector",
        "none",
    ]);
    let s = both(&out);
    assert_eq!(out.status.code(), Some(1), "{s}");
    assert_eq!(field(&s, "inserted"), "false", "{s}");
    assert!(field(&s, "outcome").contains("jammed"), "{s}");
    assert!(number(&s, "peak contact force") > 5.0, "{s}");
}

#[test]
fn contact_free_episodes_raise_no_alarm_and_trials_make_a_table() {
    for cmd in ["place", "insert-book"] {
        let out = tasks(&[cmd, "--scene", "free", "--trials", "4", "--seed", "5000"]);
        let s = both(&out);
        assert_eq!(out.status.code(), Some(0), "{s}");
        // One attempt each: no false alarm stopped an approach.
        let row = s
            .lines()
            .find(|l| l.starts_with("| copre |"))
            .unwrap_or_else(|| panic!("{s}"));
        let cols: Vec<&str> = row.split('|').map(str::trim).collect();
        assert_eq!(cols[2], "4", "{row}");
        assert_eq!(cols[3], "100.0 %", "{row}");
        assert_eq!(cols[4], "51.0–100.0 %", "{row}");
        assert_eq!(cols[6], "1.00", "{row}");
    }
    // The table is the result: it exits 0 although `none` fails every scene. Each detector gets
    // its own model folder.
    let out = tasks(&[
        "place",
        "--trials",
        "2",
        "--detector",
        "copre,none",
        "--model",
        "copre=models/arx-copre",
    ]);
    let s = both(&out);
    assert_eq!(out.status.code(), Some(0), "{s}");
    assert!(s.contains("| copre | 2 | 100.0 % |"), "{s}");
    assert!(s.contains("| none | 2 | 0.0 % |"), "{s}");
    // The header and the line under the table say what success and tipped mean.
    assert!(
        s.contains("| success (cup < 10°) | 95 % CI | cup tipped (> 20°) |"),
        "{s}"
    );
    assert!(s.contains("cup tipped: the cup tilted past 20°"), "{s}");
}

#[test]
fn bad_flags_and_folders_exit_2() {
    // The CoPRE folder is not a `next` model.
    let out = tasks(&["place", "--detector", "next", "--model", "models/arx-copre"]);
    assert_eq!(out.status.code(), Some(2), "{}", both(&out));
    assert!(both(&out).contains("method"), "{}", both(&out));
    let out = tasks(&["place", "--model", "/nonexistent/model"]);
    assert_eq!(out.status.code(), Some(2), "{}", both(&out));
    assert!(both(&out).contains("/nonexistent/model"), "{}", both(&out));
    for args in [
        &["place", "--cup-at", "0.01"][..],
        &["place", "--cup-at", "0.01,nan"],
        &["place", "--scene", "free", "--nominal-scene"],
        &["place", "--trials", "0"],
        &["insert-book", "--gap-offset-mm", "80"],
        &["insert-book", "--max-attempts", "0"],
        &["insert-book", "--trials", "2", "--rrd", "x.rrd"],
        &[
            "place",
            "--detector",
            "copre,dynamics",
            "--model",
            "models/arx-copre",
        ],
        &["place", "--model", "gru=models/arx-copre"],
        &["place", "--arm", "arx"],
        &["place", "--can", "can0"],
        &["place", "--arm", "arx", "--can", "copre-no-such-can9"],
    ] {
        let out = tasks(args);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", both(&out));
    }
}
