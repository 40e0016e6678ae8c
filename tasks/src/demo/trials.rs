//! `--trials N`: one detector over N randomised scenes, and the table of detectors it prints.

use std::process::ExitCode;
use std::time::Instant;

use super::detector::{DetectorChoice, LoadedModel};

/// What the trials table needs of an episode's summary.
pub trait TaskSummary {
    /// The task succeeded.
    fn success(&self) -> bool;
    /// The scene was harmed (the cup tipped, a book tilted).
    fn harmed(&self) -> bool;
    /// Attempts started.
    fn attempts(&self) -> usize;
    /// The largest contact force on the arm (engine truth), N.
    fn peak_contact_force_n(&self) -> f64;
    /// One line for the progress log.
    fn line(&self) -> String;
}

/// One row of the table.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialRow {
    /// The detector.
    pub detector: DetectorChoice,
    /// Scenes run.
    pub trials: usize,
    /// Scenes that succeeded.
    pub successes: usize,
    /// Scenes harmed.
    pub harmed: usize,
    /// Mean attempts per scene.
    pub mean_attempts: f64,
    /// Mean of the scenes' peak contact forces, N.
    pub mean_peak_force_n: f64,
    /// Wall time of all scenes, s.
    pub wall_secs: f64,
}

/// Runs `episode(seed)` for `trials` consecutive seeds from `first_seed`, logging each summary's
/// line on stderr.
///
/// # Errors
/// The first episode error.
pub fn run_trials<S: TaskSummary>(
    detector: DetectorChoice,
    first_seed: u64,
    trials: usize,
    mut episode: impl FnMut(u64) -> anyhow::Result<S>,
) -> anyhow::Result<TrialRow> {
    let start = Instant::now();
    let mut row = TrialRow {
        detector,
        trials,
        successes: 0,
        harmed: 0,
        mean_attempts: 0.0,
        mean_peak_force_n: 0.0,
        wall_secs: 0.0,
    };
    for k in 0..trials {
        let summary = episode(first_seed + k as u64)?;
        eprintln!("{}", summary.line());
        row.successes += usize::from(summary.success());
        row.harmed += usize::from(summary.harmed());
        row.mean_attempts += summary.attempts() as f64;
        row.mean_peak_force_n += summary.peak_contact_force_n();
    }
    if trials > 0 {
        row.mean_attempts /= trials as f64;
        row.mean_peak_force_n /= trials as f64;
    }
    row.wall_secs = start.elapsed().as_secs_f64();
    Ok(row)
}

/// Prints the table of `models` (one row each, `harm` naming the harm column), and returns
/// exit code 0 when every scene of every row succeeded, else 1.
///
/// # Errors
/// The first episode error.
pub fn print_table(
    models: &[LoadedModel],
    harm: &str,
    mut row_of: impl FnMut(&LoadedModel) -> anyhow::Result<TrialRow>,
) -> anyhow::Result<ExitCode> {
    println!("| detector | trials | success | {harm} | attempts | peak force N | wall s |");
    println!("|---|---|---|---|---|---|---|");
    let mut all_ok = true;
    for model in models {
        let row = row_of(model)?;
        all_ok &= row.successes == row.trials;
        let pct = |n: usize| 100.0 * n as f64 / row.trials.max(1) as f64;
        println!(
            "| {} | {} | {:.0} % | {:.0} % | {:.2} | {:.2} | {:.1} |",
            row.detector.name(),
            row.trials,
            pct(row.successes),
            pct(row.harmed),
            row.mean_attempts,
            row.mean_peak_force_n,
            row.wall_secs
        );
    }
    Ok(if all_ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
