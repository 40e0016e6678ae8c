//! A seeded, bounded fuzz test of the command lines' values (issue 15's fuzz harness, the part
//! that runs in CI), through the binaries as a user runs them: every numeric or ranged flag is
//! given hostile values (non-finite, negative, huge, empty, malformed, and random text), each in
//! a command whose other inputs do not exist, so that every run must end with exit code 2 and
//! a message naming the flag (a refused value) or the missing input (an accepted one). Never a
//! panic, an abort, or a run that starts working. `COPRE_FUZZ_SCALE=N` draws N times the random
//! values.

#![allow(clippy::unwrap_used)]

use std::path::Path;
use std::process::Command;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Random values per flag (times `COPRE_FUZZ_SCALE`).
const RANDOM_VALUES: usize = 6;

const VALUES: [&str; 20] = [
    "inf",
    "-inf",
    "nan",
    "NaN",
    "-1",
    "-0",
    "0",
    "1e309",
    "1e-320",
    "",
    " ",
    "0x10",
    "1_000",
    "\u{663}",
    "99999999999999999999999",
    "-9223372036854775809",
    "-",
    "1,2",
    "1e",
    "--help-me",
];

/// `(binary, args before the value, flag, args after it, texts of which stderr names one)`.
/// A text flag (`--rule`) takes a value starting with `-` as clap takes any other flag: an
/// unexpected argument.
type Template = (
    &'static str,
    &'static [&'static str],
    &'static str,
    &'static [&'static str],
    &'static [&'static str],
);

const MISSING: &str = "/nonexistent/copre-fuzz";
/// A folder that cannot be created, even by root.
const UNWRITABLE: &str = "/proc/copre-fuzz/out";

const TEMPLATES: [Template; 17] = [
    (
        "copre",
        &["eval", "--model", MISSING],
        "--grace-secs",
        &["x.mcap"],
        &[MISSING],
    ),
    (
        "copre",
        &["eval", "--model", MISSING],
        "--merge-secs",
        &["x.mcap"],
        &[MISSING],
    ),
    (
        "copre",
        &["benchmark", "--logs", MISSING, "--out", UNWRITABLE],
        "--grace-secs",
        &[],
        &[MISSING],
    ),
    (
        "copre",
        &["benchmark", "--logs", MISSING, "--out", UNWRITABLE],
        "--merge-secs",
        &[],
        &[MISSING],
    ),
    (
        "copre",
        &["benchmark", "--logs", MISSING, "--out", UNWRITABLE],
        "--seeds",
        &[],
        &[MISSING],
    ),
    (
        "copre",
        &["train", "--data", MISSING, "--out", UNWRITABLE],
        "--epochs",
        &[],
        &[MISSING],
    ),
    (
        "copre",
        &["train", "--data", MISSING, "--out", UNWRITABLE],
        "--seed",
        &[],
        &[MISSING],
    ),
    (
        "copre",
        &["train", "--data", MISSING, "--out", UNWRITABLE],
        "--horizon",
        &[],
        &[MISSING],
    ),
    (
        "copre",
        &["train", "--data", MISSING, "--out", UNWRITABLE],
        "--patience",
        &[],
        &[MISSING],
    ),
    (
        "copre",
        &["calibrate", "--model", MISSING, "--data", MISSING],
        "--rule",
        &[],
        &[MISSING, "unexpected argument '-"],
    ),
    (
        "copre",
        &["sim", "record", "--robot", "arx", "--out", UNWRITABLE],
        "--noise-scale",
        &[],
        &[UNWRITABLE, "noise_scale"],
    ),
    (
        "copre",
        &["sim", "record", "--robot", "arx", "--out", UNWRITABLE],
        "--load-friction",
        &[],
        &[UNWRITABLE, "load_friction"],
    ),
    (
        "copre",
        &["sim", "record", "--robot", "arx", "--out", UNWRITABLE],
        "--broad-max-speed",
        &[],
        &[UNWRITABLE, "max_speed"],
    ),
    (
        "copre",
        &["sim", "record", "--robot", "arx", "--out", UNWRITABLE],
        "--jobs",
        &[],
        &[UNWRITABLE],
    ),
    (
        "copre",
        &["model", "check", "robot/models/arx_l5.urdf"],
        "--q",
        &[],
        &["arx_l5.urdf"],
    ),
    (
        "tasks",
        &["place", "--scene", "free"],
        "--cup-at",
        &[],
        &["--scene free has none"],
    ),
    (
        "tasks",
        &["insert-book", "--model", MISSING],
        "--gap-offset-mm",
        &[],
        &[MISSING],
    ),
];

fn fuzz_scale() -> usize {
    std::env::var("COPRE_FUZZ_SCALE")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1)
}

/// A random short text of number-like characters.
fn random_value(rng: &mut ChaCha8Rng) -> String {
    const CHARS: &[u8] = b"0123456789.-+eEinfaNI,_ x%";
    let n = rng.random_range(0..10);
    (0..n)
        .map(|_| CHARS[rng.random_range(0..CHARS.len())] as char)
        .collect()
}

#[test]
fn hostile_flag_values_exit_2_naming_the_flag_or_the_input() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut rng = ChaCha8Rng::seed_from_u64(1517);
    let mut runs = 0;
    for (bin, before, flag, after, names) in TEMPLATES {
        let exe = match bin {
            "copre" => env!("CARGO_BIN_EXE_copre"),
            _ => env!("CARGO_BIN_EXE_tasks"),
        };
        let mut values: Vec<String> = VALUES.iter().map(|v| v.to_string()).collect();
        values.extend((0..RANDOM_VALUES * fuzz_scale()).map(|_| random_value(&mut rng)));
        for value in values {
            // Both spellings: `--flag VALUE` and `--flag=VALUE`.
            for joined in [false, true] {
                let mut cmd = Command::new(exe);
                cmd.current_dir(&root).args(before);
                if joined {
                    cmd.arg(format!("{flag}={value}"));
                } else {
                    cmd.args([flag, value.as_str()]);
                }
                let out = cmd.args(after).output().unwrap();
                let stderr = String::from_utf8_lossy(&out.stderr);
                let what = format!("{bin} {before:?} {flag} {value:?} (joined {joined})");
                assert_eq!(out.status.code(), Some(2), "{what}: {stderr}");
                assert!(!stderr.contains("panicked"), "{what}: {stderr}");
                assert!(
                    stderr.contains(flag) || names.iter().any(|n| stderr.contains(n)),
                    "{what}: neither {flag} nor {names:?} in: {stderr}"
                );
                runs += 1;
            }
        }
    }
    assert!(runs >= TEMPLATES.len() * VALUES.len() * 2);
}
