//! A known dynamic system for the learning tests: two PD-controlled damped joints.
//!
//! Per joint, with command (q_c, q̇_c): τ_t = Kp (q_c − q) + Kd (q̇_c − q̇),
//! q̈ = (τ − b q̇) / m, semi-implicit Euler with dt = 20 ms. The state is laid out
//! `[q (2), q̇ (2), τ (2)]`, the command `[q_c (2), q̇_c (2)]`. Commands are smooth sums of
//! sinusoids. Windows follow the predictor's contract: states and commands over L steps up to the
//! anchor, the commands of the H next steps, and as targets the H next states; with state
//! exclusion off also the query states (the measured states at anchor + h − 1).

use copre_detector::nn::{WindowBatch, WindowDims};

pub const JOINTS: usize = 2;
const DT: f64 = 0.02;
const KP: [f64; JOINTS] = [30.0, 18.0];
const KD: [f64; JOINTS] = [2.0, 1.5];
const DAMPING: [f64; JOINTS] = [0.8, 0.5];
const MASS: [f64; JOINTS] = [1.0, 0.6];

/// One trajectory: states `(T, 3·J)` and commands `(T, 2·J)`, flat.
pub struct Trajectory {
    pub states: Vec<f32>,
    pub commands: Vec<f32>,
    pub steps: usize,
}

/// Simulates `steps` samples of run `run`: each run has its own command frequencies, amplitudes
/// and phases, so runs cover different parts of the state space.
pub fn simulate(steps: usize, run: usize) -> Trajectory {
    let phase = 0.7 * run as f64;
    // Spread the runs' frequencies and amplitudes over [0.6, 1.4]× the nominal values.
    let spread = |k: f64| 1.0 + 0.4 * (2.3 * run as f64 + k).sin();
    let (sx, su) = (3 * JOINTS, 2 * JOINTS);
    let mut states = Vec::with_capacity(steps * sx);
    let mut commands = Vec::with_capacity(steps * su);
    let (mut q, mut qd) = ([0.0f64; JOINTS], [0.0f64; JOINTS]);
    for t in 0..steps {
        let time = t as f64 * DT;
        let mut qc = [0.0; JOINTS];
        let mut qcd = [0.0; JOINTS];
        for j in 0..JOINTS {
            let jf = j as f64;
            let (w1, w2) = (
                (1.3 + 0.4 * jf) * spread(jf),
                (3.1 + 0.7 * jf) * spread(1.0 + jf),
            );
            let (a1, a2) = (0.8 * spread(2.0 + jf), 0.3 * spread(3.0 + jf));
            let (p1, p2) = (phase * (1.0 + jf), 2.0 * phase + jf);
            qc[j] = a1 * (w1 * time + p1).sin() + a2 * (w2 * time + p2).sin();
            qcd[j] = a1 * w1 * (w1 * time + p1).cos() + a2 * w2 * (w2 * time + p2).cos();
        }
        let mut tau = [0.0; JOINTS];
        for j in 0..JOINTS {
            tau[j] = KP[j] * (qc[j] - q[j]) + KD[j] * (qcd[j] - qd[j]);
        }
        states.extend(q.iter().chain(&qd).chain(&tau).map(|&v| v as f32));
        commands.extend(qc.iter().chain(&qcd).map(|&v| v as f32));
        for j in 0..JOINTS {
            let qdd = (tau[j] - DAMPING[j] * qd[j]) / MASS[j];
            qd[j] += DT * qdd;
            q[j] += DT * qd[j];
        }
    }
    Trajectory {
        states,
        commands,
        steps,
    }
}

/// Per-feature mean and standard deviation of rows of width `w`.
pub fn stats(rows: &[f32], w: usize) -> (Vec<f32>, Vec<f32>) {
    let n = (rows.len() / w) as f64;
    let mut mean = vec![0.0f64; w];
    for r in rows.chunks_exact(w) {
        for (m, &v) in mean.iter_mut().zip(r) {
            *m += f64::from(v) / n;
        }
    }
    let mut var = vec![0.0f64; w];
    for r in rows.chunks_exact(w) {
        for ((s, &v), m) in var.iter_mut().zip(r).zip(&mean) {
            *s += (f64::from(v) - m).powi(2) / n;
        }
    }
    (
        mean.iter().map(|&m| m as f32).collect(),
        var.iter().map(|&v| v.sqrt().max(1e-6) as f32).collect(),
    )
}

fn normalise(rows: &[f32], (mean, std): &(Vec<f32>, Vec<f32>)) -> Vec<f32> {
    rows.chunks_exact(mean.len())
        .flat_map(|r| r.iter().zip(mean).zip(std).map(|((&v, m), s)| (v - m) / s))
        .collect()
}

/// Every window of `traj` (normalised with the given statistics) and its targets.
pub fn windows(
    traj: &Trajectory,
    dims: WindowDims,
    state_stats: &(Vec<f32>, Vec<f32>),
    command_stats: &(Vec<f32>, Vec<f32>),
) -> (WindowBatch, Vec<f32>) {
    windows_with_queries(traj, dims, state_stats, command_stats, false)
}

/// [`windows`], with the per-query measured states of state exclusion off when
/// `query_states`.
pub fn windows_with_queries(
    traj: &Trajectory,
    dims: WindowDims,
    state_stats: &(Vec<f32>, Vec<f32>),
    command_stats: &(Vec<f32>, Vec<f32>),
    query_states: bool,
) -> (WindowBatch, Vec<f32>) {
    let (l, h) = (dims.history_steps, dims.horizon_steps);
    let (sx, su) = (dims.state_dim, dims.command_dim);
    let x = normalise(&traj.states, state_stats);
    let u = normalise(&traj.commands, command_stats);
    let mut batch = WindowBatch::default();
    let mut targets = Vec::new();
    for anchor in l - 1..traj.steps - h {
        let first = anchor + 1 - l;
        batch
            .xs
            .extend_from_slice(&x[first * sx..(anchor + 1) * sx]);
        batch
            .us
            .extend_from_slice(&u[first * su..(anchor + 1) * su]);
        batch
            .uf
            .extend_from_slice(&u[(anchor + 1) * su..(anchor + 1 + h) * su]);
        targets.extend_from_slice(&x[(anchor + 1) * sx..(anchor + 1 + h) * sx]);
        if query_states {
            batch
                .xq
                .extend_from_slice(&x[anchor * sx..(anchor + h) * sx]);
        }
        batch.b += 1;
    }
    (batch, targets)
}

/// The windows `order[range]` of `batch` and their targets, as a new batch.
pub fn gather(
    batch: &WindowBatch,
    targets: &[f32],
    dims: WindowDims,
    picks: &[usize],
) -> (WindowBatch, Vec<f32>) {
    let mut out = WindowBatch::default();
    let mut t = Vec::new();
    for &i in picks {
        let (xs, us, uf) = batch.window(i, dims);
        out.xs.extend_from_slice(xs);
        out.us.extend_from_slice(us);
        out.uf.extend_from_slice(uf);
        out.xq.extend_from_slice(batch.query_states(i, dims));
        t.extend_from_slice(&targets[i * dims.out_len()..(i + 1) * dims.out_len()]);
        out.b += 1;
    }
    (out, t)
}
