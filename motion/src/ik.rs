//! Damped-least-squares inverse kinematics on a [`Chain`]: turns the Cartesian paths of the
//! motions into joint commands that respect the joints' position and speed limits.
//!
//! # Method
//! Each iteration linearises the tool pose at `q`: the error is `e = [p* − p; w·log(R* Rᵀ)]`
//! (base frame; `w` = [`IkConfig::orientation_weight_m`] turns radians into metres so both parts
//! count alike), the step is `Δq = Jwᵀ (Jw Jwᵀ + λ² I)⁻¹ e` with `Jw` the geometric Jacobian with its
//! angular rows scaled by `w`, plus, on redundant arms, a null-space pull towards a posture,
//! `(I − Jw⁺ Jw) k (q_posture − q)` (first iteration of each solve). The step is capped at [`IkConfig::max_step_rad`] and the
//! result clamped into the limits shrunk by [`IkConfig::limit_margin_rad`], so an unreachable
//! target ends at the limit rather than beyond it (the solution then reports its residual).
//! Warm-started from the previous command along a path, two or three iterations suffice.
//! Joint speeds ([`IkSolver::joint_velocity`]) are clamped to the URDF's speed limits scaled by
//! [`IkConfig::velocity_limit_fraction`]; [`IkSolver::speed_limits_rad_s`] gives the bounds a
//! streamed path must keep ([`crate::JointStreamer`] refuses a step beyond them).
//!
//! # Why this solver and not a QP
//! The planner had a second solver, a differential-IK quadratic program (clarabel) with the same
//! limits. Measured side by side on the demos' poses it needed hundreds of QP steps to converge
//! where this one needs two or three Newton iterations, so it was removed (see
//! `ARCHITECTURE.md`).

use copre_robot::Chain;
use copre_robot::math::{DMatrix, DVector, Isometry3, Vector3};

/// Settings of the solver.
#[derive(Clone, Debug, PartialEq)]
pub struct IkConfig {
    /// Iterations at most per solve.
    pub max_iterations: usize,
    /// Position residual that counts as converged, m.
    pub tolerance_m: f64,
    /// Orientation residual that counts as converged, rad.
    pub tolerance_rad: f64,
    /// Damping λ of the least-squares step, m (in the weighted error's unit).
    pub damping: f64,
    /// Length that weighs one radian of orientation error against one metre of position error, m.
    pub orientation_weight_m: f64,
    /// Largest joint change per iteration, rad.
    pub max_step_rad: f64,
    /// Distance kept from every joint limit, rad.
    pub limit_margin_rad: f64,
    /// Gain of the null-space pull towards the posture (per iteration, 0 = none).
    pub posture_gain: f64,
    /// Fraction of each joint's URDF speed limit the streamed motion may use, in (0, 1].
    pub velocity_limit_fraction: f64,
    /// Speed limit of joints whose URDF gives none (infinite or zero), rad/s.
    pub fallback_velocity_rad_s: f64,
}

impl Default for IkConfig {
    fn default() -> Self {
        Self {
            max_iterations: 100,
            tolerance_m: 1e-6,
            tolerance_rad: 1e-5,
            damping: 1e-3,
            orientation_weight_m: 0.2,
            max_step_rad: 0.2,
            limit_margin_rad: 0.02,
            posture_gain: 0.1,
            velocity_limit_fraction: 1.0,
            fallback_velocity_rad_s: 2.0,
        }
    }
}

/// The result of one solve.
#[derive(Clone, Debug, PartialEq)]
pub struct IkSolution {
    /// Joint positions, rad (always inside the shrunk limits).
    pub q_rad: Vec<f64>,
    /// Remaining position error, m.
    pub position_error_m: f64,
    /// Remaining orientation error, rad.
    pub orientation_error_rad: f64,
    /// Iterations used.
    pub iterations: usize,
}

impl IkSolution {
    /// Whether the residuals are within `tolerance_m` and `tolerance_rad`.
    pub fn within(&self, tolerance_m: f64, tolerance_rad: f64) -> bool {
        self.position_error_m <= tolerance_m && self.orientation_error_rad <= tolerance_rad
    }
}

/// A damped-least-squares solver for one chain.
#[derive(Clone, Debug)]
pub struct IkSolver {
    chain: Chain,
    lower_rad: Vec<f64>,
    upper_rad: Vec<f64>,
    speed_rad_s: Vec<f64>,
    posture_rad: Option<Vec<f64>>,
    config: IkConfig,
}

/// Pose error `[p* − p; log(R* Rᵀ)]` in the base frame.
pub fn pose_error(target: &Isometry3, current: &Isometry3) -> (Vector3, Vector3) {
    let dp = target.translation.vector - current.translation.vector;
    let dr = (target.rotation * current.rotation.inverse()).scaled_axis();
    (dp, dr)
}

impl IkSolver {
    /// A solver for `chain` within its URDF limits (infinite limits stay unbounded).
    pub fn new(chain: &Chain, config: IkConfig) -> Self {
        let limits = chain.limits();
        let m = config.limit_margin_rad.max(0.0);
        let lower_rad = limits.joints.iter().map(|j| j.lower_rad + m).collect();
        let upper_rad = limits.joints.iter().map(|j| j.upper_rad - m).collect();
        let fraction = config.velocity_limit_fraction.clamp(f64::MIN_POSITIVE, 1.0);
        let speed_rad_s = limits
            .joints
            .iter()
            .map(|j| {
                if j.velocity_rad_s.is_finite() && j.velocity_rad_s > 0.0 {
                    fraction * j.velocity_rad_s
                } else {
                    config.fallback_velocity_rad_s
                }
            })
            .collect();
        Self {
            chain: chain.clone(),
            lower_rad,
            upper_rad,
            speed_rad_s,
            posture_rad: None,
            config,
        }
    }

    /// The same solver pulling, in the null space, towards `posture_rad` (one entry per joint).
    pub fn with_posture(mut self, posture_rad: &[f64]) -> Self {
        self.posture_rad = Some(posture_rad.to_vec());
        self
    }

    /// The chain solved for.
    pub fn chain(&self) -> &Chain {
        &self.chain
    }

    /// The settings.
    pub fn config(&self) -> &IkConfig {
        &self.config
    }

    /// The joints' speed bounds, rad/s (the URDF's limits × [`IkConfig::velocity_limit_fraction`]).
    pub fn speed_limits_rad_s(&self) -> &[f64] {
        &self.speed_rad_s
    }

    /// Clamps `q` into the solver's (shrunk) limits.
    pub fn clamp(&self, q: &mut [f64]) {
        for ((x, lo), hi) in q.iter_mut().zip(&self.lower_rad).zip(&self.upper_rad) {
            *x = x.clamp(*lo, *hi);
        }
    }

    /// Weighted Jacobian `Jw` (angular rows × w) at `q`.
    fn weighted_jacobian(&self, q: &[f64]) -> DMatrix {
        let j = self.chain.jacobian(q);
        let w = self.config.orientation_weight_m;
        let n = self.chain.dof();
        DMatrix::from_fn(6, n, |r, c| if r < 3 { j[(r, c)] } else { w * j[(r, c)] })
    }

    /// `Jwᵀ (Jw Jwᵀ + λ² I)⁻¹`, the damped pseudo-inverse (n × 6).
    fn damped_pinv(&self, jw: &DMatrix) -> DMatrix {
        let l2 = self.config.damping * self.config.damping;
        let mut a = jw * jw.transpose();
        for i in 0..6 {
            a[(i, i)] += l2;
        }
        match a.cholesky() {
            Some(ch) => jw.transpose() * ch.inverse(),
            None => DMatrix::zeros(jw.ncols(), 6),
        }
    }

    /// Solves for the tool pose `target` (base frame) starting from `q_seed`.
    pub fn solve(&self, target: &Isometry3, q_seed: &[f64]) -> IkSolution {
        let n = self.chain.dof();
        let mut q: Vec<f64> = (0..n)
            .map(|i| q_seed.get(i).copied().unwrap_or(0.0))
            .collect();
        self.clamp(&mut q);
        let w = self.config.orientation_weight_m;
        let mut iterations = 0;
        loop {
            let (dp, dr) = pose_error(target, &self.chain.tool_pose(&q));
            let done =
                dp.norm() <= self.config.tolerance_m && dr.norm() <= self.config.tolerance_rad;
            if done || iterations >= self.config.max_iterations {
                return IkSolution {
                    q_rad: q,
                    position_error_m: dp.norm(),
                    orientation_error_rad: dr.norm(),
                    iterations,
                };
            }
            iterations += 1;
            let e = DVector::from_column_slice(&[dp.x, dp.y, dp.z, w * dr.x, w * dr.y, w * dr.z]);
            let jw = self.weighted_jacobian(&q);
            let pinv = self.damped_pinv(&jw);
            let mut dq = &pinv * e;
            // The posture pull acts on the first iteration of a solve only: along a path the
            // solves are warm-started, so it still draws the arm to the posture, while the
            // following iterations converge on the pose undisturbed.
            if let Some(posture) = &self.posture_rad
                && n > 6
                && iterations == 1
                && self.config.posture_gain > 0.0
            {
                let pull = DVector::from_fn(n, |i, _| {
                    self.config.posture_gain * (posture.get(i).copied().unwrap_or(0.0) - q[i])
                });
                let null = DMatrix::identity(n, n) - &pinv * &jw;
                dq += null * pull;
            }
            let biggest = dq.amax();
            if biggest > self.config.max_step_rad {
                dq *= self.config.max_step_rad / biggest;
            }
            for (x, d) in q.iter_mut().zip(dq.iter()) {
                *x += d;
            }
            self.clamp(&mut q);
        }
    }

    /// Joint velocities (rad/s) that move the tool with `linear_m_s` and `angular_rad_s`
    /// (base frame) at `q`, by the same damped pseudo-inverse, each clamped to its speed bound.
    pub fn joint_velocity(
        &self,
        q: &[f64],
        linear_m_s: &Vector3,
        angular_rad_s: &Vector3,
    ) -> Vec<f64> {
        let w = self.config.orientation_weight_m;
        let jw = self.weighted_jacobian(q);
        let v = DVector::from_column_slice(&[
            linear_m_s.x,
            linear_m_s.y,
            linear_m_s.z,
            w * angular_rad_s.x,
            w * angular_rad_s.y,
            w * angular_rad_s.z,
        ]);
        (self.damped_pinv(&jw) * v)
            .iter()
            .zip(&self.speed_rad_s)
            .map(|(x, lim)| x.clamp(-lim, *lim))
            .collect()
    }

    /// Solves from each of `seeds` and keeps the solution that converged (within `tolerance_m`,
    /// `tolerance_rad`) furthest from the joint limits, measured as the smallest distance of any
    /// joint to its limit relative to the joint's range. `None` if none converged.
    pub fn solve_best_of(
        &self,
        target: &Isometry3,
        seeds: &[Vec<f64>],
        tolerance_m: f64,
        tolerance_rad: f64,
    ) -> Option<IkSolution> {
        let mut best: Option<(f64, IkSolution)> = None;
        for seed in seeds {
            let s = self.solve(target, seed);
            if !s.within(tolerance_m, tolerance_rad) {
                continue;
            }
            let margin = self.limit_margin(&s.q_rad);
            if best.as_ref().is_none_or(|(m, _)| margin > *m) {
                best = Some((margin, s));
            }
        }
        best.map(|(_, s)| s)
    }

    /// Smallest relative distance of any joint of `q` to its (shrunk) limits, in [0, 0.5].
    pub fn limit_margin(&self, q: &[f64]) -> f64 {
        q.iter()
            .zip(&self.lower_rad)
            .zip(&self.upper_rad)
            .map(|((x, lo), hi)| {
                let range = hi - lo;
                if range.is_finite() && range > 0.0 {
                    ((x - lo).min(hi - x) / range).max(0.0)
                } else {
                    0.5
                }
            })
            .fold(0.5, f64::min)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use copre_robot::models::{arx_l5, g1_right_arm};

    #[test]
    fn recovers_the_pose_of_a_known_configuration() {
        for chain in [arx_l5().unwrap(), g1_right_arm().unwrap()] {
            let n = chain.dof();
            let q_true: Vec<f64> = (0..n).map(|i| 0.3 + 0.1 * i as f64).collect();
            let target = chain.tool_pose(&q_true);
            let seed: Vec<f64> = q_true.iter().map(|q| q + 0.15).collect();
            let solver = IkSolver::new(&chain, IkConfig::default()).with_posture(&q_true);
            let s = solver.solve(&target, &seed);
            assert!(s.within(1e-6, 1e-5), "{s:?}");
            let back = chain.tool_pose(&s.q_rad);
            let (dp, dr) = pose_error(&target, &back);
            assert!(dp.norm() < 1e-6 && dr.norm() < 1e-5);
        }
    }

    #[test]
    fn unreachable_target_stays_inside_the_limits() {
        let chain = arx_l5().unwrap();
        let solver = IkSolver::new(&chain, IkConfig::default());
        let far = Isometry3::translation(2.0, 0.0, 0.5);
        let s = solver.solve(&far, &[0.0, 1.0, 1.0, 0.0, 0.0, 0.0]);
        assert!(s.position_error_m > 1.0);
        let lim = chain.limits();
        for (q, j) in s.q_rad.iter().zip(&lim.joints) {
            assert!(*q >= j.lower_rad && *q <= j.upper_rad, "{q} outside {j:?}");
        }
    }

    #[test]
    fn joint_velocity_reproduces_the_tool_twist() {
        let chain = arx_l5().unwrap();
        let q = [0.1, 1.2, 1.0, -0.3, 0.2, 0.1];
        let solver = IkSolver::new(&chain, IkConfig::default());
        let v = Vector3::new(0.03, -0.01, 0.02);
        let w = Vector3::new(0.0, 0.1, 0.0);
        let qd = solver.joint_velocity(&q, &v, &w);
        let j = chain.jacobian(&q);
        let twist = &j * DVector::from_column_slice(&qd);
        for i in 0..3 {
            assert!((twist[i] - v[i]).abs() < 1e-4, "{twist:?}");
            assert!((twist[i + 3] - w[i]).abs() < 1e-3, "{twist:?}");
        }
    }
}
