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
//!
//! Operator-switch labels bounce: a stretch shorter than `--min-event-secs` is a label blip,
//! neither an event nor label-free time (default 0: every stretch is an event). Events shorter
//! than K samples are counted: a contact that brief can only be confirmed inside the grace.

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
    /// Label stretches shorter than this (after merging) are switch blips, not events, s.
    #[arg(long, default_value_t = 0.0, value_parser = copre_tasks::cli::secs_from_0)]
    pub min_event_secs: f64,
    /// A load at the tool the URDF does not model, added to the chain: KG,X_MM,Y_MM,Z_MM, the
    /// mass in kg and its centre of mass in mm in the tip frame, as `copre log check --load`
    /// prints it (or `none`), in place of the model's, for this evaluation only.
    #[arg(long, value_name = "KG,X_MM,Y_MM,Z_MM", value_parser = copre_tasks::cli::payload_flag)]
    pub payload: Option<copre_tasks::cli::PayloadFlag>,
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
    min_event_secs: f64,
    events: usize,
    label_blips: usize,
    events_shorter_than_k: usize,
    /// `null` without labelled events (no recall to give, not a recall of 0).
    event_recall: Option<copre_detector::metrics::RecallCi>,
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
    /// Stretches shorter than this after merging are label blips, not events, s.
    pub min_event_secs: f64,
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
    /// Label stretches shorter than the rule's `min_event_secs`, dropped.
    pub blips: usize,
    /// Events shorter than K samples (at the log's median sample interval).
    pub shorter_than_k: usize,
    /// Per sample: label-free and outside every event, blip and grace (FA_t's time).
    pub label_free: Vec<bool>,
    /// The time after the label stream ends (two sample periods after its last label), s: not
    /// monitored, since nothing says whether it was contact-free.
    pub unlabelled_secs: f64,
}

/// Scores one log against its contact labels (an empty label list: the whole log is label-free).
pub fn evaluate_labelled(
    series: &ScoreSeries,
    labels: &[(f64, bool)],
    rule: LabelRule,
) -> LabelledRun {
    let stretches = label_events(labels, rule.merge_secs);
    let (events, blips): (Vec<LabelEvent>, Vec<LabelEvent>) = stretches
        .into_iter()
        .partition(|e| e.end_secs - e.start_secs >= rule.min_event_secs);
    let detected_at = event_outcomes(series, &events, rule.gamma, rule.k, rule.grace_secs);
    let label = labels_at(&series.t_secs, labels);
    let near_event = |t: f64| {
        events
            .iter()
            .chain(&blips)
            .any(|e| t >= e.start_secs && t <= e.end_secs + rule.grace_secs)
    };
    // K samples last (K − 1) intervals from the first to the last.
    let k_secs = rule.k.saturating_sub(1) as f64 * median_interval_secs(&series.t_secs);
    let shorter_than_k = events
        .iter()
        .filter(|e| e.end_secs - e.start_secs < k_secs)
        .count();
    // Time after the label stream ends is unlabelled, not contact-free: it is not monitored.
    let labelled_until = labels
        .last()
        .map(|(t, _)| t + 2.0 * median_interval_secs(&series.t_secs));
    let labelled = |i: usize| labelled_until.is_none_or(|u| series.t_secs[i] <= u);
    let unlabelled_secs = match (labelled_until, series.t_secs.last()) {
        (Some(u), Some(&last)) if last > u => last - u,
        _ => 0.0,
    };
    let monitored = |_: usize, i: usize| labelled(i) && !label[i] && !near_event(series.t_secs[i]);
    let fa_t = false_alarm_fraction_where(
        std::slice::from_ref(series),
        rule.gamma,
        rule.k,
        rule.skip_secs,
        &monitored,
    );
    let w = copre_detector::calibrate::sample_weights(&series.t_secs);
    let t0 = series.t_secs.first().copied().unwrap_or(0.0);
    // `+ 0.0`: an empty sum is -0.0, printed "-0.0 s".
    let label_free_secs: f64 = (0..series.t_secs.len())
        .filter(|&i| series.t_secs[i] >= t0 + rule.skip_secs && monitored(0, i))
        .map(|i| w[i])
        .sum::<f64>()
        + 0.0;
    let label_free = (0..series.t_secs.len()).map(|i| monitored(0, i)).collect();
    LabelledRun {
        events,
        detected_at,
        fa_t,
        label_free_secs,
        blips: blips.len(),
        shorter_than_k,
        label_free,
        unlabelled_secs,
    }
}

/// The median interval between consecutive stamps, s (0 for fewer than two).
fn median_interval_secs(t: &[f64]) -> f64 {
    let mut d: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    if d.is_empty() {
        return 0.0;
    }
    d.sort_by(f64::total_cmp);
    d[d.len() / 2]
}

/// What the event definition set aside, in words.
pub fn label_words(blips: usize, min_event_secs: f64, short: usize, k: usize) -> String {
    let blip_words = if min_event_secs > 0.0 {
        format!("{blips} label stretch(es) shorter than {min_event_secs} s ignored as switch blips")
    } else {
        "every label stretch counted as an event (--min-event-secs 0)".to_owned()
    };
    format!(
        "{blip_words}; {short} event(s) shorter than K = {k} samples (confirmable only inside \
         the grace after their end)"
    )
}

/// `copre eval`.
pub fn run(a: EvalArgs) -> anyhow::Result<ExitCode> {
    copre_tasks::check_distinct_inputs(&a.files)?;
    if let Some(json) = &a.json {
        let model = copre_tasks::model_files(&a.model);
        let mut inputs: Vec<&std::path::Path> = a.files.iter().map(PathBuf::as_path).collect();
        inputs.extend(model.iter().map(PathBuf::as_path));
        copre_tasks::check_output("--json", json, &inputs)?;
    }
    let mut artifact = ModelArtifact::load(&a.model).map_err(usage)?;
    crate::cmd_detect::use_payload(&mut artifact, a.payload);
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
    let (mut blips, mut short) = (0, 0);
    for path in &a.files {
        let run = RunData::read(path, None).map_err(usage)?;
        artifact
            .check_joints(&run.path, &run.meta.joint_names)
            .map_err(usage)?;
        artifact
            .check_rate(&run.path, run.meta.sample_period_secs)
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
                min_event_secs: a.min_event_secs,
            },
        );
        blips += lab.blips;
        short += lab.shorter_than_k;
        if lab.unlabelled_secs > 0.0 {
            eprintln!(
                "warning: {}: the contact labels end {:.1} s before the states; that time is \
                 unlabelled, and neither FA_t nor recall counts it",
                path.display(),
                lab.unlabelled_secs
            );
        }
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
    let recall_words = if outcomes.is_empty() {
        "event recall n/a (no labelled contact events)".to_owned()
    } else {
        format!(
            "event recall {:.1} % (95 % CI {:.1}–{:.1} %, {} events)",
            recall.recall * 100.0,
            recall.lo * 100.0,
            recall.hi * 100.0,
            outcomes.len()
        )
    };
    println!(
        "method {}, threshold γ = {}, K = {k} samples: {recall_words}",
        artifact.config.method,
        crate::cmd_detect::with_unit(gamma, 6, crate::cmd_detect::artifact_score_unit(&artifact)),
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
    println!("{}", label_words(blips, a.min_event_secs, short, k));
    if let Some(out) = &a.json {
        let j = EvalJson {
            model: a.model.display().to_string(),
            method: artifact.config.method.to_string(),
            gamma,
            k,
            grace_secs: a.grace_secs,
            merge_secs: a.merge_secs,
            min_event_secs: a.min_event_secs,
            events: outcomes.len(),
            label_blips: blips,
            events_shorter_than_k: short,
            event_recall: (!outcomes.is_empty()).then_some(recall),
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A 10 s log at 10 ms with a score of 2 during `[3, 4]` s and 0 elsewhere, labelled in
    /// contact over `[3, 4]` s, with a one-sample label blip at 7 s and a two-sample (10 ms)
    /// stretch at 8 s.
    fn log() -> (ScoreSeries, Vec<(f64, bool)>) {
        let t: Vec<f64> = (0..1000).map(|i| f64::from(i) * 0.01).collect();
        let score = t
            .iter()
            .map(|&x| Some(if (3.0..=4.0).contains(&x) { 2.0 } else { 0.0 }))
            .collect();
        let in_contact = |x: f64| {
            (3.0..=4.0).contains(&x) || (x - 7.0).abs() < 1e-9 || (7.995..=8.015).contains(&x)
        };
        let labels = t.iter().map(|&x| (x, in_contact(x))).collect();
        (ScoreSeries { t_secs: t, score }, labels)
    }

    fn rule(min_event_secs: f64) -> LabelRule {
        LabelRule {
            gamma: 1.0,
            k: 3,
            skip_secs: 0.5,
            grace_secs: 0.5,
            merge_secs: 0.1,
            min_event_secs,
        }
    }

    /// The second hostile run: a label stream that stopped at 1.58 s of a 7.3 s log counted
    /// the rest, a real contact included, as label-free (31 % FA_t). Time after the last label
    /// is unlabelled and not monitored.
    #[test]
    fn time_after_the_label_stream_ends_is_not_label_free() {
        let (series, labels) = log();
        let full = evaluate_labelled(&series, &labels, rule(0.05));
        assert_eq!(full.unlabelled_secs, 0.0);
        // The labels stop at 2 s, before the contact at [3, 4] s.
        let early: Vec<(f64, bool)> = labels.iter().copied().filter(|(t, _)| *t <= 2.0).collect();
        let cut = evaluate_labelled(&series, &early, rule(0.05));
        assert!(
            (cut.unlabelled_secs - (9.99 - 2.02)).abs() < 1e-6,
            "{}",
            cut.unlabelled_secs
        );
        assert_eq!(
            cut.fa_t, 0.0,
            "the unlabelled contact counted as a false alarm"
        );
        assert!(cut.label_free_secs < 2.0, "{}", cut.label_free_secs);
    }

    #[test]
    fn blips_shorter_than_the_minimum_are_neither_events_nor_label_free_time() {
        let (series, labels) = log();
        let all = evaluate_labelled(&series, &labels, rule(0.0));
        assert_eq!((all.events.len(), all.blips), (3, 0));
        // The blip (0 s) and the 10 ms stretch are shorter than K = 3 samples (20 ms).
        assert_eq!(all.shorter_than_k, 2);
        let kept = evaluate_labelled(&series, &labels, rule(0.05));
        assert_eq!((kept.events.len(), kept.blips), (1, 2));
        assert_eq!(kept.detected_at.len(), 1);
        assert!(kept.detected_at[0].is_some());
        assert_eq!(kept.shorter_than_k, 0);
        // The blips' time (with their grace) is not label-free time either.
        assert!(
            (all.label_free_secs - kept.label_free_secs).abs() < 1e-9,
            "{} s against {} s",
            all.label_free_secs,
            kept.label_free_secs
        );
        let words = label_words(kept.blips, 0.05, kept.shorter_than_k, 3);
        assert!(
            words.contains("2 label stretch(es) shorter than 0.05 s"),
            "{words}"
        );
    }
}
