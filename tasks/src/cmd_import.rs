//! `copre import csv`: any arm's CSV logs as a copre recording, described by a map file (TOML,
//! [`crate::import_map`]), and `--check`: the mapped torques fitted against the URDF's own
//! dynamics ([`crate::model_check`]).
//!
//! The map names the columns of q, q̇, τ and the optional commands (q_cmd, q̇_cmd, τ_ff), the
//! time column or a fixed rate, the units, each signal's sign, scale and offset per joint, the
//! delimiter and header, and an optional contact-label column, which is kept as ground truth on
//! `/ground_truth/contact_label` (the channel the simulator writes), so label-based metrics work
//! on imported logs. See README.md "Importing logs of any arm" and `examples/import/`.
//!
//! Times are shifted so that the first row is at 0 s; they must increase strictly (at the
//! recording's nanosecond resolution) within a file and from one file to the next (files are
//! concatenated in the order given). Every row has as many cells as the header (or, without a
//! header, as the first row). Every bad value is an error naming the file, the file's own line
//! number, the column, the value and what was expected (exit 2); the output is written
//! atomically, so a failed import leaves nothing (and an earlier file of that name untouched).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context as _, anyhow};
use clap::{Args, Subcommand};
use copre_robot::recording::{RecordingMeta, RecordingWriter};
use copre_robot::{Chain, ChainOptions};
use copre_robot::{JointCommand, JointState};

use crate::import_map::{ColumnRef, ImportMap, Signal, TimeSource};
use crate::usage;

/// Longest time a log may span after its first row, s (about 31 years): anything longer is a
/// wrong time unit, and would not fit the recording's nanosecond stamps.
const MAX_SPAN_SECS: f64 = 1e9;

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
    /// The recording to write (optional with `--check`).
    #[arg(long, required_unless_present = "check")]
    pub out: Option<PathBuf>,
    /// Check the map against the robot model instead of (or, with `--out`, before) importing:
    /// on the slow, contact-free stretches, fit each joint's mapped torque against the URDF's
    /// gravity torque with viscous and Coulomb friction and an offset, and print per joint the
    /// sign, scale and offset that explain it, the fit's R², and the `[signals.*]` lines to put
    /// in the map. Exits with 1 when the fit contradicts the map (nothing is written then).
    #[arg(long)]
    pub check: bool,
    /// With `--check`: also fit an unmodelled load at the tool (mass and centre of mass), with
    /// the map's torque gains.
    #[arg(long, requires = "check")]
    pub load: bool,
    /// With `--load`: write the URDF with the fitted load fixed to the tip link (import with it
    /// to put the load into the recordings' model).
    #[arg(long, requires = "load")]
    pub write_urdf: Option<PathBuf>,
    /// Accept a URDF whose inertials or limits are not physical (zero or negative masses,
    /// inertia outside the triangle inequality, infinite limits), on purpose.
    #[arg(long)]
    pub allow_nonphysical: bool,
}

/// Runs a `copre import` subcommand.
pub fn run(cmd: ImportCommand) -> anyhow::Result<ExitCode> {
    match cmd {
        ImportCommand::Csv(a) => import_csv(&a),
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
        (ColumnRef::Name(n), Some(h)) => {
            let matches: Vec<usize> = (0..h.len()).filter(|&i| h[i].trim() == n).collect();
            match matches[..] {
                [i] => Ok(i),
                [] => Err(usage(no_such_column(file, h, n))),
                _ => Err(usage(anyhow!(
                    "{}, line 1: {} columns are named `{n}` (columns {}); the map cannot tell \
                     them apart: rename one, or name it by its zero-based index",
                    file.display(),
                    matches.len(),
                    matches
                        .iter()
                        .map(usize::to_string)
                        .collect::<Vec<_>>()
                        .join(", ")
                ))),
            }
        }
        (ColumnRef::Name(n), None) => Err(usage(anyhow!(
            "{}: column `{n}` is named but the map says the file has no header; use indices",
            file.display()
        ))),
    }
}

/// Why the header has no column `n`: an empty file, a header of one cell (a delimiter other
/// than the map's), or a name that is not there.
fn no_such_column(file: &Path, h: &csv::StringRecord, n: &str) -> anyhow::Error {
    let cells: Vec<&str> = h.iter().collect();
    if cells.iter().all(|c| c.trim().is_empty()) {
        return anyhow!("{}: the file is empty (no header line)", file.display());
    }
    if let [one] = cells[..]
        && let Some(d) = [';', '\t', ',', '|', ' ']
            .into_iter()
            .find(|d| one.contains(*d) && one.split(*d).any(|c| c.trim() == n))
    {
        return anyhow!(
            "{}, line 1: the header is one column `{one}`; its names are separated by {:?}: is \
             `csv.delimiter` in the map right?",
            file.display(),
            d.to_string()
        );
    }
    anyhow!(
        "{}, line 1: no column named `{n}` (columns: {})",
        file.display(),
        cells.join(", ")
    )
}

/// Refuses a column that two signals (or two joints, or the time and a signal) read.
fn check_distinct_columns(file: &Path, r: &Resolved) -> anyhow::Result<()> {
    let mut uses: Vec<(usize, String)> = Vec::new();
    if let Some(t) = r.time {
        uses.push((t, "time".to_owned()));
    }
    for (key, cols) in [
        ("q", Some(&r.q)),
        ("qd", Some(&r.qd)),
        ("tau", Some(&r.tau)),
        ("q_cmd", r.q_cmd.as_ref()),
        ("qd_cmd", r.qd_cmd.as_ref()),
        ("tau_ff", r.tau_ff.as_ref()),
    ] {
        for (j, &c) in cols.into_iter().flatten().enumerate() {
            uses.push((c, format!("{key} of joint {}", j + 1)));
        }
    }
    if let Some(c) = r.contact {
        uses.push((c, "contact".to_owned()));
    }
    uses.sort_by_key(|(c, _)| *c);
    for w in uses.windows(2) {
        if w[0].0 == w[1].0 {
            return Err(usage(anyhow!(
                "{}: the column at index {} (zero-based) is mapped twice, as {} and as {}; each \
                 signal reads its own column",
                file.display(),
                w[0].0,
                w[0].1,
                w[1].1
            )));
        }
    }
    Ok(())
}

fn resolve_all(
    file: &Path,
    header: Option<&csv::StringRecord>,
    m: &ImportMap,
) -> anyhow::Result<Resolved> {
    let r = resolve_columns(file, header, m)?;
    check_distinct_columns(file, &r)?;
    Ok(r)
}

fn resolve_columns(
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
pub(crate) struct Row {
    /// Time, s, as read (not yet shifted to start at 0).
    pub t_secs: f64,
    /// The mapped state (its `t_secs` is `t_secs`).
    pub state: JointState,
    command: Option<[Vec<f64>; 3]>,
    /// The contact label, if the map names one.
    pub contact: Option<bool>,
}

/// Where the previous row came from, for the time checks.
struct Previous {
    file: PathBuf,
    line: u64,
    t_secs: f64,
}

/// A column's name for messages: `` `q2` (#2) `` or `#2`.
fn column_name(header: Option<&csv::StringRecord>, col: usize) -> String {
    header
        .and_then(|h| h.get(col))
        .map_or_else(|| format!("#{col}"), |n| format!("`{}` (#{col})", n.trim()))
}

/// Reads one cell as a finite number, naming file, line and column on failure.
fn cell(
    file: &Path,
    line: u64,
    rec: &csv::StringRecord,
    header: Option<&csv::StringRecord>,
    col: usize,
) -> anyhow::Result<f64> {
    let name = column_name(header, col);
    let text = rec.get(col).ok_or_else(|| {
        usage(anyhow!(
            "{}, line {line}, column {name}: missing (the row has {} cells)",
            file.display(),
            rec.len()
        ))
    })?;
    let v: f64 = text.trim().parse().map_err(|_| {
        usage(anyhow!(
            "{}, line {line}, column {name}: `{text}`: expected a number",
            file.display(),
        ))
    })?;
    if !v.is_finite() {
        return Err(usage(anyhow!(
            "{}, line {line}, column {name}: `{text}`: expected a finite number",
            file.display()
        )));
    }
    Ok(v)
}

/// The longest line of a CSV log copre reads, bytes: a row of 16 joints' signals and commands
/// in full precision is about 2 kB.
const MAX_CSV_LINE_BYTES: u64 = 1 << 20;

/// Reads `path`'s rows (`n` joints) into `out`. `prev` is the last row read before, perhaps of
/// an earlier file: times must go on increasing from it.
fn read_file(
    path: &Path,
    m: &ImportMap,
    n: usize,
    out: &mut Vec<Row>,
    prev: &mut Option<Previous>,
) -> anyhow::Result<()> {
    // Bounded as a recording is (a CSV of hours of a 7-joint arm at 500 Hz is a few GB), and
    // by its line length: a device or a binary file is not read into memory as one row.
    let file = copre_robot::input::open_text_stream(
        path,
        copre_robot::input::MAX_RECORDING_BYTES,
        MAX_CSV_LINE_BYTES,
        "CSV log",
    )
    .map_err(|e| usage(anyhow!(e)))?;
    let mut reader = csv::ReaderBuilder::new()
        .delimiter(m.delimiter)
        .has_headers(m.header)
        .flexible(true)
        .from_reader(file);
    let header = if m.header {
        Some(
            reader
                .headers()
                .map_err(|e| usage(anyhow!("{}, line 1: {e}", path.display())))?
                .clone(),
        )
    } else {
        None
    };
    let h = header.as_ref();
    let cols = resolve_all(path, h, m)?;
    let transforms = Signal::ALL.map(|s| (m.transform(s, n), m.unit(s)));
    // The number of cells every row must have: the header's, or the first row's.
    let mut width: Option<(usize, String)> = h.map(|h| (h.len(), "the header (line 1)".into()));
    for (k, rec) in reader.records().enumerate() {
        let rec = rec.map_err(|e| usage(anyhow!("{}: {e}", path.display())))?;
        let line = rec.position().map_or(k as u64 + 1, |p| p.line());
        if rec.iter().all(|c| c.trim().is_empty()) {
            continue;
        }
        match &width {
            Some((w, what)) if rec.len() != *w => {
                return Err(usage(anyhow!(
                    "{}, line {line}: {} cells: expected {w}, as in {what}{}",
                    path.display(),
                    rec.len(),
                    if rec.len() > *w {
                        " (an extra cell would shift every later column)"
                    } else {
                        ""
                    }
                )));
            }
            Some(_) => {}
            None => width = Some((rec.len(), format!("the first row (line {line})"))),
        }
        let get = |col: usize| cell(path, line, &rec, h, col);
        let t_secs = match (&m.time, cols.time) {
            (TimeSource::Column { secs_per_unit, .. }, Some(c)) => {
                let t = get(c)? * secs_per_unit;
                check_time(path, line, &column_name(h, c), t, out, prev.as_ref())?;
                t
            }
            (TimeSource::Rate { hz }, _) => out.len() as f64 / hz,
            _ => unreachable!("a time column is resolved whenever the map names one"),
        };
        // One signal of every joint through its unit and transform, checked finite.
        let joint = |cols: &[usize], s: Signal, with_offset: bool| -> anyhow::Result<Vec<f64>> {
            let (t, unit) = &transforms[s as usize];
            (0..n)
                .map(|j| {
                    let raw = get(cols[j])?;
                    let off = if with_offset { t.offset[j] } else { 0.0 };
                    let v = t.sign[j] * t.scale[j] * unit * raw + off;
                    if v.is_finite() {
                        Ok(v)
                    } else {
                        Err(usage(anyhow!(
                            "{}, line {line}, column {}: {raw} becomes {v} after the unit, \
                             sign, scale and offset of `{}` joint {}; expected a finite value",
                            path.display(),
                            column_name(h, cols[j]),
                            s.key(),
                            j + 1
                        )))
                    }
                })
                .collect()
        };
        let state = JointState {
            t_secs,
            q_rad: joint(&cols.q, Signal::Q, true)?,
            qd_rad_s: joint(&cols.qd, Signal::Qd, true)?,
            tau_nm: joint(&cols.tau, Signal::Tau, true)?,
        };
        let any_cmd = cols.q_cmd.is_some() || cols.qd_cmd.is_some() || cols.tau_ff.is_some();
        let opt = |c: &Option<Vec<usize>>, s: Signal| -> anyhow::Result<Vec<f64>> {
            match c {
                Some(c) => joint(c, s, false),
                None => Ok(vec![0.0; n]),
            }
        };
        // An absent q̇_cmd or τ_ff is 0 (a position-streaming logger); an absent q_cmd is the
        // measured position (the best a log without it allows: no tracking error, and the
        // position follows contact), never 0 rad. A joint's zero offset holds for its command;
        // velocity and torque offsets are biases of the readings only.
        let command = if any_cmd {
            Some([
                match &cols.q_cmd {
                    Some(c) => joint(c, Signal::Q, true)?,
                    None => state.q_rad.clone(),
                },
                opt(&cols.qd_cmd, Signal::Qd)?,
                opt(&cols.tau_ff, Signal::Tau)?,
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
                    return Err(usage(anyhow!(
                        "{}, line {line}, column {}: contact label {v}: expected 0 or 1",
                        path.display(),
                        column_name(h, c)
                    )));
                }
            }
        };
        *prev = Some(Previous {
            file: path.to_path_buf(),
            line,
            t_secs,
        });
        out.push(Row {
            t_secs,
            state,
            command,
            contact,
        });
    }
    Ok(())
}

/// Refuses a time that does not come strictly after the previous row's (at nanosecond
/// resolution), or that lies more than [`MAX_SPAN_SECS`] after the first row.
fn check_time(
    path: &Path,
    line: u64,
    column: &str,
    t: f64,
    out: &[Row],
    prev: Option<&Previous>,
) -> anyhow::Result<()> {
    let here = format!("{}, line {line}, column {column}", path.display());
    if let Some(first) = out.first()
        && (t - first.t_secs).abs() > MAX_SPAN_SECS
    {
        return Err(usage(anyhow!(
            "{here}: time {t} s is {:.3e} s from the first row's {} s; expected a log shorter \
             than {MAX_SPAN_SECS:e} s (is the time unit right?)",
            t - first.t_secs,
            first.t_secs
        )));
    }
    let Some(p) = prev else { return Ok(()) };
    let ns = |x: f64| (x * 1e9).round();
    if ns(t) > ns(p.t_secs) {
        return Ok(());
    }
    let what = if ns(t) == ns(p.t_secs) {
        "repeats"
    } else {
        "goes back from"
    };
    let other = if p.file == path {
        format!("the previous row's {} s (line {})", p.t_secs, p.line)
    } else {
        format!(
            "the last time of the previous file, {} s ({}, line {}); each file must go on \
             from where the one before it ends",
            p.t_secs,
            p.file.display(),
            p.line
        )
    };
    Err(usage(anyhow!(
        "{here}: time {t} s {what} {other}; expected strictly increasing times"
    )))
}

/// Reads every input through the map (the map checked against `chain`): the rows in order.
pub(crate) fn read_inputs(
    map: &ImportMap,
    inputs: &[PathBuf],
    n: usize,
) -> anyhow::Result<Vec<Row>> {
    let mut rows = Vec::new();
    let mut prev = None;
    for input in inputs {
        read_file(input, map, n, &mut rows, &mut prev)?;
    }
    if rows.len() < 2 {
        return Err(usage(anyhow!(
            "{}: {} data row(s); a recording needs at least two",
            inputs
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", "),
            rows.len()
        )));
    }
    Ok(rows)
}

/// `copre import csv`.
pub fn import_csv(a: &CsvArgs) -> anyhow::Result<ExitCode> {
    let mut inputs: Vec<&std::path::Path> = a.inputs.iter().map(PathBuf::as_path).collect();
    inputs.extend([a.map.as_path(), a.urdf.as_path()]);
    if let Some(out) = &a.out {
        copre_tasks::check_output("--out", out, &inputs)?;
    }
    if let Some(w) = &a.write_urdf {
        let mut all = inputs.clone();
        all.extend(a.out.as_deref());
        copre_tasks::check_output("--write-urdf", w, &all)?;
    }
    let mut map = ImportMap::read(&a.map)?;
    let chain = Chain::from_urdf_file_with(
        &a.urdf,
        map.base.as_deref(),
        map.tip.as_deref(),
        ChainOptions::default().with_allow_nonphysical(a.allow_nonphysical),
    )
    .map_err(|e| usage(copre_tasks::cli::nonphysical_hint(e.into())))?;
    let urdf_text = copre_robot::input::read_text(&a.urdf, "URDF").map_err(usage)?;
    map.check_joints(&a.map, chain.dof())?;
    let rows = read_inputs(&map, &a.inputs, chain.dof())?;
    if a.check {
        let states: Vec<JointState> = rows.iter().map(|r| r.state.clone()).collect();
        let contact: Vec<bool> = rows.iter().map(|r| r.contact.unwrap_or(false)).collect();
        let check = crate::model_check::Check::run(&chain, &states, &contact, a.load)?;
        print!("{}", check.report(&chain.joint_names()));
        let contradicts = check.contradicts(crate::model_check::CHECK_SCALE_TOLERANCE);
        if contradicts {
            println!("\nthe mapped torques contradict the robot model; nothing imported");
        }
        print!("{}", check.map_lines(&map, &a.map, chain.dof()));
        if let Some(w) = &a.write_urdf {
            check.write_urdf_with_load(&urdf_text, chain.tip_link(), w)?;
        }
        if contradicts {
            return Ok(ExitCode::from(1));
        }
        if a.out.is_none() {
            return Ok(ExitCode::SUCCESS);
        }
    }
    let Some(out) = &a.out else {
        return Err(usage(anyhow!("--out: give the recording to write")));
    };
    write_recording(a, &map, &chain, &urdf_text, &rows, out)
}

/// Refuses an empty robot name, and a name of a robot copre knows (the ARX L5, the G1 right
/// arm) given with a URDF whose joints are not that robot's: later commands pick the robot's
/// settings (base link, windows) by this name.
fn check_robot_name(map_path: &Path, name: &str, chain: &Chain) -> anyhow::Result<()> {
    if name.trim().is_empty() || name.chars().any(char::is_control) || name.len() > 200 {
        return Err(usage(anyhow!(
            "{}: `robot` = {name:?}: expected the arm's name (up to 200 printable characters), \
             or leave it out to take the URDF's file name",
            map_path.display()
        )));
    }
    for known in [
        copre_robot::models::arx_l5,
        copre_robot::models::g1_right_arm,
    ] {
        let Ok(k) = known() else { continue };
        if k.robot_name() == name && k.joint_names() != chain.joint_names() {
            return Err(usage(anyhow!(
                "{}: `robot` = \"{name}\" is the name of copre's {} model ({} joints: {}), but \
                 the URDF's joints are {}; name the arm as it is, or give its own URDF",
                map_path.display(),
                name,
                k.dof(),
                k.joint_names().join(", "),
                chain.joint_names().join(", ")
            )));
        }
    }
    Ok(())
}

fn write_recording(
    a: &CsvArgs,
    map: &ImportMap,
    chain: &Chain,
    urdf_text: &str,
    rows: &[Row],
    out: &Path,
) -> anyhow::Result<ExitCode> {
    let t0 = rows[0].t_secs;
    let mut dts: Vec<f64> = rows.windows(2).map(|w| w[1].t_secs - w[0].t_secs).collect();
    dts.sort_by(f64::total_cmp);
    let period = match map.time {
        TimeSource::Rate { hz } => 1.0 / hz,
        // Times increase strictly (checked on reading), so the median is > 0.
        TimeSource::Column { .. } => dts[dts.len() / 2],
    };
    let (lo, hi) = crate::import_map::RATE_HZ_RANGE;
    if !(lo..=hi).contains(&(1.0 / period)) {
        return Err(usage(anyhow!(
            "{}: the time column gives a median sample period of {period} s ({:.6} Hz), \
             outside the {lo}–{hi} Hz an arm's log can have; is `time.unit` right (s, ms, \
             us or ns)?",
            a.map.display(),
            1.0 / period
        )));
    }
    if let Some(name) = map.robot.as_deref() {
        check_robot_name(&a.map, name, chain)?;
    }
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
    let mut w = RecordingWriter::create(out, &meta, Some(urdf_text)).map_err(usage)?;
    let mut labels = 0usize;
    for row in rows {
        let t = row.t_secs - t0;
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
        .with_context(|| format!("writing {}", out.display()))?;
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
        out.display()
    );
    for note in positions_beyond_limits(chain, rows) {
        eprintln!("note: {note}");
    }
    Ok(ExitCode::SUCCESS)
}

/// A note per joint whose imported positions reach more than
/// [`copre_detector::stream::POSITION_MARGIN_RAD`] beyond the URDF's limits (the detector would
/// flag every such sample as a fault): most often a unit (degrees read as radians) or an
/// offset the map lacks.
fn positions_beyond_limits(chain: &Chain, rows: &[Row]) -> Vec<String> {
    let margin = copre_detector::stream::POSITION_MARGIN_RAD;
    let mut notes = Vec::new();
    for (j, lim) in chain.limits().joints.iter().enumerate() {
        let (lo, hi) = rows
            .iter()
            .filter_map(|r| r.state.q_rad.get(j))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &q| {
                (lo.min(q), hi.max(q))
            });
        let bounded = [lo, hi, lim.lower_rad, lim.upper_rad]
            .iter()
            .all(|x| x.is_finite());
        if !bounded {
            continue;
        }
        if lo < lim.lower_rad - margin || hi > lim.upper_rad + margin {
            notes.push(format!(
                "joint {} ({}) reads {lo:.3} to {hi:.3} rad, beyond its limits [{}, {}] rad by \
                 more than {margin} rad: the detector flags such samples as faults; is \
                 `units.position` right (deg?), or does the joint need an offset in the map?",
                j + 1,
                lim.name,
                lim.lower_rad,
                lim.upper_rad
            ));
        }
    }
    notes
}
