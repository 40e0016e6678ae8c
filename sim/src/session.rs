//! A later working session of the same robot instance: runs recorded after the arm has worked
//! for a while since its detector was calibrated, so that the joint signals have drifted.
//!
//! # What drifts
//! - **The torque constant.** The motors' rotors carry NdFeB magnets, whose remanence falls by
//!   about 0.12 % per kelvin (the reversible temperature coefficient of sintered NdFeB, e.g.
//!   −0.11 to −0.12 %/°C in Arnold Magnetic Technologies' and Vacuumschmelze's N-grade data); the
//!   torque per ampere falls with it. The drivers derive torque from current with the constant
//!   of the cold motor, so a warm motor's reading over-states its torque by `1 / (1 + α·ΔT)`.
//!   ΔT, the rise of each motor above its temperature in the calibration session, approaches
//!   `ΔT_max` with the thermal time constant τ = 600 s of [`crate::friction`]; `ΔT_max` is
//!   drawn per motor, U(10, 30) K. No source gives these motors' temperature under this duty:
//!   the range is an assumption.
//! - **Friction** falls on as the grease thins ([`crate::friction::ThermalDrift`]): the run's
//!   warm start is the instance's own plus the session's age, so a session an hour later sees
//!   the instance's fully warm friction.
//! - **The current-sensor offsets** belong to the session's power cycle: every run of a later
//!   session shares the offsets drawn from the session's seed (each protocol run is its own
//!   power cycle and draws its own).

use rand::Rng;

use crate::rng::{Stream, stream_rng};

/// Reversible temperature coefficient of the magnets' remanence (and the torque constant),
/// 1/K.
pub const KT_TEMPERATURE_COEFF_PER_K: f64 = -0.0012;

/// Thermal time constant of the motors, s (the friction model's).
pub const THERMAL_TIME_CONSTANT_SECS: f64 = 600.0;

/// The range of each motor's temperature rise above the calibration session when fully warm, K
/// (an assumption, see the module docs).
pub const RISE_RANGE_K: (f64, f64) = (10.0, 30.0);

/// A run of a later session.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LaterSession {
    /// How long the arm had been working since the calibration session when the run started, s.
    pub after_secs: f64,
    /// The session's power cycle (its current-sensor offsets).
    pub session_seed: u64,
}

impl LaterSession {
    /// Each motor's temperature rise above the calibration session when fully warm, K, for the
    /// robot instance `instance_seed` (its [`Stream::Warming`] stream).
    pub fn full_rise_k(instance_seed: u64, dof: usize) -> Vec<f64> {
        let mut rng = stream_rng(instance_seed, Stream::Warming);
        (0..dof)
            .map(|_| rng.random_range(RISE_RANGE_K.0..=RISE_RANGE_K.1))
            .collect()
    }

    /// Each motor's temperature rise at the start of this run, K.
    pub fn rise_k(&self, instance_seed: u64, dof: usize) -> Vec<f64> {
        let reached = 1.0 - (-self.after_secs.max(0.0) / THERMAL_TIME_CONSTANT_SECS).exp();
        Self::full_rise_k(instance_seed, dof)
            .into_iter()
            .map(|r| r * reached)
            .collect()
    }

    /// The factor by which each joint's torque reading over-states the true torque,
    /// `1 / (1 + α·ΔT)` (the rise is taken as constant within a run: a run lasts a small part
    /// of τ).
    pub fn reading_factors(&self, instance_seed: u64, dof: usize) -> Vec<f64> {
        self.rise_k(instance_seed, dof)
            .into_iter()
            .map(|dt| 1.0 / (1.0 + KT_TEMPERATURE_COEFF_PER_K * dt))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_warm_motor_reads_more_torque_than_it_gives() {
        let cold = LaterSession {
            after_secs: 0.0,
            session_seed: 1,
        };
        assert!(cold.reading_factors(7, 6).iter().all(|&f| f == 1.0));
        let hour = LaterSession {
            after_secs: 3600.0,
            ..cold
        };
        let f = hour.reading_factors(7, 6);
        // 10–30 K at 0.12 %/K: 1.2–3.6 % high, once fully warm (an hour is 6 τ).
        assert!(f.iter().all(|&f| (1.0115..=1.0375).contains(&f)), "{f:?}");
        assert_eq!(f, hour.reading_factors(7, 6));
        assert_ne!(f, hour.reading_factors(8, 6));
        let ten_min = LaterSession {
            after_secs: 600.0,
            ..cold
        };
        let g = ten_min.reading_factors(7, 6);
        assert!(g.iter().zip(&f).all(|(g, f)| 1.0 < *g && g < f));
    }
}
