//! The models the repository ships (`models/arx-copre/`, `models/g1-copre/`, made by
//! `models/build.sh`): each loads, raises no confirmed alarm on fresh contact-free motion of the
//! robot it was trained for (runs it never saw: `--runs-seed 11`), and detects the 3.5 N push.

#![allow(clippy::unwrap_used)]

use std::path::Path;

use super::copre_ok;

/// `(start, end)` of each event `copre detect` prints.
fn events(out: &str) -> Vec<(f64, f64)> {
    out.lines()
        .filter_map(|l| {
            let rest = l.strip_prefix("contact ")?;
            let mut it = rest.split_whitespace();
            let a = it.next()?.parse().ok()?;
            let _s = it.next()?;
            let _dash = it.next()?;
            let b = it.next()?.parse().ok()?;
            Some((a, b))
        })
        .collect()
}

fn check(robot: &str, model: &str, contact_free: &[&str]) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    assert!(
        root.join(model).join("config.json").is_file(),
        "{model} is missing: run models/build.sh"
    );
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("fresh");
    let d = data.to_str().unwrap();
    copre_ok(&[
        "sim",
        "record",
        "--robot",
        robot,
        "--profile",
        "quick",
        "--seed",
        "7",
        "--runs-seed",
        "11",
        "--out",
        d,
    ]);
    for f in contact_free {
        let file = data.join(f);
        let out = copre_ok(&["detect", "--model", model, file.to_str().unwrap()]);
        assert!(out.contains("0 contact event(s)"), "{robot} {f}:\n{out}");
    }
    // The 930 g stack resists with 3.5 N; its push starts at 2.3 s.
    let manifest = std::fs::read_to_string(data.join("manifest.json")).unwrap();
    assert!(
        manifest.contains("contact_0930g_v040_r0.mcap"),
        "{manifest}"
    );
    let file = data.join("contact_0930g_v040_r0.mcap");
    let out = copre_ok(&["detect", "--model", model, file.to_str().unwrap()]);
    let ev = events(&out);
    assert!(
        ev.iter().any(|&(a, _)| a > 2.3),
        "{robot}: no detection of the 3.5 N push:\n{out}"
    );
    assert!(
        ev.iter().all(|&(a, _)| a > 2.3),
        "{robot}: an alarm before the push:\n{out}"
    );
}

#[test]
fn the_shipped_arx_model_is_quiet_without_contact_and_detects_3_5_n() {
    check(
        "arx",
        "models/arx-copre",
        &[
            "heldout_task_task_v020_r0.mcap",
            "heldout_task_task_v040_r0.mcap",
            "heldout_task_task_v060_r0.mcap",
            "calibration_task_v040_r0.mcap",
        ],
    );
}

#[test]
fn the_shipped_g1_model_is_quiet_without_contact_and_detects_3_5_n() {
    check(
        "g1",
        "models/g1-copre",
        &[
            "crossfit_task_v040_r0.mcap",
            "crossfit_task_v040_r1.mcap",
            "validation_task_v020_r0.mcap",
            "validation_task_v060_r0.mcap",
        ],
    );
}
