//! Bias tracking: the residual bias b re-estimated while the arm works, for signals that drift
//! (motors warming up, friction thinning, current-sensor offsets wandering) after the model was
//! trained and calibrated.
//!
//! The paper's b is the mean training residual, fixed. With tracking switched on, every scored
//! sample whose score stays below a freeze level moves b towards the sample's residual by the
//! fraction `1 − e^{−Δt/τ_b}` (an exponential moving average with time constant τ_b). A score at
//! or above the freeze level (a contact may be starting) freezes b, and it stays frozen for
//! `hold_secs` after the last such score, so that neither a contact nor its decay is learnt as
//! bias.
//!
//! # The settings
//! - τ_b = [`DEFAULT_TIME_CONSTANT_SECS`] (30 s): ten times the longest push of the protocol, so
//!   that a contact that stays below the freeze level for a whole push moves b by less than a
//!   tenth of its residual; and a twentieth of the motors' 600 s thermal time constant, so that
//!   b keeps up with a warm-up. It is chosen from these two bounds, not swept.
//! - The freeze level: the [`FREEZE_PERCENTILE`]th percentile of the model's own scores on its
//!   contact-free training runs (in the score's unit), fitted like b and σ. It does not depend
//!   on γ, so a tracked model is calibrated like any other, with tracking on.
//! - `hold_secs` = [`DEFAULT_HOLD_SECS`] (2 s): longer than a confirmation (K samples) and the
//!   force's decay after a push ends.

use serde::{Deserialize, Serialize};

/// τ_b, s (see the module docs).
pub const DEFAULT_TIME_CONSTANT_SECS: f64 = 30.0;

/// How long b stays frozen after the last score at or above the freeze level, s.
pub const DEFAULT_HOLD_SECS: f64 = 2.0;

/// The percentile of the training runs' scores that freezes b.
pub const FREEZE_PERCENTILE: f64 = 99.0;

/// The settings of bias tracking, in `config.json` as `bias_tracking`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BiasTracking {
    /// τ_b, s.
    pub time_constant_secs: f64,
    /// Scores at or above this freeze b (the score's unit).
    pub freeze_score: f64,
    /// b stays frozen this long after the last such score, s.
    pub hold_secs: f64,
}

impl BiasTracking {
    /// What is wrong with these settings, if anything: (field, expected).
    pub fn invalid(&self) -> Option<(&'static str, &'static str)> {
        let pos = |x: f64| x.is_finite() && x > 0.0;
        if !(pos(self.time_constant_secs) && self.time_constant_secs <= 1e6) {
            Some(("time_constant_secs", "a finite time in (0, 1e6] s"))
        } else if !pos(self.freeze_score) {
            Some(("freeze_score", "a finite score > 0"))
        } else if !(self.hold_secs.is_finite() && (0.0..=3600.0).contains(&self.hold_secs)) {
            Some(("hold_secs", "a time in [0, 3600] s"))
        } else {
            None
        }
    }
}

/// The tracked bias of a running detector.
#[derive(Clone, Debug, PartialEq)]
pub struct BiasState {
    bias_nm: Vec<f64>,
    last_t: Option<f64>,
    frozen_until: f64,
}

impl BiasState {
    /// The state at the start, from the model's fixed b.
    pub fn new(bias_nm: &[f64]) -> Self {
        Self {
            bias_nm: bias_nm.to_vec(),
            last_t: None,
            frozen_until: f64::NEG_INFINITY,
        }
    }

    /// The current b, N·m.
    pub fn bias_nm(&self) -> &[f64] {
        &self.bias_nm
    }

    /// A new recording starts (its clock restarts): the next sample opens a new interval,
    /// and any hold ends; b carries over (the detector kept running between recordings).
    pub fn new_recording(&mut self) {
        self.last_t = None;
        self.frozen_until = f64::NEG_INFINITY;
    }

    /// Takes in the sample at `t_secs` with its `score` and its residual corrected by the
    /// current b, `r = τ − τ̂ − b` (N·m).
    pub fn update(&mut self, settings: &BiasTracking, t_secs: f64, score: f64, residual: &[f64]) {
        let last = self.last_t.replace(t_secs);
        if score >= settings.freeze_score || !score.is_finite() {
            self.frozen_until = t_secs + settings.hold_secs;
            return;
        }
        let Some(last) = last else {
            return;
        };
        let dt = t_secs - last;
        if t_secs < self.frozen_until || dt.is_nan() || dt <= 0.0 {
            return;
        }
        let alpha = -(-dt / settings.time_constant_secs).exp_m1();
        for (b, r) in self.bias_nm.iter_mut().zip(residual) {
            *b += alpha * r;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const S: BiasTracking = BiasTracking {
        time_constant_secs: 10.0,
        freeze_score: 1.0,
        hold_secs: 2.0,
    };

    /// Feeds `secs` of a constant raw residual `raw` (τ − τ̂) at 100 Hz with the score `score`.
    fn feed(st: &mut BiasState, t0: f64, secs: f64, raw: f64, score: f64) -> f64 {
        let n = (secs * 100.0).round() as usize;
        for k in 0..n {
            let r = raw - st.bias_nm()[0];
            st.update(&S, t0 + k as f64 * 0.01, score, &[r]);
        }
        t0 + n as f64 * 0.01
    }

    #[test]
    fn the_bias_follows_a_step_with_its_time_constant() {
        let mut st = BiasState::new(&[0.0]);
        feed(&mut st, 0.0, 10.0, 1.0, 0.1);
        // One time constant: 1 − 1/e of the step.
        assert!((st.bias_nm()[0] - (1.0 - (-1.0f64).exp())).abs() < 2e-3);
    }

    #[test]
    fn a_high_score_freezes_the_bias_and_the_hold_outlasts_it() {
        let mut st = BiasState::new(&[0.0]);
        let t = feed(&mut st, 0.0, 1.0, 0.0, 0.1);
        let t = feed(&mut st, t, 3.0, 5.0, 2.0);
        assert_eq!(st.bias_nm(), &[0.0], "learnt while frozen");
        // Below the freeze level again, but inside the hold: still frozen.
        let t = feed(&mut st, t, 1.5, 5.0, 0.1);
        assert_eq!(st.bias_nm(), &[0.0], "learnt during the hold");
        feed(&mut st, t, 1.0, 5.0, 0.1);
        assert!(st.bias_nm()[0] > 0.0);
    }

    #[test]
    fn a_new_recording_restarts_the_clock_and_keeps_the_bias() {
        let mut st = BiasState::new(&[0.0]);
        feed(&mut st, 0.0, 5.0, 1.0, 0.1);
        let b = st.bias_nm()[0];
        st.new_recording();
        // The clock restarts at 0: no negative interval, no jump.
        st.update(&S, 0.0, 0.1, &[1.0 - b]);
        assert_eq!(st.bias_nm()[0], b);
        st.update(&S, 0.01, 0.1, &[1.0 - b]);
        assert!(st.bias_nm()[0] > b);
    }

    #[test]
    fn invalid_settings_are_named() {
        let bad = |f: fn(&mut BiasTracking)| {
            let mut s = S;
            f(&mut s);
            s.invalid().map(|(field, _)| field)
        };
        assert_eq!(S.invalid(), None);
        assert_eq!(
            bad(|s| s.time_constant_secs = 0.0),
            Some("time_constant_secs")
        );
        assert_eq!(bad(|s| s.freeze_score = f64::NAN), Some("freeze_score"));
        assert_eq!(bad(|s| s.hold_secs = -1.0), Some("hold_secs"));
    }
}
