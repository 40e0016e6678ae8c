//! A seeded, bounded mutation test of the URDF loader (issue 15's fuzz harness, the part that
//! runs in CI): a few thousand inputs built from the shipped URDFs by flipping bytes,
//! truncating, duplicating elements, nesting, and replacing numbers by NaN, ±inf or huge values.
//! Every input must give an error value or a usable chain, never a panic.

use std::panic::{AssertUnwindSafe, catch_unwind};

use copre_robot::{Chain, MAX_DOF};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::common::{fuzz_scale, model_path};

const CASES_PER_MODEL: usize = 800;

const NUMBERS: [&str; 12] = [
    "nan", "NaN", "inf", "-inf", "1e308", "-1e308", "1e-300", "0", "-1", "-0", "1e39", "4e6",
];

/// One random edit of `text`.
fn mutate(text: &mut Vec<u8>, rng: &mut ChaCha8Rng) {
    if text.is_empty() {
        return;
    }
    match rng.random_range(0..6) {
        0 => {
            let i = rng.random_range(0..text.len());
            text[i] ^= 1 << rng.random_range(0..8);
        }
        1 => {
            let n = rng.random_range(0..text.len());
            text.truncate(n);
        }
        2 => {
            // Duplicate an element: from a `<` to the next `>` (a tag), or a whole `<link …</link>`.
            let starts: Vec<usize> = (0..text.len()).filter(|&i| text[i] == b'<').collect();
            if let Some(&s) = starts.get(rng.random_range(0..starts.len().max(1))) {
                let close: &[u8] = if text[s..].starts_with(b"<link") {
                    b"</link>"
                } else {
                    b">"
                };
                if let Some(k) = text[s..].windows(close.len()).position(|w| w == close) {
                    let e = s + k + close.len();
                    let copy = text[s..e].to_vec();
                    text.splice(e..e, copy);
                }
            }
        }
        3 | 4 => {
            // Replace a number by a hostile one.
            let digits: Vec<usize> = (0..text.len())
                .filter(|&i| text[i].is_ascii_digit() && (i == 0 || !text[i - 1].is_ascii_digit()))
                .collect();
            if let Some(&s) = digits.get(rng.random_range(0..digits.len().max(1))) {
                let mut e = s;
                while e < text.len() && (text[e].is_ascii_digit() || text[e] == b'.') {
                    e += 1;
                }
                let with = NUMBERS[rng.random_range(0..NUMBERS.len())];
                text.splice(s..e, with.bytes());
            }
        }
        _ => {
            // Nest: wrap a stretch in many levels of one element.
            let depth = rng.random_range(1..400);
            let i = rng.random_range(0..text.len());
            let open = "<visual>".repeat(depth);
            let close = "</visual>".repeat(depth);
            text.splice(i..i, open.bytes().chain(close.bytes()));
        }
    }
}

/// A loaded chain must be usable: bounded size, finite positive mass, ordered limits.
fn check_usable(c: &Chain) {
    assert!(c.dof() >= 1 && c.dof() <= MAX_DOF);
    let m = c.total_mass_kg();
    assert!(m.is_finite() && m > 0.0, "mass {m}");
    for l in &c.limits().joints {
        assert!(l.lower_rad < l.upper_rad, "{l:?}");
        assert!(l.velocity_rad_s > 0.0 && l.effort_nm > 0.0, "{l:?}");
    }
}

#[test]
fn mutated_shipped_urdfs_never_panic() {
    let mut rng = ChaCha8Rng::seed_from_u64(15);
    let (mut ok, mut refused) = (0, 0);
    for file in ["arx_l5.urdf", "arx_l5_official.urdf", "g1_right_arm.urdf"] {
        let original = std::fs::read(model_path(file)).unwrap();
        for case in 0..CASES_PER_MODEL * fuzz_scale() {
            let mut text = original.clone();
            for _ in 0..rng.random_range(1..4) {
                mutate(&mut text, &mut rng);
            }
            let text = String::from_utf8_lossy(&text).into_owned();
            let result = catch_unwind(AssertUnwindSafe(|| {
                Chain::from_urdf_str(&text, file, None, None)
            }));
            match result {
                Err(_) => panic!("{file} case {case} panicked; input:\n{text}"),
                Ok(Ok(chain)) => {
                    check_usable(&chain);
                    ok += 1;
                }
                Ok(Err(e)) => {
                    assert!(!e.to_string().is_empty());
                    refused += 1;
                }
            }
        }
    }
    // The mutations are not all fatal, nor all harmless: both paths were exercised.
    assert!(ok > 0 && refused > 0, "ok {ok}, refused {refused}");
}
