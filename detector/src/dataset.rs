//! Recordings as detector data: runs with their timing faults, and the manifest that gives each
//! file a role (train, validation, calibration, held out).
//!
//! A manifest is a `manifest.json` next to the recordings:
//! `{"files":[{"path":"run_000.mcap","role":"train","kind":"pushing"}, …]}` — `path` relative
//! to the manifest's folder, `role` one of [`Role`], `kind` the motion set (optional; calibration
//! under an FA_t budget is per kind). Without a manifest, files are split by file
//! ([`split_by_file`]).

use std::collections::HashMap;
use std::path::{Component, Path, PathBuf};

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

impl Role {
    /// The name a manifest gives the role (`train`, `heldout_task`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Role::Train => "train",
            Role::Validation => "validation",
            Role::Calibration => "calibration",
            Role::HeldoutTask => "heldout_task",
            Role::HeldoutBroad => "heldout_broad",
            Role::Crossfit => "crossfit",
            Role::Contact => "contact",
        }
    }
}

/// One entry of a manifest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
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
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// The recordings.
    pub files: Vec<ManifestEntry>,
}

/// The `format` of the manifests `copre sim record` writes (`copre_sim::protocol`): they carry
/// many more fields per run, of which a data manifest reads `file`, `role` and `kind`.
pub const SIM_PROTOCOL_FORMAT: &str = "copre-sim-protocol";

/// The part of a manifest that says which format it is.
#[derive(Deserialize)]
struct FormatProbe {
    #[serde(default)]
    format: Option<String>,
}

/// A simulator protocol manifest, read leniently: its other fields are the simulator's.
#[derive(Deserialize)]
struct SimProtocolManifest {
    files: Vec<SimProtocolEntry>,
}

#[derive(Deserialize)]
struct SimProtocolEntry {
    file: PathBuf,
    role: Role,
    kind: Option<String>,
}

impl Manifest {
    /// Reads `manifest.json`; entry paths are made relative to its folder.
    ///
    /// A user's manifest has exactly the keys of [`Manifest`] and [`ManifestEntry`]; one that
    /// `copre sim record` wrote (`"format": "copre-sim-protocol"`) may carry the simulator's
    /// other fields.
    ///
    /// # Errors
    /// [`Error::Io`] if it cannot be read (or is not UTF-8), [`Error::Robot`] if it is larger
    /// than copre reads ([`copre_robot::input`]), [`Error::Data`] naming the line and column if
    /// it does not parse or has a key it does not know, and naming the entry (`files[i]`) and
    /// its path for an entry that is not a plain relative path inside the manifest's folder
    /// (absolute, or with `..`, or empty), or that names a recording an earlier entry names
    /// (a recording has one role).
    pub fn read(path: &Path) -> Result<Self> {
        let text =
            copre_robot::input::read_text(path, "data manifest").map_err(Error::from_read)?;
        let bad = |e: serde_json::Error| Error::Data {
            path: path.to_path_buf(),
            message: format!("not a data manifest: {e}"),
        };
        if !text.trim_start().starts_with('{') {
            return Err(Error::Data {
                path: path.to_path_buf(),
                message: "not a data manifest: expected a JSON object, `{\"files\": [{\"path\": \
                          …, \"role\": …}, …]}`"
                    .to_owned(),
            });
        }
        let is_sim = serde_json::from_str::<FormatProbe>(&text)
            .is_ok_and(|p| p.format.as_deref() == Some(SIM_PROTOCOL_FORMAT));
        let mut m = if is_sim {
            let sim: SimProtocolManifest = serde_json::from_str(&text).map_err(bad)?;
            Manifest {
                files: sim
                    .files
                    .into_iter()
                    .map(|f| ManifestEntry {
                        path: f.file,
                        role: f.role,
                        kind: f.kind,
                    })
                    .collect(),
            }
        } else {
            serde_json::from_str::<Manifest>(&text).map_err(bad)?
        };
        m.check_entries(path)?;
        let dir = path.parent().unwrap_or(Path::new("."));
        for f in &mut m.files {
            f.path = dir.join(&f.path);
        }
        Ok(m)
    }

    /// Checks that every entry is a relative path inside the manifest's folder and that no
    /// recording is named twice (before the paths are joined to the folder).
    fn check_entries(&self, manifest: &Path) -> Result<()> {
        let err = |message: String| Error::Data {
            path: manifest.to_path_buf(),
            message,
        };
        let dir = manifest.parent().unwrap_or(Path::new("."));
        let mut seen: HashMap<String, (usize, Role)> = HashMap::new();
        for (i, f) in self.files.iter().enumerate() {
            let shown = f.path.display();
            let mut plain = PathBuf::new();
            for c in f.path.components() {
                match c {
                    Component::Normal(part) => plain.push(part),
                    Component::CurDir => {}
                    Component::ParentDir | Component::RootDir | Component::Prefix(_) => {
                        return Err(err(format!(
                            "files[{i}] (`{shown}`): the path leaves the manifest's folder; \
                             expected a path relative to {}, inside it, without `..`",
                            dir.display()
                        )));
                    }
                }
            }
            if plain.as_os_str().is_empty() {
                return Err(err(format!(
                    "files[{i}] (`{shown}`): expected the path of a recording in {}",
                    dir.display()
                )));
            }
            // A link may not lead out of the folder either.
            let resolved = std::fs::canonicalize(dir.join(&plain)).ok();
            if let (Some(r), Ok(d)) = (&resolved, std::fs::canonicalize(dir))
                && !r.starts_with(&d)
            {
                return Err(err(format!(
                    "files[{i}] (`{shown}`) is a link to {}, outside the manifest's folder; \
                     expected a recording inside {}",
                    r.display(),
                    dir.display()
                )));
            }
            // The same file under another spelling (a symbolic or hard link) counts as the
            // same recording.
            let key = file_identity(&dir.join(&plain))
                .unwrap_or_else(|| resolved.unwrap_or(plain).display().to_string());
            if let Some(&(j, role)) = seen.get(&key) {
                let roles = if role == f.role {
                    format!("both as {}", role.name())
                } else {
                    format!("as {} and as {}", role.name(), f.role.name())
                };
                return Err(err(format!(
                    "files[{i}] (`{shown}`) names the recording files[{j}] names, {roles}; \
                     expected each recording once, with one role"
                )));
            }
            seen.insert(key, (i, f.role));
        }
        Ok(())
    }
}

/// A file's identity on its file system (device and inode on Unix: hard links share it).
fn file_identity(path: &Path) -> Option<String> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt as _;
        let m = std::fs::metadata(path).ok()?;
        Some(format!("dev {} inode {}", m.dev(), m.ino()))
    }
    #[cfg(not(unix))]
    {
        let _ = path;
        None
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
        let (meta, stamps) = (rec.meta.sample_period_secs, t.median_period_secs);
        if stamps > 0.0 && ((stamps / meta) - 1.0).abs() > crate::rate::RATE_TOLERANCE {
            return Err(Error::Data {
                path: path.to_path_buf(),
                message: format!(
                    "its metadata says a sample every {:.3} ms ({:.2} Hz), but its stamps are a \
                     median {:.3} ms apart ({:.2} Hz); windows and rate checks go by the \
                     metadata, so the two must agree: re-import or re-record it",
                    meta * 1e3,
                    1.0 / meta,
                    stamps * 1e3,
                    1.0 / stamps
                ),
            });
        }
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
                "{}: {} timing fault(s) (gap, duplicate or reversed time) at sample(s) {}{}; \
                 no window crosses them",
                self.path.display(),
                self.bad_intervals.len(),
                self.bad_intervals[..self.bad_intervals.len().min(8)]
                    .iter()
                    .map(usize::to_string)
                    .collect::<Vec<_>>()
                    .join(", "),
                if self.bad_intervals.len() > 8 {
                    ", …"
                } else {
                    ""
                }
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
/// [`Error::Io`] for an unreadable folder, [`Error::Data`] for a missing path, a bad manifest,
/// one recording given twice or two inputs with the same bytes (a copy).
pub fn resolve_inputs(inputs: &[PathBuf]) -> Result<Vec<ResolvedFile>> {
    let mut out = Vec::new();
    for input in inputs {
        if input.is_dir() {
            let manifest = input.join(MANIFEST_FILE);
            if manifest.is_file() {
                push_manifest(&manifest, &mut out)?;
                continue;
            }
            if manifest.exists() {
                // Reading every .mcap instead would train on contact trials the manifest
                // was meant to keep apart.
                return Err(Error::Data {
                    path: manifest,
                    message: format!(
                        "is not a file; expected the folder's {MANIFEST_FILE} to be a data \
                         manifest (or no {MANIFEST_FILE} at all, to use every .mcap)"
                    ),
                });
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
    // One recording given twice (by two manifests, or a manifest and by itself) would be
    // trained on twice, or trained and validated on.
    let mut seen: HashMap<PathBuf, usize> = HashMap::new();
    for (i, (path, _, _)) in out.iter().enumerate() {
        let key = std::fs::canonicalize(path).unwrap_or_else(|_| path.clone());
        if let Some(&j) = seen.get(&key) {
            let roles = match (out[j].1, out[i].1) {
                (None, None) => String::new(),
                (a, b) => {
                    let role = |r: Option<Role>| r.map_or("no role", Role::name);
                    format!(" (as {} and as {})", role(a), role(b))
                }
            };
            return Err(Error::Data {
                path: path.clone(),
                message: format!("given twice by the inputs{roles}; expected each recording once"),
            });
        }
        seen.insert(key, i);
    }
    refuse_copies(&out)?;
    Ok(out)
}

/// Refuses two inputs with the same bytes under different names (a copy, not a link): it
/// would be trained on twice, or trained and validated on. Only files of equal size are read
/// and hashed; empty files are left to the recording reader.
fn refuse_copies(files: &[ResolvedFile]) -> Result<()> {
    use sha2::{Digest as _, Sha256};
    let mut by_size: HashMap<u64, Vec<usize>> = HashMap::new();
    for (i, (path, _, _)) in files.iter().enumerate() {
        if let Ok(m) = std::fs::metadata(path)
            && m.is_file()
            && m.len() > 0
        {
            by_size.entry(m.len()).or_default().push(i);
        }
    }
    let mut groups: Vec<Vec<usize>> = by_size.into_values().filter(|g| g.len() > 1).collect();
    groups.sort();
    for group in groups {
        let mut seen: HashMap<Vec<u8>, usize> = HashMap::new();
        for i in group {
            let path = &files[i].0;
            let bytes = copre_robot::input::read_bounded(
                path,
                copre_robot::input::MAX_RECORDING_BYTES,
                "recording",
            )
            .map_err(Error::from_read)?;
            let digest = Sha256::digest(&bytes).to_vec();
            if let Some(&j) = seen.get(&digest) {
                let roles = match (files[j].1, files[i].1) {
                    (None, None) => String::new(),
                    (a, b) => {
                        let role = |r: Option<Role>| r.map_or("no role", Role::name);
                        format!("; as {} and as {}", role(a), role(b))
                    }
                };
                return Err(Error::Data {
                    path: path.clone(),
                    message: format!(
                        "has the same bytes as {} (a copy{roles}); expected each recording once",
                        files[j].0.display(),
                    ),
                });
            }
            seen.insert(digest, i);
        }
    }
    Ok(())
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
    fn simulator_manifests_keep_their_extra_fields_and_user_manifests_have_none() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(MANIFEST_FILE);
        let sim = r#"{"format":"copre-sim-protocol","version":1,"robot":"arx",
            "files":[{"file":"a.mcap","role":"train","kind":"broad","speed_m_s":null,
                      "duration_secs":1.5}]}"#;
        std::fs::write(&path, sim).unwrap();
        let m = Manifest::read(&path).unwrap();
        assert_eq!(m.files[0].path, dir.path().join("a.mcap"));
        assert_eq!(m.files[0].kind.as_deref(), Some("broad"));
        let user = r#"{"files":[{"path":"a.mcap","role":"train","duration_secs":1.5}]}"#;
        std::fs::write(&path, user).unwrap();
        let e = Manifest::read(&path).unwrap_err().to_string();
        assert!(e.contains("unknown field `duration_secs`"), "{e}");
    }

    #[test]
    fn entries_stay_inside_the_folder_and_name_each_recording_once() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(MANIFEST_FILE);
        for (files, want) in [
            (
                r#"[{"path":"../a.mcap","role":"train"}]"#,
                "files[0] (`../a.mcap`): the path leaves",
            ),
            (
                r#"[{"path":"","role":"train"}]"#,
                "files[0] (``): expected the path of a recording",
            ),
            (
                r#"[{"path":"a.mcap","role":"train"},{"path":"./a.mcap","role":"contact"}]"#,
                "files[1] (`./a.mcap`) names the recording files[0] names, as train and as contact",
            ),
        ] {
            std::fs::write(&path, format!(r#"{{"files":{files}}}"#)).unwrap();
            let e = Manifest::read(&path).unwrap_err().to_string();
            assert!(e.contains(want) && e.contains(MANIFEST_FILE), "{e}");
        }
        std::fs::write(
            &path,
            r#"{"files":[{"path":"sub/./a.mcap","role":"train"}]}"#,
        )
        .unwrap();
        let m = Manifest::read(&path).unwrap();
        assert_eq!(m.files[0].path, dir.path().join("sub/./a.mcap"));
        // The second hostile run: a hard link of a training file as validation, and a symbolic
        // link that leads out of the folder.
        #[cfg(unix)]
        {
            std::fs::write(dir.path().join("t.mcap"), "x").unwrap();
            std::fs::hard_link(dir.path().join("t.mcap"), dir.path().join("v.mcap")).unwrap();
            std::fs::write(
                &path,
                r#"{"files":[{"path":"t.mcap","role":"train"},{"path":"v.mcap","role":"validation"}]}"#,
            )
            .unwrap();
            let e = Manifest::read(&path).unwrap_err().to_string();
            assert!(e.contains("names the recording files[0] names"), "{e}");
            let outside = tempfile::tempdir().unwrap();
            std::fs::write(outside.path().join("o.mcap"), "x").unwrap();
            std::os::unix::fs::symlink(outside.path().join("o.mcap"), dir.path().join("in.mcap"))
                .unwrap();
            std::fs::write(&path, r#"{"files":[{"path":"in.mcap","role":"train"}]}"#).unwrap();
            let e = Manifest::read(&path).unwrap_err().to_string();
            assert!(e.contains("outside the manifest's folder"), "{e}");
        }
    }

    #[test]
    fn one_recording_given_twice_by_the_inputs_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let run = dir.path().join("a.mcap");
        std::fs::write(&run, b"").unwrap();
        std::fs::write(
            dir.path().join("m.json"),
            r#"{"files":[{"path":"a.mcap","role":"validation"}]}"#,
        )
        .unwrap();
        let e = resolve_inputs(&[run.clone(), dir.path().join("m.json")])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("a.mcap")
                && e.contains("given twice by the inputs (as no role and as validation)"),
            "{e}"
        );
    }

    #[test]
    fn a_copy_under_another_name_is_refused_and_equal_sizes_alone_are_not() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("a.mcap"), b"one recording").unwrap();
        std::fs::write(dir.path().join("b.mcap"), b"one recording").unwrap();
        std::fs::write(dir.path().join("c.mcap"), b"two recording").unwrap();
        let m = dir.path().join("m.json");
        std::fs::write(
            &m,
            r#"{"files":[{"path":"a.mcap","role":"train"},{"path":"c.mcap","role":"train"},
                {"path":"b.mcap","role":"validation"}]}"#,
        )
        .unwrap();
        let e = resolve_inputs(std::slice::from_ref(&m))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("b.mcap")
                && e.contains("a.mcap")
                && e.contains("same bytes")
                && e.contains("as train and as validation"),
            "{e}"
        );
        std::fs::write(
            &m,
            r#"{"files":[{"path":"a.mcap","role":"train"},{"path":"c.mcap","role":"train"}]}"#,
        )
        .unwrap();
        assert_eq!(resolve_inputs(&[m]).unwrap().len(), 2);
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
