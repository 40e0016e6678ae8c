//! Where to try: placement spots around a goal on the table plane, and insertion poses around a
//! nominal slot. Each candidate carries the features the ranking uses.

use copre_robot::math::{Isometry3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// What a candidate is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum CandidateKind {
    /// A spot to place a held object on.
    Placement,
    /// A pose to insert a held object at.
    Insertion,
}

/// The features of a candidate, relative to the nominal goal.
#[derive(Clone, Debug, PartialEq)]
pub struct CandidateFeatures {
    /// Offset of the candidate from the goal in the goal's frame, m (x, y in the table plane for
    /// placements; x lateral for insertions).
    pub offset_in_goal_m: Vector3,
    /// Rotation of the candidate about the goal frame's z axis, rad.
    pub yaw_rad: f64,
    /// Straight-line distance from the goal, m.
    pub distance_to_goal_m: f64,
}

/// One place or pose to try.
#[derive(Clone, Debug, PartialEq)]
pub struct Candidate {
    /// Index in the list it was generated in (a stable tie-breaker).
    pub id: usize,
    /// What it is for.
    pub kind: CandidateKind,
    /// Pose of the held object (or tool) at the candidate, world frame.
    pub world_from_target: Isometry3,
    /// Features relative to the goal.
    pub features: CandidateFeatures,
}

/// How placement spots are laid out around the goal, in the goal frame's x–y plane (the table
/// plane when the goal frame's z is the table normal).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum SpotPattern {
    /// Rings of evenly spaced spots.
    Rings {
        /// Ring radii, m (each > 0).
        radii_m: Vec<f64>,
        /// Spots per ring (≥ 1); each ring starts at the goal frame's +x, alternate rings are
        /// turned by half a step.
        per_ring: usize,
    },
    /// A square grid of spots.
    Grid {
        /// Spacing between neighbours, m (> 0).
        spacing_m: f64,
        /// Spots on each side of the goal along each axis (the grid is `2n+1` wide).
        half_count: usize,
    },
}

/// How placement candidates are generated.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PlacementConfig {
    /// Whether the goal itself is a candidate.
    pub include_goal: bool,
    /// Where the other spots lie.
    pub pattern: SpotPattern,
}

impl Default for PlacementConfig {
    /// The goal plus rings of 8 spots at 4, 8 and 12 cm.
    fn default() -> Self {
        Self {
            include_goal: true,
            pattern: SpotPattern::Rings {
                radii_m: vec![0.04, 0.08, 0.12],
                per_ring: 8,
            },
        }
    }
}

/// How insertion candidates are generated around the nominal slot pose.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct InsertionConfig {
    /// Lateral offsets along the slot frame's x axis, m.
    pub lateral_offsets_m: Vec<f64>,
    /// Rotations about the slot frame's z axis, rad.
    pub yaws_rad: Vec<f64>,
}

impl Default for InsertionConfig {
    /// Offsets of 0, ±4, ±8, ±12 mm and yaws of 0 and ±0.05 rad.
    fn default() -> Self {
        Self {
            lateral_offsets_m: vec![0.0, -0.004, 0.004, -0.008, 0.008, -0.012, 0.012],
            yaws_rad: vec![0.0, -0.05, 0.05],
        }
    }
}

fn finite(v: f64, field: &'static str) -> Result<f64> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(Error::InvalidConfig {
            field,
            value: v,
            reason: "must be finite",
        })
    }
}

/// A candidate at `offset` (goal frame) turned by `yaw_rad` about the goal frame's z.
fn candidate_at(
    id: usize,
    kind: CandidateKind,
    world_from_goal: &Isometry3,
    offset: Vector3,
    yaw_rad: f64,
) -> Candidate {
    let goal_from_target = Isometry3::from_parts(
        offset.into(),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw_rad),
    );
    Candidate {
        id,
        kind,
        world_from_target: world_from_goal * goal_from_target,
        features: CandidateFeatures {
            offset_in_goal_m: offset,
            yaw_rad,
            distance_to_goal_m: offset.norm(),
        },
    }
}

/// Placement spots around `world_from_goal` (the nominal pose of the placed object; its x–y plane
/// is the table plane), each with the goal's orientation. Order: the goal first (when included),
/// then ring by ring (or the grid row by row), so ids grow outward.
///
/// # Errors
/// [`Error::InvalidConfig`] for a non-positive radius, spacing or spot count.
pub fn placement_spots(
    world_from_goal: &Isometry3,
    config: &PlacementConfig,
) -> Result<Vec<Candidate>> {
    let mut offsets = Vec::new();
    if config.include_goal {
        offsets.push(Vector3::zeros());
    }
    match &config.pattern {
        SpotPattern::Rings { radii_m, per_ring } => {
            if *per_ring == 0 {
                return Err(Error::InvalidConfig {
                    field: "per_ring",
                    value: 0.0,
                    reason: "must be >= 1",
                });
            }
            for (ring, &r) in radii_m.iter().enumerate() {
                if finite(r, "radii_m")? <= 0.0 {
                    return Err(Error::InvalidConfig {
                        field: "radii_m",
                        value: r,
                        reason: "must be > 0",
                    });
                }
                let phase = if ring % 2 == 1 { 0.5 } else { 0.0 };
                for k in 0..*per_ring {
                    let a = std::f64::consts::TAU * (k as f64 + phase) / *per_ring as f64;
                    offsets.push(Vector3::new(r * a.cos(), r * a.sin(), 0.0));
                }
            }
        }
        SpotPattern::Grid {
            spacing_m,
            half_count,
        } => {
            if finite(*spacing_m, "spacing_m")? <= 0.0 {
                return Err(Error::InvalidConfig {
                    field: "spacing_m",
                    value: *spacing_m,
                    reason: "must be > 0",
                });
            }
            let n = *half_count as i64;
            let mut grid: Vec<(i64, i64)> = (-n..=n)
                .flat_map(|i| (-n..=n).map(move |j| (i, j)))
                .filter(|&(i, j)| (i, j) != (0, 0))
                .collect();
            // Outward order: by ring (Chebyshev distance), then row by row.
            grid.sort_by_key(|&(i, j)| (i.abs().max(j.abs()), j, i));
            for (i, j) in grid {
                offsets.push(Vector3::new(i as f64, j as f64, 0.0) * *spacing_m);
            }
        }
    }
    Ok(offsets
        .into_iter()
        .enumerate()
        .map(|(id, o)| candidate_at(id, CandidateKind::Placement, world_from_goal, o, 0.0))
        .collect())
}

/// Insertion poses around `world_from_slot` (the nominal pose of the held object fully
/// inserted): every lateral offset along the slot's x axis combined with every yaw about its
/// z axis, offsets outermost loop, in the order given.
///
/// # Errors
/// [`Error::InvalidConfig`] for a non-finite offset or yaw, or empty lists.
pub fn insertion_poses(
    world_from_slot: &Isometry3,
    config: &InsertionConfig,
) -> Result<Vec<Candidate>> {
    if config.lateral_offsets_m.is_empty() || config.yaws_rad.is_empty() {
        return Err(Error::InvalidConfig {
            field: "lateral_offsets_m / yaws_rad",
            value: 0.0,
            reason: "need at least one entry each",
        });
    }
    let mut out = Vec::new();
    for &x in &config.lateral_offsets_m {
        let x = finite(x, "lateral_offsets_m")?;
        for &yaw in &config.yaws_rad {
            let yaw = finite(yaw, "yaws_rad")?;
            let id = out.len();
            out.push(candidate_at(
                id,
                CandidateKind::Insertion,
                world_from_slot,
                Vector3::new(x, 0.0, 0.0),
                yaw,
            ));
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rings_lie_on_the_table_plane_at_their_radii() {
        let goal = Isometry3::new(Vector3::new(0.3, -0.1, 0.02), Vector3::new(0.0, 0.0, 0.7));
        let c = placement_spots(&goal, &PlacementConfig::default()).unwrap();
        assert_eq!(c.len(), 1 + 3 * 8);
        assert_eq!(c[0].world_from_target, goal);
        for (i, cand) in c.iter().enumerate() {
            assert_eq!(cand.id, i);
            assert_eq!(cand.kind, CandidateKind::Placement);
            let p = cand.world_from_target.translation.vector;
            assert!((p.z - 0.02).abs() < 1e-12);
            let d = (p - goal.translation.vector).norm();
            assert!((d - cand.features.distance_to_goal_m).abs() < 1e-12);
        }
        assert!((c[1].features.distance_to_goal_m - 0.04).abs() < 1e-12);
        assert!((c[24].features.distance_to_goal_m - 0.12).abs() < 1e-12);
    }

    #[test]
    fn grids_grow_outward_and_skip_the_centre() {
        let cfg = PlacementConfig {
            include_goal: false,
            pattern: SpotPattern::Grid {
                spacing_m: 0.05,
                half_count: 2,
            },
        };
        let c = placement_spots(&Isometry3::identity(), &cfg).unwrap();
        assert_eq!(c.len(), 24);
        let d: Vec<f64> = c
            .iter()
            .map(|c| c.features.offset_in_goal_m.abs().max())
            .collect();
        assert!(d.windows(2).all(|w| w[0] <= w[1]));
        assert!(d.iter().all(|&x| x > 0.0));
    }

    #[test]
    fn insertion_poses_offset_and_turn_in_the_slot_frame() {
        let slot = Isometry3::new(
            Vector3::new(0.4, 0.0, 0.2),
            Vector3::new(0.0, 0.0, std::f64::consts::FRAC_PI_2),
        );
        let c = insertion_poses(&slot, &InsertionConfig::default()).unwrap();
        assert_eq!(c.len(), 21);
        // Offset +4 mm along the slot's x, which points along world +y here.
        let cand = c
            .iter()
            .find(|c| c.features.offset_in_goal_m.x == 0.004 && c.features.yaw_rad == 0.05)
            .unwrap();
        let p = cand.world_from_target.translation.vector;
        assert!((p - Vector3::new(0.4, 0.004, 0.2)).norm() < 1e-12, "{p}");
        let angle = slot.rotation.angle_to(&cand.world_from_target.rotation);
        assert!((angle - 0.05).abs() < 1e-12);
        assert!(
            insertion_poses(
                &slot,
                &InsertionConfig {
                    yaws_rad: vec![],
                    ..Default::default()
                }
            )
            .is_err()
        );
    }
}
