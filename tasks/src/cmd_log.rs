//! `copre log ...`: inspect a recording.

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
}

/// Runs a `copre log` subcommand.
pub fn run(cmd: LogCommand) -> anyhow::Result<ExitCode> {
    match cmd {
        LogCommand::Info { file } => {
            print!("{}", info(&file)?);
            Ok(ExitCode::SUCCESS)
        }
    }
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
    write_timing(out, rec, &rec.timing)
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
    let list = |out: &mut String, what: &str, items: Vec<String>| -> std::fmt::Result {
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
    };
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
