//! Differential inverse kinematics as a quadratic program, solved with clarabel.
//!
//! Each step solves, for the joint velocities `q̇` (rad/s),
//!
//! ```text
//! minimise   ‖J q̇ − v_des‖²_W + w_post ‖N (q̇ − k_post (q_post − q))‖² + λ ‖q̇‖²
//! subject to lower + m ≤ q + q̇·dt ≤ upper − m      (joint positions over the step)
//!            |q̇| ≤ f · v_max                        (joint speeds)
//! ```
//!
//! with `J` the tool Jacobian in the chain's base frame (rows `[linear; angular]`, or linear only
//! when no orientation is asked for), `W` the task weights, `v_des` a proportional twist toward
//! the target capped in speed, and the posture term pulling toward a rest configuration within
//! the task's null space (`N = I − J⁺J`), so it never biases where the tool ends up. Joint
//! limits are never crossed: each step's bounds keep `q` inside `[lower + m, upper − m]`.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use copre_robot::Chain;
use copre_robot::math::{DMatrix, DVector, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// Gains, weights and limits of the differential IK.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct DiffIkConfig {
    /// Integration step, s.
    pub dt_secs: f64,
    /// Proportional gain on the position error, 1/s.
    pub position_gain_per_s: f64,
    /// Proportional gain on the orientation error, 1/s.
    pub orientation_gain_per_s: f64,
    /// Cap on the commanded tool speed, m/s.
    pub max_linear_speed_m_s: f64,
    /// Cap on the commanded tool angular speed, rad/s.
    pub max_angular_speed_rad_s: f64,
    /// Weight of the linear task rows, 1/(m/s)².
    pub position_weight: f64,
    /// Weight of the angular task rows, 1/(rad/s)² (0.04 weighs an angular error like the
    /// displacement of a point 0.2 m away).
    pub orientation_weight: f64,
    /// Weight of the posture term, 1/(rad/s)²; small, so it acts in the task's null space.
    pub posture_weight: f64,
    /// Gain of the posture term, 1/s.
    pub posture_gain_per_s: f64,
    /// Damping on the joint speeds (regularises singular configurations), 1/(rad/s)².
    pub damping: f64,
    /// Margin kept inside each joint's position limits, rad (at most a quarter of the range is
    /// used on a narrow joint).
    pub limit_margin_rad: f64,
    /// Fraction of each joint's URDF speed limit the IK may use, in (0, 1].
    pub velocity_limit_fraction: f64,
    /// Speed limit used for joints whose URDF gives none (infinite or zero), rad/s.
    pub fallback_velocity_rad_s: f64,
    /// Iterations [`DiffIk::drive_to`] runs at most.
    pub max_iterations: usize,
    /// Position error at which [`DiffIk::drive_to`] has converged, m.
    pub position_tolerance_m: f64,
    /// Orientation error at which [`DiffIk::drive_to`] has converged, rad.
    pub orientation_tolerance_rad: f64,
    /// [`DiffIk::drive_to`] gives up when no joint moved more than this for
    /// `stall_iterations` steps in a row (a target out of reach or blocked by a limit), rad.
    pub stall_step_rad: f64,
    /// See `stall_step_rad`.
    pub stall_iterations: usize,
}

impl Default for DiffIkConfig {
    /// 10 ms steps, gains 10/s, 0.5 m/s and 2 rad/s caps, half the URDF speed limits, 0.02 rad
    /// limit margin, converged at 0.2 mm and 2 mrad.
    fn default() -> Self {
        Self {
            dt_secs: 0.01,
            position_gain_per_s: 10.0,
            orientation_gain_per_s: 10.0,
            max_linear_speed_m_s: 0.5,
            max_angular_speed_rad_s: 2.0,
            position_weight: 1.0,
            orientation_weight: 0.04,
            posture_weight: 1e-4,
            posture_gain_per_s: 1.0,
            damping: 1e-6,
            limit_margin_rad: 0.02,
            velocity_limit_fraction: 0.5,
            fallback_velocity_rad_s: 2.0,
            max_iterations: 3000,
            position_tolerance_m: 2e-4,
            orientation_tolerance_rad: 2e-3,
            stall_step_rad: 1e-6,
            stall_iterations: 25,
        }
    }
}

impl DiffIkConfig {
    /// Checks every field's range.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] naming the first field out of range.
    pub fn validate(&self) -> Result<()> {
        let positive = [
            ("dt_secs", self.dt_secs),
            ("max_linear_speed_m_s", self.max_linear_speed_m_s),
            ("max_angular_speed_rad_s", self.max_angular_speed_rad_s),
            ("position_weight", self.position_weight),
            ("fallback_velocity_rad_s", self.fallback_velocity_rad_s),
            ("position_tolerance_m", self.position_tolerance_m),
            ("orientation_tolerance_rad", self.orientation_tolerance_rad),
        ];
        for (field, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(Error::InvalidConfig {
                    field,
                    value,
                    reason: "must be finite and > 0",
                });
            }
        }
        let non_negative = [
            ("position_gain_per_s", self.position_gain_per_s),
            ("orientation_gain_per_s", self.orientation_gain_per_s),
            ("orientation_weight", self.orientation_weight),
            ("posture_weight", self.posture_weight),
            ("posture_gain_per_s", self.posture_gain_per_s),
            ("damping", self.damping),
            ("limit_margin_rad", self.limit_margin_rad),
            ("stall_step_rad", self.stall_step_rad),
        ];
        for (field, value) in non_negative {
            if !(value.is_finite() && value >= 0.0) {
                return Err(Error::InvalidConfig {
                    field,
                    value,
                    reason: "must be finite and >= 0",
                });
            }
        }
        let f = self.velocity_limit_fraction;
        if !(f.is_finite() && f > 0.0 && f <= 1.0) {
            return Err(Error::InvalidConfig {
                field: "velocity_limit_fraction",
                value: f,
                reason: "must lie in (0, 1]",
            });
        }
        Ok(())
    }
}

/// Where the tool should go, in the chain's base frame.
#[derive(Clone, Debug, PartialEq)]
pub struct IkTarget {
    /// Target position of the tool frame's origin, m.
    pub position_m: Vector3,
    /// Target orientation of the tool frame (`base_from_tool` rotation); `None` leaves it free.
    pub orientation: Option<UnitQuaternion>,
}

impl IkTarget {
    /// A position-only target.
    pub fn position(position_m: Vector3) -> Self {
        Self {
            position_m,
            orientation: None,
        }
    }

    /// A full pose target (`base_from_tool`).
    pub fn pose(base_from_tool: &copre_robot::math::Isometry3) -> Self {
        Self {
            position_m: base_from_tool.translation.vector,
            orientation: Some(base_from_tool.rotation),
        }
    }
}

/// What [`DiffIk::drive_to`] reached.
#[derive(Clone, Debug, PartialEq)]
pub struct IkOutcome {
    /// Final joint positions, rad.
    pub q_rad: Vec<f64>,
    /// Joint positions after every step, the start excluded, rad.
    pub trajectory_rad: Vec<Vec<f64>>,
    /// Steps run.
    pub iterations: usize,
    /// Final distance from the tool origin to the target position, m.
    pub position_error_m: f64,
    /// Final angle between the tool and target orientations, rad (`None` without an orientation
    /// target).
    pub orientation_error_rad: Option<f64>,
    /// Whether both errors fell below their tolerances.
    pub converged: bool,
}

/// Differential IK for one chain: the QP of the module docs, stepped by [`DiffIk::drive_to`].
#[derive(Clone, Debug)]
pub struct DiffIk<'c> {
    chain: &'c Chain,
    config: DiffIkConfig,
    lower_rad: Vec<f64>,
    upper_rad: Vec<f64>,
    max_speed_rad_s: Vec<f64>,
}

/// Caps a vector's norm.
fn cap(v: Vector3, max: f64) -> Vector3 {
    let n = v.norm();
    if n > max { v * (max / n) } else { v }
}

fn check_finite(v: &[f64], what: &'static str) -> Result<()> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(Error::NotFinite { what })
    }
}

impl<'c> DiffIk<'c> {
    /// Differential IK for `chain`, with the margined position limits and speed limits taken
    /// from its URDF.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] for a bad config.
    pub fn new(chain: &'c Chain, config: DiffIkConfig) -> Result<Self> {
        config.validate()?;
        let limits = chain.limits();
        let mut lower_rad = Vec::with_capacity(chain.dof());
        let mut upper_rad = Vec::with_capacity(chain.dof());
        let mut max_speed_rad_s = Vec::with_capacity(chain.dof());
        for j in &limits.joints {
            let range = j.upper_rad - j.lower_rad;
            let m = if range.is_finite() {
                config.limit_margin_rad.min(range / 4.0)
            } else {
                config.limit_margin_rad
            };
            lower_rad.push(j.lower_rad + m);
            upper_rad.push(j.upper_rad - m);
            let v = if j.velocity_rad_s.is_finite() && j.velocity_rad_s > 0.0 {
                j.velocity_rad_s
            } else {
                config.fallback_velocity_rad_s
            };
            max_speed_rad_s.push(v * config.velocity_limit_fraction);
        }
        Ok(Self {
            chain,
            config,
            lower_rad,
            upper_rad,
            max_speed_rad_s,
        })
    }

    /// The configuration in use.
    pub fn config(&self) -> &DiffIkConfig {
        &self.config
    }

    /// The position limits the IK keeps to (URDF limits shrunk by the margin), rad.
    pub fn position_bounds_rad(&self) -> (&[f64], &[f64]) {
        (&self.lower_rad, &self.upper_rad)
    }

    /// The joint speed limits the IK keeps to, rad/s.
    pub fn speed_limits_rad_s(&self) -> &[f64] {
        &self.max_speed_rad_s
    }

    /// Per-joint bounds on `q̇` for one step from `q`: the speed limit intersected with what keeps
    /// `q + q̇·dt` inside the margined limits. A joint already outside them is driven back at
    /// full speed.
    fn velocity_bounds(&self, q: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let dt = self.config.dt_secs;
        let mut lo = Vec::with_capacity(q.len());
        let mut hi = Vec::with_capacity(q.len());
        for (i, &qi) in q.iter().enumerate() {
            let v = self.max_speed_rad_s[i];
            let mut l = (-v).max((self.lower_rad[i] - qi) / dt);
            let mut h = v.min((self.upper_rad[i] - qi) / dt);
            if l > h {
                // Outside the band: move back toward it as fast as allowed.
                if qi > self.upper_rad[i] {
                    l = -v;
                    h = -v;
                } else {
                    l = v;
                    h = v;
                }
            }
            lo.push(l);
            hi.push(h);
        }
        (lo, hi)
    }

    /// Solves one QP step: the joint speeds (rad/s) that best produce the tool twist
    /// `linear_m_s` (and `angular_rad_s`, when given) in the base frame while pulling toward
    /// `posture_rad`, within the limits.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] when `q_rad` or `posture_rad` do not have one entry per joint,
    /// [`Error::NotFinite`] for non-finite inputs, [`Error::QpSetup`] / [`Error::QpFailed`] when
    /// clarabel refuses the data or finds no solution.
    pub fn solve_velocity(
        &self,
        q_rad: &[f64],
        linear_m_s: &Vector3,
        angular_rad_s: Option<&Vector3>,
        posture_rad: &[f64],
    ) -> Result<Vec<f64>> {
        let n = self.chain.dof();
        for (what, len) in [("q_rad", q_rad.len()), ("posture_rad", posture_rad.len())] {
            if len != n {
                return Err(Error::DimensionMismatch {
                    what,
                    expected: n,
                    got: len,
                });
            }
        }
        check_finite(q_rad, "q_rad")?;
        check_finite(posture_rad, "posture_rad")?;
        check_finite(linear_m_s.as_slice(), "linear_m_s")?;
        if let Some(w) = angular_rad_s {
            check_finite(w.as_slice(), "angular_rad_s")?;
        }
        let c = &self.config;
        let j6 = self.chain.jacobian(q_rad);
        let (jac, target, weights): (DMatrix, DVector, Vec<f64>) = match angular_rad_s {
            Some(w) => {
                let mut t = DVector::zeros(6);
                t.fixed_rows_mut::<3>(0).copy_from(linear_m_s);
                t.fixed_rows_mut::<3>(3).copy_from(w);
                let mut wts = vec![c.position_weight; 3];
                wts.extend([c.orientation_weight; 3]);
                (DMatrix::from_iterator(6, n, j6.iter().copied()), t, wts)
            }
            None => (
                DMatrix::from_iterator(3, n, j6.fixed_rows::<3>(0).iter().copied()),
                DVector::from_column_slice(linear_m_s.as_slice()),
                vec![c.position_weight; 3],
            ),
        };
        let w = DMatrix::from_diagonal(&DVector::from_vec(weights));
        let jt_w = jac.transpose() * &w;
        let posture_speed: DVector = DVector::from_iterator(
            n,
            posture_rad
                .iter()
                .zip(q_rad)
                .map(|(qp, q)| c.posture_gain_per_s * (qp - q)),
        );
        // The posture acts only where the task does not: N = I − J⁺J (symmetric, idempotent),
        // so ‖N(q̇ − q̇_post)‖² = (q̇ − q̇_post)ᵀ N (q̇ − q̇_post) neither biases the tool's end
        // point nor damps the task's own directions. Singular values below 1e-6 count as zero.
        let j_pinv = jac
            .clone()
            .pseudo_inverse(1e-6)
            .map_err(|e| Error::QpSetup {
                message: e.to_string(),
            })?;
        let null = DMatrix::identity(n, n) - j_pinv * &jac;
        let mut p = &jt_w * &jac + &null * c.posture_weight;
        // Symmetrise: N is symmetric in exact arithmetic only.
        p = (&p + p.transpose()) * 0.5;
        for i in 0..n {
            p[(i, i)] += c.damping;
        }
        let lin = -(&jt_w * &target) - (&null * posture_speed) * c.posture_weight;

        // P as the upper triangle in CSC, every diagonal entry kept.
        let (mut colptr, mut rowval, mut nzval) = (vec![0usize], Vec::new(), Vec::new());
        for col in 0..n {
            for row in 0..=col {
                let v = p[(row, col)];
                if v != 0.0 || row == col {
                    rowval.push(row);
                    nzval.push(v);
                }
            }
            colptr.push(nzval.len());
        }
        let p_csc = CscMatrix::new(n, n, colptr, rowval, nzval);
        // A = [I; −I], b = [hi; −lo]: q̇ ≤ hi and −q̇ ≤ −lo.
        let a_csc = CscMatrix::new(
            2 * n,
            n,
            (0..=n).map(|i| 2 * i).collect(),
            (0..n).flat_map(|i| [i, n + i]).collect(),
            (0..n).flat_map(|_| [1.0, -1.0]).collect(),
        );
        let (lo, hi) = self.velocity_bounds(q_rad);
        let b: Vec<f64> = hi.iter().copied().chain(lo.iter().map(|l| -l)).collect();
        let cones = [SupportedConeT::NonnegativeConeT(2 * n)];
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .max_iter(100)
            .build()
            .map_err(|e| Error::QpSetup {
                message: format!("{e:?}"),
            })?;
        let mut solver = DefaultSolver::new(&p_csc, lin.as_slice(), &a_csc, &b, &cones, settings)
            .map_err(|e| Error::QpSetup {
            message: e.to_string(),
        })?;
        solver.solve();
        let sol = &solver.solution;
        match sol.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {}
            status => {
                return Err(Error::QpFailed {
                    status: format!("{status:?}"),
                    iterations: sol.iterations,
                });
            }
        }
        // Interior-point solutions sit within the solver's tolerance of the bounds; clamp so
        // the step never crosses a limit by that sliver.
        Ok(sol
            .x
            .iter()
            .zip(lo.iter().zip(&hi))
            .map(|(x, (l, h))| x.clamp(*l, *h))
            .collect())
    }

    /// Position error (m, base frame) and orientation error (rotation vector, rad, base frame)
    /// of the tool at `q_rad` relative to `target`.
    pub fn errors(&self, q_rad: &[f64], target: &IkTarget) -> (Vector3, Option<Vector3>) {
        let pose = self.chain.tool_pose(q_rad);
        let e_pos = target.position_m - pose.translation.vector;
        let e_rot = target
            .orientation
            .map(|r| (r * pose.rotation.inverse()).scaled_axis());
        (e_pos, e_rot)
    }

    /// Drives the chain from `q0_rad` toward `target` by repeated QP steps, pulling toward
    /// `posture_rad` (`None`: stay near `q0_rad`). Stops on convergence, on a stall (a target out
    /// of reach or behind a limit) or after `max_iterations`; the outcome says which, and every
    /// intermediate configuration lies within the margined limits.
    ///
    /// # Errors
    /// As [`DiffIk::solve_velocity`]; [`Error::NotFinite`] for a non-finite target.
    pub fn drive_to(
        &self,
        q0_rad: &[f64],
        target: &IkTarget,
        posture_rad: Option<&[f64]>,
    ) -> Result<IkOutcome> {
        self.chain.check_dof("q0_rad", q0_rad.len())?;
        check_finite(target.position_m.as_slice(), "target position")?;
        if let Some(r) = &target.orientation {
            check_finite(r.coords.as_slice(), "target orientation")?;
        }
        let c = &self.config;
        let posture: Vec<f64> = posture_rad.unwrap_or(q0_rad).to_vec();
        let mut q = q0_rad.to_vec();
        let mut trajectory = Vec::new();
        let mut stalled = 0;
        let mut iterations = 0;
        let converged = |e_pos: &Vector3, e_rot: &Option<Vector3>| {
            e_pos.norm() < c.position_tolerance_m
                && e_rot.is_none_or(|r| r.norm() < c.orientation_tolerance_rad)
        };
        loop {
            let (e_pos, e_rot) = self.errors(&q, target);
            if converged(&e_pos, &e_rot)
                || iterations >= c.max_iterations
                || stalled >= c.stall_iterations
            {
                return Ok(IkOutcome {
                    converged: converged(&e_pos, &e_rot),
                    position_error_m: e_pos.norm(),
                    orientation_error_rad: e_rot.map(|r| r.norm()),
                    q_rad: q,
                    trajectory_rad: trajectory,
                    iterations,
                });
            }
            let v = cap(e_pos * c.position_gain_per_s, c.max_linear_speed_m_s);
            let w = e_rot.map(|r| cap(r * c.orientation_gain_per_s, c.max_angular_speed_rad_s));
            let qd = self.solve_velocity(&q, &v, w.as_ref(), &posture)?;
            let mut biggest: f64 = 0.0;
            for (qi, qdi) in q.iter_mut().zip(&qd) {
                let step = qdi * c.dt_secs;
                biggest = biggest.max(step.abs());
                *qi += step;
            }
            stalled = if biggest < c.stall_step_rad {
                stalled + 1
            } else {
                0
            };
            trajectory.push(q.clone());
            iterations += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unconstrained_step_is_the_least_squares_solution() {
        let chain = copre_robot::models::arx_l5().unwrap();
        let config = DiffIkConfig {
            posture_weight: 0.0,
            damping: 0.0,
            ..DiffIkConfig::default()
        };
        let ik = DiffIk::new(&chain, config).unwrap();
        let q = [0.1, 1.0, 1.2, -0.3, 0.2, 0.1];
        let v = Vector3::new(0.01, -0.02, 0.015);
        let w = Vector3::new(0.05, 0.0, -0.04);
        let qd = ik.solve_velocity(&q, &v, Some(&w), &q).unwrap();
        // Square, well-conditioned J: the weighted least-squares solution is J⁻¹ [v; w].
        let j = chain.jacobian(&q);
        let j = DMatrix::from_iterator(6, 6, j.iter().copied());
        let mut t = DVector::zeros(6);
        t.fixed_rows_mut::<3>(0).copy_from(&v);
        t.fixed_rows_mut::<3>(3).copy_from(&w);
        let want = j.lu().solve(&t).unwrap();
        for i in 0..6 {
            assert!(
                (qd[i] - want[i]).abs() < 1e-6,
                "joint {i}: {} vs {}",
                qd[i],
                want[i]
            );
        }
    }

    #[test]
    fn a_step_respects_speed_and_position_bounds() {
        let chain = copre_robot::models::arx_l5().unwrap();
        let ik = DiffIk::new(&chain, DiffIkConfig::default()).unwrap();
        let (lower, upper) = ik.position_bounds_rad();
        // Joint 2 sits 1 mrad inside its margined upper bound; ask for a huge twist.
        let mut q = vec![0.0, 1.0, 1.0, 0.0, 0.0, 0.0];
        q[2] = upper[2] - 1e-3;
        let qd = ik
            .solve_velocity(
                &q,
                &Vector3::new(5.0, -4.0, 3.0),
                Some(&Vector3::new(0.0, 9.0, 0.0)),
                &q,
            )
            .unwrap();
        let dt = ik.config().dt_secs;
        for i in 0..6 {
            assert!(
                qd[i].abs() <= ik.speed_limits_rad_s()[i] + 1e-12,
                "joint {i}: {}",
                qd[i]
            );
            let next = q[i] + qd[i] * dt;
            assert!(
                next <= upper[i] + 1e-12 && next >= lower[i] - 1e-12,
                "joint {i}: {next}"
            );
        }
    }

    #[test]
    fn bad_inputs_are_errors() {
        let chain = copre_robot::models::arx_l5().unwrap();
        let ik = DiffIk::new(&chain, DiffIkConfig::default()).unwrap();
        let q = [0.0; 6];
        assert!(matches!(
            ik.solve_velocity(&q[..5], &Vector3::zeros(), None, &q),
            Err(Error::DimensionMismatch { .. })
        ));
        assert!(matches!(
            ik.solve_velocity(&q, &Vector3::new(f64::NAN, 0.0, 0.0), None, &q),
            Err(Error::NotFinite { .. })
        ));
        let bad = DiffIkConfig {
            velocity_limit_fraction: 1.5,
            ..DiffIkConfig::default()
        };
        assert!(DiffIk::new(&chain, bad).is_err());
    }
}
