//! `copre ablate --study NAME`: one panel of the paper's ablation figure (Q2), with the
//! benchmark's data, splits, calibration and outputs. Each variant changes one factor; variants
//! that share a trained model (aggregations, windows, calibration budgets) score the same
//! frozen predictor.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context as _;
use clap::{Args, ValueEnum};
use copre_detector::calibrate::CalibrationRule;
use copre_detector::method::Method;
use copre_detector::nn::Decoding;
use copre_detector::score::Aggregation;
use copre_detector::temporal::TemporalFilter;
use copre_sim::RobotKind;

use crate::cmd_benchmark::{
    BenchProfile, RobotArg, data_rows, prepare_data, settings, standard_notes, this_command,
};
use crate::report::harness::{G1_WINDOW_SECS, ModelSpec, Variant, label_of};
use crate::report::results::{RESULTS_FORMAT, RESULTS_VERSION, Results, Timing};
use crate::usage;

/// The ablation studies (the panels of the paper's ablation figure).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Study {
    /// (a) State exclusion on/off × weighted Jacobian / standardised norm.
    ExclusionAggregation,
    /// (b) Standardised norm, unweighted and weighted Jacobian.
    NoiseWeighting,
    /// (c) State exclusion on/off at H = 2, 3, 4.
    ExclusionHorizon,
    /// (d) G1 evaluation window 0.10, 0.25, 0.50 s (fixed thresholds).
    G1Window,
    /// (e) Prediction horizon H = 1–5.
    Horizon,
    /// (f) Predictor family: persistence, ridge, MLP, GRU, transformer.
    Family,
    /// (g) Direct vs autoregressive multi-step prediction.
    Autoregressive,
    /// (g) Instantaneous vs fast-transient / slow-sustained temporal filtering.
    TemporalFilter,
    /// Calibration FA_t budget sweep with frozen predictors.
    CalibrationBudget,
}

impl Study {
    fn name(self) -> String {
        self.to_possible_value()
            .map(|v| v.get_name().to_owned())
            .unwrap_or_default()
    }
}

/// Arguments of `copre ablate`.
#[derive(Debug, Args)]
pub struct AblateArgs {
    /// Which robot.
    #[arg(long, value_enum)]
    pub robot: RobotArg,
    /// The study.
    #[arg(long, value_enum)]
    pub study: Study,
    /// How much to run.
    #[arg(long, value_enum, default_value = "quick")]
    pub profile: BenchProfile,
    /// Model seeds, comma-separated (default: the profile's).
    #[arg(long, value_delimiter = ',')]
    pub seeds: Option<Vec<u64>>,
    /// Reuse this recording folder instead of recording into OUT/data.
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// The simulated robot instance when recording.
    #[arg(long, default_value_t = 7)]
    pub instance_seed: u64,
    /// Recording threads (default: all cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Output folder (default: `ablate-<robot>-<study>`).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

fn copre_variant(name: &str, label: &str, description: &str) -> Variant {
    let mut v = Variant::method(Method::Copre, description);
    v.name = name.to_owned();
    v.label = label.to_owned();
    v
}

fn with_model(mut v: Variant, horizon: usize, state_exclusion: bool) -> Variant {
    v.model = ModelSpec {
        method: Method::Copre,
        horizon,
        state_exclusion,
        decoding: Decoding::Direct,
    };
    v
}

/// The variants of a study for a robot.
///
/// # Errors
/// A usage error for a study that does not apply to the robot or needs what is not built.
pub fn variants(study: Study, robot: RobotKind) -> anyhow::Result<Vec<Variant>> {
    let onoff = |x: bool| if x { "on" } else { "off" };
    Ok(match study {
        Study::ExclusionAggregation => {
            let mut v = Vec::new();
            for excl in [false, true] {
                for (agg, tag, label) in [
                    (Aggregation::WeightedJacobian, "wjac", "W. Jac."),
                    (Aggregation::StandardizedNorm, "stdnorm", "Std. norm"),
                ] {
                    let mut x = with_model(
                        copre_variant(
                            &format!("excl-{}-{tag}", onoff(excl)),
                            &format!("exclusion {} / {label}", onoff(excl)),
                            "transformer, H = 3; the named state exclusion and aggregation",
                        ),
                        3,
                        excl,
                    );
                    x.aggregation = Some(agg);
                    v.push(x);
                }
            }
            v
        }
        Study::NoiseWeighting => [
            (
                Aggregation::StandardizedNorm,
                "stdnorm",
                "Std. norm",
                "‖D_σ⁻¹ r‖",
            ),
            (
                Aggregation::UnweightedJacobian,
                "ujac",
                "U. Jac.",
                "damped Jacobian fit with every σ = 1",
            ),
            (
                Aggregation::WeightedJacobian,
                "wjac",
                "W. Jac.",
                "noise-weighted damped Jacobian fit (CoPRE)",
            ),
        ]
        .into_iter()
        .map(|(agg, tag, label, d)| {
            let mut x = copre_variant(tag, label, &format!("CoPRE's predictor; score {d}"));
            x.aggregation = Some(agg);
            x
        })
        .collect(),
        Study::ExclusionHorizon => {
            let mut v = Vec::new();
            for h in 2..=4 {
                for excl in [false, true] {
                    v.push(with_model(
                        copre_variant(
                            &format!("h{h}-excl-{}", onoff(excl)),
                            &format!("H = {h}, exclusion {}", onoff(excl)),
                            "transformer with the weighted Jacobian score",
                        ),
                        h,
                        excl,
                    ));
                }
            }
            v
        }
        Study::G1Window => {
            if robot != RobotKind::G1 {
                return Err(usage(anyhow::anyhow!(
                    "study g1-window is the G1's (the ARX window runs to the push end); use --robot g1"
                )));
            }
            [0.10, 0.25, G1_WINDOW_SECS]
                .into_iter()
                .map(|w| {
                    let mut x = copre_variant(
                        &format!("window-{:03.0}ms", w * 1000.0),
                        &format!("{w:.2} s"),
                        "CoPRE with fixed thresholds; only the evaluation window changes",
                    );
                    x.g1_window_secs = Some(w);
                    x
                })
                .collect()
        }
        Study::Horizon => (1..=5)
            .map(|h| {
                with_model(
                    copre_variant(
                        &format!("h{h}"),
                        &format!("H = {h}"),
                        "transformer with state exclusion and the weighted Jacobian score",
                    ),
                    h,
                    true,
                )
            })
            .collect(),
        Study::Family => Method::FAMILIES
            .into_iter()
            .map(|m| {
                let mut x = Variant::method(
                    m,
                    "L = 20 history samples, H = 3 command input, full-state targets, the \
                     weighted Jacobian score and K = 3",
                );
                x.label = label_of(m).to_owned();
                x
            })
            .collect(),
        Study::Autoregressive => [Decoding::Direct, Decoding::Autoregressive]
            .into_iter()
            .map(|decoding| {
                let (tag, label, d) = match decoding {
                    Decoding::Direct => ("direct", "Direct", "all H steps decoded at once"),
                    Decoding::Autoregressive => (
                        "autoregressive",
                        "Autoregressive",
                        "one step at a time, feeding back its own predicted state",
                    ),
                };
                let mut x = with_model(
                    copre_variant(tag, label, &format!("CoPRE's transformer, {d}")),
                    3,
                    true,
                );
                x.model.decoding = decoding;
                x
            })
            .collect(),
        Study::TemporalFilter => [
            TemporalFilter::Instantaneous,
            TemporalFilter::paper_fast(),
            TemporalFilter::paper_slow(),
        ]
        .into_iter()
        .map(|filter| {
            let (label, d) = match filter {
                TemporalFilter::Instantaneous => ("Instantaneous", "each sample scored on its own"),
                TemporalFilter::Fast { .. } => (
                    "Fast transient",
                    "f̂ minus its 0.35 s exponential reference, squared deviation smoothed over \
                     0.1 s, square root; divided by its 99th percentile on the training runs",
                ),
                TemporalFilter::Slow { .. } => (
                    "Slow sustained",
                    "f̂ smoothed over 0.3 s before its norm; divided by its 99th percentile on \
                     the training runs",
                ),
            };
            let mut x = copre_variant(filter.name(), label, &format!("CoPRE, {d}"));
            if filter != TemporalFilter::Instantaneous {
                x.temporal = Some(filter);
            }
            x
        })
        .collect(),
        Study::CalibrationBudget => {
            let budgets: &[f64] = match robot {
                RobotKind::Arx => &[0.0, 0.001, 0.005, 0.01],
                RobotKind::G1 => &[0.001, 0.01, 0.02, 0.05, 0.1],
            };
            budgets
                .iter()
                .map(|&b| {
                    let mut x = copre_variant(
                        &format!("budget-{:05.1}pct", b * 100.0).replace('.', "p"),
                        &format!("FA_t budget {} %", b * 100.0),
                        "CoPRE's frozen predictor; thresholds at the named calibration budget",
                    );
                    x.rule = Some(if b == 0.0 {
                        CalibrationRule::ZeroAlarm
                    } else {
                        CalibrationRule::FaBudget { budget: b }
                    });
                    x
                })
                .collect()
        }
    })
}

/// `copre ablate`.
pub fn run(a: AblateArgs) -> anyhow::Result<ExitCode> {
    let start = Instant::now();
    let robot: RobotKind = a.robot.into();
    let variants = variants(a.study, robot)?;
    let seeds = a.seeds.clone().unwrap_or_else(|| a.profile.seeds());
    if seeds.is_empty() {
        return Err(usage(anyhow::anyhow!("--seeds: give at least one seed")));
    }
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("ablate-{}-{}", robot.name(), a.study.name())));
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let prep = prepare_data(
        robot,
        a.profile,
        a.instance_seed,
        a.jobs,
        a.data.as_deref(),
        &out,
    )?;
    let ds = &prep.dataset;
    let budget = a.profile.budget();
    let (methods, train_secs, evaluate_secs) =
        crate::report::harness::run_variants(ds, &variants, &seeds, budget)?;
    let mut notes = standard_notes(ds);
    if a.study == Study::CalibrationBudget {
        notes.push(
            "Budget sweep: the variants differ only in the calibration rule; each rule is \
             applied to the task-matched and broad calibration sets separately."
                .to_owned(),
        );
    }
    let mut results = Results {
        format: RESULTS_FORMAT.to_owned(),
        version: RESULTS_VERSION,
        kind: "ablate".to_owned(),
        study: Some(a.study.name()),
        robot: robot.name().to_owned(),
        profile: a.profile.name().to_owned(),
        seeds,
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
            total_secs: start.elapsed().as_secs_f64(),
        },
        methods,
        notes,
        rate_plot: None,
    };
    crate::report::write_outputs(&out, &mut results)?;
    for m in &results.methods {
        for c in &m.calibrations {
            println!(
                "{:<28} {:<8} F90 {:>5} N  recall {:>5} %  broad FA_t {} %",
                m.label,
                c.name,
                c.f90.to_string(),
                crate::report::markdown::pct1(c.recall.recall),
                crate::report::markdown::pct2(c.fa_t_broad),
            );
        }
    }
    println!("wrote {}", out.join("report.md").display());
    Ok(ExitCode::SUCCESS)
}
