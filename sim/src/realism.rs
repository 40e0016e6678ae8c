//! The simulator's realism settings that no source pins down, as options: the readout's current
//! noise, the envelope of the broad contact-free motion and load-dependent gearbox friction.
//! `copre sim record` takes each as a flag so that their effect on thresholds and recall can be
//! swept and stated.
//!
//! The defaults are per robot ([`Realism::for_robot`]). The G1's are the simulator's first
//! assumptions ([`Realism::LEGACY`]), under which its benchmark already ranks the methods as the
//! paper's real G1 does. The ARX's come from a sweep of all four settings against the paper's
//! real-ARX figures (README, "The benchmark in simulation"): readout noise × 3, broad motion at
//! 3–5 cm/s and at most 0.3 rad/s, and 10 % friction loss per gear stage. Each is inside what
//! the sources allow. No source gives the DM motors' current noise; the vendor SDK filters the
//! torque reading hard. The paper gives no broad speeds. Planetary gear stages pass roughly
//! 80–95 % of the torque. At 15 % per stage the benchmark came closer still to the paper's (the
//! dynamics baseline at 6.7 % combined recall), but the L5's soft position gains then leave the
//! tip up to 1 cm short of its command, and the insertion demo misses gaps it finds at 10 %.

use serde::{Deserialize, Serialize};

use crate::{Error, Result, RobotKind};

/// How fast the broad contact-free motion moves between its waypoints.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BroadEnvelope {
    /// Slowest Cartesian segment speed, m/s (speeds are log-uniform in the range).
    pub min_speed_m_s: f64,
    /// Fastest Cartesian segment speed, m/s.
    pub max_speed_m_s: f64,
    /// Fastest rotation of the tip, rad/s.
    pub max_rotation_rad_s: f64,
}

impl BroadEnvelope {
    /// The G1's (and the first) envelope: 3–15 cm/s and at most 0.8 rad/s (assumed: "varies
    /// pose, direction and speed", the pushing speeds 2–6 cm/s inside it).
    pub const WIDE: Self = Self {
        min_speed_m_s: 0.03,
        max_speed_m_s: 0.15,
        max_rotation_rad_s: 0.8,
    };

    /// The ARX's envelope: 3–5 cm/s and at most 0.3 rad/s, the pushing task's own speeds.
    pub const SLOW: Self = Self {
        min_speed_m_s: 0.03,
        max_speed_m_s: 0.05,
        max_rotation_rad_s: 0.3,
    };
}

/// The realism settings of a recording.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Realism {
    /// Multiplies the readout's current-noise σ (1: [`crate::readout::ReadoutConfig`]'s
    /// defaults).
    pub noise_scale: f64,
    /// The broad motion's envelope.
    pub broad: BroadEnvelope,
    /// Load-dependent gearbox friction, as the fraction of the transmitted torque each gear
    /// stage loses: a joint's Coulomb level grows by `1 − (1 − f)ⁿ` of its motor torque for n
    /// stages ([`crate::sim_arm::load_friction_per_joint`]; 0: load-independent friction).
    #[serde(default)]
    pub load_friction: f64,
}

impl Realism {
    /// The simulator's first assumptions, for every robot: the readouts' own noise, the
    /// [`BroadEnvelope::WIDE`] envelope, no load-dependent friction. Recordings whose manifest
    /// names no realism settings were made with these.
    pub const LEGACY: Self = Self {
        noise_scale: 1.0,
        broad: BroadEnvelope::WIDE,
        load_friction: 0.0,
    };

    /// The ARX's defaults: readout noise × 3, the [`BroadEnvelope::SLOW`] envelope, 10 %
    /// friction loss per gear stage.
    pub const ARX: Self = Self {
        noise_scale: 3.0,
        broad: BroadEnvelope::SLOW,
        load_friction: 0.1,
    };

    /// The defaults of `robot` (see the module documentation for where they come from).
    pub fn for_robot(robot: RobotKind) -> Self {
        match robot {
            RobotKind::Arx => Self::ARX,
            RobotKind::G1 => Self::LEGACY,
        }
    }

    /// Whether these are `robot`'s defaults.
    pub fn is_default_for(&self, robot: RobotKind) -> bool {
        *self == Self::for_robot(robot)
    }

    /// Checks the values.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the first value out of range.
    pub fn validate(&self) -> Result<()> {
        let b = &self.broad;
        let checks = [
            (
                "noise_scale",
                self.noise_scale,
                self.noise_scale.is_finite() && (0.0..=100.0).contains(&self.noise_scale),
                "a factor in [0, 100]",
            ),
            (
                "load_friction",
                self.load_friction,
                self.load_friction.is_finite() && (0.0..=0.5).contains(&self.load_friction),
                "a fraction in [0, 0.5]",
            ),
            (
                "broad.min_speed_m_s",
                b.min_speed_m_s,
                b.min_speed_m_s.is_finite() && b.min_speed_m_s >= 0.005,
                "a speed of at least 0.005 m/s",
            ),
            (
                "broad.max_speed_m_s",
                b.max_speed_m_s,
                b.max_speed_m_s.is_finite()
                    && b.max_speed_m_s >= b.min_speed_m_s
                    && b.max_speed_m_s <= 0.5,
                "a speed from the minimum speed to 0.5 m/s",
            ),
            (
                "broad.max_rotation_rad_s",
                b.max_rotation_rad_s,
                b.max_rotation_rad_s.is_finite() && (0.05..=3.0).contains(&b.max_rotation_rad_s),
                "a rate in [0.05, 3] rad/s",
            ),
        ];
        for (name, value, ok, expected) in checks {
            if !ok {
                return Err(Error::InvalidParameter {
                    name,
                    value,
                    expected,
                });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate_and_bad_values_are_named() {
        for robot in [RobotKind::Arx, RobotKind::G1] {
            let r = Realism::for_robot(robot);
            assert!(r.validate().is_ok());
            assert!(r.is_default_for(robot));
        }
        assert!(!Realism::ARX.is_default_for(RobotKind::G1));
        let mut r = Realism::LEGACY;
        r.noise_scale = -1.0;
        assert!(matches!(
            r.validate(),
            Err(Error::InvalidParameter {
                name: "noise_scale",
                ..
            })
        ));
        let mut r = Realism::ARX;
        r.broad.max_speed_m_s = 0.01;
        assert!(matches!(
            r.validate(),
            Err(Error::InvalidParameter {
                name: "broad.max_speed_m_s",
                ..
            })
        ));
    }
}
