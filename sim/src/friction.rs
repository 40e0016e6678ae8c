//! Joint friction: smoothed Coulomb + viscous + offset per joint, perturbed per robot instance and
//! drifting slowly with temperature over a run.
//!
//! # Model
//! `τ_f(v, t) = s(t)·(Fc·tanh(k·v) + Fv·v) + Fo`, the torque the joint loses to friction at joint
//! velocity `v` (same sign as `v`; the plant applies `−τ_f`). This is OpenArm's identified form
//! `Fc·tanh(0.1·k'·v) + Fv·v + Fo` (robots.md §3.4) with `k = 0.1·k'`.
//!
//! # Magnitudes
//! - ARX joints 1–3 (DM-J4340): the mean of OpenArm's two DM4340 joints, Fc 0.283 N·m,
//!   Fv 0.709 N·m·s/rad, Fo −0.025 N·m, and k = 0.1 × their geometric mean (61.5) = 6.15 s/rad
//!   (k spans a factor 4.5, so it is averaged on a log scale).
//! - ARX joints 4–6 (DM-J4310): the mean of OpenArm's three DM4310 joints, Fc 0.105, Fv 0.0617,
//!   Fo −0.015, k = 0.1 × 66.2 = 6.62 s/rad.
//! - G1: no measured friction exists (robots.md §3.3); the simulation placeholders (frictionloss
//!   0.2 N·m on the 5020 joints, 0.1 on the 4010 wrist pitch/yaw, damping 0.05 N·m·s/rad) are taken
//!   as a floor, Fo 0, and a smoothing slope of 20 s/rad (96 % of Fc at 0.1 rad/s).
//!
//! # Per-instance perturbation (seeded)
//! ARX: Fc, k, Fv and Fo each × (1 + U(−0.3, 0.3)), independently per joint. G1: Fc and Fv
//! × (1 + U(0, 0.6)), i.e. 1.3 ± 0.3 times the floor and never below it; k × (1 + U(−0.3, 0.3)).
//!
//! # Thermal drift
//! Grease thins and friction falls as an actuator warms. `s(t) = 1 − δ·(1 − e^{−(t + t₀)/τ})` with
//! τ = 600 s (a small actuator's thermal time constant), δ ~ U(0.05, 0.15) per instance (the
//! warm-up loss of Coulomb + viscous friction), and t₀ ~ U(0, 600) s, how long the robot had been
//! running before this run. Over a 120 s run friction falls by 0.3–2.7 %. No source gives these three
//! numbers for these motors; they are stated assumptions. Fo does not drift.

use rand::Rng;

use crate::RobotKind;
use crate::rng::{Stream, stream_rng};

/// Friction parameters of one joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointFriction {
    /// Coulomb level Fc, N·m.
    pub coulomb_nm: f64,
    /// Smoothing slope k of `tanh(k·v)`, s/rad.
    pub tanh_slope_s_rad: f64,
    /// Viscous coefficient Fv, N·m·s/rad.
    pub viscous_nm_s_rad: f64,
    /// Constant offset Fo, N·m.
    pub offset_nm: f64,
}

impl JointFriction {
    /// The friction torque at `qd_rad_s`, N·m, with the velocity-dependent part scaled by `scale`.
    pub fn torque_nm(&self, qd_rad_s: f64, scale: f64) -> f64 {
        scale
            * (self.coulomb_nm * (self.tanh_slope_s_rad * qd_rad_s).tanh()
                + self.viscous_nm_s_rad * qd_rad_s)
            + self.offset_nm
    }
}

/// The temperature drift of a run, `s(t) = 1 − δ·(1 − e^{−(t + t₀)/τ})`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThermalDrift {
    /// δ: the fraction of Coulomb + viscous friction lost when fully warm.
    pub warm_loss: f64,
    /// τ, s.
    pub time_constant_secs: f64,
    /// t₀: how long the actuators had been running when the run started, s.
    pub warm_start_secs: f64,
}

impl ThermalDrift {
    /// No drift.
    pub const NONE: Self = Self {
        warm_loss: 0.0,
        time_constant_secs: 600.0,
        warm_start_secs: 0.0,
    };

    /// The scale `s(t)` at run time `t_secs`.
    pub fn scale(&self, t_secs: f64) -> f64 {
        let tau = self.time_constant_secs.max(1e-9);
        1.0 - self.warm_loss * (1.0 - (-(t_secs + self.warm_start_secs) / tau).exp())
    }
}

/// The friction of every joint of one robot instance.
#[derive(Clone, Debug, PartialEq)]
pub struct FrictionModel {
    joints: Vec<JointFriction>,
    drift: ThermalDrift,
}

impl FrictionModel {
    /// The unperturbed class values of `robot`'s joints (see the module docs).
    pub fn nominal_joints(robot: RobotKind) -> Vec<JointFriction> {
        let dm4340 = JointFriction {
            coulomb_nm: (0.40 + 0.166) / 2.0,
            tanh_slope_s_rad: 0.1 * (29.065f64 * 130.038).sqrt(),
            viscous_nm_s_rad: (0.604 + 0.813) / 2.0,
            offset_nm: (0.008 - 0.058) / 2.0,
        };
        let dm4310 = JointFriction {
            coulomb_nm: (0.050 + 0.093 + 0.172) / 3.0,
            tanh_slope_s_rad: 0.1 * (151.771f64 * 242.287 * 7.888).cbrt(),
            viscous_nm_s_rad: (0.029 + 0.072 + 0.084) / 3.0,
            offset_nm: (0.005 + 0.009 - 0.059) / 3.0,
        };
        let g1 = |coulomb_nm| JointFriction {
            coulomb_nm,
            tanh_slope_s_rad: 20.0,
            viscous_nm_s_rad: 0.05,
            offset_nm: 0.0,
        };
        match robot {
            RobotKind::Arx => vec![dm4340, dm4340, dm4340, dm4310, dm4310, dm4310],
            RobotKind::G1 => vec![
                g1(0.2),
                g1(0.2),
                g1(0.2),
                g1(0.2),
                g1(0.2),
                g1(0.1),
                g1(0.1),
            ],
        }
    }

    /// The friction of the robot instance `seed` (perturbation and drift drawn from the
    /// [`Stream::Friction`] stream).
    pub fn sample(robot: RobotKind, seed: u64) -> Self {
        let mut rng = stream_rng(seed, Stream::Friction);
        let sym = |rng: &mut rand_chacha::ChaCha8Rng| 1.0 + rng.random_range(-0.3..=0.3);
        let joints = Self::nominal_joints(robot)
            .into_iter()
            .map(|j| match robot {
                RobotKind::Arx => JointFriction {
                    coulomb_nm: j.coulomb_nm * sym(&mut rng),
                    tanh_slope_s_rad: j.tanh_slope_s_rad * sym(&mut rng),
                    viscous_nm_s_rad: j.viscous_nm_s_rad * sym(&mut rng),
                    offset_nm: j.offset_nm * sym(&mut rng),
                },
                RobotKind::G1 => JointFriction {
                    coulomb_nm: j.coulomb_nm * (1.0 + rng.random_range(0.0..=0.6)),
                    tanh_slope_s_rad: j.tanh_slope_s_rad * sym(&mut rng),
                    viscous_nm_s_rad: j.viscous_nm_s_rad * (1.0 + rng.random_range(0.0..=0.6)),
                    offset_nm: 0.0,
                },
            })
            .collect();
        let drift = ThermalDrift {
            warm_loss: rng.random_range(0.05..=0.15),
            time_constant_secs: 600.0,
            warm_start_secs: rng.random_range(0.0..=600.0),
        };
        Self { joints, drift }
    }

    /// A model with the given joints and drift (for tests and custom robots).
    pub fn new(joints: Vec<JointFriction>, drift: ThermalDrift) -> Self {
        Self { joints, drift }
    }

    /// The same instance with another drift, e.g. a different warm start for the next run.
    pub fn with_drift(mut self, drift: ThermalDrift) -> Self {
        self.drift = drift;
        self
    }

    /// Per-joint parameters.
    pub fn joints(&self) -> &[JointFriction] {
        &self.joints
    }

    /// The drift of this run.
    pub fn drift(&self) -> &ThermalDrift {
        &self.drift
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// Friction torque of `joint` at `qd_rad_s` and run time `t_secs`, N·m. Panics if `joint` is
    /// out of range (a programming error: the plant and the model are built for the same robot).
    pub fn torque_nm(&self, joint: usize, qd_rad_s: f64, t_secs: f64) -> f64 {
        self.joints[joint].torque_nm(qd_rad_s, self.drift.scale(t_secs))
    }

    /// Friction torques of all joints at velocities `qd_rad_s` (one per joint; extra entries are
    /// ignored, missing ones read as 0 rad/s), written to `out_nm`.
    pub fn torques_nm(&self, qd_rad_s: &[f64], t_secs: f64, out_nm: &mut [f64]) {
        let s = self.drift.scale(t_secs);
        for (i, (j, out)) in self.joints.iter().zip(out_nm.iter_mut()).enumerate() {
            *out = j.torque_nm(qd_rad_s.get(i).copied().unwrap_or(0.0), s);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn friction_opposes_motion_and_has_the_class_magnitudes() {
        let j = FrictionModel::nominal_joints(RobotKind::Arx)[0];
        // DM4340 class: Fc = 0.283, Fv = 0.7085, Fo = −0.025, k = 0.1·√(29.065·130.038) = 6.148.
        assert!((j.coulomb_nm - 0.283).abs() < 1e-12);
        assert!((j.tanh_slope_s_rad - 6.1478).abs() < 1e-3);
        // At +1 rad/s: 0.283·tanh(6.148) + 0.7085 − 0.025 = 0.96648.
        assert!((j.torque_nm(1.0, 1.0) - (0.283 * 6.1478f64.tanh() + 0.7085 - 0.025)).abs() < 1e-4);
        // Friction net of the offset is odd in v: it opposes motion in both directions.
        for v in [0.01, 0.1, 1.0] {
            let up = j.torque_nm(v, 1.0) - j.offset_nm;
            let down = j.torque_nm(-v, 1.0) - j.offset_nm;
            assert!(up > 0.0 && (up + down).abs() < 1e-12);
        }
        // At rest only the offset is left.
        assert_eq!(j.torque_nm(0.0, 1.0), j.offset_nm);
        let wrist = FrictionModel::nominal_joints(RobotKind::Arx)[5];
        assert!((wrist.coulomb_nm - 0.105).abs() < 1e-12 && wrist.viscous_nm_s_rad < 0.07);
    }

    #[test]
    fn instances_stay_within_their_perturbation_bounds() {
        let nominal = FrictionModel::nominal_joints(RobotKind::Arx);
        for seed in 0..50 {
            let m = FrictionModel::sample(RobotKind::Arx, seed);
            for (j, n) in m.joints().iter().zip(&nominal) {
                let r = j.coulomb_nm / n.coulomb_nm;
                assert!((0.7..=1.3).contains(&r), "{r}");
                let r = j.viscous_nm_s_rad / n.viscous_nm_s_rad;
                assert!((0.7..=1.3).contains(&r), "{r}");
            }
            let g1 = FrictionModel::sample(RobotKind::G1, seed);
            assert_eq!(g1.dof(), 7);
            for (j, floor) in g1.joints().iter().zip([0.2, 0.2, 0.2, 0.2, 0.2, 0.1, 0.1]) {
                assert!(j.coulomb_nm >= floor && j.coulomb_nm <= 1.6 * floor + 1e-12);
                assert!(j.viscous_nm_s_rad >= 0.05);
            }
        }
        assert_ne!(
            FrictionModel::sample(RobotKind::Arx, 1),
            FrictionModel::sample(RobotKind::Arx, 2)
        );
    }

    #[test]
    fn same_seed_gives_identical_friction() {
        let a = FrictionModel::sample(RobotKind::G1, 42);
        let b = FrictionModel::sample(RobotKind::G1, 42);
        assert_eq!(a, b);
        let mut ta = [0.0; 7];
        let mut tb = [0.0; 7];
        a.torques_nm(&[0.3; 7], 12.5, &mut ta);
        b.torques_nm(&[0.3; 7], 12.5, &mut tb);
        assert_eq!(ta.map(f64::to_bits), tb.map(f64::to_bits));
    }

    #[test]
    fn drift_lowers_friction_slowly() {
        let m = FrictionModel::sample(RobotKind::Arx, 3);
        let d = m.drift();
        assert!(d.scale(0.0) <= 1.0 && d.scale(120.0) < d.scale(0.0));
        // Over a 120 s run the scale falls by at most 15 %·(1 − e^{−0.2}) = 2.7 %.
        assert!(d.scale(0.0) - d.scale(120.0) < 0.15 * (1.0 - (-0.2f64).exp()) + 1e-12);
        assert!(m.torque_nm(0, 0.5, 120.0) < m.torque_nm(0, 0.5, 0.0));
        assert_eq!(ThermalDrift::NONE.scale(1e4), 1.0);
    }
}
