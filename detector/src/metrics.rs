//! Detection metrics of the benchmark (paper §Experiments, Metrics), on score series of any
//! origin: simulated protocols or labelled logs of a real arm. Nothing here knows the simulator.
//!
//! - [`detection_in_window`]: a trial is detected when a contact is confirmed inside its
//!   evaluation window `[t_start, t_end]`, with the K-consecutive counter restarting at `t_start`
//!   (an alarm already running before the window does not count).
//! - [`detection_rates`] per reference level, averaging trial outcomes over seeds, and [`f90`]:
//!   the lowest level with at least 90 % detection at that and every higher level.
//! - [`recall_with_ci`]: overall recall with a percentile bootstrap CI that resamples physical
//!   trials, each carrying all its seed evaluations (seeds add no trials).
//! - [`false_alarm_fraction_where`]: FA_t, the fraction of monitored contact-free time in confirmed
//!   alarm (each run's first `skip_secs` are not monitored).
//! - Labelled logs: [`label_events`], [`labels_at`], [`event_outcomes`].

use std::collections::BTreeMap;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::calibrate::{ScoreSeries, confirm, sample_weights};

/// The time interval in which a confirmation counts as a detection, s.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalWindow {
    /// Start; the confirmation counter restarts here, s.
    pub t_start_secs: f64,
    /// End (inclusive), s.
    pub t_end_secs: f64,
}

/// The time of the first confirmation inside `window` (K consecutive scores at or above γ, the
/// counter starting from zero at the first sample at or after `t_start_secs`), or `None`.
/// Samples without a score (`None`) reset the counter, as in deployment.
pub fn detection_in_window(
    series: &ScoreSeries,
    gamma: f64,
    k: usize,
    window: EvalWindow,
) -> Option<f64> {
    let k = k.max(1);
    let mut count = 0usize;
    for (t, s) in series.t_secs.iter().zip(&series.score) {
        if *t < window.t_start_secs {
            continue;
        }
        if *t > window.t_end_secs {
            break;
        }
        match s {
            Some(v) if *v >= gamma => count += 1,
            _ => count = 0,
        }
        if count >= k {
            return Some(*t);
        }
    }
    None
}

/// One evaluation of one physical trial (one model seed, one calibration).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrialOutcome {
    /// The physical trial (e.g. its file name); evaluations of the same trial share it.
    pub trial: String,
    /// Its reference level (e.g. the reference sliding resistance, N).
    pub level: f64,
    /// Whether it was detected.
    pub detected: bool,
}

/// The detection rate at one reference level.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LevelRate {
    /// The level (N for sliding resistances).
    pub level: f64,
    /// Detected evaluations / evaluations, in [0, 1].
    pub rate: f64,
    /// Evaluations (trials × seeds).
    pub evaluations: usize,
    /// Physical trials.
    pub trials: usize,
}

/// Detection rate per level, ascending by level: the mean of all trial–seed outcomes there.
pub fn detection_rates(outcomes: &[TrialOutcome]) -> Vec<LevelRate> {
    // Levels are keyed by their bits (levels are finite numbers read from manifests).
    let mut by_level: BTreeMap<i64, (f64, usize, usize, Vec<&str>)> = BTreeMap::new();
    for o in outcomes {
        let key = (o.level * 1e6).round() as i64;
        let e = by_level.entry(key).or_insert((o.level, 0, 0, Vec::new()));
        e.1 += 1;
        e.2 += usize::from(o.detected);
        e.3.push(&o.trial);
    }
    by_level
        .into_values()
        .map(|(level, n, d, mut trials)| {
            trials.sort_unstable();
            trials.dedup();
            LevelRate {
                level,
                rate: d as f64 / n as f64,
                evaluations: n,
                trials: trials.len(),
            }
        })
        .collect()
}

/// F90: the lowest level with a rate of at least `min_rate` at that and every higher level.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum F90 {
    /// Reached at this level.
    Level {
        /// The level.
        level: f64,
    },
    /// Not reached; `max_level` is the highest tested level (reported as `>max_level`).
    Unmet {
        /// The highest tested level.
        max_level: f64,
    },
}

impl std::fmt::Display for F90 {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Level { level } => write!(f, "{level}"),
            Self::Unmet { max_level } => write!(f, ">{max_level}"),
        }
    }
}

/// F90 of the rates (any order) with the paper's 90 % (`min_rate` = 0.9). An empty list is
/// `Unmet` at level 0.
pub fn f90(rates: &[LevelRate], min_rate: f64) -> F90 {
    let mut sorted: Vec<LevelRate> = rates.to_vec();
    sorted.sort_by(|a, b| a.level.total_cmp(&b.level));
    let max_level = sorted.last().map_or(0.0, |r| r.level);
    let mut best = None;
    for r in sorted.iter().rev() {
        // A tolerance of 1e-12 keeps 9/10 = 0.9 at 90 %.
        if r.rate + 1e-12 >= min_rate {
            best = Some(r.level);
        } else {
            break;
        }
    }
    match best {
        Some(level) => F90::Level { level },
        None => F90::Unmet { max_level },
    }
}

/// Overall recall with its bootstrap confidence interval.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RecallCi {
    /// Detected evaluations / evaluations.
    pub recall: f64,
    /// Lower bound of the interval.
    pub lo: f64,
    /// Upper bound of the interval.
    pub hi: f64,
    /// Confidence level (0.95).
    pub confidence: f64,
    /// Physical trials resampled.
    pub trials: usize,
    /// Evaluations (trials × seeds).
    pub evaluations: usize,
    /// Bootstrap resamples.
    pub resamples: usize,
}

/// Recall over all outcomes and its percentile bootstrap interval at `confidence` (0.95):
/// `resamples` times, draw as many physical trials as there are, with replacement, each with
/// all its evaluations, and take the pooled recall; the interval is the `(1 ± confidence)/2`
/// quantiles (nearest rank). Seeded ChaCha8: the same inputs and seed give the same interval.
/// No outcomes give a recall of 0 with an interval [0, 0].
pub fn recall_with_ci(
    outcomes: &[TrialOutcome],
    resamples: usize,
    confidence: f64,
    seed: u64,
) -> RecallCi {
    let mut groups: BTreeMap<&str, (usize, usize)> = BTreeMap::new();
    for o in outcomes {
        let g = groups.entry(&o.trial).or_insert((0, 0));
        g.0 += usize::from(o.detected);
        g.1 += 1;
    }
    let groups: Vec<(usize, usize)> = groups.into_values().collect();
    let (d, n) = groups
        .iter()
        .fold((0, 0), |(d, n), (gd, gn)| (d + gd, n + gn));
    let recall = if n > 0 { d as f64 / n as f64 } else { 0.0 };
    let mut out = RecallCi {
        recall,
        lo: recall,
        hi: recall,
        confidence,
        trials: groups.len(),
        evaluations: n,
        resamples,
    };
    if groups.is_empty() || resamples == 0 {
        return out;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut stats = Vec::with_capacity(resamples);
    for _ in 0..resamples {
        let (mut bd, mut bn) = (0usize, 0usize);
        for _ in 0..groups.len() {
            let (gd, gn) = groups[rng.random_range(0..groups.len())];
            bd += gd;
            bn += gn;
        }
        stats.push(bd as f64 / bn.max(1) as f64);
    }
    stats.sort_by(f64::total_cmp);
    let alpha = (1.0 - confidence.clamp(0.0, 1.0)) / 2.0;
    out.lo = quantile_sorted(&stats, alpha);
    out.hi = quantile_sorted(&stats, 1.0 - alpha);
    out
}

/// The nearest-rank quantile `p` of sorted values: the value at rank ⌈p·n⌉ (1-based), at least 1.
fn quantile_sorted(sorted: &[f64], p: f64) -> f64 {
    let n = sorted.len();
    let rank = ((p * n as f64).ceil() as usize).clamp(1, n);
    sorted[rank - 1]
}

/// FA_t: the fraction of monitored time in confirmed alarm over all runs of `set`, where a
/// sample is monitored when it lies at or after its run's first time plus `skip_secs` and
/// `monitored(run, sample)` holds (e.g. the label is off). Each sample stands for the interval
/// to the next ([`sample_weights`]). No monitored time gives 0.
pub fn false_alarm_fraction_where(
    set: &[ScoreSeries],
    gamma: f64,
    k: usize,
    skip_secs: f64,
    monitored: &dyn Fn(usize, usize) -> bool,
) -> f64 {
    let (mut alarm, mut total) = (0.0, 0.0);
    for (r, s) in set.iter().enumerate() {
        let d = confirm(&s.score, gamma, k);
        let w = sample_weights(&s.t_secs);
        let t0 = s.t_secs.first().copied().unwrap_or(0.0);
        for i in 0..s.t_secs.len() {
            if s.t_secs[i] < t0 + skip_secs || !monitored(r, i) {
                continue;
            }
            total += w[i];
            if d[i] {
                alarm += w[i];
            }
        }
    }
    if total > 0.0 { alarm / total } else { 0.0 }
}

/// Detection latency, s: confirmation time minus onset time (`None` when not detected).
pub fn latency_secs(confirmed_at_secs: Option<f64>, onset_secs: f64) -> Option<f64> {
    confirmed_at_secs.map(|t| t - onset_secs)
}

/// A labelled contact event: the label is on over `[start_secs, end_secs]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LabelEvent {
    /// First labelled time, s.
    pub start_secs: f64,
    /// Last labelled time, s.
    pub end_secs: f64,
}

/// The contact events of a label series `(t, in_contact)` in time order: maximal stretches of
/// `true`; events whose starts are closer than `merge_secs` to the previous end are merged
/// (label flicker during one contact).
pub fn label_events(labels: &[(f64, bool)], merge_secs: f64) -> Vec<LabelEvent> {
    let mut events: Vec<LabelEvent> = Vec::new();
    let mut open: Option<LabelEvent> = None;
    for &(t, on) in labels {
        match (on, &mut open) {
            (true, Some(e)) => e.end_secs = t,
            (true, None) => {
                open = Some(match events.last() {
                    Some(prev) if t - prev.end_secs <= merge_secs => {
                        let mut prev = *prev;
                        events.pop();
                        prev.end_secs = t;
                        prev
                    }
                    _ => LabelEvent {
                        start_secs: t,
                        end_secs: t,
                    },
                });
            }
            (false, Some(_)) => events.extend(open.take()),
            (false, None) => {}
        }
    }
    events.extend(open);
    events
}

/// The label at each of `t_secs` (both in time order): the latest label at or before the time
/// (zero-order hold), `false` before the first label.
pub fn labels_at(t_secs: &[f64], labels: &[(f64, bool)]) -> Vec<bool> {
    let mut out = Vec::with_capacity(t_secs.len());
    let mut j = 0usize;
    let mut current = false;
    for &t in t_secs {
        while j < labels.len() && labels[j].0 <= t {
            current = labels[j].1;
            j += 1;
        }
        out.push(current);
    }
    out
}

/// The outcome of each labelled event of a run: the confirmation time inside
/// `[start, end + grace_secs]` with the counter restarting at the event's start, or `None`.
pub fn event_outcomes(
    series: &ScoreSeries,
    events: &[LabelEvent],
    gamma: f64,
    k: usize,
    grace_secs: f64,
) -> Vec<Option<f64>> {
    events
        .iter()
        .map(|e| {
            detection_in_window(
                series,
                gamma,
                k,
                EvalWindow {
                    t_start_secs: e.start_secs,
                    t_end_secs: e.end_secs + grace_secs,
                },
            )
        })
        .collect()
}

/// Mean, and the `p`-quantile by linear interpolation, of values (NaN when empty).
pub fn quantile(values: &[f64], p: f64) -> f64 {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| !x.is_nan()).collect();
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let pos = p.clamp(0.0, 1.0) * (v.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    v[lo] + (v[hi] - v[lo]) * (pos - lo as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn series(scores: &[Option<f64>], dt: f64) -> ScoreSeries {
        ScoreSeries {
            t_secs: (0..scores.len()).map(|i| i as f64 * dt).collect(),
            score: scores.to_vec(),
        }
    }

    fn o(trial: &str, level: f64, detected: bool) -> TrialOutcome {
        TrialOutcome {
            trial: trial.into(),
            level,
            detected,
        }
    }

    #[test]
    fn detection_restarts_the_counter_at_the_window_start() {
        // t = 0, 0.1, …; scores above γ = 1 at samples 1–5, then 8–9.
        let s = series(
            &[0.0, 2.0, 2.0, 2.0, 2.0, 2.0, 0.0, 0.5, 3.0, 3.0].map(Some),
            0.1,
        );
        let w = |a: f64, b: f64| EvalWindow {
            t_start_secs: a,
            t_end_secs: b,
        };
        // From 0: samples 1, 2, 3 confirm at t = 0.3.
        assert_eq!(
            detection_in_window(&s, 1.0, 3, w(0.0, 1.0)),
            Some(0.30000000000000004)
        );
        // From 0.35: the counter restarts at sample 4 (t = 0.4): samples 4, 5 only, then 0 →
        // not confirmed before the end at 0.75; the alarm running since 0.3 does not count.
        assert_eq!(detection_in_window(&s, 1.0, 3, w(0.35, 0.75)), None);
        // With K = 2 it confirms at sample 5 (t = 0.5).
        assert_eq!(detection_in_window(&s, 1.0, 2, w(0.35, 0.75)), Some(0.5));
        // A window ending at 0.85 sees samples 8 only of the second run: no; at 0.9, yes with K = 2.
        assert_eq!(detection_in_window(&s, 1.0, 2, w(0.55, 0.85)), None);
        assert_eq!(detection_in_window(&s, 1.0, 2, w(0.55, 0.9)), Some(0.9));
        // A missing score resets the counter.
        let mut gap = s.clone();
        gap.score[2] = None;
        assert_eq!(detection_in_window(&gap, 1.0, 3, w(0.0, 0.45)), None);
        assert_eq!(latency_secs(Some(0.5), 0.2), Some(0.3));
        assert_eq!(latency_secs(None, 0.2), None);
    }

    #[test]
    fn rates_f90_and_its_unmet_case() {
        // Levels 1.5: 1 of 4; 2.5: 9 of 10 (exactly 90 %); 3.5: 4 of 4.
        let mut v = Vec::new();
        for i in 0..4 {
            v.push(o(&format!("a{}", i % 2), 1.5, i == 0));
        }
        for i in 0..10 {
            v.push(o(&format!("b{}", i % 5), 2.5, i != 3));
        }
        for i in 0..4 {
            v.push(o(&format!("c{i}"), 3.5, true));
        }
        let r = detection_rates(&v);
        assert_eq!(r.len(), 3);
        assert_eq!(
            (r[0].level, r[0].rate, r[0].evaluations, r[0].trials),
            (1.5, 0.25, 4, 2)
        );
        assert_eq!((r[1].rate, r[1].evaluations, r[1].trials), (0.9, 10, 5));
        assert_eq!(r[2].rate, 1.0);
        assert_eq!(f90(&r, 0.9), F90::Level { level: 2.5 });
        // A dip at a higher level stops the walk down: 1.5 at 100 %, 2.5 at 50 %, 3.5 at 100 %.
        let dip = [
            LevelRate {
                level: 1.5,
                rate: 1.0,
                evaluations: 1,
                trials: 1,
            },
            LevelRate {
                level: 2.5,
                rate: 0.5,
                evaluations: 2,
                trials: 2,
            },
            LevelRate {
                level: 3.5,
                rate: 1.0,
                evaluations: 1,
                trials: 1,
            },
        ];
        assert_eq!(f90(&dip, 0.9), F90::Level { level: 3.5 });
        let unmet = [
            LevelRate {
                level: 1.5,
                rate: 1.0,
                evaluations: 1,
                trials: 1,
            },
            LevelRate {
                level: 5.5,
                rate: 0.8,
                evaluations: 5,
                trials: 5,
            },
        ];
        let f = f90(&unmet, 0.9);
        assert_eq!(f, F90::Unmet { max_level: 5.5 });
        assert_eq!(f.to_string(), ">5.5");
        assert_eq!(F90::Level { level: 3.5 }.to_string(), "3.5");
    }

    #[test]
    fn recall_ci_groups_seed_evaluations_per_trial() {
        // All trials detected: the interval collapses on 1.
        let all: Vec<_> = (0..6).map(|i| o(&format!("t{i}"), 1.0, true)).collect();
        let c = recall_with_ci(&all, 500, 0.95, 1);
        assert_eq!(
            (c.recall, c.lo, c.hi, c.trials, c.evaluations),
            (1.0, 1.0, 1.0, 6, 6)
        );
        // Two trials, three seeds each: trial a detected 3/3, trial b 0/3. Resampling trials
        // (not evaluations) gives only the recalls 0, 0.5 and 1, with probabilities 1/4, 1/2,
        // 1/4; the 95 % interval is [0, 1].
        let mut two = Vec::new();
        for _ in 0..3 {
            two.push(o("a", 1.0, true));
            two.push(o("b", 1.0, false));
        }
        let c = recall_with_ci(&two, 2000, 0.95, 7);
        assert_eq!((c.recall, c.trials, c.evaluations), (0.5, 2, 6));
        assert_eq!((c.lo, c.hi), (0.0, 1.0));
        // Seeded: the same inputs give the same interval; bounds bracket the recall.
        let many: Vec<_> = (0..40)
            .flat_map(|i| (0..3).map(move |s| o(&format!("t{i}"), 1.0, (i * 7 + s) % 5 != 0)))
            .collect();
        let c1 = recall_with_ci(&many, 1000, 0.95, 3);
        let c2 = recall_with_ci(&many, 1000, 0.95, 3);
        assert_eq!(c1, c2);
        assert!(c1.lo < c1.recall && c1.recall < c1.hi, "{c1:?}");
        assert!((c1.recall - 0.8).abs() < 1e-12);
        let none = recall_with_ci(&[], 100, 0.95, 1);
        assert_eq!((none.recall, none.lo, none.hi), (0.0, 0.0, 0.0));
    }

    #[test]
    fn nearest_rank_quantiles() {
        let v: Vec<f64> = (1..=20).map(f64::from).collect();
        assert_eq!(quantile_sorted(&v, 0.025), 1.0);
        assert_eq!(quantile_sorted(&v, 0.975), 20.0);
        assert_eq!(quantile_sorted(&v, 0.5), 10.0);
        assert_eq!(quantile(&[3.0, 1.0, 2.0], 0.5), 2.0);
        assert_eq!(quantile(&[0.0, 10.0], 0.1), 1.0);
        assert!(quantile(&[], 0.5).is_nan());
    }

    #[test]
    fn fa_t_skips_the_start_and_unmonitored_samples() {
        // dt = 0.25 s, 8 samples (2 s of weight). Scores ≥ 1 at samples 0–3 and 5–7.
        let s = series(&[2.0, 2.0, 2.0, 2.0, 0.0, 2.0, 2.0, 2.0].map(Some), 0.25);
        // K = 3: confirmed at samples 2, 3 and 7. Skipping 0.5 s leaves samples 2–7 (1.5 s), of
        // which 2, 3, 7 alarm (0.75 s): FA_t = 0.5.
        let fa = false_alarm_fraction_where(std::slice::from_ref(&s), 1.0, 3, 0.5, &|_, _| true);
        assert!((fa - 0.5).abs() < 1e-12, "{fa}");
        // Excluding sample 7 (say, labelled contact): 0.5 s of 1.25 s.
        let fa = false_alarm_fraction_where(&[s], 1.0, 3, 0.5, &|_, i| i != 7);
        assert!((fa - 0.4).abs() < 1e-12, "{fa}");
        assert_eq!(
            false_alarm_fraction_where(&[], 1.0, 3, 0.5, &|_, _| true),
            0.0
        );
    }

    #[test]
    fn label_events_and_event_outcomes() {
        let labels: Vec<(f64, bool)> = [0, 0, 1, 1, 0, 1, 1, 1, 0, 0, 0, 0, 1, 1, 0]
            .iter()
            .enumerate()
            .map(|(i, &v)| (i as f64 * 0.1, v == 1))
            .collect();
        // Without merging: three events.
        let e = label_events(&labels, 0.0);
        assert_eq!(e.len(), 3);
        assert!((e[0].start_secs - 0.2).abs() < 1e-12 && (e[0].end_secs - 0.3).abs() < 1e-12);
        // Merging gaps up to 0.25 s joins the first two (gap from 0.3 to 0.5 = 0.2 s).
        let m = label_events(&labels, 0.25);
        assert_eq!(m.len(), 2);
        assert!((m[0].start_secs - 0.2).abs() < 1e-12 && (m[0].end_secs - 0.7).abs() < 1e-12);
        // Zero-order hold onto other sample times.
        let at = labels_at(&[-1.0, 0.25, 0.35, 0.45, 1.45], &labels);
        assert_eq!(at, [false, true, true, false, false]);
        // Scores: above γ from sample 3 to 5, and 13 to 14.
        let mut sc = vec![0.0; 15];
        for i in [3, 4, 5, 13, 14] {
            sc[i] = 2.0;
        }
        let s = series(&sc.into_iter().map(Some).collect::<Vec<_>>(), 0.1);
        let out = event_outcomes(&s, &e, 1.0, 3, 0.2);
        // Event 1 [0.2, 0.3 + 0.2]: samples 3, 4, 5 confirm at 0.5. Event 2 [0.5, 0.9]: from
        // sample 5 only one score above γ → missed. Event 3 [1.2, 1.5]: only two → missed.
        assert_eq!(out.len(), 3);
        assert!((out[0].unwrap() - 0.5).abs() < 1e-12);
        assert_eq!(out[1], None);
        assert_eq!(out[2], None);
    }
}
