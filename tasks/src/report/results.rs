//! `results.json`: every number `report.md` shows, and the curves behind the plots.
//!
//! Fractions are stored as fractions (0.741, not 74.1); the report prints them as percentages
//! with the rounding of [`crate::report::markdown`].

use copre_detector::metrics::{F90, LevelRate, RecallCi};
use serde::{Deserialize, Serialize};

/// The format name of `results.json`.
pub const RESULTS_FORMAT: &str = "copre-benchmark-results";
/// Its version.
pub const RESULTS_VERSION: u32 = 1;

/// The whole benchmark or ablation result.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Results {
    /// [`RESULTS_FORMAT`].
    pub format: String,
    /// [`RESULTS_VERSION`].
    pub version: u32,
    /// `benchmark` or `ablate`.
    pub kind: String,
    /// The ablation study (`None` for the benchmark).
    pub study: Option<String>,
    /// `arx` or `g1`.
    pub robot: String,
    /// `tiny`, `quick` or `paper`.
    pub profile: String,
    /// Model seeds.
    pub seeds: Vec<u64>,
    /// The command line that produced it.
    pub command: String,
    /// The commands that reproduce the data and the results.
    pub commands: Vec<String>,
    /// The recording folder used.
    pub data_dir: String,
    /// Whether this run recorded the data (else it reused a folder).
    pub recorded: bool,
    /// The profile's settings.
    pub settings: Settings,
    /// What data was used for what.
    pub data: Vec<DataRow>,
    /// Wall-clock times, s.
    pub timing: Timing,
    /// One entry per method or variant, in report order.
    pub methods: Vec<MethodResult>,
    /// What could not be measured, and why.
    pub notes: Vec<String>,
    /// The detection-rate figure (relative to the output folder), if drawn.
    #[serde(default)]
    pub rate_plot: Option<String>,
}

/// The settings of a run.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Settings {
    /// Most training epochs.
    pub max_epochs: usize,
    /// Early-stopping patience.
    pub patience: usize,
    /// K.
    pub k: usize,
    /// L, H and K in samples and seconds, and where they came from (empty in older results).
    #[serde(default)]
    pub windows: String,
    /// Unmonitored start of each contact-free run, s.
    pub skip_secs: f64,
    /// The calibration rule in words.
    pub calibration_rule: String,
    /// The evaluation window in words.
    pub evaluation_window: String,
    /// Bootstrap resamples of the recall CI.
    pub bootstrap_resamples: usize,
    /// Seed of the bootstrap.
    pub bootstrap_seed: u64,
    /// The simulated robot instance.
    pub instance_seed: u64,
}

/// One line of the data table: a role and kind of recordings and their use.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct DataRow {
    /// Manifest role (or `extra` for the unseen-speed trials).
    pub role: String,
    /// Run kind.
    pub kind: String,
    /// Files.
    pub files: usize,
    /// Samples.
    pub samples: usize,
    /// Recorded time, s.
    pub secs: f64,
    /// What the benchmark uses them for.
    pub used_for: String,
}

/// Wall-clock times, s.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Timing {
    /// Recording (0 when the data was reused).
    pub record_secs: f64,
    /// Reading the recordings.
    pub load_secs: f64,
    /// Training all models.
    pub train_secs: f64,
    /// Scoring, calibrating and evaluating.
    pub evaluate_secs: f64,
    /// Everything.
    pub total_secs: f64,
}

/// One training run.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TrainInfo {
    /// Seed.
    pub seed: u64,
    /// Epochs run.
    pub epochs: usize,
    /// Kept epoch.
    pub best_epoch: usize,
    /// Its validation loss.
    pub best_val_loss: f64,
    /// Training windows.
    pub train_windows: usize,
    /// Wall-clock time, s.
    pub secs: f64,
}

/// The thresholds of one seed (and G1 fold).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct GammaRecord {
    /// Seed.
    pub seed: u64,
    /// G1 fold.
    pub fold: Option<usize>,
    /// γ_T, task-matched calibration.
    pub gamma_t: f64,
    /// γ_br, broad calibration.
    pub gamma_br: f64,
    /// γ_B = max(γ_T, γ_br).
    pub gamma_b: f64,
}

/// Mean and spread of a quantity over detected evaluations.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Values.
    pub n: usize,
    /// Mean (NaN → null when `n` is 0).
    pub mean: Option<f64>,
    /// Median.
    pub median: Option<f64>,
    /// 10 % quantile.
    pub p10: Option<f64>,
    /// 90 % quantile.
    pub p90: Option<f64>,
}

impl Summary {
    /// The summary of `values`.
    pub fn of(values: &[f64]) -> Self {
        use copre_detector::metrics::quantile;
        if values.is_empty() {
            return Self::default();
        }
        let mean = values.iter().sum::<f64>() / values.len() as f64;
        Self {
            n: values.len(),
            mean: Some(mean),
            median: Some(quantile(values, 0.5)),
            p10: Some(quantile(values, 0.1)),
            p90: Some(quantile(values, 0.9)),
        }
    }
}

/// The beyond-the-paper measurements of one calibration, from the simulator's ground truth.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct GroundTruthResult {
    /// Detection latency from physical contact onset, ms.
    pub latency_ms: Summary,
    /// True contact force magnitude at the detection, N.
    pub force_at_detection_n: Summary,
    /// Angle between f̂ and the true contact force at the detection, degrees (`n` = 0 for
    /// scores without f̂).
    pub angle_deg: Summary,
    /// Recall on contact trials at a push speed not in the training data (`None` when none
    /// were recorded).
    pub unseen_speed_recall: Option<RecallCi>,
    /// That speed, m/s.
    pub unseen_speed_m_s: Option<f64>,
    /// Under a payload change, per payload (empty when none were recorded).
    #[serde(default)]
    pub payload: Vec<PayloadResult>,
    /// Contact on a link other than the end effector (`None` when none were recorded).
    #[serde(default)]
    pub link: Option<LinkResult>,
    /// A later session, with the motors warm (`None` when none was recorded).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub later: Option<LaterResult>,
}

/// Detection and false alarms in a session recorded later than the calibration, at the
/// calibration's γ.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct LaterResult {
    /// How long after the calibration session it started, s.
    pub after_secs: f64,
    /// Recall over its contact trials with the bootstrap interval.
    pub recall: RecallCi,
    /// FA_t over its task-matched contact-free runs (fraction), mean over seeds.
    pub fa_t_task: f64,
    /// FA_t over its broad contact-free runs (fraction), mean over seeds.
    pub fa_t_broad: f64,
    /// FA_t over all its contact-free runs (fraction), mean over seeds: what the calibration's
    /// prediction is set against (γ_T: the task-matched runs).
    pub fa_t_all: f64,
    /// How many seeds' measured FA_t lies inside that seed's predicted interval.
    pub seeds_inside: usize,
    /// The seeds.
    pub seeds: usize,
}

/// Detection of contact on a link other than the end effector, at the calibration's γ.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct LinkResult {
    /// Recall over the link-contact trials with its bootstrap interval.
    pub recall: RecallCi,
    /// Detection rate per reference sliding resistance of the box.
    pub rates: Vec<LevelRate>,
    /// Latency of the detections from the first engine contact, ms.
    pub latency_ms: Summary,
    /// The links that pressed hardest, with their trial counts.
    pub links: Vec<(String, usize)>,
    /// Of the detections, (the link that pressed hardest, the likely link `copre detect` would
    /// name at the detection, how many), in first-seen order; empty in reports written before.
    #[serde(default)]
    pub isolation: Vec<(String, String, usize)>,
}

impl LinkResult {
    /// Detections whose likely link is the link that pressed hardest, and detections with a
    /// likely link.
    pub fn isolated(&self) -> (usize, usize) {
        self.isolation
            .iter()
            .fold((0, 0), |(right, all), (truth, named, n)| {
                (right + if truth == named { *n } else { 0 }, all + n)
            })
    }
}

/// Detection with a payload in the gripper that no model was trained or calibrated with.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct PayloadResult {
    /// The payload, kg.
    pub payload_kg: f64,
    /// Recall over its contact trials (seed evaluations grouped per trial).
    pub recall: Option<RecallCi>,
    /// FA_t over its task-matched contact-free runs (fraction), mean over seeds.
    pub fa_t_task: Option<f64>,
}

/// The results of one calibration (task-matched or combined) of a method.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CalibrationResult {
    /// `task` (γ_T) or `combined` (γ_B).
    pub name: String,
    /// Detection rate per reference sliding resistance (N).
    pub rates: Vec<LevelRate>,
    /// F90.
    pub f90: F90,
    /// Overall recall and its 95 % CI.
    pub recall: RecallCi,
    /// Held-out task-matched FA_t (fraction), mean over seeds.
    pub fa_t_task: f64,
    /// Held-out broad FA_t (fraction), mean over seeds.
    pub fa_t_broad: f64,
    /// The ground-truth measurements.
    pub ground_truth: GroundTruthResult,
    /// What the calibration predicted for new contact-free data, against what the held-out
    /// runs measured (absent in older results).
    #[serde(default)]
    pub predicted: Option<PredictedFa>,
}

/// A calibration's predicted FA_t (`copre calibrate`'s out-of-bag bootstrap over its runs'
/// segments) against the held-out runs' measured FA_t: task-matched γ_T against the held-out
/// task-matched runs, combined γ_B (both calibration sets resampled) against the held-out
/// task-matched and broad runs pooled.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct PredictedFa {
    /// Predicted FA_t, mean over seeds (and folds), a fraction.
    pub fa_t: f64,
    /// The 95 % interval's ends, means over seeds (and folds).
    pub interval: (f64, f64),
    /// Measured held-out FA_t, mean over seeds.
    pub measured: f64,
    /// Seeds whose measured FA_t lies inside their own interval.
    pub seeds_inside: usize,
    /// Seeds.
    pub seeds: usize,
}

/// Normalised-score curves around t_ref for one level and calibration.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Curve {
    /// `task` or `combined`.
    pub calibration: String,
    /// The level, N.
    pub level: f64,
    /// Traces averaged (trials × seeds).
    pub traces: usize,
    /// Time relative to t_ref, s.
    pub t_rel_secs: Vec<f64>,
    /// Mean normalised score.
    pub mean: Vec<f64>,
    /// 10 % quantile.
    pub p10: Vec<f64>,
    /// 90 % quantile.
    pub p90: Vec<f64>,
}

/// Everything about one method or variant.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct MethodResult {
    /// Key (file names of its plots).
    pub name: String,
    /// Label in the report.
    pub label: String,
    /// What it is, in words.
    pub description: String,
    /// Seeds evaluated (one for methods without a seeded training).
    pub seeds: Vec<u64>,
    /// Training runs.
    pub training: Vec<TrainInfo>,
    /// Thresholds.
    pub gammas: Vec<GammaRecord>,
    /// mean γ_br / mean γ_T.
    pub gamma_ratio: f64,
    /// Task-matched and combined results.
    pub calibrations: Vec<CalibrationResult>,
    /// The plot of its curves (relative to the output folder), if drawn.
    pub plot: Option<String>,
    /// The curves.
    pub curves: Vec<Curve>,
    /// The calibration rule its thresholds were set by (`zero-alarm`, `fa-budget=1%`).
    #[serde(default)]
    pub rule: String,
    /// The unit of its raw score and of γ: `N` for the fitted end-effector force ‖f̂‖, `N·m`
    /// for a torque-residual norm, `1` for a dimensionless score.
    #[serde(default)]
    pub score_unit: String,
    /// A few contact trials' raw scores (the first seed), for the trace plot.
    #[serde(default)]
    pub traces: Vec<TrialTrace>,
    /// The plot of [`Self::traces`] (relative to the output folder), if drawn.
    #[serde(default)]
    pub trace_plot: Option<String>,
    /// Recall against FA_t as γ sweeps (absent in older results).
    #[serde(default)]
    pub operating: Option<OperatingSummary>,
    /// The same over the link-contact trials (absent without them).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub link_operating: Option<OperatingSummary>,
}

/// A method's operating curve over the seeds: the protocol's contact trials against the pooled
/// held-out contact-free runs (task-matched and broad, time-weighted), γ swept freely.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct OperatingSummary {
    /// Recall at FA_t at most each reported budget: (budget, mean, lowest, highest over seeds).
    pub recall_at: Vec<(f64, f64, f64, f64)>,
    /// (FA_t, mean recall over seeds at FA_t at most that) on a log grid, for the plot.
    pub curve: Vec<(f64, f64)>,
    /// The calibrated thresholds' points: (calibration, pooled FA_t, recall), means over seeds.
    pub calibrated: Vec<(String, f64, f64)>,
    /// Held-out contact-free time per seed, s.
    pub free_secs: f64,
}

/// One contact trial's raw score around its push, with both thresholds, the engine's contact
/// intervals and the confirmations.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TrialTrace {
    /// File name in the data folder.
    pub file: String,
    /// Reference sliding resistance of its stack, N.
    pub level_n: f64,
    /// Push speed, m/s.
    pub speed_m_s: f64,
    /// Model seed.
    pub seed: u64,
    /// G1 fold whose thresholds apply.
    pub fold: Option<usize>,
    /// Recording time, s.
    pub t_secs: Vec<f64>,
    /// Raw score in the method's unit (`None`: not scored, e.g. while warming up).
    pub score: Vec<Option<f64>>,
    /// γ_T, in the score's unit.
    pub gamma_t: f64,
    /// γ_B, in the score's unit.
    pub gamma_b: f64,
    /// t_ref (geometric contact reference), s.
    pub t_ref_secs: f64,
    /// Commanded push end, s.
    pub push_end_secs: f64,
    /// Intervals the engine reports contact, `[start, end]` s.
    pub contact_secs: Vec<[f64; 2]>,
    /// Confirmation under γ_T in the evaluation window, s.
    pub detected_task_secs: Option<f64>,
    /// Confirmation under γ_B in the evaluation window, s.
    pub detected_combined_secs: Option<f64>,
}
