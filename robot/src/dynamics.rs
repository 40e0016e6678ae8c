//! Rigid-body dynamics of a [`Chain`]: recursive Newton–Euler inverse dynamics, the composite
//! rigid body mass matrix, forward dynamics by Cholesky, and energies.
//!
//! The equation of motion is `M(q) q̈ + c(q, q̇) + g(q) = τ + Jᵀ w_env`, where `w_env` is the
//! [`Wrench`] the environment applies to the tool at the tip origin (base frame). So
//! [`Chain::rnea`] returns `τ = M q̈ + c + g − Jᵀ w_env`, the torque the joints must supply.
//!
//! `gravity` is always the gravitational acceleration expressed in the BASE frame (m/s²), for
//! example `(0, 0, −9.807)` for an upright base; a swaying base passes its own rotated vector.
//! Input lengths follow the policy documented on [`Chain`]: `debug_assert!` in debug builds;
//! missing entries read as 0 in release builds. Nothing here allocates except the returned
//! vector or matrix; every buffer is a fixed-size array on the stack.

use crate::chain::{Chain, MAX_DOF};
use crate::kinematics::{Frame, at};
use crate::math::{DMatrix, DVector, Vector3};
use crate::{Error, Result};

/// A force and a torque acting on a body, both in the base frame; the torque is about the
/// point the wrench is said to act at (the tip origin for a tool wrench).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wrench {
    /// Force, N, base frame.
    pub force_n: Vector3,
    /// Torque, N·m, base frame.
    pub torque_nm: Vector3,
}

impl Wrench {
    /// No force and no torque.
    pub fn zero() -> Self {
        Self {
            force_n: Vector3::zeros(),
            torque_nm: Vector3::zeros(),
        }
    }
}

impl Chain {
    /// Inverse dynamics by recursive Newton–Euler: the joint torques (N·m) that produce
    /// accelerations `qdd` (rad/s²) at positions `q` (rad) and velocities `qd` (rad/s), with
    /// `gravity` (m/s², base frame) and an optional wrench the environment applies to the tool
    /// (base frame, at the tip origin). `τ = M q̈ + c + g − Jᵀ w_env`.
    pub fn rnea(
        &self,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        gravity: &Vector3,
        tool_wrench: Option<&Wrench>,
    ) -> DVector {
        let mut tau = DVector::zeros(self.dof());
        self.rnea_into(q, qd, qdd, gravity, tool_wrench, tau.as_mut_slice());
        tau
    }

    /// [`Chain::rnea`] writing into `tau_out` (one entry per joint; extra entries untouched).
    pub fn rnea_into(
        &self,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        gravity: &Vector3,
        tool_wrench: Option<&Wrench>,
        tau_out: &mut [f64],
    ) {
        let n = self.dof();
        debug_assert!(
            q.len() == n && qd.len() == n && qdd.len() == n,
            "rnea: wrong lengths"
        );
        debug_assert!(tau_out.len() >= n, "rnea: output too short");
        let mut parent_from = [Frame::IDENTITY; MAX_DOF];
        self.joint_frames(q, &mut parent_from);
        self.rnea_with_frames(&parent_from, qd, qdd, gravity, tool_wrench, tau_out);
    }

    /// `parent_from_link` of every joint at `q`.
    fn joint_frames(&self, q: &[f64], out: &mut [Frame; MAX_DOF]) {
        for (i, joint) in self.joints.iter().enumerate() {
            out[i] = joint.frame_at(at(q, i));
        }
    }

    /// RNEA on precomputed `parent_from_link` frames. Velocities and accelerations are
    /// propagated in link frames outwards (the base "accelerates" upwards by −g), forces inwards.
    fn rnea_with_frames(
        &self,
        parent_from: &[Frame; MAX_DOF],
        qd: &[f64],
        qdd: &[f64],
        gravity: &Vector3,
        tool_wrench: Option<&Wrench>,
        tau_out: &mut [f64],
    ) {
        let n = self.dof();
        let mut force = [Vector3::zeros(); MAX_DOF];
        let mut moment = [Vector3::zeros(); MAX_DOF];
        let mut w = Vector3::zeros();
        let mut wd = Vector3::zeros();
        let mut vd = -gravity;
        for (i, joint) in self.joints.iter().enumerate() {
            let f = &parent_from[i];
            let rt = f.r.transpose();
            let a = joint.axis.into_inner();
            let (qdi, qddi) = (at(qd, i), at(qdd, i));
            vd = rt * (vd + wd.cross(&f.p) + w.cross(&w.cross(&f.p)));
            let w_in = rt * w;
            w = w_in + a * qdi;
            wd = rt * wd + a * qddi + w_in.cross(&(a * qdi));
            let body = &self.links[i].inertia;
            let c = body.com_m;
            let acc_com = vd + wd.cross(&c) + w.cross(&w.cross(&c));
            let big_f = acc_com * body.mass_kg;
            let iw = body.inertia_at_com_kg_m2 * w;
            force[i] = big_f;
            moment[i] = body.inertia_at_com_kg_m2 * wd + w.cross(&iw) + c.cross(&big_f);
        }
        // What the last body exerts on the environment: −w_env, moved to the body's origin.
        let (mut f_child, mut n_child) = match tool_wrench {
            Some(wr) if n > 0 => {
                let mut base_r_last = parent_from[0].r;
                for f in &parent_from[1..n] {
                    base_r_last *= f.r;
                }
                let rt = base_r_last.transpose();
                let f_env = rt * wr.force_n;
                let t_env = rt * wr.torque_nm;
                (-f_env, -t_env - self.last_from_tip_frame.p.cross(&f_env))
            }
            _ => (Vector3::zeros(), Vector3::zeros()),
        };
        for i in (0..n).rev() {
            let f_i = force[i] + f_child;
            let n_i = moment[i] + n_child;
            if let Some(t) = tau_out.get_mut(i) {
                *t = self.joints[i].axis.dot(&n_i);
            }
            let pf = &parent_from[i];
            f_child = pf.r * f_i;
            n_child = pf.r * n_i + pf.p.cross(&f_child);
        }
    }

    /// Gravity torques `g(q)` (N·m): the torques that hold the arm still against `gravity`
    /// (m/s², base frame).
    pub fn gravity_torques(&self, q: &[f64], gravity: &Vector3) -> DVector {
        let zero = [0.0; MAX_DOF];
        let n = self.dof();
        self.rnea(q, &zero[..n], &zero[..n], gravity, None)
    }

    /// Bias torques `c(q, q̇) + g(q)` (N·m) = RNEA(q, q̇, 0).
    pub fn bias_torques(&self, q: &[f64], qd: &[f64], gravity: &Vector3) -> DVector {
        let zero = [0.0; MAX_DOF];
        self.rnea(q, qd, &zero[..self.dof()], gravity, None)
    }

    /// The joint-space mass matrix `M(q)` (kg·m²) by the composite rigid body algorithm.
    pub fn mass_matrix(&self, q: &[f64]) -> DMatrix {
        let n = self.dof();
        let mut parent_from = [Frame::IDENTITY; MAX_DOF];
        self.joint_frames(q, &mut parent_from);
        let mut m = [0.0; MAX_DOF * MAX_DOF];
        self.mass_matrix_with_frames(&parent_from, &mut m);
        DMatrix::from_fn(n, n, |i, j| m[i * n + j])
    }

    /// CRBA into a row-major `n × n` buffer. Composite bodies are accumulated in the base frame
    /// (mass, first moment, inertia about the base origin), then
    /// `M_ji = S_jᵀ I_i^c S_i` for every ancestor `j ≤ i`.
    fn mass_matrix_with_frames(
        &self,
        parent_from: &[Frame; MAX_DOF],
        m: &mut [f64; MAX_DOF * MAX_DOF],
    ) {
        let n = self.dof();
        let mut frames = [Frame::IDENTITY; MAX_DOF];
        let mut base_from = Frame::IDENTITY;
        for i in 0..n {
            base_from = base_from.then(&parent_from[i]);
            frames[i] = base_from;
        }
        let mut mass = [0.0; MAX_DOF];
        let mut first = [Vector3::zeros(); MAX_DOF];
        let mut rot = [crate::math::Matrix3::zeros(); MAX_DOF];
        for i in 0..n {
            let body = &self.links[i].inertia;
            let f = &frames[i];
            let c = f.point(&body.com_m);
            let i_com = f.r * body.inertia_at_com_kg_m2 * f.r.transpose();
            mass[i] = body.mass_kg;
            first[i] = c * body.mass_kg;
            rot[i] = i_com
                + (crate::math::Matrix3::identity() * c.norm_squared() - c * c.transpose())
                    * body.mass_kg;
        }
        for i in (1..n).rev() {
            mass[i - 1] += mass[i];
            first[i - 1] += first[i];
            let r = rot[i];
            rot[i - 1] += r;
        }
        let mut z = [Vector3::zeros(); MAX_DOF];
        let mut pz = [Vector3::zeros(); MAX_DOF];
        for i in 0..n {
            z[i] = frames[i].r * self.joints[i].axis.into_inner();
            pz[i] = frames[i].p.cross(&z[i]);
        }
        for i in 0..n {
            // Momentum of composite i moving with joint i's unit twist (v at the base origin, ω).
            let (v, w, h) = (pz[i], z[i], first[i]);
            let lin = v * mass[i] + w.cross(&h);
            let ang = h.cross(&v) + rot[i] * w;
            for j in 0..=i {
                let mij = z[j].dot(&ang) + pz[j].dot(&lin);
                m[j * n + i] = mij;
                m[i * n + j] = mij;
            }
        }
    }

    /// Forward dynamics: the accelerations (rad/s²) under joint torques `tau` (N·m), `gravity`
    /// (m/s², base frame) and an optional environment wrench on the tool, by solving
    /// `M q̈ = τ − RNEA(q, q̇, 0, g, w_env)` with a Cholesky factorisation.
    ///
    /// # Errors
    /// [`Error::SingularMassMatrix`] when `M(q)` is not positive definite (massless moving
    /// subtrees).
    pub fn forward_dynamics(
        &self,
        q: &[f64],
        qd: &[f64],
        tau: &[f64],
        gravity: &Vector3,
        tool_wrench: Option<&Wrench>,
    ) -> Result<DVector> {
        let mut qdd = DVector::zeros(self.dof());
        self.forward_dynamics_into(q, qd, tau, gravity, tool_wrench, qdd.as_mut_slice())?;
        Ok(qdd)
    }

    /// [`Chain::forward_dynamics`] writing into `qdd_out` (one entry per joint).
    ///
    /// # Errors
    /// As [`Chain::forward_dynamics`]; `qdd_out` is then left unchanged.
    pub fn forward_dynamics_into(
        &self,
        q: &[f64],
        qd: &[f64],
        tau: &[f64],
        gravity: &Vector3,
        tool_wrench: Option<&Wrench>,
        qdd_out: &mut [f64],
    ) -> Result<()> {
        let n = self.dof();
        debug_assert!(tau.len() == n, "forward_dynamics: tau has the wrong length");
        debug_assert!(
            q.len() == n && qd.len() == n,
            "forward_dynamics: wrong lengths"
        );
        let mut parent_from = [Frame::IDENTITY; MAX_DOF];
        self.joint_frames(q, &mut parent_from);
        let zero = [0.0; MAX_DOF];
        let mut b = [0.0; MAX_DOF];
        self.rnea_with_frames(
            &parent_from,
            qd,
            &zero[..n],
            gravity,
            tool_wrench,
            &mut b[..n],
        );
        for (i, bi) in b.iter_mut().enumerate().take(n) {
            *bi = at(tau, i) - *bi;
        }
        let mut m = [0.0; MAX_DOF * MAX_DOF];
        self.mass_matrix_with_frames(&parent_from, &mut m);
        cholesky_in_place(&mut m, n)?;
        cholesky_solve(&m, n, &mut b);
        for (o, x) in qdd_out.iter_mut().zip(&b[..n]) {
            *o = *x;
        }
        Ok(())
    }

    /// Kinetic energy `½ Σ (m v_c² + ωᵀ I ω)` of the moving bodies, J, computed from the body
    /// velocities (not from `M`, so it checks it).
    pub fn kinetic_energy(&self, q: &[f64], qd: &[f64]) -> f64 {
        debug_assert!(
            q.len() == self.dof() && qd.len() == self.dof(),
            "kinetic_energy: lengths"
        );
        let (mut v, mut w) = (Vector3::zeros(), Vector3::zeros());
        let mut energy = 0.0;
        for (i, joint) in self.joints.iter().enumerate() {
            let f = joint.frame_at(at(q, i));
            let rt = f.r.transpose();
            v = rt * (v + w.cross(&f.p));
            w = rt * w + joint.axis.into_inner() * at(qd, i);
            let body = &self.links[i].inertia;
            let v_com = v + w.cross(&body.com_m);
            energy += 0.5
                * (body.mass_kg * v_com.norm_squared() + w.dot(&(body.inertia_at_com_kg_m2 * w)));
        }
        energy
    }

    /// Potential energy of the moving bodies in `gravity` (m/s², base frame), J, zero when
    /// every centre of mass is at the base origin: `−Σ m gᵀ c`.
    pub fn potential_energy(&self, q: &[f64], gravity: &Vector3) -> f64 {
        let mut frames = [Frame::IDENTITY; MAX_DOF];
        let n = self.link_frames(q, &mut frames);
        (0..n)
            .map(|i| {
                let body = &self.links[i].inertia;
                -body.mass_kg * gravity.dot(&frames[i].point(&body.com_m))
            })
            .sum()
    }
}

/// Overwrites the lower triangle of the row-major `n × n` matrix `a` with its Cholesky factor L.
fn cholesky_in_place(a: &mut [f64; MAX_DOF * MAX_DOF], n: usize) -> Result<()> {
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        if d.is_nan() || d <= 0.0 || d.is_infinite() {
            return Err(Error::SingularMassMatrix);
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / d;
        }
    }
    Ok(())
}

/// Solves `L Lᵀ x = b` in place, L from [`cholesky_in_place`].
fn cholesky_solve(l: &[f64; MAX_DOF * MAX_DOF], n: usize, b: &mut [f64; MAX_DOF]) {
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i * n + k] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= l[k * n + i] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Matrix3;

    /// A single point mass `m` at distance `l` on a hinge about y: the pendulum of textbooks.
    fn pendulum(m: f64, l: f64) -> Chain {
        let text = format!(
            r#"<robot name="p"><link name="base"/>
              <link name="bob"><inertial><origin xyz="{l} 0 0"/><mass value="{m}"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
              <joint name="hinge" type="continuous"><parent link="base"/><child link="bob"/><axis xyz="0 1 0"/></joint></robot>"#
        );
        // m = 0 is the massless chain of `massless_chain_is_singular`: nonphysical on purpose.
        let options = crate::ChainOptions::default().with_allow_nonphysical(true);
        Chain::from_urdf_str_with(&text, "<string>", None, None, options).unwrap()
    }

    #[test]
    fn pendulum_matches_the_textbook() {
        let (m, l, g) = (2.0, 0.5, 9.81);
        let c = pendulum(m, l);
        let grav = Vector3::new(0.0, 0.0, -g);
        // Bob at (l cos q, 0, −l sin q) (rotation about +y takes +x towards −z), so gravity
        // turns it positively and holding it takes −m g l cos q.
        for q in [0.0_f64, 0.4, -1.2] {
            let tau_g = c.gravity_torques(&[q], &grav)[0];
            assert!(
                (tau_g + m * g * l * q.cos()).abs() < 1e-12,
                "q={q}: {tau_g}"
            );
            let mm = c.mass_matrix(&[q])[(0, 0)];
            assert!((mm - m * l * l).abs() < 1e-14);
            let ke = c.kinetic_energy(&[q], &[3.0]);
            assert!((ke - 0.5 * m * l * l * 9.0).abs() < 1e-12);
            let pe = c.potential_energy(&[q], &grav);
            assert!((pe - (-m * g * l * q.sin())).abs() < 1e-12);
        }
    }

    #[test]
    fn cholesky_solves_a_known_system() {
        let mut a = [0.0; MAX_DOF * MAX_DOF];
        let m = Matrix3::new(4.0, 2.0, 0.6, 2.0, 5.0, 1.0, 0.6, 1.0, 3.0);
        for i in 0..3 {
            for j in 0..3 {
                a[i * 3 + j] = m[(i, j)];
            }
        }
        let x = Vector3::new(1.0, -2.0, 0.5);
        let bx = m * x;
        let mut b = [0.0; MAX_DOF];
        b[..3].copy_from_slice(bx.as_slice());
        cholesky_in_place(&mut a, 3).unwrap();
        cholesky_solve(&a, 3, &mut b);
        assert!((Vector3::new(b[0], b[1], b[2]) - x).norm() < 1e-14);
    }

    #[test]
    fn massless_chain_is_singular() {
        let c = pendulum(0.0, 0.5);
        let e = c.forward_dynamics(&[0.0], &[0.0], &[0.0], &Vector3::zeros(), None);
        assert!(matches!(e, Err(Error::SingularMassMatrix)));
    }

    #[test]
    fn tool_force_on_the_pendulum_bob() {
        // The tip is the bob link's origin (the hinge); push at a point instead via a torque.
        let c = pendulum(1.0, 0.5);
        let w = Wrench {
            force_n: Vector3::zeros(),
            torque_nm: Vector3::new(0.0, 2.0, 0.0),
        };
        let tau = c.rnea(&[0.3], &[0.0], &[0.0], &Vector3::zeros(), Some(&w))[0];
        // The environment turns the bob by +2 N·m about y; the joint must resist with −2.
        assert!((tau + 2.0).abs() < 1e-14);
    }
}
