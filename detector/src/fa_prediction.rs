//! How far a calibrated threshold carries: the false-alarm time to expect on new contact-free
//! data of the same kind, with an interval, and whether the calibration set was long enough for
//! the rule asked.
//!
//! A threshold calibrated on a set meets its rule on that set by construction (zero alarms under
//! the zero-alarm rule), so the set's own FA_t says nothing about new data. The prediction is an
//! out-of-bag bootstrap over time segments: the monitored time of every calibration run is cut
//! into segments of [`PredictionConfig::segment_secs`]; each resample draws the segments of each
//! motion set with replacement, calibrates γ on the drawn ones under the same rule, and measures
//! FA_t and the alarm count on the segments it did not draw. The spread of those out-of-bag
//! figures over the resamples is the interval. Segments are long against the K-sample window, so
//! the scores' correlation within a few samples stays inside a segment; correlation over longer
//! times (drift) is what the interval cannot see, and is why it is an estimate for data like the
//! calibration set, not for an arm that changed.

use rand::{Rng as _, SeedableRng as _};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::calibrate::{
    CalibrationRule, ConfirmRule, ScoreSeries, monitored_range, sample_weights, window_minima,
};

/// Settings of the prediction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PredictionConfig {
    /// Length of the bootstrap's segments, s.
    pub segment_secs: f64,
    /// Bootstrap resamples.
    pub resamples: usize,
    /// Seed of the resampling.
    pub seed: u64,
    /// Fewest segments for an interval worth reporting without a warning.
    pub min_segments: usize,
}

impl Default for PredictionConfig {
    /// 10 s segments (hundreds of samples at 31–500 Hz, many K-windows), 200 resamples, at
    /// least 20 segments (200 s of monitored time). Assumed values.
    fn default() -> Self {
        Self {
            segment_secs: 10.0,
            resamples: 200,
            seed: 0x00fa_0000_0000_0001,
            min_segments: 20,
        }
    }
}

/// The false-alarm time and rate to expect at a rule's threshold on new data like the
/// calibration set's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FaPrediction {
    /// Mean out-of-bag FA_t over the resamples, a fraction.
    pub fa_t: f64,
    /// 2.5th and 97.5th percentiles of the out-of-bag FA_t, fractions.
    pub fa_t_interval: (f64, f64),
    /// Mean out-of-bag confirmed alarms per hour of monitored time.
    pub alarms_per_hour: f64,
    /// 2.5th and 97.5th percentiles of the out-of-bag alarms per hour.
    pub alarms_per_hour_interval: (f64, f64),
    /// Monitored time of the calibration set, s.
    pub monitored_secs: f64,
    /// Segments the monitored time was cut into.
    pub segments: usize,
    /// Length of each segment, s.
    pub segment_secs: f64,
    /// Resamples that had out-of-bag segments (the interval's sample size).
    pub resamples: usize,
    /// Where the set is too short for the rule, in words (empty when it is not).
    pub warnings: Vec<String>,
}

/// One segment: the K-window minima of its monitored samples, in order, and their durations.
struct Segment {
    minima: Vec<Option<f64>>,
    weights: Vec<f64>,
}

impl Segment {
    fn secs(&self) -> f64 {
        self.weights.iter().sum()
    }

    /// Time in alarm at `gamma`, s, and the alarms (rising edges; one already on at the
    /// segment's start counts).
    fn alarms(&self, gamma: f64) -> (f64, usize) {
        let (mut secs, mut n, mut prev) = (0.0, 0, false);
        for (m, w) in self.minima.iter().zip(&self.weights) {
            let on = m.is_some_and(|v| v >= gamma);
            if on {
                secs += w;
                if !prev {
                    n += 1;
                }
            }
            prev = on;
        }
        (secs, n)
    }
}

/// Cuts the monitored time of `set`'s runs into segments of `segment_secs`.
fn segments(set: &[ScoreSeries], confirm: ConfirmRule, segment_secs: f64) -> Vec<Segment> {
    let mut out = Vec::new();
    for s in set {
        let minima = window_minima(&s.score, confirm.k);
        let weights = sample_weights(&s.t_secs);
        let mut current: Option<(f64, Segment)> = None;
        for i in monitored_range(s, confirm.skip_secs) {
            let t = s.t_secs[i];
            if current
                .as_ref()
                .is_some_and(|(t0, _)| t - t0 >= segment_secs)
            {
                out.extend(current.take().map(|(_, seg)| seg));
            }
            let (_, seg) = current.get_or_insert_with(|| {
                (
                    t,
                    Segment {
                        minima: Vec::new(),
                        weights: Vec::new(),
                    },
                )
            });
            seg.minima.push(minima[i]);
            seg.weights.push(weights[i]);
        }
        // A last piece shorter than half a segment joins the one before it.
        if let Some((_, seg)) = current {
            match out.last_mut() {
                Some(prev) if seg.secs() < 0.5 * segment_secs => {
                    prev.minima.extend(seg.minima);
                    prev.weights.extend(seg.weights);
                }
                _ => out.push(seg),
            }
        }
    }
    out
}

/// The lowest γ meeting `budget` on the segments `chosen` (with repeats) of one set.
fn lowest_gamma(segs: &[Segment], chosen: &[usize], budget: f64) -> f64 {
    let mut pts: Vec<(f64, f64)> = Vec::new();
    let mut total = 0.0;
    for &c in chosen {
        let s = &segs[c];
        total += s.secs();
        pts.extend(
            s.minima
                .iter()
                .zip(&s.weights)
                .filter_map(|(m, w)| m.map(|v| (v, *w))),
        );
    }
    crate::calibrate::lowest_gamma_of_points(pts, total, budget)
}

/// The percentile `p` (0–1) of `v` (sorted in place), by the nearest rank.
fn percentile(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return 0.0;
    }
    v[((v.len() - 1) as f64 * p).round() as usize]
}

/// Predicts FA_t and the alarm rate of `rule`'s threshold on new data like `sets` (the motion
/// sets of a calibration, as [`crate::calibrate::calibrate_threshold`] takes them), and says
/// where the sets are too short for the rule.
pub fn predict_false_alarms(
    sets: &[Vec<ScoreSeries>],
    rule: CalibrationRule,
    confirm: ConfirmRule,
    config: PredictionConfig,
) -> FaPrediction {
    let budget = match rule {
        CalibrationRule::ZeroAlarm => 0.0,
        CalibrationRule::FaBudget { budget } => budget.max(0.0),
    };
    let segs: Vec<Vec<Segment>> = sets
        .iter()
        .map(|s| segments(s, confirm, config.segment_secs))
        .collect();
    let monitored_secs: f64 = segs.iter().flatten().map(Segment::secs).sum();
    let n_segments: usize = segs.iter().map(Vec::len).sum();
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let (mut fa, mut rate) = (Vec::new(), Vec::new());
    for _ in 0..config.resamples {
        let drawn: Vec<Vec<usize>> = segs
            .iter()
            .map(|s| (0..s.len()).map(|_| rng.random_range(0..s.len())).collect())
            .collect();
        let gamma = segs
            .iter()
            .zip(&drawn)
            .filter(|(s, _)| !s.is_empty())
            .map(|(s, d)| lowest_gamma(s, d, budget))
            .fold(0.0, f64::max);
        let (mut alarm_secs, mut alarms, mut secs) = (0.0, 0, 0.0);
        for (s, d) in segs.iter().zip(&drawn) {
            let mut in_bag = vec![false; s.len()];
            for &i in d {
                in_bag[i] = true;
            }
            for (seg, _) in s.iter().zip(&in_bag).filter(|(_, b)| !**b) {
                let (a, n) = seg.alarms(gamma);
                alarm_secs += a;
                alarms += n;
                secs += seg.secs();
            }
        }
        if secs > 0.0 {
            fa.push(alarm_secs / secs);
            rate.push(alarms as f64 * 3600.0 / secs);
        }
    }
    let mean = |v: &[f64]| {
        if v.is_empty() {
            0.0
        } else {
            v.iter().sum::<f64>() / v.len() as f64
        }
    };
    let (fa_t, alarms_per_hour) = (mean(&fa), mean(&rate));
    let resamples = fa.len();
    let fa_t_interval = (percentile(&mut fa, 0.025), percentile(&mut fa, 0.975));
    let alarms_per_hour_interval = (percentile(&mut rate, 0.025), percentile(&mut rate, 0.975));
    let warnings = shortness_warnings(
        budget,
        monitored_secs,
        n_segments,
        median_dt(sets),
        confirm,
        config,
    );
    FaPrediction {
        fa_t,
        fa_t_interval,
        alarms_per_hour,
        alarms_per_hour_interval,
        monitored_secs,
        segments: n_segments,
        segment_secs: config.segment_secs,
        resamples,
        warnings,
    }
}

/// The median sample interval over all runs, s (0 when there is none).
fn median_dt(sets: &[Vec<ScoreSeries>]) -> f64 {
    let mut dt: Vec<f64> = sets
        .iter()
        .flatten()
        .flat_map(|s| s.t_secs.windows(2).map(|w| w[1] - w[0]))
        .filter(|d| d.is_finite() && *d > 0.0)
        .collect();
    percentile(&mut dt, 0.5)
}

/// Where a calibration of `monitored_secs` in `segments` segments is too short for its rule.
fn shortness_warnings(
    budget: f64,
    monitored_secs: f64,
    segments: usize,
    dt_secs: f64,
    confirm: ConfirmRule,
    config: PredictionConfig,
) -> Vec<String> {
    let mut w = Vec::new();
    if segments < config.min_segments {
        w.push(format!(
            "the calibration set holds {monitored_secs:.0} s of monitored time, {segments} \
             segments of {:.0} s: fewer than {} make the interval unreliable; record more \
             contact-free data of the motions the detector will watch",
            config.segment_secs, config.min_segments
        ));
    }
    if budget > 0.0 {
        // The budget's alarm time, against the shortest confirmed alarm (K samples).
        let shortest_secs = confirm.k.max(1) as f64 * dt_secs;
        let allowed_secs = budget * monitored_secs;
        if shortest_secs > 0.0 && allowed_secs < 10.0 * shortest_secs {
            w.push(format!(
                "a {:.2} % budget of {monitored_secs:.0} s allows {allowed_secs:.2} s of alarm, \
                 fewer than 10 of the shortest confirmed alarms ({shortest_secs:.3} s each): \
                 the threshold rests on a handful of samples",
                budget * 100.0
            ));
        }
    } else if monitored_secs > 0.0 {
        // Rule of three: no alarm in T s bounds the rate at 3/T with 95 % confidence.
        let bound_per_hour = 3.0 * 3600.0 / monitored_secs;
        if bound_per_hour > 6.0 {
            w.push(format!(
                "zero alarms in {monitored_secs:.0} s bound the alarm rate only below \
                 {bound_per_hour:.1} per hour (95 %, rule of three); 30 minutes of \
                 contact-free data bound it below 6 per hour"
            ));
        }
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibrate::{calibrate_threshold, false_alarm_fraction};

    /// `secs` of a contact-free score at 50 Hz: |AR(1) noise| (correlated over a few samples,
    /// as a filtered residual is).
    fn noise(secs: f64, seed: u64) -> ScoreSeries {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let n = (secs * 50.0) as usize;
        let mut x: f64 = 0.0;
        let mut score = Vec::with_capacity(n);
        for _ in 0..n {
            // A sum of four uniforms: near-Gaussian innovations of unit variance.
            let e: f64 = (0..4).map(|_| rng.random::<f64>() - 0.5).sum::<f64>() * 3f64.sqrt();
            x = 0.8 * x + 0.6 * e;
            score.push(Some(x.abs()));
        }
        ScoreSeries {
            t_secs: (0..n).map(|i| i as f64 / 50.0).collect(),
            score,
        }
    }

    const CONFIRM: ConfirmRule = ConfirmRule {
        k: 3,
        skip_secs: 0.0,
    };

    #[test]
    fn the_interval_holds_the_false_alarm_time_of_later_data_like_the_calibration() {
        let rule = CalibrationRule::FaBudget { budget: 0.01 };
        let cal: Vec<ScoreSeries> = (0..6).map(|i| noise(100.0, i)).collect();
        let gamma = calibrate_threshold(std::slice::from_ref(&cal), rule, CONFIRM);
        let p = predict_false_alarms(
            std::slice::from_ref(&cal),
            rule,
            CONFIRM,
            PredictionConfig::default(),
        );
        assert_eq!(p.segments, 60);
        assert!(p.warnings.is_empty(), "{:?}", p.warnings);
        assert!(
            p.fa_t_interval.0 < p.fa_t && p.fa_t < p.fa_t_interval.1,
            "{p:?}"
        );
        // Ten later stretches of the same process, each as long as the calibration: at least 8
        // of their FA_t at the calibrated γ fall in the 95 % interval.
        let mut inside = 0;
        for k in 0..10 {
            let later: Vec<ScoreSeries> = (0..6).map(|i| noise(100.0, 100 + 10 * k + i)).collect();
            let fa = false_alarm_fraction(&later, gamma, CONFIRM);
            if fa >= p.fa_t_interval.0 && fa <= p.fa_t_interval.1 {
                inside += 1;
            }
        }
        assert!(inside >= 8, "{inside} of 10 inside {p:?}");
    }

    #[test]
    fn the_zero_alarm_rule_predicts_alarms_that_the_calibration_set_itself_never_shows() {
        let cal: Vec<ScoreSeries> = (0..3).map(|i| noise(100.0, i)).collect();
        let rule = CalibrationRule::ZeroAlarm;
        let gamma = calibrate_threshold(std::slice::from_ref(&cal), rule, CONFIRM);
        assert_eq!(false_alarm_fraction(&cal, gamma, CONFIRM), 0.0);
        let p = predict_false_alarms(
            std::slice::from_ref(&cal),
            rule,
            CONFIRM,
            PredictionConfig::default(),
        );
        // Out of bag, the maximum of fewer segments is lower: some alarms are expected.
        assert!(p.fa_t > 0.0 && p.alarms_per_hour > 0.0, "{p:?}");
        // 300 s with no alarm bound the rate only below 36 per hour.
        assert!(
            p.warnings.iter().any(|w| w.contains("rule of three")),
            "{p:?}"
        );
    }

    #[test]
    fn a_short_calibration_set_is_flagged_and_a_longer_one_narrows_the_interval() {
        let rule = CalibrationRule::FaBudget { budget: 0.01 };
        let width = |secs: f64| {
            let cal: Vec<ScoreSeries> = (0..2).map(|i| noise(secs, i)).collect();
            let p = predict_false_alarms(&[cal], rule, CONFIRM, PredictionConfig::default());
            (p.fa_t_interval.1 - p.fa_t_interval.0, p.warnings)
        };
        let (short, warned) = width(20.0);
        assert!(
            warned.iter().any(|w| w.contains("fewer than 20")),
            "{warned:?}"
        );
        assert!(warned.iter().any(|w| w.contains("budget")), "{warned:?}");
        let (long, warned) = width(400.0);
        assert!(warned.is_empty(), "{warned:?}");
        assert!(long < short, "{long} vs {short}");
    }

    #[test]
    fn the_prediction_is_seeded() {
        let cal: Vec<ScoreSeries> = (0..3).map(|i| noise(100.0, i)).collect();
        let rule = CalibrationRule::FaBudget { budget: 0.01 };
        let c = PredictionConfig::default();
        let a = predict_false_alarms(std::slice::from_ref(&cal), rule, CONFIRM, c);
        assert_eq!(
            a,
            predict_false_alarms(std::slice::from_ref(&cal), rule, CONFIRM, c)
        );
    }
}
