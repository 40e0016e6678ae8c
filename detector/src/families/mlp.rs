//! The MLP family: the engine's [`Mlp`] (two hidden ReLU layers on the flattened window,
//! `x_anchor + Δ` for each of the H steps) trained like CoPRE on the full-state loss
//! `ℓ_τ + 0.1 ℓ_q + 0.1 ℓ_q̇`.

use copre_robot::Sample;

use crate::data::{Normalizer, WindowSpec};
use crate::dataset::RunData;
use crate::families::common::{check_sets, fit_normalizer, residual_stats, summary, tail};
use crate::families::fit::{
    NormRun, Objective, assemble, final_torque, fit, normalize_runs, push_window,
};
use crate::method::{Fitted, MethodConfig};
use crate::method_predictor::MethodPredictor;
use crate::nn::{Grads, Mlp, MlpConfig, ParamStore, WindowBatch, WindowModel, group_mean_weights};
use crate::predictor::TorquePredictor;
use crate::train::{EpochReport, windows_of};
use crate::{Error, Result};

/// The MLP with the normalisation of its training data.
#[derive(Clone, Debug)]
pub struct MlpPredictor {
    model: Mlp,
    norm: Normalizer,
    spec: WindowSpec,
    joints: usize,
}

impl MlpPredictor {
    /// Wraps an MLP and its normaliser.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] when the normaliser does not fit the network's widths.
    pub fn new(model: Mlp, norm: Normalizer) -> Result<Self> {
        let c = model.config().clone();
        if norm.x_mean.len() != c.state_dim
            || norm.u_mean.len() != c.command_dim
            || !c.state_dim.is_multiple_of(3)
        {
            return Err(Error::InvalidConfig {
                field: "normalizer",
                message: format!(
                    "{} state and {} command values for a network of widths {} and {}",
                    norm.x_mean.len(),
                    norm.u_mean.len(),
                    c.state_dim,
                    c.command_dim
                ),
            });
        }
        Ok(Self {
            spec: WindowSpec {
                history: c.history_steps,
                horizon: c.horizon_steps,
                state_exclusion: true,
            },
            joints: c.state_dim / 3,
            model,
            norm,
        })
    }

    /// The network.
    pub fn model(&self) -> &Mlp {
        &self.model
    }
}

impl TorquePredictor for MlpPredictor {
    fn name(&self) -> &str {
        "mlp"
    }

    fn window_spec(&self) -> WindowSpec {
        self.spec
    }

    fn joints(&self) -> usize {
        self.joints
    }

    fn predict_torque_batch(&self, run: &[Sample], ends: &[usize]) -> Result<Vec<Vec<f64>>> {
        let mut batch = WindowBatch::default();
        for &t in ends {
            push_window(run, t, self.spec, &self.norm, self.joints, &mut batch)?;
        }
        let out = self.model.config().dims().out_len();
        let pred = self.model.predict_windows(&batch)?;
        Ok(pred
            .chunks_exact(out)
            .map(|p| final_torque(&self.norm, p, self.spec.horizon, self.joints))
            .collect())
    }

    fn predict_torque_one(&mut self, recent: &[Sample]) -> Result<Vec<f64>> {
        let (w, t) = tail(recent, self.spec.span());
        let mut batch = WindowBatch::default();
        push_window(w, t, self.spec, &self.norm, self.joints, &mut batch)?;
        let mut out = vec![0.0; self.model.config().dims().out_len()];
        self.model
            .predict_one(&batch.xs, &batch.us, &batch.uf, &mut out)?;
        Ok(final_torque(
            &self.norm,
            &out,
            self.spec.horizon,
            self.joints,
        ))
    }
}

/// Windows per validation chunk.
const EVAL_CHUNK: usize = 1024;

/// A window model with its data, for [`fit`].
pub(crate) struct WindowObjective<'a, M: WindowModel> {
    pub model: M,
    pub train: &'a [NormRun],
    pub val: &'a [NormRun],
    pub spec: WindowSpec,
    pub joints: usize,
    pub weights: Vec<f32>,
}

impl<M: WindowModel> Objective for WindowObjective<'_, M> {
    fn params(&self) -> &ParamStore {
        self.model.params()
    }

    fn params_mut(&mut self) -> &mut ParamStore {
        self.model.params_mut()
    }

    fn loss_and_grad(&self, windows: &[(u32, u32)], grads: &mut Grads) -> Result<f64> {
        let (mut batch, mut y) = (WindowBatch::default(), Vec::new());
        assemble(
            self.train,
            windows,
            self.spec,
            self.joints,
            &mut batch,
            &mut y,
        );
        Ok(f64::from(self.model.loss_and_grad(
            &batch,
            &y,
            &self.weights,
            grads,
        )?))
    }

    fn val_loss(&self, windows: &[(u32, u32)]) -> Result<f64> {
        let (mut batch, mut y) = (WindowBatch::default(), Vec::new());
        let mut total = 0.0;
        for chunk in windows.chunks(EVAL_CHUNK) {
            assemble(self.val, chunk, self.spec, self.joints, &mut batch, &mut y);
            total += f64::from(self.model.loss(&batch, &y, &self.weights)?) * chunk.len() as f64;
        }
        Ok(total / windows.len().max(1) as f64)
    }
}

/// The families' window: L and H of the shared training settings, state exclusion on.
pub(crate) fn family_spec(cfg: &MethodConfig) -> WindowSpec {
    WindowSpec {
        history: cfg.train.history,
        horizon: cfg.train.horizon,
        state_exclusion: true,
    }
}

/// Trains the MLP family.
pub(crate) fn train_mlp(
    train: &[RunData],
    val: &[RunData],
    cfg: &MethodConfig,
    progress: &mut dyn FnMut(&EpochReport),
) -> Result<Fitted> {
    let spec = family_spec(cfg);
    let d = check_sets(train, val, spec)?;
    let norm = fit_normalizer(train)?;
    let arch = MlpConfig {
        hidden: cfg.mlp_hidden,
        history_steps: spec.history,
        horizon_steps: spec.horizon,
        ..MlpConfig::paper(d)
    };
    let mut model = Mlp::new(&arch, cfg.train.seed)?;
    if let Some(t) = cfg.train.threads {
        model.set_threads(t);
    }
    let (tn, vn) = (normalize_runs(train, &norm), normalize_runs(val, &norm));
    let tr: Vec<&RunData> = train.iter().collect();
    let va: Vec<&RunData> = val.iter().collect();
    let mut obj = WindowObjective {
        model,
        train: &tn,
        val: &vn,
        spec,
        joints: d,
        weights: group_mean_weights(&[(d, cfg.train.alpha_q), (d, cfg.train.alpha_qd), (d, 1.0)]),
    };
    let result = fit(
        &mut obj,
        &windows_of(&tr, spec),
        &windows_of(&va, spec),
        &cfg.train,
        progress,
    )?;
    let p = MlpPredictor::new(obj.model, norm.clone())?;
    let residual = residual_stats(&p, train)?;
    Ok(Fitted {
        summary: summary(train, val, spec, result, cfg.train.seed),
        predictor: MethodPredictor::Mlp(p),
        normalizer: norm,
        residual,
    })
}
