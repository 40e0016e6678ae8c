#![allow(clippy::unwrap_used)]
//! `copre benchmark --logs`: logs of an arm copre does not know by name go through the user's
//! path end to end. The quick ARX protocol is exported to CSV (`copre log export`), imported
//! back as `lab_arm` (`copre import csv`), listed in a hand-written manifest, and benchmarked:
//! the report's table equals results.json, every labelled contact is an evaluated event, and a
//! folder without a manifest or with an unlabelled contact log is refused (exit 2).

use std::path::Path;

use serde_json::Value;

use super::{copre, copre_ok as ok};

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// Exports `src` and imports it into `dst` under the robot name `lab_arm`, keeping or dropping
/// the contact label.
fn reimport(src: &Path, dst: &Path, keep_label: bool) {
    let csv = dst.with_extension("csv");
    let map = dst.with_extension("map.toml");
    ok(&[
        "log",
        "export",
        src.to_str().unwrap(),
        "--out",
        csv.to_str().unwrap(),
        "--map",
        map.to_str().unwrap(),
    ]);
    let mut text = std::fs::read_to_string(&map).unwrap();
    assert!(text.contains("robot = \"arx_l5\""), "{text}");
    text = text.replace("robot = \"arx_l5\"", "robot = \"lab_arm\"");
    if !keep_label {
        text = text.replace("contact = \"in_contact\"", "");
    }
    std::fs::write(&map, text).unwrap();
    ok(&[
        "import",
        "csv",
        "--map",
        map.to_str().unwrap(),
        "--urdf",
        "robot/models/arx_l5.urdf",
        csv.to_str().unwrap(),
        "--out",
        dst.to_str().unwrap(),
    ]);
}

#[test]
fn benchmark_runs_on_imported_logs_from_a_user_manifest() {
    let dir = tempfile::tempdir().unwrap();
    let sim = dir.path().join("sim");
    ok(&[
        "sim",
        "record",
        "--robot",
        "arx",
        "--profile",
        "quick",
        "--seed",
        "3",
        "--out",
        sim.to_str().unwrap(),
    ]);
    let manifest: Value =
        serde_json::from_str(&std::fs::read_to_string(sim.join("manifest.json")).unwrap()).unwrap();
    let logs = dir.path().join("logs");
    std::fs::create_dir_all(&logs).unwrap();
    let mut entries = Vec::new();
    let mut contact_files = Vec::new();
    for e in manifest["files"].as_array().unwrap() {
        let file = e["file"].as_str().unwrap();
        let role = e["role"].as_str().unwrap();
        let name = format!("lab_{}", file);
        reimport(&sim.join(file), &logs.join(&name), true);
        // The user's own kinds: one motion set per kind of the protocol.
        let kind = e["kind"]
            .as_str()
            .unwrap()
            .replace("task_matched", "pushing");
        entries.push(serde_json::json!({"path": name, "role": role, "kind": kind}));
        if role == "contact" {
            contact_files.push(logs.join(&name));
        }
    }
    let out = dir.path().join("out");
    let args = [
        "benchmark",
        "--logs",
        logs.to_str().unwrap(),
        "--profile",
        "tiny",
        "--out",
        out.to_str().unwrap(),
    ];
    // No manifest yet: refused, naming the file it looked for.
    let o = copre(&args);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("manifest.json"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    std::fs::write(
        logs.join("manifest.json"),
        serde_json::to_string_pretty(&serde_json::json!({ "files": entries })).unwrap(),
    )
    .unwrap();
    let text = ok(&args);
    assert!(text.contains("report.md"), "{text}");
    let results: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert_eq!(results["format"], "copre-log-benchmark-results");
    assert_eq!(results["robot"], "lab_arm");
    assert!(report.contains("Nothing is tuned on the contact logs"));
    // The event definition is stated, and every event has its row.
    assert!(
        report.contains("Labels: every label stretch counted as an event")
            && report.contains("## Per event")
            && report.contains("## Recall at equal false-alarm time"),
        "{report}"
    );
    assert!(out.join("plots/operating.png").is_file());
    // Every contact log of the quick protocol pushes one stack once: one event each.
    let mut events = 0;
    for c in &contact_files {
        let gt = copre_robot::recording::read_ground_truth(c).unwrap();
        events += copre_detector::metrics::label_events(&gt.contact_label, 0.1).len();
    }
    assert_eq!(events, contact_files.len());
    let methods = results["methods"].as_array().unwrap();
    let labels: Vec<&str> = methods
        .iter()
        .map(|m| m["label"].as_str().unwrap())
        .collect();
    assert_eq!(
        labels,
        ["CoPRE", "Dynamics baseline", "CoPRE, combined score"]
    );
    // The combined score scores CoPRE's trained model (trained once) in its own unit.
    assert_eq!(methods[2]["score_unit"], "1");
    assert_eq!(methods[0]["training"], methods[2]["training"]);
    assert_ne!(methods[0]["gammas"], methods[2]["gammas"]);
    for m in methods {
        let label = m["label"].as_str().unwrap();
        let line = report
            .lines()
            .find(|l| l.starts_with(&format!("| {label} |")))
            .unwrap_or_else(|| panic!("no row for {label}"));
        let cells: Vec<&str> = line.trim_matches('|').split('|').map(str::trim).collect();
        let gammas = m["gammas"].as_array().unwrap();
        let mean = gammas.iter().map(|g| f(&g[1])).sum::<f64>() / gammas.len() as f64;
        assert!(mean > 0.0);
        assert_eq!(cells[1], format!("{mean:.4}"));
        let evals = m["event_evaluations"].as_u64().unwrap() as usize;
        assert_eq!(
            m["events"].as_array().unwrap().len() * gammas.len(),
            evals,
            "one row per event, one evaluation per event and seed"
        );
        assert_eq!(evals, events * gammas.len());
        assert_eq!(cells[2], evals.to_string());
        let r = &m["event_recall"];
        assert_eq!(cells[3], format!("{:.1}", f(&r["recall"]) * 100.0));
        assert_eq!(
            cells[4],
            format!("{:.1}–{:.1}", f(&r["lo"]) * 100.0, f(&r["hi"]) * 100.0)
        );
        assert_eq!(cells[7], format!("{:.2}", f(&m["fa_t_label_free"]) * 100.0));
        assert_eq!(cells[8], format!("{:.2}", f(&m["fa_t_heldout"]) * 100.0));
        assert!(f(&m["heldout_secs"]) > 30.0, "held-out runs monitored");
    }

    // A contact log without its label cannot be evaluated: refused, naming it.
    let first = &contact_files[0];
    let src = sim.join(
        first
            .file_name()
            .unwrap()
            .to_str()
            .unwrap()
            .trim_start_matches("lab_"),
    );
    reimport(&src, first, false);
    let o = copre(&args);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains(first.file_name().unwrap().to_str().unwrap()) && err.contains("label"),
        "{err}"
    );
}
