//! The paper's data protocol (§Implementation details, §Calibration protocols): which runs
//! `copre sim record` simulates, the role of each, and the `manifest.json` that names them.
//!
//! # Runs (`paper` profile)
//! One robot instance (`--seed`) is recorded throughout; every run has its own seed (noise,
//! loop jitter, thermal state, sway, broad waypoints) derived from it and the run's index.
//! Task-matched runs repeat the pushing path at 0.02, 0.04 and 0.06 m/s without a stack; broad
//! runs last 120 s, except the ARX's two broad training runs, which last
//! [`ARX_TRAIN_BROAD_SECS`]; contact trials push each of the five stacks at each speed three
//! times.
//!
//! | robot | role | task-matched | broad | contact |
//! |---|---|---|---|---|
//! | ARX | `train` | 18 (6 per speed) | 2 | |
//! | ARX | `validation` | 6 | 1 | |
//! | ARX | `calibration` | 9 | 1 | |
//! | ARX | `heldout_task` / `heldout_broad` | 9 | 2 | |
//! | ARX | `contact` | | | 45 |
//! | G1 | `train` | 24 | 2 | |
//! | G1 | `validation` | 9 | | |
//! | G1 | `crossfit` | 12 (4 per speed) | 4 | |
//! | G1 | `contact` | | | 45 |
//!
//! G1 cross-fitting (three folds): fold k calibrates on the crossfit task-matched runs of repeats
//! ≠ k (nine: three per speed) and the broad runs ≠ k (three), and holds out the task-matched runs
//! of repeat k (three) and broad run k (one) for false alarms; its contact trials are those of
//! repeat k (fifteen: 5 stacks × 3 speeds). Repeat 3 of the task-matched runs and broad run 3 are
//! never held out. Each entry carries `heldout_fold` (crossfit runs) or `fold` (contact trials),
//! and the manifest lists the folds.
//!
//! # `quick` profile (for CI)
//! One repeat per role and speed, broad runs of 15 s, and five contact trials (each stack once at
//! 0.04 m/s); the G1's cross-fitting keeps three folds with one task-matched run (0.04 m/s) and
//! one broad run held out each.
//!
//! # Output
//! Each run is an MCAP file written atomically (see `trial`); `manifest.json` is written last,
//! to a temporary file renamed into place, and an existing one is removed first, so a folder
//! with a manifest always holds every file it lists, complete.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use copre_robot::recording::{RecordingMeta, RecordingWriter};
use serde::{Deserialize, Serialize};

use crate::realism::Realism;
use crate::rng::derive_seed;
use crate::trial::{TrialKind, TrialReport, TrialSpec, run_trial};
use crate::workcell::PUSH_SPEEDS_M_S;
use crate::{BookStack, Error, Result, RobotKind, SceneConfig, paper_stacks};

/// Name of the manifest in a protocol folder.
pub const MANIFEST_FILE: &str = "manifest.json";
/// The manifest's `format`.
pub const MANIFEST_FORMAT: &str = "copre-sim-protocol";
/// The manifest's `version`.
pub const MANIFEST_VERSION: u32 = 1;

/// How much of the protocol to record.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Profile {
    /// The paper's protocol.
    Paper,
    /// A small version for CI (see the module docs).
    Quick,
}

impl Profile {
    /// `paper` or `quick`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Paper => "paper",
            Self::Quick => "quick",
        }
    }
}

/// The role of a run in the protocol.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// Fits the predictors and residual statistics.
    Train,
    /// Selects checkpoints.
    Validation,
    /// Sets the ARX threshold.
    Calibration,
    /// ARX held-out task-matched runs (false alarms).
    HeldoutTask,
    /// ARX held-out broad runs (false alarms).
    HeldoutBroad,
    /// G1 runs cross-fitted over three folds.
    Crossfit,
    /// Contact trials (evaluation only).
    Contact,
}

/// What a run does.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RunKind {
    /// The pushing path without an object.
    TaskMatched,
    /// Broad contact-free motion.
    Broad,
    /// Pushing a stack.
    Contact,
}

/// One run planned for a protocol.
#[derive(Clone, Debug, PartialEq)]
pub struct PlannedRun {
    /// File name in the output folder.
    pub file: String,
    /// Role.
    pub role: Role,
    /// Kind.
    pub kind: RunKind,
    /// Push speed, m/s (task-matched and contact).
    pub speed_m_s: Option<f64>,
    /// Index of the stack in [`paper_stacks`] (contact).
    pub stack: Option<usize>,
    /// Repeat index within its role, kind, speed and stack.
    pub repeat: usize,
    /// Length of a broad run, s.
    pub broad_secs: Option<f64>,
    /// G1 crossfit: the fold that holds this run out (`None`: calibration in every fold).
    pub heldout_fold: Option<usize>,
    /// G1 contact: the fold that evaluates this trial.
    pub fold: Option<usize>,
    /// The run's seed.
    pub run_seed: u64,
}

/// One file of a recorded protocol, as the manifest lists it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ManifestEntry {
    /// File name in the folder.
    pub file: String,
    /// Role.
    pub role: Role,
    /// Kind.
    pub kind: RunKind,
    /// Push speed, m/s.
    pub speed_m_s: Option<f64>,
    /// Stack name (contact).
    pub stack: Option<String>,
    /// Stack mass, kg (contact).
    pub stack_mass_kg: Option<f64>,
    /// The stack's reference sliding resistance, N (contact).
    pub f_ref_n: Option<f64>,
    /// Repeat index.
    pub repeat: usize,
    /// G1 crossfit: the fold holding this run out.
    pub heldout_fold: Option<usize>,
    /// G1 contact: the fold evaluating this trial.
    pub fold: Option<usize>,
    /// The run's seed.
    pub run_seed: u64,
    /// Simulated length, s.
    pub duration_secs: f64,
    /// Samples recorded.
    pub samples: usize,
    /// Commanded push start and end, s (task-matched and contact).
    pub push_window_secs: Option<(f64, f64)>,
    /// Geometric contact reference, s (contact).
    pub t_ref_secs: Option<f64>,
    /// First engine contact, s (contact).
    pub contact_onset_secs: Option<f64>,
    /// Mean engine push force in the steady push, N (contact).
    pub steady_push_force_n: Option<f64>,
    /// Smallest height of the end effector and links above the table, m.
    pub min_table_clearance_m: f64,
    /// Plant steps with any engine contact.
    pub contact_steps: u64,
    /// A payload in the gripper that the models do not know about, kg (absent: none; the
    /// protocol never sets it, the benchmark's payload-change trials do).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub payload_kg: Option<f64>,
    /// Link-contact trials (the benchmark's, beyond the protocol): the link other than the end
    /// effector that pressed hardest on the box (absent: the end effector's contact).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub contact_link: Option<String>,
    /// Runs of a later session (the benchmark's, beyond the protocol): how long the arm had
    /// been working since the calibration session when the run started, s
    /// ([`crate::session`]; absent: a run of the calibration session).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub session_after_secs: Option<f64>,
}

/// A stack as the manifest describes it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StackInfo {
    /// Name.
    pub name: String,
    /// Mass, kg.
    pub mass_kg: f64,
    /// Reference sliding resistance, N.
    pub f_ref_n: f64,
    /// Height, m.
    pub height_m: f64,
    /// Footprint, m.
    pub footprint_m: [f64; 2],
}

/// One G1 cross-fitting fold.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Fold {
    /// Fold index.
    pub fold: usize,
    /// Task-matched calibration files.
    pub calibration_task: Vec<String>,
    /// Broad calibration files.
    pub calibration_broad: Vec<String>,
    /// Held-out task-matched files.
    pub heldout_task: Vec<String>,
    /// Held-out broad files.
    pub heldout_broad: Vec<String>,
    /// Contact trials evaluated in this fold.
    pub contact: Vec<String>,
}

/// `manifest.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// [`MANIFEST_FORMAT`].
    pub format: String,
    /// [`MANIFEST_VERSION`].
    pub version: u32,
    /// `arx` or `g1`.
    pub robot: String,
    /// The recordings' robot name (the nominal URDF's).
    pub robot_model: String,
    /// The robot instance seed.
    pub seed: u64,
    /// `paper` or `quick`.
    pub profile: String,
    /// What wrote it.
    pub producer: String,
    /// Nominal sample period, s.
    pub sample_period_secs: f64,
    /// Joint names.
    pub joint_names: Vec<String>,
    /// The stacks.
    pub stacks: Vec<StackInfo>,
    /// Every file, in recording order.
    pub files: Vec<ManifestEntry>,
    /// G1 cross-fitting folds (empty for the ARX).
    pub folds: Vec<Fold>,
    /// The realism settings of the recording (absent in manifests written before they were
    /// recorded: [`Realism::LEGACY`]; see [`Manifest::realism`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub realism: Option<Realism>,
}

impl Manifest {
    /// The realism settings the files were recorded with.
    pub fn realism(&self) -> Realism {
        self.realism.unwrap_or(Realism::LEGACY)
    }

    /// Reads `dir/manifest.json`.
    ///
    /// # Errors
    /// [`Error::Robot`] if it cannot be read or is larger than a text file copre reads
    /// ([`copre_robot::input`]), [`Error::Protocol`] if it is not a manifest of this format and
    /// version.
    pub fn read(dir: &Path) -> Result<Self> {
        let path = dir.join(MANIFEST_FILE);
        let text = copre_robot::input::read_text(&path, "protocol manifest")?;
        let m: Manifest = serde_json::from_str(&text).map_err(|e| Error::Protocol {
            path: path.clone(),
            message: format!("not a protocol manifest: {e}"),
        })?;
        if m.format != MANIFEST_FORMAT || m.version != MANIFEST_VERSION {
            return Err(Error::Protocol {
                path,
                message: format!(
                    "format {} version {}; expected {MANIFEST_FORMAT} version {MANIFEST_VERSION}",
                    m.format, m.version
                ),
            });
        }
        Ok(m)
    }
}

/// Parses a robot name (`arx`, `g1`).
pub fn robot_from_name(name: &str) -> Option<RobotKind> {
    match name {
        "arx" => Some(RobotKind::Arx),
        "g1" => Some(RobotKind::G1),
        _ => None,
    }
}

fn speed_tag(v: f64) -> String {
    format!("v{:03.0}", v * 1000.0)
}

/// Length of each of the ARX's two broad training runs in the `paper` profile, s. The paper
/// gives the number of runs (two) but not their length for the ARX (the G1's last 120 s). At
/// 120 s the simulated ARX's broad motion is too little for CoPRE to learn: with 10 % gearbox
/// loss per stage its broad threshold was 1.32 N at 120 s and 0.91 N at 480 s, and its combined
/// recall 46.7 % against 93.3 % (ARX instance 7, CoPRE seed 7, `copre benchmark --methods
/// copre,dynamics`).
pub const ARX_TRAIN_BROAD_SECS: f64 = 480.0;

/// Builds a plan run by run.
struct Planner {
    runs_seed: u64,
    broad_secs: f64,
    g1: bool,
    runs: Vec<PlannedRun>,
}

fn role_name(role: Role) -> String {
    serde_json::to_value(role)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default()
}

fn kind_name(kind: RunKind) -> String {
    serde_json::to_value(kind)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default()
}

impl Planner {
    fn push(&mut self, mut run: PlannedRun) {
        run.run_seed = derive_seed(self.runs_seed, self.runs.len() as u64 + 1);
        self.runs.push(run);
    }

    fn task(&mut self, role: Role, speed_m_s: f64, repeat: usize, heldout_fold: Option<usize>) {
        self.push(PlannedRun {
            file: format!(
                "{}_task_{}_r{repeat}.mcap",
                role_name(role),
                speed_tag(speed_m_s)
            ),
            role,
            kind: RunKind::TaskMatched,
            speed_m_s: Some(speed_m_s),
            stack: None,
            repeat,
            broad_secs: None,
            heldout_fold,
            fold: None,
            run_seed: 0,
        });
    }

    /// `repeats` task-matched runs at every speed.
    fn tasks(&mut self, role: Role, repeats: usize) {
        for r in 0..repeats {
            for v in PUSH_SPEEDS_M_S {
                self.task(role, v, r, None);
            }
        }
    }

    fn broad(&mut self, role: Role, repeat: usize, heldout_fold: Option<usize>) {
        self.push(PlannedRun {
            file: format!("{}_broad_r{repeat}.mcap", role_name(role)),
            role,
            kind: RunKind::Broad,
            speed_m_s: None,
            stack: None,
            repeat,
            broad_secs: Some(self.broad_secs),
            heldout_fold,
            fold: None,
            run_seed: 0,
        });
    }

    fn broads(&mut self, role: Role, count: usize) {
        for r in 0..count {
            self.broad(role, r, None);
        }
    }

    fn contact(&mut self, stack: usize, speed_m_s: f64, repeat: usize, fold: usize) {
        let grams = crate::PAPER_STACK_MASSES_KG
            .get(stack)
            .copied()
            .unwrap_or(0.0)
            * 1000.0;
        self.push(PlannedRun {
            file: format!(
                "contact_{grams:04.0}g_{}_r{repeat}.mcap",
                speed_tag(speed_m_s)
            ),
            role: Role::Contact,
            kind: RunKind::Contact,
            speed_m_s: Some(speed_m_s),
            stack: Some(stack),
            repeat,
            broad_secs: None,
            heldout_fold: None,
            fold: self.g1.then_some(fold),
            run_seed: 0,
        });
    }
}

/// The runs of `robot`'s protocol in `profile` for instance `seed`, in recording order.
pub fn plan(robot: RobotKind, profile: Profile, seed: u64) -> Vec<PlannedRun> {
    plan_with_runs_seed(robot, profile, seed, 0)
}

/// As [`plan`], with every run's seed (noise, jitter, broad paths) drawn afresh from
/// `runs_seed` when it is not 0: the same robot instance, new motions and noise, so the
/// recordings share no run with those of `runs_seed` 0.
pub fn plan_with_runs_seed(
    robot: RobotKind,
    profile: Profile,
    seed: u64,
    runs_seed: u64,
) -> Vec<PlannedRun> {
    let quick = profile == Profile::Quick;
    let mut p = Planner {
        runs_seed: if runs_seed == 0 {
            seed
        } else {
            derive_seed(seed, runs_seed ^ 0x7275_6e73_0000_0000)
        },
        broad_secs: if quick { 15.0 } else { 120.0 },
        g1: robot == RobotKind::G1,
        runs: Vec::new(),
    };
    match (robot, quick) {
        (RobotKind::Arx, false) => {
            p.tasks(Role::Train, 6);
            let b = p.broad_secs;
            p.broad_secs = ARX_TRAIN_BROAD_SECS;
            p.broads(Role::Train, 2);
            p.broad_secs = b;
            p.tasks(Role::Validation, 2);
            p.broads(Role::Validation, 1);
            p.tasks(Role::Calibration, 3);
            p.broads(Role::Calibration, 1);
            p.tasks(Role::HeldoutTask, 3);
            p.broads(Role::HeldoutBroad, 2);
        }
        (RobotKind::Arx, true) => {
            for role in [Role::Train, Role::Validation, Role::Calibration] {
                p.tasks(role, 1);
                p.broads(role, 1);
            }
            p.tasks(Role::HeldoutTask, 1);
            p.broads(Role::HeldoutBroad, 1);
        }
        (RobotKind::G1, false) => {
            p.tasks(Role::Train, 8);
            p.broads(Role::Train, 2);
            p.tasks(Role::Validation, 3);
            for r in 0..4 {
                for v in PUSH_SPEEDS_M_S {
                    p.task(Role::Crossfit, v, r, (r < 3).then_some(r));
                }
            }
            for r in 0..4 {
                p.broad(Role::Crossfit, r, (r < 3).then_some(r));
            }
        }
        (RobotKind::G1, true) => {
            p.tasks(Role::Train, 1);
            p.broads(Role::Train, 1);
            p.tasks(Role::Validation, 1);
            for r in 0..3 {
                p.task(Role::Crossfit, 0.04, r, Some(r));
                p.broad(Role::Crossfit, r, Some(r));
            }
        }
    }
    if quick {
        for s in 0..5 {
            p.contact(s, 0.04, 0, s % 3);
        }
    } else {
        for r in 0..3 {
            for s in 0..5 {
                for v in PUSH_SPEEDS_M_S {
                    p.contact(s, v, r, r);
                }
            }
        }
    }
    p.runs
}

/// The G1 folds of a list of entries (empty for the ARX).
pub fn folds_of(robot: RobotKind, files: &[ManifestEntry]) -> Vec<Fold> {
    if robot != RobotKind::G1 {
        return Vec::new();
    }
    (0..3)
        .map(|k| {
            let pick = |pred: &dyn Fn(&ManifestEntry) -> bool| {
                files
                    .iter()
                    .filter(|e| pred(e))
                    .map(|e| e.file.clone())
                    .collect::<Vec<_>>()
            };
            let cf = |e: &ManifestEntry, kind: RunKind| e.role == Role::Crossfit && e.kind == kind;
            Fold {
                fold: k,
                calibration_task: pick(&|e| {
                    cf(e, RunKind::TaskMatched) && e.heldout_fold != Some(k)
                }),
                calibration_broad: pick(&|e| cf(e, RunKind::Broad) && e.heldout_fold != Some(k)),
                heldout_task: pick(&|e| cf(e, RunKind::TaskMatched) && e.heldout_fold == Some(k)),
                heldout_broad: pick(&|e| cf(e, RunKind::Broad) && e.heldout_fold == Some(k)),
                contact: pick(&|e| e.role == Role::Contact && e.fold == Some(k)),
            }
        })
        .collect()
}

/// Whether `path` is a manifest this module wrote (its `format` is [`MANIFEST_FORMAT`]), not
/// a user's manifest of their own logs.
fn is_protocol_manifest(path: &Path) -> bool {
    #[derive(Deserialize)]
    struct Probe {
        format: Option<String>,
    }
    copre_robot::input::read_text(path, "protocol manifest")
        .ok()
        .and_then(|t| serde_json::from_str::<Probe>(&t).ok())
        .is_some_and(|p| p.format.as_deref() == Some(MANIFEST_FORMAT))
}

/// Files an earlier recording of the protocol (and the benchmark's extra trials beside it)
/// leaves in its folder besides its `.mcap` files.
const RECORDING_FOLDER_FILES: [&str; 2] = [MANIFEST_FILE, "extra_trials.json"];

/// Creates `dir` if needed and checks it is writable. A folder that already holds something is
/// taken only when it is an earlier recording (it has this module's manifest, and nothing but
/// `.mcap` files, the manifest and the benchmark's `extra_trials.json`): it is replaced whole,
/// its recordings removed, so that old and new files never mix.
///
/// # Errors
/// [`Error::Io`] naming the folder if it cannot be created or written; [`Error::Protocol`] for
/// a folder that holds other files, or recordings without a protocol manifest.
pub fn prepare_output_dir(dir: &Path) -> Result<()> {
    let io = |source| Error::Io {
        path: dir.to_path_buf(),
        source,
    };
    std::fs::create_dir_all(dir).map_err(io)?;
    let refuse = |message: String| Error::Protocol {
        path: dir.to_path_buf(),
        message,
    };
    copre_robot::output::check_dir_takes_files(dir).map_err(refuse)?;
    let mut old = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(io)? {
        let entry = entry.map_err(io)?;
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.starts_with('.') && name.ends_with(".partial") {
            continue; // a writer's temporary file: the writers clean these up
        }
        let is_file = entry.file_type().map_err(io)?.is_file();
        let ours = name.ends_with(".mcap") || RECORDING_FOLDER_FILES.contains(&name.as_str());
        if !(is_file && ours) {
            return Err(refuse(format!(
                "holds `{name}`, which no recording of the protocol writes; name a new or empty \
                 folder (a folder of an earlier recording is replaced whole)"
            )));
        }
        old.push(entry.path());
    }
    if !old.is_empty() && !is_protocol_manifest(&dir.join(MANIFEST_FILE)) {
        return Err(refuse(format!(
            "holds {} file(s) and no {MANIFEST_FILE} of an earlier `copre sim record`; name a \
             new or empty folder",
            old.len()
        )));
    }
    for path in old {
        std::fs::remove_file(&path).map_err(|source| Error::Io { path, source })?;
    }
    Ok(())
}

/// Settings of a recording.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordConfig {
    /// Which robot.
    pub robot: RobotKind,
    /// The robot instance.
    pub seed: u64,
    /// How much.
    pub profile: Profile,
    /// Engine settings.
    pub scene: SceneConfig,
    /// Worker threads (runs are independent; the output does not depend on this).
    pub jobs: usize,
    /// Written into each file's and the manifest's `producer`.
    pub producer: String,
    /// 0: the runs of [`plan`]; otherwise fresh runs (see [`plan_with_runs_seed`]).
    pub runs_seed: u64,
    /// The readout noise, broad-motion envelope and gearbox friction
    /// ([`Realism::for_robot`] for the defaults).
    pub realism: Realism,
}

/// `x` rounded to 1e-9 of its unit, so that the manifest's numbers read back bit for bit.
fn r9(x: f64) -> f64 {
    (x * 1e9).round() / 1e9
}

fn r9o(x: Option<f64>) -> Option<f64> {
    x.map(r9)
}

fn record_one(
    config: &RecordConfig,
    dir: &Path,
    run: &PlannedRun,
    stacks: &[BookStack],
) -> Result<ManifestEntry> {
    let robot = config.robot;
    let nominal = crate::sim_arm::nominal_chain(robot)?;
    let stack = run.stack.and_then(|i| stacks.get(i)).cloned();
    let kind = match (run.kind, &stack) {
        (RunKind::TaskMatched, _) => TrialKind::TaskMatched {
            speed_m_s: run.speed_m_s.unwrap_or(0.04),
        },
        (RunKind::Broad, _) => TrialKind::Broad {
            duration_secs: run.broad_secs.unwrap_or(120.0),
        },
        (RunKind::Contact, Some(s)) => TrialKind::Contact {
            stack: s.clone(),
            speed_m_s: run.speed_m_s.unwrap_or(0.04),
        },
        (RunKind::Contact, None) => {
            return Err(Error::Protocol {
                path: dir.join(&run.file),
                message: "a contact run without a stack".into(),
            });
        }
    };
    let mut spec = TrialSpec::new(robot, kind, config.seed, run.run_seed);
    spec.scene = config.scene.clone();
    spec.realism = config.realism;
    let period = crate::SimArmConfig::new(robot, 0, 0, Vec::new()).user_period_secs;
    let mut extra = BTreeMap::new();
    extra.insert("role".to_string(), role_name(run.role));
    extra.insert("kind".to_string(), kind_name(run.kind));
    extra.insert("run_seed".to_string(), run.run_seed.to_string());
    extra.insert("instance_seed".to_string(), config.seed.to_string());
    extra.insert("repeat".to_string(), run.repeat.to_string());
    if let Some(v) = run.speed_m_s {
        extra.insert("speed_m_s".to_string(), format!("{v}"));
    }
    if let Some(s) = &stack {
        extra.insert("stack".to_string(), s.name.clone());
        extra.insert("stack_mass_kg".to_string(), format!("{}", s.mass_kg));
        extra.insert("f_ref_n".to_string(), format!("{}", s.target_resistance_n));
    }
    let meta = RecordingMeta {
        robot: nominal.robot_name().to_string(),
        joint_names: nominal.joint_names(),
        sample_period_secs: period,
        producer: config.producer.clone(),
        extra,
    };
    let path = dir.join(&run.file);
    let mut writer = RecordingWriter::create(&path, &meta, Some(nominal.urdf_text()))?;
    let report: TrialReport = run_trial(&spec, Some(&mut writer))?;
    writer.finish()?;
    Ok(ManifestEntry {
        file: run.file.clone(),
        role: run.role,
        kind: run.kind,
        speed_m_s: run.speed_m_s,
        stack: stack.as_ref().map(|s| s.name.clone()),
        stack_mass_kg: stack.as_ref().map(|s| s.mass_kg),
        f_ref_n: stack.as_ref().map(|s| s.target_resistance_n),
        repeat: run.repeat,
        heldout_fold: run.heldout_fold,
        fold: run.fold,
        run_seed: run.run_seed,
        duration_secs: r9(report.sim_secs),
        samples: report.samples,
        push_window_secs: report.push_window_secs.map(|(a, b)| (r9(a), r9(b))),
        t_ref_secs: r9o(report.t_ref_secs),
        contact_onset_secs: r9o(report.contact_onset_secs),
        steady_push_force_n: r9o(report.steady_push_force_n),
        min_table_clearance_m: r9(report.min_ee_clearance_m.min(report.min_link_clearance_m)),
        contact_steps: report.contact_steps,
        payload_kg: None,
        contact_link: None,
        session_after_secs: None,
    })
}

/// Records the protocol into `dir` (see the module docs), calling `progress` after each file
/// (in completion order), and returns the manifest it wrote.
///
/// # Errors
/// [`Error::Io`] if the folder cannot be prepared or the manifest written; any run's failure
/// (the manifest is then not written). An interrupt handler that calls
/// [`copre_robot::staging::remove_staged`] while it records removes the folder.
pub fn record(
    config: &RecordConfig,
    dir: &Path,
    progress: &(dyn Fn(&ManifestEntry) + Sync),
) -> Result<Manifest> {
    config.realism.validate()?;
    prepare_output_dir(dir)?;
    // Until its manifest is written the folder is unfinished: an interrupt removes it whole
    // (`copre train` would otherwise read the recordings it holds as a finished set).
    let staged = copre_robot::staging::Staged::new(dir);
    let robot = config.robot;
    let stacks = paper_stacks(config.scene.gravity_m_s2, config.scene.table_friction)?;
    let runs = plan_with_runs_seed(robot, config.profile, config.seed, config.runs_seed);
    let jobs = config.jobs.clamp(1, 64).min(runs.len().max(1));
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results: Vec<std::sync::Mutex<Option<Result<ManifestEntry>>>> =
        runs.iter().map(|_| std::sync::Mutex::new(None)).collect();
    let failed = std::sync::atomic::AtomicBool::new(false);
    std::thread::scope(|scope| {
        for _ in 0..jobs {
            scope.spawn(|| {
                loop {
                    if failed.load(std::sync::atomic::Ordering::Relaxed) {
                        break;
                    }
                    let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let Some(run) = runs.get(i) else { break };
                    let r = record_one(config, dir, run, &stacks);
                    match &r {
                        Ok(e) => progress(e),
                        Err(_) => failed.store(true, std::sync::atomic::Ordering::Relaxed),
                    }
                    if let Ok(mut slot) = results[i].lock() {
                        *slot = Some(r);
                    }
                }
            });
        }
    });
    let mut files = Vec::with_capacity(runs.len());
    for (run, slot) in runs.iter().zip(results) {
        let r = slot.into_inner().ok().flatten();
        match r {
            Some(Ok(e)) => files.push(e),
            Some(Err(e)) => return Err(e),
            None => {
                return Err(Error::Protocol {
                    path: dir.join(&run.file),
                    message: "not recorded: an earlier run failed".into(),
                });
            }
        }
    }
    let nominal = crate::sim_arm::nominal_chain(robot)?;
    let manifest = Manifest {
        format: MANIFEST_FORMAT.into(),
        version: MANIFEST_VERSION,
        robot: robot.name().into(),
        robot_model: nominal.robot_name().into(),
        seed: config.seed,
        profile: config.profile.name().into(),
        producer: config.producer.clone(),
        sample_period_secs: crate::SimArmConfig::new(robot, 0, 0, Vec::new()).user_period_secs,
        joint_names: nominal.joint_names(),
        stacks: stacks
            .iter()
            .map(|s| StackInfo {
                name: s.name.clone(),
                mass_kg: s.mass_kg,
                f_ref_n: s.target_resistance_n,
                height_m: r9(s.height_m),
                footprint_m: s.footprint_m,
            })
            .collect(),
        folds: folds_of(robot, &files),
        files,
        realism: Some(config.realism),
    };
    write_manifest(dir, &manifest)?;
    drop(staged);
    Ok(manifest)
}

/// Writes `manifest` to `dir/manifest.json` atomically (temporary file, then rename).
///
/// # Errors
/// [`Error::Io`] if writing or renaming fails.
pub fn write_manifest(dir: &Path, manifest: &Manifest) -> Result<()> {
    let path = dir.join(MANIFEST_FILE);
    let tmp: PathBuf = dir.join(format!(".{MANIFEST_FILE}.tmp"));
    let text = serde_json::to_string_pretty(manifest).map_err(|e| Error::Protocol {
        path: path.clone(),
        message: format!("manifest is not serialisable: {e}"),
    })?;
    std::fs::write(&tmp, text + "\n").map_err(|source| Error::Io {
        path: tmp.clone(),
        source,
    })?;
    std::fs::rename(&tmp, &path).map_err(|source| Error::Io { path, source })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn count(runs: &[PlannedRun], role: Role, kind: RunKind) -> usize {
        runs.iter()
            .filter(|r| r.role == role && r.kind == kind)
            .count()
    }

    #[test]
    fn paper_plans_have_the_papers_counts() {
        let arx = plan(RobotKind::Arx, Profile::Paper, 1);
        assert_eq!(count(&arx, Role::Train, RunKind::TaskMatched), 18);
        assert_eq!(count(&arx, Role::Train, RunKind::Broad), 2);
        assert_eq!(count(&arx, Role::Calibration, RunKind::TaskMatched), 9);
        assert_eq!(count(&arx, Role::Calibration, RunKind::Broad), 1);
        assert_eq!(count(&arx, Role::HeldoutTask, RunKind::TaskMatched), 9);
        assert_eq!(count(&arx, Role::HeldoutBroad, RunKind::Broad), 2);
        assert_eq!(count(&arx, Role::Contact, RunKind::Contact), 45);
        let g1 = plan(RobotKind::G1, Profile::Paper, 1);
        assert_eq!(count(&g1, Role::Train, RunKind::TaskMatched), 24);
        assert_eq!(count(&g1, Role::Train, RunKind::Broad), 2);
        assert_eq!(count(&g1, Role::Validation, RunKind::TaskMatched), 9);
        assert_eq!(count(&g1, Role::Crossfit, RunKind::TaskMatched), 12);
        assert_eq!(count(&g1, Role::Crossfit, RunKind::Broad), 4);
        assert_eq!(count(&g1, Role::Contact, RunKind::Contact), 45);
        // File names and seeds are unique.
        for runs in [&arx, &g1] {
            let mut names: Vec<_> = runs.iter().map(|r| r.file.clone()).collect();
            names.sort();
            names.dedup();
            assert_eq!(names.len(), runs.len());
            let mut seeds: Vec<_> = runs.iter().map(|r| r.run_seed).collect();
            seeds.sort_unstable();
            seeds.dedup();
            assert_eq!(seeds.len(), runs.len());
        }
    }

    #[test]
    fn g1_folds_follow_the_paper() {
        let runs = plan(RobotKind::G1, Profile::Paper, 3);
        let entries: Vec<ManifestEntry> = runs
            .iter()
            .map(|r| ManifestEntry {
                file: r.file.clone(),
                role: r.role,
                kind: r.kind,
                speed_m_s: r.speed_m_s,
                stack: None,
                stack_mass_kg: None,
                f_ref_n: None,
                repeat: r.repeat,
                heldout_fold: r.heldout_fold,
                fold: r.fold,
                run_seed: r.run_seed,
                duration_secs: 0.0,
                samples: 0,
                push_window_secs: None,
                t_ref_secs: None,
                contact_onset_secs: None,
                steady_push_force_n: None,
                min_table_clearance_m: 0.0,
                contact_steps: 0,
                payload_kg: None,
                contact_link: None,
                session_after_secs: None,
            })
            .collect();
        let folds = folds_of(RobotKind::G1, &entries);
        assert_eq!(folds.len(), 3);
        for f in &folds {
            assert_eq!(f.calibration_task.len(), 9, "fold {}", f.fold);
            assert_eq!(f.calibration_broad.len(), 3);
            assert_eq!(f.heldout_task.len(), 3);
            assert_eq!(f.heldout_broad.len(), 1);
            assert_eq!(f.contact.len(), 15);
            for h in &f.heldout_task {
                assert!(!f.calibration_task.contains(h));
            }
        }
        assert!(folds_of(RobotKind::Arx, &entries).is_empty());
    }
}
