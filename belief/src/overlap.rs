//! Which cells a shape overlaps: a bounding-box prefilter picks the candidate cells, then parry's
//! intersection test of the shape against each cell's cube decides.

use copre_robot::math::Isometry3;
use parry3d::math::Pose;
use parry3d::query;

use crate::cell_set::CellSet;
use crate::geometry::{to_parry_point, to_parry_pose};
use crate::{BeliefGrid, Error, Result, RigidGeometry};

/// Checks that a pose holds only finite numbers.
pub(crate) fn check_pose(iso: &Isometry3, what: &'static str) -> Result<()> {
    let finite = iso.translation.vector.iter().all(|v| v.is_finite())
        && iso.rotation.coords.iter().all(|v| v.is_finite());
    if finite {
        Ok(())
    } else {
        Err(Error::NotFinite { what })
    }
}

impl BeliefGrid {
    /// The pose of a cell's cube (its centre), parry frame, centimetres.
    fn cell_pose(&self, index: usize) -> Pose {
        Pose::from_translation(to_parry_point(&self.cell_center_m(index)))
    }

    /// Calls `hit(state, index)` once per cell the geometry at `world_from_body` overlaps, in
    /// increasing index order per shape, leaving out cells for which `skip(state, index)` holds
    /// (those are not tested). `world_from_body` is a parry pose in centimetres. Returns the
    /// number of shape–cell tests run.
    pub(crate) fn visit_overlapped<S>(
        &self,
        geometry: &RigidGeometry,
        world_from_body: &Pose,
        state: &mut S,
        skip: impl Fn(&S, usize) -> bool,
        mut hit: impl FnMut(&mut S, usize),
    ) -> Result<usize> {
        let mut tests = 0;
        let cell = self.cell_shape();
        for (shape, world_from_shape) in geometry.placed(world_from_body) {
            let aabb = shape.compute_aabb(&world_from_shape);
            let Some((lo, hi)) = self.cell_range(&aabb) else {
                continue;
            };
            for k in lo[2]..=hi[2] {
                for j in lo[1]..=hi[1] {
                    for i in lo[0]..=hi[0] {
                        let Some(index) = self.index_of([i, j, k]) else {
                            continue;
                        };
                        if skip(state, index) {
                            continue;
                        }
                        tests += 1;
                        let hit_now = query::intersection_test(
                            &self.cell_pose(index),
                            cell,
                            &world_from_shape,
                            shape,
                        )
                        .map_err(|e| Error::UnsupportedShape {
                            detail: e.to_string(),
                        })?
                        .intersecting;
                        if hit_now {
                            hit(state, index);
                        }
                    }
                }
            }
        }
        Ok(tests)
    }

    /// Adds to `set` every cell whose cube lies wholly inside one shape of the geometry at
    /// `world_from_body` (parry pose, centimetres): all eight corners inside that (convex) shape.
    pub(crate) fn mark_cells_inside(
        &self,
        geometry: &RigidGeometry,
        world_from_body: &Pose,
        set: &mut CellSet,
    ) {
        let half = f64::from(self.cell_shape().half_extents.x) / crate::geometry::PARRY_PER_M;
        for (shape, world_from_shape) in geometry.placed(world_from_body) {
            let Some((lo, hi)) = self.cell_range(&shape.compute_aabb(&world_from_shape)) else {
                continue;
            };
            for k in lo[2]..=hi[2] {
                for j in lo[1]..=hi[1] {
                    for i in lo[0]..=hi[0] {
                        let Some(index) = self.index_of([i, j, k]) else {
                            continue;
                        };
                        let c = self.cell_center_m(index);
                        let inside = (0..8).all(|corner| {
                            let sign = |bit: usize| if corner & bit == 0 { -half } else { half };
                            let p = c + copre_robot::math::Vector3::new(sign(1), sign(2), sign(4));
                            shape.contains_point(&world_from_shape, to_parry_point(&p))
                        });
                        if inside {
                            set.insert(index);
                        }
                    }
                }
            }
        }
    }

    /// Whether a cell's cube lies wholly inside one shape of the geometry at `world_from_body`.
    /// Such a cell cannot hold an obstacle, and contact evidence leaves it alone. An index past
    /// the grid is never inside.
    ///
    /// # Errors
    /// [`Error::NotFinite`] for a non-finite pose.
    pub fn cell_inside(
        &self,
        index: usize,
        geometry: &RigidGeometry,
        world_from_body: &Isometry3,
    ) -> Result<bool> {
        check_pose(world_from_body, "world_from_body")?;
        let mut set = CellSet::new(self.len());
        self.mark_cells_inside(geometry, &to_parry_pose(world_from_body), &mut set);
        Ok(set.contains(index))
    }

    /// Whether one cell's cube overlaps the geometry at `world_from_body` (parry's exact test, no
    /// prefilter). An index past the grid never overlaps.
    ///
    /// # Errors
    /// [`Error::NotFinite`] for a non-finite pose; [`Error::UnsupportedShape`] when parry cannot
    /// test a shape.
    pub fn cell_overlaps(
        &self,
        index: usize,
        geometry: &RigidGeometry,
        world_from_body: &Isometry3,
    ) -> Result<bool> {
        check_pose(world_from_body, "world_from_body")?;
        if index >= self.len() {
            return Ok(false);
        }
        let cell_pose = self.cell_pose(index);
        for (shape, world_from_shape) in geometry.placed(&to_parry_pose(world_from_body)) {
            let hit =
                query::intersection_test(&cell_pose, self.cell_shape(), &world_from_shape, shape)
                    .map_err(|e| Error::UnsupportedShape {
                        detail: e.to_string(),
                    })?
                    .intersecting;
            if hit {
                return Ok(true);
            }
        }
        Ok(false)
    }

    /// The cells the geometry at `world_from_body` overlaps, in increasing index order.
    ///
    /// # Errors
    /// As [`BeliefGrid::cell_overlaps`], and [`Error::EmptyGeometry`].
    pub fn overlapped_cells(
        &self,
        geometry: &RigidGeometry,
        world_from_body: &Isometry3,
    ) -> Result<Vec<usize>> {
        self.swept_cells(geometry, std::slice::from_ref(world_from_body))
    }

    /// The poses at which a swept geometry is tested along `poses`: the path densified so that no
    /// point of the geometry moves more than half a cell between samples (see
    /// [`crate::densify_path`]).
    pub fn sweep_samples(&self, geometry: &RigidGeometry, poses: &[Isometry3]) -> Vec<Isometry3> {
        crate::densify_path(
            poses,
            self.resolution_m() / 2.0,
            geometry.bounding_radius_m(),
        )
    }

    /// The cells the geometry overlaps anywhere along the path (sampled by
    /// [`BeliefGrid::sweep_samples`]), in increasing index order.
    ///
    /// # Errors
    /// As [`BeliefGrid::cell_overlaps`], and [`Error::EmptyGeometry`].
    pub fn swept_cells(&self, geometry: &RigidGeometry, poses: &[Isometry3]) -> Result<Vec<usize>> {
        Ok(self.swept_cell_set(geometry, poses)?.0.iter().collect())
    }

    /// The swept cells as a set, the number of tests run and the number of samples whose
    /// geometry reaches outside the grid.
    pub(crate) fn swept_cell_set(
        &self,
        geometry: &RigidGeometry,
        poses: &[Isometry3],
    ) -> Result<(CellSet, usize, usize)> {
        if geometry.is_empty() {
            return Err(Error::EmptyGeometry);
        }
        for p in poses {
            check_pose(p, "path pose")?;
        }
        let mut set = CellSet::new(self.len());
        let mut tests = 0;
        let mut outside = 0;
        for pose in self.sweep_samples(geometry, poses) {
            let p = to_parry_pose(&pose);
            if geometry
                .world_aabb(&p)
                .is_some_and(|a| self.leaves_grid(&a))
            {
                outside += 1;
            }
            tests += self.visit_overlapped(
                geometry,
                &p,
                &mut set,
                |s, i| s.contains(i),
                |s, i| {
                    s.insert(i);
                },
            )?;
        }
        Ok((set, tests, outside))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::BeliefConfig;
    use copre_robot::math::Vector3;

    fn grid() -> BeliefGrid {
        let mut c = BeliefConfig::default();
        c.grid.min_corner_m = [-0.05, -0.05, -0.05];
        c.grid.max_corner_m = [0.05, 0.05, 0.05];
        BeliefGrid::new(c).unwrap()
    }

    #[test]
    fn prefiltered_overlap_equals_brute_force() {
        let g = grid();
        let geom = RigidGeometry::cuboid(&Vector3::new(0.02, 0.005, 0.012))
            .unwrap()
            .with(
                crate::Primitive::Cylinder {
                    half_height_m: 0.015,
                    radius_m: 0.006,
                },
                &Isometry3::new(Vector3::new(0.02, 0.0, 0.0), Vector3::new(0.3, 0.0, 0.0)),
            )
            .unwrap();
        let pose = Isometry3::new(
            Vector3::new(0.003, -0.004, 0.007),
            Vector3::new(0.2, 0.5, -0.3),
        );
        let fast = g.overlapped_cells(&geom, &pose).unwrap();
        let brute: Vec<usize> = (0..g.len())
            .filter(|&i| g.cell_overlaps(i, &geom, &pose).unwrap())
            .collect();
        assert_eq!(fast, brute);
        assert!(fast.len() > 20);
    }

    #[test]
    fn a_ball_overlaps_the_cells_near_its_centre_only() {
        let g = grid();
        let pose = Isometry3::translation(0.0, 0.0, 0.0);
        let cells = g
            .overlapped_cells(&RigidGeometry::ball(0.004).unwrap(), &pose)
            .unwrap();
        // A 4 mm ball at a cell corner touches the 8 cells around that corner.
        assert_eq!(cells.len(), 8);
        for c in cells {
            assert!(g.cell_center_m(c).norm() < 0.01);
        }
    }

    #[test]
    fn geometry_outside_the_grid_overlaps_nothing() {
        let g = grid();
        let pose = Isometry3::translation(1.0, 0.0, 0.0);
        assert!(
            g.overlapped_cells(&RigidGeometry::ball(0.01).unwrap(), &pose)
                .unwrap()
                .is_empty()
        );
        assert!(matches!(
            g.overlapped_cells(&RigidGeometry::new(), &pose),
            Err(Error::EmptyGeometry)
        ));
    }
}
