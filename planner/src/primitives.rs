//! Motion primitives as data: transfer, approach, stop, retreat along the traversed path, place,
//! insert and depart, each a sequence of tool waypoints (world frame) with a speed and a speed
//! profile. [`MotionPrimitive::path_from`] times one as a `copre_motion::CartesianPath` for the
//! user loop to stream; [`MotionPrimitive::joint_targets`] solves its waypoints with the same
//! inverse kinematics (`copre_motion::IkSolver`).
//!
//! The world frame here is the arm's base frame; a caller with another world composes
//! `base_from_world` in before handing poses over.

use copre_motion::{CartesianPath, IkSolver, TimeScaling};
use copre_robot::math::{Isometry3, Vector3};
use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// What a primitive does.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum PrimitiveKind {
    /// A free move between two poses (to where an approach starts).
    Transfer,
    /// Move to the pre-place or pre-insert pose.
    Approach,
    /// Hold still where the arm is.
    Stop,
    /// Go back along the path just traversed.
    Retreat,
    /// Descend onto a placement spot and release.
    Place,
    /// Push into a slot to depth and release.
    Insert,
    /// Move away after a release.
    Depart,
}

/// How a primitive moves along its waypoints.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Profile {
    /// Minimum-jerk legs between the corners, at rest at each: each leg lasts `1.875 d / v` (the
    /// peak of a minimum-jerk leg is 1.875 × its mean speed), at least 0.4 s, with `d` the leg's
    /// translation plus 0.05 m per radian of rotation.
    Smooth,
    /// Constant speed between ramps of `ramp_secs` on each leg (a guarded move: the detector
    /// watches a steady speed).
    Cruise {
        /// Duration of each ramp, s.
        ramp_secs: f64,
    },
}

/// Speeds and distances of the primitives.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PrimitiveConfig {
    /// Tool speed of free transfers, m/s.
    pub transfer_speed_m_s: f64,
    /// Tool speed while approaching, m/s.
    pub approach_speed_m_s: f64,
    /// Tool speed while placing, m/s.
    pub place_speed_m_s: f64,
    /// Tool speed while inserting, m/s.
    pub insert_speed_m_s: f64,
    /// Tool speed while retreating, m/s.
    pub retreat_speed_m_s: f64,
    /// Tool speed while departing after a release, m/s.
    pub depart_speed_m_s: f64,
    /// Ramp time of the constant-speed primitives (approach, place, insert), s.
    pub ramp_secs: f64,
    /// Largest translation between waypoints, m.
    pub step_m: f64,
    /// Largest rotation between waypoints, rad.
    pub step_rad: f64,
    /// Height above the spot (world +z) where placing starts, m.
    pub hover_m: f64,
    /// Distance before the inserted pose where inserting starts, m.
    pub insert_standoff_m: f64,
    /// Direction of insertion in the target frame (any length; normalised).
    pub insert_axis_in_target: [f64; 3],
    /// How far a retreat goes back along the traversed path, m.
    pub retreat_m: f64,
}

impl Default for PrimitiveConfig {
    /// Transfer 0.06 m/s, approach 0.1 m/s, place 0.03 m/s, insert 0.02 m/s, retreat 0.05 m/s,
    /// depart 0.04 m/s, 0.15 s ramps; 5 mm / 0.05 rad waypoints; hover 6 cm; insertion along the
    /// target's −z from 5 cm; retreat 8 cm.
    fn default() -> Self {
        Self {
            transfer_speed_m_s: 0.06,
            approach_speed_m_s: 0.1,
            place_speed_m_s: 0.03,
            insert_speed_m_s: 0.02,
            retreat_speed_m_s: 0.05,
            depart_speed_m_s: 0.04,
            ramp_secs: 0.15,
            step_m: 0.005,
            step_rad: 0.05,
            hover_m: 0.06,
            insert_standoff_m: 0.05,
            insert_axis_in_target: [0.0, 0.0, -1.0],
            retreat_m: 0.08,
        }
    }
}

impl PrimitiveConfig {
    /// Checks that speeds and steps are > 0 and distances ≥ 0, all finite, and the insertion
    /// axis is not zero.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] naming the first bad field.
    pub fn validate(&self) -> Result<()> {
        for (field, value) in [
            ("transfer_speed_m_s", self.transfer_speed_m_s),
            ("approach_speed_m_s", self.approach_speed_m_s),
            ("place_speed_m_s", self.place_speed_m_s),
            ("insert_speed_m_s", self.insert_speed_m_s),
            ("retreat_speed_m_s", self.retreat_speed_m_s),
            ("depart_speed_m_s", self.depart_speed_m_s),
            ("step_m", self.step_m),
            ("step_rad", self.step_rad),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(Error::InvalidConfig {
                    field,
                    value,
                    reason: "must be finite and > 0",
                });
            }
        }
        for (field, value) in [
            ("ramp_secs", self.ramp_secs),
            ("hover_m", self.hover_m),
            ("insert_standoff_m", self.insert_standoff_m),
            ("retreat_m", self.retreat_m),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(Error::InvalidConfig {
                    field,
                    value,
                    reason: "must be finite and >= 0",
                });
            }
        }
        let n = Vector3::from(self.insert_axis_in_target).norm();
        if !(n.is_finite() && n > 1e-9) {
            return Err(Error::InvalidConfig {
                field: "insert_axis_in_target",
                value: n,
                reason: "must be a finite, non-zero direction",
            });
        }
        Ok(())
    }

    fn insert_axis(&self) -> Vector3 {
        Vector3::from(self.insert_axis_in_target).normalize()
    }
}

/// One motion primitive: tool waypoints to follow in order at a speed.
#[derive(Clone, Debug, PartialEq)]
pub struct MotionPrimitive {
    /// What it does.
    pub kind: PrimitiveKind,
    /// Tool poses (`world_from_tool`) in order; the first is where the primitive starts.
    pub waypoints: Vec<Isometry3>,
    /// Tool speed along the path, m/s (0 for a stop).
    pub speed_m_s: f64,
    /// How it moves along the waypoints.
    pub profile: Profile,
    /// Whether the gripper releases at the end.
    pub release_at_end: bool,
}

/// Joint targets for a primitive.
#[derive(Clone, Debug, PartialEq)]
pub struct JointPath {
    /// One joint configuration per waypoint, rad.
    pub q_rad: Vec<Vec<f64>>,
    /// Whether the IK converged at every waypoint.
    pub reached: bool,
    /// The largest position error over the waypoints, m.
    pub max_position_error_m: f64,
}

/// Poses from `from` to `to` (both included) with at most `step_m` of translation and
/// `step_rad` of rotation between neighbours (linear in translation, slerp in rotation).
pub fn linear_path(from: &Isometry3, to: &Isometry3, step_m: f64, step_rad: f64) -> Vec<Isometry3> {
    let moved = (to.translation.vector - from.translation.vector).norm();
    let turned = from.rotation.angle_to(&to.rotation);
    let n = (moved / step_m).max(turned / step_rad).ceil();
    let n = if n.is_finite() {
        n.clamp(1.0, 1e6) as usize
    } else {
        1
    };
    let mut out: Vec<Isometry3> = (0..n)
        .map(|k| from.lerp_slerp(to, k as f64 / n as f64))
        .collect();
    // The ends exactly as given (interpolation at 0 and 1 is off by rounding).
    out[0] = *from;
    out.push(*to);
    out
}

/// The tool pose that puts a held object at `world_from_object`, for a grasp `tool_from_object`.
pub fn tool_pose_for(world_from_object: &Isometry3, tool_from_object: &Isometry3) -> Isometry3 {
    world_from_object * tool_from_object.inverse()
}

impl MotionPrimitive {
    /// Straight from `from` to `to` (tool poses, world frame).
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] for a bad config.
    pub fn approach(from: &Isometry3, to: &Isometry3, config: &PrimitiveConfig) -> Result<Self> {
        Self::line(
            PrimitiveKind::Approach,
            from,
            to,
            config.approach_speed_m_s,
            Profile::Cruise {
                ramp_secs: config.ramp_secs,
            },
            config,
        )
    }

    /// A free move from `from` to `to` (minimum jerk, at the transfer speed).
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] for a bad config.
    pub fn transfer(from: &Isometry3, to: &Isometry3, config: &PrimitiveConfig) -> Result<Self> {
        Self::line(
            PrimitiveKind::Transfer,
            from,
            to,
            config.transfer_speed_m_s,
            Profile::Smooth,
            config,
        )
    }

    /// Away from the pose of a release, `from`, to `to` (minimum jerk, at the depart speed).
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] for a bad config.
    pub fn depart(from: &Isometry3, to: &Isometry3, config: &PrimitiveConfig) -> Result<Self> {
        Self::line(
            PrimitiveKind::Depart,
            from,
            to,
            config.depart_speed_m_s,
            Profile::Smooth,
            config,
        )
    }

    fn line(
        kind: PrimitiveKind,
        from: &Isometry3,
        to: &Isometry3,
        speed_m_s: f64,
        profile: Profile,
        config: &PrimitiveConfig,
    ) -> Result<Self> {
        config.validate()?;
        Ok(Self {
            kind,
            waypoints: linear_path(from, to, config.step_m, config.step_rad),
            speed_m_s,
            profile,
            release_at_end: false,
        })
    }

    /// The same primitive at another tool speed, m/s.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] for a speed that is not finite and > 0.
    pub fn at_speed(mut self, speed_m_s: f64) -> Result<Self> {
        if !(speed_m_s.is_finite() && speed_m_s > 0.0) {
            return Err(Error::InvalidConfig {
                field: "speed_m_s",
                value: speed_m_s,
                reason: "must be finite and > 0",
            });
        }
        self.speed_m_s = speed_m_s;
        Ok(self)
    }

    /// Hold at `at`.
    pub fn stop(at: &Isometry3) -> Self {
        Self {
            kind: PrimitiveKind::Stop,
            waypoints: vec![*at],
            speed_m_s: 0.0,
            profile: Profile::Smooth,
            release_at_end: false,
        }
    }

    /// Back along `traversed` (tool poses in the order they were visited, world frame) from its
    /// last pose, for `config.retreat_m` of translation or to its first pose, whichever comes
    /// first; the last waypoint is interpolated to end exactly at that distance.
    ///
    /// # Errors
    /// [`Error::EmptyPath`] when `traversed` is empty; [`Error::InvalidConfig`] for a bad config.
    pub fn retreat(traversed: &[Isometry3], config: &PrimitiveConfig) -> Result<Self> {
        config.validate()?;
        let Some(last) = traversed.last() else {
            return Err(Error::EmptyPath { what: "a retreat" });
        };
        let mut waypoints = vec![*last];
        let mut left = config.retreat_m;
        for w in traversed.windows(2).rev() {
            if left <= 0.0 {
                break;
            }
            let (earlier, later) = (&w[0], &w[1]);
            let seg = (later.translation.vector - earlier.translation.vector).norm();
            if seg <= left {
                waypoints.push(*earlier);
                left -= seg;
            } else {
                waypoints.push(later.lerp_slerp(earlier, left / seg));
                left = 0.0;
            }
        }
        Ok(Self {
            kind: PrimitiveKind::Retreat,
            waypoints,
            speed_m_s: config.retreat_speed_m_s,
            profile: Profile::Smooth,
            release_at_end: false,
        })
    }

    /// The pose placing starts from: `config.hover_m` above the placed tool pose (world +z).
    pub fn pre_place_pose(
        world_from_tool_placed: &Isometry3,
        config: &PrimitiveConfig,
    ) -> Isometry3 {
        Isometry3::translation(0.0, 0.0, config.hover_m) * world_from_tool_placed
    }

    /// Descend from [`MotionPrimitive::pre_place_pose`] onto the placed tool pose, then release.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] for a bad config.
    pub fn place(world_from_tool_placed: &Isometry3, config: &PrimitiveConfig) -> Result<Self> {
        let from = Self::pre_place_pose(world_from_tool_placed, config);
        Self::place_from(&from, world_from_tool_placed, config)
    }

    /// Descend from `from` (where the arm hovers) onto the placed tool pose, then release.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] for a bad config.
    pub fn place_from(
        from: &Isometry3,
        world_from_tool_placed: &Isometry3,
        config: &PrimitiveConfig,
    ) -> Result<Self> {
        Self::guarded_release(
            PrimitiveKind::Place,
            from,
            world_from_tool_placed,
            config.place_speed_m_s,
            config,
        )
    }

    /// A constant-speed move from `from` to `to` that releases at its end (place, insert).
    fn guarded_release(
        kind: PrimitiveKind,
        from: &Isometry3,
        to: &Isometry3,
        speed_m_s: f64,
        config: &PrimitiveConfig,
    ) -> Result<Self> {
        let mut p = Self::line(
            kind,
            from,
            to,
            speed_m_s,
            Profile::Cruise {
                ramp_secs: config.ramp_secs,
            },
            config,
        )?;
        p.release_at_end = true;
        Ok(p)
    }

    /// The pose inserting starts from: `config.insert_standoff_m` back along the insertion axis
    /// (target frame) from the inserted tool pose.
    pub fn pre_insert_pose(
        world_from_tool_inserted: &Isometry3,
        config: &PrimitiveConfig,
    ) -> Isometry3 {
        let back = -config.insert_axis() * config.insert_standoff_m;
        world_from_tool_inserted * Isometry3::translation(back.x, back.y, back.z)
    }

    /// Push from [`MotionPrimitive::pre_insert_pose`] to the inserted tool pose, then release.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] for a bad config.
    pub fn insert(world_from_tool_inserted: &Isometry3, config: &PrimitiveConfig) -> Result<Self> {
        let from = Self::pre_insert_pose(world_from_tool_inserted, config);
        Self::insert_from(&from, world_from_tool_inserted, config)
    }

    /// Push from `from` (the arm's pre-insertion pose) to the inserted tool pose, then release.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] for a bad config.
    pub fn insert_from(
        from: &Isometry3,
        world_from_tool_inserted: &Isometry3,
        config: &PrimitiveConfig,
    ) -> Result<Self> {
        Self::guarded_release(
            PrimitiveKind::Insert,
            from,
            world_from_tool_inserted,
            config.insert_speed_m_s,
            config,
        )
    }

    /// The primitive timed as a tool path that starts at `start` (where the arm is commanded
    /// now; usually the first waypoint) and goes through the waypoints' corners
    /// ([`corners`]) with the primitive's profile and speed. A stop is a path that stays at
    /// `start`.
    pub fn path_from(&self, start: &Isometry3) -> CartesianPath {
        let mut path = CartesianPath::new(*start);
        if self.kind == PrimitiveKind::Stop || self.speed_m_s <= 0.0 {
            return path;
        }
        let mut at = *start;
        for corner in corners(&self.waypoints) {
            match self.profile {
                Profile::Smooth => {
                    let d = (corner.translation.vector - at.translation.vector).norm()
                        + 0.05 * at.rotation.angle_to(&corner.rotation);
                    let secs = (1.875 * d / self.speed_m_s).max(0.4);
                    path.move_to(corner, secs, TimeScaling::MinJerk);
                }
                Profile::Cruise { ramp_secs } => {
                    path.move_at_speed(corner, self.speed_m_s, ramp_secs);
                }
            }
            at = corner;
        }
        path
    }

    /// Length of the path (translation), m.
    pub fn path_length_m(&self) -> f64 {
        self.waypoints
            .windows(2)
            .map(|w| (w[1].translation.vector - w[0].translation.vector).norm())
            .sum()
    }

    /// Time the path takes at the primitive's speed, s (0 for a stop).
    pub fn duration_secs(&self) -> f64 {
        if self.speed_m_s > 0.0 {
            self.path_length_m() / self.speed_m_s
        } else {
            0.0
        }
    }

    /// Joint targets for every waypoint, each solved by `ik` warm-started from the previous
    /// one's solution (starting at `q0_rad`) with the full pose as the target; `reached` when
    /// every solve is within the solver's tolerances.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] when `q0_rad` is not one value per joint of `ik`'s chain.
    pub fn joint_targets(&self, ik: &IkSolver, q0_rad: &[f64]) -> Result<JointPath> {
        let n = ik.chain().dof();
        if q0_rad.len() != n {
            return Err(Error::DimensionMismatch {
                what: "q0_rad",
                expected: n,
                got: q0_rad.len(),
            });
        }
        let c = ik.config();
        let mut q = q0_rad.to_vec();
        let mut out = Vec::with_capacity(self.waypoints.len());
        let mut reached = true;
        let mut max_err: f64 = 0.0;
        for w in &self.waypoints {
            let o = ik.solve(w, &q);
            reached &= o.within(c.tolerance_m, c.tolerance_rad);
            max_err = max_err.max(o.position_error_m);
            q = o.q_rad;
            out.push(q.clone());
        }
        Ok(JointPath {
            q_rad: out,
            reached,
            max_position_error_m: max_err,
        })
    }
}

/// The poses of `path` where its direction of translation changes, and its last pose (the
/// corners a path through `path` must visit).
pub fn corners(path: &[Isometry3]) -> Vec<Isometry3> {
    let mut out: Vec<Isometry3> = Vec::new();
    let mut dir: Option<Vector3> = None;
    for w in path.windows(2) {
        let d = w[1].translation.vector - w[0].translation.vector;
        let Some(u) = d.try_normalize(1e-9) else {
            continue;
        };
        if let Some(prev) = dir
            && prev.dot(&u) < 0.999
        {
            out.push(w[0]);
        }
        dir = Some(u);
    }
    if let Some(last) = path.last() {
        out.push(*last);
    }
    out
}

/// The tool poses swept by a sequence of primitives, in order, for asking the belief about them.
pub fn swept_poses(primitives: &[MotionPrimitive]) -> Vec<Isometry3> {
    primitives
        .iter()
        .flat_map(|p| p.waypoints.iter().copied())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_paths_respect_both_steps() {
        let a = Isometry3::identity();
        let b = Isometry3::new(Vector3::new(0.1, 0.0, 0.0), Vector3::new(0.0, 0.0, 1.0));
        let p = linear_path(&a, &b, 0.005, 0.05);
        assert_eq!(p.first(), Some(&a));
        assert_eq!(p.last(), Some(&b));
        assert_eq!(p.len(), 21);
        for w in p.windows(2) {
            assert!((w[1].translation.vector - w[0].translation.vector).norm() <= 0.005 + 1e-12);
            assert!(w[0].rotation.angle_to(&w[1].rotation) <= 0.05 + 1e-12);
        }
    }

    #[test]
    fn retreat_walks_back_the_traversed_path_by_the_distance() {
        let cfg = PrimitiveConfig {
            retreat_m: 0.08,
            ..PrimitiveConfig::default()
        };
        // An L-shaped path: 10 cm along x, then 5 cm down.
        let traversed = [
            Isometry3::translation(0.0, 0.0, 0.2),
            Isometry3::translation(0.1, 0.0, 0.2),
            Isometry3::translation(0.1, 0.0, 0.15),
        ];
        let r = MotionPrimitive::retreat(&traversed, &cfg).unwrap();
        assert_eq!(r.kind, PrimitiveKind::Retreat);
        assert_eq!(r.waypoints[0], traversed[2]);
        assert_eq!(r.waypoints[1], traversed[1]);
        let end = r.waypoints.last().unwrap().translation.vector;
        assert!((end - Vector3::new(0.07, 0.0, 0.2)).norm() < 1e-12, "{end}");
        assert!((r.path_length_m() - 0.08).abs() < 1e-12);
        // A short path ends at its start.
        let short = MotionPrimitive::retreat(&traversed[1..], &cfg).unwrap();
        assert_eq!(short.waypoints.last(), Some(&traversed[1]));
        assert!(MotionPrimitive::retreat(&[], &cfg).is_err());
    }

    #[test]
    fn place_descends_and_insert_pushes_along_the_axis() {
        let cfg = PrimitiveConfig::default();
        let spot = Isometry3::new(Vector3::new(0.3, 0.1, 0.05), Vector3::new(0.0, 3.0, 0.0));
        let p = MotionPrimitive::place(&spot, &cfg).unwrap();
        assert!(p.release_at_end);
        let first = p.waypoints[0].translation.vector;
        assert!((first - Vector3::new(0.3, 0.1, 0.11)).norm() < 1e-12);
        assert_eq!(p.waypoints.last(), Some(&spot));
        assert!((p.duration_secs() - 0.06 / 0.03).abs() < 1e-9);

        let slot = Isometry3::new(Vector3::new(0.4, 0.0, 0.2), Vector3::new(0.3, 0.0, 0.0));
        let i = MotionPrimitive::insert(&slot, &cfg).unwrap();
        let start = i.waypoints[0].translation.vector;
        // Insertion along the slot's −z: it starts 5 cm along the slot's +z.
        let up = slot.rotation * Vector3::z();
        assert!((start - (slot.translation.vector + up * 0.05)).norm() < 1e-12);
        assert_eq!(MotionPrimitive::stop(&slot).waypoints, vec![slot]);
    }

    #[test]
    fn grasp_composition_puts_the_object_at_the_target() {
        let tool_from_object =
            Isometry3::new(Vector3::new(0.0, 0.0, 0.05), Vector3::new(0.0, 0.2, 0.0));
        let world_from_object =
            Isometry3::new(Vector3::new(0.3, 0.0, 0.1), Vector3::new(0.0, 0.0, 0.4));
        let tool = tool_pose_for(&world_from_object, &tool_from_object);
        let back = tool * tool_from_object;
        assert!((back.translation.vector - world_from_object.translation.vector).norm() < 1e-12);
        assert!(back.rotation.angle_to(&world_from_object.rotation) < 1e-12);
    }
}
