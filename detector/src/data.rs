//! Training data: windows of state–command pairs cut from recordings, and their normalisation.
//!
//! With state exclusion (the default) a window ending at sample t has anchor `a = t − H`; the
//! predictor sees states over `(a − L, a]`, commands over `(a − L, t]`, and predicts the states over
//! `(a, t]`. With exclusion off, decoder query h (1-based) also receives the measured state at
//! `a + h − 1`, so the last query sees the state just before t (the paper's ablation).

use copre_robot::Sample;
use serde::{Deserialize, Serialize};

/// Shape of the windows a predictor consumes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct WindowSpec {
    /// L: history samples whose state and command enter the encoder.
    pub history: usize,
    /// H: predicted steps; the anchor is H samples before the scored sample.
    pub horizon: usize,
    /// Whether measured states inside the prediction interval are withheld.
    pub state_exclusion: bool,
}

impl Default for WindowSpec {
    fn default() -> Self {
        Self {
            history: 20,
            horizon: 3,
            state_exclusion: true,
        }
    }
}

impl WindowSpec {
    /// Samples a window spans: L + H.
    pub fn span(&self) -> usize {
        self.history + self.horizon
    }
}

/// Flattens a sample's state into `x = [q, q̇, τ]`.
pub fn state_features(s: &Sample, out: &mut Vec<f32>) {
    out.extend(s.state.q_rad.iter().map(|v| *v as f32));
    out.extend(s.state.qd_rad_s.iter().map(|v| *v as f32));
    out.extend(s.state.tau_nm.iter().map(|v| *v as f32));
}

/// Flattens a sample's command into `u = [q_cmd, q̇_cmd]`.
pub fn command_features(s: &Sample, out: &mut Vec<f32>) {
    out.extend(s.command.q_rad.iter().map(|v| *v as f32));
    out.extend(s.command.qd_rad_s.iter().map(|v| *v as f32));
}

/// Per-feature affine normalisation, `z = (v − mean) / std`, from training statistics.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Normalizer {
    /// Means of x = [q, q̇, τ].
    pub x_mean: Vec<f32>,
    /// Standard deviations of x (floored).
    pub x_std: Vec<f32>,
    /// Means of u = [q_cmd, q̇_cmd].
    pub u_mean: Vec<f32>,
    /// Standard deviations of u (floored).
    pub u_std: Vec<f32>,
}

/// Floor on normalisation scales, so a constant feature does not divide by zero.
pub const STD_FLOOR: f32 = 1e-6;

impl Normalizer {
    /// Statistics over every sample of the given runs (f64 accumulation).
    pub fn fit(runs: &[&[Sample]]) -> Option<Self> {
        let first = runs.iter().find_map(|r| r.first())?;
        let d = first.state.q_rad.len();
        let (mut xs, mut us) = (Vec::new(), Vec::new());
        let mut acc_x = Moments::new(3 * d);
        let mut acc_u = Moments::new(2 * d);
        for run in runs {
            for s in run.iter() {
                xs.clear();
                us.clear();
                state_features(s, &mut xs);
                command_features(s, &mut us);
                if xs.len() != 3 * d || us.len() != 2 * d {
                    return None;
                }
                acc_x.push(&xs);
                acc_u.push(&us);
            }
        }
        let (x_mean, x_std) = acc_x.finish();
        let (u_mean, u_std) = acc_u.finish();
        Some(Self {
            x_mean,
            x_std,
            u_mean,
            u_std,
        })
    }

    /// Normalises a state vector in place.
    pub fn norm_x(&self, x: &mut [f32]) {
        for ((v, m), s) in x.iter_mut().zip(&self.x_mean).zip(&self.x_std) {
            *v = (*v - m) / s;
        }
    }

    /// Normalises a command vector in place.
    pub fn norm_u(&self, u: &mut [f32]) {
        for ((v, m), s) in u.iter_mut().zip(&self.u_mean).zip(&self.u_std) {
            *v = (*v - m) / s;
        }
    }

    /// Restores feature `k` of a normalised state to its units.
    pub fn denorm_x(&self, k: usize, z: f32) -> f64 {
        (z as f64) * (self.x_std[k] as f64) + self.x_mean[k] as f64
    }
}

struct Moments {
    n: f64,
    sum: Vec<f64>,
    sum_sq: Vec<f64>,
}

impl Moments {
    fn new(d: usize) -> Self {
        Self {
            n: 0.0,
            sum: vec![0.0; d],
            sum_sq: vec![0.0; d],
        }
    }
    fn push(&mut self, v: &[f32]) {
        self.n += 1.0;
        for (k, x) in v.iter().enumerate() {
            let x = *x as f64;
            self.sum[k] += x;
            self.sum_sq[k] += x * x;
        }
    }
    fn finish(&self) -> (Vec<f32>, Vec<f32>) {
        let n = self.n.max(1.0);
        let mean: Vec<f64> = self.sum.iter().map(|s| s / n).collect();
        let std = self
            .sum_sq
            .iter()
            .zip(&mean)
            .map(|(s2, m)| ((s2 / n - m * m).max(0.0).sqrt() as f32).max(STD_FLOOR))
            .collect();
        (mean.iter().map(|m| *m as f32).collect(), std)
    }
}

/// Indices `t` of a run at which a full window ends without crossing a timing fault.
///
/// `bad_intervals` holds indices `i` such that the interval from sample `i − 1` to `i` is a gap,
/// a duplicate timestamp or non-monotonic; no window may contain such an interval.
pub fn valid_window_ends(
    n_samples: usize,
    spec: WindowSpec,
    bad_intervals: &[usize],
) -> Vec<usize> {
    let span = spec.span();
    if n_samples < span {
        return Vec::new();
    }
    let mut bad = vec![false; n_samples];
    for &i in bad_intervals {
        if i < n_samples {
            bad[i] = true;
        }
    }
    // last_bad[t] = largest bad interval index ≤ t.
    let mut out = Vec::new();
    let mut last_bad: Option<usize> = None;
    for (t, &is_bad) in bad.iter().enumerate() {
        if is_bad {
            last_bad = Some(t);
        }
        if t + 1 >= span {
            let start = t + 1 - span;
            // The window covers samples start..=t, so intervals start+1..=t.
            if last_bad.is_none_or(|b| b <= start) {
                out.push(t);
            }
        }
    }
    out
}

/// Fills the normalised inputs and targets of the window ending at sample `t`.
///
/// Layout (row-major): `xs` L×3d, `us` L×2d, `xq` H×3d (decoder query states: the anchor repeated,
/// or with exclusion off the state preceding each step), `uf` H×2d, `y` H×3d (targets).
#[allow(clippy::too_many_arguments)]
pub fn fill_window(
    run: &[Sample],
    t: usize,
    spec: WindowSpec,
    norm: &Normalizer,
    xs: &mut Vec<f32>,
    us: &mut Vec<f32>,
    xq: &mut Vec<f32>,
    uf: &mut Vec<f32>,
    y: Option<&mut Vec<f32>>,
) {
    let (l, h) = (spec.history, spec.horizon);
    let a = t - h;
    let mut tmp = Vec::with_capacity(64);
    for sample in &run[a + 1 - l..=a] {
        tmp.clear();
        state_features(sample, &mut tmp);
        norm.norm_x(&mut tmp);
        xs.extend_from_slice(&tmp);
        tmp.clear();
        command_features(sample, &mut tmp);
        norm.norm_u(&mut tmp);
        us.extend_from_slice(&tmp);
    }
    for step in 1..=h {
        let q_idx = if spec.state_exclusion {
            a
        } else {
            a + step - 1
        };
        tmp.clear();
        state_features(&run[q_idx], &mut tmp);
        norm.norm_x(&mut tmp);
        xq.extend_from_slice(&tmp);
        tmp.clear();
        command_features(&run[a + step], &mut tmp);
        norm.norm_u(&mut tmp);
        uf.extend_from_slice(&tmp);
    }
    if let Some(y) = y {
        for sample in &run[a + 1..=t] {
            tmp.clear();
            state_features(sample, &mut tmp);
            norm.norm_x(&mut tmp);
            y.extend_from_slice(&tmp);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use copre_robot::{JointCommand, JointState};

    fn run(n: usize) -> Vec<Sample> {
        (0..n)
            .map(|i| {
                let v = i as f64;
                Sample {
                    state: JointState {
                        t_secs: v * 0.02,
                        q_rad: vec![v],
                        qd_rad_s: vec![10.0 + v],
                        tau_nm: vec![100.0 + v],
                    },
                    command: JointCommand::hold(vec![1000.0 + v], vec![1.0], vec![0.1]),
                }
            })
            .collect()
    }

    fn identity() -> Normalizer {
        Normalizer {
            x_mean: vec![0.0; 3],
            x_std: vec![1.0; 3],
            u_mean: vec![0.0; 2],
            u_std: vec![1.0; 2],
        }
    }

    #[test]
    fn exclusion_withholds_states_after_the_anchor() {
        let r = run(30);
        let spec = WindowSpec {
            history: 4,
            horizon: 3,
            state_exclusion: true,
        };
        let (mut xs, mut us, mut xq, mut uf, mut y) = (vec![], vec![], vec![], vec![], vec![]);
        fill_window(
            &r,
            10,
            spec,
            &identity(),
            &mut xs,
            &mut us,
            &mut xq,
            &mut uf,
            Some(&mut y),
        );
        // Anchor a = 7: states 4..=7, queries all carry state 7, commands of 8..=10, targets 8..=10.
        assert_eq!(
            xs.iter().step_by(3).copied().collect::<Vec<_>>(),
            [4.0, 5.0, 6.0, 7.0]
        );
        assert_eq!(
            xq.iter().step_by(3).copied().collect::<Vec<_>>(),
            [7.0, 7.0, 7.0]
        );
        assert_eq!(
            uf.iter().step_by(2).copied().collect::<Vec<_>>(),
            [1008.0, 1009.0, 1010.0]
        );
        assert_eq!(
            y.iter().step_by(3).copied().collect::<Vec<_>>(),
            [8.0, 9.0, 10.0]
        );
        assert!(
            xs.iter()
                .chain(&xq)
                .all(|v| *v < 8.0 || *v >= 10.0 && *v < 18.0 || *v >= 100.0 && *v < 108.0)
        );
    }

    #[test]
    fn exclusion_off_gives_the_preceding_state() {
        let r = run(30);
        let spec = WindowSpec {
            history: 4,
            horizon: 3,
            state_exclusion: false,
        };
        let (mut xs, mut us, mut xq, mut uf) = (vec![], vec![], vec![], vec![]);
        fill_window(
            &r,
            10,
            spec,
            &identity(),
            &mut xs,
            &mut us,
            &mut xq,
            &mut uf,
            None,
        );
        assert_eq!(
            xq.iter().step_by(3).copied().collect::<Vec<_>>(),
            [7.0, 8.0, 9.0]
        );
    }

    #[test]
    fn windows_never_cross_a_timing_fault() {
        let spec = WindowSpec {
            history: 2,
            horizon: 1,
            state_exclusion: true,
        };
        // Interval 5 (between samples 4 and 5) is a gap.
        let ends = valid_window_ends(10, spec, &[5]);
        assert_eq!(ends, [2, 3, 4, 7, 8, 9]);
    }

    #[test]
    fn normalizer_uses_training_statistics() {
        let r = run(5);
        let n = Normalizer::fit(&[&r]).unwrap();
        assert!((n.x_mean[0] - 2.0).abs() < 1e-6);
        assert!((n.x_std[0] - 2.0f32.sqrt()).abs() < 1e-5);
        let mut x = vec![2.0, 12.0, 102.0];
        n.norm_x(&mut x);
        assert!(x.iter().all(|v| v.abs() < 1e-5));
    }
}
