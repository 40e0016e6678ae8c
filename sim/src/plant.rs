//! The arm as a plant: the plant model's rigid-body dynamics with reflected rotor inertia, joint
//! friction, mechanical end stops and the contact load from the scene, integrated semi-implicitly.
//!
//! # Equation of motion
//! `(M(q) + B) q̈ = τ_motor − τ_friction(q̇) + τ_stop − c(q, q̇) − g(q) + J_cᵀ f_contact`, with `B`
//! the diagonal armature (rotor inertia × gear ratio², robots.md §2.3, §3.1).
//!
//! # Friction
//! The Coulomb part of each joint's friction is integrated as a Dahl presliding model: a bristle
//! deflection `z` with `ż = q̇ − |q̇| z / ε`, torque `τ_c = (s(t)·Fc / ε) z`. While sliding it
//! settles to `s(t)·Fc·sign(q̇)` within `ε` ([`PRESLIDING_RAD`] = 1 mrad) of travel, the Coulomb
//! level of the [`FrictionModel`]; at rest it holds whatever torque within ±Fc the joint stopped
//! with, so a resting joint's motor torque depends on its history (stiction hysteresis), and a
//! small load change on a resting joint is taken by the gearbox before the motor sees it. The
//! viscous part `s(t)·Fv·q̇` and the offset `Fo` act as in [`FrictionModel`]. Each run starts from
//! a bristle state of its own ([`ArmPlant::set_presliding_state`]). `ε` is an assumption: no source
//! gives the presliding displacement of these gearboxes; 0.1–1 mrad is typical of small
//! reducers.
//!
//! # Integration (one step of `h`)
//! Semi-implicit Euler, `q̇' = q̇ + Δ`, `q' = q + h q̇'`, where every stiff term is linearised at
//! the current state and evaluated at the new one: the motors' PD (slopes from
//! [`JointDrive`]), the viscous friction, the Dahl bristle spring (σ0 = Fc/ε, up to 300 N·m/rad
//! on a G1 wrist whose inertia is 4·10⁻³ kg·m²), the end stops, and the contact:
//! while the end effector pushes a free object, the engine's force follows the arm's velocity
//! with the object's mass, `f' ≈ f − (M_c/h)(v' − v)`, so `M_c` enters the step as an added mass.
//! Solving
//! `(M + B + h·(K_d + D_v + C_s) + h²·(K_p + K_s + K_b) + J_cᵀ M_c J_c) Δ = h·(τ − τ_f − bias) − h²·(K_p + K_s) q̇`
//! keeps the light wrist joints and the contact stable at 1 kHz, where an explicit step is not.
//! `bias = c + g − J_tipᵀ w` comes from RNEA of the plant model with the scene's wrench `w`.

use copre_robot::math::{Isometry3, Matrix3, Vector3};
use copre_robot::{Chain, Wrench};

use crate::friction::FrictionModel;
use crate::kernel::{ChainKernel, Frames, KERNEL_MAX_DOF};
use crate::motor::JointDrive;
use crate::{Error, Result};

/// Solves `A x = b` in place for a symmetric positive definite row-major `n × n` matrix `a`
/// (overwritten by its Cholesky factor); `false` if `a` is not positive definite.
fn cholesky_solve(a: &mut [f64], n: usize, b: &mut [f64]) -> bool {
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let mut x = a[i * n + j];
            for k in 0..j {
                x -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = x / d;
        }
    }
    for i in 0..n {
        let mut x = b[i];
        for k in 0..i {
            x -= a[i * n + k] * b[k];
        }
        b[i] = x / a[i * n + i];
    }
    for i in (0..n).rev() {
        let mut x = b[i];
        for k in i + 1..n {
            x -= a[k * n + i] * b[k];
        }
        b[i] = x / a[i * n + i];
    }
    true
}

/// The Dahl model's presliding displacement ε, rad (see the module docs).
pub const PRESLIDING_RAD: f64 = 1.0e-3;

/// Stiffness of the mechanical end stops beyond the URDF limits, N·m/rad.
pub const END_STOP_STIFFNESS_NM_RAD: f64 = 400.0;
/// Damping of the end stops, N·m·s/rad.
pub const END_STOP_DAMPING_NM_S_RAD: f64 = 4.0;

/// The load the scene puts on the arm for the next step.
#[derive(Clone, Debug, PartialEq)]
pub struct ContactLoad {
    /// The engine's contact wrench on the end effector, base frame, torque about the tip origin.
    pub wrench: Wrench,
    /// Mass of what the end effector pushes, as a 3 × 3 matrix in the base frame (`Σ m n nᵀ` over
    /// the touched free objects), kg; zero when nothing movable is touched.
    pub inertia_kg: Matrix3,
    /// Where the contact acts, in the tip frame, m (for the added mass's Jacobian).
    pub point_in_tip_m: Vector3,
    /// The engine's contacts on links other than the end effector (empty: none).
    pub links: Vec<LinkLoad>,
}

/// The engine's contact on one moving link of the arm (not the end effector).
#[derive(Clone, Debug, PartialEq)]
pub struct LinkLoad {
    /// The moving body (index into the chain's links) that is touched.
    pub body: usize,
    /// The force on the link, base frame, N.
    pub force_n: Vector3,
    /// The torque on the link about `point_m`, base frame, N·m.
    pub torque_nm: Vector3,
    /// Where the contact acts (the force-weighted contact point), base frame, m.
    pub point_m: Vector3,
    /// Mass of what the link pushes (`Σ m n nᵀ` over the touched free objects), kg.
    pub inertia_kg: Matrix3,
}

impl ContactLoad {
    /// No contact.
    pub fn none() -> Self {
        Self {
            wrench: Wrench::zero(),
            inertia_kg: Matrix3::zeros(),
            point_in_tip_m: Vector3::zeros(),
            links: Vec::new(),
        }
    }
}

/// Adds a pushed mass `m` (3 × 3, kg) acting at a point with translational Jacobian `jv`
/// (3 × n, column-major) to the step's matrix `a` (n × n): `a += Jᵀ m J`.
fn add_point_mass(a: &mut [f64], jv: &[f64], m: &Matrix3) {
    let n = jv.len() / 3;
    let col = |i: usize| Vector3::new(jv[3 * i], jv[3 * i + 1], jv[3 * i + 2]);
    for i in 0..n {
        let mji = m * col(i);
        for j in 0..n {
            a[i * n + j] += col(j).dot(&mji);
        }
    }
}

/// The arm plant.
#[derive(Clone, Debug)]
pub struct ArmPlant {
    chain: Chain,
    kernel: ChainKernel,
    frames: Frames,
    armature_kg_m2: Vec<f64>,
    friction: FrictionModel,
    lower_rad: Vec<f64>,
    upper_rad: Vec<f64>,
    q_rad: Vec<f64>,
    qd_rad_s: Vec<f64>,
    qdd_rad_s2: Vec<f64>,
    /// Dahl bristle deflection per joint, rad (|z| ≤ ε).
    bristle_rad: Vec<f64>,
    /// Per joint, the fraction of the transmitted (motor) torque added to its Coulomb level.
    load_friction: Vec<f64>,
    /// Each joint's motor torque in the last step, N·m.
    last_drive_nm: Vec<f64>,
    t_secs: f64,
}

impl ArmPlant {
    /// A plant of `chain` with `armature_kg_m2` per joint and `friction`, at rest at `q_rad`.
    /// Fails if a vector does not have one entry per joint.
    pub fn new(
        chain: Chain,
        armature_kg_m2: Vec<f64>,
        friction: FrictionModel,
        q_rad: &[f64],
    ) -> Result<Self> {
        let n = chain.dof();
        for (what, got) in [
            ("armature_kg_m2", armature_kg_m2.len()),
            ("friction joints", friction.dof()),
            ("q_rad", q_rad.len()),
        ] {
            if got != n {
                return Err(Error::DimensionMismatch {
                    what,
                    expected: n,
                    got,
                });
            }
        }
        let limits = chain.limits();
        let kernel = ChainKernel::new(&chain)?;
        let frames = kernel.frames(q_rad);
        Ok(Self {
            kernel,
            frames,
            lower_rad: limits.joints.iter().map(|j| j.lower_rad).collect(),
            upper_rad: limits.joints.iter().map(|j| j.upper_rad).collect(),
            chain,
            armature_kg_m2,
            friction,
            q_rad: q_rad.to_vec(),
            qd_rad_s: vec![0.0; n],
            qdd_rad_s2: vec![0.0; n],
            bristle_rad: vec![0.0; n],
            load_friction: vec![0.0; n],
            last_drive_nm: vec![0.0; n],
            t_secs: 0.0,
        })
    }

    /// Makes each joint's Coulomb level grow with the torque its gearbox transmits:
    /// `Fc + fraction_j · |τ_motor|` (a geared actuator's load-dependent friction; 0, the default,
    /// is the load-independent model of [`crate::friction`]). One fraction per joint; a missing
    /// entry is 0.
    pub fn set_load_friction(&mut self, fractions: &[f64]) {
        for (j, f) in self.load_friction.iter_mut().enumerate() {
            *f = fractions.get(j).copied().unwrap_or(0.0);
        }
    }

    /// The plant model.
    pub fn chain(&self) -> &Chain {
        &self.chain
    }

    /// The friction model.
    pub fn friction(&self) -> &FrictionModel {
        &self.friction
    }

    /// The armature per joint, kg·m².
    pub fn armature_kg_m2(&self) -> &[f64] {
        &self.armature_kg_m2
    }

    /// True joint positions, rad.
    pub fn q_rad(&self) -> &[f64] {
        &self.q_rad
    }

    /// True joint velocities, rad/s.
    pub fn qd_rad_s(&self) -> &[f64] {
        &self.qd_rad_s
    }

    /// Joint accelerations of the last step, rad/s².
    pub fn qdd_rad_s2(&self) -> &[f64] {
        &self.qdd_rad_s2
    }

    /// Plant time, s.
    pub fn t_secs(&self) -> f64 {
        self.t_secs
    }

    /// Sets the presliding state of each joint as a fraction of ε in [−1, 1] (values outside are
    /// clamped): the friction torque each joint holds at rest, as a fraction of its Coulomb level.
    pub fn set_presliding_state(&mut self, fractions: &[f64]) {
        for (z, f) in self.bristle_rad.iter_mut().zip(fractions) {
            *z = f.clamp(-1.0, 1.0) * PRESLIDING_RAD;
        }
    }

    /// The Coulomb friction torque each joint holds now (the Dahl state), N·m.
    pub fn coulomb_torques_nm(&self) -> Vec<f64> {
        let s = self.friction.drift().scale(self.t_secs);
        self.friction
            .joints()
            .iter()
            .zip(&self.bristle_rad)
            .zip(&self.last_drive_nm)
            .zip(&self.load_friction)
            .map(|(((f, z), tau), load)| s * (f.coulomb_nm + load * tau.abs()) * z / PRESLIDING_RAD)
            .collect()
    }

    /// The tip pose at the current position (base frame).
    pub fn tip_pose(&self) -> Isometry3 {
        self.kernel.tip_pose(&self.frames)
    }

    /// Adds the link contacts to the step's system: their generalised forces to `rhs` (times
    /// h, as the other torques) and the pushed masses, through each contact point's Jacobian, to
    /// the matrix `a` (as the end effector's added mass).
    fn add_link_loads(&self, links: &[LinkLoad], h_secs: f64, a: &mut [f64], rhs: &mut [f64]) {
        let n = self.chain.dof();
        for l in links {
            let mut tau = [0.0; KERNEL_MAX_DOF];
            self.kernel.body_wrench_torques(
                &self.frames,
                l.body,
                &l.point_m,
                &l.force_n,
                &l.torque_nm,
                &mut tau[..n],
            );
            for j in 0..n {
                rhs[j] += h_secs * tau[j];
            }
            if l.inertia_kg.norm_squared() == 0.0 {
                continue;
            }
            let mut jv = [0.0; 3 * KERNEL_MAX_DOF];
            self.kernel.body_jacobian_translational(
                &self.frames,
                l.body,
                &l.point_m,
                &mut jv[..3 * n],
            );
            add_point_mass(a, &jv[..3 * n], &l.inertia_kg);
        }
    }

    /// The pose of moving body `i` at the current position (base frame).
    pub fn link_pose(&self, i: usize) -> Isometry3 {
        self.kernel.link_pose(&self.frames, i)
    }

    /// Advances by `h_secs` under the motor `drives` (one per joint), `gravity` (m/s², base
    /// frame) and the scene's `contact`. Fails if `drives` has the wrong length or the step's
    /// matrix is not positive definite (a degenerate model).
    pub fn step(
        &mut self,
        drives: &[JointDrive],
        gravity: &Vector3,
        contact: &ContactLoad,
        h_secs: f64,
    ) -> Result<()> {
        let n = self.chain.dof();
        if drives.len() != n {
            return Err(Error::DimensionMismatch {
                what: "drives",
                expected: n,
                got: drives.len(),
            });
        }
        let q = &self.q_rad;
        let qd = &self.qd_rad_s;
        let has_contact = contact.wrench.force_n.norm_squared() > 0.0
            || contact.wrench.torque_nm.norm_squared() > 0.0;
        let wrench = has_contact.then_some(&contact.wrench);
        let mut bias = [0.0; KERNEL_MAX_DOF];
        self.kernel
            .bias(&self.frames, qd, gravity, wrench, &mut bias[..n]);
        let mut a = [0.0; KERNEL_MAX_DOF * KERNEL_MAX_DOF];
        self.kernel.mass_matrix(&self.frames, &mut a[..n * n]);
        let mut rhs = [0.0; KERNEL_MAX_DOF];
        let scale = self.friction.drift().scale(self.t_secs);
        let mut bristle_div = [1.0; KERNEL_MAX_DOF];
        for j in 0..n {
            let fj = &self.friction.joints()[j];
            let v = qd[j];
            // Dahl: z' = (z + h v') / d with d = 1 + h|v|/ε, so τ_c' = σ0 (z + h v + h Δ) / d.
            let coulomb = fj.coulomb_nm + self.load_friction[j] * drives[j].tau_nm.abs();
            let sigma0 = scale * coulomb / PRESLIDING_RAD;
            let d = 1.0 + h_secs * v.abs() / PRESLIDING_RAD;
            bristle_div[j] = d;
            let z_pred = self.bristle_rad[j] + h_secs * v;
            let tau_f = sigma0 * z_pred / d + scale * fj.viscous_nm_s_rad * v + fj.offset_nm;
            // Implicit parts: the viscous slope (damping) and the bristle spring (stiffness σ0/d,
            // entering like the motors' kp below through `k`).
            let d_f = scale * fj.viscous_nm_s_rad;
            let k_bristle = sigma0 / d;
            // End stops: a stiff spring and damper beyond the limits.
            let over = if q[j] > self.upper_rad[j] {
                q[j] - self.upper_rad[j]
            } else if q[j] < self.lower_rad[j] {
                q[j] - self.lower_rad[j]
            } else {
                0.0
            };
            let (k_s, c_s) = if over != 0.0 {
                (END_STOP_STIFFNESS_NM_RAD, END_STOP_DAMPING_NM_S_RAD)
            } else {
                (0.0, 0.0)
            };
            let tau_stop = -k_s * over - c_s * v;
            let dr = &drives[j];
            let k = dr.stiffness_nm_rad + k_s;
            a[j * n + j] += self.armature_kg_m2[j]
                + h_secs * (dr.damping_nm_s_rad + d_f + c_s)
                + h_secs * h_secs * (k + k_bristle);
            // The bristle's h·v term is already in `tau_f` (z_pred); only Δ is implicit for it.
            rhs[j] = h_secs * (dr.tau_nm + tau_stop - tau_f - bias[j]) - h_secs * h_secs * k * v;
        }
        self.add_link_loads(&contact.links, h_secs, &mut a[..n * n], &mut rhs[..n]);
        if has_contact && contact.inertia_kg.norm_squared() > 0.0 {
            let mut jv = [0.0; 3 * KERNEL_MAX_DOF];
            self.kernel.jacobian_translational(
                &self.frames,
                &contact.point_in_tip_m,
                &mut jv[..3 * n],
            );
            add_point_mass(&mut a[..n * n], &jv[..3 * n], &contact.inertia_kg);
        }
        if !cholesky_solve(&mut a[..n * n], n, &mut rhs[..n]) {
            return Err(Error::InvalidParameter {
                name: "plant step matrix",
                value: f64::NAN,
                expected: "a positive definite mass matrix",
            });
        }
        for (last, d) in self.last_drive_nm.iter_mut().zip(drives) {
            *last = d.tau_nm;
        }
        for j in 0..n {
            self.qdd_rad_s2[j] = rhs[j] / h_secs;
            self.qd_rad_s[j] += rhs[j];
            self.q_rad[j] += h_secs * self.qd_rad_s[j];
            let z = (self.bristle_rad[j] + h_secs * self.qd_rad_s[j]) / bristle_div[j];
            self.bristle_rad[j] = z.clamp(-PRESLIDING_RAD, PRESLIDING_RAD);
        }
        self.frames = self.kernel.frames(&self.q_rad);
        self.t_secs += h_secs;
        Ok(())
    }

    /// The friction torque each joint loses at the current velocity, N·m (for ground truth).
    pub fn friction_torques_nm(&self) -> Vec<f64> {
        let mut out = vec![0.0; self.chain.dof()];
        self.friction
            .torques_nm(&self.qd_rad_s, self.t_secs, &mut out);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::RobotKind;
    use crate::friction::{JointFriction, ThermalDrift};
    use copre_robot::models::arx_l5;

    fn frictionless(n: usize) -> FrictionModel {
        FrictionModel::new(
            vec![
                JointFriction {
                    coulomb_nm: 0.0,
                    tanh_slope_s_rad: 1.0,
                    viscous_nm_s_rad: 0.0,
                    offset_nm: 0.0,
                };
                n
            ],
            ThermalDrift::NONE,
        )
    }

    #[test]
    fn a_passive_arm_conserves_energy_over_a_short_swing() {
        // No motors, no friction: total energy drifts by the integrator only (semi-implicit
        // Euler is symplectic for the explicit part; at 1 kHz the drift over 0.25 s is < 1 %).
        let chain = arx_l5().unwrap();
        let n = chain.dof();
        let q0 = [0.0, 1.0, 1.2, 0.3, 0.2, 0.1];
        let mut p = ArmPlant::new(chain.clone(), vec![0.0; n], frictionless(n), &q0).unwrap();
        let g = Vector3::new(0.0, 0.0, -9.81);
        let energy = |p: &ArmPlant| {
            p.chain().kinetic_energy(p.q_rad(), p.qd_rad_s())
                + p.chain().potential_energy(p.q_rad(), &g)
        };
        let e0 = energy(&p);
        let drives = vec![JointDrive::ZERO; n];
        let mut max_ke: f64 = 0.0;
        // 0.25 s: the swing reaches no end stop yet.
        for _ in 0..250 {
            p.step(&drives, &g, &ContactLoad::none(), 0.001).unwrap();
            max_ke = max_ke.max(p.chain().kinetic_energy(p.q_rad(), p.qd_rad_s()));
        }
        let drift = (energy(&p) - e0).abs();
        assert!(max_ke > 0.1, "the arm must swing ({max_ke} J)");
        assert!(
            drift < 0.01 * max_ke,
            "energy drift {drift} J of {max_ke} J"
        );
    }

    #[test]
    fn a_stiff_pd_on_a_light_joint_is_stable_and_holds() {
        // kp 1000 N·m/rad on joint 6 (inertia ~1e-3 kg·m²): ω·h ≈ 1, explicitly marginal; the
        // implicit step must converge to the setpoint without oscillating up.
        let chain = arx_l5().unwrap();
        let n = chain.dof();
        let q0 = [0.0, 1.0, 1.2, 0.3, 0.2, 0.0];
        let mut p = ArmPlant::new(
            chain.clone(),
            vec![0.0; n],
            FrictionModel::sample(RobotKind::Arx, 1),
            &q0,
        )
        .unwrap();
        let g = Vector3::new(0.0, 0.0, -9.81);
        for _ in 0..2000 {
            let grav = p.chain().gravity_torques(p.q_rad(), &g);
            let drives: Vec<JointDrive> = (0..n)
                .map(|j| {
                    let target = if j == 5 { 0.5 } else { q0[j] };
                    let (kp, kd) = if j == 5 { (1000.0, 2.0) } else { (200.0, 5.0) };
                    JointDrive {
                        tau_nm: kp * (target - p.q_rad()[j]) - kd * p.qd_rad_s()[j] + grav[j],
                        stiffness_nm_rad: kp,
                        damping_nm_s_rad: kd,
                    }
                })
                .collect();
            p.step(&drives, &g, &ContactLoad::none(), 0.001).unwrap();
        }
        // Within friction/kp of the target (Coulomb ≤ 0.14 N·m, offset ≤ 0.02: < 1 mrad).
        assert!((p.q_rad()[5] - 0.5).abs() < 2e-3, "{:?}", p.q_rad());
        assert!(
            p.qd_rad_s().iter().all(|v| v.abs() < 1e-3),
            "{:?}",
            p.qd_rad_s()
        );
    }

    #[test]
    fn exact_gravity_feed_forward_holds_every_joint() {
        // MIT-style PD around q0 with the plant's own gravity as feed-forward: the only error left
        // is friction's offset over kp (< 1 mrad).
        let chain = copre_robot::models::arx_l5_official().unwrap();
        let n = chain.dof();
        let q0 = [0.0, 0.88, 0.66, -1.08, 0.0, 0.0];
        let g = Vector3::new(0.0, 0.0, -9.81);
        let ff = chain.gravity_torques(&q0, &g);
        let mut p = ArmPlant::new(
            chain,
            crate::sim_arm::armature_kg_m2(RobotKind::Arx),
            FrictionModel::sample(RobotKind::Arx, 3),
            &q0,
        )
        .unwrap();
        let kp = [80.0, 70.0, 70.0, 12.7, 12.7, 8.5];
        let kd = [2.0, 2.0, 2.0, 0.42, 0.42, 0.3];
        for _ in 0..3000 {
            let drives: Vec<JointDrive> = (0..n)
                .map(|j| JointDrive {
                    tau_nm: kp[j] * (q0[j] - p.q_rad()[j]) - kd[j] * p.qd_rad_s()[j] + ff[j],
                    stiffness_nm_rad: kp[j],
                    damping_nm_s_rad: kd[j],
                })
                .collect();
            p.step(&drives, &g, &ContactLoad::none(), 0.001).unwrap();
        }
        for (j, (q, want)) in p.q_rad().iter().zip(q0).enumerate() {
            assert!((q - want).abs() < 5e-3, "joint {j}: {:?}", p.q_rad());
        }
    }

    /// The torque a slow sweep of a gravity-loaded joint needs going up and coming down differs
    /// by twice the Coulomb level: with load-dependent friction 0.2 that band widens by about
    /// 2 × 0.2 × |τ| (the joint's gravity torque), within 25 % (measured on joint 3, holding
    /// 5.06 N·m: 0.90 → 2.92 N·m, +2.02 against +2.02 expected).
    #[test]
    fn load_dependent_friction_widens_the_hysteresis_by_the_load() {
        let chain = copre_robot::models::arx_l5_official().unwrap();
        let n = chain.dof();
        let q0 = [0.0, 0.88, 0.66, -1.08, 0.0, 0.0];
        let g = Vector3::new(0.0, 0.0, -9.81);
        let joint = 2;
        let band = |fraction: f64| {
            let mut p = ArmPlant::new(
                chain.clone(),
                crate::sim_arm::armature_kg_m2(RobotKind::Arx),
                FrictionModel::sample(RobotKind::Arx, 3),
                &q0,
            )
            .unwrap();
            p.set_load_friction(&[fraction; 6]);
            let kp = [80.0, 70.0, 70.0, 12.7, 12.7, 8.5];
            let kd = [2.0, 2.0, 2.0, 0.42, 0.42, 0.3];
            let (amp, w) = (0.1, std::f64::consts::TAU / 4.0);
            let (mut up, mut down, mut load) = (Vec::new(), Vec::new(), 0.0);
            for k in 0..8000 {
                let t = k as f64 * 0.001;
                let mut target = q0;
                target[joint] += amp * (w * t).sin();
                let ff = chain.gravity_torques(&target, &g);
                let drives: Vec<JointDrive> = (0..n)
                    .map(|j| JointDrive {
                        tau_nm: kp[j] * (target[j] - p.q_rad()[j]) - kd[j] * p.qd_rad_s()[j]
                            + ff[j],
                        stiffness_nm_rad: kp[j],
                        damping_nm_s_rad: kd[j],
                    })
                    .collect();
                // The second period, near the middle of the sweep (|sin| < 0.2).
                if t >= 4.0 && (w * t).sin().abs() < 0.2 {
                    let residual = drives[joint].tau_nm - ff[joint];
                    if (w * t).cos() > 0.0 {
                        up.push(residual);
                    } else {
                        down.push(residual);
                    }
                    load = ff[joint].abs();
                }
                p.step(&drives, &g, &ContactLoad::none(), 0.001).unwrap();
            }
            let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
            (mean(&up) - mean(&down), load)
        };
        let (plain, load) = band(0.0);
        let (loaded, _) = band(0.2);
        let expected = 2.0 * 0.2 * load;
        assert!(load > 1.0, "joint {joint} carries {load} N·m");
        assert!(
            ((loaded - plain) - expected).abs() < 0.25 * expected,
            "band {plain:.3} → {loaded:.3} N·m, expected +{expected:.3}"
        );
    }

    #[test]
    fn small_cholesky_solves_a_known_system() {
        // A = [[4, 2, 0], [2, 5, 1], [0, 1, 3]], x = [1, −1, 2] → b = A x = [2, −1, 5].
        let mut a = [4.0, 2.0, 0.0, 2.0, 5.0, 1.0, 0.0, 1.0, 3.0];
        let mut b = [2.0, -1.0, 5.0];
        assert!(cholesky_solve(&mut a, 3, &mut b));
        for (x, want) in b.iter().zip([1.0, -1.0, 2.0]) {
            assert!((x - want).abs() < 1e-12, "{b:?}");
        }
        let mut not_pd = [1.0, 2.0, 2.0, 1.0];
        assert!(!cholesky_solve(&mut not_pd, 2, &mut [1.0, 1.0]));
    }

    #[test]
    fn end_stops_hold_a_falling_joint() {
        let chain = arx_l5().unwrap();
        let n = chain.dof();
        // Joint 2 at 0.05 rad above its lower limit with no motor: gravity drives it down.
        let q0 = [0.0, 0.0, 1.6, 0.0, 0.0, 0.0];
        let mut p = ArmPlant::new(chain, vec![0.032; n], frictionless(n), &q0).unwrap();
        let g = Vector3::new(0.0, 0.0, -9.81);
        let drives = vec![JointDrive::ZERO; n];
        for _ in 0..3000 {
            p.step(&drives, &g, &ContactLoad::none(), 0.001).unwrap();
        }
        let lim = p.chain().limits();
        for (q, l) in p.q_rad().iter().zip(&lim.joints) {
            assert!(
                *q > l.lower_rad - 0.1 && *q < l.upper_rad + 0.1,
                "{q} vs {l:?}"
            );
        }
        assert!(
            p.step(&drives[..3], &g, &ContactLoad::none(), 0.001)
                .is_err()
        );
    }
}
