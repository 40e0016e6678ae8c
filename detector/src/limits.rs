//! The ranges every value of a model folder must lie in.
//!
//! A `config.json` is user input: an absurd size (`d_model` 4e6, `history_steps` 2^64 − 1) must be
//! refused before anything is allocated from it, and a scale of 0, 1e-300 or NaN must be refused
//! before it divides a residual. The bounds are generous, one to two orders of magnitude above the
//! shipped models (d_model 96, ff 192, 2 + 2 layers, L ≤ 50, H = 3, K = 3), so no real model
//! meets them, and small enough that the largest model they admit still fits in memory.

use std::fmt::Display;
use std::ops::RangeInclusive;
use std::path::Path;

use crate::{Error, Result};

/// Joints of a model (the robot crate's chains have at most `copre_robot::MAX_DOF`).
pub const JOINTS: RangeInclusive<usize> = 1..=64;
/// Token and hidden widths: d_model, the LSTM/GRU/MLP hidden width, the NEXT head.
pub const WIDTH: RangeInclusive<usize> = 1..=2048;
/// The transformer's feed-forward width.
pub const FF_WIDTH: RangeInclusive<usize> = 1..=8192;
/// Attention heads.
pub const HEADS: RangeInclusive<usize> = 1..=64;
/// Layers of each stack (encoder, decoder, recurrent).
pub const LAYERS: RangeInclusive<usize> = 1..=16;
/// L, history samples (8 s at 500 Hz).
pub const HISTORY_STEPS: RangeInclusive<usize> = 0..=4096;
/// H, predicted samples.
pub const HORIZON_STEPS: RangeInclusive<usize> = 0..=256;
/// K, consecutive samples that confirm a contact.
pub const CONFIRM_K: RangeInclusive<usize> = 1..=10_000;
/// The smallest standard deviation (normaliser scale, residual σ) accepted. The training code
/// floors them far above it (1e-6 and 1e-4); below it a residual divided by σ overflows.
pub const MIN_SCALE: f64 = 1e-12;
/// The largest standard deviation or magnitude of a mean accepted.
pub const MAX_MAGNITUDE: f64 = 1e12;
/// The largest weight magnitude accepted: trained weights are O(1); a |w| above it is damage.
pub const MAX_ABS_WEIGHT: f32 = 1e6;

/// Refuses `value` of `field` outside `range`.
///
/// # Errors
/// [`Error::OutOfRange`] naming `path`, the field, the value and the range.
pub fn check_size(
    path: &Path,
    field: impl Into<String>,
    value: usize,
    range: &RangeInclusive<usize>,
) -> Result<()> {
    if range.contains(&value) {
        Ok(())
    } else {
        Err(out_of_range(
            path,
            field,
            value,
            format!("an integer in {}..={}", range.start(), range.end()),
        ))
    }
}

/// Refuses a scale (a standard deviation, σ, a time constant) that is not finite or lies outside
/// [`MIN_SCALE`]..=[`MAX_MAGNITUDE`].
///
/// # Errors
/// [`Error::OutOfRange`] naming the first offending entry of `values` (`field[i]`).
pub fn check_scales<T: Copy + Into<f64>>(path: &Path, field: &str, values: &[T]) -> Result<()> {
    check_each(path, field, values, "a finite value in 1e-12..=1e12", |v| {
        (MIN_SCALE..=MAX_MAGNITUDE).contains(&v)
    })
}

/// Refuses a single scale as [`check_scales`] does, naming `field` itself.
///
/// # Errors
/// [`Error::OutOfRange`] naming the field.
pub fn check_scale(path: &Path, field: &str, value: f64) -> Result<()> {
    check_value(path, field, value, "a finite value in 1e-12..=1e12", |v| {
        (MIN_SCALE..=MAX_MAGNITUDE).contains(&v)
    })
}

/// Refuses a value (a mean, a bias, a coefficient) that is not finite or whose magnitude exceeds
/// [`MAX_MAGNITUDE`].
///
/// # Errors
/// [`Error::OutOfRange`] naming the first offending entry of `values` (`field[i]`).
pub fn check_finite<T: Copy + Into<f64>>(path: &Path, field: &str, values: &[T]) -> Result<()> {
    check_each(
        path,
        field,
        values,
        "a finite value with |v| <= 1e12",
        |v| v.abs() <= MAX_MAGNITUDE,
    )
}

/// Refuses `value` of `field` unless `ok(value)` (`ok` is never called on NaN or ±∞, which are
/// refused).
///
/// # Errors
/// [`Error::OutOfRange`] with `expected`.
pub fn check_value(
    path: &Path,
    field: impl Into<String>,
    value: f64,
    expected: &str,
    ok: impl Fn(f64) -> bool,
) -> Result<()> {
    if value.is_finite() && ok(value) {
        Ok(())
    } else {
        Err(out_of_range(path, field, compact(value), expected))
    }
}

fn check_each<T: Copy + Into<f64>>(
    path: &Path,
    field: &str,
    values: &[T],
    expected: &str,
    ok: impl Fn(f64) -> bool,
) -> Result<()> {
    for (i, v) in values.iter().enumerate() {
        check_value(path, format!("{field}[{i}]"), (*v).into(), expected, &ok)?;
    }
    Ok(())
}

/// `value` as a person reads it: plain, or in exponent form when it is very large or very
/// small (1e308 rather than 309 digits).
fn compact(value: f64) -> String {
    copre_robot::words::number(value, None)
}

/// The [`Error::OutOfRange`] of `field` = `value`.
pub fn out_of_range(
    path: &Path,
    field: impl Into<String>,
    value: impl Display,
    expected: impl Into<String>,
) -> Error {
    Error::OutOfRange {
        path: path.to_path_buf(),
        field: field.into(),
        value: value.to_string(),
        expected: expected.into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_outside_the_range_name_field_value_and_range() {
        let p = Path::new("m/config.json");
        check_size(p, "architecture.d_model", 96, &WIDTH).unwrap();
        let e = check_size(p, "architecture.d_model", 4_000_000, &WIDTH).unwrap_err();
        let text = e.to_string();
        assert!(
            matches!(&e, Error::OutOfRange { field, value, .. }
                if field == "architecture.d_model" && value == "4000000"),
            "{e:?}"
        );
        assert!(
            text.contains("1..=2048") && text.contains("m/config.json"),
            "{text}"
        );
        assert!(check_size(p, "k", 0, &CONFIRM_K).is_err());
    }

    #[test]
    fn scales_must_be_finite_and_not_tiny() {
        let p = Path::new("c.json");
        check_scales(p, "s", &[1e-4, 1.0]).unwrap();
        for bad in [0.0, -1.0, 1e-300, f64::NAN, f64::INFINITY, 1e300] {
            let e = check_scales(p, "s", &[1.0, bad]).unwrap_err();
            assert!(
                matches!(&e, Error::OutOfRange { field, .. } if field == "s[1]"),
                "{bad}: {e:?}"
            );
        }
        check_finite(p, "m", &[-3.0f32, 0.0]).unwrap();
        assert!(check_finite(p, "m", &[f32::NAN]).is_err());
    }
}
