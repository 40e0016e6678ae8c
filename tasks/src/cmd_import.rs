//! `copre import csv`: any arm's CSV logs as a copre recording, described by a map file (TOML).
//!
//! The map names the columns of q, q̇, τ and the optional commands (q_cmd, q̇_cmd, τ_ff), the
//! time column or a fixed rate, the units, a sign and scale per joint, the delimiter and header,
//! and an optional contact-label column, which is kept as ground truth on
//! `/ground_truth/contact_label` (the channel the simulator writes), so label-based metrics work
//! on imported logs. See README.md "Importing logs of any arm" and `examples/import/`.
//!
//! Conversions, per joint j and signal x: `x = sign_j · scale_j · unit(raw)`, `unit` being
//! deg → rad (positions) or deg/s → rad/s (velocities); torques are N·m. Times are shifted so
//! that the first row is at 0 s. Every bad value is an error naming the file, the row (1-based
//! line of the file) and the column (exit 2); the output is written atomically, so a failed
//! import leaves nothing (and an earlier file of that name untouched).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context as _, anyhow};
use clap::{Args, Subcommand};
use copre_robot::Chain;
use copre_robot::recording::{RecordingMeta, RecordingWriter};
use copre_robot::{JointCommand, JointState};
use serde::Deserialize;

use crate::usage;

/// Subcommands of `copre import`.
#[derive(Debug, Subcommand)]
pub enum ImportCommand {
    /// Import CSV logs of any URDF arm through a column map.
    Csv(CsvArgs),
}

/// Arguments of `copre import csv`.
#[derive(Debug, Args)]
pub struct CsvArgs {
    /// The column map (TOML; see examples/import/arm_map.toml).
    #[arg(long)]
    pub map: PathBuf,
    /// The arm's URDF (its joints, in chain order, are the recording's).
    #[arg(long)]
    pub urdf: PathBuf,
    /// The CSV files, concatenated in the order given.
    #[arg(required = true, num_args = 1..)]
    pub inputs: Vec<PathBuf>,
    /// The recording to write.
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs a `copre import` subcommand.
pub fn run(cmd: ImportCommand) -> anyhow::Result<ExitCode> {
    match cmd {
        ImportCommand::Csv(a) => import_csv(&a),
    }
}

/// A column: its header name, or its zero-based index.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(untagged)]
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

/// `[joints]`: per-joint sign and scale.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct JointsSection {
    sign: Option<Vec<f64>>,
    scale: Option<Vec<f64>>,
}

/// `[gains]`: constant command gains, if known.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct GainsSection {
    kp: Vec<f64>,
    kd: Vec<f64>,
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
    gains: Option<GainsSection>,
}

/// How a time column is read.
#[derive(Clone, Debug, PartialEq)]
enum TimeSource {
    Column {
        column: ColumnRef,
        secs_per_unit: f64,
    },
    Rate {
        hz: f64,
    },
}

/// A validated map.
#[derive(Clone, Debug)]
struct ImportMap {
    robot: Option<String>,
    base: Option<String>,
    tip: Option<String>,
    delimiter: u8,
    header: bool,
    time: TimeSource,
    q_scale: f64,
    qd_scale: f64,
    q: Vec<ColumnRef>,
    qd: Vec<ColumnRef>,
    tau: Vec<ColumnRef>,
    q_cmd: Option<Vec<ColumnRef>>,
    qd_cmd: Option<Vec<ColumnRef>>,
    tau_ff: Option<Vec<ColumnRef>>,
    contact: Option<ColumnRef>,
    sign: Option<Vec<f64>>,
    scale: Option<Vec<f64>>,
    gains: Option<GainsSection>,
}

fn map_error(path: &Path, field: &str, message: impl std::fmt::Display) -> anyhow::Error {
    usage(anyhow!("{}: `{field}`: {message}", path.display()))
}

impl ImportMap {
    fn read(path: &Path) -> anyhow::Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("reading the map {}", path.display()))
            .map_err(usage)?;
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
                    format!("{d:?} is not one ASCII character"),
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
                            format!("{u:?}: expected s, ms, us or ns"),
                        ));
                    }
                };
                TimeSource::Column {
                    column,
                    secs_per_unit,
                }
            }
            (None, Some(hz)) if hz.is_finite() && hz > 0.0 => TimeSource::Rate { hz },
            (None, Some(hz)) => {
                return Err(map_error(
                    path,
                    "time.rate_hz",
                    format!("{hz} is not a positive rate"),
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
        let units = m.units.unwrap_or(UnitsSection {
            position: default_rad(),
            velocity: default_rad_s(),
        });
        let q_scale = match units.position.as_str() {
            "rad" => 1.0,
            "deg" => std::f64::consts::PI / 180.0,
            u => {
                return Err(map_error(
                    path,
                    "units.position",
                    format!("{u:?}: expected rad or deg"),
                ));
            }
        };
        let qd_scale = match units.velocity.as_str() {
            "rad/s" => 1.0,
            "deg/s" => std::f64::consts::PI / 180.0,
            u => {
                return Err(map_error(
                    path,
                    "units.velocity",
                    format!("{u:?}: expected rad/s or deg/s"),
                ));
            }
        };
        let joints = m.joints.unwrap_or_default();
        Ok(Self {
            robot: m.robot,
            base: m.base,
            tip: m.tip,
            delimiter,
            header: csv.header,
            time,
            q_scale,
            qd_scale,
            q: m.columns.q,
            qd: m.columns.qd,
            tau: m.columns.tau,
            q_cmd: m.columns.q_cmd,
            qd_cmd: m.columns.qd_cmd,
            tau_ff: m.columns.tau_ff,
            contact: m.columns.contact,
            sign: joints.sign,
            scale: joints.scale,
            gains: m.gains,
        })
    }

    /// Checks every per-joint list against the arm's joint count.
    fn check_joints(&self, path: &Path, n: usize) -> anyhow::Result<()> {
        let lists: [(&str, Option<usize>); 6] = [
            ("columns.q", Some(self.q.len())),
            ("columns.qd", Some(self.qd.len())),
            ("columns.tau", Some(self.tau.len())),
            ("columns.q_cmd", self.q_cmd.as_ref().map(Vec::len)),
            ("columns.qd_cmd", self.qd_cmd.as_ref().map(Vec::len)),
            ("columns.tau_ff", self.tau_ff.as_ref().map(Vec::len)),
        ];
        let more: [(&str, Option<usize>); 4] = [
            ("joints.sign", self.sign.as_ref().map(Vec::len)),
            ("joints.scale", self.scale.as_ref().map(Vec::len)),
            ("gains.kp", self.gains.as_ref().map(|g| g.kp.len())),
            ("gains.kd", self.gains.as_ref().map(|g| g.kd.len())),
        ];
        for (field, len) in lists.into_iter().chain(more) {
            if let Some(len) = len
                && len != n
            {
                return Err(map_error(
                    path,
                    field,
                    format!("has {len} entries; the arm has {n} joints"),
                ));
            }
        }
        for (field, v) in [("joints.sign", &self.sign), ("joints.scale", &self.scale)] {
            if let Some(bad) = v.iter().flatten().find(|x| !x.is_finite() || **x == 0.0) {
                return Err(map_error(
                    path,
                    field,
                    format!("{bad} is not a finite non-zero number"),
                ));
            }
        }
        if let Some(g) = &self.gains
            && let Some(bad) =
                g.kp.iter()
                    .chain(&g.kd)
                    .find(|x| !x.is_finite() || **x < 0.0)
        {
            return Err(map_error(
                path,
                "gains",
                format!("{bad} is not a finite gain ≥ 0"),
            ));
        }
        Ok(())
    }

    fn joint_factor(&self, j: usize) -> f64 {
        self.sign.as_ref().map_or(1.0, |s| s[j].signum())
            * self.scale.as_ref().map_or(1.0, |s| s[j])
    }
}

/// The column indices of one file's header.
struct Resolved {
    time: Option<usize>,
    q: Vec<usize>,
    qd: Vec<usize>,
    tau: Vec<usize>,
    q_cmd: Option<Vec<usize>>,
    qd_cmd: Option<Vec<usize>>,
    tau_ff: Option<Vec<usize>>,
    contact: Option<usize>,
}

fn resolve(
    file: &Path,
    header: Option<&csv::StringRecord>,
    c: &ColumnRef,
) -> anyhow::Result<usize> {
    match (c, header) {
        (ColumnRef::Index(i), _) => Ok(*i),
        (ColumnRef::Name(n), Some(h)) => h.iter().position(|x| x.trim() == n).ok_or_else(|| {
            usage(anyhow!(
                "{}: row 1: no column named `{n}` (columns: {})",
                file.display(),
                h.iter().collect::<Vec<_>>().join(", ")
            ))
        }),
        (ColumnRef::Name(n), None) => Err(usage(anyhow!(
            "{}: column `{n}` is named but the map says the file has no header; use indices",
            file.display()
        ))),
    }
}

fn resolve_all(
    file: &Path,
    header: Option<&csv::StringRecord>,
    m: &ImportMap,
) -> anyhow::Result<Resolved> {
    let list = |v: &[ColumnRef]| -> anyhow::Result<Vec<usize>> {
        v.iter().map(|c| resolve(file, header, c)).collect()
    };
    let opt = |v: &Option<Vec<ColumnRef>>| -> anyhow::Result<Option<Vec<usize>>> {
        v.as_deref().map(list).transpose()
    };
    Ok(Resolved {
        time: match &m.time {
            TimeSource::Column { column, .. } => Some(resolve(file, header, column)?),
            TimeSource::Rate { .. } => None,
        },
        q: list(&m.q)?,
        qd: list(&m.qd)?,
        tau: list(&m.tau)?,
        q_cmd: opt(&m.q_cmd)?,
        qd_cmd: opt(&m.qd_cmd)?,
        tau_ff: opt(&m.tau_ff)?,
        contact: m
            .contact
            .as_ref()
            .map(|c| resolve(file, header, c))
            .transpose()?,
    })
}

/// One imported row.
struct Row {
    t_secs: f64,
    state: JointState,
    command: Option<[Vec<f64>; 3]>,
    contact: Option<bool>,
}

/// Reads one cell as a finite number, naming file, row and column on failure.
fn cell(
    file: &Path,
    line: u64,
    rec: &csv::StringRecord,
    header: Option<&csv::StringRecord>,
    col: usize,
) -> anyhow::Result<f64> {
    let name = header
        .and_then(|h| h.get(col))
        .map_or_else(|| format!("#{col}"), |n| format!("`{}` (#{col})", n.trim()));
    let text = rec.get(col).ok_or_else(|| {
        usage(anyhow!(
            "{}: row {line}, column {name}: missing (the row has {} columns)",
            file.display(),
            rec.len()
        ))
    })?;
    let v: f64 = text.trim().parse().map_err(|_| {
        usage(anyhow!(
            "{}: row {line}, column {name}: {:?} is not a number",
            file.display(),
            text
        ))
    })?;
    if !v.is_finite() {
        return Err(usage(anyhow!(
            "{}: row {line}, column {name}: {text:?} is not finite",
            file.display()
        )));
    }
    Ok(v)
}

fn read_file(path: &Path, m: &ImportMap, out: &mut Vec<Row>) -> anyhow::Result<()> {
    let mut reader = csv::ReaderBuilder::new()
        .delimiter(m.delimiter)
        .has_headers(m.header)
        .flexible(true)
        .from_path(path)
        .with_context(|| format!("reading {}", path.display()))
        .map_err(usage)?;
    let header = if m.header {
        Some(
            reader
                .headers()
                .map_err(|e| usage(anyhow!("{}: row 1: {e}", path.display())))?
                .clone(),
        )
    } else {
        None
    };
    let h = header.as_ref();
    let cols = resolve_all(path, h, m)?;
    let n = cols.q.len();
    for (k, rec) in reader.records().enumerate() {
        let rec = rec.map_err(|e| usage(anyhow!("{}: {e}", path.display())))?;
        let line = rec.position().map_or(k as u64 + 1, |p| p.line());
        if rec.iter().all(|c| c.trim().is_empty()) {
            continue;
        }
        let get = |col: usize| cell(path, line, &rec, h, col);
        let t_secs = match (&m.time, cols.time) {
            (TimeSource::Column { secs_per_unit, .. }, Some(c)) => get(c)? * secs_per_unit,
            (TimeSource::Rate { hz }, _) => out.len() as f64 / hz,
            _ => unreachable!("a time column is resolved whenever the map names one"),
        };
        let joint = |cols: &[usize], unit: f64| -> anyhow::Result<Vec<f64>> {
            (0..n)
                .map(|j| Ok(get(cols[j])? * unit * m.joint_factor(j)))
                .collect()
        };
        let state = JointState {
            t_secs,
            q_rad: joint(&cols.q, m.q_scale)?,
            qd_rad_s: joint(&cols.qd, m.qd_scale)?,
            tau_nm: joint(&cols.tau, 1.0)?,
        };
        let any_cmd = cols.q_cmd.is_some() || cols.qd_cmd.is_some() || cols.tau_ff.is_some();
        let opt = |c: &Option<Vec<usize>>, unit: f64| -> anyhow::Result<Vec<f64>> {
            match c {
                Some(c) => joint(c, unit),
                None => Ok(vec![0.0; n]),
            }
        };
        // An absent q̇_cmd or τ_ff is 0 (a position-streaming logger); an absent q_cmd is the
        // measured position (the best a log without it allows: no tracking error, and the
        // position follows contact), never 0 rad.
        let command = if any_cmd {
            Some([
                match &cols.q_cmd {
                    Some(c) => joint(c, m.q_scale)?,
                    None => state.q_rad.clone(),
                },
                opt(&cols.qd_cmd, m.qd_scale)?,
                opt(&cols.tau_ff, 1.0)?,
            ])
        } else {
            None
        };
        let contact = match cols.contact {
            None => None,
            Some(c) => {
                let v = get(c)?;
                if v == 0.0 || v == 1.0 {
                    Some(v == 1.0)
                } else {
                    let name = h.and_then(|h| h.get(c)).unwrap_or("");
                    return Err(usage(anyhow!(
                        "{}: row {line}, column `{}` (#{c}): contact label {v} is not 0 or 1",
                        path.display(),
                        name.trim()
                    )));
                }
            }
        };
        out.push(Row {
            t_secs,
            state,
            command,
            contact,
        });
    }
    Ok(())
}

/// `copre import csv`.
pub fn import_csv(a: &CsvArgs) -> anyhow::Result<ExitCode> {
    let map = ImportMap::read(&a.map)?;
    let chain =
        Chain::from_urdf_file(&a.urdf, map.base.as_deref(), map.tip.as_deref()).map_err(usage)?;
    let urdf_text = std::fs::read_to_string(&a.urdf)
        .with_context(|| format!("reading {}", a.urdf.display()))
        .map_err(usage)?;
    map.check_joints(&a.map, chain.dof())?;
    let mut rows = Vec::new();
    for input in &a.inputs {
        read_file(input, &map, &mut rows)?;
    }
    if rows.len() < 2 {
        return Err(usage(anyhow!(
            "{}: {} data row(s); a recording needs at least two",
            a.inputs
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", "),
            rows.len()
        )));
    }
    let t0 = rows[0].t_secs;
    let mut dts: Vec<f64> = rows
        .windows(2)
        .map(|w| w[1].t_secs - w[0].t_secs)
        .filter(|d| *d > 0.0)
        .collect();
    dts.sort_by(f64::total_cmp);
    let period = match map.time {
        TimeSource::Rate { hz } => 1.0 / hz,
        TimeSource::Column { .. } => match dts.get(dts.len() / 2) {
            Some(&p) => p,
            None => {
                return Err(usage(anyhow!(
                    "the time column never increases; the sample period is unknown"
                )));
            }
        },
    };
    let robot = map.robot.clone().unwrap_or_else(|| {
        a.urdf
            .file_stem()
            .map_or_else(|| "imported".into(), |s| s.to_string_lossy().into_owned())
    });
    let mut extra = BTreeMap::new();
    extra.insert(
        "import_sources".to_string(),
        a.inputs
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(";"),
    );
    extra.insert("import_map".to_string(), a.map.display().to_string());
    let meta = RecordingMeta {
        robot,
        joint_names: chain.joint_names(),
        sample_period_secs: period,
        producer: format!("copre import csv {}", env!("CARGO_PKG_VERSION")),
        extra,
    };
    let mut w = RecordingWriter::create(&a.out, &meta, Some(&urdf_text)).map_err(usage)?;
    let mut labels = 0usize;
    for (i, row) in rows.iter().enumerate() {
        let t = row.t_secs - t0;
        if t < 0.0 {
            return Err(usage(anyhow!(
                "row {} of the input goes {:.6} s back before the first row's time",
                i + 1,
                -t
            )));
        }
        if let Some([q, qd, tau]) = &row.command {
            match &map.gains {
                Some(g) => w.write_command(
                    t,
                    &JointCommand {
                        q_rad: q.clone(),
                        qd_rad_s: qd.clone(),
                        tau_ff_nm: tau.clone(),
                        kp: g.kp.clone(),
                        kd: g.kd.clone(),
                    },
                )?,
                None => w.write_command_without_gains(t, q, qd, tau)?,
            }
        }
        w.write_state(&JointState {
            t_secs: t,
            ..row.state.clone()
        })?;
        if let Some(c) = row.contact {
            w.write_contact_label(t, c)?;
            labels += usize::from(c);
        }
    }
    w.finish()
        .with_context(|| format!("writing {}", a.out.display()))?;
    println!(
        "imported {} rows of {} joints ({} file(s), period {:.6} s{}) into {}",
        rows.len(),
        chain.dof(),
        a.inputs.len(),
        period,
        if map.contact.is_some() {
            format!(", {labels} rows labelled in contact")
        } else {
            String::new()
        },
        a.out.display()
    );
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn map_errors_name_the_field() {
        let dir = tempfile::tempdir().unwrap();
        let base = "[time]\nrate_hz = 100\n[columns]\nq = [0]\nqd = [1]\ntau = [2]\n";
        let ok = write(dir.path(), "ok.toml", base);
        let m = ImportMap::read(&ok).unwrap();
        assert_eq!(m.time, TimeSource::Rate { hz: 100.0 });
        let e = m.check_joints(&ok, 6).unwrap_err().to_string();
        assert!(
            e.contains("`columns.q`") && e.contains("1 entries; the arm has 6"),
            "{e}"
        );
        let both = write(
            dir.path(),
            "both.toml",
            &base.replace("rate_hz = 100", "rate_hz = 100\ncolumn = \"t\""),
        );
        let e = ImportMap::read(&both).unwrap_err().to_string();
        assert!(e.contains("both.toml") && e.contains("`time`"), "{e}");
        let deg = write(
            dir.path(),
            "u.toml",
            &format!("{base}[units]\nposition = \"grad\"\n"),
        );
        let e = ImportMap::read(&deg).unwrap_err().to_string();
        assert!(
            e.contains("`units.position`") && e.contains("rad or deg"),
            "{e}"
        );
        let typo = write(
            dir.path(),
            "t.toml",
            &format!("{base}[joints]\nsigns = [1]\n"),
        );
        let e = ImportMap::read(&typo).unwrap_err().to_string();
        assert!(e.contains("t.toml") && e.contains("signs"), "{e}");
    }
}
