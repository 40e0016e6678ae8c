//! `copre eval`: a calibrated model on labelled logs (simulated recordings, or imported logs
//! with a contact-label column): event recall with its 95 % bootstrap CI, detection latency from
//! the label's onset, and FA_t over the label-free time.
//!
//! An event is a stretch of `/ground_truth/contact_label` = 1 (stretches closer than
//! `--merge-secs` are one event). It is detected when a contact is confirmed within
//! `[onset, end + grace]`, with the confirmation counter restarting at the onset (an alarm
//! running before the contact does not count). FA_t counts confirmed-alarm time over samples
//! whose label is 0, outside `grace` after each event's end, after each log's first 0.5 s
//! (the model's unmonitored start).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context as _;
use clap::Args;
use copre_detector::calibrate::ScoreSeries;
use copre_detector::dataset::RunData;
use copre_detector::metrics::{
    TrialOutcome, event_outcomes, false_alarm_fraction_where, label_events, labels_at,
    recall_with_ci,
};
use copre_detector::{ModelArtifact, evaluate_run};
use copre_robot::recording::read_ground_truth;
use serde::Serialize;

use crate::report::harness::{BOOTSTRAP_RESAMPLES, BOOTSTRAP_SEED};
use crate::report::results::Summary;
use crate::usage;

/// Arguments of `copre eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// The calibrated model folder.
    #[arg(long)]
    pub model: PathBuf,
    /// Labelled recordings.
    #[arg(required = true, num_args = 1..)]
    pub files: Vec<PathBuf>,
    /// Write the figures as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Time after an event's end in which a confirmation still counts (and that FA_t skips), s.
    #[arg(long, default_value_t = 0.5)]
    pub grace_secs: f64,
    /// Label stretches closer than this are one event, s.
    #[arg(long, default_value_t = 0.1)]
    pub merge_secs: f64,
}

/// One event in the JSON.
#[derive(Debug, Serialize)]
struct EventJson {
    file: String,
    start_secs: f64,
    end_secs: f64,
    detected_at_secs: Option<f64>,
    latency_ms: Option<f64>,
}

/// One log in the JSON.
#[derive(Debug, Serialize)]
struct FileJson {
    file: String,
    events: usize,
    detected: usize,
    label_free_secs: f64,
    fa_t: f64,
}

/// The JSON written by `--json`.
#[derive(Debug, Serialize)]
struct EvalJson {
    model: String,
    method: String,
    gamma: f64,
    k: usize,
    grace_secs: f64,
    merge_secs: f64,
    events: usize,
    event_recall: copre_detector::metrics::RecallCi,
    latency_ms: Summary,
    fa_t: f64,
    label_free_secs: f64,
    files: Vec<FileJson>,
    event_list: Vec<EventJson>,
}

/// `copre eval`.
pub fn run(a: EvalArgs) -> anyhow::Result<ExitCode> {
    if !(a.grace_secs >= 0.0 && a.merge_secs >= 0.0) {
        return Err(usage(anyhow::anyhow!(
            "--grace-secs and --merge-secs must be ≥ 0"
        )));
    }
    let artifact = ModelArtifact::load(&a.model).map_err(usage)?;
    let cal = artifact.config.calibration.clone().ok_or_else(|| {
        usage(anyhow::anyhow!(
            "{}: not calibrated; run `copre calibrate` first",
            a.model.display()
        ))
    })?;
    let chain = artifact.chain().map_err(usage)?;
    let (gamma, k, skip) = (
        cal.gamma,
        artifact.config.confirm.k,
        artifact.config.confirm.skip_secs,
    );
    let mut outcomes = Vec::new();
    let mut latencies = Vec::new();
    let mut files = Vec::new();
    let mut event_list = Vec::new();
    let (mut alarm_secs, mut free_secs) = (0.0, 0.0);
    for path in &a.files {
        let run = RunData::read(path, None).map_err(usage)?;
        artifact
            .check_joints(&run.path, &run.meta.joint_names)
            .map_err(usage)?;
        let gt = read_ground_truth(path).map_err(usage)?;
        if gt.contact_label.is_empty() {
            return Err(usage(anyhow::anyhow!(
                "{}: no /ground_truth/contact_label channel; eval needs labelled logs (see \
                 `copre import csv` for a label column)",
                path.display()
            )));
        }
        let outs = evaluate_run(&artifact, &chain, &run.samples)
            .with_context(|| format!("scoring {}", path.display()))?;
        let series = ScoreSeries {
            t_secs: outs.iter().map(|o| o.t_secs).collect(),
            score: outs.iter().map(|o| o.score).collect(),
        };
        let events = label_events(&gt.contact_label, a.merge_secs);
        let found = event_outcomes(&series, &events, gamma, k, a.grace_secs);
        let name = path.display().to_string();
        for (i, (e, at)) in events.iter().zip(&found).enumerate() {
            outcomes.push(TrialOutcome {
                trial: format!("{name}#{i}"),
                level: 0.0,
                detected: at.is_some(),
            });
            let latency = at.map(|t| (t - e.start_secs) * 1e3);
            latencies.extend(latency);
            event_list.push(EventJson {
                file: name.clone(),
                start_secs: e.start_secs,
                end_secs: e.end_secs,
                detected_at_secs: *at,
                latency_ms: latency,
            });
        }
        let label = labels_at(&series.t_secs, &gt.contact_label);
        let near_event = |t: f64| {
            events
                .iter()
                .any(|e| t >= e.start_secs && t <= e.end_secs + a.grace_secs)
        };
        let monitored = |_: usize, i: usize| !label[i] && !near_event(series.t_secs[i]);
        let fa =
            false_alarm_fraction_where(std::slice::from_ref(&series), gamma, k, skip, &monitored);
        let w = copre_detector::calibrate::sample_weights(&series.t_secs);
        let t0 = series.t_secs.first().copied().unwrap_or(0.0);
        let free: f64 = (0..series.t_secs.len())
            .filter(|&i| series.t_secs[i] >= t0 + skip && monitored(0, i))
            .map(|i| w[i])
            .sum();
        alarm_secs += fa * free;
        free_secs += free;
        let detected = found.iter().filter(|x| x.is_some()).count();
        println!(
            "{name}: {detected}/{} event(s) detected, FA_t {:.2} % over {free:.1} s label-free",
            events.len(),
            fa * 100.0
        );
        files.push(FileJson {
            file: name,
            events: events.len(),
            detected,
            label_free_secs: free,
            fa_t: fa,
        });
    }
    let recall = recall_with_ci(&outcomes, BOOTSTRAP_RESAMPLES, 0.95, BOOTSTRAP_SEED);
    let latency = Summary::of(&latencies);
    let fa_t = if free_secs > 0.0 {
        alarm_secs / free_secs
    } else {
        0.0
    };
    println!(
        "method {}, γ {gamma:.6}, K {k}: event recall {:.1} % (95 % CI {:.1}–{:.1} %, {} events)",
        artifact.config.method,
        recall.recall * 100.0,
        recall.lo * 100.0,
        recall.hi * 100.0,
        outcomes.len()
    );
    match latency.median {
        Some(m) => println!(
            "latency from label onset: median {m:.0} ms (10–90 % {:.0}–{:.0} ms)",
            latency.p10.unwrap_or(f64::NAN),
            latency.p90.unwrap_or(f64::NAN)
        ),
        None => println!("latency from label onset: no detections"),
    }
    println!(
        "FA_t over label-free time: {:.2} % of {free_secs:.1} s",
        fa_t * 100.0
    );
    if let Some(out) = &a.json {
        let j = EvalJson {
            model: a.model.display().to_string(),
            method: artifact.config.method.to_string(),
            gamma,
            k,
            grace_secs: a.grace_secs,
            merge_secs: a.merge_secs,
            events: outcomes.len(),
            event_recall: recall,
            latency_ms: latency,
            fa_t,
            label_free_secs: free_secs,
            files,
            event_list,
        };
        let text = serde_json::to_string_pretty(&j)?;
        crate::report::write_atomically(out, &(text + "\n"))?;
        println!("wrote {}", out.display());
    }
    Ok(ExitCode::SUCCESS)
}
