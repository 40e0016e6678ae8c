//! What both binaries' command lines share: negative numbers as separate values, and the
//! parsers of values whose range clap's types do not say.

use std::any::TypeId;

use clap::{Arg, Command};

/// `cmd` with every option and positional that takes a value accepting a negative number as
/// that value (`--x -1`, not only `--x=-1`), in every subcommand; a numeric one also `-inf`
/// and any other text starting with `-`, which its parser then refuses naming the flag.
/// Without it clap reads `-1` as an unknown flag and the flag's own check, which names the
/// accepted range, never runs.
pub fn with_negative_numbers(cmd: Command) -> Command {
    cmd.mut_args(allow_negative)
        .mut_subcommands(with_negative_numbers)
}

fn allow_negative(arg: Arg) -> Arg {
    if !arg.get_action().takes_values() {
        return arg;
    }
    let numeric = [
        TypeId::of::<f64>(),
        TypeId::of::<f32>(),
        TypeId::of::<u64>(),
        TypeId::of::<usize>(),
        TypeId::of::<u32>(),
        TypeId::of::<i64>(),
        TypeId::of::<i32>(),
    ];
    let parser = arg.get_value_parser().type_id();
    if numeric.iter().any(|t| parser == *t) {
        arg.allow_hyphen_values(true)
    } else {
        arg.allow_negative_numbers(true)
    }
}

/// `e` with a hint at `--allow-nonphysical` when it is a URDF that fails the physical checks.
pub fn nonphysical_hint(e: anyhow::Error) -> anyhow::Error {
    let nonphysical = matches!(
        e.downcast_ref::<copre_robot::Error>(),
        Some(copre_robot::Error::Nonphysical { .. })
    );
    if nonphysical {
        e.context("the URDF is not physical; --allow-nonphysical accepts it on purpose")
    } else {
        e
    }
}

/// The longest time a time flag (`--grace-secs`, `--merge-secs`) accepts, s.
pub const MAX_FLAG_SECS: f64 = 3600.0;

/// Parses a duration in seconds: finite, from 0 to [`MAX_FLAG_SECS`] (clap names the flag).
///
/// # Errors
/// The text is not a number, or not in the range (`inf`, `nan`, `-1`, `1e300`).
pub fn secs_from_0(text: &str) -> Result<f64, String> {
    text.trim()
        .parse::<f64>()
        .ok()
        .filter(|v| v.is_finite() && (0.0..=MAX_FLAG_SECS).contains(v))
        .ok_or_else(|| format!("expected seconds from 0 to {MAX_FLAG_SECS}, got `{text}`"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seconds_are_finite_and_in_range() {
        assert_eq!(secs_from_0("0.5"), Ok(0.5));
        assert_eq!(secs_from_0("0"), Ok(0.0));
        for bad in [
            "inf", "-inf", "nan", "-1", "-0.001", "1e300", "3600.5", "", "x",
        ] {
            let e = secs_from_0(bad).unwrap_err();
            assert!(e.contains("expected seconds from 0 to 3600"), "{bad}: {e}");
        }
    }

    #[test]
    fn negative_numbers_reach_the_value_parser() {
        let cmd = || {
            Command::new("t").subcommand(
                Command::new("sub")
                    .arg(
                        Arg::new("x")
                            .long("x")
                            .value_parser(clap::value_parser!(f64)),
                    )
                    .arg(
                        Arg::new("flag")
                            .long("flag")
                            .action(clap::ArgAction::SetTrue),
                    ),
            )
        };
        assert!(
            cmd()
                .try_get_matches_from(["t", "sub", "--x", "-1"])
                .is_err()
        );
        let m = with_negative_numbers(cmd())
            .try_get_matches_from(["t", "sub", "--x", "-1", "--flag"])
            .unwrap();
        let sub = m.subcommand_matches("sub").unwrap();
        assert_eq!(sub.get_one::<f64>("x"), Some(&-1.0));
        assert!(sub.get_flag("flag"));
        let m = with_negative_numbers(cmd())
            .try_get_matches_from(["t", "sub", "--x", "-inf"])
            .unwrap();
        let x = m.subcommand_matches("sub").unwrap().get_one::<f64>("x");
        assert_eq!(x, Some(&f64::NEG_INFINITY));
    }
}
