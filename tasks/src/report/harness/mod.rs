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
use copre_detector::calibrate::CalibrationRule;
use copre_detector::dataset::RunData;
use copre_detector::method::Method;
use copre_detector::metrics::EvalWindow;
use copre_detector::nn::Decoding;
use copre_detector::score::Aggregation;
use copre_detector::temporal::TemporalFilter;
use copre_robot::Chain;
use copre_robot::recording::{GroundTruth, read_ground_truth};
use copre_sim::RobotKind;
use copre_sim::protocol::{Manifest, ManifestEntry, Role, RunKind};
use serde::{Deserialize, Serialize};

use crate::cmd_benchmark::ExtraTrials;
use crate::report::results::MethodResult;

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

/// The unit of a score (and of its threshold γ): [`Aggregation::unit`], and `1` for the
/// temporal filters' evidence (divided by its 99th percentile on training data).
pub fn score_unit(aggregation: Aggregation, temporal: Option<TemporalFilter>) -> &'static str {
    if temporal.is_some_and(|f| f != TemporalFilter::Instantaneous) {
        return "1";
    }
    aggregation.unit()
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

/// The runs of a later session, recorded with the motors warm an hour after the calibration
/// session ([`copre_sim::session`]); evaluated in every split.
#[derive(Clone, Debug, Default)]
pub struct LaterSessionRuns {
    /// Every run's file, in the order they were made (a detector with bias tracking runs
    /// through them in this order).
    pub order: Vec<String>,
    /// The task-matched contact-free runs.
    pub task: Vec<String>,
    /// The broad contact-free runs.
    pub broad: Vec<String>,
    /// The contact trials.
    pub contact: Vec<ContactTrial>,
    /// How long after the calibration session the session started, s.
    pub after_secs: Option<f64>,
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
    /// Contact trials in which a link other than the end effector meets a box (evaluated in
    /// every split), each with that link's name.
    pub link: Vec<(String, ContactTrial)>,
    /// The runs of a later session (empty without one).
    pub later: LaterSessionRuns,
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

/// Checks that every run has the robot's joints and the first training run's sample rate:
/// a recording of another arm or rate in a `--data` folder would otherwise be scored with
/// windows and a threshold that do not fit it.
fn check_runs_alike<'a>(
    chain: &Chain,
    first: &RunData,
    runs: impl Iterator<Item = &'a RunData>,
) -> anyhow::Result<()> {
    let period = first.meta.sample_period_secs;
    let names = chain.joint_names();
    for r in runs {
        if r.meta.joint_names != names {
            return Err(crate::usage(anyhow::anyhow!(
                "{}: joints {}; expected the robot's {}",
                r.path.display(),
                r.meta.joint_names.join(", "),
                names.join(", ")
            )));
        }
        let p = r.meta.sample_period_secs;
        let ratio = p / period;
        if !(ratio.is_finite() && (ratio - 1.0).abs() <= copre_detector::rate::RATE_TOLERANCE) {
            return Err(crate::usage(anyhow::anyhow!(
                "{}: sampled at {:.2} Hz, the training run {} at {:.2} Hz; expected one rate \
                 across the folder (the models' windows are in samples of that rate)",
                r.path.display(),
                1.0 / p,
                first.path.display(),
                1.0 / period
            )));
        }
    }
    Ok(())
}

impl Dataset {
    /// Reads the protocol in `dir` and the runs beyond it that `extra` lists (manifest entries
    /// of files in `dir`): the unseen-speed trials, the payload-change runs, the link-contact
    /// trials and the later session.
    ///
    /// # Errors
    /// A usage error naming the file for a missing or malformed manifest or recording.
    pub fn read(dir: &Path, extra_trials: &ExtraTrials) -> anyhow::Result<Self> {
        let (extra, payload, link) = (
            &extra_trials.files,
            &extra_trials.payload,
            &extra_trials.link,
        );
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
        // A contact trial beyond the protocol: its run, its ground truth, evaluated in every
        // split.
        let mut extra_trial = |e: &ManifestEntry| -> anyhow::Result<ContactTrial> {
            eval.insert(e.file.clone(), read(e)?);
            let gt = read_ground_truth(&dir.join(&e.file)).map_err(crate::usage)?;
            truth.insert(e.file.clone(), gt);
            let mut t = trial_of(dir, e)?;
            t.fold = None;
            Ok(t)
        };
        let mut unseen = Vec::new();
        for e in extra {
            unseen.push(extra_trial(e)?);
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
            if e.role == Role::Contact {
                payload_trials.push((kg, extra_trial(e)?));
            } else {
                payload_free.push((kg, e));
            }
        }
        let mut link_trials = Vec::new();
        for e in link {
            let t = extra_trial(e)?;
            let name = e.contact_link.clone().unwrap_or_else(|| "none".to_owned());
            link_trials.push((name, t));
        }
        let mut later = LaterSessionRuns::default();
        let mut later_free = Vec::new();
        for e in &extra_trials.later {
            later.order.push(e.file.clone());
            match (e.role, e.kind) {
                (Role::Contact, _) => later.contact.push(extra_trial(e)?),
                (_, RunKind::Broad) => later.broad.push(e.file.clone()),
                _ => later.task.push(e.file.clone()),
            }
            if e.role != Role::Contact {
                later_free.push(e);
            }
            if let Some(a) = e.session_after_secs {
                later.after_secs = Some(later.after_secs.map_or(a, |b: f64| b.min(a)));
            }
        }
        let payload_free: Vec<(f64, String)> = payload_free
            .into_iter()
            .map(|(kg, e)| -> anyhow::Result<(f64, String)> {
                eval.insert(e.file.clone(), read(e)?);
                Ok((kg, e.file.clone()))
            })
            .collect::<anyhow::Result<_>>()?;
        for e in later_free {
            eval.insert(e.file.clone(), read(e)?);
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
        check_runs_alike(
            &chain,
            &train[0],
            train.iter().chain(&validation).chain(eval.values()),
        )?;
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
            link: link_trials,
            later,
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
    /// Bias tracking with this time constant, s ([`copre_detector::drift`]; `None`: b fixed).
    pub bias_tracking_secs: Option<f64>,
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
            bias_tracking_secs: None,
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

mod evaluation;
mod summary;
mod training;

pub use evaluation::*;
pub use summary::*;
pub use training::*;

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
            let refit = v.temporal.is_some()
                || aggregation.needs_joint_space()
                || v.bias_tracking_secs.is_some();
            let scored = if refit {
                // The filter's normalisation, the joint-space statistics and the bias
                // tracking's freeze level come from the training runs, as b and σ do.
                let mut a = trained.artifact.clone();
                let runs: Vec<&RunData> = ds.train.iter().collect();
                a.set_aggregation(&ds.chain, aggregation, &runs)
                    .with_context(|| format!("fitting the {}", aggregation.name()))?;
                if let Some(filter) = v.temporal {
                    a.set_temporal_filter(&ds.chain, filter, &runs)
                        .with_context(|| format!("fitting the {} filter", filter.name()))?;
                }
                a.set_bias_tracking(&ds.chain, v.bias_tracking_secs, &runs)
                    .context("fitting the bias tracking's freeze level")?;
                score_all(ds, &a, aggregation)?
            } else {
                score_all(ds, &trained.artifact, aggregation)?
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

#[cfg(test)]
mod tests {
    use super::*;
    use copre_robot::recording::RecordingMeta;

    fn run(name: &str, joints: &[String], period: f64) -> RunData {
        RunData {
            path: PathBuf::from(name),
            kind: None,
            meta: RecordingMeta {
                robot: "arx-l5".into(),
                joint_names: joints.to_vec(),
                sample_period_secs: period,
                producer: "test".into(),
                extra: BTreeMap::new(),
            },
            urdf_text: None,
            samples: Vec::new(),
            bad_intervals: Vec::new(),
        }
    }

    /// Regression: `benchmark --data` scored a recording of other joints or another rate
    /// among the protocol's runs with the models' windows and thresholds; it is refused naming
    /// the file and what was expected.
    #[test]
    fn a_run_of_other_joints_or_rate_is_refused() {
        let chain = copre_sim::sim_arm::nominal_chain(RobotKind::Arx).unwrap();
        let names = chain.joint_names();
        let first = run("train.mcap", &names, 0.032);
        let same = run("cal.mcap", &names, 0.0325);
        check_runs_alike(&chain, &first, [&first, &same].into_iter()).unwrap();
        let fast = run("fast.mcap", &names, 0.01);
        let e = check_runs_alike(&chain, &first, [&same, &fast].into_iter())
            .unwrap_err()
            .to_string();
        for want in ["fast.mcap", "100.00 Hz", "train.mcap", "31.25 Hz"] {
            assert!(e.contains(want), "{want:?} missing in: {e}");
        }
        let mut other = names.clone();
        other.swap(0, 1);
        let e = check_runs_alike(
            &chain,
            &first,
            [&run("swap.mcap", &other, 0.032)].into_iter(),
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("swap.mcap") && e.contains("expected the robot's"),
            "{e}"
        );
    }
}
