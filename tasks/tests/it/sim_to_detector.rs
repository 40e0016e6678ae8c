//! The whole chain a user runs: simulate the protocol, train on its contact-free runs, calibrate on
//! its calibration runs, and detect the heaviest push. Regression for the manifest schema: the
//! detector once refused the manifests `copre sim record` writes (`file`, not `path`).

use std::path::Path;

#[test]
fn record_train_calibrate_detect() {
    let dir = tempfile::tempdir().unwrap();
    let (data, model, train, cal) = super::quick_arx_model(dir.path(), 15);
    let model_s = model.to_str().unwrap();
    assert!(train.contains("model written"), "{train}");
    assert!(cal.contains("threshold γ = "), "{cal}");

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
    let det = super::copre_ok(&["detect", "--model", model_s, file.to_str().unwrap()]);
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
