//! Which contact detector a task runs, and the model it loads: a folder the user names
//! (`--model copre=DIR,next=DIR` or one folder for one detector), or the ARX models the repository
//! ships (`models/arx-*`, made by `models/build.sh`), which are compiled into the binary so that
//! an installed `tasks` runs from any folder.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::Context as _;
use clap::ValueEnum;
use copre_detector::{Method, ModelArtifact, StreamingDetector};
use copre_robot::Chain;

use crate::usage;

/// A detector choice on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, ValueEnum)]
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

    /// The method its model must hold (`None` for no detector).
    fn method(self) -> Option<Method> {
        match self {
            Self::Copre => Some(Method::Copre),
            Self::Next => Some(Method::Next),
            Self::Dynamics => Some(Method::Dynamics),
            Self::None => None,
        }
    }
}

/// One shipped model's two files.
struct ShippedModel {
    config_json: &'static [u8],
    weights: &'static [u8],
}

/// The shipped ARX model of `choice`, compiled in.
fn shipped(choice: DetectorChoice) -> Option<ShippedModel> {
    macro_rules! model {
        ($dir:literal) => {
            ShippedModel {
                config_json: include_bytes!(concat!("../../../models/", $dir, "/config.json")),
                weights: include_bytes!(concat!("../../../models/", $dir, "/weights.safetensors")),
            }
        };
    }
    match choice {
        DetectorChoice::Copre => Some(model!("arx-copre")),
        DetectorChoice::Next => Some(model!("arx-next")),
        DetectorChoice::Dynamics => Some(model!("arx-dynamics")),
        DetectorChoice::None => None,
    }
}

/// Loads the compiled-in model of `choice`: its two files are written to a fresh temporary folder
/// and read back by the same loader every model folder goes through (checksums and checks
/// included), then the folder is removed.
fn load_shipped(choice: DetectorChoice) -> anyhow::Result<Option<ModelArtifact>> {
    let Some(m) = shipped(choice) else {
        return Ok(None);
    };
    let dir = tempfile::Builder::new()
        .prefix("copre-shipped-model-")
        .tempdir()
        .context("making a temporary folder for the shipped model")?;
    std::fs::write(dir.path().join("config.json"), m.config_json)
        .context("writing the shipped model's config.json")?;
    std::fs::write(dir.path().join("weights.safetensors"), m.weights)
        .context("writing the shipped model's weights")?;
    let a = ModelArtifact::load(dir.path())
        .with_context(|| format!("the shipped arx-{} model", choice.name()))?;
    Ok(Some(a))
}

/// Parses `--model`: either one folder (for a single detector) or `NAME=DIR` pairs.
///
/// # Errors
/// A usage error for an unknown detector name, an empty folder, a repeated name, or a bare
/// folder given with several detectors.
pub fn parse_model_flags(
    values: &[String],
    detectors: &[DetectorChoice],
) -> anyhow::Result<BTreeMap<DetectorChoice, PathBuf>> {
    let mut out = BTreeMap::new();
    let with_model: Vec<DetectorChoice> = detectors
        .iter()
        .copied()
        .filter(|&d| d != DetectorChoice::None)
        .collect();
    for v in values {
        let (choice, dir) = match v.split_once('=') {
            Some((name, dir)) => {
                let choice = DetectorChoice::from_str(name.trim(), true).map_err(|_| {
                    usage(anyhow::anyhow!(
                        "--model {v}: unknown detector `{name}`; expected copre, next or dynamics"
                    ))
                })?;
                (choice, dir.trim())
            }
            None => match with_model.as_slice() {
                [one] => (*one, v.trim()),
                _ => {
                    return Err(usage(anyhow::anyhow!(
                        "--model {v}: with the detectors {} name each folder, as in \
                         --model copre=DIR,next=DIR",
                        detectors
                            .iter()
                            .map(|d| d.name())
                            .collect::<Vec<_>>()
                            .join(",")
                    )));
                }
            },
        };
        if choice == DetectorChoice::None {
            return Err(usage(anyhow::anyhow!(
                "--model {v}: the detector `none` has no model"
            )));
        }
        if dir.is_empty() {
            return Err(usage(anyhow::anyhow!(
                "--model {v}: expected a model folder after the detector's name"
            )));
        }
        if out.insert(choice, PathBuf::from(dir)).is_some() {
            return Err(usage(anyhow::anyhow!(
                "--model names the {} model twice",
                choice.name()
            )));
        }
    }
    Ok(out)
}

/// A loaded model, cloned into a fresh detector per episode.
#[derive(Clone, Debug)]
pub struct LoadedModel {
    choice: DetectorChoice,
    origin: String,
    artifact: Option<ModelArtifact>,
}

impl LoadedModel {
    /// Loads the model of `choice`: from `dir` when given, else the compiled-in shipped model.
    ///
    /// # Errors
    /// A usage error for a missing or bad folder, a model of another method, or an uncalibrated
    /// model.
    pub fn load(choice: DetectorChoice, dir: Option<&Path>) -> anyhow::Result<Self> {
        let Some(want) = choice.method() else {
            return Ok(Self {
                choice,
                origin: "no detector".into(),
                artifact: None,
            });
        };
        let (artifact, origin) = match dir {
            Some(d) => (
                ModelArtifact::load(d)
                    .with_context(|| format!("loading the model folder {}", d.display()))
                    .map_err(usage)?,
                d.display().to_string(),
            ),
            None => (
                load_shipped(choice)?.context("no shipped model")?,
                format!("the shipped arx-{} model", choice.name()),
            ),
        };
        if artifact.config.method != want {
            return Err(usage(anyhow::anyhow!(
                "{origin}: config.json field `method` is `{}`, but --detector {} needs a `{}` \
                 model",
                artifact.config.method.name(),
                choice.name(),
                want.name()
            )));
        }
        if artifact.config.calibration.is_none() {
            return Err(usage(anyhow::anyhow!(
                "{origin}: the model has no threshold yet (config.json `calibration` is null); \
                 run `copre calibrate --model DIR` first"
            )));
        }
        Ok(Self {
            choice,
            origin,
            artifact: Some(artifact),
        })
    }

    /// The choice.
    pub fn choice(&self) -> DetectorChoice {
        self.choice
    }

    /// Where the model came from, in words.
    pub fn origin(&self) -> &str {
        &self.origin
    }

    /// A fresh detector for one episode on an arm with `chain` sampled every `period_secs`
    /// (`None` for no detector).
    ///
    /// # Errors
    /// A usage error when the model's joints are not the arm's (named first: another arm's
    /// model), or its rate is another.
    pub fn detector(
        &self,
        chain: &Chain,
        period_secs: f64,
    ) -> anyhow::Result<Option<StreamingDetector>> {
        self.artifact
            .as_ref()
            .map(|a| {
                // Another arm's model first: its rate would otherwise be the complaint.
                if a.config.joint_names != chain.joint_names() {
                    return Err(usage(anyhow::anyhow!(
                        "the model of {} is for the arm `{}` (joints {}), not this one (joints \
                         {}); give a model trained on this arm's logs",
                        self.origin,
                        a.config.robot,
                        a.config.joint_names.join(", "),
                        chain.joint_names().join(", ")
                    )));
                }
                a.check_rate(Path::new(&self.origin), period_secs)
                    .map_err(usage)?;
                StreamingDetector::new(a.clone(), chain.clone())
                    .with_context(|| format!("the model of {}", self.origin))
                    .map_err(usage)
            })
            .transpose()
    }
}

/// Loads one model per detector in `choices`, from `--model`'s folders or the shipped ones.
///
/// # Errors
/// As [`parse_model_flags`] and [`LoadedModel::load`]; a folder named for a detector not in
/// `choices`.
pub fn load_models(
    choices: &[DetectorChoice],
    model_flags: &[String],
) -> anyhow::Result<Vec<LoadedModel>> {
    let dirs = parse_model_flags(model_flags, choices)?;
    if let Some(extra) = dirs.keys().find(|c| !choices.contains(c)) {
        return Err(usage(anyhow::anyhow!(
            "--model names a {} model, but --detector does not run it",
            extra.name()
        )));
    }
    choices
        .iter()
        .map(|&c| LoadedModel::load(c, dirs.get(&c).map(PathBuf::as_path)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn model_flags_name_folders_per_detector() {
        use DetectorChoice::*;
        let one = parse_model_flags(&["m".into()], &[Copre]).unwrap();
        assert_eq!(one.get(&Copre), Some(&PathBuf::from("m")));
        let two =
            parse_model_flags(&["copre=a".into(), "next=b".into()], &[Copre, Next, None]).unwrap();
        assert_eq!(two.get(&Next), Some(&PathBuf::from("b")));
        for bad in [
            vec!["m".to_string()],
            vec!["gru=a".to_string()],
            vec!["copre=".to_string()],
            vec!["copre=a".to_string(), "copre=b".to_string()],
            vec!["none=a".to_string()],
        ] {
            assert!(parse_model_flags(&bad, &[Copre, Next]).is_err(), "{bad:?}");
        }
    }

    #[test]
    fn the_shipped_models_are_compiled_in_and_calibrated() {
        for c in [
            DetectorChoice::Copre,
            DetectorChoice::Next,
            DetectorChoice::Dynamics,
        ] {
            let m = LoadedModel::load(c, None).unwrap();
            assert_eq!(m.choice(), c);
            assert!(m.origin().contains("shipped"));
        }
    }
}
