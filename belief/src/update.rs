//! The two kinds of evidence: a detected contact raises the cells just ahead of the contacting
//! geometry; a contact-free path lowers the cells its swept volume overlaps.

use copre_robot::math::{Isometry3, Vector3};
use serde::{Deserialize, Serialize};

use crate::cell_set::CellSet;
use crate::geometry::to_parry_pose;
use crate::overlap::check_pose;
use crate::{BeliefGrid, Error, Result, RigidGeometry};

/// The largest direction sigma accepted, rad: two rings stay within 69° of the nominal direction,
/// so no sample sweeps backwards.
const MAX_DIRECTION_SIGMA_RAD: f64 = 0.6;

/// How a confirmed contact raises the belief.
///
/// The contacting geometry is copied at steps of at most half a cell along sampled directions
/// around the nominal one (a blend of the motion direction and the direction opposite the
/// estimated force on the robot), out to `sweep_length_m`, from sampled lateral offsets. Each copy
/// carries a weight: a Gaussian weight of its direction's angle and its offset (in sigmas) times
/// `exp(−(s − s₁)/ahead_decay_m)` for its distance `s` ahead (`s₁` the first step). Every cell a
/// copy overlaps gains `hit_log_odds` × the largest weight among the copies overlapping it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ContactModel {
    /// How far ahead of the contact pose the geometry is swept, m.
    pub sweep_length_m: f64,
    /// Decay length of the weight with the distance ahead, m.
    pub ahead_decay_m: f64,
    /// Weight of the motion direction against the direction opposite the force estimate, in
    /// [0, 1]: 1 uses the motion direction only, 0 the force only. Ignored without a force.
    pub motion_weight: f64,
    /// Default angular uncertainty of the nominal direction (one sigma), rad, in [0, 0.6].
    pub direction_sigma_rad: f64,
    /// Default lateral uncertainty of the contact position (one sigma), m, ≥ 0.
    pub position_sigma_m: f64,
    /// Directions sampled on each ring around the nominal one, 1..=64.
    pub directions_per_ring: usize,
    /// Rings of directions at 1σ, 2σ, …, 0..=4.
    pub direction_rings: usize,
    /// Log-odds added to a cell overlapped by a copy of weight 1, > 0.
    pub hit_log_odds: f64,
    /// Copies lighter than this are not swept, in [0, 1).
    pub min_sample_weight: f64,
}

impl Default for ContactModel {
    /// 3 cm sweep, 2 cm decay, equal blend, σ = 0.3 rad and 5 mm, 6 directions × 2 rings, +2.5
    /// log-odds (the prior 0.2 becomes 0.78 after one contact at full weight).
    fn default() -> Self {
        Self {
            sweep_length_m: 0.03,
            ahead_decay_m: 0.02,
            motion_weight: 0.5,
            direction_sigma_rad: 0.3,
            position_sigma_m: 0.005,
            directions_per_ring: 6,
            direction_rings: 2,
            hit_log_odds: 2.5,
            min_sample_weight: 0.05,
        }
    }
}

fn invalid(field: &'static str, value: f64, reason: &'static str) -> Error {
    Error::InvalidConfig {
        field,
        value,
        reason,
    }
}

fn check_direction_sigma(v: f64) -> Result<()> {
    if v.is_finite() && (0.0..=MAX_DIRECTION_SIGMA_RAD).contains(&v) {
        Ok(())
    } else {
        Err(invalid(
            "direction_sigma_rad",
            v,
            "must lie in [0, 0.6] rad",
        ))
    }
}

fn check_position_sigma(v: f64) -> Result<()> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(invalid("position_sigma_m", v, "must be finite and >= 0"))
    }
}

impl ContactModel {
    /// Checks every field's range.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] naming the first field out of range.
    pub fn validate(&self) -> Result<()> {
        let pos = |f: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(invalid(f, v, "must be finite and > 0"))
            }
        };
        pos("sweep_length_m", self.sweep_length_m)?;
        pos("ahead_decay_m", self.ahead_decay_m)?;
        pos("hit_log_odds", self.hit_log_odds)?;
        if !(0.0..=1.0).contains(&self.motion_weight) {
            return Err(invalid(
                "motion_weight",
                self.motion_weight,
                "must lie in [0, 1]",
            ));
        }
        check_direction_sigma(self.direction_sigma_rad)?;
        check_position_sigma(self.position_sigma_m)?;
        if !(1..=64).contains(&self.directions_per_ring) {
            return Err(invalid(
                "directions_per_ring",
                self.directions_per_ring as f64,
                "must lie in 1..=64",
            ));
        }
        if self.direction_rings > 4 {
            return Err(invalid(
                "direction_rings",
                self.direction_rings as f64,
                "must lie in 0..=4",
            ));
        }
        if !(0.0..1.0).contains(&self.min_sample_weight) {
            return Err(invalid(
                "min_sample_weight",
                self.min_sample_weight,
                "must lie in [0, 1)",
            ));
        }
        Ok(())
    }
}

/// How a contact-free path lowers the belief.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct FreeSpaceModel {
    /// Log-odds removed from each cell the swept volume overlaps, once per observed path, > 0.
    pub miss_log_odds: f64,
}

impl Default for FreeSpaceModel {
    /// −0.4 per traversal (the prior 0.2 becomes 0.14 after one pass, 0.035 after five).
    fn default() -> Self {
        Self { miss_log_odds: 0.4 }
    }
}

impl FreeSpaceModel {
    /// Checks the field's range.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] when `miss_log_odds` is not finite and > 0.
    pub fn validate(&self) -> Result<()> {
        if self.miss_log_odds.is_finite() && self.miss_log_odds > 0.0 {
            Ok(())
        } else {
            Err(invalid(
                "miss_log_odds",
                self.miss_log_odds,
                "must be finite and > 0",
            ))
        }
    }
}

/// One confirmed contact, as the detector and the robot's state report it.
#[derive(Clone, Debug)]
pub struct ContactObservation<'a> {
    /// The geometry that touched (end effector, held object).
    pub geometry: &'a RigidGeometry,
    /// Where that geometry was when the contact was confirmed, world frame.
    pub world_from_body: Isometry3,
    /// The direction the geometry was moving, world frame (any length; zero when unknown).
    pub motion_dir_in_world: Vector3,
    /// The estimated direction of the force the environment applied to the robot, world frame
    /// (any length), if the detector gives one. The obstacle lies along its negative.
    pub f_hat_in_world: Option<Vector3>,
    /// The direction's angular uncertainty (one sigma), rad; `None` takes the model's.
    pub direction_sigma_rad: Option<f64>,
    /// The contact position's lateral uncertainty (one sigma), m; `None` takes the model's.
    pub position_sigma_m: Option<f64>,
}

impl<'a> ContactObservation<'a> {
    /// A contact of `geometry` at `world_from_body` while moving along `motion_dir_in_world`, with
    /// no force estimate and the model's uncertainties.
    pub fn new(
        geometry: &'a RigidGeometry,
        world_from_body: Isometry3,
        motion_dir_in_world: Vector3,
    ) -> Self {
        Self {
            geometry,
            world_from_body,
            motion_dir_in_world,
            f_hat_in_world: None,
            direction_sigma_rad: None,
            position_sigma_m: None,
        }
    }

    /// Adds the force estimate (direction of the force on the robot, world frame).
    pub fn with_force(mut self, f_hat_in_world: Vector3) -> Self {
        self.f_hat_in_world = Some(f_hat_in_world);
        self
    }

    /// Sets the angular (rad) and lateral (m) uncertainties of this contact.
    pub fn with_uncertainty(mut self, direction_sigma_rad: f64, position_sigma_m: f64) -> Self {
        self.direction_sigma_rad = Some(direction_sigma_rad);
        self.position_sigma_m = Some(position_sigma_m);
        self
    }
}

/// One swept copy of the contacting geometry and the weight of its evidence.
#[derive(Clone, Debug, PartialEq)]
pub struct SweptSample {
    /// Pose of the copy, world frame.
    pub world_from_body: Isometry3,
    /// Its weight in (0, 1].
    pub weight: f64,
}

/// What an update did.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct UpdateReport {
    /// Cells the evidence geometry overlapped.
    pub cells_touched: usize,
    /// Cells whose stored log-odds changed (a cell at its clamp does not change).
    pub cells_changed: usize,
    /// Shape–cell intersection tests run.
    pub tests: usize,
    /// Geometry placements swept.
    pub samples: usize,
}

/// A unit vector perpendicular to `d` (unit), and a third completing a right-handed basis.
fn perpendicular_basis(d: &Vector3) -> (Vector3, Vector3) {
    let helper = if d.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let u = d.cross(&helper).normalize();
    let v = d.cross(&u);
    (u, v)
}

impl BeliefGrid {
    /// The nominal direction of a contact: the blend of the motion direction and −f̂ (unit),
    /// falling back to whichever is available when they cancel or one is missing.
    fn contact_direction(&self, obs: &ContactObservation<'_>) -> Result<Vector3> {
        let m = obs.motion_dir_in_world;
        if !m.iter().all(|v| v.is_finite()) {
            return Err(Error::NotFinite {
                what: "motion_dir_in_world",
            });
        }
        let m = m.try_normalize(1e-12);
        let f = match obs.f_hat_in_world {
            Some(f) if !f.iter().all(|v| v.is_finite()) => {
                return Err(Error::NotFinite {
                    what: "f_hat_in_world",
                });
            }
            Some(f) => f.try_normalize(1e-12).map(|f| -f),
            None => None,
        };
        let alpha = self.config().contact.motion_weight;
        match (m, f) {
            (Some(m), Some(f)) => Ok((m * alpha + f * (1.0 - alpha))
                .try_normalize(1e-6)
                .unwrap_or(m)),
            (Some(m), None) => Ok(m),
            (None, Some(f)) => Ok(f),
            (None, None) => Err(Error::NoDirection),
        }
    }

    /// The weighted copies of the contacting geometry that [`BeliefGrid::observe_contact`] sweeps,
    /// heaviest first (ties in generation order).
    ///
    /// # Errors
    /// [`Error::NotFinite`] for a non-finite pose, direction or sigma; [`Error::NoDirection`] when
    /// the contact has no direction; [`Error::InvalidConfig`] for a sigma out of range.
    pub fn contact_samples(&self, obs: &ContactObservation<'_>) -> Result<Vec<SweptSample>> {
        check_pose(&obs.world_from_body, "world_from_body")?;
        let model = &self.config().contact;
        let sigma_dir = obs.direction_sigma_rad.unwrap_or(model.direction_sigma_rad);
        let sigma_pos = obs.position_sigma_m.unwrap_or(model.position_sigma_m);
        check_direction_sigma(sigma_dir)?;
        check_position_sigma(sigma_pos)?;
        let d0 = self.contact_direction(obs)?;
        let (u, v) = perpendicular_basis(&d0);

        let mut directions = vec![(d0, 1.0)];
        if sigma_dir > 0.0 {
            let n = model.directions_per_ring;
            for ring in 1..=model.direction_rings {
                let theta = ring as f64 * sigma_dir;
                let w = (-0.5 * (ring * ring) as f64).exp();
                // Alternate rings are rotated by half a step so they interleave.
                let phase = if ring % 2 == 0 {
                    std::f64::consts::PI / n as f64
                } else {
                    0.0
                };
                for m in 0..n {
                    let phi = std::f64::consts::TAU * m as f64 / n as f64 + phase;
                    let d = d0 * theta.cos() + (u * phi.cos() + v * phi.sin()) * theta.sin();
                    directions.push((d, w));
                }
            }
        }
        let mut offsets = vec![(Vector3::zeros(), 1.0)];
        if sigma_pos > 0.0 {
            let w = (-0.5f64).exp();
            for o in [u, -u, v, -v] {
                offsets.push((o * sigma_pos, w));
            }
        }
        let step_m = (self.resolution_m() / 2.0).min(model.sweep_length_m);
        let steps = (model.sweep_length_m / step_m - 1e-9).ceil().max(1.0) as usize;

        let base = obs.world_from_body;
        let mut samples = Vec::with_capacity(directions.len() * offsets.len() * steps);
        for (d, wd) in &directions {
            for (o, wo) in &offsets {
                for k in 1..=steps {
                    let s = k as f64 * step_m;
                    let weight = wd * wo * (-(s - step_m) / model.ahead_decay_m).exp();
                    if weight < model.min_sample_weight {
                        continue;
                    }
                    let t = base.translation.vector + o + d * s;
                    samples.push(SweptSample {
                        world_from_body: Isometry3::from_parts(t.into(), base.rotation),
                        weight,
                    });
                }
            }
        }
        samples.sort_by(|a, b| b.weight.total_cmp(&a.weight));
        Ok(samples)
    }

    /// Raises the obstruction probability of the cells just ahead of a contacting geometry (see
    /// [`ContactModel`]). Cells behind the geometry, overlapped only by the geometry at the
    /// contact pose itself, or wholly inside it (see [`BeliefGrid::cell_inside`]) are left as they
    /// were.
    ///
    /// # Errors
    /// As [`BeliefGrid::contact_samples`], plus [`Error::EmptyGeometry`] and
    /// [`Error::UnsupportedShape`]. Nothing is changed on error.
    pub fn observe_contact(&mut self, obs: &ContactObservation<'_>) -> Result<UpdateReport> {
        if obs.geometry.is_empty() {
            return Err(Error::EmptyGeometry);
        }
        let samples = self.contact_samples(obs)?;
        // Samples come heaviest first, so the first copy to overlap a cell carries its largest
        // weight, and a cell already reached need not be tested again.
        // Cells wholly inside the geometry at the contact pose hold no obstacle: skip them.
        let mut inside = CellSet::new(self.len());
        self.mark_cells_inside(
            obs.geometry,
            &to_parry_pose(&obs.world_from_body),
            &mut inside,
        );
        let mut state = (inside, Vec::<(usize, f64)>::new());
        let mut tests = 0;
        for sample in &samples {
            let w = sample.weight;
            tests += self.visit_overlapped(
                obs.geometry,
                &to_parry_pose(&sample.world_from_body),
                &mut state,
                |(seen, _), i| seen.contains(i),
                |(seen, hits), i| {
                    seen.insert(i);
                    hits.push((i, w));
                },
            )?;
        }
        let (_, mut hits) = state;
        hits.sort_by_key(|&(i, _)| i);
        let gain = self.config().contact.hit_log_odds;
        let cells_changed = hits
            .iter()
            .filter(|&&(i, w)| self.add_log_odds(i, gain * w))
            .count();
        Ok(UpdateReport {
            cells_touched: hits.len(),
            cells_changed,
            tests,
            samples: samples.len(),
        })
    }

    /// Lowers the obstruction probability of every cell that `geometry` overlaps anywhere along
    /// a traversed, contact-free path (`poses` in order, world frame), once per cell. The path is
    /// sampled so that no point moves more than half a cell between samples.
    ///
    /// Pass only the part of the path known to be free: on a contact, stop the free segment
    /// before the contact pose, or the free evidence cancels part of the contact evidence.
    ///
    /// # Errors
    /// [`Error::EmptyGeometry`], [`Error::NotFinite`] for a non-finite pose,
    /// [`Error::UnsupportedShape`]. Nothing is changed on error.
    pub fn observe_free_path(
        &mut self,
        geometry: &RigidGeometry,
        poses: &[Isometry3],
    ) -> Result<UpdateReport> {
        let (set, tests, _) = self.swept_cell_set(geometry, poses)?;
        let miss = self.config().free.miss_log_odds;
        let cells_changed = set.iter().filter(|&i| self.add_log_odds(i, -miss)).count();
        Ok(UpdateReport {
            cells_touched: set.len(),
            cells_changed,
            tests,
            samples: self.sweep_samples(geometry, poses).len(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::BeliefConfig;

    fn grid() -> BeliefGrid {
        let mut c = BeliefConfig::default();
        c.grid.min_corner_m = [-0.08, -0.06, -0.06];
        c.grid.max_corner_m = [0.1, 0.06, 0.06];
        BeliefGrid::new(c).unwrap()
    }

    #[test]
    fn contact_raises_cells_ahead_and_leaves_cells_behind() {
        let mut g = grid();
        let ball = RigidGeometry::ball(0.02).unwrap();
        let obs = ContactObservation::new(&ball, Isometry3::identity(), Vector3::x());
        let before: Vec<f64> = (0..g.len()).map(|i| g.probability(i)).collect();
        let report = g.observe_contact(&obs).unwrap();
        assert!(report.cells_changed > 0);
        let ahead = g.cell_containing(&Vector3::new(0.035, 0.0, 0.0)).unwrap();
        assert!(g.probability(ahead) > 0.6, "{}", g.probability(ahead));
        for (i, b) in before.iter().enumerate() {
            let c = g.cell_center_m(i);
            // Every cell whose cube lies wholly behind the ball's back face stays untouched.
            if c.x + g.resolution_m() / 2.0 < -0.02 {
                assert_eq!(g.probability(i), *b, "cell {c:?}");
            }
            assert!(g.probability(i) >= *b);
        }
    }

    #[test]
    fn the_force_estimate_bends_the_direction() {
        let g = grid();
        let ball = RigidGeometry::ball(0.01).unwrap();
        // Moving +x, pushed back along −y: the obstacle lies between +x and +y.
        let obs = ContactObservation::new(&ball, Isometry3::identity(), Vector3::x())
            .with_force(-Vector3::y());
        let d = g.contact_direction(&obs).unwrap();
        assert!((d - Vector3::new(1.0, 1.0, 0.0).normalize()).norm() < 1e-12);
        // Opposite directions cancel: the motion direction wins.
        let obs = ContactObservation::new(&ball, Isometry3::identity(), Vector3::x())
            .with_force(Vector3::x());
        assert!((g.contact_direction(&obs).unwrap() - Vector3::x()).norm() < 1e-12);
        let obs = ContactObservation::new(&ball, Isometry3::identity(), Vector3::zeros());
        assert!(matches!(g.contact_direction(&obs), Err(Error::NoDirection)));
    }

    #[test]
    fn samples_are_heaviest_first_and_point_forward() {
        let g = grid();
        let ball = RigidGeometry::ball(0.01).unwrap();
        let obs = ContactObservation::new(&ball, Isometry3::identity(), Vector3::z());
        let s = g.contact_samples(&obs).unwrap();
        assert!((s[0].weight - 1.0).abs() < 1e-12);
        for w in s.windows(2) {
            assert!(w[0].weight >= w[1].weight);
        }
        for x in &s {
            assert!(x.world_from_body.translation.vector.z > 0.0);
            assert!(x.weight >= g.config().contact.min_sample_weight);
        }
    }

    #[test]
    fn free_path_lowers_only_and_saturates() {
        let mut g = grid();
        let ball = RigidGeometry::ball(0.01).unwrap();
        let path = [
            Isometry3::translation(-0.05, 0.0, 0.0),
            Isometry3::translation(0.05, 0.0, 0.0),
        ];
        let mut prev: Vec<f64> = (0..g.len()).map(|i| g.log_odds(i)).collect();
        for _ in 0..40 {
            g.observe_free_path(&ball, &path).unwrap();
            for (i, p) in prev.iter_mut().enumerate() {
                assert!(g.log_odds(i) <= *p);
                *p = g.log_odds(i);
            }
        }
        let mid = g.cell_containing(&Vector3::zeros()).unwrap();
        assert_eq!(g.log_odds(mid), -6.0);
    }

    #[test]
    fn bad_models_are_refused() {
        let m = ContactModel {
            direction_sigma_rad: 1.0,
            ..ContactModel::default()
        };
        assert!(m.validate().is_err());
        let m = ContactModel {
            directions_per_ring: 0,
            ..ContactModel::default()
        };
        assert!(m.validate().is_err());
        assert!(FreeSpaceModel { miss_log_odds: 0.0 }.validate().is_err());
    }
}
