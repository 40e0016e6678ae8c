//! The G1 torso's sway: a standing humanoid under a balance policy is never still, so the arm's
//! base (the torso) tilts by small, slowly varying angles, and gravity turns in the arm's frame.
//!
//! # Model
//! Roll and pitch are each a sum of three sinusoids with frequencies drawn log-uniformly from
//! 0.2–2 Hz, random phases, and amplitudes ∝ 1/f whose sum (the peak tilt) is drawn from
//! 0.5°–1.5°. The plant feels `g_base(t) = R(t)ᵀ g_world`; the nominal model, like a user's
//! gravity compensation that assumes an upright torso, keeps `g_world`. That difference is the
//! modelled error (at 1° it moves 0.017·g, 0.17 m/s², into the arm's horizontal plane).
//!
//! Not modelled: the torso's translation and the inertial (Euler) forces of its angular
//! acceleration. With amplitudes ∝ 1/f the Euler acceleration at the hand (~0.35 m from the
//! waist) is at most ≈ 0.07 m/s² at the 2 Hz end, below the tilt's gravity term; the scene
//! (table, stacks) stays fixed in the arm's base frame.

use std::f64::consts::TAU;

use nalgebra::{UnitQuaternion, Vector3};
use rand::Rng;

use crate::rng::{Stream, stream_rng};

/// One sinusoidal component of a tilt angle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SwayComponent {
    /// Amplitude, rad.
    pub amplitude_rad: f64,
    /// Frequency, Hz.
    pub frequency_hz: f64,
    /// Phase, rad.
    pub phase_rad: f64,
}

/// The torso's roll and pitch over time.
#[derive(Clone, Debug, PartialEq)]
pub struct TorsoSway {
    roll: Vec<SwayComponent>,
    pitch: Vec<SwayComponent>,
}

fn angle(components: &[SwayComponent], t_secs: f64) -> f64 {
    components
        .iter()
        .map(|c| c.amplitude_rad * (TAU * c.frequency_hz * t_secs + c.phase_rad).sin())
        .sum()
}

fn draw_axis(rng: &mut rand_chacha::ChaCha8Rng) -> Vec<SwayComponent> {
    let peak_rad = rng.random_range(0.5f64..=1.5).to_radians();
    let freqs: Vec<f64> = (0..3)
        .map(|_| (rng.random_range(0.2f64.ln()..=2.0f64.ln())).exp())
        .collect();
    let weights: Vec<f64> = freqs.iter().map(|f| 1.0 / f).collect();
    let total: f64 = weights.iter().sum();
    freqs
        .iter()
        .zip(&weights)
        .map(|(&f, &w)| SwayComponent {
            amplitude_rad: peak_rad * w / total,
            frequency_hz: f,
            phase_rad: rng.random_range(0.0..TAU),
        })
        .collect()
}

impl TorsoSway {
    /// No sway: an upright, still base (the ARX's table mount).
    pub fn none() -> Self {
        Self {
            roll: Vec::new(),
            pitch: Vec::new(),
        }
    }

    /// The sway of run `run_seed` (from its [`Stream::Sway`] stream).
    pub fn sample(run_seed: u64) -> Self {
        let mut rng = stream_rng(run_seed, Stream::Sway);
        let roll = draw_axis(&mut rng);
        let pitch = draw_axis(&mut rng);
        Self { roll, pitch }
    }

    /// Roll and pitch at `t_secs`, rad.
    pub fn tilt_rad(&self, t_secs: f64) -> (f64, f64) {
        (angle(&self.roll, t_secs), angle(&self.pitch, t_secs))
    }

    /// The largest tilt the components can add up to, rad (per axis, the larger of the two).
    pub fn peak_rad(&self) -> f64 {
        let sum = |c: &[SwayComponent]| c.iter().map(|x| x.amplitude_rad).sum::<f64>();
        sum(&self.roll).max(sum(&self.pitch))
    }

    /// Orientation of the torso in the world at `t_secs` (roll about x, then pitch about y).
    pub fn world_from_base(&self, t_secs: f64) -> UnitQuaternion<f64> {
        let (roll, pitch) = self.tilt_rad(t_secs);
        UnitQuaternion::from_euler_angles(roll, pitch, 0.0)
    }

    /// `gravity_world` (m/s²) expressed in the tilted base frame at `t_secs`.
    pub fn gravity_in_base(&self, t_secs: f64, gravity_world: &Vector3<f64>) -> Vector3<f64> {
        if self.roll.is_empty() && self.pitch.is_empty() {
            return *gravity_world;
        }
        self.world_from_base(t_secs).inverse() * gravity_world
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sway_is_small_slow_and_seeded() {
        let g = Vector3::new(0.0, 0.0, -9.81);
        for seed in 0..20 {
            let s = TorsoSway::sample(seed);
            let peak = s.peak_rad();
            assert!(peak >= 0.5f64.to_radians() - 1e-12 && peak <= 1.5f64.to_radians() + 1e-12);
            for c in s.roll.iter().chain(&s.pitch) {
                assert!((0.2..=2.0).contains(&c.frequency_hz), "{c:?}");
            }
            let mut max_tilt: f64 = 0.0;
            for k in 0..2000 {
                let t = k as f64 * 0.01;
                let gb = s.gravity_in_base(t, &g);
                assert!((gb.norm() - 9.81).abs() < 1e-9);
                max_tilt = max_tilt.max((gb.z / -9.81).clamp(-1.0, 1.0).acos());
            }
            assert!(
                max_tilt > 0.1f64.to_radians() && max_tilt < 2.2f64.to_radians(),
                "{max_tilt}"
            );
        }
        assert_eq!(TorsoSway::sample(3), TorsoSway::sample(3));
        assert_ne!(TorsoSway::sample(3), TorsoSway::sample(4));
        assert_eq!(TorsoSway::none().gravity_in_base(1.0, &g), g);
    }
}
