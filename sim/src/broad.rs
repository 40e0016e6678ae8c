//! Broad contact-free motion: random waypoints over the reachable part of the work cell, varying
//! position, orientation, direction and speed, with stops and reversals.
//!
//! Each segment goes from the current waypoint to a new one drawn uniformly in the cell's box
//! (orientation: the push orientation turned by uniform yaw, pitch and roll within the cell's
//! bounds) or, with probability 0.2, back to the previous waypoint (a reversal). Its duration
//! follows a speed drawn log-uniformly from 3–15 cm/s (minimum jerk, so the peak is 1.9× that),
//! capped by 0.8 rad/s of rotation and at least 0.4 s. After a segment the arm stops for
//! 0.2–1.5 s with probability 0.35. A candidate segment is kept only if the inverse kinematics
//! follows it continuously (checked every 0.1 s from the previous solution, within 0.1 mm and
//! 1 mrad, no joint jumping more than 0.25 rad between checks) with every link's collision shape
//! and the end effector at least 2 cm above the table.

use copre_robot::Chain;
use copre_robot::math::{Isometry3, UnitQuaternion, Vector3};
use nalgebra::Translation3;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::realism::BroadEnvelope;
use crate::rng::{Stream, stream_rng};
use crate::sim_arm::lowest_link_z_m;
use crate::workcell::Workcell;
use crate::{EeShape, Error, Result};
use copre_motion::IkSolver;
use copre_motion::{CartesianPath, TimeScaling};

/// Smallest height of any link or the end effector above the table in broad motion, m.
pub const BROAD_CLEARANCE_M: f64 = 0.02;

fn draw_pose(cell: &Workcell, rng: &mut ChaCha8Rng) -> Isometry3 {
    let p: Vec<f64> = (0..3)
        .map(|i| rng.random_range(cell.broad_min_m[i]..=cell.broad_max_m[i]))
        .collect();
    let [yaw, pitch, roll] = cell.broad_max_tilt_rad.map(|m| rng.random_range(-m..=m));
    // Yaw and pitch about world axes, roll about the tool's own x.
    let r = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
        * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), pitch)
        * cell.push_rotation
        * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), roll);
    Isometry3::from_parts(Translation3::new(p[0], p[1], p[2]), r)
}

/// What a candidate segment is checked against.
struct Checker<'a> {
    solver: &'a IkSolver,
    chain: &'a Chain,
    ee: &'a EeShape,
    table_z_m: f64,
}

impl Checker<'_> {
    /// Follows `from → to` over `secs` with IK from `q`; returns the final solution if the
    /// segment is feasible (see the module docs).
    fn segment(&self, from: &Isometry3, to: &Isometry3, secs: f64, q: &[f64]) -> Option<Vec<f64>> {
        let mut path = CartesianPath::new(*from);
        path.move_to(*to, secs, TimeScaling::MinJerk);
        let n = (secs / 0.1).ceil().max(1.0) as usize;
        let mut q = q.to_vec();
        for k in 1..=n {
            let pose = path.pose_at(secs * k as f64 / n as f64);
            let s = self.solver.solve(&pose, &q);
            if !s.within(1e-4, 1e-3) {
                return None;
            }
            if s.q_rad.iter().zip(&q).any(|(a, b)| (a - b).abs() > 0.25) {
                return None;
            }
            let low_ee = self
                .ee
                .lowest_z_m(&(self.chain.tool_pose(&s.q_rad) * self.ee.tip_from_shape));
            let low_links = lowest_link_z_m(self.chain, &s.q_rad);
            if low_ee.min(low_links) < self.table_z_m + BROAD_CLEARANCE_M {
                return None;
            }
            q = s.q_rad;
        }
        Some(q)
    }
}

/// A broad contact-free path of `duration_secs` for `cell`, starting at `start` (a tip pose the
/// solver reaches from `q_start`), drawn from `motion_seed`'s [`Stream::Motion`] stream.
///
/// # Errors
/// [`Error::Motion`] (unreachable) if no feasible waypoint is found in 200 draws (a work cell whose box
/// the arm cannot reach).
pub fn broad_path(
    cell: &Workcell,
    solver: &IkSolver,
    start: &Isometry3,
    q_start: &[f64],
    duration_secs: f64,
    motion_seed: u64,
    envelope: &BroadEnvelope,
) -> Result<CartesianPath> {
    let mut rng = stream_rng(motion_seed, Stream::Motion);
    let ee = EeShape::of(cell.robot);
    let chain = solver.chain().clone();
    let checker = Checker {
        solver,
        chain: &chain,
        ee: &ee,
        table_z_m: cell.table_top_z_m(),
    };
    let mut path = CartesianPath::new(*start);
    path.hold(0.5);
    let mut current = *start;
    let mut previous = *start;
    let mut q = q_start.to_vec();
    while path.duration_secs() < duration_secs {
        let mut accepted = None;
        for attempt in 0..200 {
            let target = if attempt == 0 && rng.random_bool(0.2) {
                previous
            } else {
                draw_pose(cell, &mut rng)
            };
            let dist = (target.translation.vector - current.translation.vector).norm();
            let angle = (target.rotation * current.rotation.inverse()).angle();
            let speed =
                (rng.random_range(envelope.min_speed_m_s.ln()..=envelope.max_speed_m_s.ln())).exp();
            let secs = (dist / speed)
                .max(angle / envelope.max_rotation_rad_s)
                .max(0.4);
            if let Some(q_end) = checker.segment(&current, &target, secs, &q) {
                accepted = Some((target, secs, q_end));
                break;
            }
        }
        let Some((target, secs, q_end)) = accepted else {
            return Err(Error::Motion(copre_motion::Error::Unreachable {
                what: format!(
                    "a broad-motion waypoint of the {} work cell",
                    cell.robot.name()
                ),
                position_error_m: f64::NAN,
                orientation_error_rad: f64::NAN,
            }));
        };
        path.move_to(target, secs, TimeScaling::MinJerk);
        if rng.random_bool(0.35) {
            path.hold(rng.random_range(0.2..=1.5));
        }
        previous = current;
        current = target;
        q = q_end;
    }
    Ok(path)
}
