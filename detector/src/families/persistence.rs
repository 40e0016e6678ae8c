//! The persistence family: the torque at the scored sample is predicted to be the torque at the
//! anchor, `τ̂(t) = τ(t_a)`, `t_a = t − H`. No parameters; the window is the families' (L, H) so
//! that it warms up like the others.

use copre_robot::Sample;
use serde::{Deserialize, Serialize};

use crate::Result;
use crate::data::WindowSpec;
use crate::dataset::RunData;
use crate::families::common::{
    check_sets, check_window, fit_normalizer, residual_stats, summary, tail, torque_loss,
};
use crate::method::{Fitted, MethodConfig};
use crate::method_predictor::MethodPredictor;
use crate::predictor::TorquePredictor;

/// The persistence predictor's window.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PersistenceArchitecture {
    /// L (samples).
    pub history: usize,
    /// H (samples).
    pub horizon: usize,
    /// The joint count.
    pub joints: usize,
}

impl PersistenceArchitecture {
    /// The window.
    pub fn window_spec(&self) -> WindowSpec {
        WindowSpec {
            history: self.history.max(1),
            horizon: self.horizon,
            state_exclusion: true,
        }
    }

    /// `(field, stored, expected)` sizes for `joints` joints.
    pub fn sizes(&self, joints: usize) -> Vec<(&'static str, usize, usize)> {
        vec![("architecture.joints", self.joints, joints)]
    }
}

/// `τ̂(t) = τ(t − H)`.
#[derive(Clone, Debug)]
pub struct PersistencePredictor {
    arch: PersistenceArchitecture,
}

impl PersistencePredictor {
    /// The predictor of `arch`.
    pub fn new(arch: PersistenceArchitecture) -> Self {
        Self { arch }
    }

    /// Its window.
    pub fn architecture(&self) -> &PersistenceArchitecture {
        &self.arch
    }

    fn one(&self, run: &[Sample], t: usize) -> Result<Vec<f64>> {
        let spec = self.arch.window_spec();
        check_window(run, t, spec.span(), self.arch.joints)?;
        Ok(run[t - spec.horizon].state.tau_nm.clone())
    }
}

impl TorquePredictor for PersistencePredictor {
    fn name(&self) -> &str {
        "persistence"
    }

    fn window_spec(&self) -> WindowSpec {
        self.arch.window_spec()
    }

    fn joints(&self) -> usize {
        self.arch.joints
    }

    fn predict_torque_batch(&self, run: &[Sample], ends: &[usize]) -> Result<Vec<Vec<f64>>> {
        ends.iter().map(|&t| self.one(run, t)).collect()
    }

    fn predict_torque_one(&mut self, recent: &[Sample]) -> Result<Vec<f64>> {
        let (w, t) = tail(recent, self.arch.window_spec().span());
        self.one(w, t)
    }
}

/// "Trains" persistence: b and σ on the training windows.
pub(crate) fn train_persistence(
    train: &[RunData],
    val: &[RunData],
    cfg: &MethodConfig,
) -> Result<Fitted> {
    let spec = WindowSpec {
        history: cfg.train.history,
        horizon: cfg.train.horizon,
        state_exclusion: true,
    };
    let joints = check_sets(train, val, spec)?;
    let p = PersistencePredictor::new(PersistenceArchitecture {
        history: spec.history,
        horizon: spec.horizon,
        joints,
    });
    let normalizer = fit_normalizer(train)?;
    let residual = residual_stats(&p, train)?;
    let val_loss = torque_loss(&p, val, &normalizer)?;
    Ok(Fitted {
        summary: summary(train, val, spec, (0, 0, val_loss), cfg.train.seed),
        predictor: MethodPredictor::Persistence(p),
        normalizer,
        residual,
    })
}
