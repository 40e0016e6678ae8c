//! Recordings as detector data: runs with their timing faults, and the manifest that gives each
//! file a role (train, validation, calibration, held out).
//!
//! A manifest is a `manifest.json` next to the recordings:
//! `{"files":[{"path":"run_000.mcap","role":"train","kind":"pushing"}, …]}` — `path` relative
//! to the manifest's folder, `role` one of [`Role`], `kind` the motion set (optional; calibration
//! under an FA_t budget is per kind). Without a manifest, files are split by file
//! ([`split_by_file`]).

use std::path::{Path, PathBuf};

use copre_robot::Sample;
use copre_robot::recording::{CommandSource, RecordingMeta, read_recording};
use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// The name of the manifest file in a data folder.
pub const MANIFEST_FILE: &str = "manifest.json";

/// What a recording is used for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// Trains the predictor (and gives the residual statistics).
    Train,
    /// Selects the checkpoint (early stopping).
    Validation,
    /// Sets the threshold γ.
    Calibration,
    /// Held-out contact-free runs of the training task.
    HeldoutTask,
    /// Held-out contact-free runs of broad motions.
    HeldoutBroad,
    /// Contact-free runs the G1 protocol calibrates on by cross-fitting (the benchmark splits
    /// them into folds); `copre train` leaves them out.
    Crossfit,
    /// Runs with contact (evaluation only).
    Contact,
}

/// One entry of a manifest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ManifestEntry {
    /// The recording, relative to the manifest's folder (`file` in the manifests that
    /// `copre sim record` writes).
    #[serde(alias = "file")]
    pub path: PathBuf,
    /// What it is used for.
    pub role: Role,
    /// The motion set it belongs to.
    #[serde(default)]
    pub kind: Option<String>,
}

/// A data manifest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// The recordings.
    pub files: Vec<ManifestEntry>,
}

impl Manifest {
    /// Reads `manifest.json`; entry paths are made relative to its folder.
    ///
    /// # Errors
    /// [`Error::Io`] if it cannot be read, [`Error::Data`] naming the line and column if it
    /// does not parse.
    pub fn read(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let mut m: Manifest = serde_json::from_str(&text).map_err(|e| Error::Data {
            path: path.to_path_buf(),
            message: format!("not a data manifest: {e}"),
        })?;
        let dir = path.parent().unwrap_or(Path::new("."));
        for f in &mut m.files {
            f.path = dir.join(&f.path);
        }
        Ok(m)
    }
}

/// One recording's samples, ready for windowing.
#[derive(Clone, Debug)]
pub struct RunData {
    /// The file.
    pub path: PathBuf,
    /// The motion set (manifest kind), if known.
    pub kind: Option<String>,
    /// The recording's metadata.
    pub meta: RecordingMeta,
    /// The URDF the recording carries.
    pub urdf_text: Option<String>,
    /// The samples in file order.
    pub samples: Vec<Sample>,
    /// Indices `i` where the interval from sample `i − 1` to `i` is a gap, a duplicate time or
    /// goes back in time; no window crosses one.
    pub bad_intervals: Vec<usize>,
}

impl RunData {
    /// Reads a recording.
    ///
    /// # Errors
    /// The robot crate's error naming the file, or [`Error::Data`] for a recording without
    /// commands (a state-only import cannot train or drive a predictor).
    pub fn read(path: &Path, kind: Option<String>) -> Result<Self> {
        let rec = read_recording(path)?;
        if rec.command_source == CommandSource::Absent {
            return Err(Error::Data {
                path: path.to_path_buf(),
                message: "the recording has no /joint_commands; the detector needs commands"
                    .to_owned(),
            });
        }
        let t = &rec.timing;
        let mut bad: Vec<usize> = t.gaps.iter().map(|(i, _)| *i).collect();
        bad.extend(&t.duplicates);
        bad.extend(&t.non_monotonic);
        bad.sort_unstable();
        bad.dedup();
        Ok(Self {
            path: path.to_path_buf(),
            kind,
            meta: rec.meta,
            urdf_text: rec.urdf_text,
            samples: rec.samples,
            bad_intervals: bad,
        })
    }

    /// A one-line report of the timing faults, or `None` when the timing is clean.
    pub fn timing_note(&self) -> Option<String> {
        (!self.bad_intervals.is_empty()).then(|| {
            format!(
                "{}: {} timing fault(s) (gap, duplicate or reversed time) at sample(s) {:?}; \
                 no window crosses them",
                self.path.display(),
                self.bad_intervals.len(),
                &self.bad_intervals[..self.bad_intervals.len().min(8)]
            )
        })
    }
}

/// A recording with its manifest role and motion set, if a manifest names it.
pub type ResolvedFile = (PathBuf, Option<Role>, Option<String>);

/// The recordings named by `inputs`: each a folder (its `manifest.json`, or else every `.mcap`
/// in it, sorted by name), a manifest file, or a recording. Returns `(path, role, kind)` with
/// `role` `None` for files no manifest names.
///
/// # Errors
/// [`Error::Io`] for an unreadable folder, [`Error::Data`] for a missing path or a bad manifest.
pub fn resolve_inputs(inputs: &[PathBuf]) -> Result<Vec<ResolvedFile>> {
    let mut out = Vec::new();
    for input in inputs {
        if input.is_dir() {
            let manifest = input.join(MANIFEST_FILE);
            if manifest.is_file() {
                push_manifest(&manifest, &mut out)?;
                continue;
            }
            let mut files: Vec<PathBuf> = std::fs::read_dir(input)
                .map_err(|source| Error::Io {
                    path: input.clone(),
                    source,
                })?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
                .collect();
            files.sort();
            if files.is_empty() {
                return Err(Error::Data {
                    path: input.clone(),
                    message: format!("no {MANIFEST_FILE} and no .mcap recordings in the folder"),
                });
            }
            out.extend(files.into_iter().map(|p| (p, None, None)));
        } else if input.extension().is_some_and(|x| x == "json") {
            push_manifest(input, &mut out)?;
        } else if input.is_file() {
            out.push((input.clone(), None, None));
        } else {
            return Err(Error::Data {
                path: input.clone(),
                message: "no such file or folder".to_owned(),
            });
        }
    }
    Ok(out)
}

fn push_manifest(path: &Path, out: &mut Vec<ResolvedFile>) -> Result<()> {
    let m = Manifest::read(path)?;
    out.extend(m.files.into_iter().map(|f| (f.path, Some(f.role), f.kind)));
    Ok(())
}

/// Splits files without roles into training and validation by file: with n ≥ 2 files the last
/// ⌈n/5⌉ validate (at least one), the rest train; a single file trains and validates.
pub fn split_by_file(files: &[PathBuf]) -> (Vec<PathBuf>, Vec<PathBuf>) {
    let n = files.len();
    if n < 2 {
        return (files.to_vec(), files.to_vec());
    }
    let val = n.div_ceil(5).max(1);
    (files[..n - val].to_vec(), files[n - val..].to_vec())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn manifests_parse_and_resolve_relative_paths() {
        let dir = tempfile::tempdir().unwrap();
        let text = r#"{"files":[{"path":"a.mcap","role":"train","kind":"push"},
                                 {"path":"b.mcap","role":"heldout_broad"}]}"#;
        std::fs::write(dir.path().join(MANIFEST_FILE), text).unwrap();
        let files = resolve_inputs(&[dir.path().to_path_buf()]).unwrap();
        assert_eq!(files.len(), 2);
        assert_eq!(files[0].0, dir.path().join("a.mcap"));
        assert_eq!(files[0].1, Some(Role::Train));
        assert_eq!(files[0].2.as_deref(), Some("push"));
        assert_eq!(files[1].1, Some(Role::HeldoutBroad));
        std::fs::write(dir.path().join(MANIFEST_FILE), r#"{"files":[{"path":1}]}"#).unwrap();
        let e = resolve_inputs(&[dir.path().to_path_buf()]).unwrap_err();
        assert!(e.to_string().contains("manifest.json"), "{e}");
    }

    #[test]
    fn files_split_by_file() {
        let f: Vec<PathBuf> = (0..7).map(|i| PathBuf::from(format!("{i}.mcap"))).collect();
        let (t, v) = split_by_file(&f);
        assert_eq!((t.len(), v.len()), (5, 2));
        assert_eq!(v[1], f[6]);
        let (t, v) = split_by_file(&f[..1]);
        assert_eq!((t.len(), v.len()), (1, 1));
    }
}
