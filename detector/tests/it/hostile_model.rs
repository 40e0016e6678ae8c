//! Hostile model folders: absurd sizes, non-finite or damaged weights and scales are refused
//! with an error naming the file, the field and the value, never a panic, an abort or a blind
//! detector (issue 15).

use std::path::{Path, PathBuf};

use copre_detector::artifact::{CONFIG_FILE, WEIGHTS_FILE};
use copre_detector::{Error, ModelArtifact};
use serde_json::Value;

/// The shipped model folder `name` (`models/NAME` in the workspace).
pub fn shipped(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../models")
        .join(name)
}

/// A copy of shipped model `name` in `dir`, as written (without a weights checksum).
pub fn copy_of(name: &str, dir: &Path) -> PathBuf {
    let out = dir.join(name);
    std::fs::create_dir_all(&out).unwrap();
    for f in [CONFIG_FILE, WEIGHTS_FILE] {
        std::fs::copy(shipped(name).join(f), out.join(f)).unwrap();
    }
    out
}

fn edit_config(dir: &Path, edit: impl FnOnce(&mut Value)) {
    let path = dir.join(CONFIG_FILE);
    let mut json: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    edit(&mut json);
    std::fs::write(&path, serde_json::to_string_pretty(&json).unwrap()).unwrap();
}

/// Overwrites the last f32 of the weights file (the last tensor's last value).
fn set_last_weight(dir: &Path, value: f32) {
    let path = dir.join(WEIGHTS_FILE);
    let mut bytes = std::fs::read(&path).unwrap();
    let n = bytes.len();
    bytes[n - 4..].copy_from_slice(&value.to_le_bytes());
    std::fs::write(&path, bytes).unwrap();
}

fn out_of_range(e: &Error) -> Option<(&str, &str)> {
    match e {
        Error::OutOfRange { field, value, .. } => Some((field, value)),
        _ => None,
    }
}

/// Every shipped model carries `weights_sha256` (three were written before the field existed;
/// the second hostile run found their weights could be swapped unnoticed, so the field was
/// added to their configs) and a load verifies it. A folder written before the field existed
/// still loads (the field is optional on read). A save writes the checksum that a load then
/// verifies.
#[test]
fn shipped_models_load_with_or_without_a_checksum_and_save_one() {
    let tmp = tempfile::tempdir().unwrap();
    for name in ["arx-copre", "arx-dynamics", "arx-next", "g1-copre"] {
        let text = std::fs::read_to_string(shipped(name).join(CONFIG_FILE)).unwrap();
        assert!(text.contains("weights_sha256"), "{name}");
        // Without the field (as written before it existed) the folder loads too.
        let old = copy_of(name, &tmp.path().join("old"));
        edit_config(&old, |j| {
            j.as_object_mut().unwrap().remove("weights_sha256");
        });
        assert!(
            ModelArtifact::load(&old).is_ok(),
            "{name} without a checksum"
        );
        let a = ModelArtifact::load(&shipped(name)).unwrap();
        let digest = a.config.weights_sha256.clone().unwrap();
        assert_eq!(digest.len(), 64, "{name}");
        let out = tmp.path().join(name);
        a.save(&out).unwrap();
        let text = std::fs::read_to_string(out.join(CONFIG_FILE)).unwrap();
        assert!(
            text.contains(&digest),
            "{name}: the saved config records the digest"
        );
        assert_eq!(
            ModelArtifact::load(&out).unwrap().config,
            a.config,
            "{name}"
        );
    }
}

/// Regression: one flipped byte in `weights.safetensors` loaded silently, since nothing recorded
/// what the weights should be. A saved folder now records their SHA-256 and a load refuses a
/// file that does not hash to it, naming the file and both digests.
#[test]
fn a_flipped_weight_byte_is_refused_by_the_checksum() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("m");
    ModelArtifact::load(&shipped("arx-copre"))
        .unwrap()
        .save(&out)
        .unwrap();
    let path = out.join(WEIGHTS_FILE);
    let mut bytes = std::fs::read(&path).unwrap();
    let n = bytes.len();
    bytes[n - 2] ^= 0x01;
    std::fs::write(&path, bytes).unwrap();
    let e = ModelArtifact::load(&out).unwrap_err();
    match &e {
        Error::WeightsChecksum {
            path: p,
            expected,
            got,
        } => {
            assert_eq!(p, &path);
            assert_ne!(expected, got);
            assert!(
                e.to_string().contains(expected.as_str()) && e.to_string().contains(got.as_str())
            );
        }
        other => panic!("expected WeightsChecksum, got {other:?}"),
    }
}

/// Regression: a model whose weights held NaN, inf or 1e30 loaded, and `copre detect` then
/// reported 0 events with exit 0 (a blind detector). A load now refuses a non-finite weight or
/// one with |w| > 1e6, naming the tensor (checked on folders without a checksum too).
#[test]
fn non_finite_or_huge_weights_are_refused_naming_the_tensor() {
    for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, 1e30, -2e6] {
        let tmp = tempfile::tempdir().unwrap();
        let dir = copy_of("arx-copre", tmp.path());
        // Without a checksum (a folder written before it existed), so that the value check is
        // what refuses it.
        edit_config(&dir, |j| {
            j.as_object_mut().unwrap().remove("weights_sha256");
        });
        set_last_weight(&dir, bad);
        let e = ModelArtifact::load(&dir).unwrap_err();
        match &e {
            Error::BadWeight { tensor, path, .. } => {
                assert!(!tensor.is_empty());
                assert_eq!(path, &dir.join(WEIGHTS_FILE));
                assert!(e.to_string().contains(tensor.as_str()), "{e}");
            }
            other => panic!("{bad}: expected BadWeight, got {other:?}"),
        }
    }
}

/// Regression: `architecture.d_model` 4e6 or `history_steps` 1e12 aborted on an allocation
/// failure and `history_steps` 2^64 − 1 panicked (capacity overflow) while the model was built.
/// Every size is now checked against `copre_detector::limits` before anything is allocated,
/// and the error names the field, the value and the accepted range.
#[test]
fn absurd_architecture_sizes_are_refused_before_allocating() {
    let cases: [(&str, &str, Value); 6] = [
        ("arx-copre", "d_model", 4_000_000u64.into()),
        ("arx-copre", "history_steps", 1_000_000_000_000u64.into()),
        ("arx-copre", "history_steps", u64::MAX.into()),
        ("arx-copre", "ff", u64::MAX.into()),
        ("arx-copre", "encoder_layers", 100_000u64.into()),
        ("arx-next", "hidden", (1u64 << 40).into()),
    ];
    for (model, field, value) in cases {
        let tmp = tempfile::tempdir().unwrap();
        let dir = copy_of(model, tmp.path());
        let shown = value.to_string();
        edit_config(&dir, |j| j["architecture"][field] = value);
        let e = ModelArtifact::load(&dir).unwrap_err();
        let want = format!("architecture.{field}");
        assert_eq!(
            out_of_range(&e),
            Some((want.as_str(), shown.as_str())),
            "{model} {field}: {e:?}"
        );
        assert!(e.to_string().contains("..="), "{e}");
    }
    // The window is bounded too.
    let tmp = tempfile::tempdir().unwrap();
    let dir = copy_of("arx-copre", tmp.path());
    edit_config(&dir, |j| j["window"]["history"] = u64::MAX.into());
    let e = ModelArtifact::load(&dir).unwrap_err();
    assert_eq!(
        out_of_range(&e).map(|f| f.0),
        Some("window.history"),
        "{e:?}"
    );
}

/// Regression: a normaliser σ of 0 or below, a residual σ of 1e-300, K = 1e15, a negative λ or
/// an ε of 0 loaded, and the detector then divided by them or never confirmed. Each is now
/// refused naming the field and the value.
#[test]
fn bad_scales_k_and_damping_are_refused_naming_the_field() {
    type Edit = fn(&mut Value);
    let cases: [(&str, Edit); 9] = [
        ("normalizer.x_std[0]", |j| {
            j["normalizer"]["x_std"][0] = 0.0.into()
        }),
        ("normalizer.u_std[3]", |j| {
            j["normalizer"]["u_std"][3] = (-1.0).into()
        }),
        ("residual.sigma_nm[1]", |j| {
            j["residual"]["sigma_nm"][1] = 1e-300.into()
        }),
        ("residual.bias_nm[0]", |j| {
            j["residual"]["bias_nm"][0] = 1e300.into()
        }),
        ("confirm.k", |j| {
            j["confirm"]["k"] = 1_000_000_000_000_000u64.into()
        }),
        ("confirm.k", |j| j["confirm"]["k"] = 0.into()),
        ("damping.lambda_rel", |j| {
            j["damping"]["lambda_rel"] = (-0.1).into()
        }),
        ("damping.eps", |j| j["damping"]["eps"] = 0.0.into()),
        ("calibration.gamma", |j| {
            j["calibration"]["gamma"] = 0.0.into()
        }),
    ];
    for (field, edit) in cases {
        let tmp = tempfile::tempdir().unwrap();
        let dir = copy_of("arx-copre", tmp.path());
        edit_config(&dir, edit);
        let e = ModelArtifact::load(&dir).unwrap_err();
        assert_eq!(out_of_range(&e).map(|f| f.0), Some(field), "{e:?}");
        assert!(
            e.to_string().contains(field) && e.to_string().contains("config.json"),
            "{e}"
        );
    }
}

/// Regression: a model whose best validation loss was infinite was written, serde_json wrote the
/// loss as `null`, and the folder then failed to load (`invalid type: null`). `save` and
/// `save_config` now run the load checks first: such a config is refused naming the field and
/// nothing is written (no folder; an existing config.json stays as it was).
#[test]
fn a_model_with_a_non_finite_loss_is_never_written() {
    let tmp = tempfile::tempdir().unwrap();
    let mut a = ModelArtifact::load(&shipped("arx-copre")).unwrap();
    let good = tmp.path().join("good");
    a.save(&good).unwrap();
    let before = std::fs::read(good.join(CONFIG_FILE)).unwrap();
    for loss in [f64::INFINITY, f64::NAN] {
        a.config.training.best_val_loss = loss;
        let out = tmp.path().join("bad");
        let e = a.save(&out).unwrap_err();
        assert_eq!(
            out_of_range(&e).map(|f| f.0),
            Some("training.best_val_loss"),
            "{e:?}"
        );
        assert!(!out.exists());
        let e = a.save_config(&good).unwrap_err();
        assert_eq!(
            out_of_range(&e).map(|f| f.0),
            Some("training.best_val_loss")
        );
        assert_eq!(std::fs::read(good.join(CONFIG_FILE)).unwrap(), before);
    }
    // A config.json already holding `null` there is refused with the field, not a panic.
    edit_config(&good, |j| j["training"]["best_val_loss"] = Value::Null);
    let e = ModelArtifact::load(&good).unwrap_err();
    assert!(
        matches!(&e, Error::Artifact { .. }) && e.to_string().contains("null"),
        "{e}"
    );
}

/// Regression: a save killed between creating its staging folder `.NAME.tmp-PID` and renaming
/// it left the folder (a whole model's weights) for good. The next save of `NAME` removes
/// those of processes that are gone, and leaves other models' folders alone.
#[test]
fn the_next_save_removes_staging_folders_of_dead_writers() {
    let tmp = tempfile::tempdir().unwrap();
    let a = ModelArtifact::load(&shipped("arx-next")).unwrap();
    // Above the kernel's largest pid (2^22): no such process.
    let dead = ["tmp-5000001", "old-5000002"].map(|s| tmp.path().join(format!(".model.{s}")));
    let other = tmp.path().join(".other.tmp-5000003");
    for d in dead.iter().chain([&other]) {
        std::fs::create_dir_all(d).unwrap();
        std::fs::write(d.join(WEIGHTS_FILE), b"half").unwrap();
    }
    a.save(&tmp.path().join("model")).unwrap();
    assert!(ModelArtifact::load(&tmp.path().join("model")).is_ok());
    if cfg!(target_os = "linux") {
        for d in &dead {
            assert!(!d.exists(), "{} stayed", d.display());
        }
    }
    assert!(other.exists(), "another model's staging folder is not ours");
}
