//! A seeded, bounded mutation test of `copre import csv` (issue 15's fuzz harness, the part
//! that runs in CI), through the binary as a black box: the shipped example's CSV and column
//! map with cells replaced by hostile values (non-finite, huge, empty, text), cells and rows
//! added, dropped, repeated or reordered, map values replaced (rates, signs, scales, units,
//! columns) and keys added or removed, and bytes flipped or cut in either file. Every import
//! must end with exit code 0 and a recording that reads back, or exit code 2 with a message
//! naming the CSV or the map and nothing written; never a panic, an abort or a half-written
//! file. `COPRE_FUZZ_SCALE=N` runs N times the cases.

#![allow(clippy::unwrap_used)]

use std::path::Path;
use std::process::Command;

use copre_robot::recording::read_recording;
use rand::seq::IndexedRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const CASES: usize = 240;

const CELLS: [&str; 14] = [
    "nan",
    "inf",
    "-inf",
    "1e309",
    "-1e309",
    "1e300",
    "",
    " ",
    "abc",
    "1,5",
    "0x1F",
    "-0",
    "1e-320",
    "\u{feff}1",
];

const MAP_VALUES: [&str; 12] = [
    "1e300",
    "1e-300",
    "0",
    "-1",
    "0.5",
    "nan",
    "inf",
    "\"x\"",
    "[]",
    "true",
    "18446744073709551616",
    "-0.0",
];

fn fuzz_scale() -> usize {
    std::env::var("COPRE_FUZZ_SCALE")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1)
}

/// One random edit of the CSV text.
fn mutate_csv(text: &str, rng: &mut ChaCha8Rng) -> Vec<u8> {
    let mut rows: Vec<Vec<String>> = text
        .lines()
        .map(|l| l.split(',').map(str::to_owned).collect())
        .collect();
    let r = rng.random_range(0..rows.len());
    let c = rng.random_range(0..rows[r].len());
    match rng.random_range(0..9) {
        0 | 1 => rows[r][c] = CELLS.choose(rng).unwrap().to_string(),
        2 => rows[r].insert(c, "0".into()),
        3 => {
            rows[r].remove(c);
        }
        4 => {
            let row = rows[r].clone();
            rows.insert(r, row);
        }
        5 if rows.len() > 2 => {
            let last = rows.len() - 1;
            rows.swap(1, last);
        }
        6 => rows.truncate(r.max(1)),
        7 => {
            rows.remove(0);
        }
        _ => {
            // Time going back or repeating: the first column of a data row.
            let r = rng.random_range(1..rows.len());
            rows[r][0] = ["0", "-32", "1e12", "32"].choose(rng).unwrap().to_string();
        }
    }
    let mut out: Vec<u8> = rows
        .iter()
        .map(|r| r.join(","))
        .collect::<Vec<_>>()
        .join("\n")
        .into_bytes();
    out.push(b'\n');
    if rng.random_bool(0.1) {
        let at = rng.random_range(0..out.len());
        out[at] ^= 1 << rng.random_range(0..8);
    }
    out
}

/// One random edit of the map text.
fn mutate_map(text: &str, rng: &mut ChaCha8Rng) -> Vec<u8> {
    let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
    let edit = rng.random_range(0..8);
    match edit {
        0..=2 => {
            // Replace a value: after `=`, up to a comment.
            let with_value: Vec<usize> = (0..lines.len())
                .filter(|&i| !lines[i].starts_with('#') && lines[i].contains('='))
                .collect();
            let i = *with_value.choose(rng).unwrap();
            let key = lines[i].split('=').next().unwrap().to_owned();
            let value = if key.trim() == "sign" || key.trim() == "scale" {
                let mut v = ["1"; 6];
                v[rng.random_range(0..6)] = MAP_VALUES.choose(rng).unwrap();
                format!("[{}]", v.join(", "))
            } else {
                MAP_VALUES.choose(rng).unwrap().to_string()
            };
            lines[i] = format!("{key}= {value}");
        }
        3 => {
            // Uncomment an alternative (a fixed rate next to the time column, gains, links).
            let commented: Vec<usize> = (0..lines.len())
                .filter(|&i| lines[i].starts_with("# ") && lines[i].contains(" = "))
                .collect();
            let i = *commented.choose(rng).unwrap();
            lines[i] = lines[i].trim_start_matches("# ").to_owned();
        }
        4 => {
            let i = rng.random_range(0..lines.len());
            lines.remove(i);
        }
        5 => lines.push("unknown_key = 1".into()),
        6 => lines.push("[extra]\nx = 1".into()),
        _ => {
            let i = rng.random_range(0..lines.len());
            let line = lines[i].clone();
            lines.insert(i, line);
        }
    }
    let mut out = lines.join("\n").into_bytes();
    if rng.random_bool(0.05) {
        out.truncate(rng.random_range(0..out.len()));
    }
    out
}

#[test]
fn mutated_csv_logs_and_maps_import_or_exit_2_naming_the_file() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let csv = std::fs::read_to_string(root.join("examples/import/arm_log.csv")).unwrap();
    let map = std::fs::read_to_string(root.join("examples/import/arm_map.toml")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let (csv_path, map_path) = (dir.path().join("log.csv"), dir.path().join("map.toml"));
    let mut rng = ChaCha8Rng::seed_from_u64(1518);
    let (mut ok, mut refused) = (0, 0);
    for case in 0..CASES * fuzz_scale() {
        let out_path = dir.path().join(format!("out_{case}.mcap"));
        let (c, m) = match rng.random_range(0..3) {
            0 => (mutate_csv(&csv, &mut rng), map.clone().into_bytes()),
            1 => (csv.clone().into_bytes(), mutate_map(&map, &mut rng)),
            _ => (mutate_csv(&csv, &mut rng), mutate_map(&map, &mut rng)),
        };
        std::fs::write(&csv_path, &c).unwrap();
        std::fs::write(&map_path, &m).unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_copre"))
            .current_dir(&root)
            .args(["import", "csv", "--map"])
            .arg(&map_path)
            .args(["--urdf", "robot/models/arx_l5.urdf", "--out"])
            .arg(&out_path)
            .arg(&csv_path)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        let inputs = format!(
            "case {case}\n--- map\n{}\n--- csv\n{}",
            String::from_utf8_lossy(&m),
            String::from_utf8_lossy(&c)
        );
        assert!(!stderr.contains("panicked"), "{stderr}\n{inputs}");
        match out.status.code() {
            Some(0) => {
                let rec = read_recording(&out_path)
                    .unwrap_or_else(|e| panic!("the import does not read back: {e}\n{inputs}"));
                assert!(!rec.samples.is_empty(), "{inputs}");
                ok += 1;
            }
            Some(2) => {
                assert!(
                    stderr.contains("log.csv") || stderr.contains("map.toml"),
                    "no input named in: {stderr}\n{inputs}"
                );
                assert!(!out_path.exists(), "a refused import wrote {inputs}");
                refused += 1;
            }
            other => panic!("exit {other:?}: {stderr}\n{inputs}"),
        }
    }
    let partials: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().ends_with(".partial"))
        .collect();
    assert!(partials.is_empty(), "left behind: {partials:?}");
    assert!(ok > 0 && refused > 0, "ok {ok}, refused {refused}");
}
