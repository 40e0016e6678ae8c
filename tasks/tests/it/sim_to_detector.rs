//! The whole chain a user runs: simulate the protocol, train on its contact-free runs, calibrate on
//! its calibration runs, and detect the heaviest push. Regression for the manifest schema: the
//! detector once refused the manifests `copre sim record` writes (`file`, not `path`).

use std::path::Path;
use std::process::Command;

fn copre(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_copre"))
        .args(args)
        .output()
        .expect("the copre binary runs")
}

fn ok(args: &[&str]) -> String {
    let out = copre(args);
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "copre {args:?} failed:\n{text}");
    text
}

#[test]
fn record_train_calibrate_detect() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    let model = dir.path().join("model");
    let (data_s, model_s) = (data.to_str().unwrap(), model.to_str().unwrap());
    ok(&[
        "sim",
        "record",
        "--robot",
        "arx",
        "--out",
        data_s,
        "--seed",
        "1",
        "--profile",
        "quick",
    ]);
    let train = ok(&["train", "--data", data_s, "--out", model_s, "--epochs", "3"]);
    assert!(train.contains("model written"), "{train}");
    let cal = ok(&[
        "calibrate",
        "--model",
        model_s,
        "--data",
        data_s,
        "--rule",
        "zero-alarm",
    ]);
    assert!(cal.contains("gamma ="), "{cal}");

    // The 1610 g stack (5.5 N): a contact event must start between t_ref and the push end.
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(data.join("manifest.json")).unwrap())
            .unwrap();
    let entry = manifest["files"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["role"] == "contact" && f["stack_mass_kg"].as_f64() == Some(1.61))
        .expect("a 1610 g contact trial");
    let t_ref = entry["t_ref_secs"].as_f64().unwrap();
    let push_end = entry["push_window_secs"][1].as_f64().unwrap();
    let file = data.join(entry["file"].as_str().unwrap());
    let det = ok(&["detect", "--model", model_s, file.to_str().unwrap()]);
    let starts: Vec<f64> = det
        .lines()
        .filter_map(|l| l.strip_prefix("contact "))
        .filter_map(|l| l.split_whitespace().next()?.parse().ok())
        .collect();
    assert!(
        starts.iter().any(|&t| t >= t_ref && t <= push_end),
        "no detection in [{t_ref}, {push_end}]: {det}"
    );
    assert!(Path::new(&model).join("config.json").exists());
}
