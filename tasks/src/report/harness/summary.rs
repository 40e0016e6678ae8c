//! Pooling the seeds of a variant into its result.

use copre_detector::metrics::{TrialOutcome, detection_rates, f90, recall_with_ci};
use copre_detector::operating::{OperatingPoint, REPORTED_BUDGETS, recall_at};

use crate::report::results::{
    CalibrationResult, Curve, GammaRecord, GroundTruthResult, LaterResult, LinkResult,
    MethodResult, OperatingSummary, PayloadResult, PredictedFa, Summary, TrainInfo,
};

use super::evaluation::payload_masses;
use super::{
    BOOTSTRAP_RESAMPLES, BOOTSTRAP_SEED, Dataset, Evaluation, F90_RATE, SeedEval, TrialSet,
    Variant, plot_grid,
};

/// Calibration `c`'s predicted FA_t against the held-out runs' measured FA_t, over the seeds:
/// γ_T against the held-out task-matched runs, γ_B against all held-out runs pooled.
fn predicted_fa(per_seed: &[SeedEval], c: usize) -> PredictedFa {
    let n = per_seed.len().max(1) as f64;
    let measured = |s: &SeedEval| {
        if c == 0 {
            s.fa_t[0].0
        } else {
            s.calibrated_fa_t[1]
        }
    };
    PredictedFa {
        fa_t: per_seed.iter().map(|s| s.predicted[c].0).sum::<f64>() / n,
        interval: (
            per_seed.iter().map(|s| s.predicted[c].1).sum::<f64>() / n,
            per_seed.iter().map(|s| s.predicted[c].2).sum::<f64>() / n,
        ),
        measured: per_seed.iter().map(measured).sum::<f64>() / n,
        seeds_inside: per_seed
            .iter()
            .filter(|s| (s.predicted[c].1..=s.predicted[c].2).contains(&measured(s)))
            .count(),
        seeds: per_seed.len(),
    }
}

/// The FA_t grid of the operating-curve plot: 0 and 40 log-spaced values from 0.01 % to 50 %.
fn operating_grid() -> Vec<f64> {
    std::iter::once(0.0)
        .chain((0..40).map(|i| 10f64.powf(-4.0 + f64::from(i) * (4.0 - 0.301) / 39.0)))
        .collect()
}

/// The seeds' operating curves and calibrated points pooled into one summary.
fn operating_summary(
    per_seed: &[SeedEval],
    calibrations: &[CalibrationResult],
) -> OperatingSummary {
    let n = per_seed.len().max(1) as f64;
    let calibrated = ["task", "combined"]
        .into_iter()
        .enumerate()
        .filter_map(|(c, name)| {
            let cal = calibrations.iter().find(|x| x.name == name)?;
            let fa = per_seed.iter().map(|s| s.calibrated_fa_t[c]).sum::<f64>() / n;
            Some((name.to_owned(), fa, cal.recall.recall))
        })
        .collect();
    let curves: Vec<Vec<OperatingPoint>> = per_seed.iter().map(|s| s.operating.clone()).collect();
    let free_secs = per_seed.iter().map(|s| s.free_secs).sum::<f64>() / n;
    pool_operating(&curves, calibrated, free_secs)
}

/// Operating curves of several seeds pooled: the mean (lowest, highest) recall at each
/// reported budget, the mean curve on the plot's FA_t grid, and the given calibrated points
/// and contact-free time per seed.
pub fn pool_operating(
    curves: &[Vec<OperatingPoint>],
    calibrated: Vec<(String, f64, f64)>,
    free_secs: f64,
) -> OperatingSummary {
    let n = curves.len().max(1) as f64;
    let at = |b: f64| -> Vec<f64> { curves.iter().map(|c| recall_at(c, b)).collect() };
    let recall_at_budgets = REPORTED_BUDGETS
        .iter()
        .map(|&b| {
            let r = at(b);
            let lo = r.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = r.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            (b, r.iter().sum::<f64>() / n, lo.min(hi), hi.max(lo))
        })
        .collect();
    let curve = operating_grid()
        .into_iter()
        .map(|b| (b, at(b).iter().sum::<f64>() / n))
        .collect();
    OperatingSummary {
        recall_at: recall_at_budgets,
        curve,
        calibrated,
        free_secs,
    }
}

/// Pools the seeds of a variant into its result.
pub fn summarise(
    ds: &Dataset,
    variant: &Variant,
    seeds: &[u64],
    training: Vec<TrainInfo>,
    per_seed: &[SeedEval],
) -> MethodResult {
    let gammas: Vec<GammaRecord> = per_seed.iter().flat_map(|s| s.gammas.clone()).collect();
    let mean = |f: &dyn Fn(&GammaRecord) -> f64| {
        gammas.iter().map(f).sum::<f64>() / gammas.len().max(1) as f64
    };
    let gamma_ratio = mean(&|g| g.gamma_br) / mean(&|g| g.gamma_t);
    let grid = plot_grid(ds.manifest.sample_period_secs);
    let mut calibrations = Vec::new();
    let mut curves = Vec::new();
    for (c, name) in ["task", "combined"].into_iter().enumerate() {
        let evals: Vec<&Evaluation> = per_seed.iter().flat_map(|s| &s.evals[c]).collect();
        let main: Vec<TrialOutcome> = evals
            .iter()
            .filter(|e| e.set == TrialSet::Protocol)
            .map(|e| e.outcome.clone())
            .collect();
        let rates = detection_rates(&main);
        let detected: Vec<&&Evaluation> = evals
            .iter()
            .filter(|e| e.set == TrialSet::Protocol && e.outcome.detected)
            .collect();
        let vals = |f: &dyn Fn(&Evaluation) -> Option<f64>| -> Vec<f64> {
            detected.iter().filter_map(|e| f(e)).collect()
        };
        let unseen: Vec<TrialOutcome> = evals
            .iter()
            .filter(|e| e.set == TrialSet::UnseenSpeed)
            .map(|e| e.outcome.clone())
            .collect();
        let ground_truth = GroundTruthResult {
            link: link_result(ds, &evals),
            later: later_result(ds, &evals, per_seed, c),
            latency_ms: Summary::of(&vals(&|e| e.latency_secs.map(|s| s * 1e3))),
            force_at_detection_n: Summary::of(&vals(&|e| e.true_force_n)),
            angle_deg: Summary::of(&vals(&|e| e.angle_deg)),
            unseen_speed_recall: (!unseen.is_empty())
                .then(|| recall_with_ci(&unseen, BOOTSTRAP_RESAMPLES, 0.95, BOOTSTRAP_SEED)),
            unseen_speed_m_s: ds.unseen.first().map(|t| t.speed_m_s),
            payload: payload_masses(ds)
                .into_iter()
                .map(|kg| {
                    let outcomes: Vec<TrialOutcome> = evals
                        .iter()
                        .filter(|e| e.set == TrialSet::Payload(kg))
                        .map(|e| e.outcome.clone())
                        .collect();
                    let fa: Vec<f64> = per_seed
                        .iter()
                        .flat_map(|s| &s.payload_fa_t[c])
                        .filter(|(k, _)| *k == kg)
                        .map(|(_, f)| *f)
                        .collect();
                    PayloadResult {
                        payload_kg: kg,
                        recall: (!outcomes.is_empty()).then(|| {
                            recall_with_ci(&outcomes, BOOTSTRAP_RESAMPLES, 0.95, BOOTSTRAP_SEED)
                        }),
                        fa_t_task: (!fa.is_empty())
                            .then(|| fa.iter().sum::<f64>() / fa.len() as f64),
                    }
                })
                .collect(),
        };
        let n = per_seed.len().max(1) as f64;
        calibrations.push(CalibrationResult {
            name: name.to_owned(),
            f90: f90(&rates, F90_RATE),
            recall: recall_with_ci(&main, BOOTSTRAP_RESAMPLES, 0.95, BOOTSTRAP_SEED),
            rates,
            fa_t_task: per_seed.iter().map(|s| s.fa_t[c].0).sum::<f64>() / n,
            fa_t_broad: per_seed.iter().map(|s| s.fa_t[c].1).sum::<f64>() / n,
            ground_truth,
            predicted: Some(predicted_fa(per_seed, c)),
        });
        // Curves per level over the plot-speed trials.
        let mut levels: Vec<f64> = evals.iter().map(|e| e.outcome.level).collect();
        levels.sort_by(f64::total_cmp);
        levels.dedup();
        for level in levels {
            let traces: Vec<&Vec<f64>> = evals
                .iter()
                .filter(|e| e.outcome.level == level)
                .filter_map(|e| e.trace.as_ref())
                .collect();
            if traces.is_empty() {
                continue;
            }
            let (mut m, mut lo, mut hi) = (Vec::new(), Vec::new(), Vec::new());
            for g in 0..grid.len() {
                let col: Vec<f64> = traces
                    .iter()
                    .map(|t| t[g])
                    .filter(|v| v.is_finite())
                    .collect();
                if col.is_empty() {
                    m.push(f64::NAN);
                    lo.push(f64::NAN);
                    hi.push(f64::NAN);
                } else {
                    m.push(col.iter().sum::<f64>() / col.len() as f64);
                    lo.push(copre_detector::metrics::quantile(&col, 0.1));
                    hi.push(copre_detector::metrics::quantile(&col, 0.9));
                }
            }
            curves.push(Curve {
                calibration: name.to_owned(),
                level,
                traces: traces.len(),
                t_rel_secs: grid.clone(),
                mean: m,
                p10: lo,
                p90: hi,
            });
        }
    }
    let operating = operating_summary(per_seed, &calibrations);
    MethodResult {
        name: variant.name.clone(),
        label: variant.label.clone(),
        description: variant.description.clone(),
        seeds: seeds.to_vec(),
        training,
        gammas,
        gamma_ratio,
        calibrations,
        plot: None,
        curves,
        rule: variant
            .rule
            .unwrap_or_else(|| ds.default_rule())
            .to_string(),
        score_unit: String::new(),
        traces: per_seed
            .first()
            .map(|s| s.traces.clone())
            .unwrap_or_default(),
        trace_plot: None,
        operating: Some(operating),
        link_operating: (!ds.link.is_empty()).then(|| {
            let curves: Vec<Vec<OperatingPoint>> =
                per_seed.iter().map(|s| s.link_operating.clone()).collect();
            let n = per_seed.len().max(1) as f64;
            let free_secs = per_seed.iter().map(|s| s.free_secs).sum::<f64>() / n;
            pool_operating(&curves, Vec::new(), free_secs)
        }),
    }
}

/// The later session's detection and false alarms at calibration `c` (`None` without one).
/// γ_T's prediction is set against the task-matched runs, γ_B's against all runs, as for the
/// held-out runs.
fn later_result(
    ds: &Dataset,
    evals: &[&Evaluation],
    per_seed: &[SeedEval],
    c: usize,
) -> Option<LaterResult> {
    let after_secs = ds.later.after_secs?;
    let outcomes: Vec<TrialOutcome> = evals
        .iter()
        .filter(|e| e.set == TrialSet::Later)
        .map(|e| e.outcome.clone())
        .collect();
    if outcomes.is_empty() {
        return None;
    }
    let n = per_seed.len().max(1) as f64;
    let mean = |f: &dyn Fn(&(f64, f64, f64)) -> f64| {
        per_seed.iter().map(|s| f(&s.later_fa_t[c])).sum::<f64>() / n
    };
    let against = |s: &SeedEval| {
        if c == 0 {
            s.later_fa_t[c].0
        } else {
            s.later_fa_t[c].2
        }
    };
    Some(LaterResult {
        after_secs,
        recall: recall_with_ci(&outcomes, BOOTSTRAP_RESAMPLES, 0.95, BOOTSTRAP_SEED),
        fa_t_task: mean(&|f| f.0),
        fa_t_broad: mean(&|f| f.1),
        fa_t_all: mean(&|f| f.2),
        seeds_inside: per_seed
            .iter()
            .filter(|s| (s.predicted[c].1..=s.predicted[c].2).contains(&against(s)))
            .count(),
        seeds: per_seed.len(),
    })
}

/// The link-contact trials' detection at one calibration (`None` without such trials).
fn link_result(ds: &Dataset, evals: &[&Evaluation]) -> Option<LinkResult> {
    let link: Vec<&&Evaluation> = evals.iter().filter(|e| e.set == TrialSet::Link).collect();
    if link.is_empty() {
        return None;
    }
    let outcomes: Vec<TrialOutcome> = link.iter().map(|e| e.outcome.clone()).collect();
    let latency: Vec<f64> = link
        .iter()
        .filter_map(|e| e.latency_secs.map(|s| s * 1e3))
        .collect();
    let mut links: Vec<(String, usize)> = Vec::new();
    for (name, _) in &ds.link {
        match links.iter_mut().find(|(n, _)| n == name) {
            Some((_, c)) => *c += 1,
            None => links.push((name.clone(), 1)),
        }
    }
    let mut isolation: Vec<(String, String, usize)> = Vec::new();
    for e in &link {
        let truth = ds.link.iter().find(|(_, t)| t.file == e.outcome.trial);
        if let (Some((truth, _)), Some(named)) = (truth, &e.named_link) {
            match isolation
                .iter_mut()
                .find(|(t, n, _)| t == truth && n == named)
            {
                Some((_, _, c)) => *c += 1,
                None => isolation.push((truth.clone(), named.clone(), 1)),
            }
        }
    }
    Some(LinkResult {
        recall: recall_with_ci(&outcomes, BOOTSTRAP_RESAMPLES, 0.95, BOOTSTRAP_SEED),
        rates: detection_rates(&outcomes),
        latency_ms: Summary::of(&latency),
        links,
        isolation,
    })
}
