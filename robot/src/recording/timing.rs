//! [`TimingReport`]: the sampling flaws of a recording, reported and never silently bridged.

/// An interval longer than this many median periods is a gap.
pub const GAP_FACTOR: f64 = 1.5;

/// How regularly a sequence of samples was taken. Indices refer to the sequence the report
/// was made from ([`crate::recording::Recording::samples`] for a recording); index `i` names
/// the interval from sample `i − 1` to sample `i`.
#[derive(Clone, Debug, PartialEq)]
pub struct TimingReport {
    /// Median of the positive intervals between consecutive samples, seconds; 0 when there
    /// are no two samples with increasing times.
    pub median_period_secs: f64,
    /// `(i, interval_secs)` for every interval longer than [`GAP_FACTOR`] × the median.
    pub gaps: Vec<(usize, f64)>,
    /// Every `i` whose time equals that of sample `i − 1`.
    pub duplicates: Vec<usize>,
    /// Every `i` whose time is earlier than that of sample `i − 1`.
    pub non_monotonic: Vec<usize>,
}

impl TimingReport {
    /// Analyses sample times in the order they were recorded.
    pub fn from_times(t_secs: &[f64]) -> Self {
        let mut positive: Vec<f64> = t_secs
            .windows(2)
            .map(|w| w[1] - w[0])
            .filter(|&dt| dt > 0.0)
            .collect();
        positive.sort_by(f64::total_cmp);
        let median_period_secs = match positive.len() {
            0 => 0.0,
            n if n % 2 == 1 => positive[n / 2],
            n => 0.5 * (positive[n / 2 - 1] + positive[n / 2]),
        };
        let mut report = Self {
            median_period_secs,
            gaps: Vec::new(),
            duplicates: Vec::new(),
            non_monotonic: Vec::new(),
        };
        for (i, w) in t_secs.windows(2).enumerate() {
            let dt = w[1] - w[0];
            if dt == 0.0 {
                report.duplicates.push(i + 1);
            } else if dt < 0.0 {
                report.non_monotonic.push(i + 1);
            } else if median_period_secs > 0.0 && dt > GAP_FACTOR * median_period_secs {
                report.gaps.push((i + 1, dt));
            }
        }
        report
    }

    /// Whether the samples are strictly increasing without gaps.
    pub fn is_clean(&self) -> bool {
        self.gaps.is_empty() && self.duplicates.is_empty() && self.non_monotonic.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regular_samples_are_clean() {
        let t: Vec<f64> = (0..100).map(|i| i as f64 * 0.002).collect();
        let r = TimingReport::from_times(&t);
        assert!((r.median_period_secs - 0.002).abs() < 1e-12);
        assert!(r.is_clean(), "{r:?}");
    }

    #[test]
    fn finds_a_gap_a_duplicate_and_a_step_back() {
        let t = [0.0, 0.01, 0.02, 0.02, 0.03, 0.06, 0.07, 0.068, 0.08];
        let r = TimingReport::from_times(&t);
        assert!((r.median_period_secs - 0.01).abs() < 1e-12, "{r:?}");
        assert_eq!(r.duplicates, vec![3]);
        assert_eq!(r.gaps.len(), 1);
        assert_eq!(r.gaps[0].0, 5);
        assert!((r.gaps[0].1 - 0.03).abs() < 1e-12);
        assert_eq!(r.non_monotonic, vec![7]);
        assert!(!r.is_clean());
    }

    #[test]
    fn jitter_below_the_factor_is_not_a_gap() {
        let t = [0.0, 0.032, 0.060, 0.100, 0.128];
        assert!(TimingReport::from_times(&t).gaps.is_empty());
    }

    #[test]
    fn degenerate_inputs_give_a_zero_median() {
        assert_eq!(TimingReport::from_times(&[]).median_period_secs, 0.0);
        assert_eq!(TimingReport::from_times(&[1.0]).median_period_secs, 0.0);
        let r = TimingReport::from_times(&[1.0, 1.0]);
        assert_eq!((r.median_period_secs, r.duplicates), (0.0, vec![1]));
    }
}
