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
    LabelEvent, TrialOutcome, event_outcomes, false_alarm_fraction_where, label_events, labels_at,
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
    #[arg(long, default_value_t = 0.5, value_parser = copre_tasks::cli::secs_from_0)]
    pub grace_secs: f64,
    /// Label stretches closer than this are one event, s.
    #[arg(long, default_value_t = 0.1, value_parser = copre_tasks::cli::secs_from_0)]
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

/// How labelled logs are scored: the threshold and K rule of the model, and the event rules.
#[derive(Clone, Copy, Debug)]
pub struct LabelRule {
    /// The threshold γ.
    pub gamma: f64,
    /// Consecutive samples that confirm.
    pub k: usize,
    /// The unmonitored start of each log, s.
    pub skip_secs: f64,
    /// Time after an event's end in which a confirmation still counts (and FA_t skips), s.
    pub grace_secs: f64,
    /// Label stretches closer than this are one event, s.
    pub merge_secs: f64,
}

/// One labelled log under a [`LabelRule`].
#[derive(Clone, Debug)]
pub struct LabelledRun {
    /// Its contact events (label stretches).
    pub events: Vec<LabelEvent>,
    /// The confirmation time of each event, if detected.
    pub detected_at: Vec<Option<f64>>,
    /// Confirmed-alarm fraction of the label-free time.
    pub fa_t: f64,
    /// The label-free time monitored, s.
    pub label_free_secs: f64,
}

/// Scores one log against its contact labels (an empty label list: the whole log is label-free).
pub fn evaluate_labelled(
    series: &ScoreSeries,
    labels: &[(f64, bool)],
    rule: LabelRule,
) -> LabelledRun {
    let events = label_events(labels, rule.merge_secs);
    let detected_at = event_outcomes(series, &events, rule.gamma, rule.k, rule.grace_secs);
    let label = labels_at(&series.t_secs, labels);
    let near_event = |t: f64| {
        events
            .iter()
            .any(|e| t >= e.start_secs && t <= e.end_secs + rule.grace_secs)
    };
    let monitored = |_: usize, i: usize| !label[i] && !near_event(series.t_secs[i]);
    let fa_t = false_alarm_fraction_where(
        std::slice::from_ref(series),
        rule.gamma,
        rule.k,
        rule.skip_secs,
        &monitored,
    );
    let w = copre_detector::calibrate::sample_weights(&series.t_secs);
    let t0 = series.t_secs.first().copied().unwrap_or(0.0);
    let label_free_secs: f64 = (0..series.t_secs.len())
        .filter(|&i| series.t_secs[i] >= t0 + rule.skip_secs && monitored(0, i))
        .map(|i| w[i])
        .sum();
    LabelledRun {
        events,
        detected_at,
        fa_t,
        label_free_secs,
    }
}

/// `copre eval`.
pub fn run(a: EvalArgs) -> anyhow::Result<ExitCode> {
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
        crate::cmd_detect::check_long_enough(&artifact, &run)?;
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
        let lab = evaluate_labelled(
            &series,
            &gt.contact_label,
            LabelRule {
                gamma,
                k,
                skip_secs: skip,
                grace_secs: a.grace_secs,
                merge_secs: a.merge_secs,
            },
        );
        let (events, found, fa, free) =
            (lab.events, lab.detected_at, lab.fa_t, lab.label_free_secs);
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
        "method {}, threshold γ = {}, K = {k} samples: event recall {:.1} % (95 % CI \
         {:.1}–{:.1} %, {} events)",
        artifact.config.method,
        crate::cmd_detect::with_unit(gamma, 6, crate::cmd_detect::artifact_score_unit(&artifact)),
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
