//! The benchmark's engine: a recorded protocol as data splits, the variants (methods and
//! ablation arms) it trains and scores, the thresholds (task-matched γ_T, broad γ_br and combined
//! γ_B = max(γ_T, γ_br)) from calibration runs only, and the evaluation of every contact trial in
//! the paper's window.
//!
//! Data separation: training and validation runs fit the models (checkpoint selection on
//! validation); calibration runs (ARX: role `calibration`; G1: the fold's crossfit runs not held
//! out) set γ; held-out contact-free runs give FA_t; contact trials are only evaluated.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context as _;
use copre_detector::calibrate::{CalibrationRule, ConfirmRule, ScoreSeries, calibrate_threshold};
use copre_detector::dataset::RunData;
use copre_detector::fa_prediction::{PredictionConfig, predict_false_alarms};
use copre_detector::method::{Method, MethodConfig, train_method};
use copre_detector::metrics::{
    EvalWindow, TrialOutcome, detection_in_window, detection_rates, f90,
    false_alarm_fraction_where, recall_with_ci,
};
use copre_detector::nn::Decoding;
use copre_detector::operating::{
    FalseAlarmCurve, OperatingPoint, REPORTED_BUDGETS, operating_curve, peak_confirmable, recall_at,
};
use copre_detector::score::Aggregation;
use copre_detector::temporal::TemporalFilter;
use copre_detector::{ModelArtifact, evaluate_run};
use copre_robot::Chain;
use copre_robot::recording::{GroundTruth, read_ground_truth};
use copre_sim::RobotKind;
use copre_sim::protocol::{Manifest, ManifestEntry, Role, RunKind};
use serde::{Deserialize, Serialize};

use crate::report::results::{
    CalibrationResult, Curve, GammaRecord, GroundTruthResult, MethodResult, OperatingSummary,
    PayloadResult, PredictedFa, Summary, TrainInfo, TrialTrace,
};

/// Bootstrap resamples of every recall CI.
pub const BOOTSTRAP_RESAMPLES: usize = 2000;
/// Seed of every bootstrap.
pub const BOOTSTRAP_SEED: u64 = 20_260_101;
/// The paper's F90 rate.
pub const F90_RATE: f64 = 0.9;
/// The G1 evaluation window after t_ref, s.
pub const G1_WINDOW_SECS: f64 = 0.5;
/// The G1 calibration FA_t budget (fraction).
pub const G1_BUDGET: f64 = 0.01;
/// The push speed whose trials the plots show, m/s (the paper's middle speed).
pub const PLOT_SPEED_M_S: f64 = 0.04;
/// Plot range around t_ref, s.
pub const PLOT_RANGE_SECS: (f64, f64) = (-1.0, 2.0);
/// The score-trace plots show from this long before t_ref to this long after the push end, s.
pub const TRACE_MARGIN_SECS: (f64, f64) = (2.0, 1.0);

/// The unit of a score (and of its threshold γ): `N` for the Jacobian fits' ‖f̂‖, `N·m` for
/// the L1 norm of the torque residual, `1` for the standardised residual norm and for the
/// temporal filters' evidence (divided by its 99th percentile on training data).
pub fn score_unit(aggregation: Aggregation, temporal: Option<TemporalFilter>) -> &'static str {
    if temporal.is_some_and(|f| f != TemporalFilter::Instantaneous) {
        return "1";
    }
    match aggregation {
        Aggregation::WeightedJacobian | Aggregation::UnweightedJacobian => "N",
        Aggregation::L1 => "N·m",
        Aggregation::StandardizedNorm => "1",
    }
}

/// The contact trials whose raw scores the trace plots show: at [`PLOT_SPEED_M_S`], the first
/// file of each reference sliding resistance.
pub fn trace_files(ds: &Dataset) -> Vec<String> {
    let mut picked: Vec<&ContactTrial> = Vec::new();
    let mut trials: Vec<&ContactTrial> = ds
        .contact
        .iter()
        .filter(|t| (t.speed_m_s - PLOT_SPEED_M_S).abs() < 1e-9)
        .collect();
    trials.sort_by(|a, b| a.f_ref_n.total_cmp(&b.f_ref_n).then(a.file.cmp(&b.file)));
    for t in trials {
        if picked.last().is_none_or(|p| p.f_ref_n != t.f_ref_n) {
            picked.push(t);
        }
    }
    picked.into_iter().map(|t| t.file.clone()).collect()
}

/// The intervals in which `label` says contact, `[start, end]` s (an open one ends at the
/// last sample).
pub fn contact_intervals(label: &[(f64, bool)]) -> Vec<[f64; 2]> {
    let mut out = Vec::new();
    let mut open: Option<f64> = None;
    for &(t, on) in label {
        match (on, open) {
            (true, None) => open = Some(t),
            (false, Some(a)) => {
                out.push([a, t]);
                open = None;
            }
            _ => {}
        }
    }
    if let (Some(a), Some((t, _))) = (open, label.last()) {
        out.push([a, *t]);
    }
    out
}

/// A contact trial to evaluate.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ContactTrial {
    /// File name in the data folder.
    pub file: String,
    /// Reference sliding resistance, N.
    pub f_ref_n: f64,
    /// Push speed, m/s.
    pub speed_m_s: f64,
    /// Geometric contact reference, s.
    pub t_ref_secs: f64,
    /// Commanded push end, s.
    pub push_end_secs: f64,
    /// First engine contact, s.
    pub onset_secs: Option<f64>,
    /// G1 fold evaluating it (`None`: ARX, or every fold for the extra trials).
    pub fold: Option<usize>,
}

/// The contact-free runs of one calibration split (the ARX has one; the G1 one per fold).
#[derive(Clone, Debug, Default)]
pub struct Split {
    /// G1 fold.
    pub fold: Option<usize>,
    /// Task-matched calibration runs.
    pub cal_task: Vec<String>,
    /// Broad calibration runs.
    pub cal_broad: Vec<String>,
    /// Held-out task-matched runs.
    pub heldout_task: Vec<String>,
    /// Held-out broad runs.
    pub heldout_broad: Vec<String>,
    /// Indices into [`Dataset::contact`] evaluated in this split.
    pub contact: Vec<usize>,
}

/// A recorded protocol, read.
pub struct Dataset {
    /// The folder.
    pub dir: PathBuf,
    /// Which robot.
    pub robot: RobotKind,
    /// Its manifest.
    pub manifest: Manifest,
    /// Training runs.
    pub train: Vec<RunData>,
    /// Validation runs.
    pub validation: Vec<RunData>,
    /// Every other run, by file name.
    pub eval: BTreeMap<String, RunData>,
    /// Ground truth of the contact trials, by file name.
    pub truth: BTreeMap<String, GroundTruth>,
    /// The contact trials of the protocol.
    pub contact: Vec<ContactTrial>,
    /// Contact trials at a speed not in the training data (evaluated in every split).
    pub unseen: Vec<ContactTrial>,
    /// Contact trials with a payload no model knows about, and its mass, kg (evaluated in
    /// every split).
    pub payload: Vec<(f64, ContactTrial)>,
    /// Task-matched contact-free runs with such a payload, and its mass, kg (their FA_t).
    pub payload_free: Vec<(f64, String)>,
    /// The calibration splits.
    pub splits: Vec<Split>,
    /// The nominal chain.
    pub chain: Chain,
}

fn trial_of(dir: &Path, e: &ManifestEntry) -> anyhow::Result<ContactTrial> {
    let missing = |field: &str| {
        crate::usage(anyhow::anyhow!(
            "{}: contact entry {} has no `{field}`",
            dir.join(copre_sim::protocol::MANIFEST_FILE).display(),
            e.file
        ))
    };
    Ok(ContactTrial {
        file: e.file.clone(),
        f_ref_n: e.f_ref_n.ok_or_else(|| missing("f_ref_n"))?,
        speed_m_s: e.speed_m_s.ok_or_else(|| missing("speed_m_s"))?,
        t_ref_secs: e.t_ref_secs.ok_or_else(|| missing("t_ref_secs"))?,
        push_end_secs: e
            .push_window_secs
            .ok_or_else(|| missing("push_window_secs"))?
            .1,
        onset_secs: e.contact_onset_secs,
        fold: e.fold,
    })
}

impl Dataset {
    /// Reads the protocol in `dir`, the unseen-speed trials listed in `extra` and the
    /// payload-change runs listed in `payload` (manifest entries of files in `dir`).
    ///
    /// # Errors
    /// A usage error naming the file for a missing or malformed manifest or recording.
    pub fn read(
        dir: &Path,
        extra: &[ManifestEntry],
        payload: &[ManifestEntry],
    ) -> anyhow::Result<Self> {
        let manifest = Manifest::read(dir).map_err(crate::usage)?;
        let robot = copre_sim::protocol::robot_from_name(&manifest.robot).ok_or_else(|| {
            crate::usage(anyhow::anyhow!(
                "{}: robot `{}`; expected arx or g1",
                dir.join(copre_sim::protocol::MANIFEST_FILE).display(),
                manifest.robot
            ))
        })?;
        let read = |e: &ManifestEntry| -> anyhow::Result<RunData> {
            let kind = match e.kind {
                RunKind::TaskMatched => "task_matched",
                RunKind::Broad => "broad",
                RunKind::Contact => "contact",
            };
            RunData::read(&dir.join(&e.file), Some(kind.to_owned())).map_err(crate::usage)
        };
        let (mut train, mut validation, mut eval) = (Vec::new(), Vec::new(), BTreeMap::new());
        let mut truth = BTreeMap::new();
        let mut contact = Vec::new();
        for e in &manifest.files {
            match e.role {
                Role::Train => train.push(read(e)?),
                Role::Validation => validation.push(read(e)?),
                _ => {
                    eval.insert(e.file.clone(), read(e)?);
                }
            }
            if e.role == Role::Contact {
                contact.push(trial_of(dir, e)?);
                let gt = read_ground_truth(&dir.join(&e.file)).map_err(crate::usage)?;
                truth.insert(e.file.clone(), gt);
            }
        }
        let mut unseen = Vec::new();
        for e in extra {
            eval.insert(e.file.clone(), read(e)?);
            let gt = read_ground_truth(&dir.join(&e.file)).map_err(crate::usage)?;
            truth.insert(e.file.clone(), gt);
            let mut t = trial_of(dir, e)?;
            t.fold = None;
            unseen.push(t);
        }
        let (mut payload_trials, mut payload_free) = (Vec::new(), Vec::new());
        for e in payload {
            let kg = e.payload_kg.ok_or_else(|| {
                crate::usage(anyhow::anyhow!(
                    "{}: payload entry {} has no `payload_kg`",
                    dir.join(crate::cmd_benchmark::EXTRA_FILE).display(),
                    e.file
                ))
            })?;
            eval.insert(e.file.clone(), read(e)?);
            if e.role == Role::Contact {
                let gt = read_ground_truth(&dir.join(&e.file)).map_err(crate::usage)?;
                truth.insert(e.file.clone(), gt);
                let mut t = trial_of(dir, e)?;
                t.fold = None;
                payload_trials.push((kg, t));
            } else {
                payload_free.push((kg, e.file.clone()));
            }
        }
        let files = |pred: &dyn Fn(&ManifestEntry) -> bool| -> Vec<String> {
            manifest
                .files
                .iter()
                .filter(|e| pred(e))
                .map(|e| e.file.clone())
                .collect()
        };
        let splits = if manifest.folds.is_empty() {
            vec![Split {
                fold: None,
                cal_task: files(&|e| e.role == Role::Calibration && e.kind == RunKind::TaskMatched),
                cal_broad: files(&|e| e.role == Role::Calibration && e.kind == RunKind::Broad),
                heldout_task: files(&|e| e.role == Role::HeldoutTask),
                heldout_broad: files(&|e| e.role == Role::HeldoutBroad),
                contact: (0..contact.len()).collect(),
            }]
        } else {
            manifest
                .folds
                .iter()
                .map(|f| Split {
                    fold: Some(f.fold),
                    cal_task: f.calibration_task.clone(),
                    cal_broad: f.calibration_broad.clone(),
                    heldout_task: f.heldout_task.clone(),
                    heldout_broad: f.heldout_broad.clone(),
                    contact: contact
                        .iter()
                        .enumerate()
                        .filter(|(_, c)| f.contact.contains(&c.file))
                        .map(|(i, _)| i)
                        .collect(),
                })
                .collect()
        };
        for s in &splits {
            for f in s
                .cal_task
                .iter()
                .chain(&s.cal_broad)
                .chain(&s.heldout_task)
                .chain(&s.heldout_broad)
            {
                if !eval.contains_key(f) {
                    return Err(crate::usage(anyhow::anyhow!(
                        "{}: split file {f} is not a listed calibration/held-out run",
                        dir.display()
                    )));
                }
            }
            if s.cal_task.is_empty() || s.cal_broad.is_empty() {
                return Err(crate::usage(anyhow::anyhow!(
                    "{}: a split without task-matched or broad calibration runs",
                    dir.display()
                )));
            }
        }
        if train.is_empty() || validation.is_empty() || contact.is_empty() {
            return Err(crate::usage(anyhow::anyhow!(
                "{}: need train, validation and contact runs; got {}, {} and {}",
                dir.display(),
                train.len(),
                validation.len(),
                contact.len()
            )));
        }
        let chain = copre_sim::sim_arm::nominal_chain(robot)?;
        Ok(Self {
            dir: dir.to_path_buf(),
            robot,
            manifest,
            train,
            validation,
            eval,
            truth,
            contact,
            unseen,
            payload: payload_trials,
            payload_free,
            splits,
            chain,
        })
    }

    /// The calibration rule of the robot (ARX zero alarms; G1 1 % FA_t per motion set).
    pub fn default_rule(&self) -> CalibrationRule {
        match self.robot {
            RobotKind::Arx => CalibrationRule::ZeroAlarm,
            RobotKind::G1 => CalibrationRule::FaBudget { budget: G1_BUDGET },
        }
    }

    /// The evaluation window of a trial: ARX t_ref to push end; G1 `g1_secs` from t_ref.
    pub fn window(&self, t: &ContactTrial, g1_secs: f64) -> EvalWindow {
        EvalWindow {
            t_start_secs: t.t_ref_secs,
            t_end_secs: match self.robot {
                RobotKind::Arx => t.push_end_secs,
                RobotKind::G1 => t.t_ref_secs + g1_secs,
            },
        }
    }
}

/// How a model is trained: the method and the settings that change between variants.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelSpec {
    /// The method.
    pub method: Method,
    /// H (CoPRE and the families).
    pub horizon: usize,
    /// State exclusion.
    pub state_exclusion: bool,
    /// Direct (the paper's) or autoregressive decoding (CoPRE's transformer only).
    pub decoding: Decoding,
}

impl ModelSpec {
    /// The paper's configuration of `method`.
    pub fn of(method: Method) -> Self {
        Self {
            method,
            horizon: 3,
            state_exclusion: true,
            decoding: Decoding::Direct,
        }
    }

    /// A key naming the trained model (variants with equal keys share it).
    pub fn key(&self) -> String {
        format!(
            "{}-h{}-x{}{}",
            self.method,
            self.horizon,
            if self.state_exclusion { "on" } else { "off" },
            match self.decoding {
                Decoding::Direct => "",
                Decoding::Autoregressive => "-ar",
            }
        )
    }
}

/// One arm of the benchmark: a trained model, how its residuals are scored, how γ is set and
/// the evaluation window.
#[derive(Clone, Debug)]
pub struct Variant {
    /// Key (plot file names).
    pub name: String,
    /// Label in the report.
    pub label: String,
    /// What it is.
    pub description: String,
    /// The model.
    pub model: ModelSpec,
    /// Another aggregation than the method's.
    pub aggregation: Option<Aggregation>,
    /// Another calibration rule than the robot's.
    pub rule: Option<CalibrationRule>,
    /// Another G1 window than 0.5 s.
    pub g1_window_secs: Option<f64>,
    /// A temporal filter of the score (the ablation's fast or slow variant).
    pub temporal: Option<TemporalFilter>,
}

impl Variant {
    /// A benchmark method with its paper configuration.
    pub fn method(method: Method, description: &str) -> Self {
        Self {
            name: method.name().to_owned(),
            label: label_of(method).to_owned(),
            description: description.to_owned(),
            model: ModelSpec::of(method),
            aggregation: None,
            rule: None,
            g1_window_secs: None,
            temporal: None,
        }
    }
}

/// The report label of a method.
pub fn label_of(method: Method) -> &'static str {
    match method {
        Method::Copre => "CoPRE",
        Method::Next => "Neural baseline (NEXT)",
        Method::Dynamics => "Dynamics baseline",
        Method::Momentum => "Momentum observer",
        Method::Persistence => "Persistence",
        Method::Ridge => "Ridge",
        Method::Mlp => "MLP",
        Method::Gru => "GRU",
        Method::Transformer => "Transformer",
    }
}

/// Training settings of a run.
#[derive(Clone, Copy, Debug)]
pub struct TrainBudget {
    /// Most epochs.
    pub max_epochs: usize,
    /// Patience.
    pub patience: usize,
}

/// A trained model of one seed.
pub struct Trained {
    /// The artefact (uncalibrated).
    pub artifact: ModelArtifact,
    /// Training facts.
    pub info: TrainInfo,
}

/// How one training job runs: its thread count and where its progress bar and summary line go.
#[derive(Clone, Copy, Default)]
pub struct JobSlot<'a> {
    /// Threads of the job (`None`: the machine's).
    pub threads: Option<usize>,
    /// The bars of concurrent jobs (`None`: a bar of its own on stderr).
    pub bars: Option<&'a indicatif::MultiProgress>,
}

impl JobSlot<'_> {
    fn println(&self, line: &str) {
        match self.bars {
            // A failed write to the terminal loses a progress line, nothing else.
            Some(mp) if !mp.is_hidden() => {
                let _ = mp.println(line);
            }
            // Bars are hidden when stderr is not a terminal; the lines still go there.
            _ => eprintln!("{line}"),
        }
    }
}

/// Trains `spec` for `seed` with progress on stderr.
///
/// # Errors
/// The detector's training errors.
pub fn train(
    ds: &Dataset,
    spec: &ModelSpec,
    seed: u64,
    budget: TrainBudget,
    step: &str,
    slot: JobSlot<'_>,
) -> anyhow::Result<Trained> {
    train_on(
        &ds.train,
        &ds.validation,
        &ds.chain,
        spec,
        seed,
        budget,
        step,
        slot,
    )
}

/// Trains `spec` with `seed` on `train` (checkpoints chosen on `validation`) for `chain`,
/// showing progress under `step`.
///
/// # Errors
/// Training errors.
#[allow(clippy::too_many_arguments)]
pub fn train_on(
    train: &[RunData],
    validation: &[RunData],
    chain: &Chain,
    spec: &ModelSpec,
    seed: u64,
    budget: TrainBudget,
    step: &str,
    slot: JobSlot<'_>,
) -> anyhow::Result<Trained> {
    // The arm's windows in seconds at the runs' rate: the paper's samples on the simulated arms.
    let windows = copre_detector::windows_for(train)?;
    let mut cfg = MethodConfig::with_seed(seed).with_windows(&windows, Some(spec.horizon));
    let max_epochs = budget.max_epochs;
    cfg.train.max_epochs = max_epochs;
    cfg.train.patience = budget.patience;
    cfg.train.state_exclusion = spec.state_exclusion;
    cfg.train.decoding = spec.decoding;
    cfg.train.threads = slot.threads;
    let start = Instant::now();
    let epochs = crate::cmd_detect::trains_by_epochs(spec.method);
    let bar = if epochs {
        let bar = indicatif::ProgressBar::new(max_epochs as u64);
        match slot.bars {
            Some(mp) => mp.add(bar),
            None => bar,
        }
    } else {
        // The model-based baselines are fitted in one pass: no epochs to count.
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template("{prefix} {bar:25} epoch {pos}/{len} {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_prefix(step.to_owned());
    let artifact = train_method(spec.method, train, validation, &cfg, chain, &mut |e| {
        bar.set_position(e.epoch as u64);
        bar.set_message(format!(
            "val {:.5} (best {:.5})",
            e.val_loss, e.best_val_loss
        ));
    })
    .with_context(|| format!("training {} (seed {seed})", spec.key()))?;
    bar.finish_and_clear();
    let s = &artifact.config.training;
    let info = TrainInfo {
        seed,
        epochs: s.epochs,
        best_epoch: s.best_epoch,
        best_val_loss: s.best_val_loss,
        train_windows: s.train_windows,
        secs: start.elapsed().as_secs_f64(),
    };
    if epochs {
        slot.println(&format!(
            "{step} trained in {:.1} s ({}, best validation loss {:.5})",
            info.secs,
            crate::report::figures::plural(info.epochs, "epoch"),
            info.best_val_loss
        ));
    } else {
        slot.println(&format!(
            "{step} fitted in {:.1} s (one pass over the training runs, nothing iterated; \
             validation loss {:.5})",
            info.secs, info.best_val_loss
        ));
    }
    Ok(Trained { artifact, info })
}

/// One model to train: its spec, seed and progress label.
struct TrainJob {
    spec: ModelSpec,
    seed: u64,
    step: String,
}

/// How long a method's training takes, roughly, for ordering the jobs longest first: the
/// recurrent networks' sequential steps, then the transformer's, then the rest.
fn training_weight(method: Method) -> u8 {
    match method {
        Method::Next | Method::Gru => 3,
        Method::Copre | Method::Transformer => 2,
        Method::Mlp => 1,
        _ => 0,
    }
}

/// Every distinct model the variants need, longest to train first.
fn training_jobs(variants: &[Variant], seeds: &[u64]) -> Vec<TrainJob> {
    let mut jobs: Vec<TrainJob> = Vec::new();
    for v in variants {
        let v_seeds = if v.model.method.is_seeded() {
            seeds
        } else {
            &seeds[..seeds.len().min(1)]
        };
        for &seed in v_seeds {
            if jobs
                .iter()
                .any(|j| j.seed == seed && j.spec.key() == v.model.key())
            {
                continue;
            }
            jobs.push(TrainJob {
                spec: v.model.clone(),
                seed,
                step: format!("{} seed {seed}", v.label),
            });
        }
    }
    jobs.sort_by_key(|j| std::cmp::Reverse(training_weight(j.spec.method)));
    jobs
}

/// Trains every model the variants need, as concurrent jobs: one per core (each with
/// `cores / jobs` threads), taking the longest first. Training is bitwise independent of the
/// thread count, so the models are those of training one after the other; on two cores two
/// one-thread jobs train about 1.4× as many windows per second as one two-thread job.
///
/// # Errors
/// The first training error, in job order.
pub fn train_all(
    ds: &Dataset,
    variants: &[Variant],
    seeds: &[u64],
    budget: TrainBudget,
) -> anyhow::Result<BTreeMap<(String, u64), Trained>> {
    let jobs = training_jobs(variants, seeds);
    let cores = crate::cmd_benchmark::default_jobs();
    let workers = cores.min(jobs.len()).max(1);
    let slot_threads = (cores / workers).max(1);
    let bars = indicatif::MultiProgress::new();
    let next = std::sync::atomic::AtomicUsize::new(0);
    let failed = std::sync::atomic::AtomicBool::new(false);
    let done: std::sync::Mutex<Vec<(usize, anyhow::Result<Trained>)>> =
        std::sync::Mutex::new(Vec::new());
    let total = jobs.len();
    std::thread::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(|| {
                use std::sync::atomic::Ordering;
                loop {
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    if i >= total || failed.load(Ordering::SeqCst) {
                        break;
                    }
                    let job = &jobs[i];
                    let step = format!("[training {}/{total}] {}", i + 1, job.step);
                    let slot = JobSlot {
                        threads: Some(slot_threads),
                        bars: Some(&bars),
                    };
                    let r = train(ds, &job.spec, job.seed, budget, &step, slot);
                    if r.is_err() {
                        failed.store(true, Ordering::SeqCst);
                    }
                    done.lock()
                        .unwrap_or_else(std::sync::PoisonError::into_inner)
                        .push((i, r));
                }
            });
        }
    });
    let mut done = done
        .into_inner()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    done.sort_by_key(|(i, _)| *i);
    let mut models = BTreeMap::new();
    for (i, r) in done {
        let job = &jobs[i];
        models.insert((job.spec.key(), job.seed), r?);
    }
    Ok(models)
}

/// A scored run: its score series and f̂ per sample.
pub struct ScoredRun {
    /// Times and scores.
    pub series: ScoreSeries,
    /// f̂ (base frame), N.
    pub force: Vec<Option<[f64; 3]>>,
}

/// Scores every evaluation run with `artifact` under `aggregation`.
///
/// # Errors
/// The detector's evaluation errors.
pub fn score_all(
    ds: &Dataset,
    artifact: &ModelArtifact,
    aggregation: Aggregation,
) -> anyhow::Result<BTreeMap<String, ScoredRun>> {
    let mut a = artifact.clone();
    a.config.aggregation = aggregation;
    a.config.calibration = None;
    let mut out = BTreeMap::new();
    for (file, run) in &ds.eval {
        let outs =
            evaluate_run(&a, &ds.chain, &run.samples).with_context(|| format!("scoring {file}"))?;
        out.insert(
            file.clone(),
            ScoredRun {
                series: ScoreSeries {
                    t_secs: outs.iter().map(|o| o.t_secs).collect(),
                    score: outs.iter().map(|o| o.score).collect(),
                },
                force: outs.iter().map(|o| o.force_world_n).collect(),
            },
        );
    }
    Ok(out)
}

/// The set a contact trial belongs to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TrialSet {
    /// The protocol's contact trials (the paper's metrics).
    Protocol,
    /// At a speed not in the training data.
    UnseenSpeed,
    /// With a payload of this mass (kg) that no model knows about.
    Payload(f64),
}

/// One evaluation of one trial.
#[derive(Clone, Debug)]
pub struct Evaluation {
    /// The trial's outcome.
    pub outcome: TrialOutcome,
    /// Which set of trials it belongs to.
    pub set: TrialSet,
    /// Latency from the contact onset, s.
    pub latency_secs: Option<f64>,
    /// True force magnitude at the detection, N.
    pub true_force_n: Option<f64>,
    /// Angle between f̂ and the true force at the detection, degrees.
    pub angle_deg: Option<f64>,
    /// Normalised score on the plot grid (plot-speed trials of the protocol only).
    pub trace: Option<Vec<f64>>,
}

/// Everything one seed of one variant gives.
pub struct SeedEval {
    /// Thresholds per split.
    pub gammas: Vec<GammaRecord>,
    /// Evaluations per calibration (`task`, `combined`).
    pub evals: [Vec<Evaluation>; 2],
    /// Held-out (task, broad) FA_t per calibration, pooled over splits.
    pub fa_t: [(f64, f64); 2],
    /// FA_t of the payload runs per calibration: (payload kg, FA_t), pooled over splits.
    pub payload_fa_t: [Vec<(f64, f64)>; 2],
    /// The raw scores of the [`trace_files`] trials.
    pub traces: Vec<TrialTrace>,
    /// Recall against pooled held-out FA_t as γ sweeps.
    pub operating: Vec<OperatingPoint>,
    /// The pooled held-out FA_t at each calibration's thresholds (`task`, `combined`).
    pub calibrated_fa_t: [f64; 2],
    /// The pooled held-out contact-free time, s.
    pub free_secs: f64,
    /// Predicted FA_t and its interval per calibration (`task`, `combined`), means over splits.
    pub predicted: [(f64, f64, f64); 2],
}

/// The payload masses of the data's payload-change runs, kg, ascending.
fn payload_masses(ds: &Dataset) -> Vec<f64> {
    let mut kg: Vec<f64> = ds
        .payload
        .iter()
        .map(|(k, _)| *k)
        .chain(ds.payload_free.iter().map(|(k, _)| *k))
        .collect();
    kg.sort_by(f64::total_cmp);
    kg.dedup();
    kg
}

/// The true force at `t` (the latest wrench sample at or before it).
fn true_force_at(gt: &GroundTruth, t: f64) -> Option<[f64; 3]> {
    let w = &gt.contact_wrench;
    let i = w.partition_point(|(tw, _, _)| *tw <= t);
    (i > 0).then(|| w[i - 1].1)
}

fn norm3(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

fn angle_deg(a: [f64; 3], b: [f64; 3]) -> Option<f64> {
    let (na, nb) = (norm3(a), norm3(b));
    if na <= 0.0 || nb <= 0.0 || !na.is_finite() || !nb.is_finite() {
        return None;
    }
    let c = ((a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) / (na * nb)).clamp(-1.0, 1.0);
    Some(c.acos().to_degrees())
}

/// The plot grid: times relative to t_ref, s, at the sample period.
pub fn plot_grid(period_secs: f64) -> Vec<f64> {
    let (a, b) = PLOT_RANGE_SECS;
    let n = ((b - a) / period_secs).round() as usize;
    (0..=n).map(|i| a + i as f64 * period_secs).collect()
}

/// Linear interpolation of the normalised score onto `grid` (relative to `t_ref`); NaN where
/// the run has no score.
fn trace(series: &ScoreSeries, gamma: f64, t_ref: f64, grid: &[f64]) -> Vec<f64> {
    let t = &series.t_secs;
    grid.iter()
        .map(|g| {
            let x = t_ref + g;
            let i = t.partition_point(|v| *v <= x);
            if i == 0 || i >= t.len() {
                return f64::NAN;
            }
            match (series.score[i - 1], series.score[i]) {
                (Some(a), Some(b)) => {
                    let w = (x - t[i - 1]) / (t[i] - t[i - 1]).max(1e-12);
                    (a + (b - a) * w) / gamma
                }
                _ => f64::NAN,
            }
        })
        .collect()
}

/// `series` with scores divided by γ (for pooling FA_t over folds at threshold 1).
fn normalised(series: &ScoreSeries, gamma: f64) -> ScoreSeries {
    ScoreSeries {
        t_secs: series.t_secs.clone(),
        score: series.score.iter().map(|s| s.map(|v| v / gamma)).collect(),
    }
}

/// Calibrates and evaluates one seed of a variant on its scored runs.
pub fn evaluate_seed(
    ds: &Dataset,
    scored: &BTreeMap<String, ScoredRun>,
    variant: &Variant,
    seed: u64,
    confirm: ConfirmRule,
) -> SeedEval {
    let rule = variant.rule.unwrap_or_else(|| ds.default_rule());
    let g1_secs = variant.g1_window_secs.unwrap_or(G1_WINDOW_SECS);
    let grid = plot_grid(ds.manifest.sample_period_secs);
    let set = |files: &[String]| -> Vec<ScoreSeries> {
        files
            .iter()
            .filter_map(|f| scored.get(f).map(|s| s.series.clone()))
            .collect()
    };
    let mut gammas = Vec::new();
    let mut evals: [Vec<Evaluation>; 2] = [Vec::new(), Vec::new()];
    let mut held: [(Vec<ScoreSeries>, Vec<ScoreSeries>); 2] = Default::default();
    let mut payload_held: [Vec<(f64, ScoreSeries)>; 2] = Default::default();
    let mut traces = Vec::new();
    let trace_set = trace_files(ds);
    // The operating curve: each protocol trial's peak confirmable score, and the held-out runs.
    let mut peaks = Vec::new();
    let mut free_files: Vec<&String> = Vec::new();
    for split in &ds.splits {
        for &i in &split.contact {
            let t = &ds.contact[i];
            if let Some(s) = scored.get(&t.file) {
                peaks.push(peak_confirmable(
                    &s.series,
                    confirm.k,
                    ds.window(t, g1_secs),
                ));
            }
        }
        for f in split.heldout_task.iter().chain(&split.heldout_broad) {
            if !free_files.contains(&f) {
                free_files.push(f);
            }
        }
    }
    let free: Vec<ScoreSeries> = free_files
        .iter()
        .filter_map(|f| scored.get(*f).map(|s| s.series.clone()))
        .collect();
    let free_curve = FalseAlarmCurve::new(&free, confirm);
    let operating = operating_curve(&peaks, &free_curve);
    let mut predicted = [(0.0, 0.0, 0.0); 2];
    for split in &ds.splits {
        let g_t =
            calibrate_threshold(&[set(&split.cal_task)], rule, confirm).max(f64::MIN_POSITIVE);
        let g_br =
            calibrate_threshold(&[set(&split.cal_broad)], rule, confirm).max(f64::MIN_POSITIVE);
        let g_b = g_t.max(g_br);
        let (task_set, broad_set) = (set(&split.cal_task), set(&split.cal_broad));
        for (c, sets) in [vec![task_set.clone()], vec![task_set, broad_set]]
            .into_iter()
            .enumerate()
        {
            let p = predict_false_alarms(&sets, rule, confirm, PredictionConfig::default());
            let share = 1.0 / ds.splits.len().max(1) as f64;
            predicted[c].0 += share * p.fa_t;
            predicted[c].1 += share * p.fa_t_interval.0;
            predicted[c].2 += share * p.fa_t_interval.1;
        }
        gammas.push(GammaRecord {
            seed,
            fold: split.fold,
            gamma_t: g_t,
            gamma_br: g_br,
            gamma_b: g_b,
        });
        for &i in &split.contact {
            let t = &ds.contact[i];
            let Some(s) = scored.get(&t.file).filter(|_| trace_set.contains(&t.file)) else {
                continue;
            };
            let window = ds.window(t, g1_secs);
            let (from, to) = (
                t.t_ref_secs - TRACE_MARGIN_SECS.0,
                t.push_end_secs + TRACE_MARGIN_SECS.1,
            );
            let keep: Vec<usize> = (0..s.series.t_secs.len())
                .filter(|&k| (from..=to).contains(&s.series.t_secs[k]))
                .collect();
            traces.push(TrialTrace {
                file: t.file.clone(),
                level_n: t.f_ref_n,
                speed_m_s: t.speed_m_s,
                seed,
                fold: split.fold,
                t_secs: keep.iter().map(|&k| s.series.t_secs[k]).collect(),
                score: keep.iter().map(|&k| s.series.score[k]).collect(),
                gamma_t: g_t,
                gamma_b: g_b,
                t_ref_secs: t.t_ref_secs,
                push_end_secs: t.push_end_secs,
                contact_secs: ds
                    .truth
                    .get(&t.file)
                    .map(|gt| contact_intervals(&gt.contact_label))
                    .unwrap_or_default(),
                detected_task_secs: detection_in_window(&s.series, g_t, confirm.k, window),
                detected_combined_secs: detection_in_window(&s.series, g_b, confirm.k, window),
            });
        }
        for (c, gamma) in [g_t, g_b].into_iter().enumerate() {
            for f in &split.heldout_task {
                if let Some(s) = scored.get(f) {
                    held[c].0.push(normalised(&s.series, gamma));
                }
            }
            for f in &split.heldout_broad {
                if let Some(s) = scored.get(f) {
                    held[c].1.push(normalised(&s.series, gamma));
                }
            }
            for (kg, f) in &ds.payload_free {
                if let Some(s) = scored.get(f) {
                    payload_held[c].push((*kg, normalised(&s.series, gamma)));
                }
            }
            let trials = split
                .contact
                .iter()
                .map(|&i| (TrialSet::Protocol, &ds.contact[i]))
                .chain(ds.unseen.iter().map(|t| (TrialSet::UnseenSpeed, t)))
                .chain(ds.payload.iter().map(|(kg, t)| (TrialSet::Payload(*kg), t)));
            for (set, t) in trials {
                let Some(s) = scored.get(&t.file) else {
                    continue;
                };
                let window = ds.window(t, g1_secs);
                let at = detection_in_window(&s.series, gamma, confirm.k, window);
                let gt = ds.truth.get(&t.file);
                let (mut true_force_n, mut angle) = (None, None);
                if let (Some(ta), Some(gt)) = (at, gt)
                    && let Some(f_true) = true_force_at(gt, ta)
                {
                    true_force_n = Some(norm3(f_true));
                    let k = s.series.t_secs.partition_point(|v| *v < ta);
                    if let Some(Some(f_hat)) = s.force.get(k) {
                        angle = angle_deg(*f_hat, f_true);
                    }
                }
                let plot = set == TrialSet::Protocol && (t.speed_m_s - PLOT_SPEED_M_S).abs() < 1e-9;
                evals[c].push(Evaluation {
                    outcome: TrialOutcome {
                        trial: t.file.clone(),
                        level: t.f_ref_n,
                        detected: at.is_some(),
                    },
                    set,
                    latency_secs: match (at, t.onset_secs) {
                        (Some(a), Some(o)) => Some(a - o),
                        _ => None,
                    },
                    true_force_n,
                    angle_deg: angle,
                    trace: plot.then(|| trace(&s.series, gamma, t.t_ref_secs, &grid)),
                });
            }
        }
    }
    let fa = |c: usize| {
        let one = |v: &Vec<ScoreSeries>| {
            false_alarm_fraction_where(v, 1.0, confirm.k, confirm.skip_secs, &|_, _| true)
        };
        (one(&held[c].0), one(&held[c].1))
    };
    let payload_fa = |c: usize| -> Vec<(f64, f64)> {
        payload_masses(ds)
            .into_iter()
            .map(|kg| {
                let runs: Vec<ScoreSeries> = payload_held[c]
                    .iter()
                    .filter(|(k, _)| *k == kg)
                    .map(|(_, s)| s.clone())
                    .collect();
                let fa = false_alarm_fraction_where(
                    &runs,
                    1.0,
                    confirm.k,
                    confirm.skip_secs,
                    &|_, _| true,
                );
                (kg, fa)
            })
            .collect()
    };
    let pooled = |c: usize| {
        let all: Vec<ScoreSeries> = held[c].0.iter().chain(&held[c].1).cloned().collect();
        false_alarm_fraction_where(&all, 1.0, confirm.k, confirm.skip_secs, &|_, _| true)
    };
    SeedEval {
        gammas,
        fa_t: [fa(0), fa(1)],
        payload_fa_t: [payload_fa(0), payload_fa(1)],
        evals,
        traces,
        operating,
        calibrated_fa_t: [pooled(0), pooled(1)],
        free_secs: free_curve.monitored_secs(),
        predicted,
    }
}

/// Calibration `c`'s predicted FA_t against the held-out runs' measured FA_t, over the seeds:
/// γ_T against the held-out task-matched runs, γ_B against all held-out runs pooled.
fn predicted_fa(per_seed: &[SeedEval], c: usize) -> PredictedFa {
    let n = per_seed.len().max(1) as f64;
    let measured = |s: &SeedEval| {
        if c == 0 {
            s.fa_t[0].0
        } else {
            s.calibrated_fa_t[1]
        }
    };
    PredictedFa {
        fa_t: per_seed.iter().map(|s| s.predicted[c].0).sum::<f64>() / n,
        interval: (
            per_seed.iter().map(|s| s.predicted[c].1).sum::<f64>() / n,
            per_seed.iter().map(|s| s.predicted[c].2).sum::<f64>() / n,
        ),
        measured: per_seed.iter().map(measured).sum::<f64>() / n,
        seeds_inside: per_seed
            .iter()
            .filter(|s| (s.predicted[c].1..=s.predicted[c].2).contains(&measured(s)))
            .count(),
        seeds: per_seed.len(),
    }
}

/// The FA_t grid of the operating-curve plot: 0 and 40 log-spaced values from 0.01 % to 50 %.
fn operating_grid() -> Vec<f64> {
    std::iter::once(0.0)
        .chain((0..40).map(|i| 10f64.powf(-4.0 + f64::from(i) * (4.0 - 0.301) / 39.0)))
        .collect()
}

/// The seeds' operating curves and calibrated points pooled into one summary.
fn operating_summary(
    per_seed: &[SeedEval],
    calibrations: &[CalibrationResult],
) -> OperatingSummary {
    let n = per_seed.len().max(1) as f64;
    let calibrated = ["task", "combined"]
        .into_iter()
        .enumerate()
        .filter_map(|(c, name)| {
            let cal = calibrations.iter().find(|x| x.name == name)?;
            let fa = per_seed.iter().map(|s| s.calibrated_fa_t[c]).sum::<f64>() / n;
            Some((name.to_owned(), fa, cal.recall.recall))
        })
        .collect();
    let curves: Vec<Vec<OperatingPoint>> = per_seed.iter().map(|s| s.operating.clone()).collect();
    let free_secs = per_seed.iter().map(|s| s.free_secs).sum::<f64>() / n;
    pool_operating(&curves, calibrated, free_secs)
}

/// Operating curves of several seeds pooled: the mean (lowest, highest) recall at each
/// reported budget, the mean curve on the plot's FA_t grid, and the given calibrated points
/// and contact-free time per seed.
pub fn pool_operating(
    curves: &[Vec<OperatingPoint>],
    calibrated: Vec<(String, f64, f64)>,
    free_secs: f64,
) -> OperatingSummary {
    let n = curves.len().max(1) as f64;
    let at = |b: f64| -> Vec<f64> { curves.iter().map(|c| recall_at(c, b)).collect() };
    let recall_at_budgets = REPORTED_BUDGETS
        .iter()
        .map(|&b| {
            let r = at(b);
            let lo = r.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = r.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            (b, r.iter().sum::<f64>() / n, lo.min(hi), hi.max(lo))
        })
        .collect();
    let curve = operating_grid()
        .into_iter()
        .map(|b| (b, at(b).iter().sum::<f64>() / n))
        .collect();
    OperatingSummary {
        recall_at: recall_at_budgets,
        curve,
        calibrated,
        free_secs,
    }
}

/// Pools the seeds of a variant into its result.
pub fn summarise(
    ds: &Dataset,
    variant: &Variant,
    seeds: &[u64],
    training: Vec<TrainInfo>,
    per_seed: &[SeedEval],
) -> MethodResult {
    let gammas: Vec<GammaRecord> = per_seed.iter().flat_map(|s| s.gammas.clone()).collect();
    let mean = |f: &dyn Fn(&GammaRecord) -> f64| {
        gammas.iter().map(f).sum::<f64>() / gammas.len().max(1) as f64
    };
    let gamma_ratio = mean(&|g| g.gamma_br) / mean(&|g| g.gamma_t);
    let grid = plot_grid(ds.manifest.sample_period_secs);
    let mut calibrations = Vec::new();
    let mut curves = Vec::new();
    for (c, name) in ["task", "combined"].into_iter().enumerate() {
        let evals: Vec<&Evaluation> = per_seed.iter().flat_map(|s| &s.evals[c]).collect();
        let main: Vec<TrialOutcome> = evals
            .iter()
            .filter(|e| e.set == TrialSet::Protocol)
            .map(|e| e.outcome.clone())
            .collect();
        let rates = detection_rates(&main);
        let detected: Vec<&&Evaluation> = evals
            .iter()
            .filter(|e| e.set == TrialSet::Protocol && e.outcome.detected)
            .collect();
        let vals = |f: &dyn Fn(&Evaluation) -> Option<f64>| -> Vec<f64> {
            detected.iter().filter_map(|e| f(e)).collect()
        };
        let unseen: Vec<TrialOutcome> = evals
            .iter()
            .filter(|e| e.set == TrialSet::UnseenSpeed)
            .map(|e| e.outcome.clone())
            .collect();
        let ground_truth = GroundTruthResult {
            latency_ms: Summary::of(&vals(&|e| e.latency_secs.map(|s| s * 1e3))),
            force_at_detection_n: Summary::of(&vals(&|e| e.true_force_n)),
            angle_deg: Summary::of(&vals(&|e| e.angle_deg)),
            unseen_speed_recall: (!unseen.is_empty())
                .then(|| recall_with_ci(&unseen, BOOTSTRAP_RESAMPLES, 0.95, BOOTSTRAP_SEED)),
            unseen_speed_m_s: ds.unseen.first().map(|t| t.speed_m_s),
            payload: payload_masses(ds)
                .into_iter()
                .map(|kg| {
                    let outcomes: Vec<TrialOutcome> = evals
                        .iter()
                        .filter(|e| e.set == TrialSet::Payload(kg))
                        .map(|e| e.outcome.clone())
                        .collect();
                    let fa: Vec<f64> = per_seed
                        .iter()
                        .flat_map(|s| &s.payload_fa_t[c])
                        .filter(|(k, _)| *k == kg)
                        .map(|(_, f)| *f)
                        .collect();
                    PayloadResult {
                        payload_kg: kg,
                        recall: (!outcomes.is_empty()).then(|| {
                            recall_with_ci(&outcomes, BOOTSTRAP_RESAMPLES, 0.95, BOOTSTRAP_SEED)
                        }),
                        fa_t_task: (!fa.is_empty())
                            .then(|| fa.iter().sum::<f64>() / fa.len() as f64),
                    }
                })
                .collect(),
        };
        let n = per_seed.len().max(1) as f64;
        calibrations.push(CalibrationResult {
            name: name.to_owned(),
            f90: f90(&rates, F90_RATE),
            recall: recall_with_ci(&main, BOOTSTRAP_RESAMPLES, 0.95, BOOTSTRAP_SEED),
            rates,
            fa_t_task: per_seed.iter().map(|s| s.fa_t[c].0).sum::<f64>() / n,
            fa_t_broad: per_seed.iter().map(|s| s.fa_t[c].1).sum::<f64>() / n,
            ground_truth,
            predicted: Some(predicted_fa(per_seed, c)),
        });
        // Curves per level over the plot-speed trials.
        let mut levels: Vec<f64> = evals.iter().map(|e| e.outcome.level).collect();
        levels.sort_by(f64::total_cmp);
        levels.dedup();
        for level in levels {
            let traces: Vec<&Vec<f64>> = evals
                .iter()
                .filter(|e| e.outcome.level == level)
                .filter_map(|e| e.trace.as_ref())
                .collect();
            if traces.is_empty() {
                continue;
            }
            let (mut m, mut lo, mut hi) = (Vec::new(), Vec::new(), Vec::new());
            for g in 0..grid.len() {
                let col: Vec<f64> = traces
                    .iter()
                    .map(|t| t[g])
                    .filter(|v| v.is_finite())
                    .collect();
                if col.is_empty() {
                    m.push(f64::NAN);
                    lo.push(f64::NAN);
                    hi.push(f64::NAN);
                } else {
                    m.push(col.iter().sum::<f64>() / col.len() as f64);
                    lo.push(copre_detector::metrics::quantile(&col, 0.1));
                    hi.push(copre_detector::metrics::quantile(&col, 0.9));
                }
            }
            curves.push(Curve {
                calibration: name.to_owned(),
                level,
                traces: traces.len(),
                t_rel_secs: grid.clone(),
                mean: m,
                p10: lo,
                p90: hi,
            });
        }
    }
    let operating = operating_summary(per_seed, &calibrations);
    MethodResult {
        name: variant.name.clone(),
        label: variant.label.clone(),
        description: variant.description.clone(),
        seeds: seeds.to_vec(),
        training,
        gammas,
        gamma_ratio,
        calibrations,
        plot: None,
        curves,
        rule: variant
            .rule
            .unwrap_or_else(|| ds.default_rule())
            .to_string(),
        score_unit: String::new(),
        traces: per_seed
            .first()
            .map(|s| s.traces.clone())
            .unwrap_or_default(),
        trace_plot: None,
        operating: Some(operating),
    }
}

/// Trains (once per model key and seed), scores and evaluates every variant.
///
/// # Errors
/// Training and scoring errors.
pub fn run_variants(
    ds: &Dataset,
    variants: &[Variant],
    seeds: &[u64],
    budget: TrainBudget,
) -> anyhow::Result<(Vec<MethodResult>, f64, f64)> {
    let t0 = Instant::now();
    let models = train_all(ds, variants, seeds, budget)?;
    let train_secs = t0.elapsed().as_secs_f64();
    let mut eval_secs = 0.0;
    let mut results = Vec::new();
    let total = variants.len();
    for (vi, v) in variants.iter().enumerate() {
        let v_seeds: Vec<u64> = if v.model.method.is_seeded() {
            seeds.to_vec()
        } else {
            seeds.iter().take(1).copied().collect()
        };
        let mut per_seed = Vec::new();
        let mut training = Vec::new();
        let mut unit = "";
        for (si, &seed) in v_seeds.iter().enumerate() {
            let step = format!(
                "[{}/{total}] {} seed {seed} ({}/{})",
                vi + 1,
                v.label,
                si + 1,
                v_seeds.len()
            );
            let key = (v.model.key(), seed);
            let Some(trained) = models.get(&key) else {
                continue;
            };
            training.push(trained.info.clone());
            let t0 = Instant::now();
            let aggregation = v.aggregation.unwrap_or(trained.artifact.config.aggregation);
            unit = score_unit(aggregation, v.temporal);
            let scored = match v.temporal {
                Some(filter) => {
                    // The filter's normalisation comes from the training runs, as the paper's.
                    let mut a = trained.artifact.clone();
                    a.config.aggregation = aggregation;
                    let runs: Vec<&RunData> = ds.train.iter().collect();
                    a.set_temporal_filter(&ds.chain, filter, &runs)
                        .with_context(|| format!("fitting the {} filter", filter.name()))?;
                    score_all(ds, &a, aggregation)?
                }
                None => score_all(ds, &trained.artifact, aggregation)?,
            };
            let confirm = trained.artifact.config.confirm;
            per_seed.push(evaluate_seed(ds, &scored, v, seed, confirm));
            let dt = t0.elapsed().as_secs_f64();
            eval_secs += dt;
            eprintln!("{step} scored and evaluated in {dt:.1} s");
        }
        let mut r = summarise(ds, v, &v_seeds, training, &per_seed);
        r.score_unit = unit.to_owned();
        results.push(r);
    }
    Ok((results, train_secs, eval_secs))
}
