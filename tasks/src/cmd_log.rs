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
    /// Check recordings' torque readings against the robot model: on the slow, contact-free
    /// stretches (|q̇| ≤ 0.5 rad/s, |q̈| ≤ 1 rad/s², 0.5 s from a labelled contact), fit each
    /// joint's torque against the URDF's gravity torque with viscous and Coulomb friction and
    /// an offset; print the gain (sign included), offset, R² and a verdict per joint, and for
    /// an imported recording whose map is at hand, the map lines that correct it. With
    /// `--load`, also the unmodelled load at the tool (mass, centre of mass) with its fit.
    /// Exits with 1 when a joint's fit contradicts the readings' sign or scale (5 %).
    Check {
        /// The MCAP files (one robot; their URDF is the first file's unless `--urdf`).
        #[arg(required = true, num_args = 1..)]
        files: Vec<std::path::PathBuf>,
        /// The URDF to check against (default: the one the first recording carries).
        #[arg(long)]
        urdf: Option<std::path::PathBuf>,
        /// The chain's base link (default: the URDF's root, or the known robot's).
        #[arg(long)]
        base: Option<String>,
        /// The chain's tip link (default: the URDF's leaf, or the known robot's).
        #[arg(long)]
        tip: Option<String>,
        /// Also fit an unmodelled load at the tool, with the readings' gains as recorded.
        #[arg(long)]
        load: bool,
        /// With `--load`: write the URDF with the fitted load fixed to the tip link.
        #[arg(long, requires = "load")]
        write_urdf: Option<std::path::PathBuf>,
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
            copre_tasks::check_distinct_outputs(&[("--out", &out), ("--map", &map)])?;
            copre_tasks::check_output("--out", &out, &[&file])?;
            copre_tasks::check_output("--map", &map, &[&file])?;
            let rows = export(&file, &out, &map)?;
            println!(
                "wrote {rows} rows to {} and its import map to {}",
                out.display(),
                map.display()
            );
            Ok(ExitCode::SUCCESS)
        }
        LogCommand::Check {
            files,
            urdf,
            base,
            tip,
            load,
            write_urdf,
        } => check(
            &files,
            urdf.as_deref(),
            base.as_deref(),
            tip.as_deref(),
            load,
            write_urdf.as_deref(),
        ),
    }
}

/// `copre log check`.
fn check(
    files: &[std::path::PathBuf],
    urdf: Option<&Path>,
    base: Option<&str>,
    tip: Option<&str>,
    load: bool,
    write_urdf: Option<&Path>,
) -> anyhow::Result<ExitCode> {
    copre_tasks::check_distinct_inputs(files)?;
    if let Some(w) = write_urdf {
        let mut inputs: Vec<&Path> = files.iter().map(std::path::PathBuf::as_path).collect();
        inputs.extend(urdf);
        copre_tasks::check_output("--write-urdf", w, &inputs)?;
    }
    let mut logs = Vec::new();
    let mut first: Option<Recording> = None;
    for f in files {
        let rec = read_recording(f).map_err(crate::usage)?;
        let gt = copre_robot::recording::read_ground_truth(f).map_err(crate::usage)?;
        let states: Vec<_> = rec.samples.iter().map(|s| s.state.clone()).collect();
        let times: Vec<f64> = states.iter().map(|s| s.t_secs).collect();
        let contact = copre_detector::metrics::labels_at(&times, &gt.contact_label);
        logs.push((states, contact));
        if first.is_none() {
            first = Some(rec);
        }
    }
    let Some(first) = first else {
        return Err(crate::usage(anyhow::anyhow!("no recordings given")));
    };
    let (text, origin) = match urdf {
        Some(u) => (
            copre_robot::input::read_text(u, "URDF").map_err(crate::usage)?,
            u.display().to_string(),
        ),
        None => (
            first.urdf_text.clone().ok_or_else(|| {
                crate::usage(anyhow::anyhow!(
                    "{}: the recording carries no URDF; give --urdf",
                    files[0].display()
                ))
            })?,
            files[0].display().to_string(),
        ),
    };
    let chain = crate::cmd_detect::chain_from_urdf(
        &text,
        &origin,
        &first.meta.robot,
        base,
        tip,
        copre_robot::ChainOptions::default(),
    )?;
    for (f, (states, _)) in files.iter().zip(&logs) {
        if states.first().map(|s| s.q_rad.len()) != Some(chain.dof()) {
            return Err(crate::usage(anyhow::anyhow!(
                "{}: its joints do not match the {}-joint chain of {origin}",
                f.display(),
                chain.dof()
            )));
        }
    }
    let check = crate::model_check::Check::run_many(&chain, &logs, load)?;
    print!("{}", check.report(&chain.joint_names()));
    // An imported recording names its map: print the lines that correct it.
    if let Some(map_path) = first
        .meta
        .extra
        .get("import_map")
        .map(std::path::PathBuf::from)
        && let Ok(mut map) = crate::import_map::ImportMap::read(&map_path)
        && map.check_joints(&map_path, chain.dof()).is_ok()
    {
        print!("{}", check.map_lines(&map, &map_path, chain.dof()));
    }
    if let Some(w) = write_urdf {
        check.write_urdf_with_load(&text, chain.tip_link(), w)?;
    }
    Ok(
        if check.contradicts(crate::model_check::CHECK_SCALE_TOLERANCE) {
            ExitCode::from(1)
        } else {
            ExitCode::SUCCESS
        },
    )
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
    use copre_robot::recording::CommandSource;
    // A recording without commands exports none (the reader's zeros are not commands), and one
    // without gains no `[gains]`.
    let has_commands = rec.command_source != CommandSource::Absent;
    let groups: &[&str] = if has_commands {
        &["q", "dq", "tau", "q_cmd_", "dq_cmd_", "tau_ff_"]
    } else {
        &["q", "dq", "tau"]
    };
    let mut header = vec!["time_s".to_owned()];
    for g in groups {
        header.extend(names(g));
    }
    let signals: usize = groups.len();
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
        ]
        .into_iter()
        .take(signals)
        {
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
        writeln!(m, "robot = {}", toml::Value::String(rec.meta.robot.clone()))?;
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
    ]
    .into_iter()
    .take(signals)
    {
        writeln!(m, "{key} = {}", list(g))?;
    }
    if !has_commands {
        writeln!(
            m,
            "# The recording holds no commands; the import gives a state log (inspection only)."
        )?;
    }
    if labels.is_some() {
        writeln!(m, "contact = \"in_contact\"")?;
    }
    // Gains go in the map when they are constant over the log (the importer takes constant
    // gains only).
    if let Some(first) = rec
        .samples
        .first()
        .filter(|_| rec.command_source == CommandSource::Recorded)
    {
        let (kp, kd) = (&first.command.kp, &first.command.kd);
        let constant = rec
            .samples
            .iter()
            .all(|s| &s.command.kp == kp && &s.command.kd == kd);
        if constant && kp.len() == n && kd.len() == n {
            let fmt = |v: &[f64]| {
                v.iter()
                    .map(|x| toml::Value::Float(*x).to_string())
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
    crate::report::write_files_atomically(&[(csv, text.as_bytes()), (map, m.as_bytes())])?;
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
        "  written by `{}`, profile `{}`: {} messages on {} channels over {:.3} s",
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
