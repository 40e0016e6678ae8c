//! The model folder: `weights.safetensors` and a human-readable `config.json`.
//!
//! `config.json` holds everything a detector needs besides the weights: the method
//! ([`Method`], `copre` when absent, as in folders written before there were other methods) and
//! its architecture, the
//! window (L, H, exclusion), K, the normalisation, the residual statistics b and σ, the damping
//! λ and ε, the aggregation, γ and the rule that produced it (`null` before calibration), the
//! joint names, the URDF text with its SHA-256, the base and tip links, the sample period, a
//! summary of the training data and the seed.
//!
//! Saving is atomic: the folder is written under a temporary name, `config.json` last, and
//! renamed into place, so a half-written folder never looks complete. Loading checks every field
//! against the others and refuses a mismatch with an error naming it.

use std::path::{Path, PathBuf};

use copre_robot::{Chain, Payload};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::calibrate::{
    CalibrationRule, ConfirmRule, ScoreSeries, calibrate_threshold, false_alarm_fraction,
};
use crate::data::{Normalizer, WindowSpec};
use crate::dataset::RunData;
use crate::drift::BiasTracking;
use crate::fa_prediction::{FaPrediction, PredictionConfig, predict_false_alarms};
use crate::limits::{
    CONFIRM_K, HISTORY_STEPS, HORIZON_STEPS, JOINTS, check_finite, check_scales, check_size,
    check_value,
};
use crate::method::{Fitted, Method};
use crate::method_predictor::{Architecture, MethodPredictor};
use crate::nn::safetensors_io::write_file_atomically;
use crate::predictor::TorquePredictor;
use crate::score::{Aggregation, Damping, JointSpace, ResidualStats, weighted_force};
use crate::stream::score_run;
use crate::temporal::{TemporalEvidence, TemporalFilter};
use crate::train::{TrainOutcome, TrainingSummary};
use crate::{Error, Result};

/// The weights file of a model folder.
pub const WEIGHTS_FILE: &str = "weights.safetensors";
/// The configuration file of a model folder.
pub const CONFIG_FILE: &str = "config.json";
/// The config format this crate writes and reads.
pub const FORMAT_VERSION: u32 = 1;
/// The heaviest load a model's `payload` may add, kg: far above the arms copre targets (the ARX
/// L5 carries 1.5 kg), a bound against a mistyped number, not a robot's rating.
pub const PAYLOAD_MAX_MASS_KG: f64 = 50.0;
/// The farthest from the tip a model's `payload` may have its centre of mass, m.
pub const PAYLOAD_MAX_REACH_M: f64 = 2.0;

/// A calibrated threshold and how it was obtained.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CalibrationRecord {
    /// γ, in the score's units (N for the Jacobian scores).
    pub gamma: f64,
    /// The rule.
    pub rule: CalibrationRule,
    /// The calibration recordings.
    pub files: Vec<String>,
    /// FA_t at γ per motion set: (set name, fraction of monitored time in confirmed alarm).
    pub fa_t_per_set: Vec<(String, f64)>,
    /// The FA_t and alarm rate to expect on new contact-free data like the calibration set's,
    /// with intervals and the calibration set's shortcomings (absent in models calibrated
    /// before it was recorded).
    #[serde(default)]
    pub predicted: Option<FaPrediction>,
}

/// The contents of `config.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawConfig")]
pub struct ArtifactConfig {
    /// [`FORMAT_VERSION`].
    pub format_version: u32,
    /// The method (`copre` when the field is absent).
    pub method: Method,
    /// The predictor's name.
    pub predictor: String,
    /// The method's architecture (read according to `method`).
    pub architecture: Architecture,
    /// L, H and state exclusion.
    pub window: WindowSpec,
    /// K and the skipped start of calibration runs.
    pub confirm: ConfirmRule,
    /// Input and target normalisation (training statistics).
    pub normalizer: Normalizer,
    /// b and σ (N·m).
    pub residual: ResidualStats,
    /// λ and ε of the force fit.
    pub damping: Damping,
    /// How residuals become a score.
    pub aggregation: Aggregation,
    /// Temporal filtering of the score vector and its normalisation (the ablation's fast and
    /// slow variants); absent = instantaneous, the paper's.
    pub temporal: Option<TemporalEvidence>,
    /// Re-estimation of b while the detector runs ([`crate::drift`]); absent = b fixed, the
    /// paper's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bias_tracking: Option<BiasTracking>,
    /// γ and its rule; `null` before calibration.
    pub calibration: Option<CalibrationRecord>,
    /// The robot's name.
    pub robot: String,
    /// Joint names in the order of every vector.
    pub joint_names: Vec<String>,
    /// The URDF text.
    pub urdf_text: String,
    /// SHA-256 of `urdf_text`, lower-case hex.
    pub urdf_sha256: String,
    /// SHA-256 of `weights.safetensors`, lower-case hex: always written by
    /// [`ModelArtifact::save`] and [`ModelArtifact::save_config`], checked by
    /// [`ModelArtifact::load`] when present. `None` only in folders written before the field
    /// existed (the shipped models among them), which still load.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub weights_sha256: Option<String>,
    /// Whether `urdf_text` was accepted although it fails the physical checks
    /// ([`copre_robot::ChainOptions::allow_nonphysical`]: `copre train --allow-nonphysical`),
    /// so that the model's chain loads with the same options. Written only when true.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub allow_nonphysical_urdf: bool,
    /// A load at the tool that `urdf_text` does not describe, added to the model's chain
    /// (`--payload`): every torque of the robot model and every Jacobian this model uses are the
    /// loaded chain's. Written only when set.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub payload: Option<Payload>,
    /// The chain's base link (its frame is the world frame of f̂ for a fixed base).
    pub base_link: String,
    /// The chain's tip link.
    pub tip_link: String,
    /// The recordings' sample period, s.
    pub sample_period_secs: f64,
    /// Where L, H and K came from, in words (`copre train`'s windows in seconds); absent in
    /// models written before it was recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub windows_source: Option<String>,
    /// The training data and result.
    pub training: TrainingSummary,
    /// The training seed.
    pub seed: u64,
}

/// `config.json` as read, before the architecture is decoded for its method.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawConfig {
    /// [`FORMAT_VERSION`].
    format_version: u32,
    /// The method (`copre` when the field is absent).
    #[serde(default)]
    method: Method,
    /// The predictor's name.
    predictor: String,
    /// The method's architecture (read according to `method`).
    architecture: serde_json::Value,
    /// L, H and state exclusion.
    window: WindowSpec,
    /// K and the skipped start of calibration runs.
    confirm: ConfirmRule,
    /// Input and target normalisation (training statistics).
    normalizer: Normalizer,
    /// b and σ (N·m).
    residual: ResidualStats,
    /// λ and ε of the force fit.
    damping: Damping,
    /// How residuals become a score.
    aggregation: Aggregation,
    /// Temporal filtering; absent = instantaneous.
    #[serde(default)]
    temporal: Option<TemporalEvidence>,
    /// Bias tracking; absent = b fixed.
    #[serde(default)]
    bias_tracking: Option<BiasTracking>,
    /// γ and its rule; `null` before calibration.
    calibration: Option<CalibrationRecord>,
    /// The robot's name.
    robot: String,
    /// Joint names in the order of every vector.
    joint_names: Vec<String>,
    /// The URDF text.
    urdf_text: String,
    /// SHA-256 of `urdf_text`, lower-case hex.
    urdf_sha256: String,
    /// SHA-256 of the weights file; absent in folders written before it existed.
    #[serde(default)]
    weights_sha256: Option<String>,
    /// The URDF was accepted although it fails the physical checks; absent = false.
    #[serde(default)]
    allow_nonphysical_urdf: bool,
    /// The load added to the URDF's chain; absent = none.
    #[serde(default)]
    payload: Option<Payload>,
    /// The chain's base link (its frame is the world frame of f̂ for a fixed base).
    base_link: String,
    /// The chain's tip link.
    tip_link: String,
    /// The recordings' sample period, s.
    sample_period_secs: f64,
    /// Where L, H and K came from; absent in older models.
    #[serde(default)]
    windows_source: Option<String>,
    /// The training data and result.
    training: TrainingSummary,
    /// The training seed.
    seed: u64,
}

impl TryFrom<RawConfig> for ArtifactConfig {
    type Error = String;

    fn try_from(r: RawConfig) -> std::result::Result<Self, String> {
        let architecture = Architecture::from_json(r.method, r.architecture)
            .map_err(|e| format!("architecture (of method `{}`): {e}", r.method))?;
        Ok(Self {
            format_version: r.format_version,
            method: r.method,
            predictor: r.predictor,
            architecture,
            window: r.window,
            confirm: r.confirm,
            normalizer: r.normalizer,
            residual: r.residual,
            damping: r.damping,
            aggregation: r.aggregation,
            temporal: r.temporal,
            bias_tracking: r.bias_tracking,
            calibration: r.calibration,
            robot: r.robot,
            joint_names: r.joint_names,
            urdf_text: r.urdf_text,
            urdf_sha256: r.urdf_sha256,
            weights_sha256: r.weights_sha256,
            allow_nonphysical_urdf: r.allow_nonphysical_urdf,
            payload: r.payload,
            base_link: r.base_link,
            tip_link: r.tip_link,
            sample_period_secs: r.sample_period_secs,
            windows_source: r.windows_source,
            training: r.training,
            seed: r.seed,
        })
    }
}

/// A loaded (or freshly trained) model: its configuration and predictor.
#[derive(Clone, Debug)]
pub struct ModelArtifact {
    /// `config.json`.
    pub config: ArtifactConfig,
    /// The predictor with its weights.
    pub predictor: MethodPredictor,
}

/// Checks that a model may be written to the folder `dir`: it is new, empty or a model folder
/// (which is replaced whole), not the current folder, and holds none of `inputs`.
///
/// # Errors
/// [`Error::Data`] naming the folder and what is wrong.
pub fn check_model_output(dir: &Path, inputs: &[&Path]) -> Result<()> {
    copre_robot::output::check_model_dir(dir, &[CONFIG_FILE, WEIGHTS_FILE], inputs).map_err(
        |message| Error::Data {
            path: dir.to_path_buf(),
            message,
        },
    )
}

/// SHA-256 of a text, lower-case hex.
pub fn sha256_hex(text: &str) -> String {
    sha256_hex_bytes(text.as_bytes())
}

/// SHA-256 of bytes, lower-case hex.
pub fn sha256_hex_bytes(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

fn artifact_error(path: &Path, field: &str, message: impl Into<String>) -> Error {
    Error::Artifact {
        path: path.to_path_buf(),
        field: field.to_owned(),
        message: message.into(),
    }
}

/// A bounded read's error on a model file as [`Error::Artifact`] naming the file, its I/O
/// error in the words `say` puts it in; a file too large stays [`Error::Robot`].
fn read_error(
    path: &Path,
    field: &'static str,
    say: impl Fn(&std::io::Error) -> String,
) -> impl Fn(copre_robot::Error) -> Error {
    move |e| match e {
        copre_robot::Error::Io { source, .. } => artifact_error(path, field, say(&source)),
        other => Error::Robot(other),
    }
}

impl ModelArtifact {
    /// The artefact of a training result for `chain` (base frame = world for a fixed base),
    /// uncalibrated, with the paper's K, damping and the weighted-Jacobian score.
    pub fn from_training(
        outcome: TrainOutcome,
        chain: &Chain,
        robot: &str,
        sample_period_secs: f64,
    ) -> Self {
        let TrainOutcome {
            predictor,
            residual,
            summary,
        } = outcome;
        let normalizer = predictor.normalizer().clone();
        Self::from_fitted(
            Method::Copre,
            Fitted {
                predictor: MethodPredictor::Transformer(predictor),
                normalizer,
                residual,
                summary,
            },
            chain,
            robot,
            sample_period_secs,
        )
    }

    /// The artefact of any method's fit for `chain`, uncalibrated, with the paper's K and
    /// damping and the method's aggregation ([`Method::aggregation`]).
    pub fn from_fitted(
        method: Method,
        fitted: Fitted,
        chain: &Chain,
        robot: &str,
        sample_period_secs: f64,
    ) -> Self {
        let Fitted {
            predictor,
            normalizer,
            residual,
            summary,
        } = fitted;
        let config = ArtifactConfig {
            format_version: FORMAT_VERSION,
            method,
            predictor: predictor.name().to_owned(),
            architecture: predictor.architecture(),
            window: predictor.window_spec(),
            confirm: ConfirmRule::default(),
            normalizer,
            residual,
            damping: Damping::default(),
            aggregation: method.aggregation(),
            temporal: None,
            bias_tracking: None,
            calibration: None,
            robot: robot.to_owned(),
            joint_names: chain.joint_names(),
            urdf_text: chain.urdf_text().to_owned(),
            urdf_sha256: sha256_hex(chain.urdf_text()),
            // What `save` writes; it recomputes it from the predictor then, so this is only
            // what a config compares equal to after a save and load.
            weights_sha256: predictor.weights_bytes().ok().map(|b| sha256_hex_bytes(&b)),
            allow_nonphysical_urdf: false,
            payload: None,
            base_link: chain.base_link().to_owned(),
            tip_link: chain.tip_link().to_owned(),
            sample_period_secs,
            windows_source: None,
            seed: summary.seed,
            training: summary,
        };
        Self { config, predictor }
    }

    /// Sets the temporal filter of the score (the ablation's fast or slow variant) and fits its
    /// normalisation on contact-free `runs` (the training runs): the fitted force f̂ of each
    /// scored stretch goes through a fresh filter, and the 99th percentile of the raw evidence
    /// becomes the scale. Any calibration is dropped, since γ is in the old score's units.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] for a filter on an aggregation without f̂; as
    /// [`crate::evaluate_run`] and [`crate::temporal::fit_scale`].
    pub fn set_temporal_filter(
        &mut self,
        chain: &Chain,
        filter: TemporalFilter,
        runs: &[&RunData],
    ) -> Result<&TemporalEvidence> {
        if filter != TemporalFilter::Instantaneous && !self.config.aggregation.has_force() {
            return Err(Error::InvalidConfig {
                field: "temporal",
                message: format!(
                    "the {} filter smooths f̂; aggregation {} has none",
                    filter.name(),
                    self.config.aggregation.name()
                ),
            });
        }
        self.config.temporal = None;
        self.config.calibration = None;
        let mut stretches: Vec<Vec<(f64, [f64; 3])>> = Vec::new();
        for run in runs {
            let mut current = Vec::new();
            for out in crate::evaluate_run(self, chain, &run.samples)? {
                match out.force_world_n {
                    Some(f) => current.push((out.t_secs, f)),
                    None if !current.is_empty() => stretches.push(std::mem::take(&mut current)),
                    None => {}
                }
            }
            if !current.is_empty() {
                stretches.push(current);
            }
        }
        let evidence = crate::temporal::fit_scale(
            filter,
            stretches
                .iter()
                .map(|st| st.iter().map(|(t, f)| (*t, &f[..]))),
        )?;
        Ok(self.config.temporal.insert(evidence))
    }

    /// Scores the model's residuals by `aggregation` from now on, and clears γ. The whitened
    /// and the combined score first fit what they need on the contact-free `runs` (the
    /// training runs, as b and σ): the covariance of the bias-corrected residuals and, for the
    /// combined score, the 99th percentiles ([`crate::score::COMBINED_PERCENTILE`]) of the
    /// weighted fit's ‖f̂‖ and of the whitened norm, by which each is divided.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] with a temporal filter on an aggregation without f̂, or on the
    /// joint-space scores (the filters smooth f̂ alone); as [`crate::evaluate_run`]; and
    /// [`Error::Data`] if the runs give no residuals.
    pub fn set_aggregation(
        &mut self,
        chain: &Chain,
        aggregation: Aggregation,
        runs: &[&RunData],
    ) -> Result<()> {
        let filtered = self
            .config
            .temporal
            .as_ref()
            .is_some_and(|t| t.filter != TemporalFilter::Instantaneous);
        if filtered && (aggregation.needs_joint_space() || !aggregation.has_force()) {
            return Err(Error::InvalidConfig {
                field: "aggregation",
                message: format!(
                    "the model's temporal filter smooths the end-effector force; the {} cannot \
                     be filtered",
                    aggregation.name()
                ),
            });
        }
        self.config.calibration = None;
        if aggregation.needs_joint_space() {
            self.fit_joint_space(chain, runs)?;
        }
        self.config.aggregation = aggregation;
        Ok(())
    }

    /// Fits [`JointSpace`] on the runs' residuals (see [`ModelArtifact::set_aggregation`]).
    fn fit_joint_space(&mut self, chain: &Chain, runs: &[&RunData]) -> Result<()> {
        let stats = &self.config.residual;
        let mut rows = Vec::new();
        let mut forces = Vec::new();
        for run in runs {
            self.check_joints(&run.path, &run.meta.joint_names)?;
            for (i, r) in crate::stream::run_residuals(self, chain, &run.samples)? {
                let j = chain.jacobian_translational(&run.samples[i].state.q_rad);
                forces.push(weighted_force(&j, &r, &stats.sigma_nm, self.config.damping).norm());
                rows.push(r);
            }
        }
        let no_rows = || Error::Data {
            path: runs.first().map(|r| r.path.clone()).unwrap_or_default(),
            message: "no contact-free residuals to fit the joint-space score on (are the runs \
                      longer than L + H samples?)"
                .to_owned(),
        };
        let js = JointSpace::from_residuals(&rows).ok_or_else(no_rows)?;
        let mut whitened: Vec<f64> = rows.iter().map(|r| js.whitened_norm(r)).collect();
        let p = crate::score::COMBINED_PERCENTILE;
        let scale = |v: &mut [f64]| {
            crate::temporal::percentile(v, p)
                .filter(|s| s.is_finite())
                .map(|s| s.max(f64::MIN_POSITIVE))
        };
        let (Some(force_scale), Some(whitened_scale)) = (scale(&mut forces), scale(&mut whitened))
        else {
            return Err(no_rows());
        };
        self.config.residual.joint_space = Some(js.with_scales(force_scale, whitened_scale));
        Ok(())
    }

    /// Switches bias tracking on with time constant `time_constant_secs` (or off with `None`)
    /// and clears γ. The freeze level is the [`crate::drift::FREEZE_PERCENTILE`]th percentile
    /// of the model's scores on the contact-free `runs` (the training runs), scored with b
    /// fixed; set the aggregation and any temporal filter first.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] for a time constant that is not finite and positive; as
    /// [`crate::evaluate_run`]; [`Error::Data`] if the runs give no scores.
    pub fn set_bias_tracking(
        &mut self,
        chain: &Chain,
        time_constant_secs: Option<f64>,
        runs: &[&RunData],
    ) -> Result<()> {
        self.config.bias_tracking = None;
        self.config.calibration = None;
        let Some(tau) = time_constant_secs else {
            return Ok(());
        };
        let mut scores = Vec::new();
        for run in runs {
            self.check_joints(&run.path, &run.meta.joint_names)?;
            scores.extend(
                crate::evaluate_run(self, chain, &run.samples)?
                    .iter()
                    .filter_map(|o| o.score),
            );
        }
        let freeze = crate::temporal::percentile(&mut scores, crate::drift::FREEZE_PERCENTILE)
            .filter(|s| s.is_finite())
            .ok_or_else(|| Error::Data {
                path: runs.first().map(|r| r.path.clone()).unwrap_or_default(),
                message: "no contact-free scores to set the bias tracking's freeze level on"
                    .to_owned(),
            })?;
        let tracking = BiasTracking {
            time_constant_secs: tau,
            freeze_score: freeze.max(f64::MIN_POSITIVE),
            hold_secs: crate::drift::DEFAULT_HOLD_SECS,
        };
        if let Some((field, expected)) = tracking.invalid() {
            return Err(Error::InvalidConfig {
                field: "bias_tracking",
                message: format!("{field}: expected {expected}"),
            });
        }
        self.config.bias_tracking = Some(tracking);
        Ok(())
    }

    /// Calibrates γ on contact-free runs grouped in motion sets `(name, runs)` under `rule`
    /// with the model's K and skipped start, and stores it in the config.
    ///
    /// # Errors
    /// As [`crate::evaluate_run`]; [`Error::Data`] if no run yields a score.
    pub fn calibrate(
        &mut self,
        chain: &Chain,
        sets: &[(String, Vec<&RunData>)],
        rule: CalibrationRule,
    ) -> Result<&CalibrationRecord> {
        let mut series: Vec<Vec<ScoreSeries>> = Vec::new();
        let mut files = Vec::new();
        for (_, runs) in sets {
            let mut set = Vec::new();
            for r in runs {
                self.check_joints(&r.path, &r.meta.joint_names)?;
                let score = score_run(self, chain, &r.samples)?;
                let t_secs = r.samples.iter().map(|s| s.state.t_secs).collect();
                set.push(ScoreSeries { t_secs, score });
                files.push(r.path.display().to_string());
            }
            series.push(set);
        }
        let data_error = |message: String| Error::Data {
            path: sets
                .first()
                .and_then(|(_, r)| r.first())
                .map(|r| r.path.clone())
                .unwrap_or_default(),
            message,
        };
        if !series
            .iter()
            .flatten()
            .any(|s| s.score.iter().any(Option::is_some))
        {
            return Err(data_error(format!(
                "no calibration run has L + H = {} consecutive samples without a fault (a gap, \
                 a reading out of the arm's range, a stuck reading); `copre detect` on a run \
                 lists its faults",
                self.config.window.span()
            )));
        }
        let confirm = self.config.confirm;
        let gamma = calibrate_threshold(&series, rule, confirm);
        if !(gamma.is_finite() && gamma > f64::MIN_POSITIVE) {
            return Err(data_error(format!(
                "the calibration runs give a threshold of {gamma:e}: their scores are all zero \
                 or not finite, so no threshold can be set on them (are the runs recordings of \
                 this arm, with readings in its units?)"
            )));
        }
        if gamma > 1e6 {
            return Err(data_error(format!(
                "the calibration runs give a threshold of {gamma:e}, above the 1e6 a model may \
                 hold: the model does not fit these runs (another arm, other units, or a \
                 diverged model?)"
            )));
        }
        let fa_t_per_set = sets
            .iter()
            .zip(&series)
            .map(|((name, _), set)| (name.clone(), false_alarm_fraction(set, gamma, confirm)))
            .collect();
        let predicted = predict_false_alarms(&series, rule, confirm, PredictionConfig::default());
        Ok(self.config.calibration.insert(CalibrationRecord {
            gamma,
            rule,
            files,
            fa_t_per_set,
            predicted: Some(predicted),
        }))
    }

    /// The chain the model was trained for, rebuilt from the stored URDF.
    ///
    /// # Errors
    /// The robot crate's error if the URDF does not load; [`Error::Artifact`] if its joints are
    /// not the configured ones.
    pub fn chain(&self) -> Result<Chain> {
        config_chain(&self.config)
    }

    /// The fewest samples in which the model can confirm a contact: its window of L + H
    /// samples for the first score, then K − 1 more for the K-th consecutive one. A shorter
    /// recording can only ever give "no contact", whatever it holds.
    pub fn min_samples_to_confirm(&self) -> usize {
        self.config.window.span() + self.config.confirm.k.max(1) - 1
    }

    /// Refuses data at `what` sampled every `period_secs` when the model was trained at
    /// another rate ([`crate::rate::check_rate`]).
    ///
    /// # Errors
    /// [`Error::Data`] naming the file and both rates.
    pub fn check_rate(&self, what: &Path, period_secs: f64) -> Result<()> {
        crate::rate::check_rate(what, period_secs, self.config.sample_period_secs)
    }

    /// Checks that a recording (its joint names) fits the model.
    ///
    /// # Errors
    /// [`Error::Artifact`] naming the joint count or the first differing name.
    pub fn check_joints(&self, what: &Path, joint_names: &[String]) -> Result<()> {
        let want = &self.config.joint_names;
        if joint_names.len() != want.len() {
            return Err(artifact_error(
                what,
                "joint_names",
                format!(
                    "{} joints, the model has {} ({})",
                    joint_names.len(),
                    want.len(),
                    want.join(", ")
                ),
            ));
        }
        if let Some((i, (a, b))) = joint_names
            .iter()
            .zip(want)
            .enumerate()
            .find(|(_, (a, b))| a != b)
        {
            return Err(artifact_error(
                what,
                "joint_names",
                format!("joint {i} is `{a}`, the model's is `{b}`"),
            ));
        }
        Ok(())
    }

    /// Saves the folder atomically: written under a temporary name (`config.json` last, with
    /// the weights' SHA-256), then renamed to `dir`, replacing an earlier folder there. The
    /// staging folders of earlier saves to `dir` whose process died are removed first. Refuses,
    /// before writing anything, a config that [`ModelArtifact::load`] would refuse (a
    /// non-finite loss, σ or γ, an absurd size), so what is saved always loads back.
    ///
    /// # Errors
    /// [`Error::Io`] naming the path that failed; the errors of [`ModelArtifact::load`]'s
    /// checks ([`Error::OutOfRange`], [`Error::Artifact`], [`Error::BadWeight`]) naming the
    /// field, with nothing written.
    pub fn save(&self, dir: &Path) -> Result<()> {
        check_model_output(dir, &[])?;
        let weights = self.predictor.weights_bytes()?;
        let config = self.config_for_weights(&dir.join(CONFIG_FILE), &weights)?;
        let parent = dir
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        let name = dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "model".to_owned());
        let io = |path: &Path| {
            let path = path.to_path_buf();
            move |source| Error::Io { path, source }
        };
        std::fs::create_dir_all(parent).map_err(io(parent))?;
        remove_stale_staging(parent, &name);
        let tmp = parent.join(format!(".{name}.tmp-{}", std::process::id()));
        if tmp.exists() {
            std::fs::remove_dir_all(&tmp).map_err(io(&tmp))?;
        }
        std::fs::create_dir(&tmp).map_err(io(&tmp))?;
        // Removed by an application's Ctrl-C handler until it is renamed into place.
        let _staged = copre_robot::staging::Staged::new(&tmp);
        write_file_atomically(&tmp.join(WEIGHTS_FILE), &weights)?;
        write_config(&tmp.join(CONFIG_FILE), &config)?;
        let old = parent.join(format!(".{name}.old-{}", std::process::id()));
        if dir.exists() {
            std::fs::rename(dir, &old).map_err(io(dir))?;
        }
        std::fs::rename(&tmp, dir).map_err(io(dir))?;
        if old.exists() {
            std::fs::remove_dir_all(&old).map_err(io(&old))?;
        }
        Ok(())
    }

    /// Rewrites only `config.json` (after calibration), atomically, with the weights' SHA-256:
    /// the one read at load, or else that of the predictor's weights as [`ModelArtifact::save`]
    /// writes them. Refuses, writing nothing, a config that [`ModelArtifact::load`] would refuse.
    ///
    /// # Errors
    /// [`Error::Io`] if it cannot be written; as [`ModelArtifact::save`] for a bad config.
    pub fn save_config(&self, dir: &Path) -> Result<()> {
        let path = dir.join(CONFIG_FILE);
        let config = match &self.config.weights_sha256 {
            Some(_) => {
                check_config(&path, &self.config)?;
                self.config.clone()
            }
            None => self.config_for_weights(&path, &self.predictor.weights_bytes()?)?,
        };
        write_config(&path, &config)
    }

    /// The config to write beside `weights`: checked as at load, with their SHA-256.
    fn config_for_weights(&self, path: &Path, weights: &[u8]) -> Result<ArtifactConfig> {
        let mut config = self.config.clone();
        config.weights_sha256 = Some(sha256_hex_bytes(weights));
        check_config(path, &config)?;
        self.predictor
            .check_weights(&weights_path(path.parent().unwrap_or(Path::new("."))))?;
        Ok(config)
    }

    /// Loads a model folder, checking every field.
    ///
    /// Every size is checked against [`crate::limits`] before anything is allocated from it,
    /// every scale (normaliser σ, residual σ, ε) must be finite and at least
    /// [`crate::limits::MIN_SCALE`], the weights must hash to the recorded SHA-256 (when the
    /// config records one: folders written before it existed load unchecked) and every weight
    /// must be finite with |w| ≤ [`crate::limits::MAX_ABS_WEIGHT`].
    ///
    /// # Errors
    /// [`Error::Artifact`] naming the field for a missing or unparsable `config.json` (also a
    /// truncated one), another format version, a URDF whose hash differs from the stored one,
    /// vectors whose lengths do not match the joints, or a URDF chain with other joints;
    /// [`Error::OutOfRange`] naming the field, value and accepted range of an absurd size,
    /// scale, K, λ, ε, γ or loss; [`Error::WeightsChecksum`] for weights that do not hash to
    /// the recorded digest; [`Error::BadWeight`] naming the tensor of a NaN, infinite or huge
    /// weight; the engine's [`Error::MissingTensor`], [`Error::MisshapedTensor`] and
    /// [`Error::UnexpectedTensor`] for weights that do not fit the architecture;
    /// [`Error::Robot`] for a config or weights file larger than copre reads
    /// ([`copre_robot::input`]).
    pub fn load(dir: &Path) -> Result<Self> {
        let cfg_path = dir.join(CONFIG_FILE);
        let text = copre_robot::input::read_text(&cfg_path, "model config").map_err(read_error(
            &cfg_path,
            CONFIG_FILE,
            |e| format!("cannot read ({e}); is this a model folder written by `copre train`?"),
        ))?;
        let mut config: ArtifactConfig = serde_json::from_str(&text)
            .map_err(|e| artifact_error(&cfg_path, CONFIG_FILE, format!("invalid: {e}")))?;
        check_config(&cfg_path, &config)?;
        let weights_file = dir.join(WEIGHTS_FILE);
        let weights = copre_robot::input::read_bounded(
            &weights_file,
            copre_robot::input::MAX_RECORDING_BYTES,
            "weights file",
        )
        .map_err(read_error(&weights_file, WEIGHTS_FILE, |e| {
            format!("cannot read: {e}")
        }))?;
        let got = sha256_hex_bytes(&weights);
        match &config.weights_sha256 {
            Some(want) if *want != got => {
                return Err(Error::WeightsChecksum {
                    path: weights_file,
                    expected: want.clone(),
                    got,
                });
            }
            _ => config.weights_sha256 = Some(got),
        }
        let chain = config_chain(&config)
            .map_err(|e| artifact_error(&cfg_path, "urdf_text", e.to_string()))?;
        let predictor = MethodPredictor::load(
            &config.architecture,
            &config.normalizer,
            &dir.join(WEIGHTS_FILE),
            &chain,
        )
        .map_err(|e| match e {
            Error::Io { path, source } => {
                artifact_error(&path, WEIGHTS_FILE, format!("cannot read: {source}"))
            }
            other => other,
        })?;
        predictor.check_weights(&weights_file)?;
        Ok(Self { config, predictor })
    }
}

/// A staging folder untouched for this long belongs to a writer that died, where whether its
/// process is alive cannot be told (see [`copre_robot::staging::process_is_gone`]), s.
const STALE_STAGING_SECS: u64 = 600;

/// Removes `.NAME.tmp-PID` and `.NAME.old-PID` folders in `parent` that a save of the model
/// folder `NAME` left when its process died (killed, or the machine stopped): those of a
/// process that is gone, or, where that cannot be told, untouched for
/// [`STALE_STAGING_SECS`]. The folder being saved replaces whatever they held. Best effort.
fn remove_stale_staging(parent: &Path, name: &str) {
    let Ok(entries) = std::fs::read_dir(parent) else {
        return;
    };
    let now = std::time::SystemTime::now();
    for entry in entries.flatten() {
        let file_name = entry.file_name();
        let file_name = file_name.to_string_lossy();
        let Some(rest) = file_name.strip_prefix(&format!(".{name}.")) else {
            continue;
        };
        let pid = rest
            .strip_prefix("tmp-")
            .or_else(|| rest.strip_prefix("old-"))
            .and_then(|p| p.parse::<u32>().ok());
        let Some(pid) = pid else { continue };
        if pid == std::process::id() || !entry.file_type().is_ok_and(|t| t.is_dir()) {
            continue;
        }
        let old = entry
            .metadata()
            .and_then(|m| m.modified())
            .ok()
            .and_then(|t| now.duration_since(t).ok())
            .is_some_and(|age| age.as_secs() >= STALE_STAGING_SECS);
        if copre_robot::staging::process_is_gone(pid) || old {
            let _ = std::fs::remove_dir_all(entry.path());
        }
    }
}

/// The chain of a config's URDF, checked against its joint names.
fn config_chain(c: &ArtifactConfig) -> Result<Chain> {
    let chain = Chain::from_urdf_str_with(
        &c.urdf_text,
        "config.json urdf_text",
        Some(&c.base_link),
        Some(&c.tip_link),
        copre_robot::ChainOptions::default().with_allow_nonphysical(c.allow_nonphysical_urdf),
    )?;
    let chain = match &c.payload {
        None => chain,
        Some(p) => {
            if let Some(problem) = p.problem(PAYLOAD_MAX_MASS_KG, PAYLOAD_MAX_REACH_M) {
                return Err(artifact_error(Path::new(CONFIG_FILE), "payload", problem));
            }
            chain.with_payload(p)
        }
    };
    if chain.joint_names() != c.joint_names {
        return Err(artifact_error(
            Path::new(CONFIG_FILE),
            "joint_names",
            format!(
                "{} differ from the URDF chain's {}",
                c.joint_names.join(", "),
                chain.joint_names().join(", ")
            ),
        ));
    }
    Ok(chain)
}

fn write_config(path: &Path, config: &ArtifactConfig) -> Result<()> {
    let mut text = serde_json::to_string_pretty(config)
        .map_err(|e| artifact_error(path, CONFIG_FILE, format!("cannot serialise: {e}")))?;
    // serde_json writes a non-finite f64 as `null`, which does not read back as a number: a
    // config that does not parse is refused here rather than found broken at the next load.
    if let Err(e) = serde_json::from_str::<ArtifactConfig>(&text) {
        return Err(artifact_error(
            path,
            CONFIG_FILE,
            format!("would not read back ({e}); is a value NaN or infinite?"),
        ));
    }
    text.push('\n');
    write_file_atomically(path, text.as_bytes())
}

/// Cross-checks the fields of a config.
fn check_config(path: &Path, c: &ArtifactConfig) -> Result<()> {
    if c.format_version != FORMAT_VERSION {
        return Err(artifact_error(
            path,
            "format_version",
            format!("{}, this copre reads {FORMAT_VERSION}", c.format_version),
        ));
    }
    let got = sha256_hex(&c.urdf_text);
    if got != c.urdf_sha256 {
        return Err(artifact_error(
            path,
            "urdf_sha256",
            format!(
                "the stored URDF text hashes to {got}, not {}",
                c.urdf_sha256
            ),
        ));
    }
    if !c.architecture.fits(c.method) {
        return Err(artifact_error(
            path,
            "architecture",
            format!("is not an architecture of method `{}`", c.method),
        ));
    }
    if let Some(t) = &c.temporal {
        t.validate()
            .map_err(|e| artifact_error(path, "temporal", e.to_string()))?;
        if t.filter != TemporalFilter::Instantaneous && !c.aggregation.has_force() {
            return Err(artifact_error(
                path,
                "temporal",
                format!(
                    "the {} filter smooths the fitted force f̂; aggregation {} has none",
                    t.filter.name(),
                    c.aggregation.name()
                ),
            ));
        }
    }
    if let Some((field, expected)) = c.bias_tracking.as_ref().and_then(BiasTracking::invalid) {
        return Err(artifact_error(
            path,
            &format!("bias_tracking.{field}"),
            format!("expected {expected}"),
        ));
    }
    check_limits(path, c)?;
    let d = c.joint_names.len();
    c.architecture.check(d, c.window).map_err(|e| match e {
        Error::InvalidConfig { field, message } => artifact_error(path, field, message),
        other => artifact_error(path, "architecture", other.to_string()),
    })?;
    let lens: [(&str, usize, usize); 5] = [
        ("normalizer.x_mean", c.normalizer.x_mean.len(), 3 * d),
        ("normalizer.x_std", c.normalizer.x_std.len(), 3 * d),
        ("normalizer.u_mean", c.normalizer.u_mean.len(), 2 * d),
        ("residual.bias_nm", c.residual.bias_nm.len(), d),
        ("residual.sigma_nm", c.residual.sigma_nm.len(), d),
    ];
    for (field, got, want) in lens {
        if got != want {
            return Err(artifact_error(
                path,
                field,
                format!("{got} values, {d} joints need {want}"),
            ));
        }
    }
    if c.normalizer.u_std.len() != 2 * d {
        return Err(artifact_error(path, "normalizer.u_std", "wrong length"));
    }
    check_scales(path, "normalizer.x_std", &c.normalizer.x_std)?;
    check_scales(path, "normalizer.u_std", &c.normalizer.u_std)?;
    check_finite(path, "normalizer.x_mean", &c.normalizer.x_mean)?;
    check_finite(path, "normalizer.u_mean", &c.normalizer.u_mean)?;
    check_scales(path, "residual.sigma_nm", &c.residual.sigma_nm)?;
    check_finite(path, "residual.bias_nm", &c.residual.bias_nm)?;
    match &c.residual.joint_space {
        Some(js) if !js.is_valid(d) => {
            return Err(artifact_error(
                path,
                "residual.joint_space",
                format!(
                    "expected a {d} × {d} lower-triangular covariance factor with a positive \
                     diagonal and positive finite scales"
                ),
            ));
        }
        None if c.aggregation.needs_joint_space() => {
            return Err(artifact_error(
                path,
                "residual.joint_space",
                format!(
                    "missing; the {} needs the residual covariance (fit it with `copre train \
                     --score`)",
                    c.aggregation.name()
                ),
            ));
        }
        _ => {}
    }
    if let Some(cal) = &c.calibration {
        // γ = 0 would alarm on every sample; calibration floors it at the smallest positive f64.
        // Above 10⁶ (a million newtons, or a whitened norm no residual of an arm reaches) the
        // detector could never fire.
        check_value(
            path,
            "calibration.gamma",
            cal.gamma,
            "a finite threshold > 0 and at most 1e6",
            |g| g > 0.0 && g <= 1e6,
        )?;
        for (i, (_, fa)) in cal.fa_t_per_set.iter().enumerate() {
            check_value(
                path,
                format!("calibration.fa_t_per_set[{i}]"),
                *fa,
                "a fraction in 0..=1",
                |f| (0.0..=1.0).contains(&f),
            )?;
        }
        if let Some(p) = &cal.predicted {
            for (field, v) in [
                ("fa_t", p.fa_t),
                ("fa_t_interval.0", p.fa_t_interval.0),
                ("fa_t_interval.1", p.fa_t_interval.1),
            ] {
                check_value(
                    path,
                    format!("calibration.predicted.{field}"),
                    v,
                    "a fraction in 0..=1",
                    |f| (0.0..=1.0).contains(&f),
                )?;
            }
        }
    }
    check_value(
        path,
        "sample_period_secs",
        c.sample_period_secs,
        "a finite period in 1e-6..=10 s",
        |p| (1e-6..=10.0).contains(&p),
    )?;
    Ok(())
}

/// Refuses sizes and numbers outside [`crate::limits`], before anything is allocated from them.
fn check_limits(path: &Path, c: &ArtifactConfig) -> Result<()> {
    check_size(path, "joint_names", c.joint_names.len(), &JOINTS)?;
    check_size(path, "window.history", c.window.history, &HISTORY_STEPS)?;
    check_size(path, "window.horizon", c.window.horizon, &HORIZON_STEPS)?;
    check_size(path, "confirm.k", c.confirm.k, &CONFIRM_K)?;
    check_value(
        path,
        "confirm.skip_secs",
        c.confirm.skip_secs,
        "a finite time >= 0 s",
        |v| v >= 0.0,
    )?;
    c.architecture.check_limits(path)?;
    // λ_t = max(ε, λ·tr/3): λ = 0 is undamped (allowed), ε > 0 keeps the fit positive definite.
    check_value(
        path,
        "damping.lambda_rel",
        c.damping.lambda_rel,
        "a finite value in 0..=1e6",
        |v| (0.0..=1e6).contains(&v),
    )?;
    check_value(
        path,
        "damping.eps",
        c.damping.eps,
        "a finite value in (0, 1e6]",
        |v| v > 0.0 && v <= 1e6,
    )?;
    check_value(
        path,
        "training.best_val_loss",
        c.training.best_val_loss,
        "a finite loss >= 0 (training that diverged writes no model)",
        |v| v >= 0.0,
    )?;
    Ok(())
}

/// The model folder's paths, for messages.
pub fn weights_path(dir: &Path) -> PathBuf {
    dir.join(WEIGHTS_FILE)
}
