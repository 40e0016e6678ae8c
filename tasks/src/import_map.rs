//! The column map of `copre import csv` (TOML): which columns hold which signal of which joint,
//! the time base, the units, and each signal's sign, scale and offset per joint.
//!
//! # Sign, scale and offset
//! Per joint j and signal x (q, q̇ or τ): `x = sign · scale · unit(raw) + offset`, `unit` being
//! deg → rad (q) or deg/s → rad/s (q̇); torques are N·m; offsets are in the converted unit (rad,
//! rad/s, N·m). `[signals.q]`, `[signals.qd]` and `[signals.tau]` each give `sign`, `scale`
//! and `offset` lists for their signal; `[joints]` gives `sign` and `scale` for every signal of
//! a joint at once. A signal that `[signals.*]` does not give a list for takes `[joints]`'s (and
//! 1, 1, 0 without either). A map that gives the same list in both places must give the same
//! values (else it is refused: which one was meant is not for the importer to guess); to make a
//! signal differ from `[joints]`, move `[joints]`'s list into the other signals' tables.
//! Commands follow their signal's sign and scale (q_cmd as q, q̇_cmd as q̇, τ_ff as τ) and the
//! position offset (a joint's zero holds for its command too); q̇ and τ offsets are reading
//! biases and do not apply to the commands.
//!
//! Every sign is exactly 1 or −1; scales are finite and positive (a sign goes in `sign`); offsets finite.

use std::path::Path;

use anyhow::anyhow;
use serde::Deserialize;

use crate::usage;

/// Lowest and highest fixed rate a map may give, Hz. Below 0.1 Hz a detector's window of a few
/// dozen samples would span minutes; above 100 kHz the sample period (10 µs) approaches the
/// recording's nanosecond stamps and no arm's joint loop runs that fast.
pub const RATE_HZ_RANGE: (f64, f64) = (0.1, 1e5);

/// A column: its header name, or its zero-based index.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(
    untagged,
    expecting = "a column: its header name (a string) or its zero-based index (an integer 0 or more)"
)]
pub enum ColumnRef {
    /// A header name.
    Name(String),
    /// A zero-based index.
    Index(usize),
}

impl std::fmt::Display for ColumnRef {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Name(n) => write!(f, "`{n}`"),
            Self::Index(i) => write!(f, "#{i}"),
        }
    }
}

/// `[csv]`: the file's shape.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CsvSection {
    /// One character; `"\t"` for tabs.
    #[serde(default = "default_delimiter")]
    delimiter: String,
    /// Whether the first row names the columns.
    #[serde(default = "default_true")]
    header: bool,
}

fn default_delimiter() -> String {
    ",".into()
}

fn default_true() -> bool {
    true
}

/// `[time]`: a column or a fixed rate.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TimeSection {
    column: Option<ColumnRef>,
    /// `s` (default), `ms`, `us` or `ns`.
    unit: Option<String>,
    rate_hz: Option<f64>,
}

/// `[units]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct UnitsSection {
    #[serde(default = "default_rad")]
    position: String,
    #[serde(default = "default_rad_s")]
    velocity: String,
}

fn default_rad() -> String {
    "rad".into()
}

fn default_rad_s() -> String {
    "rad/s".into()
}

/// `[columns]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ColumnsSection {
    q: Vec<ColumnRef>,
    qd: Vec<ColumnRef>,
    tau: Vec<ColumnRef>,
    q_cmd: Option<Vec<ColumnRef>>,
    qd_cmd: Option<Vec<ColumnRef>>,
    tau_ff: Option<Vec<ColumnRef>>,
    contact: Option<ColumnRef>,
}

/// `[joints]`: per-joint sign and scale of every signal.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct JointsSection {
    sign: Option<Vec<f64>>,
    scale: Option<Vec<f64>>,
}

/// `[signals.X]`: one signal's per-joint sign, scale and offset.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct SignalSection {
    sign: Option<Vec<f64>>,
    scale: Option<Vec<f64>>,
    offset: Option<Vec<f64>>,
}

/// `[signals]`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct SignalsSection {
    q: Option<SignalSection>,
    qd: Option<SignalSection>,
    tau: Option<SignalSection>,
}

/// `[gains]`: constant command gains, if known.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GainsSection {
    /// Stiffness per joint, N·m/rad.
    pub kp: Vec<f64>,
    /// Damping per joint, N·m·s/rad.
    pub kd: Vec<f64>,
}

/// The map file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct MapFile {
    robot: Option<String>,
    base: Option<String>,
    tip: Option<String>,
    csv: Option<CsvSection>,
    time: TimeSection,
    units: Option<UnitsSection>,
    columns: ColumnsSection,
    joints: Option<JointsSection>,
    signals: Option<SignalsSection>,
    gains: Option<GainsSection>,
}

/// How a time column is read.
#[derive(Clone, Debug, PartialEq)]
pub enum TimeSource {
    /// A column, in seconds × `secs_per_unit`.
    Column {
        /// The column.
        column: ColumnRef,
        /// Seconds per unit of the column.
        secs_per_unit: f64,
    },
    /// Row k at k / hz seconds.
    Rate {
        /// The rate, Hz.
        hz: f64,
    },
}

/// One signal of the three the map transforms.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Signal {
    /// Positions (and q_cmd).
    Q,
    /// Velocities (and q̇_cmd).
    Qd,
    /// Torques (and τ_ff).
    Tau,
}

impl Signal {
    /// The three, in map order.
    pub const ALL: [Signal; 3] = [Signal::Q, Signal::Qd, Signal::Tau];

    /// The map's key (`signals.<key>`).
    pub fn key(self) -> &'static str {
        match self {
            Self::Q => "q",
            Self::Qd => "qd",
            Self::Tau => "tau",
        }
    }
}

/// One signal's lists as the map gives them (before `[joints]` fills in).
#[derive(Clone, Debug, Default)]
struct GivenLists {
    sign: Option<Vec<f64>>,
    scale: Option<Vec<f64>>,
    offset: Option<Vec<f64>>,
}

/// A signal's effective per-joint transform: `x = sign · scale · unit(raw) + offset`.
#[derive(Clone, Debug, PartialEq)]
pub struct SignalTransform {
    /// ±1 per joint.
    pub sign: Vec<f64>,
    /// Per joint.
    pub scale: Vec<f64>,
    /// Per joint, in the converted unit.
    pub offset: Vec<f64>,
}

/// A validated map. Per-joint lists are checked against the arm with [`ImportMap::check_joints`].
#[derive(Clone, Debug)]
pub struct ImportMap {
    /// The robot name for the recording.
    pub robot: Option<String>,
    /// The chain's base link.
    pub base: Option<String>,
    /// The chain's tip link.
    pub tip: Option<String>,
    /// The delimiter byte.
    pub delimiter: u8,
    /// Whether the first row is a header.
    pub header: bool,
    /// The time base.
    pub time: TimeSource,
    /// rad per unit of the position columns.
    pub q_unit: f64,
    /// rad/s per unit of the velocity columns.
    pub qd_unit: f64,
    /// Position columns.
    pub q: Vec<ColumnRef>,
    /// Velocity columns.
    pub qd: Vec<ColumnRef>,
    /// Torque columns.
    pub tau: Vec<ColumnRef>,
    /// Position command columns.
    pub q_cmd: Option<Vec<ColumnRef>>,
    /// Velocity command columns.
    pub qd_cmd: Option<Vec<ColumnRef>>,
    /// Feed-forward torque columns.
    pub tau_ff: Option<Vec<ColumnRef>>,
    /// The 0/1 contact label column.
    pub contact: Option<ColumnRef>,
    joints_sign: Option<Vec<f64>>,
    joints_scale: Option<Vec<f64>>,
    given: [GivenLists; 3],
    /// Constant command gains.
    pub gains: Option<GainsSection>,
    /// Per signal (q, q̇, τ), filled in by [`ImportMap::check_joints`].
    transforms: Option<[SignalTransform; 3]>,
}

fn map_error(path: &Path, field: &str, message: impl std::fmt::Display) -> anyhow::Error {
    usage(anyhow!("{}: `{field}`: {message}", path.display()))
}

fn signal_lists(s: Option<SignalSection>) -> GivenLists {
    let s = s.unwrap_or_default();
    GivenLists {
        sign: s.sign,
        scale: s.scale,
        offset: s.offset,
    }
}

impl ImportMap {
    /// Reads and validates a map file (everything but the per-joint list lengths).
    ///
    /// # Errors
    /// A usage error naming the file and the field.
    pub fn read(path: &Path) -> anyhow::Result<Self> {
        let text = copre_robot::input::read_text(path, "import map").map_err(usage)?;
        let m: MapFile = toml::from_str(&text)
            .map_err(|e| usage(anyhow!("{}: not a valid import map: {e}", path.display())))?;
        let csv = m.csv.unwrap_or(CsvSection {
            delimiter: default_delimiter(),
            header: true,
        });
        let delimiter = match csv.delimiter.as_str() {
            "\\t" | "\t" | "tab" => b'\t',
            d if d.len() == 1 && d.is_ascii() => d.as_bytes()[0],
            d => {
                return Err(map_error(
                    path,
                    "csv.delimiter",
                    format!("`{d}` is not one ASCII character"),
                ));
            }
        };
        let time = match (m.time.column, m.time.rate_hz) {
            (Some(column), None) => {
                let unit = m.time.unit.as_deref().unwrap_or("s");
                let secs_per_unit = match unit {
                    "s" => 1.0,
                    "ms" => 1e-3,
                    "us" => 1e-6,
                    "ns" => 1e-9,
                    u => {
                        return Err(map_error(
                            path,
                            "time.unit",
                            format!("`{u}`: expected s, ms, us or ns"),
                        ));
                    }
                };
                TimeSource::Column {
                    column,
                    secs_per_unit,
                }
            }
            (None, Some(hz)) if (RATE_HZ_RANGE.0..=RATE_HZ_RANGE.1).contains(&hz) => {
                TimeSource::Rate { hz }
            }
            (None, Some(hz)) => {
                return Err(map_error(
                    path,
                    "time.rate_hz",
                    format!(
                        "{}: expected a rate from {} to {} Hz",
                        copre_robot::words::number(hz, None),
                        RATE_HZ_RANGE.0,
                        RATE_HZ_RANGE.1
                    ),
                ));
            }
            _ => {
                return Err(map_error(
                    path,
                    "time",
                    "give exactly one of `column` (with an optional `unit`) and `rate_hz`",
                ));
            }
        };
        if m.time.unit.is_some() && matches!(time, TimeSource::Rate { .. }) {
            return Err(map_error(
                path,
                "time.unit",
                "a unit is for a time column; with `rate_hz` leave it out",
            ));
        }
        let units = m.units.unwrap_or(UnitsSection {
            position: default_rad(),
            velocity: default_rad_s(),
        });
        let q_unit = match units.position.as_str() {
            "rad" => 1.0,
            "deg" => std::f64::consts::PI / 180.0,
            u => {
                return Err(map_error(
                    path,
                    "units.position",
                    format!("`{u}`: expected rad or deg"),
                ));
            }
        };
        let qd_unit = match units.velocity.as_str() {
            "rad/s" => 1.0,
            "deg/s" => std::f64::consts::PI / 180.0,
            u => {
                return Err(map_error(
                    path,
                    "units.velocity",
                    format!("`{u}`: expected rad/s or deg/s"),
                ));
            }
        };
        let joints = m.joints.unwrap_or_default();
        let signals = m.signals.unwrap_or_default();
        Ok(Self {
            robot: m.robot,
            base: m.base,
            tip: m.tip,
            delimiter,
            header: csv.header,
            time,
            q_unit,
            qd_unit,
            q: m.columns.q,
            qd: m.columns.qd,
            tau: m.columns.tau,
            q_cmd: m.columns.q_cmd,
            qd_cmd: m.columns.qd_cmd,
            tau_ff: m.columns.tau_ff,
            contact: m.columns.contact,
            joints_sign: joints.sign,
            joints_scale: joints.scale,
            given: [
                signal_lists(signals.q),
                signal_lists(signals.qd),
                signal_lists(signals.tau),
            ],
            gains: m.gains,
            transforms: None,
        })
    }

    /// Checks every per-joint list against the arm's joint count and value ranges, and settles
    /// each signal's transform (see the module docs).
    ///
    /// # Errors
    /// A usage error naming the file, the field, the joint and the value.
    pub fn check_joints(&mut self, path: &Path, n: usize) -> anyhow::Result<()> {
        let mut lists: Vec<(String, Option<usize>)> = vec![
            ("columns.q".into(), Some(self.q.len())),
            ("columns.qd".into(), Some(self.qd.len())),
            ("columns.tau".into(), Some(self.tau.len())),
            ("columns.q_cmd".into(), self.q_cmd.as_ref().map(Vec::len)),
            ("columns.qd_cmd".into(), self.qd_cmd.as_ref().map(Vec::len)),
            ("columns.tau_ff".into(), self.tau_ff.as_ref().map(Vec::len)),
            (
                "joints.sign".into(),
                self.joints_sign.as_ref().map(Vec::len),
            ),
            (
                "joints.scale".into(),
                self.joints_scale.as_ref().map(Vec::len),
            ),
            ("gains.kp".into(), self.gains.as_ref().map(|g| g.kp.len())),
            ("gains.kd".into(), self.gains.as_ref().map(|g| g.kd.len())),
        ];
        for (s, g) in Signal::ALL.iter().zip(&self.given) {
            for (what, v) in [
                ("sign", &g.sign),
                ("scale", &g.scale),
                ("offset", &g.offset),
            ] {
                lists.push((
                    format!("signals.{}.{what}", s.key()),
                    v.as_ref().map(Vec::len),
                ));
            }
        }
        for (field, len) in lists {
            if let Some(len) = len
                && len != n
            {
                return Err(map_error(
                    path,
                    &field,
                    format!("has {len} entries; the arm has {n} joints"),
                ));
            }
        }
        let check_sign = |field: &str, v: &Option<Vec<f64>>| -> anyhow::Result<()> {
            if let Some((j, bad)) = v
                .iter()
                .flatten()
                .enumerate()
                .find(|(_, x)| **x != 1.0 && **x != -1.0)
            {
                return Err(map_error(
                    path,
                    field,
                    format!("joint {}: {bad}: expected 1 or -1", j + 1),
                ));
            }
            Ok(())
        };
        let check_scale = |field: &str, v: &Option<Vec<f64>>| -> anyhow::Result<()> {
            if let Some((j, bad)) = v
                .iter()
                .flatten()
                .enumerate()
                .find(|(_, x)| !(x.is_finite() && **x > 0.0))
            {
                // A negative scale would flip the signal behind `sign`'s back (and past the
                // check that `[joints]` and `[signals]` signs agree).
                return Err(map_error(
                    path,
                    field,
                    format!(
                        "joint {}: {}: expected a finite positive number (a sign goes in `sign`)",
                        j + 1,
                        copre_robot::words::number(*bad, None)
                    ),
                ));
            }
            Ok(())
        };
        check_sign("joints.sign", &self.joints_sign)?;
        check_scale("joints.scale", &self.joints_scale)?;
        let mut out = Vec::new();
        for (s, g) in Signal::ALL.iter().zip(&self.given) {
            let key = s.key();
            check_sign(&format!("signals.{key}.sign"), &g.sign)?;
            check_scale(&format!("signals.{key}.scale"), &g.scale)?;
            if let Some((j, bad)) = g
                .offset
                .iter()
                .flatten()
                .enumerate()
                .find(|(_, x)| !x.is_finite())
            {
                return Err(map_error(
                    path,
                    &format!("signals.{key}.offset"),
                    format!("joint {}: {bad}: expected a finite number", j + 1),
                ));
            }
            for (what, own, joints) in [
                ("sign", &g.sign, &self.joints_sign),
                ("scale", &g.scale, &self.joints_scale),
            ] {
                if let (Some(own), Some(joints)) = (own, joints)
                    && let Some(j) = (0..n).find(|&j| own[j] != joints[j])
                {
                    return Err(map_error(
                        path,
                        &format!("signals.{key}.{what}"),
                        format!(
                            "joint {}: {} here but {} in `joints.{what}`; a signal's {what} is \
                             given once: remove `joints.{what}` and give every signal its own \
                             `{what}` list",
                            j + 1,
                            own[j],
                            joints[j]
                        ),
                    ));
                }
            }
            let pick = |own: &Option<Vec<f64>>, joints: &Option<Vec<f64>>, default: f64| {
                own.clone()
                    .or_else(|| joints.clone())
                    .unwrap_or_else(|| vec![default; n])
            };
            out.push(SignalTransform {
                sign: pick(&g.sign, &self.joints_sign, 1.0),
                scale: pick(&g.scale, &self.joints_scale, 1.0),
                offset: g.offset.clone().unwrap_or_else(|| vec![0.0; n]),
            });
        }
        if let Some(g) = &self.gains {
            for (field, v) in [("gains.kp", &g.kp), ("gains.kd", &g.kd)] {
                if let Some((j, bad)) = v
                    .iter()
                    .enumerate()
                    .find(|(_, x)| !x.is_finite() || **x < 0.0)
                {
                    return Err(map_error(
                        path,
                        field,
                        format!("joint {}: {bad}: expected a finite gain ≥ 0", j + 1),
                    ));
                }
            }
        }
        let [q, qd, tau]: [SignalTransform; 3] = out
            .try_into()
            .map_err(|_| anyhow!("three signals expected"))?;
        self.transforms = Some([q, qd, tau]);
        Ok(())
    }

    /// The effective transform of `signal` (identity before [`ImportMap::check_joints`]).
    pub fn transform(&self, signal: Signal, n: usize) -> SignalTransform {
        match &self.transforms {
            Some(t) => t[signal as usize].clone(),
            None => SignalTransform {
                sign: vec![1.0; n],
                scale: vec![1.0; n],
                offset: vec![0.0; n],
            },
        }
    }

    /// The unit factor of `signal`'s columns (rad or rad/s per unit; 1 for torques).
    pub fn unit(&self, signal: Signal) -> f64 {
        match signal {
            Signal::Q => self.q_unit,
            Signal::Qd => self.qd_unit,
            Signal::Tau => 1.0,
        }
    }

    /// Whether `[joints]` gives a `sign` or `scale` list.
    pub fn has_joint_lists(&self) -> bool {
        self.joints_sign.is_some() || self.joints_scale.is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    const BASE: &str = "[time]\nrate_hz = 100\n[columns]\nq = [0, 1]\nqd = [2, 3]\ntau = [4, 5]\n";

    #[test]
    fn map_errors_name_the_field() {
        let dir = tempfile::tempdir().unwrap();
        let ok = write(dir.path(), "ok.toml", BASE);
        let mut m = ImportMap::read(&ok).unwrap();
        assert_eq!(m.time, TimeSource::Rate { hz: 100.0 });
        let e = m.check_joints(&ok, 6).unwrap_err().to_string();
        assert!(
            e.contains("`columns.q`") && e.contains("2 entries; the arm has 6"),
            "{e}"
        );
        let both = write(
            dir.path(),
            "both.toml",
            &BASE.replace("rate_hz = 100", "rate_hz = 100\ncolumn = \"t\""),
        );
        let e = ImportMap::read(&both).unwrap_err().to_string();
        assert!(e.contains("both.toml") && e.contains("`time`"), "{e}");
        let deg = write(
            dir.path(),
            "u.toml",
            &format!("{BASE}[units]\nposition = \"grad\"\n"),
        );
        let e = ImportMap::read(&deg).unwrap_err().to_string();
        assert!(
            e.contains("`units.position`") && e.contains("rad or deg"),
            "{e}"
        );
        let typo = write(
            dir.path(),
            "t.toml",
            &format!("{BASE}[joints]\nsigns = [1]\n"),
        );
        let e = ImportMap::read(&typo).unwrap_err().to_string();
        assert!(e.contains("t.toml") && e.contains("signs"), "{e}");
    }

    /// Outside hostile pass (P18): a negative scale flipped a signal past the sign checks.
    #[test]
    fn a_negative_scale_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let p = write(
            dir.path(),
            "n.toml",
            &format!("{BASE}[signals.tau]\nscale = [1, -2]\n"),
        );
        let mut m = ImportMap::read(&p).unwrap();
        let e = m.check_joints(&p, 2).unwrap_err().to_string();
        assert!(
            e.contains("`signals.tau.scale`")
                && e.contains("joint 2: -2")
                && e.contains("a sign goes in `sign`"),
            "{e}"
        );
    }

    /// `[signals.tau]` overrides nothing silently: it fills the torque's transform, `[joints]`
    /// the rest, and a list given in both places must agree.
    #[test]
    fn signal_tables_and_joint_lists() {
        let dir = tempfile::tempdir().unwrap();
        let p = write(
            dir.path(),
            "s.toml",
            &format!(
                "{BASE}[joints]\nsign = [1, -1]\n[signals.tau]\nscale = [2, 0.5]\n\
                 offset = [0.1, -0.2]\n[signals.q]\noffset = [0.01, 0]\n"
            ),
        );
        let mut m = ImportMap::read(&p).unwrap();
        m.check_joints(&p, 2).unwrap();
        let tau = m.transform(Signal::Tau, 2);
        assert_eq!(tau.sign, vec![1.0, -1.0]);
        assert_eq!(tau.scale, vec![2.0, 0.5]);
        assert_eq!(tau.offset, vec![0.1, -0.2]);
        let q = m.transform(Signal::Q, 2);
        assert_eq!(
            (q.sign, q.scale, q.offset),
            (vec![1.0, -1.0], vec![1.0; 2], vec![0.01, 0.0])
        );

        let clash = write(
            dir.path(),
            "c.toml",
            &format!("{BASE}[joints]\nsign = [1, -1]\n[signals.tau]\nsign = [1, 1]\n"),
        );
        let mut m = ImportMap::read(&clash).unwrap();
        let e = m.check_joints(&clash, 2).unwrap_err().to_string();
        assert!(
            e.contains("c.toml")
                && e.contains("`signals.tau.sign`")
                && e.contains("joint 2")
                && e.contains("`joints.sign`"),
            "{e}"
        );
        // The same list in both places, agreeing, is accepted.
        let same = write(
            dir.path(),
            "same.toml",
            &format!("{BASE}[joints]\nsign = [1, -1]\n[signals.tau]\nsign = [1, -1]\n"),
        );
        let mut m = ImportMap::read(&same).unwrap();
        m.check_joints(&same, 2).unwrap();
    }

    /// Issue 15: a sign of 0.5 was read as +1 (its signum); a rate of 1e300 or 1e-300 Hz was
    /// accepted and gave every sample the same nanosecond, or periods past any clock.
    #[test]
    fn fractional_sign_and_absurd_rates_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        for (field, text) in [
            ("joints.sign", "[joints]\nsign = [1, 0.5]\n"),
            ("signals.qd.sign", "[signals.qd]\nsign = [-1, 2]\n"),
        ] {
            let p = write(dir.path(), "s.toml", &format!("{BASE}{text}"));
            let mut m = ImportMap::read(&p).unwrap();
            let e = m.check_joints(&p, 2).unwrap_err().to_string();
            assert!(
                e.contains(&format!("`{field}`")) && e.contains("joint 2") && e.contains("1 or -1"),
                "{e}"
            );
        }
        // `-0.0` was shown as `-0e0`.
        for (rate, shown) in [
            ("1e300", "1e300:"),
            ("1e-300", "1e-300:"),
            ("0", "0:"),
            ("-0.0", " 0:"),
            ("-5", "-5:"),
            ("nan", "NaN:"),
        ] {
            let p = write(
                dir.path(),
                "r.toml",
                &BASE.replace("rate_hz = 100", &format!("rate_hz = {rate}")),
            );
            let e = ImportMap::read(&p).unwrap_err().to_string();
            assert!(
                e.contains("r.toml")
                    && e.contains("`time.rate_hz`")
                    && e.contains(shown)
                    && e.contains("expected a rate"),
                "{rate}: {e}"
            );
        }
    }
}
