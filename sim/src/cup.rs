//! The cup scene of the placement demo: a light cup standing on the ARX's table near the spot
//! where the arm wants to put down a block it carries, at a position the robot does not know.
//!
//! The cup is a dynamic rapier body (a solid cylinder of the cup's outer size and mass, with a
//! rubbery base), so whether it slides, rocks or tips over when the carried block pushes it is
//! decided by the engine: with its centre of mass at half height it tips, rather than slides,
//! when pushed above `r/μ` (about 5 cm up for the defaults). The block is held in the closed
//! gripper as part of the kinematic end effector ([`crate::ArmWorld::set_grasp`]), so its
//! contact force acts on the plant as a fingertip contact does.
//!
//! Frames: world = the ARX base frame; the table top is at z = 0 ([`crate::workcell`]). The
//! arm approaches the placement spot along +x with the fingers pointing down (the work cell's
//! pushing orientation), the block's bottom [`CupScene::transport_clearance_m`] above the table,
//! then lowers it onto the spot.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use parry3d::shape::SharedShape;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d::prelude::CoefficientCombineRule;

use crate::BoxObject;
use crate::scene::to_pose;

/// The cup, the block and where things are.
#[derive(Clone, Debug, PartialEq)]
pub struct CupScene {
    /// Outer radius of the cup, m.
    pub cup_radius_m: f64,
    /// Height of the cup, m.
    pub cup_height_m: f64,
    /// Mass of the cup, kg.
    pub cup_mass_kg: f64,
    /// Friction coefficient of the cup's base and wall (with the table's 1.0 by `Multiply`).
    pub cup_friction: f64,
    /// Half extents of the carried block, m.
    pub block_half_extents_m: [f64; 3],
    /// Mass of the block, kg (placed on the table after release).
    pub block_mass_kg: f64,
    /// Where the block's centre is held, in the arm's tip frame (`eef_link`: x along the
    /// fingers, pointing down while placing), m.
    pub tip_from_block: Isometry3<f64>,
    /// The nominal placement spot: the block's centre on the table, world x, y, m.
    pub goal_xy_m: [f64; 2],
    /// Where the cup's centre stands, world x, y, m.
    pub cup_xy_m: [f64; 2],
    /// Height of the block's bottom above the table while approaching, m.
    pub transport_clearance_m: f64,
    /// Height of the block's bottom above the table where it is released, m.
    pub release_clearance_m: f64,
}

impl CupScene {
    /// The default scene: a 300 g cup 10 cm tall, 7 cm across (a small ceramic mug), μ 0.8
    /// with the table; a 4 cm wooden block of 40 g hanging just below the closed fingertips, carried with its
    /// bottom 55 mm above the table (so a push meets the cup above r/μ and tips it); the spot at
    /// (0.20, 0.25) m and the cup's centre 2 cm past it along the approach (the block at the
    /// spot would overlap the cup by 3.5 cm).
    pub fn new() -> Self {
        Self {
            cup_radius_m: 0.035,
            cup_height_m: 0.10,
            cup_mass_kg: 0.45,
            cup_friction: 0.8,
            block_half_extents_m: [0.02, 0.02, 0.02],
            block_mass_kg: 0.04,
            // The block hangs just below the closed fingertips (tip x = +0.005, the fingers
            // pointing down along the tip's x): its centre 21 mm further along the fingers, so
            // 1 mm clear of the finger shape and free of it when released; block z up (−tip x),
            // block x along the approach (tip z).
            tip_from_block: Isometry3::from_parts(
                Translation3::new(0.026, 0.0, 0.0),
                UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(
                    nalgebra::Matrix3::from_columns(&[Vector3::z(), Vector3::y(), -Vector3::x()]),
                )),
            ),
            goal_xy_m: [0.08, 0.25],
            cup_xy_m: [0.10, 0.25],
            transport_clearance_m: 0.055,
            release_clearance_m: 0.002,
        }
    }

    /// A randomised scene from `seed`: the cup's centre at the spot + (U(−0.03, 0.03),
    /// U(−0.03, 0.03)) m along and across the approach, so it always blocks the spot (the
    /// block's 2 cm half width and the cup's 3.5 cm radius need 5.5 cm of clearance), squarely in
    /// some scenes and with a glancing contact in others.
    pub fn randomized(seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x00c0_ffee_0000_0001);
        let mut s = Self::new();
        s.cup_xy_m = [
            s.goal_xy_m[0] + rng.random_range(-0.03..=0.03),
            s.goal_xy_m[1] + rng.random_range(-0.03..=0.03),
        ];
        s
    }

    /// The cup as an object description (its bounding box, mass and friction).
    pub fn cup_object(&self) -> BoxObject {
        BoxObject {
            name: "cup".into(),
            half_extents_m: [
                self.cup_radius_m,
                self.cup_radius_m,
                0.5 * self.cup_height_m,
            ],
            mass_kg: self.cup_mass_kg,
            friction: self.cup_friction,
            friction_rule: CoefficientCombineRule::Multiply,
        }
    }

    /// The cup's collision shape: an upright cylinder (object frame z up, centred).
    pub fn cup_shape(&self) -> SharedShape {
        // parry's cylinders lie along y; turn y onto z.
        let upright = Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2),
        );
        SharedShape::compound(vec![(
            to_pose(&upright),
            SharedShape::cylinder((0.5 * self.cup_height_m) as f32, self.cup_radius_m as f32),
        )])
    }

    /// Where the cup stands at the start: upright on the table (top at `table_top_z_m`).
    pub fn cup_pose(&self, table_top_z_m: f64) -> Isometry3<f64> {
        Isometry3::translation(
            self.cup_xy_m[0],
            self.cup_xy_m[1],
            table_top_z_m + 0.5 * self.cup_height_m,
        )
    }

    /// The block as an object description (after release it is a dynamic box on the table).
    pub fn block_object(&self) -> BoxObject {
        BoxObject {
            name: "block".into(),
            half_extents_m: self.block_half_extents_m,
            mass_kg: self.block_mass_kg,
            friction: 0.5,
            friction_rule: CoefficientCombineRule::Multiply,
        }
    }

    /// The block's collision shape (a box, block frame centred).
    pub fn block_shape(&self) -> SharedShape {
        let [hx, hy, hz] = self.block_half_extents_m;
        SharedShape::cuboid(hx as f32, hy as f32, hz as f32)
    }

    /// The tip pose (orientation `rotation`, fingers down) that puts the held block's centre
    /// at `block_center_m` (world).
    pub fn tip_for_block(
        &self,
        rotation: &UnitQuaternion<f64>,
        block_center_m: &Vector3<f64>,
    ) -> Isometry3<f64> {
        let world_from_tip_rot = Isometry3::from_parts(Translation3::identity(), *rotation);
        let offset = (world_from_tip_rot * self.tip_from_block)
            .translation
            .vector;
        Isometry3::from_parts((block_center_m - offset).into(), *rotation)
    }

    /// The block centre's height above the table for a block bottom `clearance_m` above it,
    /// when the block is held upright (its z half extent vertical), m.
    pub fn block_center_z_m(&self, table_top_z_m: f64, clearance_m: f64) -> f64 {
        table_top_z_m + clearance_m + self.block_half_extents_m[2]
    }
}

impl Default for CupScene {
    fn default() -> Self {
        Self::new()
    }
}

/// How far an object's z axis leans from the world's z, rad (0 upright, π/2 lying on its side).
pub fn tilt_rad(world_from_object: &Isometry3<f64>) -> f64 {
    let z = world_from_object.rotation * Vector3::z();
    z.z.clamp(-1.0, 1.0).acos()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Scene, SceneConfig};

    fn scene_with_cup(cup: &CupScene) -> (Scene, crate::ObjectId) {
        let mut scene = Scene::new(&SceneConfig::default()).unwrap();
        let id = scene
            .add_object_with_shape(&cup.cup_object(), cup.cup_shape(), &cup.cup_pose(0.0))
            .unwrap();
        (scene, id)
    }

    #[test]
    fn the_cup_stands_still_on_the_table() {
        let cup = CupScene::new();
        let (mut scene, id) = scene_with_cup(&cup);
        for _ in 0..500 {
            scene.step();
        }
        let pose = scene.world_from_object(id).unwrap();
        assert!(tilt_rad(&pose) < 1e-3, "{}", tilt_rad(&pose));
        assert!(
            (pose.translation.z - 0.05).abs() < 1e-3,
            "{}",
            pose.translation.z
        );
    }

    /// A plate pushing the cup high up (7 cm) tips it over; pushing it low (1 cm) slides it.
    /// Both are the engine's doing: μ = 0.8 with the table, r = 3.5 cm, so tipping needs a push
    /// above r/μ ≈ 4.4 cm.
    #[test]
    fn a_high_push_tips_the_cup_and_a_low_push_slides_it() {
        let cup = CupScene::new();
        for (height, tips) in [(0.07, true), (0.012, false)] {
            let (mut scene, id) = scene_with_cup(&cup);
            let plate = SharedShape::cuboid(0.005, 0.03, 0.008);
            let x0 = cup.cup_xy_m[0] - cup.cup_radius_m - 0.01;
            let y = cup.cup_xy_m[1];
            scene
                .set_end_effector(plate, 0.1, &Isometry3::translation(x0, y, height))
                .unwrap();
            for k in 1..=3000 {
                let x = x0 + 0.03 * k as f64 * 0.001;
                scene
                    .set_ee_pose(&Isometry3::translation(x, y, height))
                    .unwrap();
                scene.step();
            }
            let pose = scene.world_from_object(id).unwrap();
            let tilt = tilt_rad(&pose).to_degrees();
            if tips {
                assert!(tilt > 45.0, "push at {height} m: tilt {tilt}°");
            } else {
                assert!(tilt < 10.0, "push at {height} m: tilt {tilt}°");
                assert!(pose.translation.x > cup.cup_xy_m[0] + 0.03, "{pose}");
            }
        }
    }

    #[test]
    fn the_tip_pose_puts_the_block_where_asked() {
        let cup = CupScene::new();
        let rot = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 0.3);
        let want = Vector3::new(0.2, 0.25, 0.04);
        let tip = cup.tip_for_block(&rot, &want);
        let got = (tip * cup.tip_from_block).translation.vector;
        assert!((got - want).norm() < 1e-12);
        let a = CupScene::randomized(3);
        assert_eq!(a, CupScene::randomized(3));
        assert_ne!(a.cup_xy_m, CupScene::randomized(4).cup_xy_m);
    }
}
