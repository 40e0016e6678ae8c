//! Integration tests of the simulator: the scene's physics against the paper's numbers.

use copre_sim::gauge::{GaugeConfig, measure};
use copre_sim::{EeShape, PAPER_SLIDING_RESISTANCE_N, RobotKind, Scene, SceneConfig, paper_stacks};
use nalgebra::Isometry3;

mod arm;
mod arx_driver;
mod determinism;
mod link_contact;
mod protocol;

/// A stack placed on the table stays put for 1 s: it moves < 0.1 mm horizontally, settles into
/// rapier's compliant contact by ~0.11 mm vertically within 0.5 s (static contact softness, 60 Hz),
/// and then stays still to within 1 µm.
#[test]
fn stacks_at_rest_stay_at_rest() {
    let scene_config = SceneConfig::default();
    for stack in paper_stacks(scene_config.gravity_m_s2, scene_config.table_friction).unwrap() {
        let mut scene = Scene::new(&scene_config).unwrap();
        let placed = stack.resting_pose(scene.table_top_z_m(), [0.1, -0.05]);
        let id = scene.add_object(&stack.object(), &placed).unwrap();
        let mut half_way = placed;
        for k in 1..=1000 {
            scene.step();
            if k == 500 {
                half_way = scene.world_from_object(id).unwrap();
            }
        }
        let now = scene.world_from_object(id).unwrap();
        let d = now.translation.vector - placed.translation.vector;
        assert!(
            d.xy().norm() < 1e-4,
            "{}: slid {:.3} mm in 1 s",
            stack.name,
            d.xy().norm() * 1e3
        );
        assert!(
            d.z.abs() < 2e-4,
            "{}: sank {:.3} mm",
            stack.name,
            -d.z * 1e3
        );
        let late = (now.translation.vector - half_way.translation.vector).norm();
        assert!(
            late < 1e-6,
            "{}: still moving ({:.2} µm in the last 0.5 s)",
            stack.name,
            late * 1e6
        );
        assert!(
            now.rotation.angle() < 1e-3,
            "{}: tilted {} rad",
            stack.name,
            now.rotation.angle()
        );
    }
}

#[test]
fn gauge_measures_every_stack_within_5_percent() {
    let config = GaugeConfig::default();
    let stacks = paper_stacks(config.scene.gravity_m_s2, config.scene.table_friction).unwrap();
    for robot in [RobotKind::Arx, RobotKind::G1] {
        for (stack, target) in stacks.iter().zip(PAPER_SLIDING_RESISTANCE_N) {
            let reading = measure(stack, &EeShape::of(robot), &config).unwrap();
            let peak_err = (reading.peak_force_n - target) / target;
            let steady_err = (reading.steady_force_n - target) / target;
            assert!(
                peak_err.abs() < 0.05,
                "{robot:?} {}: peak {:.3} N",
                stack.name,
                reading.peak_force_n
            );
            assert!(
                steady_err.abs() < 0.05,
                "{robot:?} {}: steady {:.3} N",
                stack.name,
                reading.steady_force_n
            );
            // Before the onset the engine's contact force and the gauge reading agree (the tip is
            // light and nearly still), so the gauge reads what the engine applies.
            let before = &reading.trace[reading.trace.len() / 4];
            assert!(
                (before.contact_force_n - before.force_n).abs() < 0.02 * target,
                "{robot:?} {}: contact {} vs gauge {}",
                stack.name,
                before.contact_force_n,
                before.force_n
            );
        }
    }
}

/// The end effector pushing a stack at a constant 4 cm/s feels the stack's sliding resistance:
/// the mean push over the second of two seconds is within 5 % of `μ·m·g` (measured −1 to −3 %:
/// the finger's small friction carries a little of the stack's weight, see `EeShape::friction`).
#[test]
fn steady_push_at_constant_speed_is_the_sliding_resistance() {
    let scene_config = SceneConfig::default();
    let stacks = paper_stacks(scene_config.gravity_m_s2, scene_config.table_friction).unwrap();
    for robot in [RobotKind::Arx, RobotKind::G1] {
        let ee = EeShape::of(robot);
        let outer = ee.outer_half_extents_m();
        for (stack, target) in stacks.iter().zip(PAPER_SLIDING_RESISTANCE_N) {
            let mut scene = Scene::new(&scene_config).unwrap();
            let id = scene
                .add_object(&stack.object(), &stack.resting_pose(0.0, [0.0, 0.0]))
                .unwrap();
            let x0 = -stack.footprint_m[0] / 2.0 - outer[0] - 0.003;
            let z = 0.002 + outer[2];
            scene
                .set_end_effector(
                    ee.shared_shape(),
                    ee.friction,
                    &Isometry3::translation(x0, 0.0, z),
                )
                .unwrap();
            let (v, dt) = (0.04, scene.dt_secs());
            let mut sum = 0.0;
            let mut n = 0;
            for k in 1..=2000 {
                // Ramp the speed up over 0.2 s, as an arm would.
                let t = k as f64 * dt;
                let x = if t < 0.2 {
                    x0 + v * t * t / 0.4
                } else {
                    x0 + v * (t - 0.1)
                };
                scene
                    .set_ee_pose(&Isometry3::translation(x, 0.0, z))
                    .unwrap();
                scene.step();
                if k > 1000 {
                    sum += -scene.ee_contact_wrench().unwrap().force_n.x;
                    n += 1;
                }
            }
            let push = sum / n as f64;
            assert!(
                (push - target).abs() < 0.05 * target,
                "{robot:?} {}: push {push:.3} N",
                stack.name
            );
            let vx = scene.object_linvel_m_s(id).unwrap().x;
            assert!(
                (vx - v).abs() < 1e-3,
                "{robot:?} {}: stack at {vx} m/s",
                stack.name
            );
        }
    }
}
