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
use crate::nn::safetensors_io::{load_safetensors_into, save_safetensors};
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
                message: format!("{window:?} disagrees with the architecture's {spec:?}"),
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

    /// The transformer predictor, for CoPRE and the transformer family.
    pub fn as_transformer(&self) -> Option<&TransformerPredictor> {
        match self {
            MethodPredictor::Transformer(p) => Some(p),
            _ => None,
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
