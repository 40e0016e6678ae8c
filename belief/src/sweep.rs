//! Sampling a path of poses finely enough that a swept shape skips no cell between samples.

use copre_robot::math::Isometry3;

/// Inserts poses between consecutive ones so that no point within `radius_m` of the body origin
/// moves more than `max_step_m` between samples (translation plus `radius_m` × rotation angle).
/// Interpolates the translation linearly and the rotation by slerp. Keeps every given pose; an
/// empty or single-pose path is returned as is.
///
/// `max_step_m` ≤ half the cell size makes consecutive copies of a shape overlap so that no cell
/// between them is skipped. Non-positive or non-finite `max_step_m` keeps the path unchanged.
pub fn densify_path(poses: &[Isometry3], max_step_m: f64, radius_m: f64) -> Vec<Isometry3> {
    let Some(first) = poses.first() else {
        return Vec::new();
    };
    if !(max_step_m.is_finite() && max_step_m > 0.0) {
        return poses.to_vec();
    }
    let radius_m = if radius_m.is_finite() {
        radius_m.max(0.0)
    } else {
        0.0
    };
    let mut out = vec![*first];
    for w in poses.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        let moved_m = (b.translation.vector - a.translation.vector).norm();
        let angle_rad = a.rotation.angle_to(&b.rotation);
        let travel_m = moved_m + radius_m * angle_rad;
        let steps = (travel_m / max_step_m).ceil();
        // A cap keeps a corrupt pose from allocating without bound (1e6 samples per segment).
        let steps = if steps.is_finite() {
            steps.clamp(1.0, 1e6) as usize
        } else {
            1
        };
        for s in 1..steps {
            out.push(a.lerp_slerp(b, s as f64 / steps as f64));
        }
        out.push(*b);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use copre_robot::math::Vector3;

    #[test]
    fn consecutive_samples_move_at_most_the_step() {
        let a = Isometry3::new(Vector3::new(0.0, 0.0, 0.0), Vector3::zeros());
        let b = Isometry3::new(Vector3::new(0.1, 0.02, 0.0), Vector3::new(0.0, 0.0, 0.8));
        let c = Isometry3::new(Vector3::new(0.1, 0.02, -0.05), Vector3::new(0.0, 0.0, 0.8));
        let r = 0.05;
        let path = densify_path(&[a, b, c], 0.005, r);
        assert_eq!(path.first(), Some(&a));
        assert_eq!(path.last(), Some(&c));
        for w in path.windows(2) {
            let d = (w[1].translation.vector - w[0].translation.vector).norm()
                + r * w[0].rotation.angle_to(&w[1].rotation);
            assert!(d <= 0.005 + 1e-12, "{d}");
        }
        assert!(path.len() > 30);
    }

    #[test]
    fn degenerate_inputs_pass_through() {
        assert!(densify_path(&[], 0.01, 0.1).is_empty());
        let a = Isometry3::translation(0.0, 0.0, 0.0);
        let b = Isometry3::translation(1.0, 0.0, 0.0);
        assert_eq!(densify_path(&[a, b], 0.0, 0.1), vec![a, b]);
        assert_eq!(densify_path(&[a, a], 0.01, 0.1), vec![a, a]);
    }
}
