//! Issue 16: a model's windows are kept in seconds. The same arm logged at 31.25 Hz and at
//! 100 Hz trains models whose L, H and K span the same times; an arm copre does not know gets
//! windows derived from its rate, said so; a model refuses recordings at another rate.

use std::path::Path;

use super::copre;
use super::import_csv::{imported_sweeps_at, text};

/// A path as the command line takes it.
fn utf8(p: &Path) -> &str {
    p.to_str().expect("a UTF-8 path")
}

/// Trains a one-epoch CoPRE model on `logs` into `out` and returns what it printed.
fn train(logs: &[std::path::PathBuf], out: &Path) -> String {
    let mut args = vec!["train", "--epochs", "1", "--out", utf8(out), "--data"];
    args.extend(logs.iter().map(|p| utf8(p)));
    let o = copre(&args);
    assert!(o.status.success(), "{}", text(&o));
    text(&o)
}

/// L, H and K of a model folder, and its sample period.
fn windows(model: &Path) -> (f64, f64, f64, f64) {
    let text = std::fs::read_to_string(model.join("config.json")).expect("a model folder");
    let c: serde_json::Value = serde_json::from_str(&text).expect("a config.json");
    let n = |v: &serde_json::Value| v.as_f64().expect("a number");
    (
        n(&c["window"]["history"]),
        n(&c["window"]["horizon"]),
        n(&c["confirm"]["k"]),
        n(&c["sample_period_secs"]),
    )
}

#[test]
fn the_same_arm_at_31_and_100_hz_trains_the_same_windows_in_seconds() {
    let dir = tempfile::tempdir().unwrap();
    let (slow_dir, fast_dir) = (dir.path().join("slow"), dir.path().join("fast"));
    std::fs::create_dir_all(&slow_dir).unwrap();
    std::fs::create_dir_all(&fast_dir).unwrap();
    let slow = imported_sweeps_at(&slow_dir, usize::MAX, 31.25, None);
    let fast = imported_sweeps_at(&fast_dir, usize::MAX, 100.0, None);
    let (m_slow, m_fast) = (dir.path().join("m31"), dir.path().join("m100"));
    let said = train(&slow, &m_slow);
    assert!(
        said.contains("the ARX L5's windows in seconds")
            && said.contains("L = 20 samples (0.640 s), H = 3 (0.096 s), K = 3 (0.096 s)"),
        "{said}"
    );
    let said = train(&fast, &m_fast);
    assert!(
        said.contains("L = 64 samples (0.640 s), H = 10 (0.100 s), K = 10 (0.100 s)"),
        "{said}"
    );
    let (l1, h1, k1, p1) = windows(&m_slow);
    let (l2, h2, k2, p2) = windows(&m_fast);
    assert_eq!((l1, h1, k1), (20.0, 3.0, 3.0));
    for (a, b) in [(l1 * p1, l2 * p2), (h1 * p1, h2 * p2), (k1 * p1, k2 * p2)] {
        // Within half a sample at 100 Hz.
        assert!((a - b).abs() <= 0.005 + 1e-9, "{a} s against {b} s");
    }

    // The 100 Hz model refuses the 31.25 Hz logs, naming the file and both rates.
    let o = copre(&[
        "calibrate",
        "--model",
        m_fast.to_str().unwrap(),
        "--data",
        slow[0].to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let said = text(&o);
    assert!(
        said.contains("a.mcap") && said.contains("31.25 Hz") && said.contains("100.00 Hz"),
        "{said}"
    );
}

#[test]
fn an_arm_copre_does_not_know_gets_windows_from_its_rate_and_is_told() {
    let dir = tempfile::tempdir().unwrap();
    let logs = imported_sweeps_at(dir.path(), usize::MAX, 50.0, Some("my_arm"));
    let model = dir.path().join("model");
    let said = train(&logs, &model);
    assert!(
        said.contains("for an arm copre does not know")
            && said.contains("L = 25 samples (0.500 s), H = 4 (0.080 s), K = 4 (0.080 s)"),
        "{said}"
    );
    assert!(!said.contains("ARX"), "{said}");
    let c = std::fs::read_to_string(model.join("config.json")).unwrap();
    assert!(c.contains("\"windows_source\""), "{c}");
}
