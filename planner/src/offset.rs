//! A belief over one lateral offset: where a gap the robot must pass through really is, relative
//! to where it is believed, on a grid of offsets.
//!
//! The occupancy grid treats its cells as independent, so after the held book's front meets a
//! spine it raises the whole front: a candidate 6 mm aside overlaps that region more than one
//! 12 mm aside and ranks behind it. The task knows more: the row has one gap of a believed width,
//! so a blocked push at offset `c` says the gap's centre is not within the fit (half the
//! clearance) of `c`, and a candidate next to a blocked one is the likelier to fit. This belief
//! keeps exactly that: a prior uniform over the gap's believed uncertainty, and per blocked push
//! the offsets that would have fitted weighed down by `blocked_when_fitting` (a push that fits
//! may still be stopped: a graze the compliant entry could not feel through, a detector alarm).

use crate::rank::{RankedCandidate, ScoreTerms, sort_ranked};
use crate::{Candidate, Error, Result};

/// The belief over the gap's offset (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct OffsetBelief {
    offsets_m: Vec<f64>,
    weights: Vec<f64>,
    fit_m: f64,
    blocked_when_fitting: f64,
}

/// Offsets are kept on a grid this fine, m.
const RESOLUTION_M: f64 = 0.0005;

/// Whether a push at `c` fits a gap centred at `e` (within `fit_m`, with a nanometre's slack so
/// grid points on the bound count as fitting).
fn fits(e: f64, c: f64, fit_m: f64) -> bool {
    (e - c).abs() <= fit_m + 1e-9
}

impl OffsetBelief {
    /// A uniform belief over offsets within `half_range_m` of zero; a candidate fits when its
    /// offset is within `fit_m` of the gap's; a fitting push is blocked anyway with probability
    /// `blocked_when_fitting`.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] naming the bad argument.
    pub fn uniform(half_range_m: f64, fit_m: f64, blocked_when_fitting: f64) -> Result<Self> {
        for (field, value) in [("half_range_m", half_range_m), ("fit_m", fit_m)] {
            if !(value.is_finite() && value > 0.0 && value < 1.0) {
                return Err(Error::InvalidConfig {
                    field,
                    value,
                    reason: "must be in (0, 1) m",
                });
            }
        }
        if !(blocked_when_fitting > 0.0 && blocked_when_fitting < 1.0) {
            return Err(Error::InvalidConfig {
                field: "blocked_when_fitting",
                value: blocked_when_fitting,
                reason: "must be in (0, 1)",
            });
        }
        // Within the bound checked above the count is small (at most 4000).
        let n = (half_range_m / RESOLUTION_M).round() as i64;
        let offsets_m: Vec<f64> = (-n..=n).map(|i| i as f64 * RESOLUTION_M).collect();
        let weights = vec![1.0; offsets_m.len()];
        Ok(Self {
            offsets_m,
            weights,
            fit_m,
            blocked_when_fitting,
        })
    }

    /// Takes a push at `offset_m` that was blocked.
    pub fn observe_blocked(&mut self, offset_m: f64) {
        for (e, w) in self.offsets_m.iter().zip(&mut self.weights) {
            if fits(*e, offset_m, self.fit_m) {
                *w *= self.blocked_when_fitting;
            }
        }
    }

    /// The probability that a push at `offset_m` fits, in [0, 1].
    pub fn fit_probability(&self, offset_m: f64) -> f64 {
        let total: f64 = self.weights.iter().sum();
        let fits: f64 = self
            .offsets_m
            .iter()
            .zip(&self.weights)
            .filter(|(e, _)| fits(**e, offset_m, self.fit_m))
            .map(|(_, w)| w)
            .sum();
        if total > 0.0 { fits / total } else { 0.0 }
    }

    /// Ranks `candidates` by the probability that they fit, best first, with `offset_of` giving
    /// each one's lateral offset. The score is the log probability (`obstruction_nats` is its
    /// negative, `feasibility` the probability); ties go to the candidate nearer the goal, then
    /// to the lower id.
    pub fn rank(
        &self,
        candidates: &[Candidate],
        offset_of: impl Fn(&Candidate) -> f64,
    ) -> Vec<RankedCandidate> {
        let mut ranked: Vec<RankedCandidate> = candidates
            .iter()
            .map(|c| {
                let p = self.fit_probability(offset_of(c));
                let nats = if p > 0.0 { -p.ln() } else { f64::INFINITY };
                RankedCandidate {
                    candidate: c.clone(),
                    terms: ScoreTerms {
                        obstruction_nats: nats,
                        feasibility: p,
                        free_probability: p,
                        distance_m: c.features.distance_to_goal_m,
                        yaw_rad: c.features.yaw_rad,
                        failure_penalty: 0.0,
                        score: if p > 0.0 { p.ln() } else { f64::MIN },
                    },
                }
            })
            .collect();
        sort_ranked(&mut ranked);
        ranked
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_blocked_centre_makes_the_near_neighbours_likelier_than_the_far_ones() {
        let mut b = OffsetBelief::uniform(0.012, 0.0045, 0.2).unwrap();
        let before = b.fit_probability(0.0);
        // 9 mm of the 24 mm range fit at the centre.
        assert!((before - 19.0 / 49.0).abs() < 1e-9, "{before}");
        b.observe_blocked(0.0);
        let (p6, p12) = (b.fit_probability(0.006), b.fit_probability(0.012));
        assert!(p6 > p12, "{p6} vs {p12}");
        assert!((b.fit_probability(-0.006) - p6).abs() < 1e-12);
        assert!(b.fit_probability(0.0) < p6);
        // Blocked at 0 and +6: the gap is likelier to the left.
        b.observe_blocked(0.006);
        assert!(b.fit_probability(-0.006) > b.fit_probability(0.012));
    }

    #[test]
    fn bad_arguments_are_refused() {
        assert!(OffsetBelief::uniform(0.0, 0.004, 0.2).is_err());
        assert!(OffsetBelief::uniform(0.01, f64::NAN, 0.2).is_err());
        assert!(OffsetBelief::uniform(0.01, 0.004, 1.0).is_err());
        assert!(OffsetBelief::uniform(2.0, 0.004, 0.2).is_err());
    }
}
