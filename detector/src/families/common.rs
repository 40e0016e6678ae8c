//! What the trainings of the baselines and the families share: the checks of the runs, the
//! residual statistics b and σ on the training windows, and the training summary.

use copre_robot::Sample;

use crate::data::{Normalizer, WindowSpec, valid_window_ends};
use crate::dataset::RunData;
use crate::predictor::TorquePredictor;
use crate::score::ResidualStats;
use crate::train::{TrainingSummary, check_runs, windows_of};
use crate::{Error, Result};

/// Checks the runs (joints, finite values) and that both sets have windows of `spec`; returns
/// the joint count.
pub(crate) fn check_sets(train: &[RunData], val: &[RunData], spec: WindowSpec) -> Result<usize> {
    let all: Vec<&RunData> = train.iter().chain(val).collect();
    let names = check_runs(&all)?;
    for (what, runs) in [("training", train), ("validation", val)] {
        let refs: Vec<&RunData> = runs.iter().collect();
        if windows_of(&refs, spec).is_empty() {
            return Err(Error::Data {
                path: runs.first().map(|r| r.path.clone()).unwrap_or_default(),
                message: format!(
                    "no {what} windows: every {what} run is shorter than {} samples between \
                     timing faults",
                    spec.span()
                ),
            });
        }
    }
    Ok(names.len())
}

/// The normalisation statistics of the training runs.
pub(crate) fn fit_normalizer(train: &[RunData]) -> Result<Normalizer> {
    let samples: Vec<&[Sample]> = train.iter().map(|r| &r.samples[..]).collect();
    Normalizer::fit(&samples).ok_or_else(|| Error::Data {
        path: train.first().map(|r| r.path.clone()).unwrap_or_default(),
        message: "cannot compute normalisation statistics".to_owned(),
    })
}

/// The final-step torque residuals `τ − τ̂` (N·m) of every valid window of `runs`.
pub(crate) fn residual_rows(p: &dyn TorquePredictor, runs: &[RunData]) -> Result<Vec<Vec<f64>>> {
    let spec = p.window_spec();
    let mut rows = Vec::new();
    for r in runs {
        let ends = valid_window_ends(r.samples.len(), spec, &r.bad_intervals);
        let pred = p.predict_torque_batch(&r.samples, &ends)?;
        for (t, e) in ends.iter().zip(pred) {
            let tau = &r.samples[*t].state.tau_nm;
            rows.push(tau.iter().zip(&e).map(|(m, e)| m - e).collect());
        }
    }
    Ok(rows)
}

/// b and σ on the training windows.
pub(crate) fn residual_stats(p: &dyn TorquePredictor, train: &[RunData]) -> Result<ResidualStats> {
    let rows = residual_rows(p, train)?;
    ResidualStats::from_residuals(&rows).ok_or_else(|| Error::Data {
        path: train.first().map(|r| r.path.clone()).unwrap_or_default(),
        message: "no training residuals".to_owned(),
    })
}

/// The mean squared final-step torque residual on `runs`, normalised by the training torque
/// scales of `norm` (the validation loss reported for methods without an epoch loop).
pub(crate) fn torque_loss(
    p: &dyn TorquePredictor,
    runs: &[RunData],
    norm: &Normalizer,
) -> Result<f64> {
    let rows = residual_rows(p, runs)?;
    let d = p.joints();
    let mut sum = 0.0;
    for r in &rows {
        for (j, v) in r.iter().enumerate() {
            let z = v / f64::from(norm.x_std[2 * d + j]);
            sum += z * z;
        }
    }
    Ok(sum / (rows.len() * d).max(1) as f64)
}

/// The summary of a training.
pub(crate) fn summary(
    train: &[RunData],
    val: &[RunData],
    spec: WindowSpec,
    (epochs, best_epoch, best_val_loss): (usize, usize, f64),
    seed: u64,
) -> TrainingSummary {
    let tr: Vec<&RunData> = train.iter().collect();
    let va: Vec<&RunData> = val.iter().collect();
    let names = |runs: &[RunData]| runs.iter().map(|r| r.path.display().to_string()).collect();
    TrainingSummary {
        train_files: names(train),
        validation_files: names(val),
        train_windows: windows_of(&tr, spec).len(),
        validation_windows: windows_of(&va, spec).len(),
        timing_faults: train.iter().chain(val).map(|r| r.bad_intervals.len()).sum(),
        epochs,
        best_epoch,
        best_val_loss,
        seed,
    }
}

/// Checks that the window ending at `t` lies in `run` (`span` samples) and that its samples
/// have `d` joints in every field.
pub(crate) fn check_window(run: &[Sample], t: usize, span: usize, d: usize) -> Result<()> {
    if t >= run.len() || t + 1 < span {
        return Err(Error::Data {
            path: Default::default(),
            message: format!(
                "window ending at sample {t} does not fit in a run of {} samples (needs {span})",
                run.len()
            ),
        });
    }
    for (i, s) in run.iter().enumerate().take(t + 1).skip(t + 1 - span) {
        if s.state.q_rad.len() != d
            || s.state.qd_rad_s.len() != d
            || s.state.tau_nm.len() != d
            || s.command.q_rad.len() != d
            || s.command.qd_rad_s.len() != d
        {
            return Err(Error::Data {
                path: Default::default(),
                message: format!("sample {i} does not have {d} joints in every field"),
            });
        }
    }
    Ok(())
}

/// The last `span` samples of `recent` (all of them when shorter), and the index of the last.
pub(crate) fn tail(recent: &[Sample], span: usize) -> (&[Sample], usize) {
    let w = &recent[recent.len().saturating_sub(span)..];
    (w, w.len().wrapping_sub(1))
}

/// Finite-difference gradient checks of the networks built here (tests only).
#[cfg(test)]
pub(crate) mod gradcheck {
    /// Checks `analytic` (the gradient of `loss` at `x`) against central differences with
    /// step 1e-2·max(1, |x|): |a − n| ≤ 2e-2·max(|a|, |n|) + 40·ε_f32·(1 + |L|)/h, the engine's
    /// tolerance for f32 forward passes; insists on non-negligible gradients.
    pub(crate) fn check(x: &[f32], analytic: &[f32], loss: impl Fn(&[f32]) -> f64) {
        let mut largest = 0.0f64;
        for i in 0..x.len() {
            let h = 1e-2 * x[i].abs().max(1.0);
            let mut xp = x.to_vec();
            xp[i] = x[i] + h;
            let lp = loss(&xp);
            xp[i] = x[i] - h;
            let lm = loss(&xp);
            let taken = f64::from(x[i] + h) - f64::from(x[i] - h);
            let numeric = (lp - lm) / taken;
            let a = f64::from(analytic[i]);
            let tol = 2e-2 * a.abs().max(numeric.abs())
                + 40.0 * f64::from(f32::EPSILON) * (1.0 + lp.abs().max(lm.abs())) / f64::from(h);
            assert!(
                (a - numeric).abs() <= tol,
                "[{i}]: analytic {a:.6e}, numeric {numeric:.6e}"
            );
            largest = largest.max(numeric.abs());
        }
        assert!(largest > 1e-3, "the checked gradients are all negligible");
    }
}
