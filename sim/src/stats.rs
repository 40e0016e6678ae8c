//! How weak the recorded contact is: for each stack, the contact-induced change of the measured
//! joint torques against the contact-free variability of the torque around the nominal model's
//! prediction (`copre sim stats`).
//!
//! # Method
//! - Residual of every sample: `r = τ_measured − RNEA_nominal(q, q̇, q̈)`, with q̈ the central
//!   difference of the measured velocity (after a 3-sample moving mean). The first 0.5 s of each
//!   run are skipped, as calibration skips them.
//! - Contact-free variability `σ_j`: the standard deviation of `r_j` over every sample of the
//!   task-matched runs (`σ_task`), and over task-matched and broad runs together (`σ_all`).
//! - The same-time twin: for each speed, the mean residual of its task-matched runs on a 10 ms
//!   grid of run time (all runs of a speed follow the same path in time).
//! - Contact-induced change of a trial: the mean of `r_j − twin_j` over its steady push, from
//!   0.25 s after the engine's contact onset to the commanded push end; per stack, the mean of
//!   its magnitude over the trials. The expected change `(Jᵀ f)_j` from the engine's force and
//!   the nominal translational Jacobian at the measured position is reported beside it.
//! - The most affected joint is the one with the largest change relative to `σ_all` (the
//!   variability over all contact-free runs); the ratio reported is that change over `σ_all` on
//!   that joint (`ratio_task` uses `σ_task` instead).

use std::path::Path;

use copre_robot::Chain;
use copre_robot::math::Vector3;
use copre_robot::recording::{read_ground_truth, read_recording};

use crate::protocol::{Manifest, RunKind, robot_from_name};
use crate::{Error, Result};

/// Seconds skipped at the start of every run.
pub const SKIP_SECS: f64 = 0.5;
/// Grid of the twin's mean residual, s.
const TWIN_GRID_SECS: f64 = 0.01;

/// The statistics of one stack.
#[derive(Clone, Debug, PartialEq)]
pub struct StackStats {
    /// Stack name.
    pub stack: String,
    /// Reference sliding resistance, N.
    pub f_ref_n: f64,
    /// Trials averaged.
    pub trials: usize,
    /// Mean steady push force measured in the engine, N.
    pub push_force_n: f64,
    /// Per joint: mean |contact-induced change|, N·m.
    pub change_nm: Vec<f64>,
    /// Per joint: mean |(Jᵀ f)_j| from the engine's force, N·m.
    pub expected_nm: Vec<f64>,
    /// The most affected joint (index).
    pub joint: usize,
    /// Its change over `σ_all`.
    pub ratio: f64,
    /// Its change over `σ_task`.
    pub ratio_task: f64,
}

/// The statistics of a protocol folder.
#[derive(Clone, Debug, PartialEq)]
pub struct ProtocolStats {
    /// `arx` or `g1`.
    pub robot: String,
    /// Joint names.
    pub joint_names: Vec<String>,
    /// Per joint: residual std over task-matched runs, N·m.
    pub sigma_task_nm: Vec<f64>,
    /// Per joint: residual std over task-matched and broad runs, N·m.
    pub sigma_all_nm: Vec<f64>,
    /// Per joint: mean residual over task-matched runs (the nominal model's bias), N·m.
    pub mean_task_nm: Vec<f64>,
    /// Contact-free samples used.
    pub contact_free_samples: usize,
    /// Per stack, in the manifest's order.
    pub stacks: Vec<StackStats>,
}

/// Time-stamped residuals of one run.
struct Residuals {
    t_secs: Vec<f64>,
    r_nm: Vec<Vec<f64>>,
    q_rad: Vec<Vec<f64>>,
}

fn residuals(chain: &Chain, path: &Path) -> Result<Residuals> {
    let rec = read_recording(path)?;
    let n = chain.dof();
    let s = &rec.samples;
    let g = copre_robot::math::default_gravity();
    let mut out = Residuals {
        t_secs: Vec::new(),
        r_nm: Vec::new(),
        q_rad: Vec::new(),
    };
    if s.len() < 5 {
        return Ok(out);
    }
    let smooth: Vec<Vec<f64>> = (0..s.len())
        .map(|k| {
            let lo = k.saturating_sub(1);
            let hi = (k + 1).min(s.len() - 1);
            (0..n)
                .map(|j| {
                    (lo..=hi).map(|i| s[i].state.qd_rad_s[j]).sum::<f64>() / (hi - lo + 1) as f64
                })
                .collect()
        })
        .collect();
    for k in 1..s.len() - 1 {
        let t = s[k].state.t_secs;
        if t < SKIP_SECS {
            continue;
        }
        let dt = s[k + 1].state.t_secs - s[k - 1].state.t_secs;
        if dt <= 0.0 {
            continue;
        }
        let qdd: Vec<f64> = (0..n)
            .map(|j| (smooth[k + 1][j] - smooth[k - 1][j]) / dt)
            .collect();
        let st = &s[k].state;
        let tau = chain.rnea(&st.q_rad, &st.qd_rad_s, &qdd, &g, None);
        out.t_secs.push(t);
        out.r_nm
            .push((0..n).map(|j| st.tau_nm[j] - tau[j]).collect());
        out.q_rad.push(st.q_rad.clone());
    }
    Ok(out)
}

/// Linear interpolation of `r` (sampled at `t`) at `at`, per joint; `None` outside.
fn interp(t: &[f64], r: &[Vec<f64>], at: f64) -> Option<Vec<f64>> {
    let i = t.partition_point(|&x| x < at);
    if i == 0 || i >= t.len() {
        return None;
    }
    let (t0, t1) = (t[i - 1], t[i]);
    let a = if t1 > t0 { (at - t0) / (t1 - t0) } else { 0.0 };
    Some(
        r[i - 1]
            .iter()
            .zip(&r[i])
            .map(|(x, y)| x + a * (y - x))
            .collect(),
    )
}

fn event_time(events: &[(f64, serde_json::Value)], kind: &str) -> Option<f64> {
    events
        .iter()
        .find(|(_, e)| e.get("kind").and_then(|k| k.as_str()) == Some(kind))
        .map(|(t, _)| *t)
}

/// Computes the statistics of the protocol in `dir` (see the module docs).
///
/// # Errors
/// An unreadable manifest or recording, or a manifest without the task-matched runs or
/// contact trials the statistics need.
pub fn protocol_stats(dir: &Path) -> Result<ProtocolStats> {
    let manifest = Manifest::read(dir)?;
    let robot = robot_from_name(&manifest.robot).ok_or_else(|| Error::Protocol {
        path: dir.to_path_buf(),
        message: format!("unknown robot `{}` in the manifest", manifest.robot),
    })?;
    let chain = crate::sim_arm::nominal_chain(robot)?;
    let n = chain.dof();
    let mut sum = vec![0.0; n];
    let mut sum_sq = vec![0.0; n];
    let mut count = 0usize;
    let mut all_sum = vec![0.0; n];
    let mut all_sq = vec![0.0; n];
    let mut all_count = 0usize;
    // Per speed (in mm/s): grid sums of residuals and counts.
    let mut twins: std::collections::BTreeMap<i64, (Vec<Vec<f64>>, Vec<usize>)> =
        std::collections::BTreeMap::new();
    for e in manifest.files.iter().filter(|e| e.kind != RunKind::Contact) {
        let r = residuals(&chain, &dir.join(&e.file))?;
        for row in &r.r_nm {
            for j in 0..n {
                all_sum[j] += row[j];
                all_sq[j] += row[j] * row[j];
                if e.kind == RunKind::TaskMatched {
                    sum[j] += row[j];
                    sum_sq[j] += row[j] * row[j];
                }
            }
            all_count += 1;
            if e.kind == RunKind::TaskMatched {
                count += 1;
            }
        }
        if let (RunKind::TaskMatched, Some(v)) = (e.kind, e.speed_m_s) {
            let key = (v * 1000.0).round() as i64;
            let cells = (e.duration_secs / TWIN_GRID_SECS).ceil() as usize + 1;
            let entry = twins
                .entry(key)
                .or_insert_with(|| (vec![vec![0.0; n]; cells], vec![0; cells]));
            if entry.1.len() < cells {
                entry.0.resize(cells, vec![0.0; n]);
                entry.1.resize(cells, 0);
            }
            for (c, (acc, k)) in entry.0.iter_mut().zip(entry.1.iter_mut()).enumerate() {
                if let Some(x) = interp(&r.t_secs, &r.r_nm, c as f64 * TWIN_GRID_SECS) {
                    for j in 0..n {
                        acc[j] += x[j];
                    }
                    *k += 1;
                }
            }
        }
    }
    if count < 2 {
        return Err(Error::Protocol {
            path: dir.to_path_buf(),
            message: "the statistics need task-matched contact-free runs; the manifest has none"
                .into(),
        });
    }
    let std = |s: &[f64], sq: &[f64], c: usize| -> Vec<f64> {
        (0..n)
            .map(|j| {
                let m = s[j] / c as f64;
                (sq[j] / c as f64 - m * m).max(0.0).sqrt()
            })
            .collect()
    };
    let sigma_task_nm = std(&sum, &sum_sq, count);
    let sigma_all_nm = std(&all_sum, &all_sq, all_count.max(1));
    let mean_task_nm: Vec<f64> = sum.iter().map(|s| s / count as f64).collect();

    let mut stacks = Vec::new();
    for info in &manifest.stacks {
        let trials: Vec<_> = manifest
            .files
            .iter()
            .filter(|e| e.kind == RunKind::Contact && e.stack.as_deref() == Some(&info.name))
            .collect();
        if trials.is_empty() {
            continue;
        }
        let mut change = vec![0.0; n];
        let mut expected = vec![0.0; n];
        let mut force = 0.0;
        let mut used = 0usize;
        for e in &trials {
            let path = dir.join(&e.file);
            let gt = read_ground_truth(&path)?;
            let (Some(onset), Some(end)) = (
                event_time(&gt.events, "contact_onset"),
                event_time(&gt.events, "push_end"),
            ) else {
                continue;
            };
            let Some(v) = e.speed_m_s else { continue };
            let Some((twin_sum, twin_n)) = twins.get(&((v * 1000.0).round() as i64)) else {
                continue;
            };
            let r = residuals(&chain, &path)?;
            let mut d = vec![0.0; n];
            let mut ex = vec![0.0; n];
            let mut k = 0usize;
            for ((t, row), q) in r.t_secs.iter().zip(&r.r_nm).zip(&r.q_rad) {
                if *t < onset + 0.25 || *t > end {
                    continue;
                }
                let cell = (t / TWIN_GRID_SECS).round() as usize;
                let (Some(tw), Some(&tn)) = (twin_sum.get(cell), twin_n.get(cell)) else {
                    continue;
                };
                if tn == 0 {
                    continue;
                }
                let wi = gt.contact_wrench.partition_point(|(tw, _, _)| tw < t);
                let Some((_, f, _)) = gt
                    .contact_wrench
                    .get(wi.min(gt.contact_wrench.len().saturating_sub(1)))
                else {
                    continue;
                };
                let jv = chain.jacobian_translational(q);
                let tau_c = jv.transpose() * Vector3::new(f[0], f[1], f[2]);
                for j in 0..n {
                    d[j] += row[j] - tw[j] / tn as f64;
                    ex[j] += tau_c[j];
                }
                k += 1;
            }
            if k == 0 {
                continue;
            }
            for j in 0..n {
                change[j] += (d[j] / k as f64).abs();
                expected[j] += (ex[j] / k as f64).abs();
            }
            force += e.steady_push_force_n.unwrap_or(0.0);
            used += 1;
        }
        if used == 0 {
            continue;
        }
        for j in 0..n {
            change[j] /= used as f64;
            expected[j] /= used as f64;
        }
        let (joint, ratio) = (0..n)
            .map(|j| (j, change[j] / sigma_all_nm[j].max(1e-9)))
            .fold(
                (0, f64::NEG_INFINITY),
                |best, x| if x.1 > best.1 { x } else { best },
            );
        let ratio_task = change[joint] / sigma_task_nm[joint].max(1e-9);
        stacks.push(StackStats {
            stack: info.name.clone(),
            f_ref_n: info.f_ref_n,
            trials: used,
            push_force_n: force / used as f64,
            change_nm: change,
            expected_nm: expected,
            joint,
            ratio,
            ratio_task,
        });
    }
    Ok(ProtocolStats {
        robot: manifest.robot.clone(),
        joint_names: manifest.joint_names.clone(),
        sigma_task_nm,
        sigma_all_nm,
        mean_task_nm,
        contact_free_samples: all_count,
        stacks,
    })
}
