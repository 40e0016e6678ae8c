//! Least-squares fits of a log's measured joint torques against the URDF's own rigid-body model,
//! over the log's slow, contact-free stretches: per joint, the sign, scale and offset that
//! explain the torque reading (with friction), and the unmodelled load at the tool (mass and
//! centre of mass).
//!
//! # The per-joint model
//! On a slow stretch the joints' inertial and Coriolis torques are small, and the torque a joint
//! reads is its share of gravity plus friction and the reading's offset:
//!
//! `τ_j = a_j · g_j(q) + f_j(q̇_j, |τ_j|) + d_j`
//!
//! with `g(q)` the URDF's gravity torques (RNEA), `a_j` the reading's gain against the model (its
//! sign is the torque's sign convention), `d_j` an offset (N·m) and `f_j` friction, linear in
//! its coefficients: viscous `b·q̇`, Coulomb `c·sgn(q̇)` and load-dependent `e·|g_j|·sgn(q̇)` (a
//! gearbox's friction grows with the torque it transmits; the model's gravity torque stands for
//! it, not the measured torque, which would put the reading on both sides of the fit). Only the
//! samples in which the joint slides (`|q̇_j| ≥` [`SLIDING_SPEED_RAD_S`]) enter its fit: at rest,
//! static friction holds any torque within its band, and the reading does not tell gravity (on
//! the simulated ARX the shoulder's torque at rest stays up to 1.5 N·m off gravity, on the side
//! of the last motion, and turns before the joint moves again). A mapped torque that agrees with
//! the model has `a_j ≈ 1`; the map corrects a reading with `a_j` by dividing by it.
//!
//! # The load at the tool
//! A point load of mass `m` at `c` (tip frame) adds the torques `Y(q) θ` with `θ = (m, m c)`:
//! `Y = [−J_vᵀ g, J_ωᵀ [g]× R]` (`J` the tip Jacobian, `R` the tip's orientation, `g` gravity in
//! the base frame), linear in `θ`. [`fit_payload`] fits `θ` with every joint's friction and
//! offset, and optionally its gain (the model is then bilinear in `a` and `θ`: Gauss–Newton,
//! each step an exact linear least-squares solve). On one log of a light arm the gains and a load
//! are hard to tell apart (both scale the gravity torques); the command line fits the load with
//! the map's gains, checked first on logs without the load.
//!
//! # Slow stretches
//! [`SlowStretch::default`] keeps samples with every `|q̇_j| ≤ 0.5 rad/s` and `|q̈_j| ≤ 1 rad/s²`
//! (q̈ by central differences of the logged q̇), away from labelled contact by 0.5 s. The reason:
//! the fits leave out `M(q) q̈ + C(q, q̇) q̇`, and at these bounds that torque is a few per cent of
//! the gravity torque on a light arm's loaded joints (the ARX L5's shoulder: at most about 0.1
//! N·m of several N·m). The fit does not take that on trust: [`JointFit::neglected_rms_nm`] is
//! the left-out torque computed with the model's RNEA on the samples used.

use copre_robot::math::{DMatrix, DVector, Matrix3, Vector3};
use copre_robot::{Chain, JointState};

/// A joint moving faster than this is sliding, rad/s (about 3°/s: above the velocity resolution
/// of small arms' drives, the ARX's 12-bit field steps by 0.022 rad/s).
pub const SLIDING_SPEED_RAD_S: f64 = 0.05;

/// Friction columns per joint: viscous `q̇`, the Coulomb step `s` and the load-dependent step
/// `|g|·s` (see the module docs).
pub const FRICTION_TERMS: usize = 3;

/// Nuisance columns per joint: the friction terms and the offset.
const NUISANCE: usize = FRICTION_TERMS + 1;

/// Below this standard deviation over the samples used, a joint's gravity torque does not vary
/// enough to tell its gain from its offset (N·m): about the torque reading's noise on a small arm.
pub const MIN_GRAVITY_STD_NM: f64 = 0.05;

/// The friction basis at velocity `v` (rad/s, sliding) and gravity load `load_nm` (N·m, ≥ 0),
/// then 1 (the offset).
fn nuisance_row(v: f64, load_nm: f64) -> [f64; NUISANCE] {
    let dir = v.signum();
    // A gravity torque that is 0 to rounding (a vertical axis) carries no load term.
    let load = if load_nm > 1e-9 { load_nm } else { 0.0 };
    [v, dir, load * dir, 1.0]
}

/// Whether joint `j` slides both ways in `samples`, each way in at least a tenth of the samples
/// in which it slides. A joint that slides one way only has a Coulomb step that is a constant
/// (the offset) and a load-dependent step that is a multiple of its gravity torque (the gain):
/// its fit leaves both out, and its gain then carries the load-dependent friction.
fn slides_both_ways(samples: &[FitSample], j: usize) -> bool {
    let (mut pos, mut neg) = (0usize, 0usize);
    for s in samples.iter().filter(|s| slides(s, j)) {
        if s.qd_rad_s[j] > 0.0 {
            pos += 1;
        } else {
            neg += 1;
        }
    }
    pos.min(neg) >= ((pos + neg) / 10).max(1)
}

/// Whether joint `j` slides in sample `s` (only such rows enter the fits: at rest, static
/// friction holds any torque within its band, so the reading does not tell gravity).
fn slides(s: &FitSample, j: usize) -> bool {
    s.qd_rad_s[j].abs() >= SLIDING_SPEED_RAD_S
}

/// Which samples count as slow and contact-free.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SlowStretch {
    /// Largest joint speed, rad/s.
    pub max_speed_rad_s: f64,
    /// Largest joint acceleration, rad/s².
    pub max_accel_rad_s2: f64,
    /// Samples this close to a labelled contact are left out, s.
    pub contact_margin_secs: f64,
}

impl Default for SlowStretch {
    /// 0.5 rad/s, 1 rad/s², 0.5 s (see the module docs for the reason).
    fn default() -> Self {
        Self {
            max_speed_rad_s: 0.5,
            max_accel_rad_s2: 1.0,
            contact_margin_secs: 0.5,
        }
    }
}

/// The slow, contact-free samples of one log: their indices into `states`, and their estimated
/// accelerations (rad/s², central differences of q̇). `contact` is the label per sample (empty:
/// no label).
pub fn slow_samples(
    states: &[JointState],
    contact: &[bool],
    crit: &SlowStretch,
) -> Vec<(usize, Vec<f64>)> {
    let n = states.len();
    let contact_times: Vec<f64> = contact
        .iter()
        .zip(states)
        .filter(|(c, _)| **c)
        .map(|(_, s)| s.t_secs)
        .collect();
    let near_contact = |t: f64| {
        let k = contact_times.partition_point(|&c| c < t - crit.contact_margin_secs);
        contact_times
            .get(k)
            .is_some_and(|&c| c <= t + crit.contact_margin_secs)
    };
    let dof = states.first().map_or(0, |s| s.q_rad.len());
    // A sample with a wrong length or a non-finite value (a hostile recording) is left out.
    let sound = |s: &JointState| {
        s.q_rad.len() == dof
            && s.qd_rad_s.len() == dof
            && s.tau_nm.len() == dof
            && s.q_rad
                .iter()
                .chain(&s.qd_rad_s)
                .chain(&s.tau_nm)
                .all(|x| x.is_finite())
    };
    let mut out = Vec::new();
    for i in 1..n.saturating_sub(1) {
        let (a, s, b) = (&states[i - 1], &states[i], &states[i + 1]);
        let dt = b.t_secs - a.t_secs;
        let usable = dt > 0.0 && dt.is_finite() && sound(a) && sound(s) && sound(b);
        if !usable {
            continue;
        }
        let qdd: Vec<f64> = (0..s.qd_rad_s.len())
            .map(|j| (b.qd_rad_s[j] - a.qd_rad_s[j]) / dt)
            .collect();
        let slow = s.qd_rad_s.iter().all(|v| v.abs() <= crit.max_speed_rad_s)
            && qdd.iter().all(|v| v.abs() <= crit.max_accel_rad_s2);
        if slow && !near_contact(s.t_secs) {
            out.push((i, qdd));
        }
    }
    out
}

/// One slow sample prepared for the fits: the state, the model's gravity torques and the
/// left-out dynamic torque.
#[derive(Clone, Debug)]
pub struct FitSample {
    /// Positions, rad.
    pub q_rad: Vec<f64>,
    /// Velocities, rad/s.
    pub qd_rad_s: Vec<f64>,
    /// Measured (mapped) torques, N·m.
    pub tau_nm: Vec<f64>,
    /// The model's gravity torques `g(q)`, N·m.
    pub gravity_nm: Vec<f64>,
    /// `RNEA(q, q̇, q̈) − g(q)`: what the fits leave out, N·m.
    pub neglected_nm: Vec<f64>,
}

/// The slow samples of `states` (see [`slow_samples`]) with their model torques.
pub fn prepare(
    chain: &Chain,
    gravity: &Vector3,
    states: &[JointState],
    contact: &[bool],
    crit: &SlowStretch,
) -> Vec<FitSample> {
    slow_samples(states, contact, crit)
        .into_iter()
        .map(|(i, qdd)| {
            let s = &states[i];
            let g = chain.gravity_torques(&s.q_rad, gravity);
            let full = chain.rnea(&s.q_rad, &s.qd_rad_s, &qdd, gravity, None);
            FitSample {
                q_rad: s.q_rad.clone(),
                qd_rad_s: s.qd_rad_s.clone(),
                tau_nm: s.tau_nm.clone(),
                gravity_nm: g.iter().copied().collect(),
                neglected_nm: (&full - &g).iter().copied().collect(),
            }
        })
        .collect()
}

/// The fit of one joint's torque reading (see the module docs for the model).
#[derive(Clone, Debug, PartialEq)]
pub struct JointFit {
    /// Samples used (those in which the joint slides).
    pub samples: usize,
    /// Whether the joint slides both ways (else its fit has no Coulomb terms and its gain
    /// carries the load-dependent friction: not [`JointFit::determined`]).
    pub both_ways: bool,
    /// `a`: the reading's gain against the model's gravity torque (negative: the opposite sign;
    /// 0 with an infinite error where gravity does not vary).
    pub gain: f64,
    /// The standard error of `a` (from the residual's variance; an autocorrelated residual makes
    /// it optimistic).
    pub gain_se: f64,
    /// `d`: the reading's offset, N·m.
    pub offset_nm: f64,
    /// The friction coefficients: viscous (N·m·s/rad), Coulomb (N·m), load-dependent (a
    /// fraction of |g|).
    pub friction: [f64; FRICTION_TERMS],
    /// The fitted friction sliding at +0.1 rad/s under the mean gravity load, N·m.
    pub friction_at_0_1_nm: f64,
    /// R² of the fit.
    pub r2: f64,
    /// RMS of the fit's residual, N·m.
    pub residual_rms_nm: f64,
    /// Standard deviation of the model's gravity torque over the samples, N·m.
    pub gravity_std_nm: f64,
    /// RMS of the dynamic torque the fit leaves out (from the model), N·m.
    pub neglected_rms_nm: f64,
    /// Mean power the fitted friction takes out while the joint slides, W (negative: the friction fitted would drive the joint, a sign that the
    /// torque reading has the wrong sign against the velocity).
    pub friction_power_w: f64,
}

impl JointFit {
    /// Whether the gravity torque varies enough, and the gain is tight enough, to read its
    /// sign and scale off the fit.
    pub fn determined(&self) -> bool {
        self.both_ways
            && self.gravity_std_nm >= MIN_GRAVITY_STD_NM
            && self.gain.abs() > 10.0 * self.gain_se
            && self.r2 >= 0.5
    }
}

/// Least squares on `x` (rows: samples; columns scaled to unit norm before the SVD, so the
/// condition number is that of the scaled problem). Returns the solution, its covariance and
/// the condition number; `None` for an empty or rank-deficient problem.
pub(crate) fn least_squares(x: &DMatrix, y: &DVector) -> Option<(DVector, DMatrix, f64)> {
    let (rows, cols) = x.shape();
    if rows <= cols || cols == 0 {
        return None;
    }
    let norms: Vec<f64> = (0..cols).map(|c| x.column(c).norm()).collect();
    if norms.iter().any(|n| !(*n > 0.0 && n.is_finite())) {
        return None;
    }
    let mut xs = x.clone();
    for (c, n) in norms.iter().enumerate() {
        xs.column_mut(c).scale_mut(1.0 / n);
    }
    let svd = xs.clone().svd(true, true);
    let s = &svd.singular_values;
    let (smax, smin) = (s.max(), s.min());
    if smin.is_nan() || smin <= smax * 1e-10 {
        return None;
    }
    let beta_s = svd.solve(y, 0.0).ok()?;
    let v_t = svd.v_t.as_ref()?;
    let resid = y - &xs * &beta_s;
    let sigma2 = resid.norm_squared() / (rows - cols) as f64;
    // cov(β_s) = σ² V Σ⁻² Vᵀ; β = D⁻¹ β_s.
    let mut vs = v_t.transpose();
    for (c, sv) in s.iter().enumerate() {
        vs.column_mut(c).scale_mut(1.0 / sv);
    }
    let mut cov = &vs * vs.transpose() * sigma2;
    let mut beta = beta_s;
    for r in 0..cols {
        beta[r] /= norms[r];
        for c in 0..cols {
            cov[(r, c)] /= norms[r] * norms[c];
        }
    }
    Some((beta, cov, smax / smin))
}

fn rms(v: impl Iterator<Item = f64>) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for x in v {
        s += x * x;
        n += 1;
    }
    if n == 0 { 0.0 } else { (s / n as f64).sqrt() }
}

fn std_dev(v: &[f64]) -> f64 {
    let m = v.iter().sum::<f64>() / v.len().max(1) as f64;
    rms(v.iter().map(|x| x - m))
}

/// Solves `y ≈ x β` on the columns of `x` that carry something (non-zero norm), dropping
/// `drop_if_singular` too when the rest is rank-deficient. Returns β (0 for dropped columns),
/// its covariance (∞ on the diagonal of dropped columns) and the residual.
fn solve_columns(
    x: &DMatrix,
    y: &DVector,
    drop_if_singular: Option<usize>,
) -> Option<(DVector, DMatrix, DVector)> {
    let cols = x.ncols();
    let mut keep: Vec<usize> = (0..cols).filter(|&c| x.column(c).norm() > 0.0).collect();
    let mut solved = least_squares(&x.select_columns(keep.iter()), y);
    if solved.is_none()
        && let Some(d) = drop_if_singular
    {
        keep.retain(|&c| c != d);
        solved = least_squares(&x.select_columns(keep.iter()), y);
    }
    let (b, c, _) = solved?;
    let mut beta = DVector::zeros(cols);
    let mut cov = DMatrix::zeros(cols, cols);
    for i in 0..cols {
        cov[(i, i)] = f64::INFINITY;
    }
    for (r, &kr) in keep.iter().enumerate() {
        beta[kr] = b[r];
        for (cc, &kc) in keep.iter().enumerate() {
            cov[(kr, kc)] = c[(r, cc)];
        }
    }
    let resid = y - x * &beta;
    Some((beta, cov, resid))
}

/// Fits joint `j` against `model_j` (the model's torque on that joint: `g_j`, or `g_j + Y_j θ`
/// with a load): gain, friction and offset, or, with `fixed_gain`, friction and offset with
/// `τ − a·model`. `None` when the problem is rank-deficient (a joint that never moves and whose
/// gravity torque is constant).
fn fit_one(
    samples: &[FitSample],
    j: usize,
    model_j: &[f64],
    fixed_gain: Option<f64>,
) -> Option<(JointFit, DVector)> {
    let used: Vec<usize> = (0..samples.len())
        .filter(|&k| slides(&samples[k], j))
        .collect();
    let n = used.len();
    let model_used: Vec<f64> = used.iter().map(|&k| model_j[k]).collect();
    let gstd = std_dev(&model_used);
    let mut x = DMatrix::zeros(n, 1 + NUISANCE);
    let mut y = DVector::zeros(n);
    let mut mean_abs_g = 0.0;
    let both_ways = slides_both_ways(samples, j);
    for (r, &k) in used.iter().enumerate() {
        let s = &samples[k];
        let t = s.tau_nm[j];
        mean_abs_g += s.gravity_nm[j].abs() / n as f64;
        let row = nuisance_row(s.qd_rad_s[j], s.gravity_nm[j].abs());
        match fixed_gain {
            Some(a) => y[r] = t - a * model_j[k],
            None => {
                // A gravity torque constant to rounding carries no gain.
                x[(r, 0)] = if gstd > 1e-9 { model_j[k] } else { 0.0 };
                y[r] = t;
            }
        }
        for (c, v) in row.iter().enumerate() {
            // One way only: the direction steps are left out (see `slides_both_ways`).
            let step = c == 1 || c == 2;
            x[(r, 1 + c)] = if step && !both_ways { 0.0 } else { *v };
        }
    }
    let (beta, cov, resid) = solve_columns(&x, &y, fixed_gain.is_none().then_some(0))?;
    let gain = fixed_gain.unwrap_or(beta[0]);
    let mut friction = [0.0; FRICTION_TERMS];
    friction.copy_from_slice(&beta.as_slice()[1..1 + FRICTION_TERMS]);
    let friction_at = |v: f64, load_nm: f64| -> f64 {
        nuisance_row(v, load_nm)[..FRICTION_TERMS]
            .iter()
            .zip(&friction)
            .map(|(r, c)| r * c)
            .sum()
    };
    let power: Vec<f64> = used
        .iter()
        .map(|&k| &samples[k])
        .map(|s| friction_at(s.qd_rad_s[j], s.gravity_nm[j].abs()) * s.qd_rad_s[j])
        .collect();
    let r2 = {
        let mean = y.mean();
        let ss_tot: f64 = y.iter().map(|v| (v - mean) * (v - mean)).sum();
        if ss_tot > 0.0 {
            1.0 - resid.norm_squared() / ss_tot
        } else {
            0.0
        }
    };
    let fit = JointFit {
        gain,
        gain_se: if fixed_gain.is_some() {
            0.0
        } else {
            cov[(0, 0)].max(0.0).sqrt()
        },
        offset_nm: beta[NUISANCE],
        friction,
        friction_at_0_1_nm: friction_at(0.1, mean_abs_g),
        r2,
        residual_rms_nm: rms(resid.iter().copied()),
        gravity_std_nm: gstd,
        neglected_rms_nm: rms(used.iter().map(|&k| samples[k].neglected_nm[j])),
        samples: n,
        both_ways,
        friction_power_w: if power.is_empty() {
            0.0
        } else {
            power.iter().sum::<f64>() / power.len() as f64
        },
    };
    Some((fit, resid))
}

/// Fits every joint's torque reading against the model's gravity torque (see the module docs).
/// An entry is `None` where the joint cannot be fitted (it never moves and its gravity torque
/// is constant, or there are fewer samples than parameters).
pub fn fit_joints(samples: &[FitSample], dof: usize) -> Vec<Option<JointFit>> {
    (0..dof)
        .map(|j| {
            let g: Vec<f64> = samples.iter().map(|s| s.gravity_nm[j]).collect();
            fit_one(samples, j, &g, None).map(|(f, _)| f)
        })
        .collect()
}

/// The torques of a unit of each payload parameter at `q`: columns `[∂τ/∂m, ∂τ/∂(m c)]`
/// (n × 4), `c` in the tip frame (see the module docs).
pub fn payload_regressor(chain: &Chain, q: &[f64], gravity: &Vector3) -> DMatrix {
    let n = chain.dof();
    let jac = chain.jacobian(q);
    let r = chain
        .tool_pose(q)
        .rotation
        .to_rotation_matrix()
        .into_inner();
    let gx = Matrix3::new(
        0.0, -gravity.z, gravity.y, gravity.z, 0.0, -gravity.x, -gravity.y, gravity.x, 0.0,
    );
    let jv = jac.fixed_rows::<3>(0);
    let jw = jac.fixed_rows::<3>(3);
    let mut y = DMatrix::zeros(n, 4);
    let col_m = -(jv.transpose() * gravity);
    y.column_mut(0).copy_from(&col_m);
    let rest = jw.transpose() * (gx * r);
    y.columns_mut(1, 3).copy_from(&rest);
    y
}

/// The unmodelled load at the tool, fitted on slow samples.
#[derive(Clone, Debug, PartialEq)]
pub struct PayloadFit {
    /// Mass, kg.
    pub mass_kg: f64,
    /// Its standard error, kg.
    pub mass_se_kg: f64,
    /// Centre of mass in the tip frame, m.
    pub com_in_tip_m: [f64; 3],
    /// Standard errors of the centre of mass (first order), m.
    pub com_se_m: [f64; 3],
    /// The per-joint gains (fitted, or 1 where held).
    pub gains: Vec<f64>,
    /// Rows used: (sample, joint) pairs in which the joint slides.
    pub rows: usize,
    /// RMS residual over every joint without the load (friction and offsets refitted), N·m.
    pub residual_rms_without_nm: f64,
    /// RMS residual over every joint with the load, N·m.
    pub residual_rms_nm: f64,
    /// R² of the torques over every joint (about each joint's own mean).
    pub r2: f64,
    /// Condition number of the final least-squares step (columns scaled to unit norm).
    pub condition: f64,
    /// Gauss–Newton iterations run.
    pub iterations: usize,
}

/// Fits an unmodelled load at the tool together with each joint's friction and offset, and
/// with `fit_gains` each joint's gain where its gravity torque varies (see the module docs);
/// without, every gain is 1 (the map's). `None` when the problem is rank-deficient (too few
/// samples, or poses that never turn the tool enough to tell its centre of mass).
pub fn fit_payload(
    chain: &Chain,
    gravity: &Vector3,
    samples: &[FitSample],
    fit_gains: bool,
) -> Option<PayloadFit> {
    let n = chain.dof();
    let ns = samples.len();
    if ns < 10 {
        return None;
    }
    let ys: Vec<DMatrix> = samples
        .iter()
        .map(|s| payload_regressor(chain, &s.q_rad, gravity))
        .collect();
    let free: Vec<bool> = (0..n)
        .map(|j| {
            let g: Vec<f64> = samples.iter().map(|s| s.gravity_nm[j]).collect();
            fit_gains && std_dev(&g) >= MIN_GRAVITY_STD_NM
        })
        .collect();
    // Gauss–Newton on p = [θ (4) | the free joints' gains | per joint the nuisance terms]: the
    // model a_j (g_j + Y_j θ) + f_j + d_j is linear but for the products a_j θ, so each step
    // solves the linearised problem exactly; with the gains held it is linear (one step).
    let mut gain_col = vec![None; n];
    let mut next = 4;
    for j in 0..n {
        if free[j] {
            gain_col[j] = Some(next);
            next += 1;
        }
    }
    let nuis = next;
    let two_way: Vec<bool> = (0..n).map(|j| slides_both_ways(samples, j)).collect();
    let cols = nuis + NUISANCE * n;
    // The rows: (sample, joint) where the joint slides.
    let pairs: Vec<(usize, usize)> = (0..ns)
        .flat_map(|k| (0..n).map(move |j| (k, j)))
        .filter(|&(k, j)| slides(&samples[k], j))
        .collect();
    let rows = pairs.len();
    let mut gains = vec![1.0; n];
    let mut p = DVector::zeros(cols);
    let mut condition = f64::INFINITY;
    let mut cov_theta = DMatrix::zeros(4, 4);
    let mut iterations = 0;
    for it in 0..30 {
        iterations = it + 1;
        let theta = p.rows(0, 4).into_owned();
        let mut x = DMatrix::zeros(rows, cols);
        let mut y = DVector::zeros(rows);
        for (r, &(k, j)) in pairs.iter().enumerate() {
            let s = &samples[k];
            {
                let load = (ys[k].row(j) * &theta)[0];
                let row = nuisance_row(s.qd_rad_s[j], s.gravity_nm[j].abs());
                let base = nuis + NUISANCE * j;
                let nuisance: f64 = (0..NUISANCE).map(|c| row[c] * p[base + c]).sum();
                y[r] = s.tau_nm[j] - gains[j] * (s.gravity_nm[j] + load) - nuisance;
                for c in 0..4 {
                    x[(r, c)] = gains[j] * ys[k][(j, c)];
                }
                if let Some(gc) = gain_col[j] {
                    x[(r, gc)] = s.gravity_nm[j] + load;
                }
                for (c, v) in row.iter().enumerate() {
                    let step = c == 1 || c == 2;
                    x[(r, base + c)] = if step && !two_way[j] { 0.0 } else { *v };
                }
            }
        }
        if (0..4).any(|c| x.column(c).norm() == 0.0) {
            return None;
        }
        let keep: Vec<usize> = (0..cols).filter(|&c| x.column(c).norm() > 0.0).collect();
        let (delta, cov, cond) = least_squares(&x.select_columns(keep.iter()), &y)?;
        condition = cond;
        let mut step = DVector::zeros(cols);
        for (r, &c) in keep.iter().enumerate() {
            step[c] = delta[r];
        }
        p += &step;
        for j in 0..n {
            if let Some(gc) = gain_col[j] {
                gains[j] = p[gc];
            }
        }
        cov_theta = cov.view((0, 0), (4, 4)).into_owned();
        if !fit_gains || step.norm() < 1e-10 * (1.0 + p.norm()) {
            break;
        }
    }
    let theta = p.rows(0, 4).into_owned();
    // Residuals with and without the load (friction and offsets refitted, gains as fitted).
    let mut res_with = Vec::new();
    let mut res_without = Vec::new();
    let mut ss_tot = 0.0;
    for j in 0..n {
        let with: Vec<f64> = samples
            .iter()
            .zip(&ys)
            .map(|(s, yk)| s.gravity_nm[j] + (yk.row(j) * &theta)[0])
            .collect();
        let without: Vec<f64> = samples.iter().map(|s| s.gravity_nm[j]).collect();
        let taus: Vec<f64> = samples
            .iter()
            .filter(|s| slides(s, j))
            .map(|s| s.tau_nm[j])
            .collect();
        let mean = taus.iter().sum::<f64>() / taus.len().max(1) as f64;
        ss_tot += taus.iter().map(|t| (t - mean) * (t - mean)).sum::<f64>();
        let gain = (!free[j]).then_some(gains[j]);
        if let Some((_, r)) = fit_one(samples, j, &with, gain) {
            res_with.extend(r.iter().copied());
        }
        if let Some((_, r)) = fit_one(samples, j, &without, gain) {
            res_without.extend(r.iter().copied());
        }
    }
    let ss_res: f64 = res_with.iter().map(|r| r * r).sum();
    let m = theta[0];
    let h = Vector3::new(theta[1], theta[2], theta[3]);
    let com = if m.abs() > 0.0 {
        h / m
    } else {
        Vector3::zeros()
    };
    // First-order error of c = h / m: ∂c/∂m = −h/m², ∂c/∂h = I/m.
    let mut com_se = [0.0; 3];
    for (a, se) in com_se.iter_mut().enumerate() {
        let mut grad = DVector::zeros(4);
        grad[0] = -h[a] / (m * m);
        grad[1 + a] = 1.0 / m;
        *se = (grad.transpose() * &cov_theta * &grad)[0].max(0.0).sqrt();
    }
    Some(PayloadFit {
        mass_kg: m,
        mass_se_kg: cov_theta[(0, 0)].max(0.0).sqrt(),
        com_in_tip_m: [com.x, com.y, com.z],
        com_se_m: com_se,
        gains,
        rows,
        residual_rms_without_nm: rms(res_without.into_iter()),
        residual_rms_nm: rms(res_with.iter().copied()),
        r2: if ss_tot > 0.0 {
            1.0 - ss_res / ss_tot
        } else {
            0.0
        },
        condition,
        iterations,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use copre_robot::math::default_gravity;

    fn arx() -> Chain {
        copre_robot::models::arx_l5().unwrap()
    }

    /// Poses spread over the ARX's workspace (deterministic).
    fn poses(k: usize) -> Vec<Vec<f64>> {
        (0..k)
            .map(|i| {
                let t = i as f64 * 0.37;
                vec![
                    0.8 * (0.3 * t).sin(),
                    1.0 + 0.6 * (0.5 * t).sin(),
                    0.9 + 0.5 * (0.7 * t + 1.0).sin(),
                    -0.8 + 0.7 * (1.1 * t).sin(),
                    0.9 * (0.9 * t + 0.5).sin(),
                    1.2 * (1.3 * t).sin(),
                ]
            })
            .collect()
    }

    #[test]
    fn payload_regressor_matches_the_chain_with_the_payload() {
        let chain = arx();
        let g = default_gravity();
        let (m, c) = (0.3, Vector3::new(0.04, -0.02, 0.03));
        let loaded = chain.with_tip_payload(m, c, Matrix3::zeros());
        for q in poses(20) {
            let want = loaded.gravity_torques(&q, &g) - chain.gravity_torques(&q, &g);
            let theta = DVector::from_vec(vec![m, m * c.x, m * c.y, m * c.z]);
            let got = payload_regressor(&chain, &q, &g) * theta;
            assert!((want - got).amax() < 1e-12);
        }
    }

    fn samples_of(chain: &Chain, truth: &Chain, gains: &[f64], flip: usize) -> Vec<FitSample> {
        let g = default_gravity();
        poses(400)
            .into_iter()
            .enumerate()
            .map(|(i, q)| {
                let qd: Vec<f64> = (0..6).map(|j| 0.1 * ((i + j) as f64 * 0.9).sin()).collect();
                let gt = truth.gravity_torques(&q, &g);
                let tau: Vec<f64> = (0..6)
                    .map(|j| {
                        let s = if j == flip { -1.0 } else { 1.0 };
                        s * gains[j] * gt[j] + 0.05 * qd[j].signum() + 0.3 * qd[j] + 0.01
                    })
                    .collect();
                FitSample {
                    gravity_nm: chain.gravity_torques(&q, &g).iter().copied().collect(),
                    neglected_nm: vec![0.0; 6],
                    q_rad: q,
                    qd_rad_s: qd,
                    tau_nm: tau,
                }
            })
            .collect()
    }

    /// Synthetic torques with a flipped joint and known gains: the fit returns them exactly.
    #[test]
    fn joint_fit_recovers_sign_gain_friction_and_offset() {
        let chain = arx();
        let gains = [1.0, 0.9, 1.1, 1.05, 0.95, 1.0];
        let fits = fit_joints(&samples_of(&chain, &chain, &gains, 2), 6);
        for j in 1..5 {
            let f = fits[j].as_ref().unwrap();
            let want = if j == 2 { -gains[j] } else { gains[j] };
            assert!((f.gain - want).abs() < 1e-9, "joint {j}: {f:?}");
            assert!((f.friction[1] - 0.05).abs() < 1e-9 && (f.offset_nm - 0.01).abs() < 1e-9);
            assert!((f.friction[0] - 0.3).abs() < 1e-9, "{f:?}");
            assert!(f.determined() && f.r2 > 0.999999);
        }
        // Joint 1 (a vertical axis) carries no gravity: its gain is not determined.
        assert!(!fits[0].as_ref().unwrap().determined());
    }

    /// A joint that slides one way only: its Coulomb steps cannot be told from the offset and
    /// the gain, so the fit is not taken as determining its sign or scale (on a 15 s simulated
    /// G1 log a one-way shoulder joint was read as a flipped sign).
    #[test]
    fn one_way_motion_determines_nothing() {
        let chain = arx();
        let mut samples = samples_of(&chain, &chain, &[1.0; 6], usize::MAX);
        for s in &mut samples {
            s.qd_rad_s[1] = s.qd_rad_s[1].abs().max(0.06);
        }
        let f = fit_joints(&samples, 6)[1].clone().unwrap();
        assert!(!f.both_ways && !f.determined(), "{f:?}");
        assert!(fit_joints(&samples, 6)[2].as_ref().unwrap().determined());
    }

    /// Samples of a wrong length or with a NaN are left out of the slow stretches, not read.
    #[test]
    fn unsound_samples_are_left_out() {
        let st = |t: f64, v: f64, n: usize| JointState {
            t_secs: t,
            q_rad: vec![0.1; n],
            qd_rad_s: vec![v; n],
            tau_nm: vec![0.0; n],
        };
        let mut states: Vec<JointState> = (0..10).map(|k| st(k as f64 * 0.01, 0.1, 6)).collect();
        states[4] = st(0.04, f64::NAN, 6);
        states[7] = st(0.07, 0.1, 3);
        let kept: Vec<usize> = slow_samples(&states, &[], &SlowStretch::default())
            .into_iter()
            .map(|(i, _)| i)
            .collect();
        assert_eq!(kept, vec![1, 2]);
    }

    /// A 200 g load 5 cm out at the tool, under unknown gains: recovered exactly.
    #[test]
    fn payload_fit_recovers_mass_and_centre_of_mass() {
        let chain = arx();
        let c = Vector3::new(0.05, 0.01, -0.02);
        let truth = chain.with_tip_payload(0.2, c, Matrix3::zeros());
        let gains = [1.0, 0.92, 1.07, 1.04, 0.95, 1.0];
        let samples = samples_of(&chain, &truth, &gains, usize::MAX);
        let p = fit_payload(&chain, &default_gravity(), &samples, true).unwrap();
        assert!((p.mass_kg - 0.2).abs() < 1e-6, "{p:?}");
        for a in 0..3 {
            assert!((p.com_in_tip_m[a] - c[a]).abs() < 1e-6, "{p:?}");
        }
        assert!(p.residual_rms_nm < 1e-6 && p.residual_rms_without_nm > 1e-3);
    }
}
