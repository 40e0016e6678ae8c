//! The velocity reading against the position's rate of change: a log whose q̇ has the other
//! sign, another unit (deg/s, rpm) or is not the joint's velocity at all (a driver that
//! reports 0) trains a detector on wrong inputs; the position readings tell.
//!
//! Per joint, the gain `a` of q̇ ≈ a · Δq/Δt, least squares through the origin, on the samples
//! where the joint moves; Δq/Δt is the central difference over the two neighbouring samples.

use std::borrow::Cow;

use copre_robot::JointState;

use crate::model_fit::SLIDING_SPEED_RAD_S;

/// Fewest moving samples a joint's fit needs.
pub const MIN_MOVING_SAMPLES: usize = 50;

/// Largest gain error that agrees, as a fraction (20 %). A velocity filtered with a 10 ms lag
/// on a 1 Hz motion reads 1/(1 + (2π · 1 · 0.01)²) ≈ 0.996 ×, and encoder quantisation only adds
/// noise to Δq/Δt; the simulated arms' broad runs read 0.90–1.05 ×.
pub const VELOCITY_GAIN_TOLERANCE: f64 = 0.2;

/// The gains between which a reading that does not agree is still taken for the velocity
/// (filtered more heavily, or lagging): reported, neither corrected nor refused. Outside them
/// the reading has another sign, another unit (deg/s reads 57.3 ×, rpm 9.55 ×) or is not the
/// velocity (near 0 ×).
pub const PLAUSIBLE_GAINS: (f64, f64) = (0.5, 2.0);

/// One joint's fit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VelocityFit {
    /// The gain of the velocity reading against Δq/Δt.
    pub gain: f64,
    /// The moving samples used.
    pub samples: usize,
}

impl VelocityFit {
    /// Whether the reading is the position's rate within [`VELOCITY_GAIN_TOLERANCE`].
    pub fn agrees(&self) -> bool {
        (self.gain - 1.0).abs() <= VELOCITY_GAIN_TOLERANCE
    }

    /// Whether the reading contradicts the position's rate: a gain outside
    /// [`PLAUSIBLE_GAINS`] (a flipped sign, another unit, not the velocity).
    pub fn contradicts(&self) -> bool {
        !(PLAUSIBLE_GAINS.0..=PLAUSIBLE_GAINS.1).contains(&self.gain)
    }

    /// The verdict in words.
    pub fn verdict(&self) -> String {
        let a = self.gain;
        if self.agrees() {
            return "agrees with the position's rate".to_owned();
        }
        let unit = [
            (180.0 / std::f64::consts::PI, "deg/s"),
            (30.0 / std::f64::consts::PI, "rpm"),
        ]
        .iter()
        .find(|(k, _)| (a.abs() / k - 1.0).abs() <= VELOCITY_GAIN_TOLERANCE)
        .map(|(_, u)| format!(" (the reading looks like {u})"))
        .unwrap_or_default();
        if a < 0.0 {
            format!("SIGN FLIPPED: reads {a:.3} × the position's rate{unit}")
        } else if a.abs() < VELOCITY_GAIN_TOLERANCE {
            format!("NOT THE VELOCITY: reads {a:.3} × the position's rate")
        } else if self.contradicts() {
            format!("SCALE: reads {a:.3} × the position's rate{unit}")
        } else {
            format!(
                "reads {a:.3} × the position's rate: a filtered or lagging velocity? (taken as it \
                 is)"
            )
        }
    }
}

/// Fits each of `dof` joints over `logs` (each differenced on its own). `None` for a joint
/// with fewer than [`MIN_MOVING_SAMPLES`] samples where |Δq/Δt| ≥ the sliding speed.
pub fn fit_velocities<'a>(
    logs: impl IntoIterator<Item = &'a [JointState]>,
    dof: usize,
) -> Vec<Option<VelocityFit>> {
    // Σ q̇·d, Σ d², n per joint.
    let mut sums = vec![(0.0_f64, 0.0_f64, 0_usize); dof];
    for states in logs {
        for w in states.windows(3) {
            let dt = w[2].t_secs - w[0].t_secs;
            if !(dt.is_finite() && dt > 0.0) {
                continue;
            }
            for (j, sum) in sums.iter_mut().enumerate() {
                let (Some(q0), Some(q2), Some(v)) =
                    (w[0].q_rad.get(j), w[2].q_rad.get(j), w[1].qd_rad_s.get(j))
                else {
                    continue;
                };
                let d = (q2 - q0) / dt;
                if d.is_finite() && v.is_finite() && d.abs() >= SLIDING_SPEED_RAD_S {
                    sum.0 += v * d;
                    sum.1 += d * d;
                    sum.2 += 1;
                }
            }
        }
    }
    sums.into_iter()
        .map(|(vd, dd, n)| {
            (n >= MIN_MOVING_SAMPLES).then(|| VelocityFit {
                gain: vd / dd,
                samples: n,
            })
        })
        .collect()
}

/// `states` with the velocity of each joint whose reading contradicts its position's rate
/// (`fits`, see [`VelocityFit::contradicts`]) replaced by Δq/Δt (central; one-sided at the ends),
/// so that checks that need the velocity (slow stretches, friction) can still be made.
/// Borrows the states unchanged when no fitted reading contradicts.
pub fn with_position_rate<'a>(
    states: &'a [JointState],
    fits: &[Option<VelocityFit>],
) -> Cow<'a, [JointState]> {
    let bad: Vec<usize> = fits
        .iter()
        .enumerate()
        .filter(|(_, f)| f.is_some_and(|f| f.contradicts()))
        .map(|(j, _)| j)
        .collect();
    if bad.is_empty() || states.len() < 2 {
        return Cow::Borrowed(states);
    }
    let mut out = states.to_vec();
    let last = states.len() - 1;
    for (i, st) in out.iter_mut().enumerate() {
        let (a, b) = (&states[i.saturating_sub(1)], &states[(i + 1).min(last)]);
        let dt = b.t_secs - a.t_secs;
        for &j in &bad {
            if let (Some(v), Some(qa), Some(qb)) =
                (st.qd_rad_s.get_mut(j), a.q_rad.get(j), b.q_rad.get(j))
            {
                *v = if dt > 0.0 { (qb - qa) / dt } else { f64::NAN };
            }
        }
    }
    Cow::Owned(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A joint swinging as q = 0.5 sin(2π · 0.5 t) at 100 Hz, its velocity reading `k` × q̇.
    fn swing(k: f64) -> Vec<JointState> {
        (0..500)
            .map(|i| {
                let t = f64::from(i) * 0.01;
                let w = std::f64::consts::TAU * 0.5;
                JointState {
                    t_secs: t,
                    q_rad: vec![0.5 * (w * t).sin(), 0.0],
                    qd_rad_s: vec![k * 0.5 * w * (w * t).cos(), 0.0],
                    tau_nm: vec![0.0; 2],
                }
            })
            .collect()
    }

    #[test]
    fn sign_unit_and_a_missing_velocity_are_told_apart() {
        let fit = |k: f64| fit_velocities([swing(k).as_slice()], 2);
        let ok = fit(1.0);
        assert!((ok[0].unwrap().gain - 1.0).abs() < 0.01, "{ok:?}");
        assert!(ok[0].unwrap().agrees());
        // The joint that never moves is not fitted.
        assert_eq!(ok[1], None);
        let flipped = fit(-1.0)[0].unwrap();
        assert!(flipped.verdict().starts_with("SIGN FLIPPED"), "{flipped:?}");
        let deg = fit(180.0 / std::f64::consts::PI)[0].unwrap();
        assert!(deg.verdict().contains("deg/s"), "{}", deg.verdict());
        let filtered = fit(0.7)[0].unwrap();
        assert!(
            !filtered.agrees() && !filtered.contradicts(),
            "{filtered:?}"
        );
        assert!(
            filtered.verdict().contains("filtered"),
            "{}",
            filtered.verdict()
        );
        assert!(fit(-1.0)[0].unwrap().contradicts() && fit(57.3)[0].unwrap().contradicts());
        let zero = fit(0.0)[0].unwrap();
        assert!(
            zero.verdict().starts_with("NOT THE VELOCITY"),
            "{}",
            zero.verdict()
        );
    }

    #[test]
    fn a_contradicting_velocity_is_replaced_by_the_position_rate() {
        let states = swing(-1.0);
        let fits = fit_velocities([states.as_slice()], 2);
        let fixed = with_position_rate(&states, &fits);
        let refit = fit_velocities([&*fixed], 2);
        assert!((refit[0].unwrap().gain - 1.0).abs() < 1e-9, "{refit:?}");
        // The agreeing (here unfitted) joint is left as it was.
        assert!(
            fixed
                .iter()
                .zip(&states)
                .all(|(a, b)| a.qd_rad_s[1] == b.qd_rad_s[1])
        );
        let clean = swing(1.0);
        assert_eq!(
            *with_position_rate(&clean, &fit_velocities([clean.as_slice()], 2)),
            *clean
        );
    }
}
