//! The model folder: `weights.safetensors` and a human-readable `config.json`.
//!
//! `config.json` holds everything a detector needs besides the weights: the architecture, the
//! window (L, H, exclusion), K, the normalisation, the residual statistics b and σ, the damping
//! λ and ε, the aggregation, γ and the rule that produced it (`null` before calibration), the
//! joint names, the URDF text with its SHA-256, the base and tip links, the sample period, a
//! summary of the training data and the seed.
//!
//! Saving is atomic: the folder is written under a temporary name, `config.json` last, and
//! renamed into place, so a half-written folder never looks complete. Loading checks every field
//! against the others and refuses a mismatch with an error naming it.

use std::path::{Path, PathBuf};

use copre_robot::Chain;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::calibrate::{
    CalibrationRule, ConfirmRule, ScoreSeries, calibrate_threshold, false_alarm_fraction,
};
use crate::data::{Normalizer, WindowSpec};
use crate::dataset::RunData;
use crate::nn::safetensors_io::write_file_atomically;
use crate::nn::{CopreTransformer, TransformerConfig};
use crate::predictor::TorquePredictor;
use crate::predictor::TransformerPredictor;
use crate::score::{Aggregation, Damping, ResidualStats};
use crate::stream::score_run;
use crate::train::{TrainOutcome, TrainingSummary};
use crate::{Error, Result};

/// The weights file of a model folder.
pub const WEIGHTS_FILE: &str = "weights.safetensors";
/// The configuration file of a model folder.
pub const CONFIG_FILE: &str = "config.json";
/// The config format this crate writes and reads.
pub const FORMAT_VERSION: u32 = 1;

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
}

/// The contents of `config.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArtifactConfig {
    /// [`FORMAT_VERSION`].
    pub format_version: u32,
    /// The predictor family.
    pub predictor: String,
    /// The network's architecture.
    pub architecture: TransformerConfig,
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
    /// The chain's base link (its frame is the world frame of f̂ for a fixed base).
    pub base_link: String,
    /// The chain's tip link.
    pub tip_link: String,
    /// The recordings' sample period, s.
    pub sample_period_secs: f64,
    /// The training data and result.
    pub training: TrainingSummary,
    /// The training seed.
    pub seed: u64,
}

/// A loaded (or freshly trained) model: its configuration and predictor.
#[derive(Clone, Debug)]
pub struct ModelArtifact {
    /// `config.json`.
    pub config: ArtifactConfig,
    /// The predictor with its weights.
    pub predictor: TransformerPredictor,
}

/// SHA-256 of a text, lower-case hex.
pub fn sha256_hex(text: &str) -> String {
    Sha256::digest(text.as_bytes())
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
        let config = ArtifactConfig {
            format_version: FORMAT_VERSION,
            predictor: predictor.name().to_owned(),
            architecture: predictor.model().config().clone(),
            window: predictor.window_spec(),
            confirm: ConfirmRule::default(),
            normalizer: predictor.normalizer().clone(),
            residual,
            damping: Damping::default(),
            aggregation: Aggregation::WeightedJacobian,
            calibration: None,
            robot: robot.to_owned(),
            joint_names: chain.joint_names(),
            urdf_text: chain.urdf_text().to_owned(),
            urdf_sha256: sha256_hex(chain.urdf_text()),
            base_link: chain.base_link().to_owned(),
            tip_link: chain.tip_link().to_owned(),
            sample_period_secs,
            seed: summary.seed,
            training: summary,
        };
        Self { config, predictor }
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
        if !series
            .iter()
            .flatten()
            .any(|s| s.score.iter().any(Option::is_some))
        {
            return Err(Error::Data {
                path: sets
                    .first()
                    .and_then(|(_, r)| r.first())
                    .map(|r| r.path.clone())
                    .unwrap_or_default(),
                message: format!(
                    "no calibration run is longer than L + H = {} samples",
                    self.config.window.span()
                ),
            });
        }
        let confirm = self.config.confirm;
        let gamma = calibrate_threshold(&series, rule, confirm).max(f64::MIN_POSITIVE);
        let fa_t_per_set = sets
            .iter()
            .zip(&series)
            .map(|((name, _), set)| (name.clone(), false_alarm_fraction(set, gamma, confirm)))
            .collect();
        Ok(self.config.calibration.insert(CalibrationRecord {
            gamma,
            rule,
            files,
            fa_t_per_set,
        }))
    }

    /// The chain the model was trained for, rebuilt from the stored URDF.
    ///
    /// # Errors
    /// The robot crate's error if the URDF does not load; [`Error::Artifact`] if its joints are
    /// not the configured ones.
    pub fn chain(&self) -> Result<Chain> {
        let c = &self.config;
        let chain = Chain::from_urdf_str(
            &c.urdf_text,
            "config.json urdf_text",
            Some(&c.base_link),
            Some(&c.tip_link),
        )?;
        if chain.joint_names() != c.joint_names {
            return Err(artifact_error(
                Path::new(CONFIG_FILE),
                "joint_names",
                format!(
                    "{:?} differ from the URDF chain's {:?}",
                    c.joint_names,
                    chain.joint_names()
                ),
            ));
        }
        Ok(chain)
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
                    "{} joints, the model has {} ({want:?})",
                    joint_names.len(),
                    want.len()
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

    /// Saves the folder atomically: written under a temporary name (`config.json` last), then
    /// renamed to `dir`, replacing an earlier folder there.
    ///
    /// # Errors
    /// [`Error::Io`] naming the path that failed.
    pub fn save(&self, dir: &Path) -> Result<()> {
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
        let tmp = parent.join(format!(".{name}.tmp-{}", std::process::id()));
        if tmp.exists() {
            std::fs::remove_dir_all(&tmp).map_err(io(&tmp))?;
        }
        std::fs::create_dir(&tmp).map_err(io(&tmp))?;
        self.predictor
            .model()
            .save_safetensors(&tmp.join(WEIGHTS_FILE))?;
        write_config(&tmp.join(CONFIG_FILE), &self.config)?;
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

    /// Rewrites only `config.json` (after calibration), atomically.
    ///
    /// # Errors
    /// [`Error::Io`] if it cannot be written.
    pub fn save_config(&self, dir: &Path) -> Result<()> {
        write_config(&dir.join(CONFIG_FILE), &self.config)
    }

    /// Loads a model folder, checking every field.
    ///
    /// # Errors
    /// [`Error::Artifact`] naming the field for a missing or unparsable `config.json` (also a
    /// truncated one), another format version, a URDF whose hash differs from the stored one,
    /// vectors whose lengths do not match the joints, or a URDF chain with other joints;
    /// the engine's [`Error::MissingTensor`], [`Error::MisshapedTensor`] and
    /// [`Error::UnexpectedTensor`] for weights that do not fit the architecture.
    pub fn load(dir: &Path) -> Result<Self> {
        let cfg_path = dir.join(CONFIG_FILE);
        let text = std::fs::read_to_string(&cfg_path).map_err(|e| {
            artifact_error(
                &cfg_path,
                CONFIG_FILE,
                format!("cannot read ({e}); is this a model folder written by `copre train`?"),
            )
        })?;
        let config: ArtifactConfig = serde_json::from_str(&text)
            .map_err(|e| artifact_error(&cfg_path, CONFIG_FILE, format!("invalid: {e}")))?;
        check_config(&cfg_path, &config)?;
        let model =
            CopreTransformer::load_safetensors(&dir.join(WEIGHTS_FILE), &config.architecture)
                .map_err(|e| match e {
                    Error::Io { path, source } => {
                        artifact_error(&path, WEIGHTS_FILE, format!("cannot read: {source}"))
                    }
                    other => other,
                })?;
        let predictor = TransformerPredictor::new(model, config.normalizer.clone())?;
        let artifact = Self { config, predictor };
        artifact
            .chain()
            .map_err(|e| artifact_error(&cfg_path, "urdf_text", e.to_string()))?;
        Ok(artifact)
    }
}

fn write_config(path: &Path, config: &ArtifactConfig) -> Result<()> {
    let mut text = serde_json::to_string_pretty(config)
        .map_err(|e| artifact_error(path, CONFIG_FILE, format!("cannot serialise: {e}")))?;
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
    c.architecture
        .validate()
        .map_err(|e| artifact_error(path, "architecture", e.to_string()))?;
    let d = c.joint_names.len();
    let a = &c.architecture;
    let w = WindowSpec {
        history: a.history_steps,
        horizon: a.horizon_steps,
        state_exclusion: c.window.state_exclusion,
    };
    if w != c.window {
        return Err(artifact_error(
            path,
            "window",
            format!("{:?} disagrees with the architecture's L and H", c.window),
        ));
    }
    let lens: [(&str, usize, usize); 7] = [
        ("architecture.state_dim", a.state_dim, 3 * d),
        ("architecture.command_dim", a.command_dim, 2 * d),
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
    if c.residual
        .sigma_nm
        .iter()
        .any(|s| !(s.is_finite() && *s > 0.0))
    {
        return Err(artifact_error(
            path,
            "residual.sigma_nm",
            "every σ must be positive",
        ));
    }
    if let Some(cal) = &c.calibration
        && !(cal.gamma.is_finite() && cal.gamma > 0.0)
    {
        return Err(artifact_error(
            path,
            "calibration.gamma",
            format!("{} is not a positive threshold", cal.gamma),
        ));
    }
    if !(c.sample_period_secs.is_finite() && c.sample_period_secs > 0.0) {
        return Err(artifact_error(
            path,
            "sample_period_secs",
            "must be positive",
        ));
    }
    Ok(())
}

/// The model folder's paths, for messages.
pub fn weights_path(dir: &Path) -> PathBuf {
    dir.join(WEIGHTS_FILE)
}
