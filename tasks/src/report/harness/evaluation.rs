//! Scoring and evaluating one seed's model: thresholds per split, the contact trials in their
//! windows, held-out FA_t, the operating curve and the calibration's predicted FA_t.

use std::collections::BTreeMap;

use anyhow::Context as _;
use copre_detector::calibrate::{CalibrationRule, ConfirmRule, ScoreSeries, calibrate_threshold};
use copre_detector::fa_prediction::{PredictionConfig, predict_false_alarms};
use copre_detector::metrics::{
    EvalWindow, TrialOutcome, detection_in_window, false_alarm_fraction_where,
};
use copre_detector::operating::{
    FalseAlarmCurve, OperatingPoint, operating_curve, peak_confirmable,
};
use copre_detector::score::Aggregation;
use copre_detector::{DetectorOutput, ModelArtifact, evaluate_run, evaluate_session};
use copre_robot::recording::GroundTruth;
use copre_robot::{Chain, Sample};

use crate::report::results::{GammaRecord, TrialTrace};

use super::{
    ContactTrial, Dataset, G1_WINDOW_SECS, PLOT_RANGE_SECS, PLOT_SPEED_M_S, TRACE_MARGIN_SECS,
    Variant, contact_intervals, trace_files,
};

/// A scored run: its score series and f̂ per sample.
pub struct ScoredRun {
    /// Times and scores.
    pub series: ScoreSeries,
    /// f̂ (base frame), N.
    pub force: Vec<Option<[f64; 3]>>,
    /// The likely link of the residual at each scored sample (time, link name): the
    /// link-contact trials' only, empty for the other runs.
    pub links: Vec<(f64, String)>,
}

/// Scores every evaluation run with `artifact` under `aggregation`.
///
/// # Errors
/// The detector's evaluation errors.
pub fn score_all(
    ds: &Dataset,
    artifact: &ModelArtifact,
    aggregation: Aggregation,
) -> anyhow::Result<BTreeMap<String, ScoredRun>> {
    let mut a = artifact.clone();
    a.config.aggregation = aggregation;
    a.config.calibration = None;
    let scored = |outs: Vec<DetectorOutput>| ScoredRun {
        series: ScoreSeries {
            t_secs: outs.iter().map(|o| o.t_secs).collect(),
            score: outs.iter().map(|o| o.score).collect(),
        },
        force: outs.iter().map(|o| o.force_world_n).collect(),
        links: Vec::new(),
    };
    let mut out = BTreeMap::new();
    for (file, run) in &ds.eval {
        if ds.later.order.contains(file) {
            continue;
        }
        let outs =
            evaluate_run(&a, &ds.chain, &run.samples).with_context(|| format!("scoring {file}"))?;
        let mut s = scored(outs);
        if ds.link.iter().any(|(_, t)| t.file == *file) {
            s.links = likely_links(&a, &ds.chain, &run.samples)
                .with_context(|| format!("isolating {file}"))?;
        }
        out.insert(file.clone(), s);
    }
    // The later session's runs one after another, as a detector that kept running would see
    // them (a tracked bias carries over; otherwise the same as one run at a time).
    let session: Vec<(&String, &[Sample])> = ds
        .later
        .order
        .iter()
        .filter_map(|f| ds.eval.get(f).map(|r| (f, &r.samples[..])))
        .collect();
    let recordings: Vec<&[Sample]> = session.iter().map(|(_, s)| *s).collect();
    let outs = evaluate_session(&a, &ds.chain, &recordings).context("scoring the later session")?;
    for ((file, _), o) in session.into_iter().zip(outs) {
        out.insert(file.clone(), scored(o));
    }
    Ok(out)
}

/// The likely link ([`copre_detector::isolate::likely_link`]) of the model's bias-corrected
/// residual at every sample it predicts, with the sample's time.
fn likely_links(
    artifact: &ModelArtifact,
    chain: &Chain,
    samples: &[Sample],
) -> anyhow::Result<Vec<(f64, String)>> {
    let residuals = copre_detector::stream::run_residuals(artifact, chain, samples)?;
    Ok(residuals
        .into_iter()
        .filter_map(|(i, r)| {
            let fit =
                crate::cmd_detect::likely_link_of(artifact, chain, &samples[i].state.q_rad, &r)?;
            Some((samples[i].state.t_secs, fit.link))
        })
        .collect())
}

/// The set a contact trial belongs to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TrialSet {
    /// The protocol's contact trials (the paper's metrics).
    Protocol,
    /// At a speed not in the training data.
    UnseenSpeed,
    /// With a payload of this mass (kg) that no model knows about.
    Payload(f64),
    /// A link other than the end effector meets the obstacle.
    Link,
    /// In a later session, with the motors warm.
    Later,
}

/// One evaluation of one trial.
#[derive(Clone, Debug)]
pub struct Evaluation {
    /// The trial's outcome.
    pub outcome: TrialOutcome,
    /// Which set of trials it belongs to.
    pub set: TrialSet,
    /// Latency from the contact onset, s.
    pub latency_secs: Option<f64>,
    /// True force magnitude at the detection, N.
    pub true_force_n: Option<f64>,
    /// Angle between f̂ and the true force at the detection, degrees.
    pub angle_deg: Option<f64>,
    /// Normalised score on the plot grid (plot-speed trials of the protocol only).
    pub trace: Option<Vec<f64>>,
    /// The likely link at the detection (link-contact trials only).
    pub named_link: Option<String>,
}

/// Everything one seed of one variant gives.
pub struct SeedEval {
    /// Thresholds per split.
    pub gammas: Vec<GammaRecord>,
    /// Evaluations per calibration (`task`, `combined`).
    pub evals: [Vec<Evaluation>; 2],
    /// Held-out (task, broad) FA_t per calibration, pooled over splits.
    pub fa_t: [(f64, f64); 2],
    /// FA_t of the payload runs per calibration: (payload kg, FA_t), pooled over splits.
    pub payload_fa_t: [Vec<(f64, f64)>; 2],
    /// The raw scores of the [`trace_files`] trials.
    pub traces: Vec<TrialTrace>,
    /// Recall against pooled held-out FA_t as γ sweeps.
    pub operating: Vec<OperatingPoint>,
    /// The same over the link-contact trials (empty without them).
    pub link_operating: Vec<OperatingPoint>,
    /// The pooled held-out FA_t at each calibration's thresholds (`task`, `combined`).
    pub calibrated_fa_t: [f64; 2],
    /// The pooled held-out contact-free time, s.
    pub free_secs: f64,
    /// Predicted FA_t and its interval per calibration (`task`, `combined`), means over splits.
    pub predicted: [(f64, f64, f64); 2],
    /// FA_t of the later session's (task-matched, broad, all) contact-free runs per
    /// calibration, pooled over splits (zeros without a later session).
    pub later_fa_t: [(f64, f64, f64); 2],
}

/// The payload masses of the data's payload-change runs, kg, ascending.
pub(super) fn payload_masses(ds: &Dataset) -> Vec<f64> {
    let mut kg: Vec<f64> = ds
        .payload
        .iter()
        .map(|(k, _)| *k)
        .chain(ds.payload_free.iter().map(|(k, _)| *k))
        .collect();
    kg.sort_by(f64::total_cmp);
    kg.dedup();
    kg
}

/// The true force at `t` (the latest wrench sample at or before it).
fn true_force_at(gt: &GroundTruth, t: f64) -> Option<[f64; 3]> {
    let w = &gt.contact_wrench;
    let i = w.partition_point(|(tw, _, _)| *tw <= t);
    (i > 0).then(|| w[i - 1].1)
}

fn norm3(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

fn angle_deg(a: [f64; 3], b: [f64; 3]) -> Option<f64> {
    let (na, nb) = (norm3(a), norm3(b));
    if na <= 0.0 || nb <= 0.0 || !na.is_finite() || !nb.is_finite() {
        return None;
    }
    let c = ((a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) / (na * nb)).clamp(-1.0, 1.0);
    Some(c.acos().to_degrees())
}

/// The plot grid: times relative to t_ref, s, at the sample period.
pub fn plot_grid(period_secs: f64) -> Vec<f64> {
    let (a, b) = PLOT_RANGE_SECS;
    let n = ((b - a) / period_secs).round() as usize;
    (0..=n).map(|i| a + i as f64 * period_secs).collect()
}

/// Linear interpolation of the normalised score onto `grid` (relative to `t_ref`); NaN where
/// the run has no score.
fn trace(series: &ScoreSeries, gamma: f64, t_ref: f64, grid: &[f64]) -> Vec<f64> {
    let t = &series.t_secs;
    grid.iter()
        .map(|g| {
            let x = t_ref + g;
            let i = t.partition_point(|v| *v <= x);
            if i == 0 || i >= t.len() {
                return f64::NAN;
            }
            match (series.score[i - 1], series.score[i]) {
                (Some(a), Some(b)) => {
                    let w = (x - t[i - 1]) / (t[i] - t[i - 1]).max(1e-12);
                    (a + (b - a) * w) / gamma
                }
                _ => f64::NAN,
            }
        })
        .collect()
}

/// `series` with scores divided by γ (for pooling FA_t over folds at threshold 1).
fn normalised(series: &ScoreSeries, gamma: f64) -> ScoreSeries {
    ScoreSeries {
        t_secs: series.t_secs.clone(),
        score: series.score.iter().map(|s| s.map(|v| v / gamma)).collect(),
    }
}

/// Calibrates and evaluates one seed of a variant on its scored runs.
pub fn evaluate_seed(
    ds: &Dataset,
    scored: &BTreeMap<String, ScoredRun>,
    variant: &Variant,
    seed: u64,
    confirm: ConfirmRule,
) -> SeedEval {
    let rule = variant.rule.unwrap_or_else(|| ds.default_rule());
    let g1_secs = variant.g1_window_secs.unwrap_or(G1_WINDOW_SECS);
    let grid = plot_grid(ds.manifest.sample_period_secs);
    let set = |files: &[String]| -> Vec<ScoreSeries> {
        files
            .iter()
            .filter_map(|f| scored.get(f).map(|s| s.series.clone()))
            .collect()
    };
    let mut gammas = Vec::new();
    let mut evals: [Vec<Evaluation>; 2] = [Vec::new(), Vec::new()];
    let mut held: [(Vec<ScoreSeries>, Vec<ScoreSeries>); 2] = Default::default();
    let mut payload_held: [Vec<(f64, ScoreSeries)>; 2] = Default::default();
    let mut later_held: [(Vec<ScoreSeries>, Vec<ScoreSeries>); 2] = Default::default();
    let mut traces = Vec::new();
    let trace_set = trace_files(ds);
    let (operating, link_operating, free_secs) = operating_of(ds, scored, confirm, g1_secs);
    let mut predicted = [(0.0, 0.0, 0.0); 2];
    for split in &ds.splits {
        let g_t =
            calibrate_threshold(&[set(&split.cal_task)], rule, confirm).max(f64::MIN_POSITIVE);
        let g_br =
            calibrate_threshold(&[set(&split.cal_broad)], rule, confirm).max(f64::MIN_POSITIVE);
        let g_b = g_t.max(g_br);
        let share = 1.0 / ds.splits.len().max(1) as f64;
        let p = predict_split(set(&split.cal_task), set(&split.cal_broad), rule, confirm);
        for (c, (fa, lo, hi)) in p.into_iter().enumerate() {
            predicted[c].0 += share * fa;
            predicted[c].1 += share * lo;
            predicted[c].2 += share * hi;
        }
        gammas.push(GammaRecord {
            seed,
            fold: split.fold,
            gamma_t: g_t,
            gamma_br: g_br,
            gamma_b: g_b,
        });
        for &i in &split.contact {
            let t = &ds.contact[i];
            if let Some(s) = scored.get(&t.file).filter(|_| trace_set.contains(&t.file)) {
                let window = ds.window(t, g1_secs);
                traces.push(trial_trace(
                    ds,
                    t,
                    s,
                    (seed, split.fold),
                    (g_t, g_b),
                    confirm.k,
                    window,
                ));
            }
        }
        for (c, gamma) in [g_t, g_b].into_iter().enumerate() {
            for f in &split.heldout_task {
                if let Some(s) = scored.get(f) {
                    held[c].0.push(normalised(&s.series, gamma));
                }
            }
            for f in &split.heldout_broad {
                if let Some(s) = scored.get(f) {
                    held[c].1.push(normalised(&s.series, gamma));
                }
            }
            for (kg, f) in &ds.payload_free {
                if let Some(s) = scored.get(f) {
                    payload_held[c].push((*kg, normalised(&s.series, gamma)));
                }
            }
            for (files, into) in [
                (&ds.later.task, &mut later_held[c].0),
                (&ds.later.broad, &mut later_held[c].1),
            ] {
                into.extend(
                    files
                        .iter()
                        .filter_map(|f| scored.get(f))
                        .map(|s| normalised(&s.series, gamma)),
                );
            }
            let trials = split
                .contact
                .iter()
                .map(|&i| (TrialSet::Protocol, &ds.contact[i]))
                .chain(ds.unseen.iter().map(|t| (TrialSet::UnseenSpeed, t)))
                .chain(ds.payload.iter().map(|(kg, t)| (TrialSet::Payload(*kg), t)))
                .chain(ds.link.iter().map(|(_, t)| (TrialSet::Link, t)))
                .chain(ds.later.contact.iter().map(|t| (TrialSet::Later, t)));
            for (set, t) in trials {
                if let Some(s) = scored.get(&t.file) {
                    let window = ds.window(t, g1_secs);
                    evals[c].push(evaluate_trial(
                        ds,
                        (set, t),
                        s,
                        gamma,
                        confirm.k,
                        window,
                        &grid,
                    ));
                }
            }
        }
    }
    let fa = |c: usize| {
        let one = |v: &Vec<ScoreSeries>| {
            false_alarm_fraction_where(v, 1.0, confirm.k, confirm.skip_secs, &|_, _| true)
        };
        (one(&held[c].0), one(&held[c].1))
    };
    let payload_fa = |c: usize| -> Vec<(f64, f64)> {
        payload_masses(ds)
            .into_iter()
            .map(|kg| {
                let runs: Vec<ScoreSeries> = payload_held[c]
                    .iter()
                    .filter(|(k, _)| *k == kg)
                    .map(|(_, s)| s.clone())
                    .collect();
                let fa = false_alarm_fraction_where(
                    &runs,
                    1.0,
                    confirm.k,
                    confirm.skip_secs,
                    &|_, _| true,
                );
                (kg, fa)
            })
            .collect()
    };
    let fa_of = |runs: &[ScoreSeries]| {
        false_alarm_fraction_where(runs, 1.0, confirm.k, confirm.skip_secs, &|_, _| true)
    };
    let pooled = |c: usize| {
        let all: Vec<ScoreSeries> = held[c].0.iter().chain(&held[c].1).cloned().collect();
        fa_of(&all)
    };
    let later_fa = |c: usize| {
        let (task, broad) = &later_held[c];
        let all: Vec<ScoreSeries> = task.iter().chain(broad).cloned().collect();
        (fa_of(task), fa_of(broad), fa_of(&all))
    };
    SeedEval {
        gammas,
        fa_t: [fa(0), fa(1)],
        payload_fa_t: [payload_fa(0), payload_fa(1)],
        evals,
        traces,
        operating,
        link_operating,
        calibrated_fa_t: [pooled(0), pooled(1)],
        free_secs,
        predicted,
        later_fa_t: [later_fa(0), later_fa(1)],
    }
}

/// The operating curves of one seed's scores: each protocol trial's (and each link-contact
/// trial's) peak confirmable score against the held-out runs (task-matched and broad, each
/// once), and their time, s.
fn operating_of(
    ds: &Dataset,
    scored: &BTreeMap<String, ScoredRun>,
    confirm: ConfirmRule,
    g1_secs: f64,
) -> (Vec<OperatingPoint>, Vec<OperatingPoint>, f64) {
    let mut peaks = Vec::new();
    let mut free_files: Vec<&String> = Vec::new();
    for split in &ds.splits {
        for &i in &split.contact {
            let t = &ds.contact[i];
            if let Some(s) = scored.get(&t.file) {
                peaks.push(peak_confirmable(
                    &s.series,
                    confirm.k,
                    ds.window(t, g1_secs),
                ));
            }
        }
        for f in split.heldout_task.iter().chain(&split.heldout_broad) {
            if !free_files.contains(&f) {
                free_files.push(f);
            }
        }
    }
    let free: Vec<ScoreSeries> = free_files
        .iter()
        .filter_map(|f| scored.get(*f).map(|s| s.series.clone()))
        .collect();
    let curve = FalseAlarmCurve::new(&free, confirm);
    let link_peaks: Vec<_> = ds
        .link
        .iter()
        .filter_map(|(_, t)| {
            let s = scored.get(&t.file)?;
            Some(peak_confirmable(
                &s.series,
                confirm.k,
                ds.window(t, g1_secs),
            ))
        })
        .collect();
    let link = if link_peaks.is_empty() {
        Vec::new()
    } else {
        operating_curve(&link_peaks, &curve)
    };
    (
        operating_curve(&peaks, &curve),
        link,
        curve.monitored_secs(),
    )
}

/// What a split's calibration predicts for new contact-free data, (FA_t, interval low, high):
/// γ_T from the task-matched set alone, γ_B from both sets resampled together.
fn predict_split(
    task: Vec<ScoreSeries>,
    broad: Vec<ScoreSeries>,
    rule: CalibrationRule,
    confirm: ConfirmRule,
) -> [(f64, f64, f64); 2] {
    let one = |sets: &[Vec<ScoreSeries>]| {
        let p = predict_false_alarms(sets, rule, confirm, PredictionConfig::default());
        (p.fa_t, p.fa_t_interval.0, p.fa_t_interval.1)
    };
    let task_only = one(std::slice::from_ref(&task));
    [task_only, one(&[task, broad])]
}

/// The score trace of one plotted trial, with both thresholds and where each confirmed.
fn trial_trace(
    ds: &Dataset,
    t: &ContactTrial,
    s: &ScoredRun,
    (seed, fold): (u64, Option<usize>),
    (g_t, g_b): (f64, f64),
    k: usize,
    window: EvalWindow,
) -> TrialTrace {
    let (from, to) = (
        t.t_ref_secs - TRACE_MARGIN_SECS.0,
        t.push_end_secs + TRACE_MARGIN_SECS.1,
    );
    let keep: Vec<usize> = (0..s.series.t_secs.len())
        .filter(|&i| (from..=to).contains(&s.series.t_secs[i]))
        .collect();
    TrialTrace {
        file: t.file.clone(),
        level_n: t.f_ref_n,
        speed_m_s: t.speed_m_s,
        seed,
        fold,
        t_secs: keep.iter().map(|&i| s.series.t_secs[i]).collect(),
        score: keep.iter().map(|&i| s.series.score[i]).collect(),
        gamma_t: g_t,
        gamma_b: g_b,
        t_ref_secs: t.t_ref_secs,
        push_end_secs: t.push_end_secs,
        contact_secs: ds
            .truth
            .get(&t.file)
            .map(|gt| contact_intervals(&gt.contact_label))
            .unwrap_or_default(),
        detected_task_secs: detection_in_window(&s.series, g_t, k, window),
        detected_combined_secs: detection_in_window(&s.series, g_b, k, window),
    }
}

/// One contact trial at threshold `gamma`: detected or not, latency from the engine's first
/// contact, the true force and f̂'s angle at the confirmation, and the plot trace.
fn evaluate_trial(
    ds: &Dataset,
    (set, t): (TrialSet, &ContactTrial),
    s: &ScoredRun,
    gamma: f64,
    k: usize,
    window: EvalWindow,
    grid: &[f64],
) -> Evaluation {
    let at = detection_in_window(&s.series, gamma, k, window);
    let (mut true_force_n, mut angle) = (None, None);
    if let (Some(ta), Some(gt)) = (at, ds.truth.get(&t.file))
        && let Some(f_true) = true_force_at(gt, ta)
    {
        true_force_n = Some(norm3(f_true));
        let i = s.series.t_secs.partition_point(|v| *v < ta);
        if let Some(Some(f_hat)) = s.force.get(i) {
            angle = angle_deg(*f_hat, f_true);
        }
    }
    let plot = set == TrialSet::Protocol && (t.speed_m_s - PLOT_SPEED_M_S).abs() < 1e-9;
    Evaluation {
        outcome: TrialOutcome {
            trial: t.file.clone(),
            level: t.f_ref_n,
            detected: at.is_some(),
        },
        set,
        latency_secs: match (at, t.onset_secs) {
            (Some(a), Some(o)) => Some(a - o),
            _ => None,
        },
        true_force_n,
        angle_deg: angle,
        trace: plot.then(|| trace(&s.series, gamma, t.t_ref_secs, grid)),
        named_link: at.and_then(|ta| {
            let i = s.links.partition_point(|(t, _)| *t < ta);
            s.links.get(i).map(|(_, l)| l.clone())
        }),
    }
}
