//! `--payload`: a load at the tool the URDF does not model, added to a model's chain. On logs
//! of a simulated ARX carrying 1 kg (its rating is 1.5 kg) that only the plant knows, the
//! dynamics baseline trained and calibrated with the load fits the torques better, so its
//! zero-alarm threshold is lower than without it (9.0 against 12.4 N when written; with 200 g,
//! 7.2 against 7.9 N: the baseline's other model errors dominate a light load); the model keeps
//! the load, and `--payload none` takes it away again.

use std::path::Path;

use super::{copre, copre_ok, refused, s};
use crate::import_csv::sim_broad;

/// The threshold γ a `copre calibrate` output prints, N.
fn gamma_of(out: &str) -> f64 {
    let at = out.find("γ = ").unwrap_or_else(|| panic!("no γ in: {out}"));
    out[at + "γ = ".len()..]
        .split(|c: char| !(c.is_ascii_digit() || c == '.'))
        .next()
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no number after γ in: {out}"))
}

fn train_dynamics(train: &Path, val: &Path, out: &Path, payload: Option<&str>) -> String {
    let mut args = vec![
        "train",
        "--method",
        "dynamics",
        "--data",
        s(train),
        s(val),
        "--out",
        s(out),
    ];
    if let Some(p) = payload {
        args.extend(["--payload", p]);
    }
    copre_ok(&args)
}

#[test]
fn a_payload_in_the_model_lowers_the_dynamics_baselines_threshold() {
    let dir = tempfile::tempdir().unwrap();
    let load = copre_robot::Payload {
        mass_kg: 1.0,
        com_in_tip_m: [0.04, 0.015, -0.01],
    };
    let runs: Vec<_> = (0..3)
        .map(|i| {
            let p = dir.path().join(format!("loaded_{i}.mcap"));
            sim_broad(&p, 3, 31 + i, 90.0, Some(load));
            p
        })
        .collect();
    let flag = "1,40,15,-10";
    let with = dir.path().join("with");
    let without = dir.path().join("without");
    let t = train_dynamics(&runs[0], &runs[1], &with, Some(flag));
    assert!(
        t.contains("payload: 1.000 kg at (40.0, 15.0, -10.0) mm in the tip frame"),
        "{t}"
    );
    train_dynamics(&runs[0], &runs[1], &without, None);
    let config = std::fs::read_to_string(with.join("config.json")).unwrap();
    let stored: serde_json::Value = serde_json::from_str(&config).unwrap();
    assert_eq!(stored["payload"]["mass_kg"], 1.0, "{config}");
    let config = std::fs::read_to_string(without.join("config.json")).unwrap();
    assert!(!config.contains("\"payload\""), "{config}");

    let gamma_with = gamma_of(&copre_ok(&[
        "calibrate",
        "--model",
        s(&with),
        "--data",
        s(&runs[2]),
    ]));
    let gamma_without = gamma_of(&copre_ok(&[
        "calibrate",
        "--model",
        s(&without),
        "--data",
        s(&runs[2]),
    ]));
    println!("γ with the payload {gamma_with} N, without {gamma_without} N");
    assert!(
        gamma_with < 0.8 * gamma_without,
        "γ with the payload {gamma_with} N, without {gamma_without} N"
    );

    // Detection with the load taken away scores the same run higher: the model's torques miss
    // the load's weight again. The note says what --payload changes.
    let peak = |extra: &[&str]| {
        let mut args = vec!["detect", "--model", s(&with), s(&runs[2])];
        args.extend(extra);
        let out = copre(&args);
        let both = format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(out.status.code().is_some_and(|c| c <= 1), "{both}");
        both
    };
    let kept = peak(&[]);
    assert!(kept.contains("0 contact event(s)"), "{kept}");
    let taken = peak(&["--payload", "none"]);
    assert!(
        taken
            .contains("payload: none (--payload; the model had 1.000 kg at (40.0, 15.0, -10.0) mm"),
        "{taken}"
    );
    assert!(
        taken.contains("the dynamics baseline's model torques include it"),
        "{taken}"
    );
    assert!(!taken.contains(" 0 contact event(s)"), "{taken}");
}

#[test]
fn a_bad_payload_is_refused_naming_the_flag_and_the_format() {
    refused(
        &[
            "detect",
            "--model",
            "models/arx-copre",
            "--payload",
            "0.2,40,15",
            "x.mcap",
        ],
        &["--payload", "KG,X_MM,Y_MM,Z_MM"],
    );
    refused(
        &[
            "calibrate",
            "--model",
            "models/arx-copre",
            "--payload",
            "0,0,0,0",
            "--data",
            "x.mcap",
        ],
        &["--payload", "the mass is 0 kg"],
    );
}
