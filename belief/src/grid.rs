//! The grid itself: a workspace box cut into cubic cells, each holding the log-odds that it is
//! obstructed.

use copre_robot::math::Vector3;
use parry3d::bounding_volume::Aabb;
use parry3d::math::Vector;
use parry3d::shape::Cuboid;
use serde::{Deserialize, Serialize};

use crate::geometry::{PARRY_PER_M, aabb_in_m};
use crate::update::{ContactModel, FreeSpaceModel};
use crate::{Error, Result};

/// The largest grid accepted (cells): 64 M cells are 256 MB of f32.
const MAX_CELLS: usize = 64 << 20;
/// The largest log-odds magnitude accepted as a clamp: keeps probabilities strictly inside (0, 1)
/// in f64 (`1/(1+e^-15)` = 1 − 3.1e-7) and well inside f32's exact range.
const MAX_LOG_ODDS_BOUND: f64 = 15.0;

/// Where the grid lies and how it starts.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct GridConfig {
    /// Lowest corner of the workspace box, world frame, m.
    pub min_corner_m: [f64; 3],
    /// Highest corner of the workspace box, world frame, m. Each coordinate must exceed the
    /// matching `min_corner_m` one; the box is rounded up to whole cells.
    pub max_corner_m: [f64; 3],
    /// Edge length of a cubic cell, m.
    pub resolution_m: f64,
    /// Probability that a cell is obstructed before any evidence, in (0, 1).
    pub prior_probability: f64,
    /// Lowest log-odds a cell may reach (clamp), below the prior's, ≥ −15.
    pub min_log_odds: f64,
    /// Highest log-odds a cell may reach (clamp), above the prior's, ≤ 15.
    pub max_log_odds: f64,
}

impl Default for GridConfig {
    /// A 1 m × 1 m × 0.6 m box in front of the robot at 1 cm, prior 0.2, log-odds in [−6, 6]
    /// (probabilities in [0.0025, 0.9975]).
    fn default() -> Self {
        Self {
            min_corner_m: [-0.2, -0.5, -0.1],
            max_corner_m: [0.8, 0.5, 0.5],
            resolution_m: 0.01,
            prior_probability: 0.2,
            min_log_odds: -6.0,
            max_log_odds: 6.0,
        }
    }
}

/// Everything a belief needs: the grid and the two evidence models.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct BeliefConfig {
    /// The grid's box, resolution, prior and clamps.
    pub grid: GridConfig,
    /// How a contact raises the cells ahead of the contacting geometry.
    pub contact: ContactModel,
    /// How a contact-free path lowers the cells it swept.
    pub free: FreeSpaceModel,
}

/// An occupancy belief over a workspace box: per cell, the log-odds that it is obstructed.
///
/// Cells are indexed flat, x fastest: `index = i + nx·(j + ny·k)`. Cell `(i, j, k)` spans
/// `min_corner + res·[i, i+1] × …` in the world frame.
#[derive(Clone, Debug)]
pub struct BeliefGrid {
    config: BeliefConfig,
    dims: [usize; 3],
    origin_m: Vector3,
    resolution_m: f64,
    log_odds: Vec<f32>,
    prior_log_odds: f32,
    min_log_odds: f32,
    max_log_odds: f32,
    cell_shape: Cuboid,
}

/// `ln(p / (1 − p))`.
pub(crate) fn logit(p: f64) -> f64 {
    (p / (1.0 - p)).ln()
}

/// `1 / (1 + e^−l)`.
pub(crate) fn sigmoid(l: f64) -> f64 {
    1.0 / (1.0 + (-l).exp())
}

fn check(field: &'static str, value: f64, ok: bool, reason: &'static str) -> Result<()> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(Error::InvalidConfig {
            field,
            value,
            reason,
        })
    }
}

impl BeliefGrid {
    /// A grid at the prior everywhere.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] when a value is out of range (non-finite, a box corner not below
    /// the other, resolution ≤ 0, prior outside (0, 1), clamps not bracketing the prior's
    /// log-odds or beyond ±15, or a bad evidence model); [`Error::GridTooLarge`] past 64 M cells.
    pub fn new(config: BeliefConfig) -> Result<Self> {
        let g = &config.grid;
        check(
            "resolution_m",
            g.resolution_m,
            g.resolution_m > 0.0,
            "must be > 0",
        )?;
        check(
            "prior_probability",
            g.prior_probability,
            g.prior_probability > 0.0 && g.prior_probability < 1.0,
            "must lie strictly between 0 and 1",
        )?;
        let prior = logit(g.prior_probability);
        check(
            "min_log_odds",
            g.min_log_odds,
            g.min_log_odds < prior && g.min_log_odds >= -MAX_LOG_ODDS_BOUND,
            "must be below the prior's log-odds and >= -15",
        )?;
        check(
            "max_log_odds",
            g.max_log_odds,
            g.max_log_odds > prior && g.max_log_odds <= MAX_LOG_ODDS_BOUND,
            "must be above the prior's log-odds and <= 15",
        )?;
        let mut per_axis = [0f64; 3];
        for ((n, lo), hi) in per_axis.iter_mut().zip(g.min_corner_m).zip(g.max_corner_m) {
            check("min_corner_m", lo, true, "must be finite")?;
            check(
                "max_corner_m",
                hi,
                hi - lo > 0.0,
                "must exceed min_corner_m on every axis",
            )?;
            // The small slack keeps a box of whole cells from gaining one to rounding.
            *n = ((hi - lo) / g.resolution_m - 1e-9).ceil().max(1.0);
        }
        let cells_f = per_axis.iter().product::<f64>();
        if cells_f > MAX_CELLS as f64 {
            return Err(Error::GridTooLarge {
                // Saturating float-to-int cast: the exact count does not matter past the limit.
                cells: cells_f as u128,
                max: MAX_CELLS,
            });
        }
        let dims = per_axis.map(|n| n as usize);
        let cells = dims.iter().product::<usize>();
        config.contact.validate()?;
        config.free.validate()?;
        let half = (g.resolution_m / 2.0 * PARRY_PER_M) as f32;
        Ok(Self {
            dims,
            origin_m: Vector3::from(g.min_corner_m),
            resolution_m: g.resolution_m,
            log_odds: vec![prior as f32; cells],
            prior_log_odds: prior as f32,
            min_log_odds: g.min_log_odds as f32,
            max_log_odds: g.max_log_odds as f32,
            cell_shape: Cuboid::new(Vector::splat(half)),
            config,
        })
    }

    /// The configuration the grid was built from.
    pub fn config(&self) -> &BeliefConfig {
        &self.config
    }

    /// Cells along x, y, z.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.log_odds.len()
    }

    /// Whether the grid has no cells (never true for a grid built by [`BeliefGrid::new`]).
    pub fn is_empty(&self) -> bool {
        self.log_odds.is_empty()
    }

    /// Edge length of a cell, m.
    pub fn resolution_m(&self) -> f64 {
        self.resolution_m
    }

    /// The prior probability every cell starts at.
    pub fn prior_probability(&self) -> f64 {
        sigmoid(f64::from(self.prior_log_odds))
    }

    /// Lowest corner of the grid, world frame, m.
    pub fn min_corner_m(&self) -> Vector3 {
        self.origin_m
    }

    /// Highest corner of the grid (the configured box rounded up to whole cells), world frame, m.
    pub fn max_corner_m(&self) -> Vector3 {
        self.origin_m
            + Vector3::new(
                self.dims[0] as f64,
                self.dims[1] as f64,
                self.dims[2] as f64,
            ) * self.resolution_m
    }

    /// The flat index of cell `(i, j, k)`, or `None` outside the grid.
    pub fn index_of(&self, ijk: [usize; 3]) -> Option<usize> {
        let [nx, ny, nz] = self.dims;
        (ijk[0] < nx && ijk[1] < ny && ijk[2] < nz).then(|| ijk[0] + nx * (ijk[1] + ny * ijk[2]))
    }

    /// The `(i, j, k)` of a flat index (not checked against the grid size).
    pub fn ijk_of(&self, index: usize) -> [usize; 3] {
        let [nx, ny, _] = self.dims;
        [index % nx, (index / nx) % ny, index / (nx * ny)]
    }

    /// Centre of a cell, world frame, m.
    pub fn cell_center_m(&self, index: usize) -> Vector3 {
        let [i, j, k] = self.ijk_of(index);
        self.origin_m
            + Vector3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * self.resolution_m
    }

    /// The cell containing a world point (m), or `None` outside the grid.
    pub fn cell_containing(&self, p_in_world_m: &Vector3) -> Option<usize> {
        let mut ijk = [0usize; 3];
        for a in 0..3 {
            let c = ((p_in_world_m[a] - self.origin_m[a]) / self.resolution_m).floor();
            if !(c >= 0.0 && c < self.dims[a] as f64) {
                return None;
            }
            ijk[a] = c as usize;
        }
        self.index_of(ijk)
    }

    /// Log-odds of a cell being obstructed. Panics-free: an index past the grid reads as the prior.
    pub fn log_odds(&self, index: usize) -> f64 {
        f64::from(
            self.log_odds
                .get(index)
                .copied()
                .unwrap_or(self.prior_log_odds),
        )
    }

    /// Probability that a cell is obstructed, strictly inside (0, 1). An index past the grid
    /// reads as the prior.
    pub fn probability(&self, index: usize) -> f64 {
        sigmoid(self.log_odds(index))
    }

    /// Probability that the cell containing a world point (m) is obstructed, or `None` outside.
    pub fn probability_at(&self, p_in_world_m: &Vector3) -> Option<f64> {
        self.cell_containing(p_in_world_m)
            .map(|i| self.probability(i))
    }

    /// Puts every cell back at the prior.
    pub fn reset(&mut self) {
        self.log_odds.fill(self.prior_log_odds);
    }

    /// Adds `delta` to a cell's log-odds, clamped to the configured bounds; returns whether the
    /// stored value changed.
    pub(crate) fn add_log_odds(&mut self, index: usize, delta: f64) -> bool {
        let (lo, hi) = (self.min_log_odds, self.max_log_odds);
        let Some(l) = self.log_odds.get_mut(index) else {
            return false;
        };
        let new = (f64::from(*l) + delta).clamp(f64::from(lo), f64::from(hi)) as f32;
        let new = new.clamp(lo, hi);
        let changed = new != *l;
        *l = new;
        changed
    }

    /// The prior log-odds as stored.
    pub(crate) fn prior_log_odds(&self) -> f64 {
        f64::from(self.prior_log_odds)
    }

    /// The parry shape of one cell (a cube of half extent `resolution/2`, centimetres), centred on
    /// its origin.
    pub(crate) fn cell_shape(&self) -> &Cuboid {
        &self.cell_shape
    }

    /// Inclusive `(lo, hi)` cell ranges of the cells whose boxes intersect `aabb` (parry,
    /// centimetres), or `None` when the box misses the grid.
    pub(crate) fn cell_range(&self, aabb: &Aabb) -> Option<([usize; 3], [usize; 3])> {
        let (mins, maxs) = aabb_in_m(aabb);
        let mut lo = [0usize; 3];
        let mut hi = [0usize; 3];
        for a in 0..3 {
            let l = ((mins[a] - self.origin_m[a]) / self.resolution_m).floor();
            let h = ((maxs[a] - self.origin_m[a]) / self.resolution_m).floor();
            let n = self.dims[a] as f64;
            if !(l.is_finite() && h.is_finite()) || h < 0.0 || l >= n {
                return None;
            }
            lo[a] = l.max(0.0) as usize;
            hi[a] = h.min(n - 1.0) as usize;
        }
        Some((lo, hi))
    }

    /// Whether `aabb` (parry, centimetres) reaches outside the grid's box.
    pub(crate) fn leaves_grid(&self, aabb: &Aabb) -> bool {
        let (mins, maxs) = aabb_in_m(aabb);
        let (lo, hi) = (self.min_corner_m(), self.max_corner_m());
        (0..3).any(|a| mins[a] < lo[a] || maxs[a] > hi[a])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small() -> BeliefGrid {
        let mut c = BeliefConfig::default();
        c.grid.min_corner_m = [0.0, 0.0, 0.0];
        c.grid.max_corner_m = [0.1, 0.05, 0.02];
        BeliefGrid::new(c).unwrap()
    }

    #[test]
    fn dims_round_up_to_whole_cells() {
        let g = small();
        assert_eq!(g.dims(), [10, 5, 2]);
        assert_eq!(g.len(), 100);
        assert!((g.prior_probability() - 0.2).abs() < 1e-6);
    }

    #[test]
    fn indices_round_trip_and_centres_sit_in_their_cells() {
        let g = small();
        for idx in 0..g.len() {
            let ijk = g.ijk_of(idx);
            assert_eq!(g.index_of(ijk), Some(idx));
            assert_eq!(g.cell_containing(&g.cell_center_m(idx)), Some(idx));
        }
        assert_eq!(g.index_of([10, 0, 0]), None);
        assert_eq!(g.cell_containing(&Vector3::new(-0.001, 0.0, 0.0)), None);
    }

    #[test]
    fn clamps_keep_log_odds_in_bounds() {
        let mut g = small();
        for _ in 0..100 {
            g.add_log_odds(3, 1.0);
        }
        assert_eq!(g.log_odds(3), 6.0);
        for _ in 0..100 {
            g.add_log_odds(3, -1.0);
        }
        assert_eq!(g.log_odds(3), -6.0);
        assert!(!g.add_log_odds(3, -1.0));
    }

    #[test]
    fn refuses_bad_configs() {
        let mut c = BeliefConfig::default();
        c.grid.prior_probability = 1.0;
        assert!(matches!(
            BeliefGrid::new(c.clone()),
            Err(Error::InvalidConfig {
                field: "prior_probability",
                ..
            })
        ));
        c.grid.prior_probability = 0.2;
        c.grid.max_log_odds = -3.0;
        assert!(BeliefGrid::new(c.clone()).is_err());
        c.grid.max_log_odds = 6.0;
        c.grid.max_corner_m[1] = c.grid.min_corner_m[1];
        assert!(BeliefGrid::new(c.clone()).is_err());
        c.grid.max_corner_m[1] = 10.0;
        c.grid.resolution_m = 1e-4;
        assert!(matches!(
            BeliefGrid::new(c),
            Err(Error::GridTooLarge { .. })
        ));
    }
}
