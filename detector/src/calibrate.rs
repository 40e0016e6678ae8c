//! Threshold calibration on contact-free score series under the K-consecutive confirmation rule.
//!
//! The decision at sample t is 1 exactly when the last K scores are all at or above γ (a lower
//! score resets the decision and the counter). So with `m_t` the minimum of the K scores ending at
//! t, `decision_t(γ) = [m_t ≥ γ]`, and the confirmed-alarm time is a weighted survival function of
//! `m_t`: the lowest admissible γ is found exactly, with no grid search.

use serde::{Deserialize, Serialize};

/// A contact-free score series of one run: sample times and scores. Scores that are `None` are
/// samples without a score (warm-up); they break runs of consecutive samples.
#[derive(Clone, Debug, PartialEq)]
pub struct ScoreSeries {
    /// Sample times, s (increasing).
    pub t_secs: Vec<f64>,
    /// Scores; `None` where the detector had no score yet.
    pub score: Vec<Option<f64>>,
}

/// The rule that sets γ.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "rule", rename_all = "kebab-case")]
pub enum CalibrationRule {
    /// The lowest γ with zero confirmed alarms in every calibration run (the paper's ARX rule).
    ZeroAlarm,
    /// The lowest γ with FA_t ≤ `budget` (a fraction, 0.01 = 1 %) in each calibration motion set
    /// (the paper's G1 rule).
    FaBudget {
        /// The largest admissible fraction of monitored time in confirmed alarm.
        budget: f64,
    },
}

impl std::fmt::Display for CalibrationRule {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::ZeroAlarm => write!(f, "zero-alarm"),
            Self::FaBudget { budget } => write!(f, "fa-budget={}%", budget * 100.0),
        }
    }
}

/// Settings shared by calibration and deployment.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConfirmRule {
    /// K: consecutive samples at or above γ that confirm contact (paper: 3).
    pub k: usize,
    /// Time at the start of each run that is not monitored, s (paper: 0.5).
    pub skip_secs: f64,
}

impl Default for ConfirmRule {
    fn default() -> Self {
        Self {
            k: 3,
            skip_secs: 0.5,
        }
    }
}

/// The decision series of the K-consecutive rule: `true` where contact is confirmed.
pub fn confirm(scores: &[Option<f64>], gamma: f64, k: usize) -> Vec<bool> {
    let mut count = 0usize;
    scores
        .iter()
        .map(|s| {
            match s {
                Some(v) if *v >= gamma => count += 1,
                _ => count = 0,
            }
            count >= k.max(1)
        })
        .collect()
}

/// Per-sample minimum of the K scores ending there; `None` where fewer than K consecutive scores
/// exist.
pub fn window_minima(scores: &[Option<f64>], k: usize) -> Vec<Option<f64>> {
    let k = k.max(1);
    let mut out = Vec::with_capacity(scores.len());
    let mut run = 0usize;
    for (i, s) in scores.iter().enumerate() {
        match s {
            Some(v) if !v.is_nan() => {
                run += 1;
                if run >= k {
                    let m = scores[i + 1 - k..=i]
                        .iter()
                        .map(|x| x.unwrap_or(f64::NEG_INFINITY))
                        .fold(*v, f64::min);
                    out.push(Some(m));
                } else {
                    out.push(None);
                }
            }
            _ => {
                run = 0;
                out.push(None);
            }
        }
    }
    out
}

/// Duration each sample stands for: the interval to the next sample (the last one takes the
/// median interval).
pub fn sample_weights(t_secs: &[f64]) -> Vec<f64> {
    let n = t_secs.len();
    if n == 0 {
        return Vec::new();
    }
    let mut dt: Vec<f64> = t_secs.windows(2).map(|w| (w[1] - w[0]).max(0.0)).collect();
    let mut sorted = dt.clone();
    let last = if sorted.is_empty() {
        1.0
    } else {
        crate::score::median(&mut sorted)
    };
    dt.push(last);
    dt
}

/// Monitored samples of a series: those at or after `t0 + skip_secs`.
fn monitored(series: &ScoreSeries, skip_secs: f64) -> impl Iterator<Item = usize> + '_ {
    monitored_range(series, skip_secs)
}

/// The indices of a series' monitored samples (at or after `t0 + skip_secs`), in order.
pub(crate) fn monitored_range(
    series: &ScoreSeries,
    skip_secs: f64,
) -> impl Iterator<Item = usize> + '_ {
    let t0 = series.t_secs.first().copied().unwrap_or(0.0);
    (0..series.t_secs.len()).filter(move |&i| series.t_secs[i] >= t0 + skip_secs)
}

/// FA_t: the fraction of monitored time in confirmed alarm, over all runs of a set.
pub fn false_alarm_fraction(set: &[ScoreSeries], gamma: f64, rule: ConfirmRule) -> f64 {
    let (mut alarm, mut total) = (0.0, 0.0);
    for s in set {
        let d = confirm(&s.score, gamma, rule.k);
        let w = sample_weights(&s.t_secs);
        for i in monitored(s, rule.skip_secs) {
            total += w[i];
            if d[i] {
                alarm += w[i];
            }
        }
    }
    if total > 0.0 { alarm / total } else { 0.0 }
}

/// Number of confirmed alarm events (rising edges of the decision) in monitored time; an alarm
/// already on when monitoring starts counts once.
pub fn alarm_count(set: &[ScoreSeries], gamma: f64, rule: ConfirmRule) -> usize {
    let mut n = 0;
    for s in set {
        let d = confirm(&s.score, gamma, rule.k);
        let mut prev = false;
        for i in monitored(s, rule.skip_secs) {
            if d[i] && !prev {
                n += 1;
            }
            prev = d[i];
        }
    }
    n
}

/// The lowest γ that meets the FA_t budget in one motion set.
fn lowest_gamma_for_set(set: &[ScoreSeries], budget: f64, rule: ConfirmRule) -> f64 {
    // (m_t, weight) over monitored samples; samples without a full window can never alarm.
    let mut pts: Vec<(f64, f64)> = Vec::new();
    let mut total = 0.0;
    for s in set {
        let m = window_minima(&s.score, rule.k);
        let w = sample_weights(&s.t_secs);
        for i in monitored(s, rule.skip_secs) {
            total += w[i];
            if let Some(v) = m[i] {
                pts.push((v, w[i]));
            }
        }
    }
    lowest_gamma_of_points(pts, total, budget)
}

/// The lowest γ whose alarm time, the summed weight of the points `(m, w)` with `m ≥ γ`, stays
/// within `budget` of `total`.
pub(crate) fn lowest_gamma_of_points(mut pts: Vec<(f64, f64)>, total: f64, budget: f64) -> f64 {
    if pts.is_empty() {
        return 0.0;
    }
    // Descending by m. Alarm time at γ = Σ w over m ≥ γ. Walk down while it stays within budget.
    pts.sort_by(|a, b| b.0.total_cmp(&a.0));
    let allowed = budget * total;
    let mut acc = 0.0;
    let mut i = 0;
    let mut best = pts[0].0.next_up(); // no alarm at all
    while i < pts.len() {
        let v = pts[i].0;
        let mut j = i;
        while j < pts.len() && pts[j].0 == v {
            acc += pts[j].1;
            j += 1;
        }
        if acc > allowed * (1.0 + 1e-12) {
            break;
        }
        best = v;
        i = j;
    }
    best.max(0.0)
}

/// Calibrates γ: the lowest threshold satisfying the rule in every set (for the zero-alarm rule
/// pass all runs as one set or as several: the result is the same).
pub fn calibrate_threshold(
    sets: &[Vec<ScoreSeries>],
    rule: CalibrationRule,
    confirm_rule: ConfirmRule,
) -> f64 {
    let budget = match rule {
        CalibrationRule::ZeroAlarm => 0.0,
        CalibrationRule::FaBudget { budget } => budget.max(0.0),
    };
    sets.iter()
        .map(|s| lowest_gamma_for_set(s, budget, confirm_rule))
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn series(scores: &[f64], dt: f64) -> ScoreSeries {
        ScoreSeries {
            t_secs: (0..scores.len()).map(|i| i as f64 * dt).collect(),
            score: scores.iter().map(|&s| Some(s)).collect(),
        }
    }

    const R: ConfirmRule = ConfirmRule {
        k: 3,
        skip_secs: 0.0,
    };

    #[test]
    fn confirmation_needs_k_consecutive_and_resets() {
        let s: Vec<Option<f64>> = [1.0, 2.0, 2.0, 2.0, 2.0, 0.5, 2.0, 2.0, 2.0]
            .iter()
            .map(|v| Some(*v))
            .collect();
        let d = confirm(&s, 2.0, 3);
        assert_eq!(
            d,
            [false, false, false, true, true, false, false, false, true]
        );
        // A missing score resets too.
        let mut s2 = s.clone();
        s2[3] = None;
        assert!(!confirm(&s2, 2.0, 3)[4]);
    }

    #[test]
    fn zero_alarm_threshold_is_exact() {
        // Runs of three: max of window minima is 5.0 (in the second run: 5, 6, 5).
        let a = series(&[1.0, 9.0, 1.0, 4.0, 4.0, 4.0, 0.0], 0.1);
        let b = series(&[0.0, 5.0, 6.0, 5.0, 0.0], 0.1);
        let g = calibrate_threshold(&[vec![a.clone(), b.clone()]], CalibrationRule::ZeroAlarm, R);
        assert_eq!(g, 5.0f64.next_up());
        assert_eq!(alarm_count(&[a.clone(), b.clone()], g, R), 0);
        // Any lower threshold alarms.
        assert_eq!(alarm_count(&[a, b], 5.0, R), 1);
    }

    #[test]
    fn fa_budget_threshold_is_the_lowest_meeting_the_budget() {
        // 100 samples of equal weight (0.01 s); the minima of the K = 3 windows are 0..=97. A 5 %
        // budget admits five alarmed samples: m ∈ {93, …, 97}, so γ = 93 (any γ in (92, 93]
        // gives the same decisions; the lowest attained window minimum is returned).
        let scores: Vec<f64> = (0..100).map(|i| i as f64).collect();
        let s = series(&scores, 0.01);
        let g = calibrate_threshold(
            &[vec![s.clone()]],
            CalibrationRule::FaBudget { budget: 0.05 },
            R,
        );
        let fa = false_alarm_fraction(std::slice::from_ref(&s), g, R);
        assert!(fa <= 0.05 + 1e-12, "fa {fa}");
        // At the next lower window minimum the budget is exceeded.
        let below = false_alarm_fraction(&[s], 92.0, R);
        assert!(below > 0.05, "below {below}");
        assert_eq!(g, 93.0);
    }

    #[test]
    fn each_set_must_meet_the_budget() {
        let quiet = series(&vec![1.0; 100], 0.01);
        let loud = series(
            &(0..100)
                .map(|i| if i % 10 < 4 { 10.0 } else { 1.0 })
                .collect::<Vec<_>>(),
            0.01,
        );
        let rule = CalibrationRule::FaBudget { budget: 0.01 };
        let g_loud = calibrate_threshold(&[vec![loud.clone()]], rule, R);
        let g_both = calibrate_threshold(&[vec![quiet.clone()], vec![loud.clone()]], rule, R);
        assert_eq!(g_both, g_loud);
        assert!(false_alarm_fraction(&[loud], g_both, R) <= 0.01);
    }

    #[test]
    fn skipped_start_is_not_monitored() {
        let s = series(&[9.0, 9.0, 9.0, 9.0, 1.0, 1.0, 1.0, 1.0], 0.2);
        let rule = ConfirmRule {
            k: 3,
            skip_secs: 0.7,
        };
        // Alarm samples are 2 and 3 (t = 0.4, 0.6), all before 0.7 s.
        let g = calibrate_threshold(&[vec![s]], CalibrationRule::ZeroAlarm, rule);
        assert_eq!(g, 1.0f64.next_up());
    }
}
