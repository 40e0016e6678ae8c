//! A seeded, bounded mutation test of the data-manifest reader (issue 15's fuzz harness, the
//! part that runs in CI): manifests built from a valid one by replacing paths with hostile
//! ones (`..`, absolute, empty, repeated, respelled), roles and kinds with other values and
//! types, adding unknown keys, repeating entries, and flipping or cutting bytes of the text.
//! Every manifest must give an error naming it, or entries that keep the reader's promises:
//! inside the manifest's folder, each recording once. Never a panic.
//! `COPRE_FUZZ_SCALE=N` runs N times the cases (a long run).

use std::collections::HashSet;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Component, Path};

use copre_detector::Error;
use copre_detector::dataset::{MANIFEST_FILE, Manifest, resolve_inputs};
use rand::seq::IndexedRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{Value, json};

const CASES: usize = 1500;

const PATHS: [&str; 14] = [
    "run_0.mcap",
    "./run_0.mcap",
    "sub/run_1.mcap",
    "sub/./run_1.mcap",
    "../outside.mcap",
    "sub/../../outside.mcap",
    "/etc/passwd",
    "",
    ".",
    "..",
    "run_\u{0}.mcap",
    "ü/ñ.mcap",
    "a//b.mcap",
    "manifest.json",
];

const ROLES: [&str; 10] = [
    "train",
    "validation",
    "calibration",
    "heldout_task",
    "heldout_broad",
    "crossfit",
    "contact",
    "Train",
    "",
    "test",
];

/// How many times its bounded case count a fuzz test runs: `COPRE_FUZZ_SCALE` (default 1), so
/// that a developer can run the CI harness for hours.
pub(crate) fn fuzz_scale() -> usize {
    std::env::var("COPRE_FUZZ_SCALE")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1)
}

fn hostile_value(rng: &mut ChaCha8Rng) -> Value {
    match rng.random_range(0..7) {
        0 => Value::Null,
        1 => json!(1e308),
        2 => json!(-1),
        3 => json!([]),
        4 => json!({}),
        5 => json!(true),
        _ => json!("x".repeat(rng.random_range(0..300))),
    }
}

/// One random edit of the manifest value.
fn mutate(m: &mut Value, rng: &mut ChaCha8Rng) {
    let Some(files) = m.get_mut("files").and_then(Value::as_array_mut) else {
        return;
    };
    if files.is_empty() {
        files.push(json!({"path": "run_0.mcap", "role": "train"}));
    }
    let i = rng.random_range(0..files.len());
    match rng.random_range(0..9) {
        0 | 1 => files[i]["path"] = json!(PATHS.choose(rng).unwrap()),
        2 => files[i]["role"] = json!(ROLES.choose(rng).unwrap()),
        3 => files[i]["kind"] = hostile_value(rng),
        4 => {
            let e = files[i].clone();
            for _ in 0..rng.random_range(1..50) {
                files.push(e.clone());
            }
        }
        5 => {
            let key = ["weight", "file", "comment", "path", "role"]
                .choose(rng)
                .unwrap();
            files[i][*key] = hostile_value(rng);
        }
        6 => {
            if let Some(o) = files[i].as_object_mut() {
                let keys: Vec<String> = o.keys().cloned().collect();
                if let Some(k) = keys.choose(rng) {
                    o.remove(k);
                }
            }
        }
        7 => m["extra"] = hostile_value(rng),
        _ => m["format"] = json!("copre-sim-protocol"),
    }
}

/// The manifest text, with a byte-level edit now and then.
fn text_of(m: &Value, rng: &mut ChaCha8Rng) -> Vec<u8> {
    let mut b = serde_json::to_vec(m).unwrap();
    match rng.random_range(0..10) {
        0 => {
            let at = rng.random_range(0..b.len());
            b[at] ^= 1 << rng.random_range(0..8);
        }
        1 => b.truncate(rng.random_range(0..b.len())),
        2 => {
            let depth = rng.random_range(1..3000);
            let at = rng.random_range(0..b.len());
            let nest: Vec<u8> = "[".repeat(depth).into_bytes();
            b.splice(at..at, nest);
        }
        _ => {}
    }
    b
}

/// The promises of an accepted manifest in `dir`.
fn check_accepted(m: &Manifest, dir: &Path, case: usize) {
    let mut seen = HashSet::new();
    for f in &m.files {
        let rel = f.path.strip_prefix(dir).unwrap_or_else(|_| {
            panic!(
                "case {case}: {} is outside {}",
                f.path.display(),
                dir.display()
            )
        });
        assert!(
            rel.components()
                .all(|c| matches!(c, Component::Normal(_) | Component::CurDir)),
            "case {case}: {}",
            rel.display()
        );
        let plain: std::path::PathBuf = rel
            .components()
            .filter(|c| matches!(c, Component::Normal(_)))
            .collect();
        assert!(!plain.as_os_str().is_empty(), "case {case}: an empty path");
        assert!(seen.insert(plain), "case {case}: {} twice", rel.display());
    }
}

#[test]
fn mutated_manifests_never_panic() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(MANIFEST_FILE);
    let base = json!({"files": [
        {"path": "run_0.mcap", "role": "train", "kind": "pick"},
        {"path": "sub/run_1.mcap", "role": "validation"},
        {"path": "run_2.mcap", "role": "calibration", "kind": "pick"},
        {"path": "run_3.mcap", "role": "contact"}
    ]});
    let mut rng = ChaCha8Rng::seed_from_u64(1516);
    let (mut ok, mut refused) = (0, 0);
    for case in 0..CASES * fuzz_scale() {
        let mut m = base.clone();
        for _ in 0..rng.random_range(1..4) {
            mutate(&mut m, &mut rng);
        }
        let bytes = text_of(&m, &mut rng);
        std::fs::write(&path, &bytes).unwrap();
        let result = catch_unwind(AssertUnwindSafe(|| {
            let r = Manifest::read(&path);
            let _ = resolve_inputs(&[dir.path().to_path_buf()]);
            r
        }));
        let shown = String::from_utf8_lossy(&bytes);
        match result {
            Err(_) => panic!("case {case} panicked on {shown}"),
            Ok(Ok(m)) => {
                check_accepted(&m, dir.path(), case);
                ok += 1;
            }
            Ok(Err(Error::Data { path: p, message })) => {
                assert_eq!(p, path, "case {case}: {message}");
                assert!(!message.is_empty());
                refused += 1;
            }
            // Text that is not UTF-8 after a byte flip.
            Ok(Err(Error::Io { path: p, .. })) => {
                assert_eq!(p, path, "case {case}");
                refused += 1;
            }
            Ok(Err(e)) => panic!("case {case}: unexpected error kind {e:?} on {shown}"),
        }
    }
    assert!(ok > 0 && refused > 0, "ok {ok}, refused {refused}");
}
