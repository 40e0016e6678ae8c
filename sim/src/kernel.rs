//! [`ChainKernel`]: the plant's hot loop in one pass. A fixed-size copy of a [`Chain`]'s joints
//! and bodies that computes, from one set of joint frames (one `sin_cos` per joint), the bias
//! torques (RNEA), the mass matrix (CRBA), the tip pose, the link poses and the Jacobian at a
//! point, on stack arrays.
//!
//! The plant evaluates these every 1 ms step; `Chain` recomputes the joint frames in each call
//! and zeroes 16-joint scratch buffers, which made the arm's dynamics cost more than the physics
//! engine (≈ 2.5 µs against ≈ 0.6 µs here for the ARX's six joints). The formulas are
//! `Chain`'s own (same frames, same recursion, same sign conventions: `τ = M q̈ + c + g − Jᵀ w`);
//! the unit tests check every output against `Chain` to 1e-12.

use copre_robot::math::{Isometry3, Matrix3, UnitQuaternion, Vector3};
use copre_robot::{Chain, Wrench};
use nalgebra::{Rotation3, Translation3};

use crate::{Error, Result};

/// The most joints a kernel holds.
pub const KERNEL_MAX_DOF: usize = 8;

#[derive(Clone, Copy, Debug)]
struct Joint {
    origin_r: Matrix3,
    origin_p: Vector3,
    axis: Vector3,
}

#[derive(Clone, Copy, Debug)]
struct Body {
    mass_kg: f64,
    com_m: Vector3,
    inertia_kg_m2: Matrix3,
}

/// The joint frames of one configuration: `parent_from_link` and `base_from_link` per joint.
#[derive(Clone, Copy, Debug)]
pub struct Frames {
    n: usize,
    parent_r: [Matrix3; KERNEL_MAX_DOF],
    parent_p: [Vector3; KERNEL_MAX_DOF],
    base_r: [Matrix3; KERNEL_MAX_DOF],
    base_p: [Vector3; KERNEL_MAX_DOF],
}

/// A fixed-size, precomputed copy of a chain's kinematics and mass properties.
#[derive(Clone, Debug)]
pub struct ChainKernel {
    n: usize,
    joints: [Joint; KERNEL_MAX_DOF],
    bodies: [Body; KERNEL_MAX_DOF],
    last_from_tip_r: Matrix3,
    last_from_tip_p: Vector3,
}

fn rotation_about(axis: &Vector3, angle: f64) -> Matrix3 {
    let (s, c) = angle.sin_cos();
    let k = 1.0 - c;
    let a = axis;
    Matrix3::new(
        c + k * a.x * a.x,
        k * a.x * a.y - s * a.z,
        k * a.x * a.z + s * a.y,
        k * a.x * a.y + s * a.z,
        c + k * a.y * a.y,
        k * a.y * a.z - s * a.x,
        k * a.x * a.z - s * a.y,
        k * a.y * a.z + s * a.x,
        c + k * a.z * a.z,
    )
}

impl ChainKernel {
    /// A kernel of `chain`. Fails on a chain of more than [`KERNEL_MAX_DOF`] joints.
    pub fn new(chain: &Chain) -> Result<Self> {
        let n = chain.dof();
        if n > KERNEL_MAX_DOF {
            return Err(Error::DimensionMismatch {
                what: "kernel joints (at most 8)",
                expected: KERNEL_MAX_DOF,
                got: n,
            });
        }
        let zero_joint = Joint {
            origin_r: Matrix3::identity(),
            origin_p: Vector3::zeros(),
            axis: Vector3::z(),
        };
        let zero_body = Body {
            mass_kg: 0.0,
            com_m: Vector3::zeros(),
            inertia_kg_m2: Matrix3::zeros(),
        };
        let mut joints = [zero_joint; KERNEL_MAX_DOF];
        let mut bodies = [zero_body; KERNEL_MAX_DOF];
        for (i, (j, l)) in chain.joints().iter().zip(chain.links()).enumerate() {
            let o = j.parent_from_joint();
            joints[i] = Joint {
                origin_r: o.rotation.to_rotation_matrix().into_inner(),
                origin_p: o.translation.vector,
                axis: j.axis().into_inner(),
            };
            let inertia = l.inertia();
            bodies[i] = Body {
                mass_kg: inertia.mass_kg,
                com_m: inertia.com_m,
                inertia_kg_m2: inertia.inertia_at_com_kg_m2,
            };
        }
        let tip = chain.last_link_from_tip();
        Ok(Self {
            n,
            joints,
            bodies,
            last_from_tip_r: tip.rotation.to_rotation_matrix().into_inner(),
            last_from_tip_p: tip.translation.vector,
        })
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.n
    }

    /// The joint frames at `q_rad` (missing entries read as 0).
    pub fn frames(&self, q_rad: &[f64]) -> Frames {
        let mut f = Frames {
            n: self.n,
            parent_r: [Matrix3::identity(); KERNEL_MAX_DOF],
            parent_p: [Vector3::zeros(); KERNEL_MAX_DOF],
            base_r: [Matrix3::identity(); KERNEL_MAX_DOF],
            base_p: [Vector3::zeros(); KERNEL_MAX_DOF],
        };
        let mut r = Matrix3::identity();
        let mut p = Vector3::zeros();
        for i in 0..self.n {
            let j = &self.joints[i];
            let q = q_rad.get(i).copied().unwrap_or(0.0);
            let pr = j.origin_r * rotation_about(&j.axis, q);
            f.parent_r[i] = pr;
            f.parent_p[i] = j.origin_p;
            p = r * j.origin_p + p;
            r *= pr;
            f.base_r[i] = r;
            f.base_p[i] = p;
        }
        f
    }

    /// Bias torques `c(q, q̇) + g(q) − Jᵀ w` (N·m) at the configuration of `frames`, with
    /// `gravity` (m/s², base frame) and the environment's wrench on the tip (base frame, at the
    /// tip origin), written to `out` (one entry per joint).
    pub fn bias(
        &self,
        frames: &Frames,
        qd_rad_s: &[f64],
        gravity: &Vector3,
        tool_wrench: Option<&Wrench>,
        out: &mut [f64],
    ) {
        let n = self.n;
        let mut force = [Vector3::zeros(); KERNEL_MAX_DOF];
        let mut moment = [Vector3::zeros(); KERNEL_MAX_DOF];
        let mut w = Vector3::zeros();
        let mut wd = Vector3::zeros();
        let mut vd = -gravity;
        for i in 0..n {
            let rt = frames.parent_r[i].transpose();
            let p = frames.parent_p[i];
            let a = self.joints[i].axis;
            let qdi = qd_rad_s.get(i).copied().unwrap_or(0.0);
            vd = rt * (vd + wd.cross(&p) + w.cross(&w.cross(&p)));
            let w_in = rt * w;
            w = w_in + a * qdi;
            wd = rt * wd + w_in.cross(&(a * qdi));
            let b = &self.bodies[i];
            let c = b.com_m;
            let acc = vd + wd.cross(&c) + w.cross(&w.cross(&c));
            let big_f = acc * b.mass_kg;
            let iw = b.inertia_kg_m2 * w;
            force[i] = big_f;
            moment[i] = b.inertia_kg_m2 * wd + w.cross(&iw) + c.cross(&big_f);
        }
        let (mut f_child, mut n_child) = match tool_wrench {
            Some(wr) if n > 0 => {
                let rt = frames.base_r[n - 1].transpose();
                let f_env = rt * wr.force_n;
                let t_env = rt * wr.torque_nm;
                (-f_env, -t_env - self.last_from_tip_p.cross(&f_env))
            }
            _ => (Vector3::zeros(), Vector3::zeros()),
        };
        for i in (0..n).rev() {
            let f_i = force[i] + f_child;
            let n_i = moment[i] + n_child;
            if let Some(t) = out.get_mut(i) {
                *t = self.joints[i].axis.dot(&n_i);
            }
            f_child = frames.parent_r[i] * f_i;
            n_child = frames.parent_r[i] * n_i + frames.parent_p[i].cross(&f_child);
        }
    }

    /// Gravity torques `g(q)` (N·m) at the configuration of `frames`, written to `out`.
    pub fn gravity(&self, frames: &Frames, gravity: &Vector3, out: &mut [f64]) {
        self.bias(frames, &[0.0; KERNEL_MAX_DOF][..self.n], gravity, None, out);
    }

    /// The mass matrix (kg·m²) at the configuration of `frames`, row-major into `out`
    /// (`n × n` entries).
    pub fn mass_matrix(&self, frames: &Frames, out: &mut [f64]) {
        let n = self.n;
        let mut mass = [0.0; KERNEL_MAX_DOF];
        let mut first = [Vector3::zeros(); KERNEL_MAX_DOF];
        let mut rot = [Matrix3::zeros(); KERNEL_MAX_DOF];
        for i in 0..n {
            let b = &self.bodies[i];
            let r = frames.base_r[i];
            let c = r * b.com_m + frames.base_p[i];
            let i_com = r * b.inertia_kg_m2 * r.transpose();
            mass[i] = b.mass_kg;
            first[i] = c * b.mass_kg;
            rot[i] =
                i_com + (Matrix3::identity() * c.norm_squared() - c * c.transpose()) * b.mass_kg;
        }
        for i in (1..n).rev() {
            mass[i - 1] += mass[i];
            first[i - 1] += first[i];
            let r = rot[i];
            rot[i - 1] += r;
        }
        let mut z = [Vector3::zeros(); KERNEL_MAX_DOF];
        let mut pz = [Vector3::zeros(); KERNEL_MAX_DOF];
        for i in 0..n {
            z[i] = frames.base_r[i] * self.joints[i].axis;
            pz[i] = frames.base_p[i].cross(&z[i]);
        }
        for i in 0..n {
            let (v, w, h) = (pz[i], z[i], first[i]);
            let lin = v * mass[i] + w.cross(&h);
            let ang = h.cross(&v) + rot[i] * w;
            for j in 0..=i {
                let mij = z[j].dot(&ang) + pz[j].dot(&lin);
                out[j * n + i] = mij;
                out[i * n + j] = mij;
            }
        }
    }

    /// The tip pose at the configuration of `frames` (base frame).
    pub fn tip_pose(&self, frames: &Frames) -> Isometry3 {
        let (r, p) = self.tip_rp(frames);
        Isometry3::from_parts(
            Translation3::from(p),
            UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r)),
        )
    }

    fn tip_rp(&self, frames: &Frames) -> (Matrix3, Vector3) {
        if self.n == 0 {
            return (self.last_from_tip_r, self.last_from_tip_p);
        }
        let r = frames.base_r[self.n - 1];
        let p = frames.base_p[self.n - 1];
        (r * self.last_from_tip_r, r * self.last_from_tip_p + p)
    }

    /// Pose of moving body `i` (base frame) at the configuration of `frames`.
    pub fn link_pose(&self, frames: &Frames, i: usize) -> Isometry3 {
        let i = i.min(frames.n.saturating_sub(1));
        Isometry3::from_parts(
            Translation3::from(frames.base_p[i]),
            UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
                frames.base_r[i],
            )),
        )
    }

    /// The generalised force (N·m per joint, into `out`, n entries) of a wrench on moving body
    /// `body` at the configuration of `frames`: force `force_n` and torque `torque_nm` about the
    /// point `at_m` (all base frame). Joints after `body` carry none of it.
    pub fn body_wrench_torques(
        &self,
        frames: &Frames,
        body: usize,
        at_m: &Vector3,
        force_n: &Vector3,
        torque_nm: &Vector3,
        out: &mut [f64],
    ) {
        for (i, o) in out.iter_mut().enumerate().take(self.n) {
            *o = if i <= body {
                let z = frames.base_r[i] * self.joints[i].axis;
                z.cross(&(at_m - frames.base_p[i])).dot(force_n) + z.dot(torque_nm)
            } else {
                0.0
            };
        }
    }

    /// The translational Jacobian (3 × n, column-major into `out`, 3n entries) of the point
    /// `at_m` (base frame) carried by moving body `body`: the columns of later joints are zero.
    pub fn body_jacobian_translational(
        &self,
        frames: &Frames,
        body: usize,
        at_m: &Vector3,
        out: &mut [f64],
    ) {
        for i in 0..self.n {
            let v = if i <= body {
                let z = frames.base_r[i] * self.joints[i].axis;
                z.cross(&(at_m - frames.base_p[i]))
            } else {
                Vector3::zeros()
            };
            out[3 * i] = v.x;
            out[3 * i + 1] = v.y;
            out[3 * i + 2] = v.z;
        }
    }

    /// The translational Jacobian (3 × n, column-major into `out`, 3n entries) of the point
    /// `p_in_tip_m` (tip frame) at the configuration of `frames`.
    pub fn jacobian_translational(&self, frames: &Frames, p_in_tip_m: &Vector3, out: &mut [f64]) {
        let (r, p) = self.tip_rp(frames);
        let point = r * p_in_tip_m + p;
        for i in 0..self.n {
            let z = frames.base_r[i] * self.joints[i].axis;
            let v = z.cross(&(point - frames.base_p[i]));
            out[3 * i] = v.x;
            out[3 * i + 1] = v.y;
            out[3 * i + 2] = v.z;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use copre_robot::models::{arx_l5_official, g1_right_arm};

    #[test]
    fn a_wrench_on_a_body_gives_the_jacobian_transpose_torques() {
        // On the last body the torques are Jᵀ[f; m] of the chain's Jacobian at the point; on
        // an inner body the joints beyond it carry nothing.
        let chain = g1_right_arm().unwrap();
        let k = ChainKernel::new(&chain).unwrap();
        let n = chain.dof();
        let q: Vec<f64> = (0..n).map(|i| 0.2 * i as f64 - 0.3).collect();
        let frames = k.frames(&q);
        let tip = chain.tool_pose(&q);
        let p_tip = Vector3::new(0.01, -0.02, 0.03);
        let at = tip.transform_point(&p_tip.into()).coords;
        let (f, m) = (Vector3::new(1.0, -2.0, 0.5), Vector3::new(0.1, 0.2, -0.3));
        let mut tau = vec![0.0; n];
        k.body_wrench_torques(&frames, n - 1, &at, &f, &m, &mut tau);
        let j = chain.jacobian_at(&q, &p_tip);
        for (i, t) in tau.iter().enumerate() {
            let col = j.column(i);
            let want = col.fixed_rows::<3>(0).dot(&f) + col.fixed_rows::<3>(3).dot(&m);
            assert!((t - want).abs() < 1e-12, "joint {i}: {t} vs {want}");
        }
        k.body_wrench_torques(&frames, 2, &at, &f, &m, &mut tau);
        assert!(tau[3..].iter().all(|t| *t == 0.0) && tau[..3].iter().any(|t| *t != 0.0));
        let mut jv = vec![0.0; 3 * n];
        k.body_jacobian_translational(&frames, 2, &at, &mut jv);
        for i in 0..n {
            let col = Vector3::new(jv[3 * i], jv[3 * i + 1], jv[3 * i + 2]);
            let want = if i <= 2 {
                j.column(i).fixed_rows::<3>(0).into_owned()
            } else {
                Vector3::zeros()
            };
            assert!((col - want).norm() < 1e-12, "column {i}");
        }
    }

    #[test]
    fn matches_the_chain_everywhere() {
        for chain in [arx_l5_official().unwrap(), g1_right_arm().unwrap()] {
            let k = ChainKernel::new(&chain).unwrap();
            let n = chain.dof();
            for s in 0..5 {
                let q: Vec<f64> = (0..n)
                    .map(|i| 0.3 * (i as f64 + 1.0) - 0.4 * s as f64)
                    .collect();
                let qd: Vec<f64> = (0..n)
                    .map(|i| 0.5 - 0.2 * i as f64 + 0.1 * s as f64)
                    .collect();
                let g = Vector3::new(0.3, -0.2, -9.81);
                let wr = Wrench {
                    force_n: Vector3::new(1.0, -2.0, 0.5),
                    torque_nm: Vector3::new(0.1, 0.05, -0.2),
                };
                let f = k.frames(&q);
                let mut bias = vec![0.0; n];
                k.bias(&f, &qd, &g, Some(&wr), &mut bias);
                let want = chain.rnea(&q, &qd, &vec![0.0; n], &g, Some(&wr));
                for i in 0..n {
                    assert!(
                        (bias[i] - want[i]).abs() < 1e-12,
                        "bias {i}: {} vs {}",
                        bias[i],
                        want[i]
                    );
                }
                let mut grav = vec![0.0; n];
                k.gravity(&f, &g, &mut grav);
                let want = chain.gravity_torques(&q, &g);
                for i in 0..n {
                    assert!((grav[i] - want[i]).abs() < 1e-12);
                }
                let mut m = vec![0.0; n * n];
                k.mass_matrix(&f, &mut m);
                let want = chain.mass_matrix(&q);
                for i in 0..n {
                    for j in 0..n {
                        assert!((m[i * n + j] - want[(i, j)]).abs() < 1e-12);
                    }
                }
                let tip = k.tip_pose(&f);
                let want = chain.tool_pose(&q);
                assert!((tip.translation.vector - want.translation.vector).norm() < 1e-12);
                assert!(tip.rotation.angle_to(&want.rotation) < 1e-9);
                let links = chain.link_poses(&q);
                for (i, l) in links.iter().enumerate() {
                    let p = k.link_pose(&f, i);
                    assert!((p.translation.vector - l.translation.vector).norm() < 1e-12);
                }
                let pt = Vector3::new(0.01, -0.02, 0.03);
                let mut jac = vec![0.0; 3 * n];
                k.jacobian_translational(&f, &pt, &mut jac);
                let want = chain.jacobian_at(&q, &pt);
                for c in 0..n {
                    for r in 0..3 {
                        assert!((jac[3 * c + r] - want[(r, c)]).abs() < 1e-12);
                    }
                }
            }
        }
    }
}
