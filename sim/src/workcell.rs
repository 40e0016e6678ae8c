//! Where each robot works: its table, where the stacks stand, how the end effector is held while
//! pushing, the pushing task's path, and the region broad motions roam.
//!
//! The world frame is the arm's base frame (`base_link` of the ARX, `torso_link` of the G1).
//! - ARX L5: mounted on the table, whose top is at z = 0. The stacks stand at the arm's left,
//!   centred at y = 0.25 m, their −x face at x = −0.02 m, and are pushed along +x, across the
//!   arm's reach: joint 1 takes most of the push. (Pushed radially, the shoulder and elbow
//!   compliance under the SDK's default gains couples the push into the vertical: the fingertips
//!   would dip 1.5 mm per newton, into the table for the heavier stacks.) The closed fingers point
//!   straight down, their 30 mm thickness along the push; the gripper housing begins 60 mm above
//!   the fingertips, level with the top of the 1610 g stack (63.9 mm), and is not part of the
//!   contact shape.
//! - G1: the table top is level with the torso link's origin (z = 0, about 0.78 m above the floor
//!   when the G1 stands), its near edge 0.12 m in front of the torso. The stacks' −x face is at
//!   x = 0.285, y = −0.20 (in front of the right shoulder). The hand points forward, thumb up.
//!
//! # The pushing task
//! Hover 6 cm above the table 3 cm behind the approach point (0.5 s), descend in 1.5 s to the
//! approach point with the end effector 5 mm above the table and its leading face 15 mm behind
//! the stack, wait 0.3 s, then push along +x at the trial's speed (0.15 s ramps) until the
//! leading face is commanded 70 mm past the stack's initial face (the stack slides 60–70 mm: the
//! arm yields under the push), stop for 0.5 s, back off 3 cm rising 1 cm (0.8 s), lift to the
//! hover height (1.0 s), wait 0.4 s. The same path without the stack is the task-matched
//! contact-free run.

use copre_robot::math::{Isometry3, UnitQuaternion, Vector3};
use nalgebra::{Matrix3, Rotation3, Translation3};

use crate::controller::G1Controller;
use crate::sdk::ArxSdkConfig;
use crate::{BOOK_FOOTPRINT_M, BookStack, EeShape, RobotKind, SceneConfig};
use copre_motion::{CartesianPath, TimeScaling};

/// The pushing speeds of the paper, m/s.
pub const PUSH_SPEEDS_M_S: [f64; 3] = [0.02, 0.04, 0.06];

/// A robot's work cell.
#[derive(Clone, Debug, PartialEq)]
pub struct Workcell {
    /// Which robot.
    pub robot: RobotKind,
    /// Centre of the table top, world, m (the top is at its z).
    pub table_top_m: [f64; 3],
    /// Half extents of the table slab, m.
    pub table_half_extents_m: [f64; 3],
    /// Orientation of the tip frame while pushing.
    pub push_rotation: UnitQuaternion,
    /// Height of the end effector's lowest point above the table while pushing, m.
    pub push_clearance_m: f64,
    /// Height of the end effector's lowest point above the table when hovering, m.
    pub hover_clearance_m: f64,
    /// x of the stacks' −x face (the face pushed), m.
    pub stack_face_x_m: f64,
    /// y of the stacks' centre and of the push line, m.
    pub stack_y_m: f64,
    /// Gap between the end effector's leading face and the stack before the push, m.
    pub approach_gap_m: f64,
    /// How far the stack is pushed, m.
    pub push_distance_m: f64,
    /// How far the end effector backs off after the push, m.
    pub retreat_m: f64,
    /// Ramp time of the push, s.
    pub push_ramp_secs: f64,
    /// Broad motions: lower corner of the tip's region, m.
    pub broad_min_m: [f64; 3],
    /// Broad motions: upper corner of the tip's region, m.
    pub broad_max_m: [f64; 3],
    /// Broad motions: largest yaw, pitch and roll away from the push orientation, rad.
    pub broad_max_tilt_rad: [f64; 3],
    /// Position gains the user loop sends (ARX: the SDK's defaults; G1: the deploy gains).
    pub kp: Vec<f64>,
    /// Velocity gains the user loop sends.
    pub kd: Vec<f64>,
    /// How far ahead of the current time the user loop commands the path, s.
    pub command_lead_secs: f64,
    /// Seeds for the first inverse-kinematics solve (the arm's working posture).
    pub ik_seeds: Vec<Vec<f64>>,
    /// Where the link-contact trials' box stands (`None`: the robot has none).
    pub link_obstacle: Option<LinkObstacle>,
}

/// The box of the link-contact trials: it stands beside the push line, clear of the hand, where
/// a link other than the end effector sweeps into it during the push.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkObstacle {
    /// The moving body (chain link index) whose leading face defines t_ref.
    pub body: usize,
    /// x of the box's −x face, m.
    pub face_x_m: f64,
    /// y of the box's centre, m.
    pub centre_y_m: f64,
    /// The box's height, m.
    pub height_m: f64,
    /// The box's footprint along x and y, m.
    pub footprint_m: [f64; 2],
    /// Height of the fixed pedestal the box stands on, above the table, m (0: on the table).
    /// The pedestal's top carries the table's friction, so the box slides on it as on the table.
    pub raised_m: f64,
}

impl LinkObstacle {
    /// The pedestal's centre and half extents (`None` when the box stands on the table): 5 mm
    /// wider than the box on either side, from 1 cm behind its face to 15 cm beyond its back
    /// (room for the push).
    pub fn pedestal(&self, table_top_z_m: f64) -> Option<([f64; 3], [f64; 3])> {
        if self.raised_m <= 0.0 {
            return None;
        }
        let (x0, x1) = (
            self.face_x_m - 0.01,
            self.face_x_m + self.footprint_m[0] + 0.15,
        );
        let half_y = self.footprint_m[1] / 2.0 + 0.005;
        Some((
            [
                (x0 + x1) / 2.0,
                self.centre_y_m,
                table_top_z_m + self.raised_m / 2.0,
            ],
            [(x1 - x0) / 2.0, half_y, self.raised_m / 2.0],
        ))
    }
}

fn from_columns(x: Vector3, y: Vector3, z: Vector3) -> UnitQuaternion {
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(Matrix3::from_columns(
        &[x, y, z],
    )))
}

impl Workcell {
    /// The work cell of `robot` (see the module docs).
    pub fn of(robot: RobotKind) -> Self {
        match robot {
            RobotKind::Arx => {
                // Fingers straight down (tip x = world −z), their 30 mm thickness along the push.
                let x = -Vector3::z();
                let z = Vector3::x();
                Self {
                    robot,
                    table_top_m: [0.2, 0.0, 0.0],
                    table_half_extents_m: [0.5, 0.5, 0.02],
                    push_rotation: from_columns(x, z.cross(&x), z),
                    push_clearance_m: 0.005,
                    hover_clearance_m: 0.06,
                    stack_face_x_m: -0.02,
                    stack_y_m: 0.25,
                    approach_gap_m: 0.015,
                    push_distance_m: 0.07,
                    retreat_m: 0.03,
                    push_ramp_secs: 0.15,
                    broad_min_m: [-0.05, -0.10, 0.035],
                    broad_max_m: [0.32, 0.30, 0.22],
                    broad_max_tilt_rad: [0.6, 0.35, 0.5],
                    kp: ArxSdkConfig::l5().default_kp,
                    kd: ArxSdkConfig::l5().default_kd,
                    command_lead_secs: 0.032,
                    ik_seeds: vec![
                        vec![1.57, 1.57, 0.91, -0.91, 0.0, 1.57],
                        vec![1.37, 1.59, 0.93, -0.91, 0.0, 1.37],
                        vec![0.0, 1.2, 0.6, -0.7, 0.0, 0.0],
                        vec![0.0, 1.5, 1.0, -0.9, 0.0, 0.0],
                    ],
                    // The forearm (link3) runs 25–40 cm above the table from the elbow (y ≈
                    // 6 cm) down to the wrist (y ≈ 25 cm) and sweeps 3–7 cm along +x during the
                    // push where the box stands. A box 10 cm wide on a 25 cm pedestal between
                    // the elbow's housing (y < 8.5 cm) and the hand (y > 20.5 cm), its face
                    // 1.5–3.3 cm ahead of the forearm's at the start, is met by the forearm
                    // alone, about half way through the push.
                    link_obstacle: Some(LinkObstacle {
                        body: 2,
                        face_x_m: 0.015,
                        centre_y_m: 0.145,
                        height_m: 0.14,
                        footprint_m: [BOOK_FOOTPRINT_M[0], 0.10],
                        raised_m: 0.25,
                    }),
                }
            }
            RobotKind::G1 => Self {
                robot,
                table_top_m: [0.72, 0.0, 0.0],
                table_half_extents_m: [0.6, 0.6, 0.02],
                push_rotation: UnitQuaternion::identity(),
                push_clearance_m: 0.005,
                hover_clearance_m: 0.06,
                stack_face_x_m: 0.285,
                stack_y_m: -0.20,
                approach_gap_m: 0.015,
                push_distance_m: 0.07,
                retreat_m: 0.03,
                push_ramp_secs: 0.15,
                broad_min_m: [0.12, -0.30, 0.05],
                broad_max_m: [0.26, -0.12, 0.18],
                broad_max_tilt_rad: [0.4, 0.3, 0.4],
                kp: G1Controller::DEPLOY_GAINS.0.to_vec(),
                kd: G1Controller::DEPLOY_GAINS.1.to_vec(),
                command_lead_secs: 0.010,
                ik_seeds: vec![
                    vec![0.1, -0.84, 0.71, -0.04, 0.63, -0.56, -0.55],
                    vec![0.2, 0.1, -0.3, 0.18, -0.03, -0.39, 0.38],
                ],
                // The forearm (elbow and wrist-roll links) sweeps 7–8 cm along +x during the
                // push, 5–10 cm to the right of the hand: a 14 cm tall box there, its face on
                // the table's near edge, is met by the wrist-roll link first, the elbow after.
                link_obstacle: Some(LinkObstacle {
                    body: 4,
                    face_x_m: 0.13,
                    centre_y_m: -0.32,
                    height_m: 0.14,
                    footprint_m: BOOK_FOOTPRINT_M,
                    raised_m: 0.0,
                }),
            },
        }
    }

    /// The scene settings with this cell's table.
    pub fn scene_config(&self, base: &SceneConfig) -> SceneConfig {
        SceneConfig {
            table_top_m: self.table_top_m,
            table_half_extents_m: self.table_half_extents_m,
            ..base.clone()
        }
    }

    /// Height of the table top, m.
    pub fn table_top_z_m(&self) -> f64 {
        self.table_top_m[2]
    }

    /// The tip pose (push orientation, on the push line) whose end-effector shape has its leading
    /// face (furthest +x point) at `lead_x_m` and its lowest point `clearance_m` above the table.
    pub fn tip_for(&self, lead_x_m: f64, clearance_m: f64) -> Isometry3 {
        let ee = EeShape::of(self.robot);
        let at_origin = Isometry3::from_parts(Translation3::identity(), self.push_rotation);
        let shape = at_origin * ee.tip_from_shape;
        let lead = ee.support_m(&shape, &Vector3::x());
        let low = ee.lowest_z_m(&shape);
        let shape_y = shape.translation.y;
        Isometry3::from_parts(
            Translation3::new(
                lead_x_m - lead,
                self.stack_y_m - shape_y,
                self.table_top_z_m() + clearance_m - low,
            ),
            self.push_rotation,
        )
    }

    /// The pushing task's path at `speed_m_s` (see the module docs), with marks `push_start`
    /// (the push segment begins) and `push_end` (the end effector stops).
    pub fn push_path(&self, speed_m_s: f64) -> CartesianPath {
        let approach = self.stack_face_x_m - self.approach_gap_m;
        let end = self.stack_face_x_m + self.push_distance_m;
        let hover = self.tip_for(approach - 0.03, self.hover_clearance_m);
        let mut path = CartesianPath::new(hover);
        path.hold(0.5)
            .move_to(
                self.tip_for(approach, self.push_clearance_m),
                1.5,
                TimeScaling::MinJerk,
            )
            .hold(0.3)
            .mark("push_start")
            .move_at_speed(
                self.tip_for(end, self.push_clearance_m),
                speed_m_s,
                self.push_ramp_secs,
            )
            .mark("push_end")
            .hold(0.5)
            .move_to(
                self.tip_for(end - self.retreat_m, self.push_clearance_m + 0.01),
                0.8,
                TimeScaling::MinJerk,
            )
            .move_to(
                self.tip_for(end - self.retreat_m, self.hover_clearance_m),
                1.0,
                TimeScaling::MinJerk,
            )
            .hold(0.4);
        path
    }

    /// Where the link-contact trials' `object` (a box of [`crate::paper_boxes`]) stands: its −x
    /// face and centre at [`Workcell::link_obstacle`]'s, resting on the table (`None`: the
    /// robot has no link-contact trial).
    pub fn link_obstacle_pose(&self, object: &BookStack) -> Option<Isometry3> {
        let o = self.link_obstacle.as_ref()?;
        Some(object.resting_pose(
            self.table_top_z_m() + o.raised_m,
            [o.face_x_m + object.footprint_m[0] / 2.0, o.centre_y_m],
        ))
    }

    /// Where `stack` stands at the start of a contact trial: its −x face at
    /// [`Workcell::stack_face_x_m`], centred on the push line, resting on the table.
    pub fn stack_pose(&self, stack: &BookStack) -> Isometry3 {
        stack.resting_pose(
            self.table_top_z_m(),
            [
                self.stack_face_x_m + stack.footprint_m[0] / 2.0,
                self.stack_y_m,
            ],
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tip_pose_puts_the_shape_where_asked() {
        for robot in [RobotKind::Arx, RobotKind::G1] {
            let cell = Workcell::of(robot);
            let ee = EeShape::of(robot);
            let tip = cell.tip_for(0.25, 0.004);
            let shape = tip * ee.tip_from_shape;
            assert!((ee.support_m(&shape, &Vector3::x()) - 0.25).abs() < 1e-12);
            assert!((ee.lowest_z_m(&shape) - cell.table_top_z_m() - 0.004).abs() < 1e-12);
            let path = cell.push_path(0.04);
            let t0 = path.mark_secs("push_start").unwrap();
            let t1 = path.mark_secs("push_end").unwrap();
            // 85 mm at 4 cm/s plus one ramp.
            assert!(
                (t1 - t0 - (0.085 / 0.04 + 0.15)).abs() < 1e-9,
                "{}",
                t1 - t0
            );
        }
    }
}
