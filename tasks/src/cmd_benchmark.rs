//! `copre benchmark`: the paper's detection benchmark (§Experiments, Q1) on the simulated arms,
//! from recording to `report.md`, `results.json` and the score plots.
//!
//! Profiles:
//! - `paper`: the paper's protocol (`copre sim record --profile paper`: 45 contact trials),
//!   seeds 7, 17, 27, every method at most 60 epochs with patience 10 (the paper's rule),
//!   plus ten contact trials (each stack
//!   twice) at 0.05 m/s, a speed not in the training data;
//! - `quick`: the simulator's quick protocol (five contact trials, one per stack, at 0.04 m/s),
//!   seeds 7, 17, 27, at most 6 epochs with patience 3, five unseen-speed trials;
//! - `tiny`: the CI miniature: the quick protocol, one seed, one epoch, CoPRE and the dynamics
//!   baseline only, no unseen-speed trials. Its numbers only check the pipeline.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context as _;
use clap::{Args, ValueEnum};
use copre_detector::method::Method;
use copre_detector::score::Aggregation;
use copre_robot::Payload;
use copre_robot::recording::{RecordingMeta, RecordingWriter};
use copre_sim::protocol::{
    Manifest, ManifestEntry, Profile, RecordConfig, Role, RunKind, prepare_output_dir, record,
};
use copre_sim::session::LaterSession;
use copre_sim::trial::{TrialKind, TrialSpec, run_trial};
use copre_sim::{RobotKind, SimArmConfig};
use serde::{Deserialize, Serialize};

use crate::report::harness::{Dataset, G1_BUDGET, G1_WINDOW_SECS, TrainBudget, Variant};
use crate::report::results::{DataRow, RESULTS_FORMAT, RESULTS_VERSION, Results, Settings, Timing};
use crate::usage;

/// The benchmark's robot argument.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum RobotArg {
    /// The ARX L5.
    Arx,
    /// The Unitree G1 right arm.
    G1,
}

impl From<RobotArg> for RobotKind {
    fn from(r: RobotArg) -> Self {
        match r {
            RobotArg::Arx => RobotKind::Arx,
            RobotArg::G1 => RobotKind::G1,
        }
    }
}

/// How much to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum BenchProfile {
    /// The CI miniature (pipeline check only).
    Tiny,
    /// A few minutes: the quick protocol, three seeds, few epochs.
    Quick,
    /// The paper's protocol, seeds and training.
    Paper,
}

impl BenchProfile {
    /// Its name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Tiny => "tiny",
            Self::Quick => "quick",
            Self::Paper => "paper",
        }
    }

    /// The simulator protocol it records.
    pub fn protocol(self) -> Profile {
        match self {
            Self::Paper => Profile::Paper,
            _ => Profile::Quick,
        }
    }

    /// Default seeds.
    pub fn seeds(self) -> Vec<u64> {
        match self {
            Self::Tiny => vec![7],
            _ => vec![7, 17, 27],
        }
    }

    /// Training budget.
    pub fn budget(self) -> TrainBudget {
        match self {
            Self::Tiny => TrainBudget {
                max_epochs: 1,
                patience: 1,
            },
            Self::Quick => TrainBudget {
                max_epochs: 6,
                patience: 3,
            },
            // The paper's rule, for every method alike: up to 60 epochs, stopping after 10
            // without validation improvement.
            Self::Paper => TrainBudget {
                max_epochs: 60,
                patience: 10,
            },
        }
    }

    /// The payloads of the payload-change runs, kg: 50 g (a pen, a small tool) and 200 g (a
    /// full mug) that no model was trained or calibrated with; the CI miniature records only
    /// the lighter.
    pub fn payloads_kg(self) -> &'static [f64] {
        match self {
            Self::Tiny => &[0.05],
            _ => &[0.05, 0.2],
        }
    }

    /// Repeats per stack (and task-matched twins) of each payload's runs.
    pub fn payload_repeats(self) -> usize {
        match self {
            Self::Tiny | Self::Quick => 1,
            Self::Paper => 2,
        }
    }

    /// Repeats per box and speed of the link-contact trials (robots with a link obstacle):
    /// the quick profile pushes each box once at 0.04 m/s, the paper profile three times at
    /// each of the protocol's speeds (as its contact trials).
    pub fn link_repeats(self) -> (usize, &'static [f64]) {
        match self {
            Self::Tiny => (0, &[]),
            Self::Quick => (1, &[0.04]),
            Self::Paper => (3, &copre_sim::workcell::PUSH_SPEEDS_M_S),
        }
    }

    /// Rounds of the later session (each a task-matched run, a contact trial per stack and a
    /// broad run) and the broad runs' length, s.
    pub fn later_session(self) -> (usize, f64) {
        match self {
            Self::Tiny => (0, 0.0),
            Self::Quick => (1, 30.0),
            Self::Paper => (3, 120.0),
        }
    }

    /// Repeats per stack of the unseen-speed trials.
    pub fn unseen_repeats(self) -> usize {
        match self {
            Self::Tiny => 0,
            Self::Quick => 1,
            Self::Paper => 2,
        }
    }
}

/// The push speed of the unseen-speed trials, m/s (the protocol pushes at 0.02, 0.04, 0.06).
pub const UNSEEN_SPEED_M_S: f64 = 0.05;
/// The push speed of the payload-change runs, m/s (one of the protocol's).
pub const PAYLOAD_SPEED_M_S: f64 = 0.04;
/// How far beyond the tip, along the approach axis, the payload's centre sits, m (held between
/// the fingers).
pub const PAYLOAD_COM_BEYOND_TIP_M: f64 = 0.03;
/// The file listing the unseen-speed trials in a data folder.
pub const EXTRA_FILE: &str = "extra_trials.json";

/// Arguments of `copre benchmark`.
#[derive(Debug, Args)]
pub struct BenchmarkArgs {
    /// Which simulated robot (not with `--logs`).
    #[arg(
        long,
        value_enum,
        required_unless_present = "logs",
        conflicts_with = "logs"
    )]
    pub robot: Option<RobotArg>,
    /// Benchmark on the recordings of this folder instead (logs of any arm, imported with
    /// `copre import csv`): its `manifest.json` gives each file a role; contact logs need a
    /// contact label. Trains the profile's methods per seed, calibrates, and reports event
    /// recall, latency and FA_t.
    #[arg(long, conflicts_with = "data")]
    pub logs: Option<PathBuf>,
    /// With `--logs`: the calibration rule, `zero-alarm` or `fa-budget=P%` (per kind).
    #[arg(long, default_value = "zero-alarm", requires = "logs")]
    pub rule: String,
    /// With `--logs`: time after an event's end in which a confirmation still counts, s.
    #[arg(long, default_value_t = 0.5, requires = "logs", value_parser = copre_tasks::cli::secs_from_0)]
    pub grace_secs: f64,
    /// With `--logs`: label stretches closer than this are one event, s.
    #[arg(long, default_value_t = 0.1, requires = "logs", value_parser = copre_tasks::cli::secs_from_0)]
    pub merge_secs: f64,
    /// With `--logs`: label stretches shorter than this (after merging) are switch blips,
    /// neither events nor label-free time, s (0: every stretch is an event).
    #[arg(long, default_value_t = 0.0, requires = "logs", value_parser = copre_tasks::cli::secs_from_0)]
    pub min_event_secs: f64,
    /// With `--logs`: accept the recordings' URDF although its inertials or joint limits are
    /// not physical.
    #[arg(long, requires = "logs")]
    pub allow_nonphysical: bool,
    /// With `--logs`: a load at the tool the URDF does not model, added to every method's
    /// chain (KG,X_MM,Y_MM,Z_MM: kg, then its centre of mass in mm in the tip frame, as `copre
    /// log check --load` prints it).
    #[arg(long, requires = "logs", value_name = "KG,X_MM,Y_MM,Z_MM", value_parser = copre_tasks::cli::payload_flag)]
    pub payload: Option<copre_tasks::cli::PayloadFlag>,
    /// How much to run (`tiny` is the CI miniature).
    #[arg(long, value_enum, default_value = "quick")]
    pub profile: BenchProfile,
    /// Model seeds, comma-separated (default: the profile's).
    #[arg(long, value_delimiter = ',')]
    pub seeds: Option<Vec<u64>>,
    /// Only these of the profile's methods, comma-separated (copre, next, dynamics, momentum).
    #[arg(long, value_delimiter = ',')]
    pub methods: Option<Vec<String>>,
    /// Reuse this recording folder (a `copre sim record` output, or an earlier benchmark's
    /// `data/`) instead of recording into OUT/data.
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// The simulated robot instance when recording.
    #[arg(long, default_value_t = 7)]
    pub instance_seed: u64,
    /// Recording threads (default: all cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Output folder: report.md, results.json, plots/ (and data/ when recording).
    #[arg(long)]
    pub out: PathBuf,
}

/// The runs of a folder beyond the protocol (`extra_trials.json`).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct ExtraTrials {
    /// The unseen-speed contact trials (role `contact`).
    pub files: Vec<ManifestEntry>,
    /// The payload-change runs, each with its `payload_kg`: contact trials (role `contact`)
    /// and task-matched contact-free twins (role `heldout_task`).
    #[serde(default)]
    pub payload: Vec<ManifestEntry>,
    /// The link-contact trials (role `contact`, each with its `contact_link`): a link other
    /// than the end effector sweeps into a box.
    #[serde(default)]
    pub link: Vec<ManifestEntry>,
    /// The runs of a later session, in the order they were made (each with its
    /// `session_after_secs`): task-matched and broad contact-free runs (roles `heldout_task`,
    /// `heldout_broad`) and contact trials (role `contact`), recorded an hour after the
    /// calibration session, with the motors warm ([`copre_sim::session`]).
    #[serde(default)]
    pub later: Vec<ManifestEntry>,
}

pub(crate) fn default_jobs() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Records the protocol into `dir` with progress on stderr.
fn record_protocol(
    robot: RobotKind,
    profile: Profile,
    seed: u64,
    jobs: usize,
    dir: &Path,
) -> anyhow::Result<Manifest> {
    prepare_output_dir(dir).map_err(usage)?;
    let config = RecordConfig {
        robot,
        seed,
        profile,
        scene: SimArmConfig::new(robot, 0, 0, Vec::new()).scene,
        jobs,
        producer: format!(
            "copre benchmark {} (copre sim record --robot {} --seed {seed} --profile {})",
            env!("CARGO_PKG_VERSION"),
            robot.name(),
            profile.name()
        ),
        runs_seed: 0,
        realism: copre_sim::realism::Realism::for_robot(robot),
    };
    let total = copre_sim::protocol::plan(robot, profile, seed).len();
    let bar = indicatif::ProgressBar::new(total as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("recording {bar:30} {pos}/{len} {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let m = record(&config, dir, &|e| {
        bar.inc(1);
        bar.set_message(e.file.clone());
    })
    .with_context(|| format!("recording into {}", dir.display()))?;
    bar.finish_and_clear();
    Ok(m)
}

/// One run beyond the protocol: an unseen-speed or payload-change trial.
struct ExtraRun {
    file: String,
    role: Role,
    kind: TrialKind,
    speed_m_s: f64,
    stack: Option<copre_sim::BookStack>,
    repeat: usize,
    payload: Option<Payload>,
    session: Option<LaterSession>,
}

/// Records `runs` of the robot instance `seed` into `dir` (run `k` seeded by
/// `derive_seed(seed, seed_offset + k)`), on all cores, and returns their manifest entries.
fn record_runs(
    robot: RobotKind,
    seed: u64,
    runs: &[ExtraRun],
    seed_offset: u64,
    what: &str,
    dir: &Path,
) -> anyhow::Result<Vec<ManifestEntry>> {
    let scene = SimArmConfig::new(robot, 0, 0, Vec::new()).scene;
    let nominal = copre_sim::sim_arm::nominal_chain(robot)?;
    let period = SimArmConfig::new(robot, 0, 0, Vec::new()).user_period_secs;
    let jobs = default_jobs().min(runs.len().max(1));
    let next = std::sync::atomic::AtomicUsize::new(0);
    let slots: Vec<std::sync::Mutex<Option<anyhow::Result<ManifestEntry>>>> =
        runs.iter().map(|_| std::sync::Mutex::new(None)).collect();
    let one = |k: usize, run: &ExtraRun| -> anyhow::Result<ManifestEntry> {
        let run_seed = copre_sim::rng::derive_seed(seed, seed_offset + k as u64);
        let mut extra = std::collections::BTreeMap::new();
        let kind_name = match run.kind {
            TrialKind::Contact { .. } => "contact",
            TrialKind::LinkContact { .. } => "link_contact",
            TrialKind::Broad { .. } => "broad",
            _ => "task_matched",
        };
        let role_name = match run.role {
            Role::Contact => "contact",
            Role::HeldoutBroad => "heldout_broad",
            _ => "heldout_task",
        };
        extra.insert("role".to_owned(), role_name.to_owned());
        extra.insert("kind".to_owned(), kind_name.to_owned());
        extra.insert("run_seed".to_owned(), run_seed.to_string());
        extra.insert("instance_seed".to_owned(), seed.to_string());
        extra.insert("speed_m_s".to_owned(), format!("{}", run.speed_m_s));
        if let Some(stack) = &run.stack {
            extra.insert("stack".to_owned(), stack.name.clone());
            extra.insert(
                "f_ref_n".to_owned(),
                format!("{}", stack.target_resistance_n),
            );
        }
        if let Some(p) = &run.payload {
            extra.insert("payload_kg".to_owned(), format!("{}", p.mass_kg));
        }
        if let Some(s) = &run.session {
            extra.insert("session_after_secs".to_owned(), format!("{}", s.after_secs));
        }
        let meta = RecordingMeta {
            robot: nominal.robot_name().to_owned(),
            joint_names: nominal.joint_names(),
            sample_period_secs: period,
            producer: format!("copre benchmark {} ({what})", env!("CARGO_PKG_VERSION")),
            extra,
        };
        let path = dir.join(&run.file);
        let mut w = RecordingWriter::create(&path, &meta, Some(nominal.urdf_text()))?;
        let mut spec = TrialSpec::new(robot, run.kind.clone(), seed, run_seed);
        spec.scene = scene.clone();
        spec.payload = run.payload;
        spec.session = run.session;
        let rep = run_trial(&spec, Some(&mut w))?;
        w.finish()?;
        Ok(ManifestEntry {
            file: run.file.clone(),
            role: run.role,
            kind: match run.kind {
                TrialKind::Contact { .. } | TrialKind::LinkContact { .. } => RunKind::Contact,
                TrialKind::Broad { .. } => RunKind::Broad,
                _ => RunKind::TaskMatched,
            },
            speed_m_s: Some(run.speed_m_s),
            stack: run.stack.as_ref().map(|s| s.name.clone()),
            stack_mass_kg: run.stack.as_ref().map(|s| s.mass_kg),
            f_ref_n: run.stack.as_ref().map(|s| s.target_resistance_n),
            repeat: run.repeat,
            heldout_fold: None,
            fold: None,
            run_seed,
            duration_secs: rep.sim_secs,
            samples: rep.samples,
            push_window_secs: rep.push_window_secs,
            t_ref_secs: rep.t_ref_secs,
            contact_onset_secs: rep.contact_onset_secs,
            steady_push_force_n: rep.steady_push_force_n,
            min_table_clearance_m: rep.min_ee_clearance_m.min(rep.min_link_clearance_m),
            contact_steps: rep.contact_steps,
            payload_kg: run.payload.map(|p| p.mass_kg),
            contact_link: rep
                .link_contacts
                .iter()
                .max_by(|a, b| a.1.total_cmp(&b.1))
                .map(|(name, _)| name.clone()),
            session_after_secs: run.session.map(|s| s.after_secs),
        })
    };
    std::thread::scope(|scope| {
        for _ in 0..jobs {
            scope.spawn(|| {
                loop {
                    let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let Some(run) = runs.get(k) else {
                        break;
                    };
                    let result = one(k, run);
                    if let Ok(mut s) = slots[k].lock() {
                        *s = Some(result);
                    }
                }
            });
        }
    });
    let mut files = Vec::new();
    for s in slots {
        match s.into_inner().ok().flatten() {
            Some(Ok(e)) => files.push(e),
            Some(Err(e)) => return Err(e.context(format!("recording a run ({what})"))),
            None => anyhow::bail!("a run ({what}) was not recorded"),
        }
    }
    Ok(files)
}

/// The contact trials at [`UNSEEN_SPEED_M_S`]: `repeats` per stack.
fn unseen_runs(stacks: &[copre_sim::BookStack], repeats: usize) -> Vec<ExtraRun> {
    let mut runs = Vec::new();
    for r in 0..repeats {
        for stack in stacks {
            runs.push(ExtraRun {
                file: format!(
                    "extra_contact_{:04.0}g_v{:03.0}_r{r}.mcap",
                    stack.mass_kg * 1000.0,
                    UNSEEN_SPEED_M_S * 1000.0
                ),
                role: Role::Contact,
                kind: TrialKind::Contact {
                    stack: stack.clone(),
                    speed_m_s: UNSEEN_SPEED_M_S,
                },
                speed_m_s: UNSEEN_SPEED_M_S,
                stack: Some(stack.clone()),
                repeat: r,
                payload: None,
                session: None,
            });
        }
    }
    runs
}

/// The payload-change runs at [`PAYLOAD_SPEED_M_S`]: for each payload, `repeats` contact
/// trials per stack and `repeats` task-matched contact-free twins (for the FA_t).
fn payload_runs(
    stacks: &[copre_sim::BookStack],
    payloads_kg: &[f64],
    repeats: usize,
) -> Vec<ExtraRun> {
    let mut runs = Vec::new();
    for &kg in payloads_kg {
        let payload = Some(Payload::at_tip(kg, PAYLOAD_COM_BEYOND_TIP_M));
        let grams = kg * 1000.0;
        for r in 0..repeats {
            runs.push(ExtraRun {
                file: format!(
                    "payload_{grams:03.0}g_task_v{:03.0}_r{r}.mcap",
                    PAYLOAD_SPEED_M_S * 1000.0
                ),
                role: Role::HeldoutTask,
                kind: TrialKind::TaskMatched {
                    speed_m_s: PAYLOAD_SPEED_M_S,
                },
                speed_m_s: PAYLOAD_SPEED_M_S,
                stack: None,
                repeat: r,
                payload,
                session: None,
            });
            for stack in stacks {
                runs.push(ExtraRun {
                    file: format!(
                        "payload_{grams:03.0}g_contact_{:04.0}g_v{:03.0}_r{r}.mcap",
                        stack.mass_kg * 1000.0,
                        PAYLOAD_SPEED_M_S * 1000.0
                    ),
                    role: Role::Contact,
                    kind: TrialKind::Contact {
                        stack: stack.clone(),
                        speed_m_s: PAYLOAD_SPEED_M_S,
                    },
                    speed_m_s: PAYLOAD_SPEED_M_S,
                    stack: Some(stack.clone()),
                    repeat: r,
                    payload,
                    session: None,
                });
            }
        }
    }
    runs
}

/// How long after the calibration session the later session starts, s (six thermal time
/// constants: the motors are warm).
pub const LATER_SESSION_AFTER_SECS: f64 = 3600.0;
/// The later session's runs follow one another this far apart in its plan, s.
const LATER_RUN_SPACING_SECS: f64 = 30.0;

/// The later session of the robot instance `instance_seed`: `repeats` rounds of a task-matched
/// run, one contact trial per stack at [`PAYLOAD_SPEED_M_S`] and a broad run of `broad_secs`,
/// in that order, one power cycle.
fn later_runs(
    stacks: &[copre_sim::BookStack],
    repeats: usize,
    broad_secs: f64,
    instance_seed: u64,
) -> Vec<ExtraRun> {
    let v = PAYLOAD_SPEED_M_S;
    let session_seed = copre_sim::rng::derive_seed(instance_seed, 400_000);
    let mut runs = Vec::new();
    let mut add = |file: String, role, kind, stack: Option<&copre_sim::BookStack>, r| {
        let after_secs = LATER_SESSION_AFTER_SECS + LATER_RUN_SPACING_SECS * runs.len() as f64;
        runs.push(ExtraRun {
            file,
            role,
            kind,
            speed_m_s: v,
            stack: stack.cloned(),
            repeat: r,
            payload: None,
            session: Some(LaterSession {
                after_secs,
                session_seed,
            }),
        });
    };
    for r in 0..repeats {
        add(
            format!("later_task_v{:03.0}_r{r}.mcap", v * 1000.0),
            Role::HeldoutTask,
            TrialKind::TaskMatched { speed_m_s: v },
            None,
            r,
        );
        for stack in stacks {
            add(
                format!(
                    "later_contact_{:04.0}g_v{:03.0}_r{r}.mcap",
                    stack.mass_kg * 1000.0,
                    v * 1000.0
                ),
                Role::Contact,
                TrialKind::Contact {
                    stack: stack.clone(),
                    speed_m_s: v,
                },
                Some(stack),
                r,
            );
        }
        add(
            format!("later_broad_r{r}.mcap"),
            Role::HeldoutBroad,
            TrialKind::Broad {
                duration_secs: broad_secs,
            },
            None,
            r,
        );
    }
    runs
}

/// The link-contact trials: `repeats` per box and speed.
fn link_runs(boxes: &[copre_sim::BookStack], repeats: usize, speeds: &[f64]) -> Vec<ExtraRun> {
    let mut runs = Vec::new();
    for &v in speeds {
        for r in 0..repeats {
            for b in boxes {
                runs.push(ExtraRun {
                    file: format!(
                        "link_contact_{:04.0}g_v{:03.0}_r{r}.mcap",
                        b.mass_kg * 1000.0,
                        v * 1000.0
                    ),
                    role: Role::Contact,
                    kind: TrialKind::LinkContact {
                        stack: b.clone(),
                        speed_m_s: v,
                    },
                    speed_m_s: v,
                    stack: Some(b.clone()),
                    repeat: r,
                    payload: None,
                    session: None,
                });
            }
        }
    }
    runs
}

/// Records the profile's unseen-speed and payload-change runs into `dir` and lists them in
/// `dir/extra_trials.json`.
fn record_extra(
    robot: RobotKind,
    seed: u64,
    profile: BenchProfile,
    dir: &Path,
) -> anyhow::Result<ExtraTrials> {
    let scene = SimArmConfig::new(robot, 0, 0, Vec::new()).scene;
    let stacks = copre_sim::paper_stacks(scene.gravity_m_s2, scene.table_friction)?;
    let unseen = unseen_runs(&stacks, profile.unseen_repeats());
    let payload = payload_runs(&stacks, profile.payloads_kg(), profile.payload_repeats());
    let link = match &copre_sim::workcell::Workcell::of(robot).link_obstacle {
        Some(o) => {
            let boxes = copre_sim::paper_boxes(
                scene.gravity_m_s2,
                scene.table_friction,
                o.footprint_m,
                o.height_m,
            )?;
            let (repeats, speeds) = profile.link_repeats();
            link_runs(&boxes, repeats, speeds)
        }
        None => Vec::new(),
    };
    let (later_repeats, later_broad_secs) = profile.later_session();
    let later = later_runs(&stacks, later_repeats, later_broad_secs, seed);
    let extra = ExtraTrials {
        files: record_runs(robot, seed, &unseen, 100_000, "unseen-speed trial", dir)?,
        payload: record_runs(robot, seed, &payload, 200_000, "payload-change run", dir)?,
        link: record_runs(robot, seed, &link, 300_000, "link-contact trial", dir)?,
        later: record_runs(robot, seed, &later, 400_001, "later-session run", dir)?,
    };
    let text = serde_json::to_string_pretty(&extra)?;
    crate::report::write_atomically(&dir.join(EXTRA_FILE), &(text + "\n"))?;
    Ok(extra)
}

/// Reads `dir/extra_trials.json` if it exists (an empty list otherwise).
///
/// # Errors
/// A usage error naming the file when it is unreadable or malformed.
pub fn read_extra(dir: &Path) -> anyhow::Result<ExtraTrials> {
    let path = dir.join(EXTRA_FILE);
    if !path.is_file() {
        return Ok(ExtraTrials::default());
    }
    let text = copre_robot::input::read_text(&path, "extra trials").map_err(usage)?;
    serde_json::from_str(&text).map_err(|e| usage(anyhow::anyhow!("{}: {e}", path.display())))
}

/// The data, recorded or reused, and how long recording took.
pub struct Prepared {
    /// The data.
    pub dataset: Dataset,
    /// Whether it was recorded now.
    pub recorded: bool,
    /// Recording time, s.
    pub record_secs: f64,
    /// Reading time, s.
    pub load_secs: f64,
    /// The command that records the same protocol.
    pub record_command: String,
}

/// Records (into `out/data`) or reuses the data of a run, and reads it.
///
/// # Errors
/// Usage errors for a bad folder; recording errors.
pub fn prepare_data(
    robot: RobotKind,
    profile: BenchProfile,
    instance_seed: u64,
    jobs: Option<usize>,
    data: Option<&Path>,
    out: &Path,
) -> anyhow::Result<Prepared> {
    let jobs = jobs.unwrap_or_else(default_jobs);
    if !(1..=64).contains(&jobs) {
        return Err(usage(anyhow::anyhow!(
            "--jobs must be in 1..=64, got {jobs}"
        )));
    }
    let t0 = Instant::now();
    let (dir, recorded) = match data {
        Some(d) => (d.to_path_buf(), false),
        None => {
            let dir = out.join("data");
            eprintln!(
                "recording the {} protocol of the {} into {}",
                profile.protocol().name(),
                robot.name(),
                dir.display()
            );
            record_protocol(robot, profile.protocol(), instance_seed, jobs, &dir)?;
            eprintln!(
                "recording {} unseen-speed trials at {UNSEEN_SPEED_M_S} m/s and {} \
                 payload-change runs ({} kg)",
                5 * profile.unseen_repeats(),
                6 * profile.payload_repeats() * profile.payloads_kg().len(),
                profile
                    .payloads_kg()
                    .iter()
                    .map(|k| k.to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            );
            let (rounds, _) = profile.later_session();
            if rounds > 0 {
                eprintln!(
                    "recording a later session ({} runs, {:.0} min after the calibration \
                     session, motors warm)",
                    7 * rounds,
                    LATER_SESSION_AFTER_SECS / 60.0
                );
            }
            record_extra(robot, instance_seed, profile, &dir)?;
            (dir, true)
        }
    };
    let record_secs = if recorded {
        t0.elapsed().as_secs_f64()
    } else {
        0.0
    };
    let t1 = Instant::now();
    if !recorded {
        check_data_manifest(&dir)?;
    }
    let extra = read_extra(&dir)?;
    let dataset = Dataset::read(&dir, &extra)?;
    if dataset.robot != robot {
        return Err(usage(anyhow::anyhow!(
            "{}: recorded for the {}, not the {}",
            dir.display(),
            dataset.robot.name(),
            robot.name()
        )));
    }
    let m = &dataset.manifest;
    Ok(Prepared {
        record_command: format!(
            "copre sim record --robot {} --seed {} --profile {} --out {}",
            m.robot,
            m.seed,
            m.profile,
            dir.display()
        ),
        dataset,
        recorded,
        record_secs,
        load_secs: t1.elapsed().as_secs_f64(),
    })
}

/// Checks a `--data` folder's manifest as `copre train` does (entries inside the folder, each
/// recording once, no copies) and each contact trial's sliding resistance (finite, 0–1000 N).
fn check_data_manifest(dir: &Path) -> anyhow::Result<()> {
    copre_detector::dataset::resolve_inputs(&[dir.to_path_buf()]).map_err(usage)?;
    let path = dir.join(copre_sim::protocol::MANIFEST_FILE);
    let text = copre_robot::input::read_text(&path, "protocol manifest").map_err(usage)?;
    let m: Manifest = serde_json::from_str(&text).map_err(|e| {
        usage(anyhow::anyhow!(
            "{}: not a protocol manifest: {e}",
            path.display()
        ))
    })?;
    for (i, f) in m.files.iter().enumerate() {
        if let Some(v) = f.f_ref_n
            && !(v.is_finite() && v > 0.0 && v <= 1000.0)
        {
            return Err(usage(anyhow::anyhow!(
                "{}: files[{i}] (`{}`): f_ref_n = {v:e}: expected the stack's sliding \
                 resistance, a force in (0, 1000] N",
                path.display(),
                f.file
            )));
        }
    }
    Ok(())
}

/// The data table: files per role and kind, and their use.
pub fn data_rows(ds: &Dataset) -> Vec<DataRow> {
    let mut rows: Vec<DataRow> = Vec::new();
    let g1 = ds.robot == RobotKind::G1;
    let mut add = |role: String, kind: String, samples: usize, secs: f64, used_for: &str| match rows
        .iter_mut()
        .find(|r| r.role == role && r.kind == kind)
    {
        Some(r) => {
            r.files += 1;
            r.samples += samples;
            r.secs += secs;
        }
        None => rows.push(DataRow {
            role,
            kind,
            files: 1,
            samples,
            secs,
            used_for: used_for.to_owned(),
        }),
    };
    let kind_name = |k: RunKind| match k {
        RunKind::TaskMatched => "task_matched",
        RunKind::Broad => "broad",
        RunKind::Contact => "contact",
    };
    for e in &ds.manifest.files {
        let use_ = match e.role {
            Role::Train => "fits the predictors and the residual statistics b, σ",
            Role::Validation => "selects the checkpoint (lowest validation loss)",
            Role::Calibration => "sets γ (task-matched runs γ_T, broad runs γ_br)",
            Role::HeldoutTask | Role::HeldoutBroad => "held-out FA_t only",
            Role::Crossfit if g1 => {
                "3-fold cross-fitting: in each fold sets γ (9 task / 3 broad) or gives held-out \
                 FA_t (3 task / 1 broad)"
            }
            Role::Crossfit => "cross-fitting",
            Role::Contact => "evaluation only (detection rates, F90, recall)",
        };
        let role = serde_json::to_value(e.role)
            .ok()
            .and_then(|v| v.as_str().map(str::to_owned))
            .unwrap_or_default();
        add(
            role,
            kind_name(e.kind).to_owned(),
            e.samples,
            e.duration_secs,
            use_,
        );
    }
    let extra_trials = ds
        .unseen
        .iter()
        .map(|t| {
            (
                t,
                format!("contact at {} m/s", t.speed_m_s),
                "evaluation only (unseen-speed recall)",
            )
        })
        .chain(ds.link.iter().map(|(link, t)| {
            (
                t,
                format!("link contact ({link}) at {} m/s", t.speed_m_s),
                "evaluation only (link-contact recall)",
            )
        }));
    for (t, kind, use_) in extra_trials {
        let (samples, secs) = ds.eval.get(&t.file).map_or((0, 0.0), |r| {
            (
                r.samples.len(),
                r.samples.last().map_or(0.0, |s| s.state.t_secs),
            )
        });
        add("extra".to_owned(), kind, samples, secs, use_);
    }
    let payload_runs = ds
        .payload
        .iter()
        .map(|(kg, t)| (*kg, &t.file, "contact".to_owned(), "recall"))
        .chain(
            ds.payload_free
                .iter()
                .map(|(kg, f)| (*kg, f, "task-matched".to_owned(), "FA_t")),
        );
    for (kg, file, kind, what) in payload_runs {
        let (samples, secs) = ds.eval.get(file).map_or((0, 0.0), |r| {
            (
                r.samples.len(),
                r.samples.last().map_or(0.0, |s| s.state.t_secs),
            )
        });
        add(
            "extra".to_owned(),
            format!("{kind} with a {:.0} g payload", kg * 1000.0),
            samples,
            secs,
            &format!("evaluation only (payload-change {what})"),
        );
    }
    let later = ds.later.order.iter().map(|f| {
        let kind = if ds.later.task.contains(f) {
            "task-matched"
        } else if ds.later.broad.contains(f) {
            "broad"
        } else {
            "contact"
        };
        (f, kind)
    });
    for (file, kind) in later {
        let (samples, secs) = ds.eval.get(file).map_or((0, 0.0), |r| {
            (
                r.samples.len(),
                r.samples.last().map_or(0.0, |s| s.state.t_secs),
            )
        });
        add(
            "extra".to_owned(),
            format!("{kind}, later session"),
            samples,
            secs,
            "evaluation only (recall and FA_t with the motors warm)",
        );
    }
    rows
}

/// Settings in words for a dataset.
pub fn settings(ds: &Dataset, budget: TrainBudget, g1_window: f64) -> Settings {
    let (rule, window) = match ds.robot {
        RobotKind::Arx => (
            "ARX: the lowest γ with zero confirmed alarms on the calibration runs; γ_T on the \
             task-matched runs, γ_br on the broad run, combined γ_B = max(γ_T, γ_br)"
                .to_owned(),
            "from t_ref (the geometric contact reference) to the push end; the confirmation \
             counter restarts at t_ref"
                .to_owned(),
        ),
        RobotKind::G1 => (
            format!(
                "G1: 3-fold cross-fitting; in each fold and seed the lowest γ with at most {} % \
                 FA_t on the fold's task-matched calibration runs (γ_T) and on its broad runs \
                 (γ_br), γ_B = max(γ_T, γ_br)",
                G1_BUDGET * 100.0
            ),
            format!(
                "{g1_window} s from t_ref; the confirmation counter restarts at t_ref; each \
                 trial is evaluated with its fold's thresholds"
            ),
        ),
    };
    // The simulated arms record at the paper's rates: L = 20, H = K = 3 samples.
    let windows = copre_detector::windows_for(&ds.train).ok();
    Settings {
        max_epochs: budget.max_epochs,
        patience: budget.patience,
        k: windows.map_or(3, |w| w.confirm),
        windows: windows
            .map(|w| format!("{}: {}", w.source, w.describe()))
            .unwrap_or_default(),
        skip_secs: 0.5,
        calibration_rule: rule,
        evaluation_window: window,
        bootstrap_resamples: crate::report::harness::BOOTSTRAP_RESAMPLES,
        bootstrap_seed: crate::report::harness::BOOTSTRAP_SEED,
        instance_seed: ds.manifest.seed,
    }
}

/// The command line of this process.
pub fn this_command() -> String {
    let mut args = std::env::args();
    let _ = args.next();
    std::iter::once("copre".to_owned())
        .chain(args)
        .collect::<Vec<_>>()
        .join(" ")
}

/// The benchmark's methods for a profile.
pub fn methods(profile: BenchProfile) -> Vec<Variant> {
    let all = [
        (
            Method::Copre,
            "transformer over L = 20 state–command pairs predicting H = 3 steps with state \
             exclusion; score ‖f̂‖ of the noise-weighted damped Jacobian fit",
        ),
        (
            Method::Next,
            "2-layer 128-unit LSTM over q, q̇ and q_cmd − q predicting the current torque \
             (ARX 50 samples and MSE, G1 25 and Smooth L1); score: L1 norm of the residual",
        ),
        (
            Method::Dynamics,
            "nominal RNEA of the nominal URDF (acceleration from velocity filtered with 0.10 s \
             and a backward difference); unweighted damped Jacobian fit; no training",
        ),
        (
            Method::Momentum,
            "De Luca's generalised-momentum observer on the nominal model; unweighted damped \
             Jacobian fit; no training (not in the paper)",
        ),
    ];
    let mut variants: Vec<Variant> = all
        .into_iter()
        .filter(|(m, _)| {
            profile != BenchProfile::Tiny || matches!(m, Method::Copre | Method::Dynamics)
        })
        .map(|(m, d)| Variant::method(m, d))
        .collect();
    // The joint-space scores (issue 16): the same trained models, other scores.
    let rescored = [
        (
            Method::Copre,
            Aggregation::Combined,
            "CoPRE, combined score",
            "CoPRE's predictor; score: the larger of ‖f̂‖ and the whitened joint-space norm, \
             each divided by its 99th percentile on the training runs (contact at the tool or \
             on any link, one threshold)",
        ),
        (
            Method::Copre,
            Aggregation::WhitenedNorm,
            "CoPRE, joint-space score",
            "CoPRE's predictor; score: the whitened joint-space norm ‖L⁻¹r‖ (Σ = LLᵀ the \
             residual covariance on the training runs)",
        ),
        (
            Method::Next,
            Aggregation::WhitenedNorm,
            "NEXT, joint-space score",
            "NEXT's LSTM; score: the whitened joint-space norm instead of the L1 norm",
        ),
    ];
    for (method, aggregation, label, description) in rescored {
        let full = profile != BenchProfile::Tiny;
        if !(full || aggregation == Aggregation::Combined) {
            continue;
        }
        let mut v = Variant::method(method, description);
        v.name = format!("{}-{}", method.name(), aggregation_key(aggregation));
        v.label = label.to_owned();
        v.aggregation = Some(aggregation);
        variants.push(v);
    }
    // Bias tracking (issue 16): the same trained model, b re-estimated while it runs.
    if profile != BenchProfile::Tiny {
        let mut v = Variant::method(
            Method::Copre,
            "CoPRE with bias tracking: b re-estimated on contact-free stretches (time constant \
             30 s, frozen at scores above the training runs' 99th percentile and for 2 s after)",
        );
        v.name = "copre-tracked".to_owned();
        v.label = "CoPRE, bias tracking".to_owned();
        v.bias_tracking_secs = Some(copre_detector::drift::DEFAULT_TIME_CONSTANT_SECS);
        variants.push(v);
    }
    variants
}

/// The short key of a score in variant and file names.
fn aggregation_key(aggregation: Aggregation) -> &'static str {
    match aggregation {
        Aggregation::WeightedJacobian => "wjac",
        Aggregation::UnweightedJacobian => "ujac",
        Aggregation::StandardizedNorm => "stdnorm",
        Aggregation::L1 => "l1",
        Aggregation::WhitenedNorm => "joint",
        Aggregation::Combined => "combined",
    }
}

/// The profile's methods, or those of them named in `only`.
///
/// # Errors
/// A usage error for a name that is not one of the profile's methods.
pub fn chosen_methods(
    profile: BenchProfile,
    only: Option<&[String]>,
) -> anyhow::Result<Vec<Variant>> {
    let all = methods(profile);
    let Some(only) = only else {
        return Ok(all);
    };
    let names: Vec<&str> = all.iter().map(|v| v.name.as_str()).collect();
    for n in only {
        if !names.contains(&n.as_str()) {
            return Err(usage(anyhow::anyhow!(
                "--methods: `{n}` is not a method of the {} profile; expected some of {}",
                profile.name(),
                names.join(", ")
            )));
        }
    }
    Ok(all.into_iter().filter(|v| only.contains(&v.name)).collect())
}

/// The notes every report carries.
pub fn standard_notes(ds: &Dataset) -> Vec<String> {
    let mut n = Vec::new();
    let r = ds.manifest.realism();
    let d = copre_sim::realism::Realism::for_robot(ds.robot);
    if r != d {
        n.push(format!(
            "Recorded with realism settings other than the simulator's {} defaults: readout \
             noise σ × {}, broad motion at {}–{} m/s and at most {} rad/s, gearbox friction \
             loss {} per stage (defaults × {}, {}–{} m/s, {} rad/s, {}){}.",
            ds.robot.name(),
            r.noise_scale,
            r.broad.min_speed_m_s,
            r.broad.max_speed_m_s,
            r.broad.max_rotation_rad_s,
            r.load_friction,
            d.noise_scale,
            d.broad.min_speed_m_s,
            d.broad.max_speed_m_s,
            d.broad.max_rotation_rad_s,
            d.load_friction,
            if ds.manifest.realism.is_none() {
                "; the manifest names none, so these are the first defaults"
            } else {
                ""
            }
        ));
    }
    if ds.payload.is_empty() && ds.payload_free.is_empty() {
        n.push(
            "No payload-change runs in this data folder (recorded by every benchmark profile)."
                .to_owned(),
        );
    }
    if ds.unseen.is_empty() {
        n.push(
            "No unseen-speed trials in this data folder (recorded by the quick and paper \
             profiles)."
                .to_owned(),
        );
    }
    n
}

/// Refuses (exit 2, before any work) an `--out` that is a file, or that is or holds an input
/// folder: the report, results and plots would land among the recordings.
fn check_out_dir(out: &Path, inputs: &[&Path]) -> anyhow::Result<()> {
    if out.exists() && !out.is_dir() {
        return Err(usage(anyhow::anyhow!(
            "--out {}: exists and is not a folder; name the folder for the report",
            out.display()
        )));
    }
    let canon = |p: &Path| std::fs::canonicalize(p).ok();
    if let Some(o) = canon(out) {
        for input in inputs {
            if canon(input).is_some_and(|i| i.starts_with(&o)) {
                return Err(usage(anyhow::anyhow!(
                    "--out {}: is or holds the input folder {}; name a folder of its own for the \
                     report",
                    out.display(),
                    input.display()
                )));
            }
        }
    }
    Ok(())
}

/// `copre benchmark`.
pub fn run(a: BenchmarkArgs) -> anyhow::Result<ExitCode> {
    let start = Instant::now();
    let seeds = a.seeds.clone().unwrap_or_else(|| a.profile.seeds());
    if seeds.is_empty() {
        return Err(usage(anyhow::anyhow!("--seeds: give at least one seed")));
    }
    let inputs: Vec<&Path> = a.logs.iter().chain(&a.data).map(PathBuf::as_path).collect();
    check_out_dir(&a.out, &inputs)?;
    let robot: RobotKind = match (a.robot, &a.logs) {
        (_, Some(dir)) => {
            let settings = crate::logs_bench::LogBenchSettings {
                profile: a.profile,
                variants: chosen_methods(a.profile, a.methods.as_deref())?,
                seeds,
                rule: crate::cmd_detect::parse_rule(&a.rule)?,
                grace_secs: a.grace_secs,
                merge_secs: a.merge_secs,
                min_event_secs: a.min_event_secs,
                allow_nonphysical: a.allow_nonphysical,
                payload: a.payload.and_then(copre_tasks::cli::PayloadFlag::load),
            };
            return crate::logs_bench::run(dir, &a.out, &settings);
        }
        (Some(r), None) => r.into(),
        (None, None) => return Err(usage(anyhow::anyhow!("give --robot or --logs"))),
    };
    let variants = chosen_methods(a.profile, a.methods.as_deref())?;
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let prep = prepare_data(
        robot,
        a.profile,
        a.instance_seed,
        a.jobs,
        a.data.as_deref(),
        &a.out,
    )?;
    let ds = &prep.dataset;
    eprintln!(
        "data: {} training, {} validation, {} other runs, {} contact trials (+{} unseen-speed, \
         +{} with a payload, +{} on a link other than the end effector, +{} in a later \
         session)",
        ds.train.len(),
        ds.validation.len(),
        ds.eval.len(),
        ds.contact.len(),
        ds.unseen.len(),
        ds.payload.len(),
        ds.link.len(),
        ds.later.contact.len()
    );
    let budget = a.profile.budget();
    let (methods, train_secs, evaluate_secs) =
        crate::report::harness::run_variants(ds, &variants, &seeds, budget)?;
    let mut results = Results {
        format: RESULTS_FORMAT.to_owned(),
        version: RESULTS_VERSION,
        kind: "benchmark".to_owned(),
        study: None,
        robot: robot.name().to_owned(),
        profile: a.profile.name().to_owned(),
        seeds: seeds.clone(),
        command: this_command(),
        commands: vec![prep.record_command.clone(), this_command()],
        data_dir: ds.dir.display().to_string(),
        recorded: prep.recorded,
        settings: settings(ds, budget, G1_WINDOW_SECS),
        data: data_rows(ds),
        timing: Timing {
            record_secs: prep.record_secs,
            load_secs: prep.load_secs,
            train_secs,
            evaluate_secs,
            total_secs: 0.0,
        },
        methods,
        notes: standard_notes(ds),
        rate_plot: None,
    };
    results.timing.total_secs = start.elapsed().as_secs_f64();
    crate::report::write_outputs(&a.out, &mut results)?;
    for m in &results.methods {
        for c in &m.calibrations {
            println!(
                "{:<24} {:<8} F90 {:>5} N  recall {:>5} % (95 % CI {}–{} %)  FA_t task {} % broad {} %",
                m.label,
                c.name,
                c.f90.to_string(),
                crate::report::markdown::pct1(c.recall.recall),
                crate::report::markdown::pct1(c.recall.lo),
                crate::report::markdown::pct1(c.recall.hi),
                crate::report::markdown::pct2(c.fa_t_task),
                crate::report::markdown::pct2(c.fa_t_broad),
            );
        }
    }
    println!(
        "wrote {} and {} in {:.1} s",
        a.out.join("report.md").display(),
        a.out.join("results.json").display(),
        results.timing.total_secs
    );
    Ok(ExitCode::SUCCESS)
}
