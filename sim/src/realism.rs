//! The simulator's realism settings that no source pins down, as options: the readout's current
//! noise, the envelope of the broad contact-free motion and load-dependent gearbox friction. Their defaults are the simulator's
//! assumptions (see [`crate::readout`] and [`crate::broad`]); `copre sim record` takes each as a
//! flag so that their effect on thresholds and recall can be swept and stated.

use serde::{Deserialize, Serialize};

use crate::{Error, Result};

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
    /// The default: 3–15 cm/s and at most 0.8 rad/s (assumed: "varies pose, direction and
    /// speed", the pushing speeds 2–6 cm/s inside it).
    pub const DEFAULT: Self = Self {
        min_speed_m_s: 0.03,
        max_speed_m_s: 0.15,
        max_rotation_rad_s: 0.8,
    };
}

impl Default for BroadEnvelope {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// The realism settings of a recording.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Realism {
    /// Multiplies the readout's current-noise σ (1: [`crate::readout::ReadoutConfig`]'s
    /// defaults).
    pub noise_scale: f64,
    /// The broad motion's envelope.
    pub broad: BroadEnvelope,
    /// Load-dependent gearbox friction: each joint's Coulomb level grows by this fraction of
    /// the torque it transmits (0: load-independent friction, the default).
    #[serde(default)]
    pub load_friction: f64,
}

impl Realism {
    /// The defaults.
    pub const DEFAULT: Self = Self {
        noise_scale: 1.0,
        broad: BroadEnvelope::DEFAULT,
        load_friction: 0.0,
    };

    /// Whether these are the defaults.
    pub fn is_default(&self) -> bool {
        *self == Self::DEFAULT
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

impl Default for Realism {
    fn default() -> Self {
        Self::DEFAULT
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate_and_bad_values_are_named() {
        assert!(Realism::DEFAULT.validate().is_ok());
        assert!(Realism::default().is_default());
        let mut r = Realism::DEFAULT;
        r.noise_scale = -1.0;
        assert!(matches!(
            r.validate(),
            Err(Error::InvalidParameter {
                name: "noise_scale",
                ..
            })
        ));
        let mut r = Realism::DEFAULT;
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
