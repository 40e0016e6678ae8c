#![allow(clippy::unwrap_used)]
//! The benchmark's CI miniature: `copre benchmark --profile tiny` end to end (the simulator's
//! quick protocol, one seed, one epoch, CoPRE and the dynamics baseline), checking the report's
//! structure and that every number it prints equals the one in results.json — not that any
//! method wins. Then `copre eval` on the same recordings with a freshly trained model.

use std::path::Path;

use serde_json::Value;

use super::{copre, copre_ok as ok};

fn pct1(x: f64) -> String {
    format!("{:.1}", x * 100.0)
}

fn pct2(x: f64) -> String {
    format!("{:.2}", x * 100.0)
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// The cells of the table row that starts with `prefix` cells, within `section`.
fn row<'a>(section: &'a str, prefix: &[&str]) -> Vec<&'a str> {
    let want = format!("| {} |", prefix.join(" | "));
    let line = section
        .lines()
        .find(|l| l.starts_with(&want))
        .unwrap_or_else(|| panic!("no row {want:?} in\n{section}"));
    line.trim_matches('|')
        .split('|')
        .map(str::trim)
        .skip(prefix.len())
        .collect()
}

/// The text from heading `start` to the next heading of the same or a higher level.
fn section<'a>(report: &'a str, start: &str) -> &'a str {
    let i = report
        .find(start)
        .unwrap_or_else(|| panic!("no {start:?} in the report"));
    let level = start.chars().take_while(|c| *c == '#').count();
    let rest = &report[i + start.len()..];
    let end = rest
        .match_indices("\n#")
        .find(|(j, _)| {
            let hashes = rest[j + 1..].chars().take_while(|c| *c == '#').count();
            hashes <= level
        })
        .map_or(rest.len(), |(j, _)| j);
    &rest[..end]
}

fn f90_text(v: &Value) -> String {
    match v["kind"].as_str() {
        Some("level") => format!("{}", f(&v["level"])),
        Some("unmet") => format!(">{}", f(&v["max_level"])),
        other => panic!("f90 kind {other:?}"),
    }
}

/// Decodes a PNG and checks it is a picture: at least 600 × 300 px, neither blank nor filled.
fn check_png(path: &Path) {
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut reader = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert!(
        info.width >= 600 && info.height >= 300,
        "{}: {} × {}",
        path.display(),
        info.width,
        info.height
    );
    let px = &buf[..info.buffer_size()];
    let white = px.chunks(3).filter(|p| *p == [255, 255, 255]).count();
    let n = px.len() / 3;
    assert!(white < n * 97 / 100, "{} is nearly blank", path.display());
    assert!(white > n / 3, "{} has no background", path.display());
}

fn check_report(out: &Path) -> Value {
    let results: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert_eq!(results["format"], "copre-benchmark-results");
    for h in [
        "## Commands",
        "## Data and what it was used for",
        "## Settings",
        "## Detection rate by reference sliding resistance (%)",
        "### Calibration: task-matched (γ_T)",
        "### Calibration: combined (γ_B)",
        "## Operating characteristics",
        "## Predicted against measured false-alarm time",
        "## Recall at equal false-alarm time",
        "## Beyond the paper: simulator ground truth",
        "## Thresholds",
        "## Plots",
        "## Methods and training",
        "## Timing",
    ] {
        assert!(
            report.contains(&format!("\n{h}\n")),
            "missing heading {h:?}"
        );
    }
    assert!(report.contains("Nothing is tuned on contact trials"));
    // The report says why a held-out FA_t can be above zero after a zero-alarm calibration.
    assert!(
        section(&report, "## Operating characteristics")
            .contains("measured on the held-out contact-free runs, never on the calibration runs"),
        "{report}"
    );
    for c in results["commands"].as_array().unwrap() {
        assert!(
            report.contains(c.as_str().unwrap()),
            "command {c} not in the report"
        );
    }
    let methods = results["methods"].as_array().unwrap();
    let labels: Vec<&str> = methods
        .iter()
        .map(|m| m["label"].as_str().unwrap())
        .collect();
    // The methods, then CoPRE's predictor under the combined score (the same trained model).
    assert_eq!(
        labels,
        ["CoPRE", "Dynamics baseline", "CoPRE, combined score"]
    );
    let ops = section(&report, "## Operating characteristics");
    for m in methods {
        let label = m["label"].as_str().unwrap();
        // γ_br/γ_T is the ratio of the mean thresholds.
        let g = m["gammas"].as_array().unwrap();
        let mean = |k: &str| g.iter().map(|x| f(&x[k])).sum::<f64>() / g.len() as f64;
        let ratio = f(&m["gamma_ratio"]);
        assert!((ratio - mean("gamma_br") / mean("gamma_t")).abs() < 1e-9 * ratio.abs());
        for x in g {
            assert_eq!(f(&x["gamma_b"]), f(&x["gamma_t"]).max(f(&x["gamma_br"])));
        }
        for c in m["calibrations"].as_array().unwrap() {
            let name = c["name"].as_str().unwrap();
            let r = &c["recall"];
            let cells = row(ops, &[label, name]);
            assert_eq!(cells[0], f90_text(&c["f90"]), "{label} {name} F90");
            assert_eq!(cells[1], pct1(f(&r["recall"])), "{label} {name} recall");
            assert_eq!(
                cells[2],
                format!("{}–{}", pct1(f(&r["lo"])), pct1(f(&r["hi"]))),
                "{label} {name} CI"
            );
            assert_eq!(
                cells[3],
                pct2(f(&c["fa_t_task"])),
                "{label} {name} task FA_t"
            );
            assert_eq!(
                cells[4],
                pct2(f(&c["fa_t_broad"])),
                "{label} {name} broad FA_t"
            );
            assert_eq!(cells[5], format!("{ratio:.3}"));
            assert!(f(&r["lo"]) <= f(&r["recall"]) && f(&r["recall"]) <= f(&r["hi"]));
            // The prediction row matches results.json, and γ_T's measured FA_t is the
            // held-out task-matched one of the table above.
            let p = &c["predicted"];
            let pred = row(
                section(&report, "## Predicted against measured false-alarm time"),
                &[label, name],
            );
            assert_eq!(pred[0], pct2(f(&p["fa_t"])), "{label} {name} predicted");
            assert_eq!(pred[2], pct2(f(&p["measured"])), "{label} {name} measured");
            if name == "task" {
                assert_eq!(
                    pred[2], cells[3],
                    "{label}: γ_T measured is the held-out task FA_t"
                );
            }
            // Detection rates, by the level columns of the table's header.
            let heading = if name == "task" {
                "### Calibration: task-matched (γ_T)"
            } else {
                "### Calibration: combined (γ_B)"
            };
            let sec = section(&report, heading);
            let header: Vec<&str> = sec
                .lines()
                .find(|l| l.starts_with("| method |"))
                .unwrap()
                .trim_matches('|')
                .split('|')
                .map(str::trim)
                .skip(1)
                .collect();
            let cells = row(sec, &[label]);
            let rates = c["rates"].as_array().unwrap();
            assert_eq!(rates.len(), 5, "five stacks in the quick protocol");
            let mut detected_evals = 0.0;
            for rate in rates {
                let col = header
                    .iter()
                    .position(|h| *h == format!("{} N", f(&rate["level"])))
                    .unwrap();
                assert_eq!(cells[col], pct1(f(&rate["rate"])));
                detected_evals += f(&rate["rate"]) * f(&rate["evaluations"]);
            }
            // Recall pools the levels.
            let evals = f(&r["evaluations"]);
            assert!((detected_evals / evals - f(&r["recall"])).abs() < 1e-9);
        }
        // The payload-change table: one row per calibration and payload, as in results.json.
        let payload = section(&report, "### Payload change");
        for c in m["calibrations"].as_array().unwrap() {
            let name = c["name"].as_str().unwrap();
            let rows = c["ground_truth"]["payload"].as_array().unwrap();
            assert_eq!(rows.len(), 1, "the miniature records one payload");
            for p in rows {
                let grams = format!("{:.0}", f(&p["payload_kg"]) * 1000.0);
                let cells = row(payload, &[label, name, &grams]);
                let r = &p["recall"];
                assert_eq!(
                    cells[0],
                    pct1(f(&r["recall"])),
                    "{label} {name} payload recall"
                );
                assert_eq!(
                    cells[1],
                    format!("{}–{}", pct1(f(&r["lo"])), pct1(f(&r["hi"]))),
                    "{label} {name} payload CI"
                );
                assert_eq!(
                    cells[2],
                    pct2(f(&p["fa_t_task"])),
                    "{label} {name} payload FA_t"
                );
                // Five trials, one per stack, each evaluated once (one seed).
                assert_eq!(f(&r["evaluations"]), 5.0);
            }
        }
        // Its plots exist, are linked and decode to pictures that are not blank.
        for key in ["plot", "trace_plot"] {
            let plot = m[key].as_str().unwrap();
            assert!(report.contains(&format!("]({plot})")), "{plot} not linked");
            check_png(&out.join(plot));
        }
        // CoPRE and the dynamics baseline score an equivalent force, in N, the combined score
        // is dimensionless, and the thresholds table says so.
        let unit = if label == "CoPRE, combined score" {
            "1"
        } else {
            "N"
        };
        assert_eq!(m["score_unit"], unit, "{label}");
        let g0 = &g[0];
        let cells = row(section(&report, "## Thresholds"), &[label, "7", "–"]);
        let shown = match unit {
            "1" => format!("{:.4}", f(&g0["gamma_t"])),
            _ => format!("{:.4} {unit}", f(&g0["gamma_t"])),
        };
        assert_eq!(cells[0], shown, "{label}");
        // The traces: one contact trial per stack, with the thresholds of the seed.
        let traces = m["traces"].as_array().unwrap();
        assert_eq!(traces.len(), 5, "one trace per stack");
        for t in traces {
            assert_eq!(f(&t["gamma_t"]), f(&g0["gamma_t"]));
            assert_eq!(f(&t["gamma_b"]), f(&g0["gamma_b"]));
            assert!(t["t_secs"].as_array().unwrap().len() > 50);
            let contact = t["contact_secs"].as_array().unwrap();
            assert!(!contact.is_empty(), "the engine saw the push");
        }
    }
    let rate = results["rate_plot"].as_str().unwrap();
    assert_eq!(rate, "plots/detection_rate.png");
    assert!(report.contains(&format!("]({rate})")));
    check_png(&out.join(rate));
    // The data table lists the five contact trials as evaluation only.
    let data = section(&report, "## Data and what it was used for");
    let cells = row(data, &["contact", "contact"]);
    assert_eq!(cells[0], "5");
    assert!(cells[3].starts_with("evaluation only"));
    let cells = row(data, &["extra", "contact with a 50 g payload"]);
    assert_eq!(cells[0], "5");
    let cells = row(data, &["extra", "task-matched with a 50 g payload"]);
    assert_eq!(cells[0], "1");
    results
}

#[test]
fn tiny_benchmark_report_matches_its_results_and_eval_runs() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("bench");
    let out_s = out.to_str().unwrap();
    let text = ok(&[
        "benchmark",
        "--robot",
        "arx",
        "--profile",
        "tiny",
        "--out",
        out_s,
    ]);
    assert!(text.contains("report.md"), "{text}");
    let results = check_report(&out);
    assert_eq!(results["profile"], "tiny");
    assert_eq!(results["recorded"], true);

    // A study that does not apply to the robot is refused before anything runs.
    let bad = copre(&["ablate", "--robot", "arx", "--study", "g1-window"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--robot g1"));

    // `copre eval` on the recorded contact trials and held-out runs.
    let data = out.join("data");
    let model = dir.path().join("model");
    let (data_s, model_s) = (data.to_str().unwrap(), model.to_str().unwrap());
    ok(&["train", "--data", data_s, "--out", model_s, "--epochs", "1"]);
    let manifest: Value =
        serde_json::from_str(&std::fs::read_to_string(data.join("manifest.json")).unwrap())
            .unwrap();
    let files: Vec<String> = manifest["files"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e["role"] == "contact" || e["role"] == "heldout_broad")
        .map(|e| data.join(e["file"].as_str().unwrap()).display().to_string())
        .collect();
    let mut args = vec!["eval", "--model", model_s];
    args.extend(files.iter().map(String::as_str));
    let uncal = copre(&args);
    assert_eq!(
        uncal.status.code(),
        Some(2),
        "an uncalibrated model is refused"
    );
    ok(&["calibrate", "--model", model_s, "--data", data_s]);
    let json = dir.path().join("eval.json");
    args.extend(["--json", json.to_str().unwrap()]);
    let text = ok(&args);
    assert!(text.contains("event recall"), "{text}");
    let e: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    // Every contact trial has at least one labelled event; the broad run has none.
    assert!(f(&e["events"]) >= 5.0, "{e}");
    let recall = f(&e["event_recall"]["recall"]);
    assert!((0.0..=1.0).contains(&recall));
    assert!((0.0..=1.0).contains(&f(&e["fa_t"])));
    assert!(
        f(&e["label_free_secs"]) > 10.0,
        "the broad run is label-free"
    );
    let detected = e["event_list"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|x| !x["detected_at_secs"].is_null())
        .count();
    assert!((detected as f64 / f(&e["events"]) - recall).abs() < 1e-12);
}
