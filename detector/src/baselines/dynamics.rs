//! The nominal inverse-dynamics baseline (paper §Baselines): `τ̂ = M(q) q̈̂ + c(q, q̇) + g(q) +
//! τ_f(q̇)` from the model folder's URDF chain, with the acceleration from the measured velocity
//! causally filtered with a 0.10 s time constant and a backward difference.
//!
//! The filter is the first-order low pass `v̄_k = v̄_{k−1} + α_k (q̇_k − v̄_{k−1})`,
//! `α_k = Δt_k / (T + Δt_k)` with `Δt_k` from the sample timestamps, and `q̈̂_k = (v̄_k − v̄_{k−1}) /
//! Δt_k`. So that streaming equals batch bit for bit, the filter runs over a fixed window of the
//! last W samples from its start (`v̄` starts at the window's first measured velocity): with
//! `W·Δt ≥ 1 s = 10 T` the start's transient is below e⁻¹⁰ ≈ 5·10⁻⁵ of it, and the predictor has
//! no state. The velocity and friction terms use the measured q̇ at t. No training: b and σ are
//! taken on the training runs as for CoPRE; the score is the unweighted Jacobian fit.

use copre_robot::{Chain, Sample};
use serde::{Deserialize, Serialize};

use crate::baselines::nominal::{
    JointFriction, Nominal, check_nominal, default_gravity, model_sizes, model_window,
    nominal_friction,
};
use crate::data::WindowSpec;
use crate::dataset::RunData;
use crate::families::common::{
    check_sets, check_window, fit_normalizer, residual_stats, summary, tail, torque_loss,
};
use crate::method::{Fitted, MethodConfig, RobotKind, run_facts};
use crate::method_predictor::MethodPredictor;
use crate::predictor::TorquePredictor;
use crate::{Error, Result};

/// The settings of the nominal model (dynamics baseline and momentum observer).
#[derive(Clone, Debug, PartialEq)]
pub struct NominalSettings {
    /// The velocity filter's time constant T, s (0.10).
    pub filter_tau_secs: f64,
    /// The window the filter runs over, s (1.0 = 10 T).
    pub window_secs: f64,
    /// Joint friction; `None` takes the robot's nominal values (ARX none, G1 unitree_mujoco's).
    pub friction: Option<Vec<JointFriction>>,
}

impl Default for NominalSettings {
    fn default() -> Self {
        Self {
            filter_tau_secs: 0.10,
            window_secs: 1.0,
            friction: None,
        }
    }
}

/// What a dynamics model folder stores.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NominalArchitecture {
    /// The joint count.
    pub joints: usize,
    /// W, the samples the filter runs over.
    pub history: usize,
    /// T, s.
    pub filter_tau_secs: f64,
    /// Joint friction.
    pub friction: Vec<JointFriction>,
    /// Gravity in the base frame, m/s².
    pub gravity_m_s2: [f64; 3],
}

impl NominalArchitecture {
    /// The window: W samples, no horizon, no exclusion.
    pub fn window_spec(&self) -> WindowSpec {
        model_window(self.history)
    }

    /// `(field, stored, expected)` sizes for `joints` joints.
    pub fn sizes(&self, joints: usize) -> Vec<(&'static str, usize, usize)> {
        model_sizes(self.joints, &self.friction, joints)
    }
}

/// The samples of a window of `window_secs` at `period_secs` (at least 2).
pub(crate) fn window_samples(window_secs: f64, period_secs: f64) -> Result<usize> {
    if !(window_secs.is_finite() && window_secs > 0.0 && period_secs > 0.0) {
        return Err(Error::InvalidConfig {
            field: "window_secs",
            message: format!("{window_secs} s is not a positive window"),
        });
    }
    Ok(((window_secs / period_secs).ceil() as usize + 1).max(2))
}

/// The inverse-dynamics predictor.
#[derive(Clone, Debug)]
pub struct DynamicsPredictor {
    arch: NominalArchitecture,
    nominal: Nominal,
}

impl DynamicsPredictor {
    /// The predictor of `arch` for `chain` (the model folder's).
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] for a friction list that does not fit the chain, a window under
    /// two samples or a time constant that is not positive.
    pub fn new(arch: NominalArchitecture, chain: &Chain) -> Result<Self> {
        check_nominal(&arch.friction, &arch.gravity_m_s2, chain.dof())?;
        if arch.history < 2 || !(arch.filter_tau_secs.is_finite() && arch.filter_tau_secs > 0.0) {
            return Err(Error::InvalidConfig {
                field: "architecture.filter_tau_secs",
                message: "the filter needs a positive time constant and a window of two samples"
                    .to_owned(),
            });
        }
        let [x, y, z] = arch.gravity_m_s2;
        Ok(Self {
            nominal: Nominal {
                chain: chain.clone(),
                gravity: copre_robot::math::Vector3::new(x, y, z),
                friction: arch.friction.clone(),
            },
            arch,
        })
    }

    /// What the model folder stores.
    pub fn architecture(&self) -> &NominalArchitecture {
        &self.arch
    }

    /// The filtered acceleration at the last sample of `w` (the filter run from `w[0]`).
    fn acceleration(&self, w: &[Sample]) -> Vec<f64> {
        let tc = self.arch.filter_tau_secs;
        let mut v = w[0].state.qd_rad_s.clone();
        let mut a = vec![0.0; v.len()];
        for k in 1..w.len() {
            let dt = w[k].state.t_secs - w[k - 1].state.t_secs;
            let alpha = dt / (tc + dt);
            for ((vj, aj), m) in v.iter_mut().zip(&mut a).zip(&w[k].state.qd_rad_s) {
                let prev = *vj;
                *vj = prev + alpha * (m - prev);
                *aj = (*vj - prev) / dt;
            }
        }
        a
    }

    fn one(&self, run: &[Sample], t: usize) -> Result<Vec<f64>> {
        let span = self.arch.history;
        check_window(run, t, span, self.arch.joints)?;
        let w = &run[t + 1 - span..=t];
        let qdd = self.acceleration(w);
        let s = &run[t].state;
        Ok(self.nominal.inverse_dynamics(&s.q_rad, &s.qd_rad_s, &qdd))
    }
}

impl TorquePredictor for DynamicsPredictor {
    fn name(&self) -> &str {
        "inverse-dynamics"
    }

    fn window_spec(&self) -> WindowSpec {
        self.arch.window_spec()
    }

    fn joints(&self) -> usize {
        self.arch.joints
    }

    fn predict_torque_batch(&self, run: &[Sample], ends: &[usize]) -> Result<Vec<Vec<f64>>> {
        ends.iter().map(|&t| self.one(run, t)).collect()
    }

    fn predict_torque_one(&mut self, recent: &[Sample]) -> Result<Vec<f64>> {
        let (w, t) = tail(recent, self.arch.history);
        self.one(w, t)
    }
}

/// The friction of the settings or the robot's nominal one.
pub(crate) fn friction_of(
    s: &NominalSettings,
    kind: RobotKind,
    joints: usize,
) -> Vec<JointFriction> {
    s.friction
        .clone()
        .unwrap_or_else(|| nominal_friction(kind, joints))
}

/// Builds the dynamics baseline for the training runs' robot and fits b and σ on them.
pub(crate) fn train_dynamics(
    train: &[RunData],
    val: &[RunData],
    cfg: &MethodConfig,
    kind: RobotKind,
    chain: &Chain,
) -> Result<Fitted> {
    let (_, period, joints) = run_facts(train)?;
    let s = &cfg.nominal;
    let arch = NominalArchitecture {
        joints,
        history: window_samples(s.window_secs, period)?,
        filter_tau_secs: s.filter_tau_secs,
        friction: friction_of(s, kind, joints),
        gravity_m_s2: default_gravity(),
    };
    check_sets(train, val, arch.window_spec())?;
    let p = DynamicsPredictor::new(arch, chain)?;
    let normalizer = fit_normalizer(train)?;
    let residual = residual_stats(&p, train)?;
    let val_loss = torque_loss(&p, val, &normalizer)?;
    Ok(Fitted {
        summary: summary(
            train,
            val,
            p.window_spec(),
            (0, 0, val_loss),
            cfg.train.seed,
        ),
        predictor: MethodPredictor::Dynamics(p),
        normalizer,
        residual,
    })
}
