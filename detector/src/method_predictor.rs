//! The predictor a model folder holds, for any [`Method`], and its architecture record.
//!
//! [`MethodPredictor`] is one [`TorquePredictor`] over every method's own predictor;
//! [`Architecture`] is what `config.json` stores under `architecture` (the method's own
//! configuration, written as a plain object and read back according to the config's `method`).

use std::path::Path;

use serde::Serialize;

use crate::baselines::dynamics::{DynamicsPredictor, NominalArchitecture};
use crate::baselines::momentum::{MomentumPredictor, ObserverArchitecture};
use crate::baselines::next::{NextArchitecture, NextPredictor};
use crate::data::{Normalizer, WindowSpec};
use crate::families::gru::{GruArchitecture, GruPredictor};
use crate::families::mlp::MlpPredictor;
use crate::families::persistence::{PersistenceArchitecture, PersistencePredictor};
use crate::families::ridge::{RidgeArchitecture, RidgePredictor};
use crate::method::Method;
use crate::nn::safetensors_io::{load_safetensors_into, save_safetensors, to_safetensors_bytes};
use crate::nn::{CopreTransformer, MlpConfig, ParamStore, TransformerConfig};
use crate::predictor::{TorquePredictor, TransformerPredictor};
use crate::{Error, Result};

/// A method's architecture, as `config.json` stores it.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Architecture {
    /// CoPRE and the transformer family.
    Transformer(TransformerConfig),
    /// The NEXT-based baseline.
    Next(NextArchitecture),
    /// The inverse-dynamics baseline.
    Dynamics(NominalArchitecture),
    /// The momentum observer.
    Momentum(ObserverArchitecture),
    /// The persistence family.
    Persistence(PersistenceArchitecture),
    /// The ridge family.
    Ridge(RidgeArchitecture),
    /// The MLP family.
    Mlp(MlpConfig),
    /// The GRU family.
    Gru(GruArchitecture),
}

impl Architecture {
    /// The transformer's configuration, for CoPRE and the transformer family.
    pub fn as_transformer(&self) -> Option<&TransformerConfig> {
        match self {
            Architecture::Transformer(c) => Some(c),
            _ => None,
        }
    }

    /// Reads the architecture object of a `method`'s config.
    ///
    /// # Errors
    /// The JSON error when the object does not fit the method's architecture.
    pub fn from_json(method: Method, value: serde_json::Value) -> serde_json::Result<Self> {
        use serde_json::from_value as v;
        Ok(match method {
            Method::Copre | Method::Transformer => Architecture::Transformer(v(value)?),
            Method::Next => Architecture::Next(v(value)?),
            Method::Dynamics => Architecture::Dynamics(v(value)?),
            Method::Momentum => Architecture::Momentum(v(value)?),
            Method::Persistence => Architecture::Persistence(v(value)?),
            Method::Ridge => Architecture::Ridge(v(value)?),
            Method::Mlp => Architecture::Mlp(v(value)?),
            Method::Gru => Architecture::Gru(v(value)?),
        })
    }

    /// Whether this architecture is the one `method` uses.
    pub fn fits(&self, method: Method) -> bool {
        matches!(
            (method, self),
            (
                Method::Copre | Method::Transformer,
                Architecture::Transformer(_)
            ) | (Method::Next, Architecture::Next(_))
                | (Method::Dynamics, Architecture::Dynamics(_))
                | (Method::Momentum, Architecture::Momentum(_))
                | (Method::Persistence, Architecture::Persistence(_))
                | (Method::Ridge, Architecture::Ridge(_))
                | (Method::Mlp, Architecture::Mlp(_))
                | (Method::Gru, Architecture::Gru(_))
        )
    }

    /// Refuses, before anything is allocated from them, sizes outside [`crate::limits`] and
    /// non-finite or non-positive coefficients, naming the field (`architecture.d_model`).
    ///
    /// # Errors
    /// [`Error::OutOfRange`] naming `path`, the field, the value and the accepted range.
    pub fn check_limits(&self, path: &Path) -> Result<()> {
        use crate::limits::{
            FF_WIDTH, HEADS, HISTORY_STEPS, HORIZON_STEPS, JOINTS, LAYERS, WIDTH, check_finite,
            check_scale, check_scales, check_size, check_value,
        };
        let dims = |state: usize, command: usize| {
            let (s, c) = (*JOINTS.end() * 3, *JOINTS.end() * 2);
            [("state_dim", state, 1..=s), ("command_dim", command, 1..=c)]
        };
        let mut sizes: Vec<(&str, usize, std::ops::RangeInclusive<usize>)> = Vec::new();
        match self {
            Architecture::Transformer(a) => {
                sizes.extend([
                    ("d_model", a.d_model, WIDTH),
                    ("heads", a.heads, HEADS),
                    ("encoder_layers", a.encoder_layers, LAYERS),
                    ("decoder_layers", a.decoder_layers, LAYERS),
                    ("ff", a.ff, FF_WIDTH),
                    ("history_steps", a.history_steps, HISTORY_STEPS),
                    ("horizon_steps", a.horizon_steps, HORIZON_STEPS),
                ]);
                sizes.extend(dims(a.state_dim, a.command_dim));
                check_value(
                    path,
                    "architecture.layer_norm_eps",
                    f64::from(a.layer_norm_eps),
                    "a finite value in 1e-12..=1",
                    |v| (1e-12..=1.0).contains(&v),
                )?;
            }
            Architecture::Mlp(a) => {
                sizes.extend([
                    ("hidden", a.hidden, WIDTH),
                    ("history_steps", a.history_steps, HISTORY_STEPS),
                    ("horizon_steps", a.horizon_steps, HORIZON_STEPS),
                ]);
                sizes.extend(dims(a.state_dim, a.command_dim));
            }
            Architecture::Gru(a) => {
                sizes.extend([
                    ("hidden", a.hidden, WIDTH),
                    ("layers", a.layers, LAYERS),
                    ("history_steps", a.history_steps, HISTORY_STEPS),
                    ("horizon_steps", a.horizon_steps, HORIZON_STEPS),
                ]);
                sizes.extend(dims(a.state_dim, a.command_dim));
            }
            Architecture::Ridge(a) => {
                sizes.extend([
                    ("history_steps", a.history_steps, HISTORY_STEPS),
                    ("horizon_steps", a.horizon_steps, HORIZON_STEPS),
                ]);
                sizes.extend(dims(a.state_dim, a.command_dim));
                check_value(
                    path,
                    "architecture.lambda_rel",
                    a.lambda_rel,
                    "a finite value >= 0",
                    |v| v >= 0.0,
                )?;
                for (i, (lambda, loss)) in a.lambda_grid.iter().enumerate() {
                    let field = format!("architecture.lambda_grid[{i}]");
                    check_value(path, &field, *lambda, "a finite λ >= 0", |v| v >= 0.0)?;
                    check_value(path, &field, *loss, "a finite loss >= 0", |v| v >= 0.0)?;
                }
            }
            Architecture::Next(a) => {
                sizes.extend([
                    ("joints", a.joints, JOINTS),
                    ("history", a.history, HISTORY_STEPS),
                    ("hidden", a.hidden, WIDTH),
                    ("layers", a.layers, LAYERS),
                    ("head", a.head, WIDTH),
                ]);
                check_finite(path, "architecture.input_mean", &a.input_mean)?;
                check_scales(path, "architecture.input_std", &a.input_std)?;
                check_finite(path, "architecture.tau_mean", &a.tau_mean)?;
                check_scales(path, "architecture.tau_std", &a.tau_std)?;
            }
            Architecture::Dynamics(a) => {
                sizes.extend([
                    ("joints", a.joints, JOINTS),
                    ("history", a.history, HISTORY_STEPS),
                ]);
                check_scale(path, "architecture.filter_tau_secs", a.filter_tau_secs)?;
                check_model_numbers(path, &a.friction, &a.gravity_m_s2)?;
            }
            Architecture::Momentum(a) => {
                sizes.extend([
                    ("joints", a.joints, JOINTS),
                    ("history", a.history, HISTORY_STEPS),
                ]);
                check_scale(path, "architecture.gain_per_s", a.gain_per_s)?;
                check_model_numbers(path, &a.friction, &a.gravity_m_s2)?;
            }
            Architecture::Persistence(a) => {
                sizes.extend([
                    ("joints", a.joints, JOINTS),
                    ("history", a.history, HISTORY_STEPS),
                    ("horizon", a.horizon, HORIZON_STEPS),
                ]);
            }
        }
        for (field, value, range) in &sizes {
            check_size(path, format!("architecture.{field}"), *value, range)?;
        }
        Ok(())
    }

    /// Checks the sizes against `joints` joints and the config's window.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] naming the field.
    pub fn check(&self, joints: usize, window: WindowSpec) -> Result<()> {
        let (spec, sizes): (WindowSpec, Vec<(&'static str, usize, usize)>) = match self {
            Architecture::Transformer(a) => {
                a.validate()?;
                (
                    WindowSpec {
                        history: a.history_steps,
                        horizon: a.horizon_steps,
                        // The network's own flag decides what it was trained on; the window's
                        // must say the same.
                        state_exclusion: a.state_exclusion,
                    },
                    vec![
                        ("architecture.state_dim", a.state_dim, 3 * joints),
                        ("architecture.command_dim", a.command_dim, 2 * joints),
                    ],
                )
            }
            Architecture::Mlp(a) => {
                a.validate()?;
                (
                    WindowSpec {
                        history: a.history_steps,
                        horizon: a.horizon_steps,
                        state_exclusion: true,
                    },
                    vec![
                        ("architecture.state_dim", a.state_dim, 3 * joints),
                        ("architecture.command_dim", a.command_dim, 2 * joints),
                    ],
                )
            }
            Architecture::Next(a) => (a.window_spec(), a.sizes(joints)),
            Architecture::Dynamics(a) => (a.window_spec(), a.sizes(joints)),
            Architecture::Momentum(a) => (a.window_spec(), a.sizes(joints)),
            Architecture::Persistence(a) => (a.window_spec(), a.sizes(joints)),
            Architecture::Ridge(a) => (a.window_spec(), a.sizes(joints)),
            Architecture::Gru(a) => (a.window_spec(), a.sizes(joints)),
        };
        if spec != window {
            return Err(Error::InvalidConfig {
                field: "window",
                message: format!(
                    "history {}, horizon {}, state_exclusion {}: expected the architecture's \
                     history {}, horizon {}, state_exclusion {}",
                    window.history,
                    window.horizon,
                    window.state_exclusion,
                    spec.history,
                    spec.horizon,
                    spec.state_exclusion
                ),
            });
        }
        for (field, got, want) in sizes {
            if got != want {
                return Err(Error::InvalidConfig {
                    field,
                    message: format!("{got} values, {joints} joints need {want}"),
                });
            }
        }
        Ok(())
    }
}

/// Refuses non-finite friction coefficients and gravity of the model-based baselines.
fn check_model_numbers(
    path: &Path,
    friction: &[crate::baselines::nominal::JointFriction],
    gravity_m_s2: &[f64; 3],
) -> Result<()> {
    use crate::limits::check_finite;
    for (i, f) in friction.iter().enumerate() {
        check_finite(
            path,
            &format!("architecture.friction[{i}]"),
            &[f.coulomb_nm, f.tanh_slope_s_rad, f.viscous_nm_s_rad],
        )?;
    }
    check_finite(path, "architecture.gravity_m_s2", gravity_m_s2)
}

/// The predictor of any method.
// One predictor per model folder or detector: the variants' size difference costs nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug)]
pub enum MethodPredictor {
    /// CoPRE and the transformer family.
    Transformer(TransformerPredictor),
    /// The NEXT-based baseline.
    Next(NextPredictor),
    /// The inverse-dynamics baseline.
    Dynamics(DynamicsPredictor),
    /// The momentum observer.
    Momentum(MomentumPredictor),
    /// The persistence family.
    Persistence(PersistencePredictor),
    /// The ridge family.
    Ridge(RidgePredictor),
    /// The MLP family.
    Mlp(MlpPredictor),
    /// The GRU family.
    Gru(GruPredictor),
}

macro_rules! each {
    ($self:expr, $p:ident => $e:expr) => {
        match $self {
            MethodPredictor::Transformer($p) => $e,
            MethodPredictor::Next($p) => $e,
            MethodPredictor::Dynamics($p) => $e,
            MethodPredictor::Momentum($p) => $e,
            MethodPredictor::Persistence($p) => $e,
            MethodPredictor::Ridge($p) => $e,
            MethodPredictor::Mlp($p) => $e,
            MethodPredictor::Gru($p) => $e,
        }
    };
}

impl MethodPredictor {
    /// The architecture to store in `config.json`.
    pub fn architecture(&self) -> Architecture {
        match self {
            MethodPredictor::Transformer(p) => {
                Architecture::Transformer(p.model().config().clone())
            }
            MethodPredictor::Next(p) => Architecture::Next(p.architecture().clone()),
            MethodPredictor::Dynamics(p) => Architecture::Dynamics(p.architecture().clone()),
            MethodPredictor::Momentum(p) => Architecture::Momentum(p.architecture().clone()),
            MethodPredictor::Persistence(p) => Architecture::Persistence(p.architecture().clone()),
            MethodPredictor::Ridge(p) => Architecture::Ridge(p.architecture().clone()),
            MethodPredictor::Mlp(p) => Architecture::Mlp(p.model().config().clone()),
            MethodPredictor::Gru(p) => Architecture::Gru(p.architecture().clone()),
        }
    }

    /// The network's (or the fit's) parameters; `None` for the methods without weights.
    pub fn params(&self) -> Option<&ParamStore> {
        match self {
            MethodPredictor::Transformer(p) => Some(p.model().params()),
            MethodPredictor::Next(p) => Some(p.params()),
            MethodPredictor::Ridge(p) => Some(p.params()),
            MethodPredictor::Mlp(p) => Some(p.model().params()),
            MethodPredictor::Gru(p) => Some(p.params()),
            MethodPredictor::Dynamics(_)
            | MethodPredictor::Momentum(_)
            | MethodPredictor::Persistence(_) => None,
        }
    }

    /// Refuses a NaN, infinite or absurdly large weight (|w| > [`crate::limits::MAX_ABS_WEIGHT`]),
    /// naming the tensor: such a model scores nothing or everything, a blind detector.
    ///
    /// # Errors
    /// [`Error::BadWeight`] naming `path` (the weights file), the tensor and the first bad value.
    pub fn check_weights(&self, path: &Path) -> Result<()> {
        let max_abs = crate::limits::MAX_ABS_WEIGHT;
        let Some(params) = self.params() else {
            return Ok(());
        };
        for (spec, values) in params.iter() {
            if let Some((index, &value)) = values
                .iter()
                .enumerate()
                .find(|(_, v)| !(v.is_finite() && v.abs() <= max_abs))
            {
                return Err(Error::BadWeight {
                    path: path.to_path_buf(),
                    tensor: spec.name().to_owned(),
                    index,
                    value,
                    max_abs,
                });
            }
        }
        Ok(())
    }

    /// The transformer predictor, for CoPRE and the transformer family.
    pub fn as_transformer(&self) -> Option<&TransformerPredictor> {
        match self {
            MethodPredictor::Transformer(p) => Some(p),
            _ => None,
        }
    }

    /// The weights file's bytes (an empty safetensors file for the methods without weights), as
    /// [`MethodPredictor::save_weights`] writes them.
    ///
    /// # Errors
    /// [`Error::Safetensors`] if the tensors cannot be encoded.
    pub fn weights_bytes(&self) -> Result<Vec<u8>> {
        match self.params() {
            Some(p) => to_safetensors_bytes(p, None),
            None => to_safetensors_bytes(&ParamStore::new(), None),
        }
    }

    /// Writes the weights file (an empty one for the methods without weights).
    ///
    /// # Errors
    /// [`Error::Io`] if it cannot be written.
    pub fn save_weights(&self, path: &Path) -> Result<()> {
        match self.params() {
            Some(p) => save_safetensors(p, path),
            None => save_safetensors(&ParamStore::new(), path),
        }
    }

    /// The predictor of `arch` with the weights in `weights`, the normaliser `norm` and the
    /// model folder's `chain` (the model-based baselines' nominal model).
    ///
    /// # Errors
    /// The engine's tensor errors for weights that do not fit; [`Error::InvalidConfig`] for a
    /// normaliser of the wrong size.
    pub fn load(
        arch: &Architecture,
        norm: &Normalizer,
        weights: &Path,
        chain: &copre_robot::Chain,
    ) -> Result<Self> {
        Ok(match arch {
            Architecture::Transformer(a) => {
                let model = CopreTransformer::load_safetensors(weights, a)?;
                MethodPredictor::Transformer(TransformerPredictor::new(model, norm.clone())?)
            }
            Architecture::Mlp(a) => {
                let model = crate::nn::Mlp::load_safetensors(weights, a)?;
                MethodPredictor::Mlp(MlpPredictor::new(model, norm.clone())?)
            }
            Architecture::Next(a) => {
                let mut p = NextPredictor::new(a.clone(), 0)?;
                load_safetensors_into(p.params_mut(), weights)?;
                MethodPredictor::Next(p)
            }
            Architecture::Gru(a) => {
                let mut p = GruPredictor::new(a.clone(), norm.clone(), 0)?;
                load_safetensors_into(p.params_mut(), weights)?;
                MethodPredictor::Gru(p)
            }
            Architecture::Ridge(a) => {
                let mut p = RidgePredictor::new(a.clone(), norm.clone())?;
                load_safetensors_into(p.params_mut(), weights)?;
                MethodPredictor::Ridge(p)
            }
            Architecture::Dynamics(a) => {
                load_safetensors_into(&mut ParamStore::new(), weights)?;
                MethodPredictor::Dynamics(DynamicsPredictor::new(a.clone(), chain)?)
            }
            Architecture::Momentum(a) => {
                load_safetensors_into(&mut ParamStore::new(), weights)?;
                MethodPredictor::Momentum(MomentumPredictor::new(a.clone(), chain)?)
            }
            Architecture::Persistence(a) => {
                load_safetensors_into(&mut ParamStore::new(), weights)?;
                MethodPredictor::Persistence(PersistencePredictor::new(a.clone()))
            }
        })
    }
}

impl TorquePredictor for MethodPredictor {
    fn name(&self) -> &str {
        each!(self, p => p.name())
    }

    fn window_spec(&self) -> WindowSpec {
        each!(self, p => p.window_spec())
    }

    fn joints(&self) -> usize {
        each!(self, p => p.joints())
    }

    fn predict_torque_batch(
        &self,
        run: &[copre_robot::Sample],
        ends: &[usize],
    ) -> Result<Vec<Vec<f64>>> {
        each!(self, p => p.predict_torque_batch(run, ends))
    }

    fn predict_torque_one(&mut self, recent: &[copre_robot::Sample]) -> Result<Vec<f64>> {
        each!(self, p => p.predict_torque_one(recent))
    }
}
