//! Every detector method of the benchmark behind one name, one configuration and one training
//! entry point.
//!
//! # The API (used by `copre train --method` and `copre benchmark`)
//!
//! - [`Method`]: `copre`, `next`, `dynamics`, `momentum`, and the predictor families of the
//!   ablation `persistence`, `ridge`, `mlp`, `gru`, `transformer` (`transformer` is CoPRE's
//!   predictor, recorded under the family name). `FromStr`/`Display` use these names.
//! - [`MethodConfig`]: the shared [`TrainConfig`] (seed, epochs, patience, batch, AdamW, the
//!   transformer's sizes, L = 20 and H = 3 of CoPRE and the families) plus the settings of each
//!   other method; [`Default`] gives the paper's values, and the per-robot defaults (NEXT's history
//!   and loss, the G1's nominal friction) are resolved from the recordings' robot name and joint
//!   count when training ([`RobotKind`]).
//! - [`train_method`]`(method, train_runs, validation_runs, &cfg, &chain, progress)` →
//!   [`ModelArtifact`]: trains (or, for `dynamics` and `momentum`, only fits b and σ on the
//!   training runs), uncalibrated, with the method's aggregation. Then, exactly as for CoPRE:
//!   `artifact.save(dir)`, `ModelArtifact::load(dir)`, `artifact.calibrate(..)`,
//!   [`crate::evaluate_run`] and [`crate::StreamingDetector`].
//!
//! Scores: CoPRE and the families use the noise-weighted Jacobian fit, NEXT the L1 norm of the
//! (bias-corrected) unweighted residual, the dynamics baseline and the momentum observer the
//! unweighted Jacobian fit ([`Method::aggregation`]).

use std::fmt;
use std::str::FromStr;

use copre_robot::Chain;
use serde::{Deserialize, Serialize};

use crate::artifact::ModelArtifact;
use crate::baselines::dynamics::{NominalSettings, train_dynamics};
use crate::baselines::momentum::{ObserverSettings, train_momentum};
use crate::baselines::next::{NextSettings, train_next};
use crate::calibrate::ConfirmRule;
use crate::dataset::RunData;
use crate::families::gru::{GruSettings, train_gru};
use crate::families::mlp::train_mlp;
use crate::families::persistence::train_persistence;
use crate::families::ridge::train_ridge;
use crate::method_predictor::MethodPredictor;
use crate::rate::{WindowSamples, WindowTimes, check_rate};
use crate::score::Aggregation;
use crate::train::{EpochReport, TrainConfig, train};
use crate::{Error, Result};

/// A detector method of the benchmark.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// CoPRE: the transformer predictor with state exclusion and the weighted Jacobian score.
    #[default]
    Copre,
    /// The NEXT-based neural baseline: an LSTM predicting the current torque, L1 score.
    Next,
    /// The nominal inverse-dynamics baseline (no training).
    Dynamics,
    /// De Luca's generalised-momentum observer on the nominal model (no training).
    Momentum,
    /// Family ablation: τ̂(t) = τ(t_a).
    Persistence,
    /// Family ablation: ridge regression on the flattened window.
    Ridge,
    /// Family ablation: a two-hidden-layer MLP on the flattened window.
    Mlp,
    /// Family ablation: a GRU over the window.
    Gru,
    /// Family ablation: the transformer (CoPRE's predictor).
    Transformer,
}

impl Method {
    /// Every method, in the benchmark's order.
    pub const ALL: [Method; 9] = [
        Method::Copre,
        Method::Next,
        Method::Dynamics,
        Method::Momentum,
        Method::Persistence,
        Method::Ridge,
        Method::Mlp,
        Method::Gru,
        Method::Transformer,
    ];

    /// The predictor families of the ablation, in the paper's order.
    pub const FAMILIES: [Method; 5] = [
        Method::Persistence,
        Method::Ridge,
        Method::Mlp,
        Method::Gru,
        Method::Transformer,
    ];

    /// The method's name (as `FromStr` reads it).
    pub fn name(self) -> &'static str {
        match self {
            Method::Copre => "copre",
            Method::Next => "next",
            Method::Dynamics => "dynamics",
            Method::Momentum => "momentum",
            Method::Persistence => "persistence",
            Method::Ridge => "ridge",
            Method::Mlp => "mlp",
            Method::Gru => "gru",
            Method::Transformer => "transformer",
        }
    }

    /// Whether the method has a seeded training (the others give the same model for any seed).
    pub fn is_seeded(self) -> bool {
        matches!(
            self,
            Method::Copre | Method::Next | Method::Mlp | Method::Gru | Method::Transformer
        )
    }

    /// Whether the method's predicted torques come from the robot model (its URDF and any
    /// payload) rather than being learned from recordings.
    pub fn uses_robot_model(self) -> bool {
        matches!(self, Method::Dynamics | Method::Momentum)
    }

    /// How the method's residuals become a score.
    pub fn aggregation(self) -> Aggregation {
        match self {
            Method::Next => Aggregation::L1,
            Method::Dynamics | Method::Momentum => Aggregation::UnweightedJacobian,
            _ => Aggregation::WeightedJacobian,
        }
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Method {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        Method::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| Error::InvalidConfig {
                field: "method",
                message: format!(
                    "`{s}` is not a method; expected one of {}",
                    Method::ALL.map(Method::name).join(", ")
                ),
            })
    }
}

/// Which robot a set of recordings comes from, for the per-robot defaults.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RobotKind {
    /// The ARX L5 (or another `arx*` arm): 6 joints.
    Arx,
    /// The Unitree G1 right arm: 7 joints.
    G1,
    /// An arm the paper does not know: windows derived from its rate
    /// ([`crate::rate::WindowTimes::of`]), no nominal friction, NEXT's MSE loss.
    Other,
}

impl RobotKind {
    /// From the recordings' robot name (`arx_l5`, `g1_right_arm`). An arm of another name is
    /// [`RobotKind::Other`] whatever its joint count: a 6-joint arm is not an ARX.
    pub fn of(robot: &str) -> Self {
        if robot.starts_with("g1") {
            RobotKind::G1
        } else if robot.starts_with("arx") {
            RobotKind::Arx
        } else {
            RobotKind::Other
        }
    }
}

/// The settings of every method; [`Default`] gives the paper's.
#[derive(Clone, Debug, PartialEq)]
pub struct MethodConfig {
    /// The shared training settings (seed, epochs, patience, batch, AdamW, L and H of CoPRE and
    /// the families, the transformer's sizes, threads).
    pub train: TrainConfig,
    /// The NEXT-based baseline.
    pub next: NextSettings,
    /// The nominal model of the dynamics baseline and the observer (filter, friction).
    pub nominal: NominalSettings,
    /// The momentum observer.
    pub observer: ObserverSettings,
    /// Hidden width of the MLP family (256).
    pub mlp_hidden: usize,
    /// The GRU family.
    pub gru: GruSettings,
    /// The ridge family's λ grid, relative to the mean diagonal of the Gram matrix.
    pub ridge_lambdas: Vec<f64>,
    /// K and the unmonitored start, written into the model.
    pub confirm: ConfirmRule,
    /// Where L, H and K came from, in words, written into the model (`None`: the paper's
    /// sample counts as given).
    pub windows_source: Option<String>,
}

impl Default for MethodConfig {
    fn default() -> Self {
        Self {
            train: TrainConfig::default(),
            next: NextSettings::default(),
            nominal: NominalSettings::default(),
            observer: ObserverSettings::default(),
            mlp_hidden: 256,
            gru: GruSettings::default(),
            ridge_lambdas: vec![1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1, 1.0],
            confirm: ConfirmRule::default(),
            windows_source: None,
        }
    }
}

impl MethodConfig {
    /// The paper's settings with another seed.
    pub fn with_seed(seed: u64) -> Self {
        let d = Self::default();
        Self {
            train: TrainConfig { seed, ..d.train },
            ..d
        }
    }

    /// These settings with L, H, K and NEXT's history of `w`; `horizon` overrides H.
    pub fn with_windows(mut self, w: &WindowSamples, horizon: Option<usize>) -> Self {
        self.train.history = w.history;
        self.train.horizon = horizon.unwrap_or(w.horizon);
        self.next.history = Some(w.next_history);
        self.confirm.k = w.confirm;
        let used = WindowSamples {
            horizon: self.train.horizon,
            ..*w
        };
        self.windows_source = Some(format!("{}: {}", w.source, used.describe()));
        self
    }
}

/// The windows of the arm and rate of `train_runs`: its windows in seconds
/// ([`WindowTimes::of`]) in samples at the first run's period.
///
/// # Errors
/// [`Error::Data`] for no runs.
pub fn windows_for(train_runs: &[RunData]) -> Result<WindowSamples> {
    let (robot, period, _) = run_facts(train_runs)?;
    let kind = RobotKind::of(&robot);
    Ok(WindowTimes::of(kind).at(kind, period))
}

/// The robot name and sample period of the training runs.
pub(crate) fn run_facts(train_runs: &[RunData]) -> Result<(String, f64, usize)> {
    let first = train_runs.first().ok_or_else(|| Error::Data {
        path: Default::default(),
        message: "no training recordings".to_owned(),
    })?;
    Ok((
        first.meta.robot.clone(),
        first.meta.sample_period_secs,
        first.meta.joint_names.len(),
    ))
}

/// Trains `method` on `train_runs` (validation runs select the checkpoint of the learned ones)
/// for `chain` and returns the uncalibrated model with the method's aggregation. `progress` is
/// called after every epoch of the learned methods.
///
/// # Errors
/// [`Error::Data`] for unusable runs (none, no windows, other joints than the chain's);
/// [`Error::Unsupported`] for settings a method cannot serve; engine errors otherwise.
pub fn train_method(
    method: Method,
    train_runs: &[RunData],
    validation_runs: &[RunData],
    cfg: &MethodConfig,
    chain: &Chain,
    progress: &mut dyn FnMut(&EpochReport),
) -> Result<ModelArtifact> {
    let (robot, period, _) = run_facts(train_runs)?;
    for r in train_runs.iter().chain(validation_runs) {
        check_rate(&r.path, r.meta.sample_period_secs, period)?;
        if r.meta.joint_names != chain.joint_names() {
            return Err(Error::Data {
                path: r.path.clone(),
                message: format!(
                    "joints {} are not the chain's {}",
                    r.meta.joint_names.join(", "),
                    chain.joint_names().join(", ")
                ),
            });
        }
    }
    let kind = RobotKind::of(&robot);
    let fitted = match method {
        Method::Copre | Method::Transformer => {
            let outcome = train(train_runs, validation_runs, &cfg.train, progress)?;
            let mut a = ModelArtifact::from_training(outcome, chain, &robot, period);
            a.config.method = method;
            a.config.confirm = cfg.confirm;
            a.config.windows_source.clone_from(&cfg.windows_source);
            return Ok(a);
        }
        Method::Next => train_next(train_runs, validation_runs, cfg, kind, progress)?,
        Method::Dynamics => train_dynamics(train_runs, validation_runs, cfg, kind, chain)?,
        Method::Momentum => train_momentum(train_runs, validation_runs, cfg, kind, chain)?,
        Method::Persistence => train_persistence(train_runs, validation_runs, cfg)?,
        Method::Ridge => train_ridge(train_runs, validation_runs, cfg)?,
        Method::Mlp => train_mlp(train_runs, validation_runs, cfg, progress)?,
        Method::Gru => train_gru(train_runs, validation_runs, cfg, progress)?,
    };
    let mut a = ModelArtifact::from_fitted(method, fitted, chain, &robot, period);
    a.config.confirm = cfg.confirm;
    a.config.windows_source.clone_from(&cfg.windows_source);
    Ok(a)
}

/// What a method's training hands to the artefact: the predictor, b and σ, and the summary.
#[derive(Clone, Debug)]
pub struct Fitted {
    /// The predictor.
    pub predictor: MethodPredictor,
    /// The normalisation of the training data (states and commands).
    pub normalizer: crate::data::Normalizer,
    /// b and σ of the training residuals.
    pub residual: crate::score::ResidualStats,
    /// What was used and reached.
    pub summary: crate::train::TrainingSummary,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_unknown_names_are_refused() {
        for m in Method::ALL {
            assert_eq!(m.to_string().parse::<Method>().unwrap(), m);
            let json = serde_json::to_string(&m).unwrap();
            assert_eq!(json, format!("\"{m}\""));
        }
        let e = "lstm".parse::<Method>().unwrap_err().to_string();
        assert!(e.contains("`lstm`") && e.contains("momentum"), "{e}");
        assert_eq!(RobotKind::of("g1_right_arm"), RobotKind::G1);
        assert_eq!(RobotKind::of("arx_l5"), RobotKind::Arx);
        assert_eq!(RobotKind::of("ur5e"), RobotKind::Other);
    }
}
