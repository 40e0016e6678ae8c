//! The bundled models against the derived tables of robots.md: gravity torques (§1.7(e), §2.2)
//! and zero-pose joint positions.

use crate::common::model;
use copre_robot::math::{Isometry3, Vector3};

fn assert_close(what: &str, got: &[f64], want: &[f64], tol: f64) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(
            (g - w).abs() <= tol,
            "{what}: entry {i} is {g:.6}, table says {w} (tolerance {tol})"
        );
    }
}

const ARX_CONFIGS: [[f64; 6]; 4] = [
    [0.0; 6],
    [0.0, 1.0, 1.0, 0.0, 0.0, 0.0],
    [0.0, 1.57, 1.57, 0.0, 0.0, 0.0],
    [0.0, 0.5, 1.5, -0.5, 0.0, 0.0],
];

/// robots.md §1.7(e), g = (0, 0, −9.807), N·m.
#[test]
fn arx_l5_gravity_torques_match_table_a() {
    let want = [
        [0.0, 1.091, 5.531, 1.331, 0.0, 0.0],
        [0.0, -1.953, 5.531, 1.331, 0.0, 0.0],
        [0.0, -5.526, 5.531, 1.331, 0.0, 0.0],
        [0.0, 3.445, 2.366, 1.055, 0.0, 0.0],
    ];
    let c = model("arx_l5.urdf");
    let g = Vector3::new(0.0, 0.0, -9.807);
    for (q, w) in ARX_CONFIGS.iter().zip(&want) {
        let tau = c.gravity_torques(q, &g);
        assert_close(&format!("arx_l5 q={q:?}"), tau.as_slice(), w, 1e-3);
    }
}

/// robots.md §1.7(e) row (b), ARX's official inertials.
#[test]
fn arx_l5_official_gravity_torques_match_table_b() {
    let want = [
        [0.0, 1.179, 5.654, 1.331, 0.0, 0.0],
        [0.0, -1.962, 5.654, 1.331, 0.0, 0.0],
        [0.0, -5.648, 5.654, 1.331, 0.0, 0.0],
        [0.0, 3.600, 2.396, 1.055, 0.0, 0.0],
    ];
    let c = model("arx_l5_official.urdf");
    let g = Vector3::new(0.0, 0.0, -9.807);
    for (q, w) in ARX_CONFIGS.iter().zip(&want) {
        let tau = c.gravity_torques(q, &g);
        assert_close(&format!("arx_l5_official q={q:?}"), tau.as_slice(), w, 1e-3);
    }
}

/// robots.md §2.2, in the order sp, sr, sy, el, wr, wp, wy. The derived numbers use
/// g = 9.807 m/s²: with 9.81 the entries at sp = −1.57 come out −4.5337 and −1.1716, which do
/// not round to the table's −4.532 and −1.171 (9.807 gives −4.5323 and −1.1712).
#[test]
fn g1_right_arm_gravity_torques_match_the_table() {
    let c = model("g1_right_arm.urdf");
    let g = Vector3::new(0.0, 0.0, -9.807);
    let cases: [([f64; 7], [f64; 7]); 3] = [
        ([0.0; 7], [-2.093, -0.194, 0.0, -1.881, 0.004, -0.401, 0.0]),
        (
            [0.0, 0.0, 0.0, 1.57, 0.0, 0.0, 0.0],
            [-0.150, -0.194, 0.0, 0.140, 0.0, 0.001, 0.0],
        ),
        (
            [-1.57, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            [-4.532, -1.171, -0.562, -0.280, 0.0, -0.032, -0.046],
        ),
    ];
    for (q, w) in &cases {
        let tau = c.gravity_torques(q, &g);
        assert_close(&format!("g1 q={q:?}"), tau.as_slice(), w, 1e-3);
    }
}

fn positions(poses: &[Isometry3], base: &Isometry3) -> Vec<Vector3> {
    poses
        .iter()
        .map(|p| (base * p).translation.vector)
        .collect()
}

/// robots.md §1.7(e): joint positions at q = 0 in the base frame, and the world axes.
#[test]
fn arx_l5_zero_pose() {
    for file in ["arx_l5.urdf", "arx_l5_official.urdf"] {
        let c = model(file);
        let q = [0.0; 6];
        let got = positions(&c.link_poses(&q), &Isometry3::identity());
        let want = [
            [0.0, 0.0, 0.0565],
            [0.02, 0.0, 0.1035],
            [-0.244, 0.0, 0.1035],
            [0.001, 0.0, 0.1635],
            [0.06875, 5e-5, 0.25],
            [0.0977, 5e-5, 0.1635],
        ];
        for (i, (g, w)) in got.iter().zip(&want).enumerate() {
            assert!(
                (g - Vector3::from(*w)).norm() < 1e-4,
                "{file} joint{}: {g:?} vs {w:?}",
                i + 1
            );
        }
        let eef = c.tool_pose(&q).translation.vector;
        assert!(
            (eef - Vector3::new(0.2527, 5e-5, 0.1635)).norm() < 1e-4,
            "{file} eef {eef:?}"
        );
        // World axes at zero: j1 +z, j2 +y, j3 −y, j4 −y, j5 −z, j6 +x (the two π flips).
        let axes = [
            [0., 0., 1.],
            [0., 1., 0.],
            [0., -1., 0.],
            [0., -1., 0.],
            [0., 0., -1.],
            [1., 0., 0.],
        ];
        let jac = c.jacobian(&q);
        for (i, a) in axes.iter().enumerate() {
            let z = jac.fixed_view::<3, 1>(3, i).into_owned();
            assert!(
                (z - Vector3::from(*a)).norm() < 1e-4,
                "{file} axis {i}: {z:?}"
            );
        }
    }
}

/// robots.md §2.2: positions in the pelvis frame with the waist at zero; torso_link sits at
/// (−0.0039635, 0, 0.044) from the pelvis.
#[test]
fn g1_right_arm_zero_pose_in_the_pelvis_frame() {
    let c = model("g1_right_arm.urdf");
    let pelvis_from_torso = Isometry3::translation(-0.0039635, 0.0, 0.044);
    let q = [0.0; 7];
    let got = positions(&c.link_poses(&q), &pelvis_from_torso);
    let want: [(usize, [f64; 3]); 6] = [
        (0, [-1e-5, -0.10021, 0.29178]),
        (1, [0.0, -0.14055, 0.28896]),
        (2, [0.0, -0.1468, 0.18576]),
        (3, [0.01577, -0.1468, 0.10524]),
        (4, [0.11577, -0.14867, 0.09524]),
        (6, [0.19977, -0.14865, 0.09523]),
    ];
    for (i, w) in want {
        assert!(
            (got[i] - Vector3::from(w)).norm() < 2e-5,
            "{}: {:?} vs {w:?}",
            c.joint_names()[i],
            got[i]
        );
    }
    assert!(
        (got[5].x - 0.15377).abs() < 2e-5,
        "wrist pitch x {}",
        got[5].x
    );
    let hand = (pelvis_from_torso * c.tool_pose(&q)).translation.vector;
    assert!(
        (hand - Vector3::new(0.24127, -0.15164, 0.09523)).norm() < 2e-5,
        "hand {hand:?}"
    );
    // Shoulder pitch axis tilted by the −0.27931 rad roll: (−0.0002, 0.9612, −0.2757).
    let z = c.jacobian(&q).fixed_view::<3, 1>(3, 0).into_owned();
    assert!(
        (z - Vector3::new(-0.0002, 0.9612, -0.2757)).norm() < 1e-4,
        "{z:?}"
    );
    assert_eq!(c.tip_link(), "right_rubber_hand");
    assert_eq!(c.base_link(), "torso_link");
}

#[test]
fn model_masses_and_limits() {
    let arx = model("arx_l5.urdf");
    let moving = 0.09728 + 1.1477 + 0.66 + 0.11714 + 0.6353 + 0.581;
    assert!((arx.total_mass_kg() - (moving + 0.42272)).abs() < 1e-9);
    let lim = arx.limits();
    let eff: Vec<f64> = lim.joints.iter().map(|j| j.effort_nm).collect();
    assert_eq!(eff, [30.0, 40.0, 30.0, 15.0, 10.0, 10.0]);
    let vel: Vec<f64> = lim.joints.iter().map(|j| j.velocity_rad_s).collect();
    assert_eq!(vel, [5.0, 5.0, 5.5, 5.5, 5.0, 5.0]);
    assert_eq!(lim.joints[1].upper_rad, 3.5);
    assert_eq!(arx.tip_link(), "eef_link");

    let g1 = model("g1_right_arm.urdf");
    assert_eq!(g1.dof(), 7);
    // The rubber hand is merged into the wrist yaw body.
    assert!((g1.links()[6].inertia().mass_kg - (0.08457647 + 0.170)).abs() < 1e-12);
    let eff: Vec<f64> = g1.limits().joints.iter().map(|j| j.effort_nm).collect();
    assert_eq!(eff, [25.0, 25.0, 25.0, 25.0, 25.0, 5.0, 5.0]);
    for (_, c) in crate::common::all_models() {
        for l in c.links() {
            assert!(
                !l.collisions().is_empty(),
                "{} has no collision shape",
                l.name()
            );
        }
        assert!(!c.base().collisions().is_empty());
    }
}
