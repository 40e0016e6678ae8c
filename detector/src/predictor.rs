//! The nominal-torque predictor behind a trait, so that other predictor families plug in.
//!
//! A [`TorquePredictor`] maps the window ending at sample t (states over `(t_a − L, t_a]`,
//! commands over `(t_a − L, t]`, `t_a = t − H`) to the torque it expects at t, in N·m: the
//! final predicted step H. [`TransformerPredictor`] is the paper's transformer with its
//! training normalisation; with state exclusion off it also takes the measured states over
//! `[t_a, t)`, one per decoder query (see [`crate::nn::TransformerConfig::state_exclusion`]).

use copre_robot::Sample;

use crate::data::{Normalizer, WindowSpec, command_features, state_features};
use crate::nn::{CopreTransformer, TransformerConfig, WindowBatch};
use crate::{Error, Result};

/// A predictor of the contact-free joint torque at the last sample of a window.
pub trait TorquePredictor: Send {
    /// A short name of the predictor family (for reports and config files).
    fn name(&self) -> &str;

    /// The window it consumes (L, H, state exclusion).
    fn window_spec(&self) -> WindowSpec;

    /// The number of joints.
    fn joints(&self) -> usize;

    /// Predicted torques (N·m, one vector of `joints` per entry of `ends`) at the final step H of
    /// the windows of `run` ending at the sample indices `ends`. Every window must lie inside
    /// `run` (`end + 1 ≥ L + H`); checking that no window crosses a timing fault is the caller's.
    ///
    /// # Errors
    /// [`Error::Data`] for a window outside the run or a sample with another joint count.
    fn predict_torque_batch(&self, run: &[Sample], ends: &[usize]) -> Result<Vec<Vec<f64>>>;

    /// The predicted torque (N·m) at the last of `recent`, the streaming path: `recent` holds
    /// at least L + H consecutive samples, oldest first; only the last L + H are used. Equal to
    /// [`Self::predict_torque_batch`] on the same window, bit for bit.
    ///
    /// # Errors
    /// As [`Self::predict_torque_batch`].
    fn predict_torque_one(&mut self, recent: &[Sample]) -> Result<Vec<f64>>;
}

/// The paper's transformer predictor with the normalisation of its training data.
#[derive(Clone, Debug)]
pub struct TransformerPredictor {
    model: CopreTransformer,
    norm: Normalizer,
    spec: WindowSpec,
    joints: usize,
    xs: Vec<f32>,
    us: Vec<f32>,
    uf: Vec<f32>,
    xq: Vec<f32>,
    out: Vec<f32>,
}

impl TransformerPredictor {
    /// Wraps a transformer and its normaliser; the window (L, H, state exclusion) is the
    /// architecture's.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] when the normaliser's sizes do not match the architecture.
    pub fn new(model: CopreTransformer, norm: Normalizer) -> Result<Self> {
        let cfg = model.config().clone();
        let spec = WindowSpec {
            history: cfg.history_steps,
            horizon: cfg.horizon_steps,
            state_exclusion: cfg.state_exclusion,
        };
        check_sizes(&cfg, &norm)?;
        Ok(Self {
            model,
            norm,
            spec,
            joints: cfg.state_dim / 3,
            xs: Vec::new(),
            us: Vec::new(),
            uf: Vec::new(),
            xq: Vec::new(),
            out: vec![0.0; cfg.horizon_steps * cfg.state_dim],
        })
    }

    /// Refuses a window spec the transformer cannot serve: it needs L ≥ 1 and H ≥ 1; both
    /// state-exclusion settings are served.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] naming `history` or `horizon` when it is 0.
    pub fn check_spec(spec: WindowSpec) -> Result<()> {
        for (field, v) in [("history", spec.history), ("horizon", spec.horizon)] {
            if v == 0 {
                return Err(Error::InvalidConfig {
                    field,
                    message: "must be at least 1 sample".to_owned(),
                });
            }
        }
        Ok(())
    }

    /// The network.
    pub fn model(&self) -> &CopreTransformer {
        &self.model
    }

    /// The network, for training.
    pub fn model_mut(&mut self) -> &mut CopreTransformer {
        &mut self.model
    }

    /// The normalisation of inputs and targets.
    pub fn normalizer(&self) -> &Normalizer {
        &self.norm
    }

    /// Appends the normalised inputs of the window ending at `t` to the buffers `xs`, `us`, `uf`
    /// and, with state exclusion off, `xq` (the states at `a..t`, query h's at `a + h − 1`).
    fn push_window(&self, run: &[Sample], t: usize, bufs: [&mut Vec<f32>; 4]) -> Result<()> {
        let (l, h, d) = (self.spec.history, self.spec.horizon, self.joints);
        if t >= run.len() || t + 1 < l + h {
            return Err(Error::Data {
                path: Default::default(),
                message: format!(
                    "window ending at sample {t} does not fit in a run of {} samples (needs {})",
                    run.len(),
                    l + h
                ),
            });
        }
        let [xs, us, uf, xq] = bufs;
        let a = t - h;
        let measured_queries = !self.spec.state_exclusion;
        for (i, s) in run.iter().enumerate().take(t + 1).skip(a + 1 - l) {
            if s.state.q_rad.len() != d
                || s.state.qd_rad_s.len() != d
                || s.state.tau_nm.len() != d
                || s.command.q_rad.len() != d
                || s.command.qd_rad_s.len() != d
            {
                return Err(Error::Data {
                    path: Default::default(),
                    message: format!("sample {i} does not have {d} joints in every field"),
                });
            }
            let dst = if i <= a { &mut *us } else { &mut *uf };
            let start = dst.len();
            command_features(s, dst);
            self.norm.norm_u(&mut dst[start..]);
            if i <= a {
                let start = xs.len();
                state_features(s, xs);
                self.norm.norm_x(&mut xs[start..]);
            }
            if measured_queries && i >= a && i < t {
                let start = xq.len();
                state_features(s, xq);
                self.norm.norm_x(&mut xq[start..]);
            }
        }
        Ok(())
    }

    /// The final-step torque of a prediction `(H, SX)`, denormalised to N·m.
    fn final_torque(&self, pred: &[f32]) -> Vec<f64> {
        let (h, d) = (self.spec.horizon, self.joints);
        let sx = 3 * d;
        let last = &pred[(h - 1) * sx..h * sx];
        (0..d)
            .map(|j| self.norm.denorm_x(2 * d + j, last[2 * d + j]))
            .collect()
    }
}

/// Checks that a normaliser fits an architecture.
fn check_sizes(cfg: &TransformerConfig, norm: &Normalizer) -> Result<()> {
    if !cfg.state_dim.is_multiple_of(3) || cfg.command_dim * 3 != cfg.state_dim * 2 {
        return Err(Error::InvalidConfig {
            field: "state_dim",
            message: format!(
                "state width {} and command width {} are not 3·joints and 2·joints",
                cfg.state_dim, cfg.command_dim
            ),
        });
    }
    for (field, got, want) in [
        ("normalizer.x_mean", norm.x_mean.len(), cfg.state_dim),
        ("normalizer.x_std", norm.x_std.len(), cfg.state_dim),
        ("normalizer.u_mean", norm.u_mean.len(), cfg.command_dim),
        ("normalizer.u_std", norm.u_std.len(), cfg.command_dim),
    ] {
        if got != want {
            return Err(Error::InvalidConfig {
                field,
                message: format!("{got} values for a model of width {want}"),
            });
        }
    }
    Ok(())
}

impl TorquePredictor for TransformerPredictor {
    fn name(&self) -> &str {
        "copre-transformer"
    }

    fn window_spec(&self) -> WindowSpec {
        self.spec
    }

    fn joints(&self) -> usize {
        self.joints
    }

    fn predict_torque_batch(&self, run: &[Sample], ends: &[usize]) -> Result<Vec<Vec<f64>>> {
        let dims = self.model.config().dims();
        let mut batch = WindowBatch {
            b: ends.len(),
            xs: Vec::with_capacity(ends.len() * dims.xs_len()),
            us: Vec::with_capacity(ends.len() * dims.us_len()),
            uf: Vec::with_capacity(ends.len() * dims.uf_len()),
            xq: Vec::new(),
        };
        for &t in ends {
            let bufs = [&mut batch.xs, &mut batch.us, &mut batch.uf, &mut batch.xq];
            self.push_window(run, t, bufs)?;
        }
        let pred = self.model.predict_windows(&batch)?;
        Ok(pred
            .chunks_exact(dims.out_len())
            .map(|p| self.final_torque(p))
            .collect())
    }

    fn predict_torque_one(&mut self, recent: &[Sample]) -> Result<Vec<f64>> {
        let span = self.spec.span();
        let window = &recent[recent.len().saturating_sub(span)..];
        let (mut xs, mut us, mut uf, mut xq) = (
            std::mem::take(&mut self.xs),
            std::mem::take(&mut self.us),
            std::mem::take(&mut self.uf),
            std::mem::take(&mut self.xq),
        );
        xs.clear();
        us.clear();
        uf.clear();
        xq.clear();
        let pushed = self.push_window(
            window,
            window.len().wrapping_sub(1),
            [&mut xs, &mut us, &mut uf, &mut xq],
        );
        let result = pushed.and_then(|()| {
            self.model
                .predict_one_with_queries(&xs, &us, &xq, &uf, &mut self.out)
        });
        (self.xs, self.us, self.uf, self.xq) = (xs, us, uf, xq);
        result?;
        Ok(self.final_torque(&self.out))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::Decoding;
    use copre_robot::{JointCommand, JointState};

    fn run(n: usize, d: usize) -> Vec<Sample> {
        (0..n)
            .map(|i| {
                let t = i as f64 * 0.02;
                Sample {
                    state: JointState {
                        t_secs: t,
                        q_rad: (0..d).map(|j| (t + j as f64).sin()).collect(),
                        qd_rad_s: (0..d).map(|j| (t + j as f64).cos()).collect(),
                        tau_nm: (0..d).map(|j| 0.5 * (2.0 * t + j as f64).sin()).collect(),
                    },
                    command: JointCommand::hold(
                        (0..d).map(|j| (t + 0.05 + j as f64).sin()).collect(),
                        vec![10.0; d],
                        vec![1.0; d],
                    ),
                }
            })
            .collect()
    }

    fn predictor_with(
        d: usize,
        variant: impl FnOnce(&mut TransformerConfig),
    ) -> TransformerPredictor {
        let mut cfg = TransformerConfig::paper(d);
        cfg.d_model = 16;
        cfg.ff = 32;
        variant(&mut cfg);
        let model = CopreTransformer::new(&cfg, 7).unwrap();
        let samples = run(50, d);
        let norm = Normalizer::fit(&[&samples]).unwrap();
        TransformerPredictor::new(model, norm).unwrap()
    }

    fn predictor(d: usize) -> TransformerPredictor {
        predictor_with(d, |_| {})
    }

    #[test]
    fn streaming_and_batch_predictions_are_bitwise_equal() {
        let mut p = predictor(2);
        let samples = run(40, 2);
        let ends: Vec<usize> = (22..40).collect();
        let batch = p.predict_torque_batch(&samples, &ends).unwrap();
        for (k, &t) in ends.iter().enumerate() {
            let one = p.predict_torque_one(&samples[..=t]).unwrap();
            assert_eq!(one, batch[k], "window ending at {t}");
            assert!(one.iter().all(|v| v.is_finite()));
        }
    }

    #[test]
    fn windows_outside_the_run_and_wrong_joint_counts_are_refused() {
        let mut p = predictor(2);
        let samples = run(40, 2);
        assert!(matches!(
            p.predict_torque_batch(&samples, &[21]),
            Err(Error::Data { .. })
        ));
        assert!(p.predict_torque_batch(&samples, &[22]).is_ok());
        assert!(matches!(
            p.predict_torque_one(&samples[..10]),
            Err(Error::Data { .. })
        ));
        let other = run(40, 3);
        assert!(matches!(
            p.predict_torque_one(&other),
            Err(Error::Data { .. })
        ));
    }

    /// Streaming equals the batch bit for bit with exclusion off (per-query measured states)
    /// and with the autoregressive rollout, at every horizon the ablations sweep.
    #[test]
    fn the_variants_stream_like_the_batch_bit_for_bit() {
        let samples = run(40, 2);
        for horizon in 1..=5 {
            for (exclusion, decoding) in
                [(false, Decoding::Direct), (true, Decoding::Autoregressive)]
            {
                let mut p = predictor_with(2, |c| {
                    c.horizon_steps = horizon;
                    c.state_exclusion = exclusion;
                    c.decoding = decoding;
                });
                assert_eq!(p.window_spec().state_exclusion, exclusion);
                assert_eq!(p.window_spec().horizon, horizon);
                let ends: Vec<usize> = (20 + horizon - 1..40).collect();
                let batch = p.predict_torque_batch(&samples, &ends).unwrap();
                for (k, &t) in ends.iter().enumerate() {
                    let one = p.predict_torque_one(&samples[..=t]).unwrap();
                    assert_eq!(
                        one, batch[k],
                        "H {horizon} {decoding:?} window ending at {t}"
                    );
                    assert!(one.iter().all(|v| v.is_finite()));
                }
            }
        }
    }

    /// With exclusion off the prediction at t moves with the measured state at t − 1 (inside
    /// the interval); with exclusion on it does not, and it moves with the anchor's.
    #[test]
    fn only_exclusion_off_sees_states_inside_the_prediction_interval() {
        let samples = run(40, 2);
        let t = 30;
        let mut bent = samples.clone();
        bent[t - 1].state.tau_nm[0] += 0.3;
        let mut anchor_bent = samples.clone();
        anchor_bent[t - 3].state.tau_nm[0] += 0.3;
        let on = predictor(2);
        let off = predictor_with(2, |c| c.state_exclusion = false);
        let at = |p: &TransformerPredictor, s: &[Sample]| p.predict_torque_batch(s, &[t]).unwrap();
        assert_eq!(at(&on, &samples), at(&on, &bent));
        assert_ne!(at(&on, &samples), at(&on, &anchor_bent));
        assert_ne!(at(&off, &samples), at(&off, &bent));
    }

    #[test]
    fn both_exclusion_settings_are_served_and_empty_windows_refused() {
        for state_exclusion in [true, false] {
            let spec = WindowSpec {
                state_exclusion,
                ..WindowSpec::default()
            };
            assert!(TransformerPredictor::check_spec(spec).is_ok());
        }
        let spec = WindowSpec {
            horizon: 0,
            ..WindowSpec::default()
        };
        assert!(matches!(
            TransformerPredictor::check_spec(spec),
            Err(Error::InvalidConfig {
                field: "horizon",
                ..
            })
        ));
    }
}
