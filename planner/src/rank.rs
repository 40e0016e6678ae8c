//! Ranking candidates as the CoPRE paper's planner does: by estimated feasibility from the
//! belief, distance to the goal, and previous failures nearby.
//!
//! The score of a candidate is
//!
//! ```text
//! score = − w_feas · E − w_dist · d − w_yaw · |yaw| − w_fail · Σ_f exp(−½ (d_f/ℓ)² − ½ (θ_f/ℓ_θ)²)
//! ```
//!
//! with `E` the belief's evidence (nats) that the candidate's approach path is more obstructed
//! than the prior says ([`copre_belief::PathOccupancy::obstruction_nats`]; `exp(−E)` is the
//! estimated feasibility), `d` the distance to the goal, and, for each failed attempt `f`, `d_f`
//! and `θ_f` the distance and rotation angle between the candidate and the failed target.
//! Higher is better. Scores and distances are compared after rounding to 1e-9, so candidates that tie in exact
//! arithmetic (the spots of one ring) are not ordered by rounding noise; ties go to the candidate
//! nearer the goal, then to the lower id.

use copre_belief::{BeliefGrid, PathOccupancy, RigidGeometry};
use copre_robot::math::Isometry3;
use serde::{Deserialize, Serialize};

use crate::{Candidate, Error, Result};

/// Which of the belief's obstruction evidence on a path the score uses as `E`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Evidence {
    /// The sum over the swept cells ([`PathOccupancy::obstruction_nats`]): cells independent,
    /// so a path through more raised cells is the more obstructed.
    #[default]
    Sum,
    /// The strongest swept cell ([`PathOccupancy::peak_obstruction_nats`]): a contact's raised
    /// cells are alternative places of one obstacle, so a path that grazes the edge of a
    /// contact's spread is not charged once per cell it sweeps.
    Peak,
}

/// The weights of the score.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct RankConfig {
    /// Which obstruction evidence `E` is.
    pub evidence: Evidence,
    /// Weight of the obstruction evidence on the approach path, per nat.
    pub feasibility_weight: f64,
    /// Weight of the distance to the goal, per m.
    pub distance_weight_per_m: f64,
    /// Weight of the rotation from the goal, per rad.
    pub yaw_weight_per_rad: f64,
    /// Weight of each failed attempt's penalty at zero distance.
    pub failure_weight: f64,
    /// Length scale of a failure's penalty, m.
    pub failure_length_m: f64,
    /// Angle scale of a failure's penalty, rad.
    pub failure_angle_rad: f64,
}

impl Default for RankConfig {
    /// Evidence 1/nat, distance 20/m (5 cm costs 1), yaw 2/rad, failure 5 with a 3 cm and
    /// 0.1 rad reach.
    fn default() -> Self {
        Self {
            evidence: Evidence::Sum,
            feasibility_weight: 1.0,
            distance_weight_per_m: 20.0,
            yaw_weight_per_rad: 2.0,
            failure_weight: 5.0,
            failure_length_m: 0.03,
            failure_angle_rad: 0.1,
        }
    }
}

impl RankConfig {
    /// Checks that every weight is finite and ≥ 0 and the scales are > 0.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] naming the first bad field.
    pub fn validate(&self) -> Result<()> {
        for (field, value) in [
            ("feasibility_weight", self.feasibility_weight),
            ("distance_weight_per_m", self.distance_weight_per_m),
            ("yaw_weight_per_rad", self.yaw_weight_per_rad),
            ("failure_weight", self.failure_weight),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(Error::InvalidConfig {
                    field,
                    value,
                    reason: "must be finite and >= 0",
                });
            }
        }
        for (field, value) in [
            ("failure_length_m", self.failure_length_m),
            ("failure_angle_rad", self.failure_angle_rad),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(Error::InvalidConfig {
                    field,
                    value,
                    reason: "must be finite and > 0",
                });
            }
        }
        Ok(())
    }
}

/// Where an earlier attempt failed.
#[derive(Clone, Debug, PartialEq)]
pub struct FailedAttempt {
    /// The target the attempt was heading for, world frame.
    pub world_from_target: Isometry3,
}

/// The terms of one candidate's score.
#[derive(Clone, Debug, PartialEq)]
pub struct ScoreTerms {
    /// Obstruction evidence on the approach path, nats (≥ 0), as [`RankConfig::evidence`] says.
    pub obstruction_nats: f64,
    /// `exp(−obstruction_nats)`: the estimated feasibility, in (0, 1].
    pub feasibility: f64,
    /// The belief's probability that the approach path stays free (cells independent).
    pub free_probability: f64,
    /// Distance from the goal, m.
    pub distance_m: f64,
    /// Rotation from the goal, rad.
    pub yaw_rad: f64,
    /// Sum of the failures' kernels (before the weight).
    pub failure_penalty: f64,
    /// The total; higher is better.
    pub score: f64,
}

/// A candidate with its score.
#[derive(Clone, Debug, PartialEq)]
pub struct RankedCandidate {
    /// The candidate.
    pub candidate: Candidate,
    /// Its score and the terms that made it.
    pub terms: ScoreTerms,
}

/// The score of one candidate, given what the belief says about its approach path and the
/// failures so far.
pub fn score(
    candidate: &Candidate,
    occupancy: &PathOccupancy,
    failures: &[FailedAttempt],
    config: &RankConfig,
) -> ScoreTerms {
    let target = &candidate.world_from_target;
    let failure_penalty: f64 = failures
        .iter()
        .map(|f| {
            let d = (target.translation.vector - f.world_from_target.translation.vector).norm()
                / config.failure_length_m;
            let a =
                target.rotation.angle_to(&f.world_from_target.rotation) / config.failure_angle_rad;
            (-0.5 * (d * d + a * a)).exp()
        })
        .sum();
    let distance_m = candidate.features.distance_to_goal_m;
    let yaw_rad = candidate.features.yaw_rad;
    let evidence_nats = match config.evidence {
        Evidence::Sum => occupancy.obstruction_nats,
        Evidence::Peak => occupancy.peak_obstruction_nats,
    };
    let score = -config.feasibility_weight * evidence_nats
        - config.distance_weight_per_m * distance_m
        - config.yaw_weight_per_rad * yaw_rad.abs()
        - config.failure_weight * failure_penalty;
    ScoreTerms {
        obstruction_nats: evidence_nats,
        feasibility: (-evidence_nats).exp(),
        free_probability: occupancy.free_probability(),
        distance_m,
        yaw_rad,
        failure_penalty,
        score,
    }
}

/// Ranks candidates, best first. `approach_path` gives, for each candidate, the poses of
/// `geometry` (the held object and end effector, body frame = the target frame) along its
/// approach, world frame; the belief is asked how likely that sweep is to stay free.
///
/// The order is deterministic: score descending, then distance to the goal ascending, then id.
///
/// # Errors
/// [`Error::InvalidConfig`] for a bad config; [`Error::EmptyPath`] when an approach path is
/// empty; [`Error::Belief`] when the belief refuses a path.
pub fn rank(
    candidates: &[Candidate],
    belief: &BeliefGrid,
    geometry: &RigidGeometry,
    approach_path: impl Fn(&Candidate) -> Vec<Isometry3>,
    failures: &[FailedAttempt],
    config: &RankConfig,
) -> Result<Vec<RankedCandidate>> {
    config.validate()?;
    let mut ranked = Vec::with_capacity(candidates.len());
    for c in candidates {
        let path = approach_path(c);
        if path.is_empty() {
            return Err(Error::EmptyPath {
                what: "a candidate's approach path",
            });
        }
        let occupancy = belief.path_occupancy(geometry, &path)?;
        ranked.push(RankedCandidate {
            candidate: c.clone(),
            terms: score(c, &occupancy, failures, config),
        });
    }
    sort_ranked(&mut ranked);
    Ok(ranked)
}

/// Sorts best first: score descending, then distance ascending (both rounded to 1e-9), then id
/// ascending.
pub fn sort_ranked(ranked: &mut [RankedCandidate]) {
    let key = |v: f64| (v * 1e9).round();
    ranked.sort_by(|a, b| {
        key(b.terms.score)
            .total_cmp(&key(a.terms.score))
            .then(key(a.terms.distance_m).total_cmp(&key(b.terms.distance_m)))
            .then(a.candidate.id.cmp(&b.candidate.id))
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::candidates::{PlacementConfig, placement_spots};
    use copre_belief::{BeliefConfig, ContactObservation};
    use copre_robot::math::Vector3;

    fn belief() -> BeliefGrid {
        let mut c = BeliefConfig::default();
        c.grid.min_corner_m = [0.1, -0.25, 0.0];
        c.grid.max_corner_m = [0.5, 0.25, 0.3];
        BeliefGrid::new(c).unwrap()
    }

    /// Straight down onto the target from 10 cm above it.
    fn drop_path(c: &Candidate) -> Vec<Isometry3> {
        let t = c.world_from_target;
        vec![Isometry3::translation(0.0, 0.0, 0.1) * t, t]
    }

    fn block() -> RigidGeometry {
        RigidGeometry::cuboid(&Vector3::new(0.02, 0.02, 0.02)).unwrap()
    }

    #[test]
    fn with_no_evidence_the_goal_ranks_first_and_ties_break_by_id() {
        let goal = Isometry3::translation(0.3, 0.0, 0.05);
        let cands = placement_spots(&goal, &PlacementConfig::default()).unwrap();
        let r = rank(
            &cands,
            &belief(),
            &block(),
            drop_path,
            &[],
            &RankConfig::default(),
        )
        .unwrap();
        assert_eq!(r[0].candidate.id, 0);
        assert_eq!(r[0].terms.obstruction_nats, 0.0);
        // The 8 spots of a ring tie: they come in id order, ring by ring.
        let ids: Vec<usize> = r.iter().map(|c| c.candidate.id).collect();
        assert_eq!(ids, (0..cands.len()).collect::<Vec<_>>());
        for w in r.windows(2) {
            assert!(w[0].terms.score >= w[1].terms.score - 1e-9);
        }
    }

    /// The spots around a goal at (0.3, 0, 0.05) and a belief that took one contact while
    /// descending onto the goal, 2 cm to its +x side.
    fn contact_beside_goal() -> (Isometry3, Vec<Candidate>, BeliefGrid) {
        let goal = Isometry3::translation(0.3, 0.0, 0.05);
        let cands = placement_spots(&goal, &PlacementConfig::default()).unwrap();
        let mut b = belief();
        let ball = RigidGeometry::ball(0.01).unwrap();
        let obs =
            ContactObservation::new(&ball, Isometry3::translation(0.32, 0.0, 0.1), -Vector3::z());
        b.observe_contact(&obs).unwrap();
        (goal, cands, b)
    }

    #[test]
    fn contact_evidence_at_the_goal_moves_the_choice_away() {
        let (goal, cands, b) = contact_beside_goal();
        let failures = [FailedAttempt {
            world_from_target: goal,
        }];
        let r = rank(
            &cands,
            &b,
            &block(),
            drop_path,
            &failures,
            &RankConfig::default(),
        )
        .unwrap();
        let best = &r[0];
        assert_ne!(best.candidate.id, 0);
        assert_eq!(best.terms.obstruction_nats, 0.0, "{best:?}");
        let terms = |id: usize| &r.iter().find(|c| c.candidate.id == id).unwrap().terms;
        assert!(terms(0).obstruction_nats > 1.0 && terms(0).failure_penalty > 0.99);
        // On the 4 cm ring (ids 1..=8, id 1 at +x), the spot toward the contact carries the
        // evidence and ranks below the spot on the far side (id 5, at −x).
        assert!(terms(1).obstruction_nats > 1.0, "{:?}", terms(1));
        assert_eq!(terms(5).obstruction_nats, 0.0);
        assert!(terms(5).score > terms(1).score);
    }

    #[test]
    fn peak_evidence_charges_a_spot_beside_a_contact_less_than_the_sum_does() {
        let (_, cands, b) = contact_beside_goal();
        let ranked = |evidence| {
            let config = RankConfig {
                evidence,
                ..RankConfig::default()
            };
            rank(&cands, &b, &block(), drop_path, &[], &config).unwrap()
        };
        let (sum, peak) = (ranked(Evidence::Sum), ranked(Evidence::Peak));
        let terms = |r: &[RankedCandidate], id: usize| {
            r.iter()
                .find(|c| c.candidate.id == id)
                .unwrap()
                .terms
                .clone()
        };
        let mut compared = 0;
        for id in 0..cands.len() {
            let (s, p) = (terms(&sum, id), terms(&peak, id));
            // The peak is one of the summed cells: never more, and less wherever several count.
            assert!(p.obstruction_nats <= s.obstruction_nats + 1e-12, "{id}");
            if s.obstruction_nats > 0.0 {
                assert!(p.obstruction_nats > 0.0, "{id}");
                compared += 1;
            }
        }
        assert!(compared > 0);
        // The spot at the contact is charged less by the peak but still ranks below the far
        // side's (id 5), which neither charges.
        assert!(terms(&peak, 1).obstruction_nats < terms(&sum, 1).obstruction_nats);
        assert!(terms(&peak, 5).score > terms(&peak, 1).score);
    }

    #[test]
    fn the_failure_penalty_decays_with_distance() {
        let goal = Isometry3::translation(0.3, 0.0, 0.05);
        let cands = placement_spots(&goal, &PlacementConfig::default()).unwrap();
        let occ = belief()
            .path_occupancy(&block(), &drop_path(&cands[0]))
            .unwrap();
        let failures = [FailedAttempt {
            world_from_target: goal,
        }];
        let cfg = RankConfig::default();
        let p: Vec<f64> = [0, 1, 9, 17]
            .iter()
            .map(|&i| score(&cands[i], &occ, &failures, &cfg).failure_penalty)
            .collect();
        assert!((p[0] - 1.0).abs() < 1e-12);
        assert!(p[0] > p[1] && p[1] > p[2] && p[2] > p[3], "{p:?}");
        assert!((p[1] - (-0.5f64 * (0.04f64 / 0.03).powi(2)).exp()).abs() < 1e-12);
    }
}
