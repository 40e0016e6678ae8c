//! `--trials N`: one detector over N randomised scenes, and the table of detectors it prints,
//! with each success rate's 95 % Wilson interval.

use std::time::Instant;

use super::models::{DetectorChoice, LoadedModel};

/// What the trials table needs of an episode's summary.
pub trait TaskSummary {
    /// The task succeeded.
    fn success(&self) -> bool;
    /// The scene was harmed (the cup tipped, a book tilted).
    fn harmed(&self) -> bool;
    /// Attempts started.
    fn attempts(&self) -> usize;
    /// The largest contact force on the arm (simulator truth), N.
    fn peak_contact_force_n(&self) -> Option<f64>;
    /// How far the placed object ended from the goal, m (tasks that have one).
    fn goal_offset_m(&self) -> Option<f64>;
    /// One line for the progress log.
    fn line(&self) -> String;
}

/// The 95 % Wilson score interval of `successes` out of `n`, as fractions.
pub fn wilson_95(successes: usize, n: usize) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let z = 1.959_963_984_540_054_f64;
    let nf = n as f64;
    let p = successes as f64 / nf;
    let denom = 1.0 + z * z / nf;
    let center = (p + z * z / (2.0 * nf)) / denom;
    let half = z * (p * (1.0 - p) / nf + z * z / (4.0 * nf * nf)).sqrt() / denom;
    ((center - half).max(0.0), (center + half).min(1.0))
}

/// The `q`-quantile of `values` (sorted in place; nearest rank), `None` when empty.
fn quantile(values: &mut [f64], q: f64) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    values.sort_by(f64::total_cmp);
    let k = ((q * values.len() as f64).ceil() as usize).clamp(1, values.len());
    Some(values[k - 1])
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
    /// Mean of the scenes' peak contact forces, N (`None` without simulator truth).
    pub mean_peak_force_n: Option<f64>,
    /// Median and 90th percentile of the distance from the goal of the successful placements, m.
    pub goal_offset_m: Option<(f64, f64)>,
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
    let (mut successes, mut harmed, mut attempts) = (0, 0, 0);
    let mut forces = Vec::new();
    let mut offsets = Vec::new();
    for k in 0..trials {
        let summary = episode(first_seed + k as u64)?;
        eprintln!("{}", summary.line());
        successes += usize::from(summary.success());
        harmed += usize::from(summary.harmed());
        attempts += summary.attempts();
        forces.extend(summary.peak_contact_force_n());
        if summary.success() {
            offsets.extend(summary.goal_offset_m());
        }
    }
    let n = trials.max(1) as f64;
    let mean_peak_force_n =
        (forces.len() == trials && trials > 0).then(|| forces.iter().sum::<f64>() / n);
    let goal_offset_m = quantile(&mut offsets, 0.5).zip(quantile(&mut offsets, 0.9));
    Ok(TrialRow {
        detector,
        trials,
        successes,
        harmed,
        mean_attempts: attempts as f64 / n,
        mean_peak_force_n,
        goal_offset_m,
        wall_secs: start.elapsed().as_secs_f64(),
    })
}

/// What a trials table calls success and harm.
pub struct TableWords<'a> {
    /// The success column's header, with its criterion (`success (cup < 10°)`).
    pub success: &'a str,
    /// The harm column's header, with its criterion (`cup tipped (> 20°)`).
    pub harm: &'a str,
    /// The sentence printed under the table that defines both.
    pub legend: &'a str,
}

/// Prints the table of `models` (one row each; `words` name the success and harm columns,
/// `with_offset` adds the goal-distance columns), then `words.legend`. The table is the
/// result: every row that ran is printed.
///
/// # Errors
/// The first episode error.
pub fn print_table(
    models: &[LoadedModel],
    words: &TableWords<'_>,
    with_offset: bool,
    mut row_of: impl FnMut(&LoadedModel) -> anyhow::Result<TrialRow>,
) -> anyhow::Result<()> {
    let offset_head = if with_offset {
        " goal distance median / p90 |"
    } else {
        ""
    };
    println!(
        "| detector | trials | {} | 95 % CI | {} | attempts | peak force |{offset_head} wall time |",
        words.success, words.harm
    );
    println!(
        "|---|---:|---:|---|---:|---:|---:|{}---:|",
        if with_offset { "---|" } else { "" }
    );
    for model in models {
        let row = row_of(model)?;
        let pct = |n: usize| 100.0 * n as f64 / row.trials.max(1) as f64;
        let (lo, hi) = wilson_95(row.successes, row.trials);
        let offset = match (with_offset, row.goal_offset_m) {
            (false, _) => String::new(),
            (true, Some((m, p))) => format!(" {:.1} / {:.1} mm |", 1e3 * m, 1e3 * p),
            (true, None) => " - |".into(),
        };
        println!(
            "| {} | {} | {:.1} % | {:.1}–{:.1} % | {:.1} % | {:.2} | {} |{offset} {:.1} s |",
            row.detector.name(),
            row.trials,
            pct(row.successes),
            100.0 * lo,
            100.0 * hi,
            pct(row.harmed),
            row.mean_attempts,
            super::place::opt(row.mean_peak_force_n, "N", 1.0, 2),
            row.wall_secs
        );
    }
    println!("{}", words.legend);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_intervals_match_the_formula() {
        // 95/100: the textbook Wilson interval is 88.8 %–97.8 %.
        let (lo, hi) = wilson_95(95, 100);
        assert!(
            (lo - 0.8883).abs() < 5e-4 && (hi - 0.9785).abs() < 5e-4,
            "{lo} {hi}"
        );
        // All successes: the upper end is 1, the lower end below it.
        let (lo, hi) = wilson_95(50, 50);
        assert!(hi == 1.0 && (lo - 0.9287).abs() < 5e-4, "{lo}");
        assert_eq!(wilson_95(0, 0), (0.0, 1.0));
    }

    #[test]
    fn quantiles_take_the_nearest_rank() {
        let mut v = vec![5.0, 1.0, 3.0, 2.0, 4.0];
        assert_eq!(quantile(&mut v, 0.5), Some(3.0));
        assert_eq!(quantile(&mut v, 0.9), Some(5.0));
        assert_eq!(quantile(&mut [], 0.5), None);
    }
}
