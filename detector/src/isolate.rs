//! Which link a contact acts on: a force on moving body i turns only the joints up to i, through
//! the translational Jacobian of its point of action. For every body, the bias-corrected residual
//! is fitted by one force at a reference point of that body with the paper's noise-weighted
//! damped least squares (Eq. 5, the later joints' columns zero); the body whose fit leaves the
//! smallest weighted misfit `‖D_σ⁻¹(r − J_iᵀ f̂_i)‖²` is the likely link.
//!
//! The reference point of body i is the midpoint between its joint and the next joint (the tip
//! for the last body): the contact's true point is unknown, so the force there is the equivalent
//! force at that point, as f̂ is at the tool.

use copre_robot::Chain;
use nalgebra::{Matrix3xX, Vector3};

use crate::score::{Damping, weighted_force};

/// The fit of a residual by one force on one body.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkFit {
    /// The moving body (index into the chain's links).
    pub body: usize,
    /// Its link's name.
    pub link: String,
    /// The fitted force at the body's reference point, base frame, N.
    pub force_n: Vector3<f64>,
    /// The share of the weighted residual `‖D_σ⁻¹ r‖²` the fit explains, in [0, 1] (can be
    /// negative for a fit worse than none, which the damping allows in principle).
    pub explained: f64,
}

/// The reference point of every moving body at `q`, base frame, m.
fn reference_points(chain: &Chain, q: &[f64]) -> Vec<Vector3<f64>> {
    let poses = chain.link_poses(q);
    let tip = chain.tool_pose(q).translation.vector;
    (0..poses.len())
        .map(|i| match poses.get(i + 1) {
            Some(next) => 0.5 * (poses[i].translation.vector + next.translation.vector),
            None => tip,
        })
        .collect()
}

/// The fits of residual `r_nm` (bias-corrected, N·m) on every moving body at `q`, weighted by
/// `sigma_nm`, in body order. Empty when the lengths disagree with the chain.
pub fn link_fits(
    chain: &Chain,
    q: &[f64],
    r_nm: &[f64],
    sigma_nm: &[f64],
    damping: Damping,
) -> Vec<LinkFit> {
    let d = chain.dof();
    if q.len() != d || r_nm.len() != d || sigma_nm.len() != d {
        return Vec::new();
    }
    let poses = chain.link_poses(q);
    let points = reference_points(chain, q);
    let total: f64 = r_nm
        .iter()
        .zip(sigma_nm)
        .map(|(r, s)| (r / s) * (r / s))
        .sum();
    let mut out = Vec::with_capacity(d);
    for (i, p) in points.iter().enumerate() {
        let mut j = Matrix3xX::<f64>::zeros(d);
        for (k, joint) in chain.joints().iter().enumerate().take(i + 1) {
            let z = poses[k].rotation * joint.axis().into_inner();
            j.set_column(k, &z.cross(&(p - poses[k].translation.vector)));
        }
        let f = weighted_force(&j, r_nm, sigma_nm, damping);
        let fitted = j.transpose() * f;
        let misfit: f64 = (0..d)
            .map(|k| ((r_nm[k] - fitted[k]) / sigma_nm[k]).powi(2))
            .sum();
        out.push(LinkFit {
            body: i,
            link: chain.links()[i].name().to_owned(),
            force_n: f,
            explained: if total > 0.0 {
                1.0 - misfit / total
            } else {
                0.0
            },
        });
    }
    out
}

/// The body whose fit explains the residual best ([`link_fits`]), or `None` for mismatched
/// lengths or a residual with no weighted energy.
pub fn likely_link(
    chain: &Chain,
    q: &[f64],
    r_nm: &[f64],
    sigma_nm: &[f64],
    damping: Damping,
) -> Option<LinkFit> {
    link_fits(chain, q, r_nm, sigma_nm, damping)
        .into_iter()
        .filter(|f| f.explained.is_finite())
        .max_by(|a, b| a.explained.total_cmp(&b.explained))
}

#[cfg(test)]
mod tests {
    use super::*;
    use copre_robot::models::g1_right_arm;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn a_force_on_the_elbow_or_the_hand_is_put_on_its_link() {
        let chain = g1_right_arm().unwrap();
        let d = chain.dof();
        let q = [0.17, -0.87, 0.71, -0.08, 0.60, -0.60, -0.57];
        let points = reference_points(&chain, &q);
        let sigma = vec![0.02; d];
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        for body in [2, 3, d - 1] {
            let f_true = Vector3::new(2.0, -1.5, 0.5);
            // The residual of that force at that body's point, plus noise of σ / 4.
            assert_eq!(
                link_fits(&chain, &q, &vec![0.0; d], &sigma, Damping::default()).len(),
                d
            );
            let poses = chain.link_poses(&q);
            let r: Vec<f64> = (0..d)
                .map(|k| {
                    let tau = if k <= body {
                        let z = poses[k].rotation * chain.joints()[k].axis().into_inner();
                        z.cross(&(points[body] - poses[k].translation.vector))
                            .dot(&f_true)
                    } else {
                        0.0
                    };
                    tau + rng.random_range(-0.005..0.005)
                })
                .collect();
            let best = likely_link(&chain, &q, &r, &sigma, Damping::default()).unwrap();
            assert_eq!(best.body, body, "{best:?}");
            assert!(best.explained > 0.99, "{best:?}");
            // The force itself is as well determined as the body's Jacobian allows: a shoulder
            // link turns three joints with short lever arms, so noise moves its fit more.
            let tolerance = if body == 2 { 1.0 } else { 0.3 };
            assert!((best.force_n - f_true).norm() < tolerance, "{best:?}");
        }
        assert!(likely_link(&chain, &q, &[1.0; 3], &sigma, Damping::default()).is_none());
    }
}
