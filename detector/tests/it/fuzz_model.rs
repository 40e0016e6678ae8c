//! A seeded, bounded mutation test of the model-folder loader (issue 15's fuzz harness, the part
//! that runs in CI): inputs built from the shipped model folders by flipping bytes of
//! `config.json` or the weights, truncating either, and replacing numbers of the config by
//! NaN-like, infinite, negative, tiny or huge values. Every folder must give an error value or
//! a model whose every value passed the load checks, never a panic or an abort.

use std::panic::{AssertUnwindSafe, catch_unwind};

use copre_detector::ModelArtifact;
use copre_detector::artifact::{CONFIG_FILE, WEIGHTS_FILE};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::hostile_model::shipped;

const CASES_PER_MODEL: usize = 300;

const NUMBERS: [&str; 13] = [
    "1e309",
    "-1e309",
    "1e300",
    "1e-300",
    "-1",
    "0",
    "-0.0",
    "0.5",
    "18446744073709551615",
    "1000000000000",
    "4000000",
    "1e15",
    "null",
];

fn mutate_config(text: &mut Vec<u8>, rng: &mut ChaCha8Rng) {
    match rng.random_range(0..4) {
        0 => {
            let i = rng.random_range(0..text.len());
            text[i] ^= 1 << rng.random_range(0..8);
        }
        1 => {
            let n = rng.random_range(0..text.len());
            text.truncate(n);
        }
        _ => {
            let starts: Vec<usize> = (1..text.len())
                .filter(|&i| text[i].is_ascii_digit() && matches!(text[i - 1], b' ' | b'['))
                .collect();
            if starts.is_empty() {
                return;
            }
            let s = starts[rng.random_range(0..starts.len())];
            let mut e = s;
            while e < text.len() && matches!(text[e], b'0'..=b'9' | b'.' | b'e' | b'-' | b'+') {
                e += 1;
            }
            let with = NUMBERS[rng.random_range(0..NUMBERS.len())];
            text.splice(s..e, with.bytes());
        }
    }
}

fn mutate_weights(bytes: &mut Vec<u8>, rng: &mut ChaCha8Rng) {
    if bytes.is_empty() {
        return;
    }
    match rng.random_range(0..3) {
        0 => {
            let i = rng.random_range(0..bytes.len());
            bytes[i] ^= 1 << rng.random_range(0..8);
        }
        1 => {
            let n = rng.random_range(0..bytes.len());
            bytes.truncate(n);
        }
        _ => {
            // An exponent byte set to all ones: NaN or infinity in place of a weight.
            let i = rng.random_range(0..bytes.len() / 4) * 4 + 3;
            bytes[i] |= 0x7f;
            if i >= 1 {
                bytes[i - 1] |= 0x80;
            }
        }
    }
}

#[test]
fn mutated_shipped_model_folders_never_panic() {
    let mut rng = ChaCha8Rng::seed_from_u64(15);
    let tmp = tempfile::tempdir().unwrap();
    let (mut ok, mut refused) = (0, 0);
    for name in ["arx-copre", "arx-dynamics", "arx-next", "g1-copre"] {
        let config = std::fs::read(shipped(name).join(CONFIG_FILE)).unwrap();
        let weights = std::fs::read(shipped(name).join(WEIGHTS_FILE)).unwrap();
        for case in 0..CASES_PER_MODEL * crate::fuzz_manifest::fuzz_scale() {
            let (mut c, mut w) = (config.clone(), weights.clone());
            for _ in 0..rng.random_range(1..3) {
                if rng.random_bool(0.7) {
                    mutate_config(&mut c, &mut rng);
                } else {
                    mutate_weights(&mut w, &mut rng);
                }
            }
            let dir = tmp.path().join(format!("{name}-{case}"));
            std::fs::create_dir(&dir).unwrap();
            std::fs::write(dir.join(CONFIG_FILE), &c).unwrap();
            std::fs::write(dir.join(WEIGHTS_FILE), &w).unwrap();
            match catch_unwind(AssertUnwindSafe(|| ModelArtifact::load(&dir))) {
                Err(_) => panic!(
                    "{name} case {case} panicked; config:\n{}",
                    String::from_utf8_lossy(&c)
                ),
                Ok(Ok(a)) => {
                    // What loads has finite weights and every scale checked.
                    a.predictor.check_weights(&dir).unwrap();
                    assert!(a.config.residual.sigma_nm.iter().all(|s| *s >= 1e-12));
                    assert!(a.config.training.best_val_loss.is_finite());
                    ok += 1;
                }
                Ok(Err(e)) => {
                    assert!(!e.to_string().is_empty());
                    refused += 1;
                }
            }
            std::fs::remove_dir_all(&dir).unwrap();
        }
    }
    assert!(ok > 0 && refused > 0, "ok {ok}, refused {refused}");
}
