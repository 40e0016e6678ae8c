//! `copre log ...`: inspect a recording, or export it as CSV with the column map that imports
//! it back (`copre import csv`).

use std::fmt::Write as _;
use std::path::Path;
use std::process::ExitCode;

use clap::Subcommand;
use copre_robot::recording::{
    CommandSource, GAP_FACTOR, LogSummary, Recording, TimingReport, read_recording, summarize,
};

/// Subcommands of `copre log`.
#[derive(Debug, Subcommand)]
pub enum LogCommand {
    /// Print a recording's channels, message counts, duration and rate, its copre metadata and
    /// the timing of its joint states (median period, gaps, duplicates).
    Info {
        /// The MCAP file.
        file: std::path::PathBuf,
    },
    /// Write a recording's samples as CSV: time, q, q̇, τ, the command in force (q_cmd, q̇_cmd,
    /// τ_ff) and, when the recording has one, the contact label; plus the `copre import csv`
    /// map that reads the file back.
    Export {
        /// The MCAP file.
        file: std::path::PathBuf,
        /// The CSV to write.
        #[arg(long)]
        out: std::path::PathBuf,
        /// Where to write the import map (default: OUT with `.map.toml` appended).
        #[arg(long)]
        map: Option<std::path::PathBuf>,
    },
}

/// Runs a `copre log` subcommand.
pub fn run(cmd: LogCommand) -> anyhow::Result<ExitCode> {
    match cmd {
        LogCommand::Info { file } => {
            print!("{}", info(&file)?);
            Ok(ExitCode::SUCCESS)
        }
        LogCommand::Export { file, out, map } => {
            let map = map.unwrap_or_else(|| {
                let mut m = out.clone().into_os_string();
                m.push(".map.toml");
                m.into()
            });
            let rows = export(&file, &out, &map)?;
            println!(
                "wrote {rows} rows to {} and its import map to {}",
                out.display(),
                map.display()
            );
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// Writes `file`'s samples to `csv` and the import map to `map` (both atomically); returns the
/// rows written.
fn export(file: &Path, csv: &Path, map: &Path) -> anyhow::Result<usize> {
    let rec = read_recording(file).map_err(crate::usage)?;
    let gt = copre_robot::recording::read_ground_truth(file).map_err(crate::usage)?;
    let n = rec.meta.joint_names.len();
    let times: Vec<f64> = rec.samples.iter().map(|s| s.state.t_secs).collect();
    let labels = (!gt.contact_label.is_empty())
        .then(|| copre_detector::metrics::labels_at(&times, &gt.contact_label));
    let names = |p: &str| -> Vec<String> { (1..=n).map(|j| format!("{p}{j}")).collect() };
    let groups = ["q", "dq", "tau", "q_cmd_", "dq_cmd_", "tau_ff_"];
    let mut header = vec!["time_s".to_owned()];
    for g in groups {
        header.extend(names(g));
    }
    if labels.is_some() {
        header.push("in_contact".to_owned());
    }
    let mut text = header.join(",");
    text.push('\n');
    for (i, s) in rec.samples.iter().enumerate() {
        let (st, c) = (&s.state, &s.command);
        write!(text, "{}", st.t_secs)?;
        for v in [
            &st.q_rad,
            &st.qd_rad_s,
            &st.tau_nm,
            &c.q_rad,
            &c.qd_rad_s,
            &c.tau_ff_nm,
        ] {
            for x in v {
                // Shortest text that reads back to the same f64.
                write!(text, ",{x}")?;
            }
        }
        if let Some(l) = &labels {
            write!(text, ",{}", u8::from(l[i]))?;
        }
        text.push('\n');
    }
    let list = |g: &str| -> String {
        let v: Vec<String> = names(g).iter().map(|c| format!("\"{c}\"")).collect();
        format!("[{}]", v.join(", "))
    };
    let mut m = String::new();
    writeln!(
        m,
        "# Import map written by `copre log export` for {}.",
        file.display()
    )?;
    if !rec.meta.robot.is_empty() {
        writeln!(m, "robot = {:?}", rec.meta.robot)?;
    }
    writeln!(m, "\n[csv]\ndelimiter = \",\"\nheader = true\n")?;
    writeln!(m, "[time]\ncolumn = \"time_s\"\nunit = \"s\"\n")?;
    writeln!(m, "[units]\nposition = \"rad\"\nvelocity = \"rad/s\"\n")?;
    writeln!(m, "[columns]")?;
    for (key, g) in [
        ("q", "q"),
        ("qd", "dq"),
        ("tau", "tau"),
        ("q_cmd", "q_cmd_"),
        ("qd_cmd", "dq_cmd_"),
        ("tau_ff", "tau_ff_"),
    ] {
        writeln!(m, "{key} = {}", list(g))?;
    }
    if labels.is_some() {
        writeln!(m, "contact = \"in_contact\"")?;
    }
    // Gains go in the map when they are constant over the log (the importer takes constant
    // gains only).
    if let Some(first) = rec.samples.first() {
        let (kp, kd) = (&first.command.kp, &first.command.kd);
        let constant = rec
            .samples
            .iter()
            .all(|s| &s.command.kp == kp && &s.command.kd == kd);
        if constant && kp.len() == n && kd.len() == n {
            let fmt = |v: &[f64]| {
                v.iter()
                    .map(|x| format!("{x:?}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            writeln!(m, "\n[gains]\nkp = [{}]\nkd = [{}]", fmt(kp), fmt(kd))?;
        } else {
            writeln!(
                m,
                "\n# The command gains vary over the log; the import leaves them out."
            )?;
        }
    }
    crate::report::write_atomically(csv, &text)?;
    crate::report::write_atomically(map, &m)?;
    Ok(rec.samples.len())
}

/// How many gaps, duplicates or reversals are listed one by one before "... and N more".
const MAX_LISTED: usize = 10;

/// The text `copre log info` prints. A file that cannot be read is a usage error (exit 2).
fn info(path: &Path) -> anyhow::Result<String> {
    let summary = summarize(path).map_err(crate::usage)?;
    let has_states = summary
        .channels
        .iter()
        .any(|c| c.schema_name.ends_with("/JointState"));
    let recording = if has_states || summary.metadata.contains_key("copre") {
        Some(read_recording(path).map_err(crate::usage)?)
    } else {
        None
    };
    let mut out = String::new();
    write_summary(&mut out, path, &summary)?;
    match &recording {
        Some(rec) => write_recording(&mut out, rec)?,
        None => writeln!(out, "\nno joint states: not a robot recording")?,
    }
    Ok(out)
}

fn write_summary(out: &mut String, path: &Path, s: &LogSummary) -> std::fmt::Result {
    writeln!(out, "{}", path.display())?;
    writeln!(
        out,
        "  written by {:?}, profile {:?}: {} messages on {} channels over {:.3} s",
        s.library,
        s.profile,
        s.message_count,
        s.channels.len(),
        s.duration_secs
    )?;
    let topic_w = s
        .channels
        .iter()
        .map(|c| c.topic.len())
        .max()
        .unwrap_or(5)
        .max(5);
    let schema_w = s
        .channels
        .iter()
        .map(|c| c.schema_name.len())
        .max()
        .unwrap_or(6)
        .max(6);
    writeln!(out)?;
    writeln!(
        out,
        "  {:topic_w$}  {:schema_w$}  {:>8}  {:>10}  {:>10}  {:>9}",
        "topic", "schema", "count", "first [s]", "last [s]", "rate [Hz]"
    )?;
    for c in &s.channels {
        let rate = c
            .rate_hz()
            .map_or_else(|| "-".to_string(), |r| format!("{r:.2}"));
        writeln!(
            out,
            "  {:topic_w$}  {:schema_w$}  {:>8}  {:>10.3}  {:>10.3}  {:>9}",
            c.topic, c.schema_name, c.count, c.first_t_secs, c.last_t_secs, rate
        )?;
    }
    for (name, kv) in &s.metadata {
        writeln!(out, "\n  metadata `{name}`")?;
        let key_w = kv.keys().map(String::len).max().unwrap_or(0);
        for (k, v) in kv {
            writeln!(out, "    {k:key_w$}  {v}")?;
        }
    }
    Ok(())
}

fn write_recording(out: &mut String, rec: &Recording) -> std::fmt::Result {
    let n = rec.samples.len();
    writeln!(
        out,
        "\n  joint states on `{}`: {n} samples of {} joints",
        rec.joint_states_topic,
        rec.meta.joint_names.len()
    )?;
    let commands = match rec.command_source {
        CommandSource::Recorded => "recorded with gains",
        CommandSource::RecordedWithoutGains => "recorded without gains (kp = kd = 0)",
        CommandSource::Absent => "not recorded",
    };
    writeln!(out, "    commands: {commands}")?;
    if rec.states_before_first_command > 0 {
        writeln!(
            out,
            "    {} states before the first command were dropped",
            rec.states_before_first_command
        )?;
    }
    write_timing(out, rec, &rec.timing)?;
    list(
        out,
        "samples with NaN or infinite values",
        non_finite_samples(rec),
    )
}

/// One line per sample with a NaN or infinite value in its state or the command in force,
/// naming the first such value (the detector flags these samples as faults).
fn non_finite_samples(rec: &Recording) -> Vec<String> {
    let mut lines = Vec::new();
    for (i, s) in rec.samples.iter().enumerate() {
        let (st, c) = (&s.state, &s.command);
        let fields = [
            ("q", &st.q_rad),
            ("qd", &st.qd_rad_s),
            ("tau", &st.tau_nm),
            ("q_cmd", &c.q_rad),
            ("qd_cmd", &c.qd_rad_s),
            ("tau_ff", &c.tau_ff_nm),
            ("kp", &c.kp),
            ("kd", &c.kd),
        ];
        let bad = fields.iter().find_map(|(name, v)| {
            v.iter()
                .position(|x| !x.is_finite())
                .map(|j| (name, j, v[j]))
        });
        if let Some((name, j, x)) = bad {
            let joint = rec.meta.joint_names.get(j).map_or("?", String::as_str);
            lines.push(format!(
                "sample {i} (t = {:.6} s): {name} of joint {} (`{joint}`) is {x}",
                st.t_secs,
                j + 1
            ));
        }
    }
    lines
}

/// Writes `items` under the heading `what`: "none", or their count and the first
/// [`MAX_LISTED`] of them.
fn list(out: &mut String, what: &str, items: Vec<String>) -> std::fmt::Result {
    if items.is_empty() {
        return writeln!(out, "    {what}: none");
    }
    writeln!(out, "    {what}: {}", items.len())?;
    for item in items.iter().take(MAX_LISTED) {
        writeln!(out, "      {item}")?;
    }
    if items.len() > MAX_LISTED {
        writeln!(out, "      ... and {} more", items.len() - MAX_LISTED)?;
    }
    Ok(())
}

fn write_timing(out: &mut String, rec: &Recording, t: &TimingReport) -> std::fmt::Result {
    let period = t.median_period_secs;
    if period > 0.0 {
        writeln!(
            out,
            "    median period {:.3} ms ({:.2} Hz); metadata period {:.3} ms",
            period * 1e3,
            1.0 / period,
            rec.meta.sample_period_secs * 1e3
        )?;
    } else {
        writeln!(
            out,
            "    median period: fewer than two samples at distinct times"
        )?;
    }
    let time_of = |i: usize| rec.samples.get(i).map_or(f64::NAN, |s| s.state.t_secs);
    list(
        out,
        &format!("gaps (> {GAP_FACTOR} × median)"),
        t.gaps
            .iter()
            .map(|&(i, dt)| {
                format!(
                    "before sample {i} (t = {:.6} s): {:.3} ms",
                    time_of(i),
                    dt * 1e3
                )
            })
            .collect(),
    )?;
    list(
        out,
        "duplicate timestamps",
        t.duplicates
            .iter()
            .map(|&i| format!("sample {i} (t = {:.6} s)", time_of(i)))
            .collect(),
    )?;
    list(
        out,
        "timestamps going back",
        t.non_monotonic
            .iter()
            .map(|&i| format!("sample {i} (t = {:.6} s)", time_of(i)))
            .collect(),
    )
}
