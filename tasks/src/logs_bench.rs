//! `copre benchmark --logs DIR`: the benchmark's training, calibration and evaluation on logs
//! of any arm (imported with `copre import csv`, or simulated), driven by a user manifest, with
//! contact-label metrics.
//!
//! `DIR/manifest.json` gives each recording a role (`train`, `validation`, `calibration`,
//! `heldout_task`, `heldout_broad`, `contact`) and optionally a `kind` (a motion set): the
//! detector's manifest format. Each method of the profile is trained per seed on the training
//! runs (checkpoints chosen on the validation runs), its threshold calibrated on the calibration
//! runs with `--rule` (per kind under an FA_t budget), and then evaluated:
//! - on the `contact` logs, per labelled event (a stretch of `/ground_truth/contact_label` = 1):
//!   detected when a contact is confirmed within `[onset, end + grace]` with the counter
//!   restarting at the onset; event recall with a 95 % bootstrap CI over events (seed
//!   evaluations grouped per event), latency from the label onset, FA_t over the label-free time;
//! - on the held-out runs: FA_t over the whole run.
//!
//! Nothing is tuned on the contact logs: they are read only to evaluate.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context as _;
use copre_detector::calibrate::{CalibrationRule, ScoreSeries};
use copre_detector::dataset::{MANIFEST_FILE, Manifest, ManifestEntry, Role, RunData};
use copre_detector::evaluate_run;
use copre_detector::metrics::{EvalWindow, RecallCi, TrialOutcome, recall_with_ci};
use copre_detector::operating::{
    FalseAlarmCurve, OperatingPoint, operating_curve, peak_confirmable,
};
use copre_robot::recording::read_ground_truth;
use serde::{Deserialize, Serialize};

use crate::cmd_benchmark::{BenchProfile, this_command};
use crate::cmd_eval::{LabelRule, evaluate_labelled};
use crate::report::harness::{BOOTSTRAP_RESAMPLES, BOOTSTRAP_SEED, train_on};
use crate::report::markdown::{pct1, pct2};
use crate::report::results::{DataRow, Summary, TrainInfo};
use crate::usage;

/// The `format` of the results.json this writes.
pub const LOG_RESULTS_FORMAT: &str = "copre-log-benchmark-results";

/// Settings of a log benchmark.
#[derive(Clone, Debug)]
pub struct LogBenchSettings {
    /// Epoch budget.
    pub profile: BenchProfile,
    /// The methods.
    pub variants: Vec<crate::report::harness::Variant>,
    /// Model seeds.
    pub seeds: Vec<u64>,
    /// The calibration rule.
    pub rule: CalibrationRule,
    /// Grace after an event's end, s.
    pub grace_secs: f64,
    /// Label stretches closer than this are one event, s.
    pub merge_secs: f64,
    /// Label stretches shorter than this are switch blips, not events, s.
    pub min_event_secs: f64,
    /// Accept the recordings' URDF although it fails the physical checks.
    pub allow_nonphysical: bool,
    /// A load at the tool added to the chain of every method (`--payload`).
    pub payload: Option<copre_robot::Payload>,
}

/// The unit of γ in words for the results table.
fn unit_words(unit: &str) -> &str {
    match unit {
        "1" | "" => "none (dimensionless)",
        u => u,
    }
}

/// One method's results.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct LogMethodResult {
    /// Method key.
    pub name: String,
    /// Label in the report.
    pub label: String,
    /// γ per seed, in [`Self::score_unit`].
    pub gammas: Vec<(u64, f64)>,
    /// The unit of the score and γ: `N`, `N·m` or `1` (dimensionless).
    #[serde(default)]
    pub score_unit: String,
    /// Training per seed (empty for the model-based methods).
    pub training: Vec<TrainInfo>,
    /// Labelled events in the contact logs (per seed evaluation: events × seeds).
    pub event_evaluations: usize,
    /// Event recall and its CI.
    pub event_recall: RecallCi,
    /// Latency from the label onset over detected events, ms.
    pub latency_ms: Summary,
    /// Confirmed-alarm fraction of the contact logs' label-free time, mean over seeds.
    pub fa_t_label_free: f64,
    /// Label-free time of the contact logs, s (per seed).
    pub label_free_secs: f64,
    /// Confirmed-alarm fraction of the held-out runs, mean over seeds (`None` without any).
    pub fa_t_heldout: Option<f64>,
    /// Monitored time of the held-out runs, s (per seed).
    pub heldout_secs: f64,
    /// Every labelled event: whether and how fast each seed's model confirmed it.
    #[serde(default)]
    pub events: Vec<EventResult>,
    /// Event recall against FA_t with the threshold swept (absent in older results).
    #[serde(default)]
    pub operating: Option<crate::report::results::OperatingSummary>,
}

/// One labelled event of the contact logs under one method.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct EventResult {
    /// The log.
    pub file: String,
    /// Label onset, s from the log's start.
    pub start_secs: f64,
    /// Label duration, s.
    pub duration_secs: f64,
    /// Seeds whose model confirmed it.
    pub detected_seeds: usize,
    /// Seeds evaluated.
    pub seeds: usize,
    /// Median latency from the onset over the detecting seeds, ms.
    pub latency_ms: Option<f64>,
}

/// Everything a log benchmark writes to results.json.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct LogResults {
    /// [`LOG_RESULTS_FORMAT`].
    pub format: String,
    /// The command that produced it.
    pub command: String,
    /// The data folder.
    pub data_dir: String,
    /// The recordings' robot name.
    pub robot: String,
    /// Profile (epoch budget and methods).
    pub profile: String,
    /// Seeds.
    pub seeds: Vec<u64>,
    /// The calibration rule.
    pub rule: String,
    /// K of the confirmation rule.
    pub k: usize,
    /// Grace after each event, s.
    pub grace_secs: f64,
    /// Merge distance of label stretches, s.
    pub merge_secs: f64,
    /// Stretches shorter than this are switch blips, not events, s.
    #[serde(default)]
    pub min_event_secs: f64,
    /// Label stretches of the contact logs dropped as blips.
    #[serde(default)]
    pub label_blips: usize,
    /// Events of the contact logs shorter than K samples.
    #[serde(default)]
    pub events_shorter_than_k: usize,
    /// Files per role and kind.
    pub data: Vec<DataRow>,
    /// Per method.
    pub methods: Vec<LogMethodResult>,
    /// Wall-clock time, s.
    pub total_secs: f64,
}

/// The runs of a log folder by role.
struct LogData {
    train: Vec<RunData>,
    validation: Vec<RunData>,
    calibration: Vec<RunData>,
    heldout: Vec<RunData>,
    contact: Vec<(RunData, Vec<(f64, bool)>)>,
}

fn read_logs(dir: &Path) -> anyhow::Result<(LogData, Vec<DataRow>)> {
    let mpath = dir.join(MANIFEST_FILE);
    if mpath.exists() && !mpath.is_file() {
        return Err(usage(anyhow::anyhow!(
            "{}: is not a file; --logs needs a manifest file giving each recording a role",
            mpath.display()
        )));
    }
    if !mpath.is_file() {
        return Err(usage(anyhow::anyhow!(
            "{}: not found; --logs needs a manifest giving each recording a role (train, \
             validation, calibration, heldout_task, heldout_broad, contact), see the README",
            mpath.display()
        )));
    }
    let manifest = Manifest::read(&mpath).map_err(usage)?;
    let mut d = LogData {
        train: Vec::new(),
        validation: Vec::new(),
        calibration: Vec::new(),
        heldout: Vec::new(),
        contact: Vec::new(),
    };
    let mut rows: BTreeMap<(String, String), DataRow> = BTreeMap::new();
    let mut joints: Option<(PathBuf, Vec<String>)> = None;
    let mut first_period: Option<f64> = None;
    for (i, e) in manifest.files.iter().enumerate() {
        if e.role == Role::Crossfit {
            continue;
        }
        if e.role != Role::Contact {
            check_contact_free(&mpath, i, e)?;
        }
        let run = RunData::read(&e.path, e.kind.clone()).map_err(usage)?;
        if let Some(note) = run.timing_note() {
            eprintln!("warning: {note}");
        }
        match &joints {
            None => joints = Some((run.path.clone(), run.meta.joint_names.clone())),
            Some((first, names)) if *names != run.meta.joint_names => {
                return Err(usage(anyhow::anyhow!(
                    "{}: joints {}, but {} has {}; one arm per folder",
                    run.path.display(),
                    run.meta.joint_names.join(", "),
                    first.display(),
                    names.join(", ")
                )));
            }
            Some(_) => {}
        }
        // One rate per folder: a model's windows are sample counts at its training rate.
        let period = *first_period.get_or_insert(run.meta.sample_period_secs);
        copre_detector::rate::check_rate(&run.path, run.meta.sample_period_secs, period)
            .map_err(usage)?;
        let used_for = match e.role {
            Role::Train => "training",
            Role::Validation => "checkpoint selection",
            Role::Calibration => "threshold calibration",
            Role::HeldoutTask | Role::HeldoutBroad => "held-out FA_t",
            Role::Contact => "evaluation only (event recall, latency, label-free FA_t)",
            Role::Crossfit => "",
        };
        let kind = e.kind.clone().unwrap_or_else(|| "–".to_owned());
        let row = rows
            .entry((e.role.name().to_owned(), kind.clone()))
            .or_insert_with(|| DataRow {
                role: e.role.name().to_owned(),
                kind,
                files: 0,
                samples: 0,
                secs: 0.0,
                used_for: used_for.to_owned(),
            });
        row.files += 1;
        row.samples += run.samples.len();
        row.secs += match (run.samples.first(), run.samples.last()) {
            (Some(a), Some(b)) => b.state.t_secs - a.state.t_secs,
            _ => 0.0,
        };
        match e.role {
            Role::Train => d.train.push(run),
            Role::Validation => d.validation.push(run),
            Role::Calibration => d.calibration.push(run),
            Role::HeldoutTask | Role::HeldoutBroad => d.heldout.push(run),
            Role::Contact => {
                let gt = read_ground_truth(&e.path).map_err(usage)?;
                if gt.contact_label.is_empty() {
                    return Err(usage(anyhow::anyhow!(
                        "{}: role contact, but no /ground_truth/contact_label channel (give \
                         `copre import csv` a contact column)",
                        e.path.display()
                    )));
                }
                if !gt.contact_label.iter().any(|(_, on)| *on) {
                    return Err(usage(anyhow::anyhow!(
                        "{}: role contact, but its /ground_truth/contact_label never marks a \
                         contact; a contact-free log takes the role heldout_task (or check the \
                         label column of the import)",
                        e.path.display()
                    )));
                }
                d.contact.push((run, gt.contact_label));
            }
            Role::Crossfit => {}
        }
    }
    for (role, n) in [
        ("train", d.train.len()),
        ("validation", d.validation.len()),
        ("calibration", d.calibration.len()),
        ("contact", d.contact.len()),
    ] {
        if n == 0 {
            return Err(usage(anyhow::anyhow!(
                "{}: no recording with role `{role}`; --logs needs train, validation, \
                 calibration and contact recordings",
                mpath.display()
            )));
        }
    }
    Ok((d, rows.into_values().collect()))
}

/// Refuses a contact trial (a recording whose contact label is ever 1) in a role that must be
/// contact-free: training, validation or calibration on it would teach the detector that
/// contact is normal, and held-out FA_t on it would count true detections as false alarms.
fn check_contact_free(manifest: &Path, i: usize, e: &ManifestEntry) -> anyhow::Result<()> {
    let gt = read_ground_truth(&e.path).map_err(usage)?;
    if let Some((t, _)) = gt.contact_label.iter().find(|(_, c)| *c) {
        return Err(usage(anyhow::anyhow!(
            "{}: files[{i}] (`{}`, role {}): the recording's /ground_truth/contact_label \
             marks contact from t = {t:.3} s; expected a contact-free recording for role {} \
             (give a contact trial the role `contact`)",
            manifest.display(),
            e.path.display(),
            e.role.name(),
            e.role.name()
        )));
    }
    Ok(())
}

fn series_of(outs: &[copre_detector::stream::DetectorOutput]) -> ScoreSeries {
    ScoreSeries {
        t_secs: outs.iter().map(|o| o.t_secs).collect(),
        score: outs.iter().map(|o| o.score).collect(),
    }
}

/// What one seed's calibrated model did on the logs.
struct SeedLogEval {
    /// K of the model's rule.
    k: usize,
    /// Per event, in log order: (log, onset s, duration s, latency ms if confirmed).
    events: Vec<(String, f64, f64, Option<f64>)>,
    /// FA_t and time of the contact logs' label-free stretches.
    fa_label_free: (f64, f64),
    /// FA_t and time of the held-out logs (time 0 without any).
    fa_heldout: (f64, f64),
    /// Label blips dropped, events shorter than K samples.
    blips: usize,
    shorter_than_k: usize,
    /// Recall against FA_t with γ swept, its contact-free time, and the calibrated point.
    operating: Vec<OperatingPoint>,
    operating_free_secs: f64,
    calibrated: (f64, f64),
}

/// Scores the contact and held-out logs with a calibrated `artifact` under `rule`.
///
/// # Errors
/// Logs too short for the model; scoring errors naming the file.
fn evaluate_logs(
    d: &LogData,
    chain: &copre_robot::Chain,
    artifact: &copre_detector::ModelArtifact,
    rule: LabelRule,
) -> anyhow::Result<SeedLogEval> {
    let confirm = artifact.config.confirm;
    let mut e = SeedLogEval {
        k: confirm.k,
        events: Vec::new(),
        fa_label_free: (0.0, 0.0),
        fa_heldout: (0.0, 0.0),
        blips: 0,
        shorter_than_k: 0,
        operating: Vec::new(),
        operating_free_secs: 0.0,
        calibrated: (0.0, 0.0),
    };
    let (mut peaks, mut contact_series, mut masks) = (Vec::new(), Vec::new(), Vec::new());
    let mut alarm = 0.0;
    for (run, labels) in &d.contact {
        crate::cmd_detect::check_long_enough(artifact, run)?;
        let outs = evaluate_run(artifact, chain, &run.samples)
            .with_context(|| format!("scoring {}", run.path.display()))?;
        let series = series_of(&outs);
        let lab = evaluate_labelled(&series, labels, rule);
        e.blips += lab.blips;
        e.shorter_than_k += lab.shorter_than_k;
        for (ev, at) in lab.events.iter().zip(&lab.detected_at) {
            let window = EvalWindow {
                t_start_secs: ev.start_secs,
                t_end_secs: ev.end_secs + rule.grace_secs,
            };
            peaks.push(peak_confirmable(&series, confirm.k, window));
            e.events.push((
                run.path.display().to_string(),
                ev.start_secs,
                ev.end_secs - ev.start_secs,
                at.map(|t| (t - ev.start_secs) * 1e3),
            ));
        }
        alarm += lab.fa_t * lab.label_free_secs;
        e.fa_label_free.1 += lab.label_free_secs;
        masks.push(lab.label_free);
        contact_series.push(series);
    }
    e.fa_label_free.0 = alarm / e.fa_label_free.1.max(f64::MIN_POSITIVE);
    let (mut alarm, mut held_series) = (0.0, Vec::new());
    for run in &d.heldout {
        let outs = evaluate_run(artifact, chain, &run.samples)
            .with_context(|| format!("scoring {}", run.path.display()))?;
        let series = series_of(&outs);
        let lab = evaluate_labelled(&series, &[], rule);
        alarm += lab.fa_t * lab.label_free_secs;
        e.fa_heldout.1 += lab.label_free_secs;
        held_series.push(series);
    }
    e.fa_heldout.0 = alarm / e.fa_heldout.1.max(f64::MIN_POSITIVE);
    // The operating curve's FA_t: the held-out logs when there are any, else the contact logs'
    // label-free time, as the results table's.
    let free = if held_series.is_empty() {
        FalseAlarmCurve::new_where(&contact_series, confirm, &|r, i| masks[r][i])
    } else {
        FalseAlarmCurve::new(&held_series, confirm)
    };
    e.operating = operating_curve(&peaks, &free);
    e.operating_free_secs = free.monitored_secs();
    let detected = peaks.iter().flatten().filter(|&&p| p >= rule.gamma).count();
    e.calibrated = (
        free.fa_t(rule.gamma),
        detected as f64 / peaks.len().max(1) as f64,
    );
    Ok(e)
}

/// Trained models by model key and seed, shared by the variants that score one model.
type ModelCache = std::collections::BTreeMap<(String, u64), crate::report::harness::Trained>;

/// Trains, calibrates and evaluates one method over its seeds; also returns its last seed's
/// evaluation (for the labels' counts, which no method changes).
///
/// # Errors
/// Training, calibration and scoring errors.
fn run_method(
    d: &LogData,
    chain: &copre_robot::Chain,
    s: &LogBenchSettings,
    budget: crate::report::harness::TrainBudget,
    (vi, v): (usize, &crate::report::harness::Variant),
    models: &mut ModelCache,
) -> anyhow::Result<(LogMethodResult, Option<SeedLogEval>)> {
    let seeds: Vec<u64> = if v.model.method.is_seeded() {
        s.seeds.clone()
    } else {
        s.seeds.iter().take(1).copied().collect()
    };
    let mut r = LogMethodResult {
        name: v.name.clone(),
        label: v.label.clone(),
        gammas: Vec::new(),
        score_unit: String::new(),
        training: Vec::new(),
        event_evaluations: 0,
        event_recall: recall_with_ci(&[], 1, 0.95, BOOTSTRAP_SEED),
        latency_ms: Summary::default(),
        fa_t_label_free: 0.0,
        label_free_secs: 0.0,
        fa_t_heldout: None,
        heldout_secs: 0.0,
        events: Vec::new(),
        operating: None,
    };
    let mut evals: Vec<SeedLogEval> = Vec::new();
    for (si, &seed) in seeds.iter().enumerate() {
        let step = format!(
            "[{}/{}] {} seed {seed} ({}/{})",
            vi + 1,
            s.variants.len(),
            v.label,
            si + 1,
            seeds.len()
        );
        // Variants that share a model (the same method scored another way) train it once.
        let key = (v.model.key(), seed);
        if !models.contains_key(&key) {
            let trained = train_on(
                &d.train,
                &d.validation,
                chain,
                &v.model,
                seed,
                budget,
                &step,
                crate::report::harness::JobSlot::default(),
            )?;
            models.insert(key.clone(), trained);
        }
        let Some(trained) = models.get(&key) else {
            anyhow::bail!("the model of {} (seed {seed}) was not trained", v.label);
        };
        if v.model.method.is_seeded() {
            r.training.push(trained.info.clone());
        }
        let mut artifact = trained.artifact.clone();
        if let Some(aggregation) = v.aggregation {
            // The joint-space statistics come from the training logs, as b and σ do.
            let runs: Vec<&RunData> = d.train.iter().collect();
            artifact
                .set_aggregation(chain, aggregation, &runs)
                .with_context(|| format!("fitting the {}", aggregation.name()))?;
        }
        let artifact = &mut artifact;
        let mut sets: Vec<(String, Vec<&RunData>)> = Vec::new();
        for run in &d.calibration {
            let name = run.kind.clone().unwrap_or_else(|| "all".to_owned());
            match sets.iter_mut().find(|(n, _)| *n == name) {
                Some((_, runs)) => runs.push(run),
                None => sets.push((name, vec![run])),
            }
        }
        let gamma = artifact
            .calibrate(chain, &sets, s.rule)
            .with_context(|| format!("calibrating {} (seed {seed})", v.label))?
            .gamma;
        r.gammas.push((seed, gamma));
        r.score_unit = crate::cmd_detect::artifact_score_unit(artifact).to_owned();
        let confirm = artifact.config.confirm;
        let rule = LabelRule {
            gamma,
            k: confirm.k,
            skip_secs: confirm.skip_secs,
            grace_secs: s.grace_secs,
            merge_secs: s.merge_secs,
            min_event_secs: s.min_event_secs,
        };
        evals.push(evaluate_logs(d, chain, artifact, rule)?);
        eprintln!(
            "{step}: threshold γ = {}, evaluated",
            crate::cmd_detect::with_unit(gamma, 4, &r.score_unit)
        );
    }
    summarise_logs(&mut r, &evals);
    Ok((r, evals.pop()))
}

/// Pools the seeds' evaluations into `r`.
fn summarise_logs(r: &mut LogMethodResult, evals: &[SeedLogEval]) {
    let n = evals.len().max(1) as f64;
    let mut outcomes = Vec::new();
    let mut latencies = Vec::new();
    for e in evals {
        for (i, (file, _, _, latency)) in e.events.iter().enumerate() {
            outcomes.push(TrialOutcome {
                trial: format!("{file}#{i}"),
                level: 0.0,
                detected: latency.is_some(),
            });
            latencies.extend(*latency);
        }
    }
    r.events = evals
        .first()
        .map(|first| {
            first
                .events
                .iter()
                .enumerate()
                .map(|(i, (file, start_secs, duration_secs, _))| {
                    let lat: Vec<Option<f64>> = evals
                        .iter()
                        .filter_map(|e| e.events.get(i).map(|x| x.3))
                        .collect();
                    let found: Vec<f64> = lat.iter().flatten().copied().collect();
                    EventResult {
                        file: file.clone(),
                        start_secs: *start_secs,
                        duration_secs: *duration_secs,
                        detected_seeds: found.len(),
                        seeds: lat.len(),
                        latency_ms: Summary::of(&found).median,
                    }
                })
                .collect()
        })
        .unwrap_or_default();
    r.event_evaluations = outcomes.len();
    r.event_recall = recall_with_ci(&outcomes, BOOTSTRAP_RESAMPLES, 0.95, BOOTSTRAP_SEED);
    r.latency_ms = Summary::of(&latencies);
    r.fa_t_label_free = evals.iter().map(|e| e.fa_label_free.0).sum::<f64>() / n;
    r.label_free_secs = evals.last().map_or(0.0, |e| e.fa_label_free.1);
    r.heldout_secs = evals.last().map_or(0.0, |e| e.fa_heldout.1);
    r.fa_t_heldout =
        (r.heldout_secs > 0.0).then(|| evals.iter().map(|e| e.fa_heldout.0).sum::<f64>() / n);
    let curves: Vec<Vec<OperatingPoint>> = evals.iter().map(|e| e.operating.clone()).collect();
    let calibrated = vec![(
        "calibrated".to_owned(),
        evals.iter().map(|e| e.calibrated.0).sum::<f64>() / n,
        evals.iter().map(|e| e.calibrated.1).sum::<f64>() / n,
    )];
    let free_secs = evals.iter().map(|e| e.operating_free_secs).sum::<f64>() / n;
    r.operating = Some(crate::report::harness::pool_operating(
        &curves, calibrated, free_secs,
    ));
}

/// Runs the benchmark on the log folder `dir` into `out`.
///
/// # Errors
/// Usage errors for a bad folder or manifest; training and scoring errors.
pub fn run(dir: &Path, out: &Path, s: &LogBenchSettings) -> anyhow::Result<ExitCode> {
    let start = Instant::now();
    let (d, data) = read_logs(dir)?;
    let options = copre_robot::ChainOptions::default().with_allow_nonphysical(s.allow_nonphysical);
    let chain = crate::cmd_detect::chain_of(&d.train[0], None, None, options)?;
    let chain = match &s.payload {
        Some(p) => {
            eprintln!(
                "payload: {} in every method's chain (--payload)",
                copre_tasks::cli::payload_words(p)
            );
            chain.with_payload(p)
        }
        None => chain,
    };
    eprintln!(
        "logs: {} training, {} validation, {} calibration, {} held-out, {} contact recordings \
         of `{}`",
        d.train.len(),
        d.validation.len(),
        d.calibration.len(),
        d.heldout.len(),
        d.contact.len(),
        d.train[0].meta.robot
    );
    let budget = s.profile.budget();
    let mut results = Vec::new();
    let mut k_rule = 3;
    // The labels' blips and short events: the same for every method (one K for all).
    let (mut label_blips, mut events_shorter_than_k) = (0, 0);
    let mut models = ModelCache::new();
    for (vi, v) in s.variants.iter().enumerate() {
        let (r, last) = run_method(&d, &chain, s, budget, (vi, v), &mut models)?;
        if let Some(e) = last {
            k_rule = e.k;
            (label_blips, events_shorter_than_k) = (e.blips, e.shorter_than_k);
        }
        results.push(r);
    }
    let res = LogResults {
        format: LOG_RESULTS_FORMAT.to_owned(),
        command: this_command(),
        data_dir: dir.display().to_string(),
        robot: d.train[0].meta.robot.clone(),
        profile: s.profile.name().to_owned(),
        seeds: s.seeds.clone(),
        rule: s.rule.to_string(),
        k: k_rule,
        grace_secs: s.grace_secs,
        merge_secs: s.merge_secs,
        min_event_secs: s.min_event_secs,
        label_blips,
        events_shorter_than_k,
        data,
        methods: results,
        total_secs: start.elapsed().as_secs_f64(),
    };
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let json = serde_json::to_string_pretty(&res).context("serialising results.json")?;
    crate::report::write_atomically(&out.join("results.json"), &(json + "\n"))?;
    let methods: Vec<(String, &crate::report::results::OperatingSummary)> = res
        .methods
        .iter()
        .filter_map(|m| m.operating.as_ref().map(|o| (m.label.clone(), o)))
        .collect();
    if !methods.is_empty() {
        let plots = out.join("plots");
        std::fs::create_dir_all(&plots).with_context(|| format!("creating {}", plots.display()))?;
        let fig = crate::report::figures::operating_figure_of(
            &res.robot,
            &format!(
                "your logs, profile {}, mean over seeds {}; FA_t over {}; markers: the \
                 calibrated thresholds",
                res.profile,
                crate::report::markdown::join_seeds(&res.seeds),
                operating_free_words(&res)
            ),
            "event recall over the contact logs (%)",
            &methods,
        );
        crate::report::plot::save(&fig, &plots.join("operating.png"))?;
    }
    crate::report::write_atomically(&out.join("report.md"), &render(&res))?;
    for m in &res.methods {
        println!(
            "{:<24} event recall {:>5} % (95 % CI {}–{} %) over {} event evaluations, FA_t label-free {} % \
             held-out {} %",
            m.label,
            pct1(m.event_recall.recall),
            pct1(m.event_recall.lo),
            pct1(m.event_recall.hi),
            m.event_evaluations,
            pct2(m.fa_t_label_free),
            m.fa_t_heldout.map_or_else(|| "–".to_owned(), pct2)
        );
    }
    println!(
        "wrote {} and {} in {:.1} s",
        out.join("report.md").display(),
        out.join("results.json").display(),
        res.total_secs
    );
    Ok(ExitCode::SUCCESS)
}

fn opt0(v: Option<f64>) -> String {
    v.map_or_else(|| "–".to_owned(), |x| format!("{x:.0}"))
}

/// What the operating curve's FA_t is measured over, in words.
fn operating_free_words(r: &LogResults) -> &'static str {
    if r.methods.iter().any(|m| m.fa_t_heldout.is_some()) {
        "the held-out logs"
    } else {
        "the contact logs' label-free time (no held-out logs)"
    }
}

/// Recall at equal false-alarm time, one row per method.
fn operating_rows(s: &mut String, r: &LogResults) {
    let rows: Vec<(&str, &crate::report::results::OperatingSummary)> = r
        .methods
        .iter()
        .filter_map(|m| m.operating.as_ref().map(|o| (m.label.as_str(), o)))
        .collect();
    let Some((_, first)) = rows.first() else {
        return;
    };
    let _ = writeln!(
        s,
        "\n## Recall at equal false-alarm time\n\nEach method's threshold swept freely (no \
         calibration): event recall against FA_t over {} ({:.0} s per seed), the best recall \
         whose FA_t is at most the budget; mean over seeds (lowest–highest). \
         `plots/operating.png` draws the curves; the last column is the calibrated threshold's \
         point on the same axes.\n",
        operating_free_words(r),
        first.free_secs
    );
    crate::report::markdown::operating_rows(
        s,
        &rows,
        "event recall",
        &[("calibrated", "calibrated γ: FA_t, recall")],
    );
}

/// One row per labelled event, one column per method: the median latency over the seeds that
/// confirmed it, and how many did.
fn event_table(s: &mut String, r: &LogResults) {
    let Some(first) = r.methods.first() else {
        return;
    };
    if first.events.is_empty() {
        return;
    }
    let _ = writeln!(
        s,
        "\n## Per event\n\nLatency from the labelled onset, median over the seeds that \
         confirmed the event (seeds confirming / seeds); `missed`: no seed did.\n"
    );
    let mut head = "| log | onset (s) | duration (s) |".to_owned();
    let mut rule = "|---|---:|---:|".to_owned();
    for m in &r.methods {
        let _ = write!(head, " {} |", m.label);
        rule.push_str("---:|");
    }
    let _ = writeln!(s, "{head}\n{rule}");
    for (i, e) in first.events.iter().enumerate() {
        let mut row = format!(
            "| {} | {:.2} | {:.2} |",
            std::path::Path::new(&e.file)
                .file_name()
                .map_or_else(|| e.file.clone(), |n| n.to_string_lossy().into_owned()),
            e.start_secs,
            e.duration_secs
        );
        for m in &r.methods {
            let cell = match m.events.get(i) {
                Some(x) => match x.latency_ms {
                    Some(l) => format!("{l:.0} ms ({}/{})", x.detected_seeds, x.seeds),
                    None => format!("missed (0/{})", x.seeds),
                },
                None => "–".to_owned(),
            };
            let _ = write!(row, " {cell} |");
        }
        let _ = writeln!(s, "{row}");
    }
}

/// report.md of a log benchmark.
pub fn render(r: &LogResults) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# copre benchmark on logs: {}\n", r.robot);
    let _ = writeln!(s, "## Commands\n\n```\n{}\n```\n", r.command);
    let _ = writeln!(
        s,
        "## Data and what it was used for\n\nFolder `{}`. Nothing is tuned on the contact \
         logs: thresholds come only from the calibration recordings.\n",
        r.data_dir
    );
    crate::report::markdown::data_table(&mut s, &r.data);
    let _ = writeln!(
        s,
        "\n## Settings\n\nProfile {}, seeds {}, calibration rule {} (per kind), K = {}. An \
         event is a stretch of contact label (stretches closer than {} s merged); it is detected \
         when a contact is confirmed from its onset to {} s after its end, the confirmation \
         counter restarting at the onset; latency runs from the labelled onset. FA_t: \
         confirmed-alarm fraction of the label-free time (outside each event and its grace, \
         after each log's unmonitored start). Labels: {}.\n",
        r.profile,
        crate::report::markdown::join_seeds(&r.seeds),
        r.rule,
        r.k,
        r.merge_secs,
        r.grace_secs,
        crate::cmd_eval::label_words(
            r.label_blips,
            r.min_event_secs,
            r.events_shorter_than_k,
            r.k
        )
    );
    let _ = writeln!(s, "## Results\n");
    let _ = writeln!(
        s,
        "| method | mean γ | event evaluations | event recall (%) | 95 % CI (%) | latency median (ms) | 10–90 % (ms) | FA_t label-free (%) | FA_t held-out (%) | unit of γ |\n\
         |---|---:|---:|---:|---:|---:|---:|---:|---:|---|"
    );
    for m in &r.methods {
        let mean_gamma =
            m.gammas.iter().map(|(_, g)| g).sum::<f64>() / m.gammas.len().max(1) as f64;
        let _ = writeln!(
            s,
            "| {} | {:.4} | {} | {} | {}–{} | {} | {}–{} | {} | {} | {} |",
            m.label,
            mean_gamma,
            m.event_evaluations,
            pct1(m.event_recall.recall),
            pct1(m.event_recall.lo),
            pct1(m.event_recall.hi),
            opt0(m.latency_ms.median),
            opt0(m.latency_ms.p10),
            opt0(m.latency_ms.p90),
            pct2(m.fa_t_label_free),
            m.fa_t_heldout.map_or_else(|| "–".to_owned(), pct2),
            unit_words(&m.score_unit)
        );
    }
    operating_rows(&mut s, r);
    event_table(&mut s, r);
    let _ = writeln!(s, "\n## Training\n");
    let _ = writeln!(
        s,
        "| method | seed | γ | epochs | best epoch | best validation loss | time (s) |\n|---|---:|---:|---:|---:|---:|---:|"
    );
    for m in &r.methods {
        for (i, (seed, g)) in m.gammas.iter().enumerate() {
            match m.training.get(i) {
                Some(t) => {
                    let _ = writeln!(
                        s,
                        "| {} | {seed} | {} | {} | {} | {:.5} | {:.1} |",
                        m.label,
                        crate::cmd_detect::with_unit(*g, 4, &m.score_unit),
                        t.epochs,
                        t.best_epoch,
                        t.best_val_loss,
                        t.secs
                    );
                }
                None => {
                    let _ = writeln!(
                        s,
                        "| {} | {seed} | {} | – | – | – | – |",
                        m.label,
                        crate::cmd_detect::with_unit(*g, 4, &m.score_unit)
                    );
                }
            }
        }
    }
    let _ = writeln!(s, "\nTotal time {:.1} s.", r.total_secs);
    s
}
