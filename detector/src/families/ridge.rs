//! The ridge family: a linear map from the flattened normalised window (states and commands over
//! `(t_a − L, t_a]`, the commands of `(t_a, t]`) to the normalised full states of `(t_a, t]`,
//! fitted in closed form (f64) on the training windows:
//! `W = (X̃ᵀX̃ + λ I)⁻¹ X̃ᵀỸ` on centred features and targets (the intercept is not penalised),
//! `λ = λ_rel · tr(X̃ᵀX̃)/p`, with λ_rel chosen from a small grid by the validation loss
//! `ℓ_τ + 0.1 ℓ_q + 0.1 ℓ_q̇` (the families' loss). The weights are stored as f32 tensors
//! `ridge.weight` `[H·3d, p]` and `ridge.bias` `[H·3d]`; predictions accumulate in f64.

use copre_robot::Sample;
use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use serde::{Deserialize, Serialize};

use crate::data::{Normalizer, WindowSpec};
use crate::dataset::RunData;
use crate::families::common::{check_sets, fit_normalizer, residual_stats, summary, tail};
use crate::families::fit::{NormRun, assemble, final_torque, normalize_runs, push_window};
use crate::families::mlp::family_spec;
use crate::method::{Fitted, MethodConfig};
use crate::method_predictor::MethodPredictor;
use crate::nn::{Init, ParamId, ParamStore, WindowBatch, group_mean_weights};
use crate::predictor::TorquePredictor;
use crate::train::windows_of;
use crate::{Error, Result};

/// What a ridge model folder stores besides the weights.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RidgeArchitecture {
    /// L (samples).
    pub history_steps: usize,
    /// H (samples).
    pub horizon_steps: usize,
    /// 3·joints.
    pub state_dim: usize,
    /// 2·joints.
    pub command_dim: usize,
    /// The chosen relative λ.
    pub lambda_rel: f64,
    /// The validation loss of each λ of the grid: `(λ_rel, loss)`.
    pub lambda_grid: Vec<(f64, f64)>,
}

impl RidgeArchitecture {
    /// The window.
    pub fn window_spec(&self) -> WindowSpec {
        WindowSpec {
            history: self.history_steps,
            horizon: self.horizon_steps,
            state_exclusion: true,
        }
    }

    /// `(field, stored, expected)` sizes for `joints` joints.
    pub fn sizes(&self, joints: usize) -> Vec<(&'static str, usize, usize)> {
        vec![
            ("architecture.state_dim", self.state_dim, 3 * joints),
            ("architecture.command_dim", self.command_dim, 2 * joints),
        ]
    }

    fn inputs(&self) -> usize {
        self.history_steps * (self.state_dim + self.command_dim)
            + self.horizon_steps * self.command_dim
    }

    fn outputs(&self) -> usize {
        self.horizon_steps * self.state_dim
    }
}

/// The ridge predictor.
#[derive(Clone, Debug)]
pub struct RidgePredictor {
    arch: RidgeArchitecture,
    norm: Normalizer,
    params: ParamStore,
    weight: ParamId,
    bias: ParamId,
}

impl RidgePredictor {
    /// A zero-weight predictor of `arch` (weights are then fitted or loaded).
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] for zero sizes or a normaliser of other widths.
    pub fn new(arch: RidgeArchitecture, norm: Normalizer) -> Result<Self> {
        if arch.history_steps == 0
            || arch.horizon_steps == 0
            || arch.state_dim == 0
            || !arch.state_dim.is_multiple_of(3)
        {
            return Err(Error::InvalidConfig {
                field: "architecture",
                message: "L, H and the state width must be positive (state width 3·joints)"
                    .to_owned(),
            });
        }
        if norm.x_mean.len() != arch.state_dim || norm.u_mean.len() != arch.command_dim {
            return Err(Error::InvalidConfig {
                field: "normalizer",
                message: "widths differ from the architecture's".to_owned(),
            });
        }
        let mut params = ParamStore::new();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let zero = Init::linear_default(1);
        let weight = params.add(
            "ridge.weight",
            &[arch.outputs(), arch.inputs()],
            zero,
            &mut rng,
        );
        let bias = params.add("ridge.bias", &[arch.outputs()], zero, &mut rng);
        params.as_mut_slice().fill(0.0);
        Ok(Self {
            arch,
            norm,
            params,
            weight,
            bias,
        })
    }

    /// What the model folder stores besides the weights.
    pub fn architecture(&self) -> &RidgeArchitecture {
        &self.arch
    }

    /// The weights.
    pub fn params(&self) -> &ParamStore {
        &self.params
    }

    /// The weights, for loading.
    pub fn params_mut(&mut self) -> &mut ParamStore {
        &mut self.params
    }

    fn joints(&self) -> usize {
        self.arch.state_dim / 3
    }

    /// The final-step torques of one assembled window `features` (p values).
    fn torque(&self, features: &[f32]) -> Vec<f64> {
        let (d, p, h) = (self.joints(), self.arch.inputs(), self.arch.horizon_steps);
        let w = &self.params.as_slice()[self.weight.range()];
        let b = &self.params.as_slice()[self.bias.range()];
        let mut out = vec![0.0f32; self.arch.outputs()];
        for j in 0..d {
            let row = (h - 1) * 3 * d + 2 * d + j;
            let acc: f64 = w[row * p..(row + 1) * p]
                .iter()
                .zip(features)
                .map(|(a, x)| f64::from(*a) * f64::from(*x))
                .sum();
            out[row] = (acc + f64::from(b[row])) as f32;
        }
        final_torque(&self.norm, &out, h, d)
    }

    fn features(&self, run: &[Sample], t: usize, buf: &mut WindowBatch) -> Result<Vec<f32>> {
        buf.b = 0;
        buf.xs.clear();
        buf.us.clear();
        buf.uf.clear();
        push_window(
            run,
            t,
            self.arch.window_spec(),
            &self.norm,
            self.joints(),
            buf,
        )?;
        Ok(buf
            .xs
            .iter()
            .chain(&buf.us)
            .chain(&buf.uf)
            .copied()
            .collect())
    }
}

impl TorquePredictor for RidgePredictor {
    fn name(&self) -> &str {
        "ridge"
    }

    fn window_spec(&self) -> WindowSpec {
        self.arch.window_spec()
    }

    fn joints(&self) -> usize {
        self.arch.state_dim / 3
    }

    fn predict_torque_batch(&self, run: &[Sample], ends: &[usize]) -> Result<Vec<Vec<f64>>> {
        let mut buf = WindowBatch::default();
        ends.iter()
            .map(|&t| Ok(self.torque(&self.features(run, t, &mut buf)?)))
            .collect()
    }

    fn predict_torque_one(&mut self, recent: &[Sample]) -> Result<Vec<f64>> {
        let (w, t) = tail(recent, self.arch.window_spec().span());
        let mut buf = WindowBatch::default();
        let f = self.features(w, t, &mut buf)?;
        Ok(self.torque(&f))
    }
}

/// The design matrix (windows × p, f64) and targets (windows × H·3d) of `windows`.
fn design(
    runs: &[NormRun],
    windows: &[(u32, u32)],
    spec: WindowSpec,
    d: usize,
) -> (DMatrix<f64>, DMatrix<f64>) {
    let (mut batch, mut y) = (WindowBatch::default(), Vec::new());
    assemble(runs, windows, spec, d, &mut batch, &mut y);
    let n = windows.len();
    let (lx, lu, lf) = (
        batch.xs.len() / n.max(1),
        batch.us.len() / n.max(1),
        batch.uf.len() / n.max(1),
    );
    let p = lx + lu + lf;
    let out = y.len() / n.max(1);
    let x = DMatrix::from_fn(n, p, |i, k| {
        let v = if k < lx {
            batch.xs[i * lx + k]
        } else if k < lx + lu {
            batch.us[i * lu + k - lx]
        } else {
            batch.uf[i * lf + k - lx - lu]
        };
        f64::from(v)
    });
    let t = DMatrix::from_fn(n, out, |i, k| f64::from(y[i * out + k]));
    (x, t)
}

/// Fits the ridge family, choosing λ on the validation windows.
pub(crate) fn train_ridge(
    train: &[RunData],
    val: &[RunData],
    cfg: &MethodConfig,
) -> Result<Fitted> {
    let spec = family_spec(cfg);
    let d = check_sets(train, val, spec)?;
    let norm = fit_normalizer(train)?;
    let (tn, vn) = (normalize_runs(train, &norm), normalize_runs(val, &norm));
    let tr: Vec<&RunData> = train.iter().collect();
    let va: Vec<&RunData> = val.iter().collect();
    let (x, y) = design(&tn, &windows_of(&tr, spec), spec, d);
    let (xv, yv) = design(&vn, &windows_of(&va, spec), spec, d);
    let (n, p) = x.shape();
    let x_mean: DVector<f64> = DVector::from_fn(p, |k, _| x.column(k).mean());
    let y_mean: DVector<f64> = DVector::from_fn(y.ncols(), |k, _| y.column(k).mean());
    let mut xc = x;
    for mut row in xc.row_iter_mut() {
        row -= x_mean.transpose();
    }
    let gram = xc.transpose() * &xc;
    let xty = xc.transpose() * (y.clone() - DMatrix::from_fn(n, y.ncols(), |_, k| y_mean[k]));
    let scale = gram.trace() / p as f64;
    let weights = group_mean_weights(&[(d, cfg.train.alpha_q), (d, cfg.train.alpha_qd), (d, 1.0)]);
    let sx = 3 * d;
    let mut grid = Vec::new();
    let mut best: Option<(f64, f64, DMatrix<f64>, DVector<f64>)> = None;
    for &lam in &cfg.ridge_lambdas {
        let mut a = gram.clone();
        for k in 0..p {
            a[(k, k)] += lam * scale.max(f64::MIN_POSITIVE);
        }
        let Some(ch) = a.cholesky() else { continue };
        let w = ch.solve(&xty); // p × out
        let b = &y_mean - w.transpose() * &x_mean;
        let mut pred = &xv * &w;
        for mut row in pred.row_iter_mut() {
            row += b.transpose();
        }
        let mut se = 0.0;
        for i in 0..pred.nrows() {
            for k in 0..pred.ncols() {
                let e = pred[(i, k)] - yv[(i, k)];
                se += f64::from(weights[k % sx]) * e * e;
            }
        }
        let loss = se / (pred.nrows() * spec.horizon).max(1) as f64;
        grid.push((lam, loss));
        if best.as_ref().is_none_or(|(l, ..)| loss < *l) {
            best = Some((loss, lam, w, b));
        }
    }
    let (best_loss, lambda_rel, w, b) = best.ok_or_else(|| Error::Data {
        path: train.first().map(|r| r.path.clone()).unwrap_or_default(),
        message: "the ridge system is not positive definite for any λ of the grid".to_owned(),
    })?;
    let arch = RidgeArchitecture {
        history_steps: spec.history,
        horizon_steps: spec.horizon,
        state_dim: 3 * d,
        command_dim: 2 * d,
        lambda_rel,
        lambda_grid: grid,
    };
    let mut pred = RidgePredictor::new(arch, norm.clone())?;
    let (wid, bid) = (pred.weight, pred.bias);
    let data = pred.params.as_mut_slice();
    let outs = w.ncols();
    for o in 0..outs {
        for k in 0..p {
            data[wid.range().start + o * p + k] = w[(k, o)] as f32;
        }
        data[bid.range().start + o] = b[o] as f32;
    }
    let residual = residual_stats(&pred, train)?;
    Ok(Fitted {
        summary: summary(train, val, spec, (0, 0, best_loss), cfg.train.seed),
        predictor: MethodPredictor::Ridge(pred),
        normalizer: norm,
        residual,
    })
}
