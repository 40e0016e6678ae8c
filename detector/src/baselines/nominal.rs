//! The nominal model the model-based baselines believe: the URDF's rigid-body dynamics (the
//! model folder's chain), gravity, and the nominal joint friction where the robot has one.
//!
//! Friction per joint: `τ_f = F_c·tanh(k·q̇) + F_v·q̇` (N·m). The ARX L5 has no active joint
//! friction parameters (none); the G1 arm uses the nominal values of unitree_mujoco's
//! `g1_29dof.xml` (robots.md §2.3 and §3.3): damping 0.05 N·m·s/rad, frictionloss 0.2 N·m on the
//! 5020-motor joints (shoulder pitch/roll/yaw, elbow, wrist roll) and 0.1 N·m on the 4010-motor
//! wrist pitch and yaw, smoothed with k = 20 s/rad.

use copre_robot::Chain;
use copre_robot::math::Vector3;
use serde::{Deserialize, Serialize};

use crate::data::WindowSpec;
use crate::method::RobotKind;
use crate::{Error, Result};

/// One joint's nominal friction.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointFriction {
    /// Coulomb level F_c, N·m.
    pub coulomb_nm: f64,
    /// Slope k of the tanh that smooths the Coulomb term, s/rad.
    pub tanh_slope_s_rad: f64,
    /// Viscous coefficient F_v (damping), N·m·s/rad.
    pub viscous_nm_s_rad: f64,
}

impl JointFriction {
    /// No friction.
    pub const NONE: JointFriction = JointFriction {
        coulomb_nm: 0.0,
        tanh_slope_s_rad: 0.0,
        viscous_nm_s_rad: 0.0,
    };

    /// The friction torque at velocity `qd_rad_s`, N·m.
    pub fn torque_nm(&self, qd_rad_s: f64) -> f64 {
        self.coulomb_nm * (self.tanh_slope_s_rad * qd_rad_s).tanh()
            + self.viscous_nm_s_rad * qd_rad_s
    }
}

/// The nominal friction of a robot's joints (zero for the ARX and unknown robots).
pub fn nominal_friction(kind: RobotKind, joints: usize) -> Vec<JointFriction> {
    match kind {
        RobotKind::G1 if joints == 7 => [0.2, 0.2, 0.2, 0.2, 0.2, 0.1, 0.1]
            .map(|coulomb_nm| JointFriction {
                coulomb_nm,
                tanh_slope_s_rad: 20.0,
                viscous_nm_s_rad: 0.05,
            })
            .to_vec(),
        _ => vec![JointFriction::NONE; joints],
    }
}

/// The standard gravity vector of the base frame, m/s² (an upright base).
pub fn default_gravity() -> [f64; 3] {
    let g = copre_robot::math::default_gravity();
    [g.x, g.y, g.z]
}

/// Checks a friction list and a gravity vector for `joints` joints.
///
/// # Errors
/// [`Error::InvalidConfig`] naming the field.
pub fn check_nominal(friction: &[JointFriction], gravity: &[f64; 3], joints: usize) -> Result<()> {
    if friction.len() != joints {
        return Err(Error::InvalidConfig {
            field: "architecture.friction",
            message: format!("{} joints' values, the model has {joints}", friction.len()),
        });
    }
    let finite = friction.iter().all(|f| {
        f.coulomb_nm.is_finite() && f.tanh_slope_s_rad.is_finite() && f.viscous_nm_s_rad.is_finite()
    });
    if !finite || !gravity.iter().all(|g| g.is_finite()) {
        return Err(Error::InvalidConfig {
            field: "architecture.friction",
            message: "friction and gravity must be finite".to_owned(),
        });
    }
    Ok(())
}

/// The chain's equations of motion with friction: what both baselines evaluate per sample.
#[derive(Clone, Debug)]
pub(crate) struct Nominal {
    pub chain: Chain,
    pub gravity: Vector3,
    pub friction: Vec<JointFriction>,
}

/// The step of the directional finite difference of M along q̇, s (see [`Nominal::coriolis_t_qd`]).
const MDOT_STEP_SECS: f64 = 1e-5;

impl Nominal {
    /// Friction torques at `qd`, N·m.
    pub fn friction_nm(&self, qd: &[f64]) -> Vec<f64> {
        self.friction
            .iter()
            .zip(qd)
            .map(|(f, v)| f.torque_nm(*v))
            .collect()
    }

    /// `M(q) q̈ + c(q, q̇) + g(q) + τ_f(q̇)`, N·m.
    pub fn inverse_dynamics(&self, q: &[f64], qd: &[f64], qdd: &[f64]) -> Vec<f64> {
        let tau = self.chain.rnea(q, qd, qdd, &self.gravity, None);
        tau.iter()
            .zip(self.friction_nm(qd))
            .map(|(t, f)| t + f)
            .collect()
    }

    /// The generalised momentum `p = M(q) q̇`.
    pub fn momentum(&self, q: &[f64], qd: &[f64]) -> Vec<f64> {
        let m = self.chain.mass_matrix(q);
        let v = nalgebra::DVector::from_column_slice(qd);
        (m * v).iter().copied().collect()
    }

    /// `C(q, q̇)ᵀ q̇ = Ṁ q̇ − C q̇`, from `Ṁ + ... = C + Cᵀ` (the skew-symmetry property). `Ṁ` is
    /// the directional derivative of M along q̇ by a central difference with step
    /// `h = 1e-5 s` (`(M(q + h q̇) − M(q − h q̇)) / 2h`, error O(h²)); `C q̇` is RNEA at zero
    /// acceleration and zero gravity.
    pub fn coriolis_t_qd(&self, q: &[f64], qd: &[f64]) -> Vec<f64> {
        let h = MDOT_STEP_SECS;
        let plus: Vec<f64> = q.iter().zip(qd).map(|(a, v)| a + h * v).collect();
        let minus: Vec<f64> = q.iter().zip(qd).map(|(a, v)| a - h * v).collect();
        let mdot = (self.chain.mass_matrix(&plus) - self.chain.mass_matrix(&minus)) / (2.0 * h);
        let v = nalgebra::DVector::from_column_slice(qd);
        let mdot_qd = mdot * &v;
        let zero = vec![0.0; qd.len()];
        let c_qd = self.chain.rnea(q, qd, &zero, &Vector3::zeros(), None);
        mdot_qd
            .iter()
            .zip(c_qd.iter())
            .map(|(a, b)| a - b)
            .collect()
    }

    /// Gravity torques g(q), N·m.
    pub fn gravity_nm(&self, q: &[f64]) -> Vec<f64> {
        self.chain
            .gravity_torques(q, &self.gravity)
            .iter()
            .copied()
            .collect()
    }
}

/// The window of a model-based baseline: its last `history` samples, no horizon, no exclusion.
pub(crate) fn model_window(history: usize) -> WindowSpec {
    WindowSpec {
        history,
        horizon: 0,
        state_exclusion: false,
    }
}

/// `(field, stored, expected)` sizes of a model-based baseline's stored architecture for an arm
/// of `joints` joints.
pub(crate) fn model_sizes(
    stored_joints: usize,
    friction: &[JointFriction],
    joints: usize,
) -> Vec<(&'static str, usize, usize)> {
    vec![
        ("architecture.joints", stored_joints, joints),
        ("architecture.friction", friction.len(), joints),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coriolis_transpose_satisfies_the_skew_symmetry_property() {
        // qd·(Ṁ − 2C) qd = 0 ⇔ qd·(Cᵀqd) = qd·(Ṁqd) − qd·(Cqd) = qd·(C qd).
        let chain = copre_robot::models::arx_l5().unwrap();
        let n = Nominal {
            chain,
            gravity: Vector3::zeros(),
            friction: vec![JointFriction::NONE; 6],
        };
        let q = [0.3, 1.1, 0.9, -0.4, 0.5, 0.2];
        let qd = [0.8, -0.6, 1.2, 0.9, -1.5, 2.0];
        let ct = n.coriolis_t_qd(&q, &qd);
        let c = n.chain.rnea(&q, &qd, &[0.0; 6], &Vector3::zeros(), None);
        let lhs: f64 = qd.iter().zip(&ct).map(|(a, b)| a * b).sum();
        let rhs: f64 = qd.iter().zip(c.iter()).map(|(a, b)| a * b).sum();
        assert!(
            (lhs - rhs).abs() < 1e-6 * rhs.abs().max(1e-3),
            "{lhs} vs {rhs}"
        );
        assert!(ct.iter().zip(c.iter()).any(|(a, b)| (a - b).abs() > 1e-4));
    }

    #[test]
    fn the_g1_has_nominal_friction_and_the_arx_none() {
        let g1 = nominal_friction(RobotKind::G1, 7);
        assert_eq!(g1[0].coulomb_nm, 0.2);
        assert_eq!(g1[6].coulomb_nm, 0.1);
        assert!((g1[0].torque_nm(1.0) - (0.2 * 20f64.tanh() + 0.05)).abs() < 1e-15);
        assert!(
            nominal_friction(RobotKind::Arx, 6)
                .iter()
                .all(|f| f.torque_nm(3.0) == 0.0)
        );
    }
}
