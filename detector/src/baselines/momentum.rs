//! De Luca's generalised-momentum observer on the nominal model (De Luca & Mattone 2005; the
//! detector model-based users reach for; not in the paper):
//! `r = K_O (p − ∫(τ_m − τ_f + Cᵀq̇ − g + r) dt − p₀)`, `p = M(q) q̇`, which converges to the
//! external joint torque `τ_ext = Jᵀ w_env` with first-order dynamics of gain K_O.
//!
//! Discretisation at the sample times: the known part `u = τ_m − τ_f(q̇) + Cᵀq̇ − g` is integrated
//! with the trapezoidal rule; the `r` term implicitly, `r_k = K(p_k − p₀ − I_k − S_{k−1}) / (1 +
//! K Δt_k)`, `S_k = S_{k−1} + r_k Δt_k`, stable for any `K Δt`. `Cᵀq̇ = Ṁq̇ − Cq̇` with Ṁ by a
//! central difference of M along q̇ ([`crate::baselines::nominal`]).
//!
//! So that streaming equals batch bit for bit, the observer runs over a fixed window of the last
//! W samples from `r = 0` at the window's start (no state between calls): with `W·Δt ≥ 1 s =
//! 20/K_O` the start's transient is below e⁻²⁰. The predictor reports `τ̂ = τ_m + r`, so that the
//! residual `τ_m − τ̂ = −r = −Jᵀw_env` has CoPRE's sign; the score is the unweighted Jacobian fit.

use copre_robot::{Chain, Sample};
use serde::{Deserialize, Serialize};

use crate::baselines::dynamics::{friction_of, window_samples};
use crate::baselines::nominal::{
    JointFriction, Nominal, check_nominal, default_gravity, model_sizes, model_window,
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

/// The observer's settings.
#[derive(Clone, Debug, PartialEq)]
pub struct ObserverSettings {
    /// K_O, 1/s (20 = 1/(0.05 s)).
    pub gain_per_s: f64,
    /// The window the observer runs over, s (1.0 = 20/K_O).
    pub window_secs: f64,
}

impl Default for ObserverSettings {
    fn default() -> Self {
        Self {
            gain_per_s: 20.0,
            window_secs: 1.0,
        }
    }
}

/// What a momentum-observer model folder stores.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObserverArchitecture {
    /// The joint count.
    pub joints: usize,
    /// W, the samples the observer runs over.
    pub history: usize,
    /// K_O, 1/s.
    pub gain_per_s: f64,
    /// Joint friction of the nominal model.
    pub friction: Vec<JointFriction>,
    /// Gravity in the base frame, m/s².
    pub gravity_m_s2: [f64; 3],
}

impl ObserverArchitecture {
    /// The window: W samples, no horizon, no exclusion.
    pub fn window_spec(&self) -> WindowSpec {
        model_window(self.history)
    }

    /// `(field, stored, expected)` sizes for `joints` joints.
    pub fn sizes(&self, joints: usize) -> Vec<(&'static str, usize, usize)> {
        model_sizes(self.joints, &self.friction, joints)
    }
}

/// The momentum observer as a torque predictor.
#[derive(Clone, Debug)]
pub struct MomentumPredictor {
    arch: ObserverArchitecture,
    nominal: Nominal,
}

/// The per-sample terms: momentum p and the known part u of ṗ.
struct Terms {
    p: Vec<f64>,
    u: Vec<f64>,
}

impl MomentumPredictor {
    /// The observer of `arch` for `chain` (the model folder's).
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] for a friction list that does not fit, a window under two
    /// samples or a gain that is not positive.
    pub fn new(arch: ObserverArchitecture, chain: &Chain) -> Result<Self> {
        check_nominal(&arch.friction, &arch.gravity_m_s2, chain.dof())?;
        if arch.history < 2 || !(arch.gain_per_s.is_finite() && arch.gain_per_s > 0.0) {
            return Err(Error::InvalidConfig {
                field: "architecture.gain_per_s",
                message: "the observer needs a positive gain and a window of two samples"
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
    pub fn architecture(&self) -> &ObserverArchitecture {
        &self.arch
    }

    fn terms(&self, s: &Sample) -> Terms {
        let (q, qd) = (&s.state.q_rad, &s.state.qd_rad_s);
        let ct = self.nominal.coriolis_t_qd(q, qd);
        let g = self.nominal.gravity_nm(q);
        let f = self.nominal.friction_nm(qd);
        let u = (0..q.len())
            .map(|j| s.state.tau_nm[j] - f[j] + ct[j] - g[j])
            .collect();
        Terms {
            p: self.nominal.momentum(q, qd),
            u,
        }
    }

    /// The observer output r at the last of the window `w` with its terms `terms`.
    fn observe(&self, w: &[Sample], terms: &[&Terms]) -> Vec<f64> {
        let k_o = self.arch.gain_per_s;
        let d = self.arch.joints;
        let p0 = &terms[0].p;
        let (mut int_u, mut int_r, mut r) = (vec![0.0; d], vec![0.0; d], vec![0.0; d]);
        for k in 1..w.len() {
            let dt = w[k].state.t_secs - w[k - 1].state.t_secs;
            let (a, b) = (terms[k - 1], terms[k]);
            for (j, rj) in r.iter_mut().enumerate() {
                int_u[j] += 0.5 * (a.u[j] + b.u[j]) * dt;
                *rj = k_o * (b.p[j] - p0[j] - int_u[j] - int_r[j]) / (1.0 + k_o * dt);
                int_r[j] += *rj * dt;
            }
        }
        r
    }

    fn finish(&self, s: &Sample, r: &[f64]) -> Vec<f64> {
        s.state.tau_nm.iter().zip(r).map(|(t, r)| t + r).collect()
    }
}

impl TorquePredictor for MomentumPredictor {
    fn name(&self) -> &str {
        "momentum-observer"
    }

    fn window_spec(&self) -> WindowSpec {
        self.arch.window_spec()
    }

    fn joints(&self) -> usize {
        self.arch.joints
    }

    fn predict_torque_batch(&self, run: &[Sample], ends: &[usize]) -> Result<Vec<Vec<f64>>> {
        let span = self.arch.history;
        for &t in ends {
            check_window(run, t, span, self.arch.joints)?;
        }
        // Each sample's terms once; a window then only runs the recursion.
        let mut cache: Vec<Option<Terms>> = (0..run.len()).map(|_| None).collect();
        let mut out = Vec::with_capacity(ends.len());
        for &t in ends {
            for i in t + 1 - span..=t {
                if cache[i].is_none() {
                    cache[i] = Some(self.terms(&run[i]));
                }
            }
            let terms: Vec<&Terms> = cache[t + 1 - span..=t].iter().flatten().collect();
            let r = self.observe(&run[t + 1 - span..=t], &terms);
            out.push(self.finish(&run[t], &r));
        }
        Ok(out)
    }

    fn predict_torque_one(&mut self, recent: &[Sample]) -> Result<Vec<f64>> {
        let span = self.arch.history;
        let (w, t) = tail(recent, span);
        check_window(w, t, span, self.arch.joints)?;
        let owned: Vec<Terms> = w.iter().map(|s| self.terms(s)).collect();
        let terms: Vec<&Terms> = owned.iter().collect();
        let r = self.observe(w, &terms);
        Ok(self.finish(&w[t], &r))
    }
}

/// Builds the observer for the training runs' robot and fits b and σ on them.
pub(crate) fn train_momentum(
    train: &[RunData],
    val: &[RunData],
    cfg: &MethodConfig,
    kind: RobotKind,
    chain: &Chain,
) -> Result<Fitted> {
    let (_, period, joints) = run_facts(train)?;
    let arch = ObserverArchitecture {
        joints,
        history: window_samples(cfg.observer.window_secs, period)?,
        gain_per_s: cfg.observer.gain_per_s,
        friction: friction_of(&cfg.nominal, kind, joints),
        gravity_m_s2: default_gravity(),
    };
    check_sets(train, val, arch.window_spec())?;
    let p = MomentumPredictor::new(arch, chain)?;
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
        predictor: MethodPredictor::Momentum(p),
        normalizer,
        residual,
    })
}
