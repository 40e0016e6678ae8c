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

/// `--payload`: a load at the tool to add to the model's chain, or `none` to take one away.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PayloadFlag {
    /// No load (`--payload none`): the URDF's chain as it is.
    None,
    /// This load.
    Load(copre_robot::Payload),
}

impl PayloadFlag {
    /// The load, if any.
    pub fn load(self) -> Option<copre_robot::Payload> {
        match self {
            Self::None => None,
            Self::Load(p) => Some(p),
        }
    }
}

/// A load in words: its mass and centre of mass in the units `--payload` takes.
pub fn payload_words(p: &copre_robot::Payload) -> String {
    format!(
        "{:.3} kg at ({:.1}, {:.1}, {:.1}) mm in the tip frame",
        p.mass_kg,
        p.com_in_tip_m[0] * 1e3,
        p.com_in_tip_m[1] * 1e3,
        p.com_in_tip_m[2] * 1e3
    )
}

/// What `--payload` takes, in words (the flags' help and the parser's error).
pub const PAYLOAD_FORMAT: &str = "KG,X_MM,Y_MM,Z_MM: the mass in kg and its centre of mass in mm \
     in the tip frame, as `copre log check --load` prints it (for example 0.2,40,15,-10), or \
     `none`";

/// Parses `--payload`: `none`, or four comma-separated numbers, the mass in kg (0 to
/// [`copre_detector::artifact::PAYLOAD_MAX_MASS_KG`]) and the centre of mass in mm in the tip
/// frame (within [`copre_detector::artifact::PAYLOAD_MAX_REACH_M`] of the tip).
///
/// # Errors
/// Another count of values, a value that is not a finite number, or one out of range.
pub fn payload_flag(text: &str) -> Result<PayloadFlag, String> {
    use copre_detector::artifact::{PAYLOAD_MAX_MASS_KG, PAYLOAD_MAX_REACH_M};
    if text.trim().eq_ignore_ascii_case("none") {
        return Ok(PayloadFlag::None);
    }
    let values: Vec<f64> = text
        .split(',')
        .map(|v| v.trim().parse::<f64>().ok().filter(|v| v.is_finite()))
        .collect::<Option<_>>()
        .filter(|v: &Vec<f64>| v.len() == 4)
        .ok_or_else(|| format!("expected {PAYLOAD_FORMAT}; got `{text}`"))?;
    let payload = copre_robot::Payload {
        mass_kg: values[0],
        com_in_tip_m: [values[1] / 1e3, values[2] / 1e3, values[3] / 1e3],
    };
    if !(payload.mass_kg > 0.0 && payload.mass_kg <= PAYLOAD_MAX_MASS_KG) {
        return Err(format!(
            "the mass is {} kg, expected more than 0 and at most {PAYLOAD_MAX_MASS_KG} kg \
             (`none` for no load)",
            values[0]
        ));
    }
    let reach_mm = payload.com().norm() * 1e3;
    if reach_mm > PAYLOAD_MAX_REACH_M * 1e3 {
        return Err(format!(
            "the centre of mass is {reach_mm:.0} mm from the tip, expected at most {:.0} mm",
            PAYLOAD_MAX_REACH_M * 1e3
        ));
    }
    Ok(PayloadFlag::Load(payload))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_payload_flag_is_a_mass_and_a_centre_of_mass_in_mm_or_none() {
        assert_eq!(payload_flag("none"), Ok(PayloadFlag::None));
        let PayloadFlag::Load(p) = payload_flag("0.2, 40,15,-10").unwrap() else {
            panic!("no load");
        };
        assert_eq!(p.mass_kg, 0.2);
        assert_eq!(p.com_in_tip_m, [0.040, 0.015, -0.010]);
        for bad in [
            "",
            "0.2",
            "0.2,40,15",
            "0.2,40,15,-10,1",
            "x,1,2,3",
            "nan,1,2,3",
        ] {
            let e = payload_flag(bad).unwrap_err();
            assert!(e.contains("KG,X_MM,Y_MM,Z_MM"), "{bad}: {e}");
        }
        assert!(
            payload_flag("0,0,0,0")
                .unwrap_err()
                .contains("the mass is 0 kg")
        );
        assert!(
            payload_flag("-1,0,0,0")
                .unwrap_err()
                .contains("the mass is -1 kg")
        );
        assert!(
            payload_flag("60,0,0,0")
                .unwrap_err()
                .contains("at most 50 kg")
        );
        let e = payload_flag("1,3000,0,0").unwrap_err();
        assert!(e.contains("3000 mm from the tip"), "{e}");
    }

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
