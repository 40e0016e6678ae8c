//! Questions the planner and the viewer ask of the belief: how likely a swept path is to stay
//! free, where the most likely obstacle is, which cells are probably obstructed.

use copre_robot::math::{Isometry3, Vector3};

use crate::cell_set::CellSet;
use crate::{BeliefGrid, Result, RigidGeometry};

/// What the belief says about a geometry swept along a path.
#[derive(Clone, Debug, PartialEq)]
pub struct PathOccupancy {
    /// `ln Π (1 − p)` over the swept cells (cells treated as independent), ≤ 0.
    pub log_free: f64,
    /// The same sum had every swept cell been at the prior: `n · ln(1 − p_prior)`.
    pub log_free_prior: f64,
    /// Evidence that the path is more obstructed than the prior says, nats:
    /// `Σ max(0, ln(1 − p_prior) − ln(1 − p))` over the swept cells, ≥ 0. Zero on an unexplored
    /// path and on one through space shown free; grows with contact evidence on the path. Free
    /// evidence elsewhere on the path does not offset it.
    pub obstruction_nats: f64,
    /// The largest single cell's share of `obstruction_nats`: `max(0, ln(1 − p_prior) − ln(1 − p))`
    /// over the swept cells, nats (≥ 0). One contact raises a fan of cells, each a place its one
    /// obstacle may be; the sum counts that one obstacle once per cell a path sweeps, the peak
    /// once.
    pub peak_obstruction_nats: f64,
    /// Swept cells.
    pub cells: usize,
    /// The highest probability among the swept cells (0 when none).
    pub max_probability: f64,
    /// Path samples whose geometry reaches outside the grid (the parts outside count as free).
    pub samples_outside: usize,
}

impl PathOccupancy {
    /// `exp(log_free)`: the probability that the path stays free.
    pub fn free_probability(&self) -> f64 {
        self.log_free.exp()
    }

    /// `log_free − log_free_prior`: how much the evidence gathered so far changed the path's
    /// log-probability of staying free. Negative where contacts raised swept cells, positive
    /// where free traversals lowered them; zero on an unexplored path. Unlike `log_free`, it does
    /// not shrink with the path's length through unknown space.
    pub fn log_free_vs_prior(&self) -> f64 {
        self.log_free - self.log_free_prior
    }
}

/// A connected cluster of probably obstructed cells.
#[derive(Clone, Debug, PartialEq)]
pub struct ObstacleRegion {
    /// Lowest corner of the cluster's cells, world frame, m.
    pub min_corner_m: Vector3,
    /// Highest corner of the cluster's cells, world frame, m.
    pub max_corner_m: Vector3,
    /// Probability-weighted centroid of the cluster's cell centres, world frame, m.
    pub center_m: Vector3,
    /// The highest cell probability in the cluster.
    pub peak_probability: f64,
    /// The mean cell probability in the cluster.
    pub mean_probability: f64,
    /// Cells in the cluster.
    pub cells: usize,
}

/// One cell, for display.
#[derive(Clone, Debug, PartialEq)]
pub struct CellView {
    /// Flat cell index.
    pub index: usize,
    /// Cell centre, world frame, m.
    pub center_m: Vector3,
    /// Probability that the cell is obstructed.
    pub probability: f64,
}

impl BeliefGrid {
    /// What the belief says about `geometry` swept along `poses` (world frame, in order),
    /// sampled as [`BeliefGrid::sweep_samples`] does. Sums in increasing cell order, so the
    /// result is the same on every run.
    ///
    /// # Errors
    /// [`crate::Error::EmptyGeometry`], [`crate::Error::NotFinite`] for a non-finite pose,
    /// [`crate::Error::UnsupportedShape`].
    pub fn path_occupancy(
        &self,
        geometry: &RigidGeometry,
        poses: &[Isometry3],
    ) -> Result<PathOccupancy> {
        let (set, _, samples_outside) = self.swept_cell_set(geometry, poses)?;
        let mut log_free = 0.0;
        let mut obstruction_nats = 0.0;
        let mut peak_obstruction_nats: f64 = 0.0;
        let mut max_probability: f64 = 0.0;
        // ln(1 − σ(l)) = −ln(1 + e^l), accurate near p = 1 as well.
        let prior_cell = -self.prior_log_odds().exp().ln_1p();
        for i in set.iter() {
            let cell = -self.log_odds(i).exp().ln_1p();
            log_free += cell;
            let evidence = (prior_cell - cell).max(0.0);
            obstruction_nats += evidence;
            peak_obstruction_nats = peak_obstruction_nats.max(evidence);
            max_probability = max_probability.max(self.probability(i));
        }
        let log_free_prior = set.len() as f64 * prior_cell;
        Ok(PathOccupancy {
            log_free,
            log_free_prior,
            obstruction_nats,
            peak_obstruction_nats,
            cells: set.len(),
            max_probability,
            samples_outside,
        })
    }

    /// The probability that `geometry` swept along `poses` stays free: `Π (1 − p)` over the
    /// swept cells, computed in log space (see [`BeliefGrid::path_occupancy`]).
    ///
    /// # Errors
    /// As [`BeliefGrid::path_occupancy`].
    pub fn path_free_probability(
        &self,
        geometry: &RigidGeometry,
        poses: &[Isometry3],
    ) -> Result<f64> {
        Ok(self.path_occupancy(geometry, poses)?.free_probability())
    }

    /// The cells whose probability exceeds `floor`, in increasing index order.
    pub fn cells_above(&self, floor: f64) -> impl Iterator<Item = CellView> + '_ {
        (0..self.len()).filter_map(move |index| {
            let probability = self.probability(index);
            (probability > floor).then(|| CellView {
                index,
                center_m: self.cell_center_m(index),
                probability,
            })
        })
    }

    /// The most likely obstacle: among the clusters of cells above `threshold` (connected through
    /// faces, edges or corners), the one with the highest peak probability; ties go to the larger
    /// total probability, then to the cluster holding the lowest cell index. `None` when no cell
    /// exceeds the threshold.
    pub fn most_likely_obstacle(&self, threshold: f64) -> Option<ObstacleRegion> {
        let mut seen = CellSet::new(self.len());
        let mut best: Option<(f64, f64, ObstacleRegion)> = None;
        let mut queue = Vec::new();
        let [nx, ny, nz] = self.dims();
        for start in 0..self.len() {
            if seen.contains(start) || self.probability(start) <= threshold {
                continue;
            }
            seen.insert(start);
            queue.clear();
            queue.push(start);
            let (mut lo, mut hi) = ([usize::MAX; 3], [0usize; 3]);
            let (mut peak, mut mass, mut count) = (0.0f64, 0.0f64, 0usize);
            let mut weighted = Vector3::zeros();
            while let Some(i) = queue.pop() {
                let p = self.probability(i);
                let ijk = self.ijk_of(i);
                for a in 0..3 {
                    lo[a] = lo[a].min(ijk[a]);
                    hi[a] = hi[a].max(ijk[a]);
                }
                peak = peak.max(p);
                mass += p;
                count += 1;
                weighted += self.cell_center_m(i) * p;
                for dk in -1i64..=1 {
                    for dj in -1i64..=1 {
                        for di in -1i64..=1 {
                            let n = [ijk[0] as i64 + di, ijk[1] as i64 + dj, ijk[2] as i64 + dk];
                            let inside = n[0] >= 0
                                && n[1] >= 0
                                && n[2] >= 0
                                && (n[0] as usize) < nx
                                && (n[1] as usize) < ny
                                && (n[2] as usize) < nz;
                            if !inside {
                                continue;
                            }
                            let Some(j) = self.index_of(n.map(|v| v as usize)) else {
                                continue;
                            };
                            if !seen.contains(j) && self.probability(j) > threshold {
                                seen.insert(j);
                                queue.push(j);
                            }
                        }
                    }
                }
            }
            let res = self.resolution_m();
            let corner = |c: [usize; 3]| {
                self.min_corner_m() + Vector3::new(c[0] as f64, c[1] as f64, c[2] as f64) * res
            };
            let region = ObstacleRegion {
                min_corner_m: corner(lo),
                max_corner_m: corner(hi.map(|v| v + 1)),
                center_m: weighted / mass,
                peak_probability: peak,
                mean_probability: mass / count as f64,
                cells: count,
            };
            let better = match &best {
                None => true,
                Some((bp, bm, _)) => peak > *bp || (peak == *bp && mass > *bm),
            };
            if better {
                best = Some((peak, mass, region));
            }
        }
        best.map(|(_, _, r)| r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{BeliefConfig, ContactObservation};

    fn grid() -> BeliefGrid {
        let mut c = BeliefConfig::default();
        c.grid.min_corner_m = [-0.1, -0.1, -0.05];
        c.grid.max_corner_m = [0.1, 0.1, 0.05];
        BeliefGrid::new(c).unwrap()
    }

    #[test]
    fn an_unexplored_path_has_the_prior_log_probability() {
        let g = grid();
        let ball = RigidGeometry::ball(0.01).unwrap();
        let path = [
            Isometry3::translation(-0.05, 0.0, 0.0),
            Isometry3::translation(0.05, 0.0, 0.0),
        ];
        let occ = g.path_occupancy(&ball, &path).unwrap();
        assert!(occ.cells > 20);
        assert!((occ.log_free - occ.log_free_prior).abs() < 1e-9 * occ.cells as f64);
        assert!((occ.log_free - occ.cells as f64 * 0.8f64.ln()).abs() < 1e-5 * occ.cells as f64);
        assert!((occ.max_probability - 0.2).abs() < 1e-6);
        assert_eq!(occ.samples_outside, 0);
        assert_eq!(occ.obstruction_nats, 0.0);
        let far = [Isometry3::translation(0.095, 0.0, 0.0)];
        assert!(g.path_occupancy(&ball, &far).unwrap().samples_outside > 0);
    }

    #[test]
    fn most_likely_obstacle_is_the_contacted_region() {
        let mut g = grid();
        assert!(g.most_likely_obstacle(0.5).is_none());
        let ball = RigidGeometry::ball(0.01).unwrap();
        // Two contacts at one place, one at another: the repeated one wins.
        for _ in 0..2 {
            let obs = ContactObservation::new(
                &ball,
                Isometry3::translation(0.03, 0.03, 0.0),
                Vector3::x(),
            );
            g.observe_contact(&obs).unwrap();
        }
        let obs = ContactObservation::new(
            &ball,
            Isometry3::translation(-0.06, -0.06, 0.0),
            -Vector3::y(),
        );
        g.observe_contact(&obs).unwrap();
        let r = g.most_likely_obstacle(0.5).unwrap();
        // The cluster lies ahead of the ball's centre (x = 0.03), within the 3 cm sweep.
        assert!(r.center_m.x > 0.04 && r.center_m.x < 0.08, "{r:?}");
        assert!((r.center_m.y - 0.03).abs() < 0.01, "{r:?}");
        assert!(r.peak_probability > 0.9);
        // No raised cell lies behind the ball's back face (x = 0.02).
        assert!(
            r.min_corner_m.x >= 0.02 - 1e-9 && r.max_corner_m.x <= 0.1,
            "{r:?}"
        );
        let above: Vec<_> = g.cells_above(0.5).collect();
        assert!(above.len() > r.cells);
        assert!(above.windows(2).all(|w| w[0].index < w[1].index));
    }

    #[test]
    fn the_peak_counts_a_contacts_spread_once_and_the_sum_once_per_cell() {
        let mut g = grid();
        let ball = RigidGeometry::ball(0.01).unwrap();
        let obs =
            ContactObservation::new(&ball, Isometry3::translation(0.0, 0.0, 0.0), Vector3::x());
        g.observe_contact(&obs).unwrap();
        // A path through the raised spread ahead of the ball, and one along its edge.
        let through = [
            Isometry3::translation(0.03, -0.05, 0.0),
            Isometry3::translation(0.03, 0.05, 0.0),
        ];
        let occ = g.path_occupancy(&ball, &through).unwrap();
        assert!(occ.peak_obstruction_nats > 0.0);
        assert!(
            occ.obstruction_nats > 2.0 * occ.peak_obstruction_nats,
            "{occ:?}"
        );
        // The peak is one cell's evidence: at most the most raised cell's.
        let top = g
            .cells_above(0.0)
            .map(|c| c.probability)
            .fold(0.0, f64::max);
        let prior_free = 0.8f64.ln();
        assert!(occ.peak_obstruction_nats <= prior_free - (1.0 - top).ln() + 1e-9);
        // A path behind the ball sweeps no raised cell: both are zero.
        let behind = [
            Isometry3::translation(-0.06, -0.05, 0.0),
            Isometry3::translation(-0.06, 0.05, 0.0),
        ];
        let occ = g.path_occupancy(&ball, &behind).unwrap();
        assert_eq!(
            (occ.obstruction_nats, occ.peak_obstruction_nats),
            (0.0, 0.0)
        );
    }
}
