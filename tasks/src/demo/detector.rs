//! Which contact detector a demo runs on the arm's samples.

use std::path::{Path, PathBuf};

use anyhow::Context as _;
use clap::ValueEnum;
use copre_detector::{DetectorOutput, Method, ModelArtifact, StreamingDetector};
use copre_robot::{Chain, Sample};

use crate::usage;

/// The folder holding the models the repository ships (relative to the working directory): one
/// per detector, `arx-copre`, `arx-next`, `arx-dynamics` (made by `models/build.sh`).
pub const SHIPPED_MODELS_DIR: &str = "models";

/// A detector choice on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, ValueEnum)]
pub enum DetectorChoice {
    /// CoPRE: the state-excluding transformer with noise-weighted Jacobian aggregation.
    Copre,
    /// The neural next-state baseline (NEXT).
    Next,
    /// The model-based dynamics baseline.
    Dynamics,
    /// No detector: the arm never stops for a contact.
    None,
}

impl DetectorChoice {
    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Copre => "copre",
            Self::Next => "next",
            Self::Dynamics => "dynamics",
            Self::None => "none",
        }
    }
}

/// The model folder a detector reads: `--model`, else the shipped `models/arx-NAME/` when it
/// exists.
///
/// # Errors
/// A usage error when neither is there.
pub fn model_dir(choice: DetectorChoice, model: Option<&Path>) -> anyhow::Result<Option<PathBuf>> {
    if choice == DetectorChoice::None {
        return Ok(None);
    }
    if let Some(m) = model {
        return Ok(Some(m.to_owned()));
    }
    let default = Path::new(SHIPPED_MODELS_DIR).join(format!("arx-{}", choice.name()));
    if default.join("config.json").exists() {
        return Ok(Some(default));
    }
    Err(usage(anyhow::anyhow!(
        "--detector {} needs a calibrated model folder: pass --model DIR (made by `copre sim \
         record`, `copre train --method {}` and `copre calibrate`), or run from the repository \
         root, where {} is shipped (models/build.sh makes it)",
        choice.name(),
        choice.name(),
        default.display()
    )))
}

/// A loaded model, cloned into a fresh detector per episode.
#[derive(Clone, Debug)]
pub struct LoadedModel {
    choice: DetectorChoice,
    dir: Option<PathBuf>,
    artifact: Option<ModelArtifact>,
}

impl LoadedModel {
    /// Loads the model of `choice` from `dir` (none for [`DetectorChoice::None`]).
    ///
    /// # Errors
    /// A usage error for a missing or bad folder, an uncalibrated model, or a method this build
    /// cannot run.
    pub fn load(choice: DetectorChoice, dir: Option<&Path>) -> anyhow::Result<Self> {
        let artifact = match (choice, dir) {
            (DetectorChoice::None, _) => None,
            (_, None) => {
                return Err(usage(anyhow::anyhow!(
                    "--detector {} needs --model DIR",
                    choice.name()
                )));
            }
            (_, Some(d)) => {
                let a = ModelArtifact::load(d)
                    .with_context(|| format!("loading the model folder {}", d.display()))
                    .map_err(usage)?;
                let want = match choice {
                    DetectorChoice::Copre => Method::Copre,
                    DetectorChoice::Next => Method::Next,
                    _ => Method::Dynamics,
                };
                if a.config.method != want {
                    return Err(usage(anyhow::anyhow!(
                        "{}: config.json field `method` is `{}`, but --detector {} needs a \
                         `{}` model",
                        d.display(),
                        a.config.method.name(),
                        choice.name(),
                        want.name()
                    )));
                }
                if a.config.calibration.is_none() {
                    return Err(usage(anyhow::anyhow!(
                        "{}: the model has no threshold yet (config.json `calibration` is null); \
                         run `copre calibrate --model {}` first",
                        d.display(),
                        d.display()
                    )));
                }
                Some(a)
            }
        };
        Ok(Self {
            choice,
            dir: dir.map(Path::to_owned),
            artifact,
        })
    }

    /// The choice.
    pub fn choice(&self) -> DetectorChoice {
        self.choice
    }

    /// A fresh detector for one episode on an arm with `chain`.
    ///
    /// # Errors
    /// A usage error when the model is not calibrated or its joints are not the arm's.
    pub fn detector(&self, chain: &Chain) -> anyhow::Result<EpisodeDetector> {
        Ok(match &self.artifact {
            None => EpisodeDetector::None,
            Some(a) => EpisodeDetector::Streaming(Box::new(
                StreamingDetector::new(a.clone(), chain.clone())
                    .with_context(|| {
                        format!(
                            "the model in {}",
                            self.dir.as_deref().unwrap_or(Path::new("?")).display()
                        )
                    })
                    .map_err(usage)?,
            )),
        })
    }
}

/// The detector running during one episode.
#[derive(Debug)]
pub enum EpisodeDetector {
    /// A streaming detector.
    Streaming(Box<StreamingDetector>),
    /// None: nothing is ever detected.
    None,
}

impl EpisodeDetector {
    /// Feeds one sample; `None` without a detector.
    ///
    /// # Errors
    /// Engine errors of the detector.
    pub fn push(&mut self, sample: &Sample) -> anyhow::Result<Option<DetectorOutput>> {
        match self {
            Self::Streaming(d) => Ok(Some(d.push(sample)?)),
            Self::None => Ok(None),
        }
    }
}
