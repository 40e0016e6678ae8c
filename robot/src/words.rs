//! Numbers as messages show them: what a person reads, one convention across the crates.

/// `x` as a person reads it: at most `decimals` decimals with trailing zeros dropped (`None`:
/// every digit, as given), in exponent form when very large or very small (1e308 rather than
/// 309 digits), and never `-0`.
#[must_use]
pub fn number(x: f64, decimals: Option<usize>) -> String {
    let a = x.abs();
    if x == 0.0 {
        return "0".to_owned();
    }
    if a.is_finite() && !(1e-4..1e9).contains(&a) {
        return match decimals {
            Some(d) => format!("{x:.d$e}", d = d.min(3)),
            None => format!("{x:e}"),
        };
    }
    match decimals {
        Some(d) if a.is_finite() => {
            let s = format!("{x:.d$}");
            let s = if s.contains('.') {
                s.trim_end_matches('0').trim_end_matches('.')
            } else {
                &s
            };
            if s == "-0" {
                "0".to_owned()
            } else {
                s.to_owned()
            }
        }
        _ => x.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::number;

    #[test]
    fn numbers_print_plainly() {
        assert_eq!(number(15.0, Some(4)), "15");
        assert_eq!(number(-1.23456, Some(4)), "-1.2346");
        assert_eq!(number(-0.0, None), "0");
        assert_eq!(number(-0.00001, Some(4)), "-1.000e-5");
        assert_eq!(number(-0.00004, Some(2)), "-4.00e-5");
        assert_eq!(number(1e300, None), "1e300");
        assert_eq!(number(0.1, None), "0.1");
        assert_eq!(number(-0.00001, Some(4)), "-1.000e-5");
        assert_eq!(number(0.00012, Some(2)), "0");
        assert_eq!(number(f64::INFINITY, Some(4)), "inf");
        assert_eq!(number(f64::NAN, None), "NaN");
    }
}
