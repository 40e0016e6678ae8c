//! Operating curves: event recall against false-alarm time as the threshold sweeps, so that
//! methods are compared at equal FA_t and not at whatever each calibration happened to give.
//!
//! Under the K-consecutive rule a sample is in confirmed alarm at γ exactly when the lowest of
//! its last K scores is at or above γ, and an event is detected at γ exactly when the highest
//! such K-minimum inside its window is. So one pass per run gives every γ at once: FA_t(γ) is a
//! weighted survival function of the contact-free runs' K-minima, and recall(γ) the fraction of
//! events whose peak K-minimum reaches γ. Recall only changes at the events' peaks, so those are
//! the curve's points.

use serde::{Deserialize, Serialize};

use crate::calibrate::{ConfirmRule, ScoreSeries, monitored_range, sample_weights};
use crate::metrics::EvalWindow;

/// The lowest of the last `k` scores at each sample (`None` until `k` scores in a row exist).
fn k_minima(score: &[Option<f64>], k: usize) -> Vec<Option<f64>> {
    let k = k.max(1);
    let mut run = 0usize;
    (0..score.len())
        .map(|i| {
            match score[i] {
                Some(_) => run += 1,
                None => run = 0,
            }
            (run >= k).then(|| {
                score[i + 1 - k..=i]
                    .iter()
                    .flatten()
                    .copied()
                    .fold(f64::INFINITY, f64::min)
            })
        })
        .collect()
}

/// The highest γ at which an event in `window` is confirmed (K scores in a row at or above γ,
/// all inside the window, the counter restarting at its start), or `None` when the window
/// never holds K scores in a row. [`crate::metrics::detection_in_window`] detects the event
/// at γ exactly when γ is at most this.
pub fn peak_confirmable(series: &ScoreSeries, k: usize, window: EvalWindow) -> Option<f64> {
    let inside: Vec<usize> = (0..series.t_secs.len())
        .filter(|&i| (window.t_start_secs..=window.t_end_secs).contains(&series.t_secs[i]))
        .collect();
    let (Some(&first), Some(&last)) = (inside.first(), inside.last()) else {
        return None;
    };
    k_minima(&series.score[first..=last], k)
        .into_iter()
        .flatten()
        .reduce(f64::max)
}

/// FA_t of a set of contact-free runs at every γ: the monitored time's K-minima, sorted, with
/// their sample weights.
#[derive(Clone, Debug)]
pub struct FalseAlarmCurve {
    /// K-minima of the monitored samples, ascending.
    levels: Vec<f64>,
    /// Weight (time) of the samples from each level to the top.
    weight_above: Vec<f64>,
    /// All monitored time, s.
    total: f64,
}

impl FalseAlarmCurve {
    /// The curve of `set` under `rule` (its K and unmonitored start).
    pub fn new(set: &[ScoreSeries], rule: ConfirmRule) -> Self {
        Self::new_where(set, rule, &|_, _| true)
    }

    /// The curve of `set` under `rule` over the samples `monitored(run, sample)` keeps (the
    /// label-free time of labelled logs, say).
    pub fn new_where(
        set: &[ScoreSeries],
        rule: ConfirmRule,
        monitored: &dyn Fn(usize, usize) -> bool,
    ) -> Self {
        let mut pairs: Vec<(f64, f64)> = Vec::new();
        let mut total = 0.0;
        for (r, s) in set.iter().enumerate() {
            let m = k_minima(&s.score, rule.k);
            let w = sample_weights(&s.t_secs);
            for i in monitored_range(s, rule.skip_secs).filter(|&i| monitored(r, i)) {
                total += w[i];
                if let Some(v) = m[i] {
                    pairs.push((v, w[i]));
                }
            }
        }
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut weight_above = vec![0.0; pairs.len()];
        let mut acc = 0.0;
        for i in (0..pairs.len()).rev() {
            acc += pairs[i].1;
            weight_above[i] = acc;
        }
        Self {
            levels: pairs.into_iter().map(|p| p.0).collect(),
            weight_above,
            total,
        }
    }

    /// The fraction of monitored time in confirmed alarm at `gamma`.
    pub fn fa_t(&self, gamma: f64) -> f64 {
        if self.total <= 0.0 {
            return 0.0;
        }
        let i = self.levels.partition_point(|&v| v < gamma);
        self.weight_above.get(i).copied().unwrap_or(0.0) / self.total
    }

    /// All monitored time, s.
    pub fn monitored_secs(&self) -> f64 {
        self.total
    }
}

/// One point of an operating curve.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct OperatingPoint {
    /// The threshold, in the score's unit.
    pub gamma: f64,
    /// FA_t at γ (fraction).
    pub fa_t: f64,
    /// Event recall at γ (fraction).
    pub recall: f64,
}

/// The curve through every event peak (highest γ first), for events with peaks `peaks`
/// (`None`: never confirmable) against contact-free runs `free`.
pub fn operating_curve(peaks: &[Option<f64>], free: &FalseAlarmCurve) -> Vec<OperatingPoint> {
    let n = peaks.len().max(1) as f64;
    let mut levels: Vec<f64> = peaks.iter().flatten().copied().collect();
    levels.sort_by(|a, b| b.total_cmp(a));
    levels.dedup();
    levels
        .into_iter()
        .map(|gamma| OperatingPoint {
            gamma,
            fa_t: free.fa_t(gamma),
            recall: peaks.iter().flatten().filter(|&&p| p >= gamma).count() as f64 / n,
        })
        .collect()
}

/// The highest recall of `curve` with FA_t at most `budget` (0 when no point meets it).
pub fn recall_at(curve: &[OperatingPoint], budget: f64) -> f64 {
    curve
        .iter()
        .filter(|p| p.fa_t <= budget)
        .map(|p| p.recall)
        .fold(0.0, f64::max)
}

/// The FA_t budgets the reports quote: 0.1 %, 1 % and 5 %.
pub const REPORTED_BUDGETS: [f64; 3] = [0.001, 0.01, 0.05];

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibrate::false_alarm_fraction;
    use crate::metrics::detection_in_window;

    fn series(score: &[f64]) -> ScoreSeries {
        ScoreSeries {
            t_secs: (0..score.len()).map(|i| i as f64 * 0.1).collect(),
            score: score.iter().map(|&v| Some(v)).collect(),
        }
    }

    #[test]
    fn the_peak_is_where_detection_stops() {
        let s = series(&[0.0, 3.0, 5.0, 4.0, 6.0, 1.0, 9.0, 9.0, 0.0]);
        let w = EvalWindow {
            t_start_secs: 0.1,
            t_end_secs: 0.75,
        };
        let peak = peak_confirmable(&s, 3, w).unwrap();
        assert_eq!(peak, 4.0);
        assert!(detection_in_window(&s, peak, 3, w).is_some());
        assert!(detection_in_window(&s, peak + 1e-9, 3, w).is_none());
        // Too short a window for K = 3 scores.
        let short = EvalWindow {
            t_start_secs: 0.1,
            t_end_secs: 0.25,
        };
        assert_eq!(peak_confirmable(&s, 3, short), None);
    }

    #[test]
    fn false_alarm_time_matches_the_direct_count_at_every_threshold() {
        let mut x = 0.3f64;
        let score: Vec<f64> = (0..400)
            .map(|_| {
                x = (x * 3.7 * (1.0 - x)).clamp(0.01, 0.99);
                x
            })
            .collect();
        let set = vec![series(&score), series(&score[100..])];
        let rule = ConfirmRule {
            k: 3,
            skip_secs: 0.5,
        };
        let curve = FalseAlarmCurve::new(&set, rule);
        let odd = |_: usize, i: usize| i % 2 == 1;
        let masked = FalseAlarmCurve::new_where(&set, rule, &odd);
        for g in [0.0, 0.2, 0.5, 0.7, 0.9, 0.95, 1.5] {
            let direct_masked =
                crate::metrics::false_alarm_fraction_where(&set, g, rule.k, rule.skip_secs, &odd);
            assert!((masked.fa_t(g) - direct_masked).abs() < 1e-12);
            let direct = false_alarm_fraction(&set, g, rule);
            assert!(
                (curve.fa_t(g) - direct).abs() < 1e-12,
                "γ {g}: {} against {direct}",
                curve.fa_t(g)
            );
        }
    }

    #[test]
    fn recall_at_a_budget_takes_the_best_point_within_it() {
        let free = FalseAlarmCurve::new(
            &[series(&[0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0])],
            ConfirmRule {
                k: 1,
                skip_secs: 0.0,
            },
        );
        let peaks = [Some(9.5), Some(7.5), Some(4.5), None];
        let curve = operating_curve(&peaks, &free);
        assert_eq!(curve.len(), 3);
        assert_eq!(curve[0].recall, 0.25);
        assert_eq!(curve[0].fa_t, 0.0);
        assert!((curve[1].fa_t - 0.2).abs() < 1e-12);
        assert_eq!(recall_at(&curve, 0.0), 0.25);
        assert_eq!(recall_at(&curve, 0.25), 0.5);
        assert_eq!(recall_at(&curve, 1.0), 0.75);
    }
}
