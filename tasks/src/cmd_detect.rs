//! `copre train`, `copre calibrate` and `copre detect`: the detector pipeline on recordings.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context as _;
use clap::Args;
use copre_detector::calibrate::CalibrationRule;
use copre_detector::dataset::{RunData, resolve_inputs, split_by_file};
use copre_detector::fa_prediction::FaPrediction;
use copre_detector::{
    Decision, Method, MethodConfig, ModelArtifact, TrainConfig, dataset::Role, evaluate_run,
    train_method,
};
use copre_robot::recording::RecordingWriter;
use copre_robot::{Chain, ChainOptions};

use copre_tasks::cli::PayloadFlag;

use crate::usage;

/// Arguments of `copre train`.
#[derive(Debug, Args)]
pub struct TrainArgs {
    /// Data: folders (with a manifest.json, or every .mcap), manifests or recordings. Manifests
    /// give the training and validation roles; recordings no manifest names are split by file
    /// (the last fifth validates) and join them.
    #[arg(long, required = true, num_args = 1..)]
    pub data: Vec<PathBuf>,
    /// The model folder to write.
    #[arg(long)]
    pub out: PathBuf,
    /// The detector method: copre, next, dynamics, momentum, or a predictor family of the
    /// ablation (persistence, ridge, mlp, gru, transformer).
    #[arg(long, default_value = "copre")]
    pub method: String,
    /// Seed of initialisation and shuffling.
    #[arg(long, default_value_t = 7)]
    pub seed: u64,
    /// H, the prediction horizon (samples). Default: the arm's windows in seconds at the
    /// recordings' rate (3 samples for the ARX L5 at 31 Hz and the G1 arm at 50 Hz; for an arm
    /// copre does not know, 0.08 s), as L and K are
    #[arg(long)]
    pub horizon: Option<usize>,
    /// Most epochs.
    #[arg(long, default_value_t = 60)]
    pub epochs: usize,
    /// Epochs without validation improvement before stopping.
    #[arg(long, default_value_t = 10)]
    pub patience: usize,
    /// State exclusion: on (the paper's) or off (the ablation: decoder queries see the measured
    /// states inside the prediction interval).
    #[arg(long, default_value = "on", value_parser = ["on", "off"])]
    pub exclusion: String,
    /// Decoding of the transformer: direct (the paper's: all H steps at once) or
    /// autoregressive (the ablation: one step at a time, feeding back its predicted state).
    #[arg(long, default_value = "direct", value_parser = ["direct", "autoregressive"])]
    pub decoding: String,
    /// The chain's base link (default: the URDF's root, or the known robot's).
    #[arg(long)]
    pub base: Option<String>,
    /// The chain's tip link (default: the URDF's leaf, or the known robot's).
    #[arg(long)]
    pub tip: Option<String>,
    /// Accept the recordings' URDF although its inertials or joint limits are not physical
    /// (negative or non-positive-definite inertia, zero masses, infinite limits); the model
    /// remembers it, so calibrate and detect load the same chain.
    #[arg(long)]
    pub allow_nonphysical: bool,
    /// Train even when the torque readings contradict the robot model. Before training, the
    /// torques of the training logs' slow stretches are fitted against the URDF's gravity
    /// model per joint (as `copre log check` does): a joint whose torque reads against gravity
    /// (a flipped sign) refuses the run (exit 2) unless this flag is given; a gain off by more
    /// than 25 % is a warning.
    #[arg(long)]
    pub ignore_model_check: bool,
    /// The score: `method` (the method's own: CoPRE's end-effector force ‖f̂‖, NEXT's L1 norm,
    /// …), `joint` (the whitened joint-space norm: residuals divided by their contact-free
    /// covariance, which also sees contact on links other than the tool) or `combined` (the
    /// larger of ‖f̂‖ and the joint-space norm, each relative to its training 99th percentile).
    /// The joint-space statistics are fitted on the training runs.
    #[arg(long, default_value = "method", value_parser = ["method", "joint", "combined"])]
    pub score: String,
    /// Re-estimate the residual bias b while the detector runs, with this time constant in
    /// seconds (30 is the benchmark's): for signals that drift after calibration (motors
    /// warming up). b is frozen while a contact may be starting (scores above the training
    /// runs' 99th percentile) and for 2 s after. Off by default (b fixed, the paper's).
    #[arg(long, value_name = "SECS", allow_negative_numbers = true)]
    pub track_bias: Option<f64>,
    /// A load at the tool the URDF does not model, added to the chain: KG,X_MM,Y_MM,Z_MM, the
    /// mass in kg and its centre of mass in mm in the tip frame, as `copre log check --load`
    /// prints it (or `none`). The model keeps it: its model-based torques (the `dynamics`
    /// and `momentum` baselines) and the training logs' check against the robot model include
    /// it; calibrate, detect and eval use it unless given their own `--payload`.
    #[arg(long, value_name = "KG,X_MM,Y_MM,Z_MM", value_parser = copre_tasks::cli::payload_flag)]
    pub payload: Option<PayloadFlag>,
}

/// Arguments of `copre calibrate`.
#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// The model folder.
    #[arg(long)]
    pub model: PathBuf,
    /// Calibration data: from manifests the role "calibration", and every recording no manifest
    /// names.
    #[arg(long, required = true, num_args = 1..)]
    pub data: Vec<PathBuf>,
    /// `zero-alarm` or `fa-budget=1%`.
    #[arg(long, default_value = "zero-alarm")]
    pub rule: String,
    /// A load at the tool the URDF does not model, added to the chain: KG,X_MM,Y_MM,Z_MM, the
    /// mass in kg and its centre of mass in mm in the tip frame, as `copre log check --load`
    /// prints it (or `none`), in place of the model's: for a tool changed since training. The
    /// calibrated model keeps it.
    #[arg(long, value_name = "KG,X_MM,Y_MM,Z_MM", value_parser = copre_tasks::cli::payload_flag)]
    pub payload: Option<PayloadFlag>,
}

/// Arguments of `copre detect`.
#[derive(Debug, Args)]
pub struct DetectArgs {
    /// The model folder.
    #[arg(long)]
    pub model: PathBuf,
    /// The recording.
    pub file: PathBuf,
    /// Write a copy of the recording with /copre/score, /copre/force, /copre/force_xyz and
    /// /copre/decision.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Confirmed contacts closer than this are one event, s: the decision drops when the score
    /// dips below γ for a sample or two in the middle of one push.
    #[arg(long, default_value_t = 0.5, value_parser = copre_tasks::cli::secs_from_0)]
    pub merge_secs: f64,
    /// A load at the tool the URDF does not model, added to the chain: KG,X_MM,Y_MM,Z_MM, the
    /// mass in kg and its centre of mass in mm in the tip frame, as `copre log check --load`
    /// prints it (or `none`), in place of the model's, for this run only.
    #[arg(long, value_name = "KG,X_MM,Y_MM,Z_MM", value_parser = copre_tasks::cli::payload_flag)]
    pub payload: Option<PayloadFlag>,
}

/// Whether `method` trains by epochs (the learned predictors) rather than being fitted in one
/// pass (the nominal-model baselines, persistence, ridge).
pub(crate) fn trains_by_epochs(method: Method) -> bool {
    match method {
        Method::Copre | Method::Transformer | Method::Next | Method::Mlp | Method::Gru => true,
        Method::Dynamics | Method::Momentum | Method::Persistence | Method::Ridge => false,
    }
}

/// The unit of `artifact`'s score and threshold (`N`, `N·m`, or `1`).
pub(crate) fn artifact_score_unit(artifact: &ModelArtifact) -> &'static str {
    crate::report::harness::score_unit(
        artifact.config.aggregation,
        artifact.config.temporal.map(|t| t.filter),
    )
}

/// `v` with `unit` (none for `1`).
pub(crate) fn with_unit(v: f64, decimals: usize, unit: &str) -> String {
    match unit {
        "1" | "" => format!("{v:.decimals$}"),
        u => format!("{v:.decimals$} {u}"),
    }
}

fn read_runs(files: &[(PathBuf, Option<String>)]) -> anyhow::Result<Vec<RunData>> {
    let mut runs = Vec::new();
    for (path, kind) in files {
        let r = RunData::read(path, kind.clone()).map_err(usage)?;
        if let Some(note) = r.timing_note() {
            eprintln!("warning: {note}");
        }
        runs.push(r);
    }
    Ok(runs)
}

/// Refuses a recording whose `/ground_truth/contact_label` is ever 1 as `use_` data (training,
/// validation, calibration): the detector must learn and calibrate on contact-free motion only,
/// and a contact trial there teaches it that contact is normal.
fn refuse_contact_trials(files: &[(PathBuf, Option<String>)], use_: &str) -> anyhow::Result<()> {
    for (path, _) in files {
        let gt = copre_robot::recording::read_ground_truth(path).map_err(usage)?;
        if let Some((t, _)) = gt.contact_label.iter().find(|(_, c)| *c) {
            return Err(usage(anyhow::anyhow!(
                "{}: /ground_truth/contact_label marks contact from t = {t:.3} s; {use_} needs \
                 contact-free recordings (leave contact trials out, or give them the role \
                 `contact` in a manifest)",
                path.display()
            )));
        }
    }
    Ok(())
}

/// How many times the training runs' residual σ a calibration run's residuals may spread on a
/// joint before `calibrate` warns (a flipped sign or a wrong scale in the calibration logs
/// raises γ several-fold without a word otherwise).
const UNLIKE_TRAINING_RATIO: f64 = 5.0;

/// Warns when a joint's bias-corrected residuals on the calibration runs spread far more than
/// on the training runs (see [`spread_ratios`]): the runs are unlike what the model was
/// trained on.
fn warn_unlike_training(
    artifact: &ModelArtifact,
    chain: &Chain,
    runs: &[RunData],
) -> anyhow::Result<()> {
    let sigma = &artifact.config.residual.sigma_nm;
    let names = &artifact.config.joint_names;
    for run in runs {
        let residuals = copre_detector::stream::run_residuals(artifact, chain, &run.samples)?;
        let ratios = spread_ratios(sigma, &residuals);
        for ((ratio, s), name) in ratios.iter().zip(sigma).zip(names) {
            if *ratio > UNLIKE_TRAINING_RATIO {
                eprintln!(
                    "warning: {}: {name}'s residuals spread {ratio:.1} × as widely as on the \
                     training runs ({:.3} against {s:.3} N·m): a flipped sign, a wrong scale or \
                     another arm in the calibration logs raises γ; `copre log check` compares \
                     the readings with the robot model",
                    run.path.display(),
                    ratio * s,
                );
            }
        }
    }
    Ok(())
}

/// Each joint's robust spread of `residuals` (1.4826 × the median absolute residual, σ for
/// Gaussian residuals) over the training runs' σ. Empty for no residuals.
fn spread_ratios(sigma: &[f64], residuals: &[(usize, Vec<f64>)]) -> Vec<f64> {
    if residuals.is_empty() {
        return Vec::new();
    }
    sigma
        .iter()
        .enumerate()
        .map(|(j, s)| {
            let mut abs: Vec<f64> = residuals.iter().map(|(_, r)| r[j].abs()).collect();
            abs.sort_by(f64::total_cmp);
            1.4826 * abs[abs.len() / 2] / s
        })
        .collect()
}

/// Refuses training runs that carry different URDFs: the model would take the first file's,
/// and the result would depend on the order of the arguments.
fn refuse_mixed_urdfs<'a>(mut runs: impl Iterator<Item = &'a RunData>) -> anyhow::Result<()> {
    let Some(first) = runs.next() else {
        return Ok(());
    };
    for run in runs {
        if let (Some(a), Some(b)) = (&first.urdf_text, &run.urdf_text)
            && a != b
        {
            return Err(usage(anyhow::anyhow!(
                "{} and {} carry different URDFs (/robot_description): a model is trained for \
                 one arm; train on recordings of one robot model (re-import them with the same \
                 URDF)",
                first.path.display(),
                run.path.display()
            )));
        }
    }
    Ok(())
}

/// Refuses training data with a reading the arm cannot produce (beyond its URDF's limits) or a
/// non-finite one: a predictor trained on it learns the glitch, and its normalisation breaks.
fn refuse_out_of_range<'a>(
    chain: &Chain,
    runs: impl Iterator<Item = &'a RunData>,
) -> anyhow::Result<()> {
    for run in runs {
        let faults =
            copre_detector::stream::gate_faults(chain, run.meta.sample_period_secs, &run.samples);
        let bad = faults.iter().find(|(_, k)| {
            matches!(
                k,
                copre_detector::FaultKind::OutOfRange { .. } | copre_detector::FaultKind::NonFinite
            )
        });
        if let Some((i, kind)) = bad {
            let n = faults
                .iter()
                .filter(|(_, k)| std::mem::discriminant(k) == std::mem::discriminant(kind))
                .count();
            return Err(usage(anyhow::anyhow!(
                "{}: sample {} (t = {:.3} s): {kind}; {n} sample(s) like it. Training needs \
                 clean contact-free logs: cut or repair these samples (or fix the map's sign and \
                 scale) and train again",
                run.path.display(),
                i,
                run.samples[*i].state.t_secs
            )));
        }
    }
    Ok(())
}

/// Refuses a recording too short for the model to confirm any contact: "0 contact events"
/// for it would read as a clean run when nothing could have been detected.
pub(crate) fn check_long_enough(artifact: &ModelArtifact, run: &RunData) -> anyhow::Result<()> {
    let need = artifact.min_samples_to_confirm();
    let got = run.samples.len();
    if got < need {
        let c = &artifact.config;
        return Err(usage(anyhow::anyhow!(
            "{}: too short: {got} sample(s) with commands; the model needs at least {need} (a \
             window of L + H = {} samples for its first score, then K = {} scores to confirm a \
             contact)",
            run.path.display(),
            c.window.span(),
            c.confirm.k.max(1)
        )));
    }
    Ok(())
}

/// The chain of a recording's URDF.
pub(crate) fn chain_of(
    run: &RunData,
    base: Option<&str>,
    tip: Option<&str>,
    options: ChainOptions,
) -> anyhow::Result<Chain> {
    let urdf = run.urdf_text.as_deref().ok_or_else(|| {
        usage(anyhow::anyhow!(
            "{}: no /robot_description: the recording carries no URDF",
            run.path.display()
        ))
    })?;
    chain_from_urdf(
        urdf,
        &run.path.display().to_string(),
        &run.meta.robot,
        base,
        tip,
        options,
    )
}

/// The chain of `urdf` (read from `origin`) for a recording of `robot`: the known robots' base
/// and tip unless given, checked as `options` say.
pub(crate) fn chain_from_urdf(
    urdf: &str,
    origin: &str,
    robot: &str,
    base: Option<&str>,
    tip: Option<&str>,
    options: ChainOptions,
) -> anyhow::Result<Chain> {
    let (base, tip) = match (base, tip, robot) {
        (None, None, "g1_right_arm") => (
            Some(copre_robot::models::G1_BASE),
            Some(copre_robot::models::G1_TIP),
        ),
        (None, None, r) if r.starts_with("arx") => (
            Some(copre_robot::models::ARX_BASE),
            Some(copre_robot::models::ARX_TIP),
        ),
        (b, t, _) => (b, t),
    };
    Chain::from_urdf_str_with(urdf, origin, base, tip, options).map_err(|e| {
        // A base or tip the URDF lacks: say which URDF, and why those links were asked for.
        if let copre_robot::Error::LinkNotFound { .. } = e {
            let why = match robot {
                "g1_right_arm" => " (the G1 right arm's, from the recording's robot name)",
                r if r.starts_with("arx") => " (the ARX L5's, from the recording's robot name)",
                _ => "",
            };
            return usage(anyhow::anyhow!(
                "URDF {origin}: {e}; the chain's base and tip were {} and {}{why}: give the \
                 arm's own URDF, or name its links with --base and --tip",
                base.unwrap_or("its root"),
                tip.unwrap_or("its leaf")
            ));
        }
        usage(copre_tasks::cli::nonphysical_hint(e.into()))
    })
}

/// The check of the training logs' torques against the model before `copre train` trains
/// (see [`TrainArgs::ignore_model_check`]). Logs too short or too fast to check are said so.
fn model_check(chain: &Chain, runs: &[RunData], ignore: bool) -> anyhow::Result<()> {
    use crate::model_check::{Check, TRAIN_SCALE_TOLERANCE, Verdict};
    let logs: Vec<_> = runs
        .iter()
        .filter(|r| r.samples.first().map(|s| s.state.q_rad.len()) == Some(chain.dof()))
        .map(|r| {
            let states: Vec<_> = r.samples.iter().map(|s| s.state.clone()).collect();
            let contact = vec![false; states.len()];
            (states, contact)
        })
        .collect();
    let check = match Check::run_many(chain, &logs, false) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("note: the torque readings were not checked against the model: {e:#}");
            return Ok(());
        }
    };
    let names = chain.joint_names();
    let mut flipped = Vec::new();
    for (j, v) in check.verdicts(TRAIN_SCALE_TOLERANCE).iter().enumerate() {
        match v {
            Verdict::Flipped | Verdict::FrictionFlipped => flipped.push(names[j].clone()),
            Verdict::Scale(a) => eprintln!(
                "warning: {}'s torque reads {:.2} × the model's gravity torque on the slow \
                 stretches of the training logs; check the map's scale (`copre log check`)",
                names[j], a
            ),
            _ => {}
        }
    }
    for (j, v) in check.velocity.iter().enumerate() {
        if let Some(v) = v.filter(|v| v.contradicts()) {
            eprintln!(
                "warning: {}'s velocity reading in the training logs: {}; the model learns \
                 from it as it is (check the map's q̇ sign and unit: `copre log check`)",
                names[j],
                v.verdict()
            );
        }
    }
    if flipped.is_empty() {
        return Ok(());
    }
    let message = format!(
        "the training logs' torques read against the robot model on {} (a flipped sign: run \
         `copre log check` on the logs, or `copre import csv --check`, for the map lines that \
         fix it)",
        flipped.join(", ")
    );
    if ignore {
        eprintln!("warning: {message}; training anyway (--ignore-model-check)");
        Ok(())
    } else {
        Err(usage(anyhow::anyhow!(
            "{message}; --ignore-model-check trains anyway"
        )))
    }
}

/// `copre train`.
pub fn train(a: TrainArgs) -> anyhow::Result<ExitCode> {
    if a.epochs == 0 {
        return Err(usage(anyhow::anyhow!(
            "--epochs 0 would write an untrained model; give at least 1"
        )));
    }
    if a.horizon == Some(0) {
        return Err(usage(anyhow::anyhow!(
            "--horizon 0: the predictor looks at least 1 sample ahead; give at least 1"
        )));
    }
    if let Some(secs) = a
        .track_bias
        .filter(|s| !(s.is_finite() && *s > 0.0 && *s <= 1e6))
    {
        return Err(usage(anyhow::anyhow!(
            "--track-bias must be a time constant in (0, 1e6] s, got {secs}"
        )));
    }
    let files = resolve_inputs(&a.data).map_err(usage)?;
    let (mut tr, mut va) = (Vec::new(), Vec::new());
    let mut loose = Vec::new();
    for (path, role, kind) in files {
        match role {
            Some(Role::Train) => tr.push((path, kind)),
            Some(Role::Validation) => va.push((path, kind)),
            Some(_) => {}
            None => loose.push(path),
        }
    }
    // Recordings no manifest names (the user's own task logs, say) are split by file and join
    // the manifests' training and validation sets.
    if !loose.is_empty() {
        let (t, v) = split_by_file(&loose);
        tr.extend(t.into_iter().map(|p| (p, None)));
        va.extend(v.into_iter().map(|p| (p, None)));
    }
    if tr.is_empty() || va.is_empty() {
        return Err(usage(anyhow::anyhow!(
            "need training and validation recordings; got {} and {}",
            tr.len(),
            va.len()
        )));
    }
    {
        let mut inputs: Vec<&Path> = tr.iter().chain(&va).map(|(p, _)| p.as_path()).collect();
        inputs.extend(a.data.iter().map(PathBuf::as_path));
        copre_detector::artifact::check_model_output(&a.out, &inputs)
            .map_err(|e| usage(anyhow::anyhow!("--out {e}")))?;
    }
    refuse_contact_trials(&tr, "training")?;
    refuse_contact_trials(&va, "validation")?;
    let train_runs = read_runs(&tr)?;
    let val_runs = read_runs(&va)?;
    let options = ChainOptions::default().with_allow_nonphysical(a.allow_nonphysical);
    let chain = chain_of(&train_runs[0], a.base.as_deref(), a.tip.as_deref(), options)?;
    let payload = a.payload.and_then(PayloadFlag::load);
    let chain = match &payload {
        Some(p) => chain.with_payload(p),
        None => chain,
    };
    refuse_mixed_urdfs(train_runs.iter().chain(&val_runs))?;
    refuse_out_of_range(&chain, train_runs.iter().chain(&val_runs))?;
    model_check(&chain, &train_runs, a.ignore_model_check)?;
    let method: Method = a
        .method
        .parse()
        .map_err(|e| usage(anyhow::anyhow!("--method: {e}")))?;
    let windows = copre_detector::windows_for(&train_runs).map_err(usage)?;
    let cfg = MethodConfig {
        train: TrainConfig {
            seed: a.seed,
            max_epochs: a.epochs,
            patience: a.patience,
            state_exclusion: a.exclusion == "on",
            decoding: if a.decoding == "autoregressive" {
                copre_detector::nn::Decoding::Autoregressive
            } else {
                copre_detector::nn::Decoding::Direct
            },
            ..TrainConfig::default()
        },
        ..MethodConfig::default()
    }
    .with_windows(&windows, a.horizon);
    if let Some(source) = &cfg.windows_source {
        println!("windows: {source}");
    }
    let started = std::time::Instant::now();
    let epochs = trains_by_epochs(method);
    let bar = if epochs {
        indicatif::ProgressBar::new(cfg.train.max_epochs as u64)
    } else {
        // A model-based baseline is fitted in one pass: no epochs to count.
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:30} epoch {pos}/{len} {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let artifact = train_method(method, &train_runs, &val_runs, &cfg, &chain, &mut |e| {
        bar.set_position(e.epoch as u64);
        bar.set_message(format!(
            "train {:.5} val {:.5} (best {:.5}) {:.0} windows/s",
            e.train_loss, e.val_loss, e.best_val_loss, e.windows_per_sec
        ));
    })
    .map_err(|e| match e {
        copre_detector::Error::Data { .. } | copre_detector::Error::Unsupported { .. } => usage(e),
        other => anyhow::Error::new(other),
    })?;
    // Cleared, so that the summary below starts on a line of its own.
    bar.finish_and_clear();
    let mut artifact = artifact;
    artifact.config.allow_nonphysical_urdf = a.allow_nonphysical;
    artifact.config.payload = payload;
    let score = match a.score.as_str() {
        "joint" => Some(copre_detector::score::Aggregation::WhitenedNorm),
        "combined" => Some(copre_detector::score::Aggregation::Combined),
        _ => None,
    };
    let runs: Vec<&RunData> = train_runs.iter().collect();
    if let Some(aggregation) = score {
        artifact
            .set_aggregation(&chain, aggregation, &runs)
            .map_err(usage)?;
    }
    if let Some(secs) = a.track_bias {
        artifact
            .set_bias_tracking(&chain, Some(secs), &runs)
            .map_err(usage)?;
        if let Some(t) = &artifact.config.bias_tracking {
            println!(
                "bias tracking: time constant {:.1} s, frozen at scores ≥ {:.3} {} (the training \
                 runs' 99th percentile) and for {:.1} s after",
                t.time_constant_secs,
                t.freeze_score,
                crate::report::harness::score_unit(artifact.config.aggregation, None),
                t.hold_secs
            );
        }
    }
    let s = artifact.config.training.clone();
    artifact
        .save(&a.out)
        .with_context(|| format!("writing {}", a.out.display()))?;
    println!(
        "trained on {} windows ({} files), validated on {} windows ({} files)",
        s.train_windows,
        s.train_files.len(),
        s.validation_windows,
        s.validation_files.len()
    );
    if epochs {
        println!(
            "method {method}: trained {} in {:.1} s (seed {}); best validation loss {:.6} at \
             epoch {}",
            crate::report::figures::plural(s.epochs, "epoch"),
            started.elapsed().as_secs_f64(),
            s.seed,
            s.best_val_loss,
            s.best_epoch
        );
    } else {
        println!(
            "method {method}: fitted in {:.1} s (one pass over the training runs, nothing \
             iterated); validation loss {:.6}",
            started.elapsed().as_secs_f64(),
            s.best_val_loss
        );
    }
    let c = &artifact.config;
    match &c.residual.joint_space {
        Some(js) if c.aggregation == copre_detector::score::Aggregation::Combined => println!(
            "score: {}; 99th percentiles on the training runs: ‖f̂‖ {:.3} N, joint-space norm \
             {:.2}",
            c.aggregation.name(),
            js.force_scale_n,
            js.whitened_scale
        ),
        _ => println!("score: {}", c.aggregation.name()),
    }
    if let Some(p) = &c.payload {
        println!(
            "payload: {}, in the model's chain (--payload){}",
            copre_tasks::cli::payload_words(p),
            if method.uses_robot_model() {
                ""
            } else {
                "; the learned torques do not use it, the training logs' model check did"
            }
        );
    }
    println!("model written to {} (not calibrated yet)", a.out.display());
    Ok(ExitCode::SUCCESS)
}

/// The largest false-alarm budget `--rule fa-budget=` takes (exclusive).
const MAX_FA_BUDGET: f64 = 0.5;

pub(crate) fn parse_rule(text: &str) -> anyhow::Result<CalibrationRule> {
    if text == "zero-alarm" {
        return Ok(CalibrationRule::ZeroAlarm);
    }
    let bad = || {
        usage(anyhow::anyhow!(
            "--rule `{text}`: expected zero-alarm or fa-budget=P% (fa-budget=1%, say)"
        ))
    };
    let p = text.strip_prefix("fa-budget=").ok_or_else(bad)?;
    let (num, scale) = match p.strip_suffix('%') {
        Some(n) => (n, 0.01),
        None => (p, 1.0),
    };
    let v: f64 = num.parse().map_err(|_| bad())?;
    if scale == 1.0 && v >= 1.0 {
        return Err(usage(anyhow::anyhow!(
            "--rule `{text}`: a budget without `%` is a fraction below 1; write fa-budget={v}% \
             for {v} percent"
        )));
    }
    let budget = v * scale;
    if !(0.0..MAX_FA_BUDGET).contains(&budget) {
        return Err(usage(anyhow::anyhow!(
            "--rule `{text}`: expected a false-alarm budget from 0 % up to (not including) \
             {:.0} %; a detector alarming that often tells nothing",
            100.0 * MAX_FA_BUDGET
        )));
    }
    Ok(CalibrationRule::FaBudget { budget })
}

/// Puts `flag`'s load (or none) into `artifact` in place of the model's, saying so, and what
/// it changes: only a model-based method's torques.
pub(crate) fn use_payload(artifact: &mut ModelArtifact, flag: Option<PayloadFlag>) {
    let Some(flag) = flag else {
        return;
    };
    let describe = |p: Option<copre_robot::Payload>| {
        p.map_or_else(
            || "none".to_owned(),
            |p| copre_tasks::cli::payload_words(&p),
        )
    };
    let c = &mut artifact.config;
    let before = describe(c.payload);
    c.payload = flag.load();
    let method = c.method;
    let effect = if method.uses_robot_model() {
        format!("the {method} baseline's model torques include it")
    } else {
        format!(
            "it changes nothing the {method} method scores with (its torques are learned from \
             the recordings; the payload enters only a model-based method's torques)"
        )
    };
    eprintln!(
        "payload: {} (--payload; the model had {before}); {effect}",
        describe(c.payload)
    );
}

/// `copre calibrate`.
pub fn calibrate(a: CalibrateArgs) -> anyhow::Result<ExitCode> {
    let rule = parse_rule(&a.rule)?;
    let mut artifact = ModelArtifact::load(&a.model).map_err(usage)?;
    // The threshold is written into the model's config.json: refuse a folder that takes no
    // files before the calibration runs are read.
    copre_robot::output::check_folder_writable(
        &a.model.join(copre_detector::artifact::CONFIG_FILE),
    )
    .map_err(|m| usage(anyhow::anyhow!("--model {}: {m}", a.model.display())))?;
    use_payload(&mut artifact, a.payload);
    let chain = artifact.chain().map_err(usage)?;
    let files = resolve_inputs(&a.data).map_err(usage)?;
    // From manifests, the calibration role; recordings no manifest names, all of them.
    let chosen: Vec<(PathBuf, Option<String>)> = files
        .into_iter()
        .filter(|(_, r, _)| r.is_none() || *r == Some(Role::Calibration))
        .map(|(p, _, k)| (p, k))
        .collect();
    if chosen.is_empty() {
        return Err(usage(anyhow::anyhow!("no calibration recordings")));
    }
    refuse_contact_trials(&chosen, "calibration")?;
    let runs = read_runs(&chosen)?;
    for r in &runs {
        artifact
            .check_joints(&r.path, &r.meta.joint_names)
            .map_err(usage)?;
        artifact
            .check_rate(&r.path, r.meta.sample_period_secs)
            .map_err(usage)?;
    }
    let mut sets: Vec<(String, Vec<&RunData>)> = Vec::new();
    for r in &runs {
        let name = r.kind.clone().unwrap_or_else(|| "all".to_owned());
        match sets.iter_mut().find(|(n, _)| *n == name) {
            Some((_, v)) => v.push(r),
            None => sets.push((name, vec![r])),
        }
    }
    warn_unlike_training(&artifact, &chain, &runs)?;
    let record = artifact
        .calibrate(&chain, &sets, rule)
        .map_err(usage)?
        .clone();
    artifact.save_config(&a.model)?;
    let unit = artifact_score_unit(&artifact);
    println!(
        "threshold γ = {} (rule {rule}: {})",
        with_unit(record.gamma, 6, unit),
        crate::report::figures::rule_words(&rule.to_string())
    );
    for (name, fa) in &record.fa_t_per_set {
        println!(
            "  calibration set {name}: FA_t = {:.4} % of its monitored time in confirmed alarm \
             at γ",
            fa * 100.0
        );
    }
    if let Some(p) = &record.predicted {
        print_prediction(p);
    }
    Ok(ExitCode::SUCCESS)
}

/// What the calibration predicts for new contact-free data, and its warnings.
fn print_prediction(p: &FaPrediction) {
    if p.resamples == 0 {
        println!(
            "  no prediction for new contact-free data: {} segment(s) of {:.0} s are too few to \
             resample ({:.0} s monitored); calibrate on longer runs",
            p.segments, p.segment_secs, p.monitored_secs
        );
        for w in &p.warnings {
            println!("  warning: {w}");
        }
        return;
    }
    println!(
        "  expected on new contact-free data like these: FA_t {:.3} % (95 % interval {:.3}–{:.3} %), \
         {:.1} alarms per hour (95 % interval {:.1}–{:.1} per hour)",
        100.0 * p.fa_t,
        100.0 * p.fa_t_interval.0,
        100.0 * p.fa_t_interval.1,
        p.alarms_per_hour,
        p.alarms_per_hour_interval.0,
        p.alarms_per_hour_interval.1
    );
    println!(
        "    (out-of-bag bootstrap: {} resamples of {} segments of {:.0} s, {:.0} s monitored; \
         it cannot foresee drift: calibrate again when the arm, its load or its motions change)",
        p.resamples, p.segments, p.segment_secs, p.monitored_secs
    );
    for w in &p.warnings {
        println!("  warning: {w}");
    }
}

/// `copre detect`.
pub fn detect(a: DetectArgs) -> anyhow::Result<ExitCode> {
    if let Some(out) = &a.out {
        let model = copre_tasks::model_files(&a.model);
        copre_tasks::check_output("--out", out, &[&a.file, &model[0], &model[1]])?;
    }
    let mut artifact = ModelArtifact::load(&a.model).map_err(usage)?;
    use_payload(&mut artifact, a.payload);
    let gamma = artifact
        .config
        .calibration
        .as_ref()
        .map(|c| c.gamma)
        .ok_or_else(|| {
            usage(anyhow::anyhow!(
                "{}: not calibrated; run `copre calibrate`",
                a.model.display()
            ))
        })?;
    let chain = artifact.chain().map_err(usage)?;
    let run = RunData::read(&a.file, None).map_err(usage)?;
    artifact
        .check_joints(&run.path, &run.meta.joint_names)
        .map_err(usage)?;
    if let Some(note) = description_note(&artifact, &chain, &run) {
        eprintln!("note: {note}");
    }
    check_long_enough(&artifact, &run)?;
    artifact
        .check_rate(&run.path, run.meta.sample_period_secs)
        .map_err(usage)?;
    let outs = evaluate_run(&artifact, &chain, &run.samples)?;
    let unit = artifact_score_unit(&artifact);
    let mut faults = 0;
    // Confirmed stretches (start, end, peak normalised score, f̂ at the peak), merged below.
    let mut stretches: Vec<(f64, f64, f64, [f64; 3])> = Vec::new();
    let mut current: Option<(f64, f64, [f64; 3])> = None;
    let mut end_event = |start: f64, end: f64, peak: f64, f: [f64; 3]| {
        stretches.push((start, end, peak, f));
    };
    let mut last_t = 0.0;
    // The fault and event lines, printed in time order once the run is read.
    let mut lines: Vec<(f64, String)> = Vec::new();
    // A run of faulty samples prints one line: its span and the first sample's fault.
    let mut fault_run: Option<(f64, copre_detector::FaultKind)> = None;
    // Where a reading was already frozen or stuck when its fault was flagged (the gate needs a
    // quarter to half a second to tell a frozen reading): a contact confirmed in such a span is
    // the frozen reading's, not a contact.
    let mut stale_spans: Vec<(f64, f64)> = Vec::new();
    for o in &outs {
        if let Decision::Fault(
            copre_detector::FaultKind::Frozen { secs, .. }
            | copre_detector::FaultKind::StuckJoint { secs, .. },
        ) = o.decision
        {
            stale_spans.push((o.t_secs - secs, o.t_secs));
        }
        match (o.decision, fault_run) {
            (Decision::Fault(kind), None) => {
                faults += 1;
                fault_run = Some((o.t_secs, kind));
            }
            (Decision::Fault(_), Some(_)) => faults += 1,
            (_, Some((start, kind))) => {
                lines.push((
                    start,
                    format!(
                        "fault {start:.3} s – {last_t:.3} s: {kind}; no contact is scored meanwhile"
                    ),
                ));
                fault_run = None;
            }
            (_, None) => {}
        }
        match (o.decision, &mut current) {
            (Decision::Contact, None) => {
                current = Some((
                    o.t_secs,
                    o.normalized.unwrap_or(0.0),
                    o.force_world_n.unwrap_or_default(),
                ))
            }
            (Decision::Contact, Some((_, peak, f))) => {
                if let Some(n) = o.normalized.filter(|n| n > peak) {
                    *peak = n;
                    *f = o.force_world_n.unwrap_or_default();
                }
            }
            (_, Some((start, peak, f))) => {
                let (s, p, ff) = (*start, *peak, *f);
                current = None;
                end_event(s, last_t, p, ff);
            }
            _ => {}
        }
        last_t = o.t_secs;
    }
    if let Some((s, p, f)) = current {
        end_event(s, last_t, p, f);
    }
    if let Some((start, kind)) = fault_run {
        lines.push((
            start,
            format!("fault {start:.3} s – {last_t:.3} s: {kind}; no contact is scored meanwhile"),
        ));
    }
    let (events, retracted): (Vec<Event>, Vec<Event>) = merge_events(&stretches, a.merge_secs)
        .into_iter()
        .partition(|e| {
            !stale_spans
                .iter()
                .any(|&(a, b)| e.start_secs >= a && e.start_secs <= b)
        });
    for e in &retracted {
        lines.push((
            e.start_secs,
            format!(
                "retracted {:.3} s – {:.3} s: confirmed while a reading was already frozen (a \
                 fault flagged just after); not counted as a contact",
                e.start_secs, e.end_secs
            ),
        ));
    }
    // NEXT and the joint-space scores estimate no force at the tool: say so, not (0, 0, 0) N.
    let estimates_force = outs.iter().any(|o| o.force_world_n.is_some());
    for e in &events {
        let f = e.force_n;
        let force = if estimates_force {
            format!("f̂ at the peak ({:.2}, {:.2}, {:.2}) N", f[0], f[1], f[2])
        } else {
            "no f̂ (this method scores joint torques, not a force at the tool)".to_owned()
        };
        let link = likely_link_at(&artifact, &chain, &run.samples, e.start_secs)
            .map(|l| {
                let (what, at) = if l.body + 1 == chain.dof() {
                    (format!("the end effector ({})", l.link), "the tool")
                } else {
                    (l.link.clone(), "its middle")
                };
                format!(
                    "; likely on {what} (a force of {:.2} N at {at} explains {:.0} % of the \
                     weighted residual at the confirmation)",
                    l.force_n.norm(),
                    100.0 * l.explained
                )
            })
            .unwrap_or_default();
        let merged = if e.parts > 1 {
            format!(
                "; {} confirmations merged (the score dipped below γ for at most {:.2} s)",
                e.parts, e.longest_gap_secs
            )
        } else {
            String::new()
        };
        lines.push((
            e.start_secs,
            format!(
                "contact {:.3} s – {:.3} s ({:.2} s): peak score {} = {:.2} × γ, \
                 {force}{link}{merged}",
                e.start_secs,
                e.end_secs,
                e.end_secs - e.start_secs,
                with_unit(e.peak_normalized * gamma, 3, unit),
                e.peak_normalized,
            ),
        ));
    }
    lines.sort_by(|x, y| x.0.total_cmp(&y.0));
    for (_, line) in &lines {
        println!("{line}");
    }
    println!(
        "{} contact event(s), {faults} faulty sample(s); threshold γ = {}; confirmations less \
         than {} s apart are one event (--merge-secs), so separate events were at least that \
         long below γ",
        events.len(),
        with_unit(gamma, 6, unit),
        a.merge_secs
    );
    if let Some(note) = long_event_note(&events, &run.samples, &a.file) {
        println!("{note}");
    }
    if let Some(out) = &a.out {
        write_output(out, &a.file, &outs, gamma)?;
        println!("wrote {}", out.display());
    }
    Ok(ExitCode::SUCCESS)
}

/// A note when one event covers more than half of a recording of at least 5 s: a contact
/// rarely lasts that long, while a torque sign or scale unlike the training logs' (or another
/// arm's readings) puts the residual off from the start and keeps it there.
fn long_event_note(
    events: &[Event],
    samples: &[copre_robot::Sample],
    file: &std::path::Path,
) -> Option<String> {
    let (first, last) = (samples.first()?.state.t_secs, samples.last()?.state.t_secs);
    let span = last - first;
    let e = events
        .iter()
        .max_by(|a, b| (a.end_secs - a.start_secs).total_cmp(&(b.end_secs - b.start_secs)))?;
    let share = (e.end_secs - e.start_secs) / span;
    (span >= 5.0 && share > 0.5).then(|| {
        format!(
            "note: the event at {:.3} s lasts {:.0} % of the recording; a contact rarely lasts \
             that long, while a torque sign or scale unlike the training logs' looks like this: \
             `copre log check {}` compares the torques with the URDF's gravity model",
            e.start_secs,
            100.0 * share,
            file.display()
        )
    })
}

/// The link whose force best explains the residual at the first sample at or after `t_secs`
/// ([`copre_detector::isolate::likely_link`]), from the model's prediction over the window ending
/// there; `None` before a full window.
fn likely_link_at(
    artifact: &ModelArtifact,
    chain: &copre_robot::Chain,
    samples: &[copre_robot::Sample],
    t_secs: f64,
) -> Option<copre_detector::isolate::LinkFit> {
    let i = samples.partition_point(|s| s.state.t_secs < t_secs);
    let r = copre_detector::stream::residual_at(artifact, samples, i).ok()??;
    likely_link_of(artifact, chain, &samples[i].state.q_rad, &r)
}

/// The likely link of residual `r_nm` at `q`, weighted by the model's residual σ and fitted
/// with its damping ([`copre_detector::isolate::likely_link`]).
pub(crate) fn likely_link_of(
    artifact: &ModelArtifact,
    chain: &copre_robot::Chain,
    q: &[f64],
    r_nm: &[f64],
) -> Option<copre_detector::isolate::LinkFit> {
    copre_detector::isolate::likely_link(
        chain,
        q,
        r_nm,
        &artifact.config.residual.sigma_nm,
        artifact.config.damping,
    )
}

/// One contact event of `copre detect`: confirmed stretches less than the merge gap apart.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Event {
    /// First confirmed sample, s.
    pub start_secs: f64,
    /// Last confirmed sample, s.
    pub end_secs: f64,
    /// Highest score / γ.
    pub peak_normalized: f64,
    /// f̂ at the peak, N.
    pub force_n: [f64; 3],
    /// Confirmed stretches merged into it.
    pub parts: usize,
    /// The longest unconfirmed gap inside it, s.
    pub longest_gap_secs: f64,
}

/// Merges confirmed stretches `(start, end, peak, f̂)` (in time order) whose gap, from one's
/// end to the next one's start, is shorter than `merge_secs`.
pub(crate) fn merge_events(stretches: &[(f64, f64, f64, [f64; 3])], merge_secs: f64) -> Vec<Event> {
    let mut out: Vec<Event> = Vec::new();
    for &(start, end, peak, f) in stretches {
        match out.last_mut() {
            Some(e) if start - e.end_secs < merge_secs => {
                e.longest_gap_secs = e.longest_gap_secs.max(start - e.end_secs);
                e.end_secs = end;
                e.parts += 1;
                if peak > e.peak_normalized {
                    e.peak_normalized = peak;
                    e.force_n = f;
                }
            }
            _ => out.push(Event {
                start_secs: start,
                end_secs: end,
                peak_normalized: peak,
                force_n: f,
                parts: 1,
                longest_gap_secs: 0.0,
            }),
        }
    }
    out
}

fn write_output(
    out: &Path,
    source: &Path,
    outs: &[copre_detector::DetectorOutput],
    gamma: f64,
) -> anyhow::Result<()> {
    let mut w =
        RecordingWriter::create_copy(out, source, |t| !t.starts_with("/copre/")).map_err(usage)?;
    // Decision codes on /copre/decision: -1 warming up, 0 no contact, 1 contact, 2 fault.
    for o in outs
        .iter()
        .filter(|o| o.t_secs.is_finite() && o.t_secs >= 0.0)
    {
        let (s, n) = (
            o.score.unwrap_or(f64::NAN),
            o.normalized.unwrap_or(f64::NAN),
        );
        w.write_float64_array(
            "/copre/score",
            o.t_secs,
            &[s, n, gamma],
            &["score", "normalized", "gamma"],
        )?;
        if let Some(f) = o.force_world_n {
            w.write_vector3_stamped("/copre/force", o.t_secs, "world", f)?;
            w.write_float64_array("/copre/force_xyz", o.t_secs, &f, &["x", "y", "z"])?;
        }
        let code = match o.decision {
            Decision::WarmingUp => -1.0,
            Decision::NoContact => 0.0,
            Decision::Contact => 1.0,
            Decision::Fault(_) => 2.0,
        };
        w.write_float64_array("/copre/decision", o.t_secs, &[code], &["decision"])?;
    }
    w.finish()?;
    Ok(())
}

/// What to tell a user whose recording carries a `/robot_description` other than the model's
/// URDF: the model's chain is what `detect` uses, so another arm's description, or text that is
/// no URDF, is worth a word (`log check` refuses such files); `None` when it is the model's or
/// absent.
fn description_note(artifact: &ModelArtifact, chain: &Chain, run: &RunData) -> Option<String> {
    let text = run.urdf_text.as_deref()?;
    if text == artifact.config.urdf_text {
        return None;
    }
    let file = run.path.display();
    let c = &artifact.config;
    Some(
        match Chain::from_urdf_str(
            text,
            "its /robot_description",
            Some(&c.base_link),
            Some(&c.tip_link),
        ) {
            Err(e) => format!(
                "{file}'s /robot_description is not a URDF of this arm copre reads ({e}); the \
                 model's URDF is used"
            ),
            Ok(other) if other.joint_names() != chain.joint_names() => format!(
                "{file}'s /robot_description describes another arm (`{}`, joints {}) than the \
                 model's (`{}`); the model's URDF is used",
                other.robot_name(),
                other.joint_names().join(", "),
                chain.robot_name()
            ),
            Ok(_) => format!(
                "{file}'s /robot_description differs from the model's URDF (another version of \
                 the arm's description?); the model's URDF is used"
            ),
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stretches_closer_than_the_gap_are_one_event_with_its_peak() {
        let f = |x: f64| [x, 0.0, 0.0];
        let stretches = [
            (1.0, 1.5, 2.0, f(1.0)),
            (1.6, 2.0, 3.0, f(2.0)),
            (3.0, 3.2, 1.5, f(3.0)),
        ];
        let e = merge_events(&stretches, 0.5);
        assert_eq!(e.len(), 2);
        assert_eq!((e[0].start_secs, e[0].end_secs, e[0].parts), (1.0, 2.0, 2));
        assert_eq!((e[0].peak_normalized, e[0].force_n), (3.0, f(2.0)));
        assert!((e[0].longest_gap_secs - 0.1).abs() < 1e-12);
        assert_eq!((e[1].start_secs, e[1].parts), (3.0, 1));
        // A gap of 0 keeps every stretch apart.
        assert_eq!(merge_events(&stretches, 0.0).len(), 3);
    }

    #[test]
    fn the_spread_ratio_is_the_robust_sigma_over_the_training_sigma() {
        // Joint 0 alternates ±0.2 N·m around 0 (robust σ 0.2 × 1.4826), joint 1 is quiet
        // but for one outlier, which the median ignores.
        let residuals: Vec<(usize, Vec<f64>)> = (0..101)
            .map(|i| {
                let a = if i % 2 == 0 { 0.2 } else { -0.2 };
                (i, vec![a, if i == 50 { 100.0 } else { 0.01 }])
            })
            .collect();
        let r = spread_ratios(&[0.05, 0.01], &residuals);
        assert!((r[0] - 1.4826 * 0.2 / 0.05).abs() < 1e-9, "{r:?}");
        assert!((r[1] - 1.4826).abs() < 1e-9, "{r:?}");
        assert!(r[0] > UNLIKE_TRAINING_RATIO && r[1] < UNLIKE_TRAINING_RATIO);
        assert!(spread_ratios(&[0.05], &[]).is_empty());
    }

    #[test]
    fn only_the_learned_predictors_train_by_epochs() {
        assert!(trains_by_epochs(Method::Copre) && trains_by_epochs(Method::Next));
        assert!(!trains_by_epochs(Method::Dynamics) && !trains_by_epochs(Method::Momentum));
    }
}
