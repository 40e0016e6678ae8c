//! A seeded, bounded mutation test of the MCAP readers (issue 15's fuzz harness, the part that
//! runs in CI): intact files, as another tool writes them, whose messages are mutated at the
//! field level (stamps out of range or before zero, NaN and huge values, wrong joint counts and
//! names, shuffled times) and at the byte level (flips, cuts, growth), with metadata that is
//! sometimes damaged. Every input must give an error naming the file, or a recording that
//! keeps the reader's promises: times finite and at or after 0, every vector one value per
//! joint. Never a panic. `COPRE_FUZZ_SCALE=N` runs N times the cases (a long run).

use std::collections::BTreeMap;
use std::panic::{AssertUnwindSafe, catch_unwind};

use copre_robot::Error;
use copre_robot::recording::{read_ground_truth, read_recording, summarize};
use rand::seq::IndexedRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::common::fuzz_scale;
use crate::recording::{RawMessage, cdr_joint_state_stamped, copre_metadata, write_raw};

const CASES: usize = 700;

const VALUES: [f64; 10] = [
    0.0,
    1.5,
    -2.0,
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    1e308,
    -1e-300,
    f64::MIN_POSITIVE,
    4e6,
];

const STAMPS: [(i32, u32); 8] = [
    (0, 0),
    (0, 10_000_000),
    (-1, 999_999_999),
    (0, 1_000_000_000),
    (0, u32::MAX),
    (i32::MAX, 999_999_999),
    (i32::MIN, 0),
    (1_700_000_000, 5),
];

/// One JointState message with mutated fields.
fn joint_state(rng: &mut ChaCha8Rng, i: u64) -> Vec<u8> {
    let t = i * 10_000_000;
    let mut stamp = ((t / 1_000_000_000) as i32, (t % 1_000_000_000) as u32);
    if rng.random_bool(0.05) {
        stamp = *STAMPS.choose(rng).unwrap();
    }
    let mut names = vec!["a", "b"];
    match rng.random_range(0..40) {
        0 => names.push("c"),
        1 => names = vec!["b", "a"],
        2 => names = vec!["a", "a"],
        3 => names.clear(),
        4 => names = vec!["x", "y"],
        _ => {}
    }
    let mut arrays: Vec<Vec<f64>> = (0..3).map(|k| vec![i as f64 * 0.01, k as f64]).collect();
    if rng.random_bool(0.1) {
        let a = rng.random_range(0..3);
        let j = rng.random_range(0..2);
        arrays[a][j] = *VALUES.choose(rng).unwrap();
    }
    if rng.random_bool(0.03) {
        let a = rng.random_range(0..3);
        arrays[a].push(0.0);
    }
    if rng.random_bool(0.03) {
        let a = rng.random_range(0..3);
        arrays[a].clear();
    }
    let mut b =
        cdr_joint_state_stamped(stamp.0, stamp.1, &names, &arrays[0], &arrays[1], &arrays[2]);
    match rng.random_range(0..40) {
        0 => {
            let at = rng.random_range(0..b.len());
            b[at] ^= 1 << rng.random_range(0..8);
        }
        1 => b.truncate(rng.random_range(0..b.len())),
        2 => b.extend(std::iter::repeat_n(0xff, rng.random_range(1..64))),
        3 => {
            // A huge sequence length where a count was.
            let at = 4 * rng.random_range(1..(b.len() / 4));
            b[at..at + 4].copy_from_slice(&u32::MAX.to_le_bytes());
        }
        _ => {}
    }
    b
}

/// Copre metadata, sometimes damaged, or none.
fn metadata(rng: &mut ChaCha8Rng) -> Option<BTreeMap<String, String>> {
    let mut m = copre_metadata();
    match rng.random_range(0..12) {
        0 => return None,
        1 => {
            m.insert("sample_period_secs".into(), "nan".into());
        }
        2 => {
            m.insert("sample_period_secs".into(), "-1".into());
        }
        3 => {
            m.insert("joint_names".into(), r#"["a","#.into());
        }
        4 => {
            m.insert("joint_names".into(), "[]".into());
        }
        5 => {
            m.insert("format_version".into(), "99".into());
        }
        _ => {}
    }
    Some(m)
}

#[test]
fn mutated_recordings_never_panic() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fuzz.mcap");
    let mut rng = ChaCha8Rng::seed_from_u64(1515);
    let (mut ok, mut refused) = (0, 0);
    for case in 0..CASES * fuzz_scale() {
        let n = rng.random_range(0..12u64);
        let mut messages: Vec<RawMessage> = Vec::new();
        for i in 0..n {
            let topic = if rng.random_bool(0.3) {
                "/joint_commands"
            } else {
                "/joint_states"
            };
            let mut log = i * 10_000_000;
            if rng.random_bool(0.05) {
                log = rng.random();
            }
            messages.push((topic, log, joint_state(&mut rng, i)));
        }
        let meta = metadata(&mut rng);
        write_raw(&path, &messages, meta);
        let result = catch_unwind(AssertUnwindSafe(|| {
            let r = read_recording(&path);
            let _ = read_ground_truth(&path);
            let _ = summarize(&path);
            r
        }));
        match result {
            Err(_) => panic!("case {case} panicked on {messages:?}"),
            Ok(Ok(rec)) => {
                let joints = rec.meta.joint_names.len();
                for s in &rec.samples {
                    let t = s.state.t_secs;
                    assert!(t.is_finite() && t >= 0.0, "case {case}: t = {t}");
                    for v in [&s.state.q_rad, &s.state.qd_rad_s, &s.state.tau_nm] {
                        assert_eq!(v.len(), joints, "case {case}");
                    }
                    assert_eq!(s.command.q_rad.len(), joints, "case {case}");
                }
                ok += 1;
            }
            Ok(Err(Error::Recording { path: p, message })) => {
                assert_eq!(p, path, "case {case}");
                assert!(!message.is_empty());
                refused += 1;
            }
            Ok(Err(e)) => panic!("case {case}: unexpected error kind {e:?}"),
        }
    }
    assert!(ok > 0 && refused > 0, "ok {ok}, refused {refused}");
}
