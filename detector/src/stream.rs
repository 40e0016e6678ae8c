//! The streaming detector: one call per sample, returning the score, the normalised score, f̂
//! and the decision; and the batch evaluation of a whole run, equal to it sample for sample.
//!
//! Per sample t: the residual `r = τ_t − τ̂_t^(H) − b` (N·m), the translational Jacobian J at
//! the current measured q in the chain's base frame — the world frame for the fixed ARX base
//! (for the G1 arm, the torso frame) — and the score of the configured aggregation (paper Eq. 5:
//! ‖f̂‖ of the noise-weighted damped fit). K consecutive scores at or above γ confirm contact; a
//! lower score resets the decision and the counter.
//!
//! A NaN or infinite value, a vector of the wrong length (a missing joint), a time step above
//! 3× the model's sample period (a gap) or a time that does not increase (a stale or duplicated
//! sample) is a [`Decision::Fault`], never a quiet "no contact"; the history then restarts and
//! the detector warms up again over L + H samples.

use std::collections::VecDeque;

use copre_robot::{Chain, Sample};
use serde::{Deserialize, Serialize};

use crate::artifact::ModelArtifact;
use crate::drift::{BiasState, BiasTracking};
use crate::method_predictor::MethodPredictor;
use crate::predictor::TorquePredictor;
use crate::score::{Aggregation, Damping, ResidualStats, score};
use crate::temporal::{TemporalEvidence, TemporalFilter, TemporalFilterState};
use crate::{Error, Result};

/// A gap is a time step above this many sample periods.
pub const GAP_PERIODS: f64 = 3.0;

/// Why a sample could not be scored.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "fault", rename_all = "kebab-case")]
pub enum FaultKind {
    /// A NaN or infinite value in the time, state or command (its gains and feed-forward
    /// torque included).
    NonFinite,
    /// A vector with another length than the model's joint count.
    MissingJoint {
        /// The model's joint count.
        expected: usize,
        /// The shortest or longest vector's length.
        got: usize,
    },
    /// The time step since the previous sample exceeds the bound.
    Gap {
        /// The time step, s.
        dt_secs: f64,
        /// The bound, s.
        max_secs: f64,
    },
    /// The time did not increase (a stale, duplicated or reordered sample).
    Stale {
        /// The time step, s (≤ 0).
        dt_secs: f64,
    },
    /// The measured torque has not changed by a single bit for `secs` while the commands
    /// moved: a driver that stopped updating its readings (a stale signal is a fault, never a
    /// contact).
    Frozen {
        /// How long the reading has been frozen, s.
        secs: f64,
        /// Which reading.
        signal: FrozenSignal,
    },
    /// One joint's reading stuck for `secs` (unchanged within [`STUCK_TOLERANCE`]) while
    /// that joint's command moved (its torque), or while its own velocity reading said it
    /// moved (its position): one motor that stopped updating.
    StuckJoint {
        /// The joint (0-based).
        joint: usize,
        /// Which reading.
        signal: FrozenSignal,
        /// How long, s.
        secs: f64,
    },
    /// A reading outside what the arm can do: beyond twice the joint's URDF limit (position
    /// by more than 0.5 rad, velocity, effort), a position step faster than that speed, or a
    /// torque step over one sample larger than the effort limit; or a command no controller
    /// of the arm sends (a position or speed beyond those bounds, a negative gain).
    OutOfRange {
        /// The joint (0-based).
        joint: usize,
        /// Which reading.
        signal: RangeSignal,
        /// The value (rad, rad/s, N·m).
        value: f64,
        /// The bound it broke (same unit).
        bound: f64,
    },
    /// The model's score is not finite: an input far outside its training data.
    NonFiniteScore,
}

/// A reading as a person reads it (four decimals at most).
fn reading(x: f64) -> String {
    copre_robot::words::number(x, Some(4))
}

/// Which reading of a [`FaultKind::OutOfRange`] fault.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RangeSignal {
    /// The position, rad.
    Position,
    /// The velocity reading, rad/s.
    Velocity,
    /// The position's change over one sample, as a speed, rad/s.
    PositionStep,
    /// The position's change over one sample as a speed, less the mean of the velocity
    /// readings at its ends, rad/s.
    PositionVersusVelocity,
    /// The torque reading, N·m.
    Torque,
    /// The torque's change over one sample, N·m.
    TorqueStep,
    /// The commanded position, rad.
    CommandPosition,
    /// The commanded velocity, rad/s.
    CommandVelocity,
    /// A command gain (kp, N·m/rad, or kd, N·m·s/rad): a negative gain is no controller's.
    Gain,
}

impl std::fmt::Display for RangeSignal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Position => "position (rad)",
            Self::Velocity => "velocity (rad/s)",
            Self::PositionStep => "position step as a speed (rad/s)",
            Self::PositionVersusVelocity => {
                "position step beyond what its velocity readings show (rad/s)"
            }
            Self::Torque => "torque (N·m)",
            Self::TorqueStep => "torque step over one sample (N·m)",
            Self::CommandPosition => "commanded position (rad)",
            Self::CommandVelocity => "commanded velocity (rad/s)",
            Self::Gain => "command gain kp or kd",
        })
    }
}

/// Which reading of a [`FaultKind::Frozen`] fault stopped changing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[non_exhaustive]
pub enum FrozenSignal {
    /// The torque reading.
    Tau,
    /// The position reading.
    Position,
}

impl std::fmt::Display for FrozenSignal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Tau => "torque",
            Self::Position => "position",
        })
    }
}

/// The fault in words, for logs and summaries.
impl std::fmt::Display for FaultKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::NonFinite => f.write_str("a NaN or infinite value in the sample"),
            Self::MissingJoint { expected, got } => write!(
                f,
                "a sample with {got} values where the model has {expected} joints"
            ),
            Self::Gap { dt_secs, max_secs } => write!(
                f,
                "{:.1} ms since the previous sample, over the {:.1} ms allowed",
                1e3 * dt_secs,
                1e3 * max_secs
            ),
            Self::Stale { dt_secs } => write!(
                f,
                "a sample whose time did not advance ({:.1} ms)",
                1e3 * dt_secs
            ),
            Self::Frozen { secs, signal } => write!(
                f,
                "the measured {signal} has not changed for {secs:.2} s while the commands moved \
                 (a driver that stopped updating)"
            ),
            Self::StuckJoint {
                joint,
                signal,
                secs,
            } => write!(
                f,
                "joint {}'s {signal} reading has not changed for {secs:.2} s while the joint \
                 moved (a motor that stopped updating)",
                joint + 1
            ),
            Self::OutOfRange {
                joint,
                signal,
                value,
                bound,
            } => write!(
                f,
                "joint {}'s {signal} reads {}, beyond the arm's bound {} (a glitch, a wrong \
                 unit or sign, or a model of another arm)",
                joint + 1,
                reading(*value),
                reading(*bound)
            ),
            Self::NonFiniteScore => f.write_str(
                "the model's score is not finite (an input far outside its training data)",
            ),
        }
    }
}

/// The detector's decision at a sample.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Decision {
    /// Fewer than L + H consecutive good samples since the start or the last fault.
    WarmingUp,
    /// Scored, no confirmed contact.
    NoContact,
    /// K consecutive scores at or above γ.
    Contact,
    /// The sample is unusable; the history restarts.
    Fault(FaultKind),
}

/// What the detector reports for one sample.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DetectorOutput {
    /// The sample's time, s.
    pub t_secs: f64,
    /// The score (N for the Jacobian aggregations), when the sample was scored.
    pub score: Option<f64>,
    /// score / γ (threshold 1).
    pub normalized: Option<f64>,
    /// f̂ in the base (world) frame, N, for the Jacobian aggregations.
    pub force_world_n: Option<[f64; 3]>,
    /// The decision.
    pub decision: Decision,
}

/// How long a reading may stay bit-identical while the commands move before it is a
/// [`FaultKind::Frozen`] fault, s (the frozen signal must be flagged within 0.5 s; at the ARX's
/// 31 Hz this is 8 samples, at 500 Hz 125).
pub const FROZEN_SIGNAL_SECS: f64 = 0.25;

/// Tracks whether the torque reading has stopped changing while the commands move.
///
/// Only the torque is watched: a current-derived torque carries the current sensor's noise and
/// never repeats bit for bit while the arm is driven, whereas an encoder legitimately reads the
/// same position for a while when gearbox stiction holds a slowly commanded joint (the
/// simulated ARX does this at the start of every slow move). A driver that stops updating
/// freezes its torque with everything else.
#[derive(Clone, Debug, Default)]
struct Freeze {
    /// The previous sample that passed the other checks.
    prev: Option<Sample>,
    /// While the torque reading repeats: since when the commands have moved (`None`: they
    /// have not moved yet in this run).
    moving_since: Option<Option<f64>>,
}

impl Freeze {
    /// Updates the run with `s` (its time `t`); how long the torque has been frozen while the
    /// commands moved, when that is at least `limit_secs`.
    fn check(&mut self, s: &Sample, t: f64, limit_secs: f64) -> Option<(FrozenSignal, f64)> {
        let verdict = self.prev.as_ref().and_then(|p| {
            let moved =
                p.command.q_rad != s.command.q_rad || p.command.qd_rad_s != s.command.qd_rad_s;
            if p.state.tau_nm != s.state.tau_nm {
                self.moving_since = None;
                return None;
            }
            let since = self.moving_since.get_or_insert(None);
            if moved && since.is_none() {
                *since = Some(p.state.t_secs);
            }
            since
                .filter(|&t0| t - t0 >= limit_secs)
                .map(|t0| (FrozenSignal::Tau, t - t0))
        });
        self.prev = Some(s.clone());
        verdict
    }
}

/// A reading that changes by no more than this (N·m, rad) is unchanged for
/// [`FaultKind::StuckJoint`]: far below any real sensor's resolution, so a value that flickers
/// in its last bits counts as stuck.
pub const STUCK_TOLERANCE: f64 = 1e-6;

/// How long one joint's reading may stay stuck while the joint moves before it is a
/// [`FaultKind::StuckJoint`] fault, s (a live current-derived torque with a few quantisation
/// steps of noise repeats for half a second with a probability below 1e-10).
pub const STUCK_JOINT_SECS: f64 = 0.5;

/// A velocity reading above this means the joint moved, rad/s (over
/// [`STUCK_JOINT_SECS`] the position would change by 0.025 rad, many encoder steps).
const MOVING_RAD_S: f64 = 0.05;

/// One joint's stuck-reading state.
#[derive(Clone, Debug, Default)]
struct JointStuck {
    /// The torque reading the current stretch holds and the joint's command then.
    tau: Option<(f64, f64, f64)>,
    /// Since when the joint's command has moved during that stretch (the time at rest does
    /// not count).
    moving_since: Option<f64>,
    /// The largest torque magnitude read so far (a motor pressing at its saturation holds it).
    max_abs_tau: f64,
    /// While the velocity reading says the joint moves: the position reading at the stretch's
    /// start, since when, the velocity's integral since then and the last sample's time.
    q: Option<PositionStretch>,
}

/// A stretch in which the velocity reading says a joint moves, to compare its position's
/// change with the velocity's integral.
#[derive(Clone, Copy, Debug)]
struct PositionStretch {
    q0: f64,
    since: f64,
    moved_rad: f64,
    last_t: f64,
}

/// A position reading that moves by no more than this (rad, a few encoder counts: 2π/2¹⁴ is
/// 0.38 mrad) plus [`STUCK_POSITION_SHARE`] of what its velocity reading integrates to is
/// stuck: one count of flicker does not hide a stuck encoder.
const STUCK_POSITION_RAD: f64 = 1e-3;

/// The share of the velocity's integral a stuck position may still move by (a velocity in
/// deg/s read as rad/s integrates to 57 × the motion: 1.7 %, which is a unit, not a stuck
/// position).
const STUCK_POSITION_SHARE: f64 = 0.01;

/// The velocity's integral over a stuck stretch before it is a fault, rad: the joint must have
/// moved by many encoder counts by its own velocity reading.
const STUCK_POSITION_MOVED_RAD: f64 = 0.02;

impl JointStuck {
    /// Updates with one joint's reading and command; the stuck signal and for how long, past
    /// the bound.
    fn check(
        &mut self,
        t: f64,
        reading: [f64; 3],
        command: [f64; 2],
    ) -> Option<(FrozenSignal, f64)> {
        let [q, qd, tau] = reading;
        let [q_cmd, qd_cmd] = command;
        self.max_abs_tau = self.max_abs_tau.max(tau.abs());
        let mut verdict = None;
        match self.tau {
            Some((v, c, cd)) if (tau - v).abs() <= STUCK_TOLERANCE => {
                let moved =
                    (q_cmd - c).abs() > STUCK_TOLERANCE || (qd_cmd - cd).abs() > STUCK_TOLERANCE;
                if moved && self.moving_since.is_none() {
                    self.moving_since = Some(t);
                }
                let saturated = tau.abs() >= self.max_abs_tau && tau.abs() > 0.0;
                if let Some(since) = self
                    .moving_since
                    .filter(|s| !saturated && t - s >= STUCK_JOINT_SECS)
                {
                    verdict = Some((FrozenSignal::Tau, t - since));
                }
            }
            _ => {
                self.tau = Some((tau, q_cmd, qd_cmd));
                self.moving_since = None;
            }
        }
        if qd.abs() < MOVING_RAD_S {
            self.q = None;
            return verdict;
        }
        let fresh = PositionStretch {
            q0: q,
            since: t,
            moved_rad: 0.0,
            last_t: t,
        };
        let mut st = self.q.unwrap_or(fresh);
        st.moved_rad += qd * (t - st.last_t);
        st.last_t = t;
        if (q - st.q0).abs() > STUCK_POSITION_RAD + STUCK_POSITION_SHARE * st.moved_rad.abs() {
            // The position follows: a new stretch from here.
            st = fresh;
        } else if verdict.is_none()
            && t - st.since >= STUCK_JOINT_SECS
            && st.moved_rad.abs() >= STUCK_POSITION_MOVED_RAD
        {
            verdict = Some((FrozenSignal::Position, t - st.since));
        }
        self.q = Some(st);
        verdict
    }
}

/// The arm's bounds on what a reading can be, per joint, from the URDF's limits: a position
/// more than [`POSITION_MARGIN_RAD`] outside the limits, a speed or torque above twice its
/// limit plus one unit, a torque step over one sample larger than the limit. Bounds a URDF
/// leaves infinite, zero or absent are not checked.
#[derive(Clone, Debug)]
struct Ranges {
    position: Vec<(f64, f64)>,
    velocity: Vec<f64>,
    torque: Vec<f64>,
    /// The largest torque change over one sample, N·m: the joint's effort limit.
    torque_step: Vec<f64>,
    /// The longest interval over which a torque change counts as one sample's, s (beyond it,
    /// faulty samples lay between, and the torque may have moved legitimately meanwhile).
    step_secs: f64,
}

/// How far a position may read outside its URDF limits before it is out of range, rad (an
/// arm's end stops and calibration offsets lie well inside this).
pub const POSITION_MARGIN_RAD: f64 = 0.5;

impl Ranges {
    fn of(limits: &copre_robot::JointLimits, step_secs: f64) -> Self {
        let bound = |x: f64| {
            if x.is_finite() && x > 0.0 {
                2.0 * x + 1.0
            } else {
                f64::INFINITY
            }
        };
        Self {
            position: limits
                .joints
                .iter()
                .map(|l| {
                    if l.lower_rad.is_finite()
                        && l.upper_rad.is_finite()
                        && l.lower_rad < l.upper_rad
                    {
                        (
                            l.lower_rad - POSITION_MARGIN_RAD,
                            l.upper_rad + POSITION_MARGIN_RAD,
                        )
                    } else {
                        (f64::NEG_INFINITY, f64::INFINITY)
                    }
                })
                .collect(),
            velocity: limits
                .joints
                .iter()
                .map(|l| bound(l.velocity_rad_s))
                .collect(),
            torque: limits.joints.iter().map(|l| bound(l.effort_nm)).collect(),
            torque_step: limits
                .joints
                .iter()
                .map(|l| {
                    if l.effort_nm.is_finite() && l.effort_nm > 0.0 {
                        l.effort_nm
                    } else {
                        f64::INFINITY
                    }
                })
                .collect(),
            step_secs,
        }
    }

    /// The first reading of `s` out of range (`prev`: the previous good sample, for the step).
    fn check(&self, s: &Sample, prev: Option<&Sample>) -> Option<FaultKind> {
        let st = &s.state;
        for j in 0..self.torque.len().min(st.q_rad.len()) {
            let out = |signal, value: f64, bound: f64| FaultKind::OutOfRange {
                joint: j,
                signal,
                value,
                bound,
            };
            let (lo, hi) = self.position[j];
            if !(lo..=hi).contains(&st.q_rad[j]) {
                let bound = if st.q_rad[j] < lo { lo } else { hi };
                return Some(out(RangeSignal::Position, st.q_rad[j], bound));
            }
            if st.qd_rad_s[j].abs() > self.velocity[j] {
                return Some(out(RangeSignal::Velocity, st.qd_rad_s[j], self.velocity[j]));
            }
            if st.tau_nm[j].abs() > self.torque[j] {
                return Some(out(RangeSignal::Torque, st.tau_nm[j], self.torque[j]));
            }
            // The command: what no controller of this arm sends.
            let c = &s.command;
            if let Some(&q) = c.q_rad.get(j)
                && !(lo..=hi).contains(&q)
            {
                let bound = if q < lo { lo } else { hi };
                return Some(out(RangeSignal::CommandPosition, q, bound));
            }
            if let Some(&v) = c.qd_rad_s.get(j)
                && v.abs() > self.velocity[j]
            {
                return Some(out(RangeSignal::CommandVelocity, v, self.velocity[j]));
            }
            if let Some(&g) = [c.kp.get(j), c.kd.get(j)]
                .into_iter()
                .flatten()
                .find(|g| **g < 0.0)
            {
                return Some(out(RangeSignal::Gain, g, 0.0));
            }
            if let Some(p) = prev {
                let dt = st.t_secs - p.state.t_secs;
                let rate = (st.q_rad[j] - p.state.q_rad[j]) / dt;
                if dt > 0.0 && rate.abs() > self.velocity[j] {
                    return Some(out(RangeSignal::PositionStep, rate.abs(), self.velocity[j]));
                }
                // A step the velocity readings at both ends do not show, by more than the
                // joint's speed limit (half the bound): a glitch of the position reading. A
                // real motion's rate over one period stays within its accelerations of the
                // readings' mean.
                let mean = 0.5 * (st.qd_rad_s[j] + p.state.qd_rad_s[j]);
                let limit = 0.5 * self.velocity[j];
                if dt > 0.0 && (rate - mean).abs() > limit {
                    return Some(out(RangeSignal::PositionVersusVelocity, rate - mean, limit));
                }
                // A jump by more than the motor's rated torque in one sample (a spike of the
                // current reading, or a bit error): no contact the detector is for makes
                // it, and a reading like this would poison the model's history.
                let step = st.tau_nm[j] - p.state.tau_nm[j];
                if dt <= self.step_secs && step.abs() > self.torque_step[j] {
                    return Some(out(RangeSignal::TorqueStep, step, self.torque_step[j]));
                }
            }
        }
        None
    }
}

/// Checks samples for faults and tracks the length of the current good history.
#[derive(Clone, Debug)]
struct Gate {
    joints: usize,
    max_gap_secs: f64,
    last_t: Option<f64>,
    frozen_secs: f64,
    freeze: Freeze,
    /// Per-joint stuck readings.
    stuck: Vec<JointStuck>,
    /// The arm's bounds (`None`: unchecked).
    ranges: Option<Ranges>,
    /// The previous sample that passed every check.
    prev: Option<Sample>,
}

impl Gate {
    /// `Err(kind)` for a faulty sample; updates the last time seen.
    fn check(&mut self, s: &Sample) -> std::result::Result<(), FaultKind> {
        let t = s.state.t_secs;
        let lens = [
            s.state.q_rad.len(),
            s.state.qd_rad_s.len(),
            s.state.tau_nm.len(),
            s.command.q_rad.len(),
            s.command.qd_rad_s.len(),
        ];
        let verdict = if let Some(&got) = lens.iter().find(|&&n| n != self.joints) {
            Err(FaultKind::MissingJoint {
                expected: self.joints,
                got,
            })
        } else if !t.is_finite()
            || ![&s.state.q_rad, &s.state.qd_rad_s, &s.state.tau_nm]
                .into_iter()
                .chain([
                    &s.command.q_rad,
                    &s.command.qd_rad_s,
                    &s.command.tau_ff_nm,
                    &s.command.kp,
                    &s.command.kd,
                ])
                .all(|v| v.iter().all(|x| x.is_finite()))
        {
            Err(FaultKind::NonFinite)
        } else {
            match self.last_t {
                Some(last) if t - last <= 0.0 => {
                    return Err(FaultKind::Stale { dt_secs: t - last });
                }
                // A gap of exactly the bound (stamps in ns, the bound a multiple of the
                // period) is allowed: only what exceeds it by more than rounding is a gap.
                Some(last) if t - last > self.max_gap_secs + 1e-6 => Err(FaultKind::Gap {
                    dt_secs: t - last,
                    max_secs: self.max_gap_secs,
                }),
                _ => match self.freeze.check(s, t, self.frozen_secs) {
                    Some((signal, secs)) => Err(FaultKind::Frozen { secs, signal }),
                    None => self.check_joints(s),
                },
            }
        };
        if verdict.is_ok() {
            self.prev = Some(s.clone());
        }
        // A stale time never moves the clock back; any other finite time is the latest seen.
        if t.is_finite() && self.last_t.is_none_or(|last| t > last) {
            self.last_t = Some(t);
        }
        verdict
    }
}

impl Gate {
    /// A gate for `joints` joints at the sample period `period_secs`, with the arm's bounds.
    fn new(joints: usize, period_secs: f64, limits: Option<&copre_robot::JointLimits>) -> Self {
        Self {
            joints,
            max_gap_secs: GAP_PERIODS * period_secs,
            last_t: None,
            frozen_secs: FROZEN_SIGNAL_SECS,
            freeze: Freeze::default(),
            stuck: vec![JointStuck::default(); joints],
            ranges: limits
                .filter(|l| l.dof() == joints)
                .map(|l| Ranges::of(l, GAP_PERIODS * period_secs)),
            prev: None,
        }
    }

    /// The per-joint checks of a sample that passed the others: out-of-range readings, then a
    /// stuck joint.
    fn check_joints(&mut self, s: &Sample) -> std::result::Result<(), FaultKind> {
        if let Some(fault) = self
            .ranges
            .as_ref()
            .and_then(|r| r.check(s, self.prev.as_ref()))
        {
            return Err(fault);
        }
        let (st, c) = (&s.state, &s.command);
        let mut fault = None;
        for (j, stuck) in self.stuck.iter_mut().enumerate() {
            let v = stuck.check(
                st.t_secs,
                [st.q_rad[j], st.qd_rad_s[j], st.tau_nm[j]],
                [c.q_rad[j], c.qd_rad_s[j]],
            );
            if let (None, Some((signal, secs))) = (&fault, v) {
                fault = Some(FaultKind::StuckJoint {
                    joint: j,
                    signal,
                    secs,
                });
            }
        }
        fault.map_or(Ok(()), Err)
    }
}

/// The scoring settings of a model.
#[derive(Clone, Debug)]
struct Scorer {
    stats: ResidualStats,
    damping: Damping,
    aggregation: Aggregation,
    residual: Vec<f64>,
    /// A fast or slow temporal filter of f̂ and its normalisation (`None`: instantaneous).
    temporal: Option<(TemporalEvidence, TemporalFilterState)>,
    /// Bias tracking and the tracked b (`None`: b fixed).
    tracking: Option<(BiasTracking, BiasState)>,
}

impl Scorer {
    /// Restarts the temporal filter (after a fault: the next scored sample opens a new stream).
    fn restart(&mut self) {
        if let Some((_, state)) = &mut self.temporal {
            state.reset();
        }
    }

    /// The score of a sample and f̂; with a temporal filter the score is its normalised
    /// evidence over the f̂ stream since the last restart.
    fn score(
        &mut self,
        chain: &Chain,
        s: &Sample,
        tau_hat: &[f64],
    ) -> Result<(f64, Option<[f64; 3]>)> {
        let (v, f) = self.instantaneous(chain, s, tau_hat);
        let (v, f) = match (&mut self.temporal, f) {
            (Some((evidence, state)), Some(f)) => {
                let raw = state.push(s.state.t_secs, &f)?;
                (evidence.normalize(raw), Some(f))
            }
            _ => (v, f),
        };
        if let Some((settings, state)) = &mut self.tracking {
            state.update(settings, s.state.t_secs, v, &self.residual);
        }
        Ok((v, f))
    }

    /// A new recording starts (its clock restarts); a tracked b carries over.
    fn new_recording(&mut self) {
        self.restart();
        if let Some((_, state)) = &mut self.tracking {
            state.new_recording();
        }
    }

    fn instantaneous(
        &mut self,
        chain: &Chain,
        s: &Sample,
        tau_hat: &[f64],
    ) -> (f64, Option<[f64; 3]>) {
        self.residual.clear();
        let tau = &s.state.tau_nm;
        let bias = match &self.tracking {
            Some((_, state)) => state.bias_nm(),
            None => &self.stats.bias_nm,
        };
        for ((m, e), b) in tau.iter().zip(tau_hat).zip(bias) {
            self.residual.push(m - e - b);
        }
        let j = chain.jacobian_translational(&s.state.q_rad);
        let (v, f) = score(
            self.aggregation,
            &j,
            &self.residual,
            &self.stats,
            self.damping,
        );
        (v, f.map(|f| [f.x, f.y, f.z]))
    }
}

/// The K-consecutive confirmation.
#[derive(Clone, Debug)]
struct Confirm {
    gamma: f64,
    k: usize,
    count: usize,
}

impl Confirm {
    fn push(&mut self, score: f64) -> Decision {
        if score >= self.gamma {
            self.count += 1;
        } else {
            self.count = 0;
        }
        if self.count >= self.k.max(1) {
            Decision::Contact
        } else {
            Decision::NoContact
        }
    }
}

/// The parts shared by the streaming and the batch detector.
struct Parts {
    gate: Gate,
    scorer: Scorer,
    confirm: Option<Confirm>,
    span: usize,
}

fn parts(artifact: &ModelArtifact, chain: &Chain) -> Result<Parts> {
    let c = &artifact.config;
    artifact.check_joints(std::path::Path::new("the chain"), &chain.joint_names())?;
    Ok(Parts {
        gate: Gate::new(
            c.joint_names.len(),
            c.sample_period_secs,
            Some(&chain.limits()),
        ),
        scorer: Scorer {
            stats: c.residual.clone(),
            damping: c.damping,
            aggregation: c.aggregation,
            residual: Vec::new(),
            temporal: match c.temporal {
                Some(t) if t.filter != TemporalFilter::Instantaneous => {
                    Some((t, TemporalFilterState::new(t.filter)?))
                }
                _ => None,
            },
            tracking: c
                .bias_tracking
                .map(|t| (t, BiasState::new(&c.residual.bias_nm))),
        },
        confirm: c.calibration.as_ref().map(|cal| Confirm {
            gamma: cal.gamma,
            k: c.confirm.k,
            count: 0,
        }),
        span: c.window.span(),
    })
}

fn not_calibrated() -> Error {
    Error::Artifact {
        path: crate::artifact::CONFIG_FILE.into(),
        field: "calibration".to_owned(),
        message: "the model has no threshold γ yet; run `copre calibrate` first".to_owned(),
    }
}

/// The detector that consumes one sample at a time.
pub struct StreamingDetector {
    predictor: MethodPredictor,
    chain: Chain,
    parts: Parts,
    confirm: Confirm,
    history: VecDeque<Sample>,
}

impl std::fmt::Debug for StreamingDetector {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StreamingDetector")
            .field("history", &self.history.len())
            .field("count", &self.confirm.count)
            .finish_non_exhaustive()
    }
}

impl StreamingDetector {
    /// A detector for a calibrated model and the arm's chain.
    ///
    /// # Errors
    /// [`Error::Artifact`] if the model has no γ or the chain's joints are not the model's.
    pub fn new(artifact: ModelArtifact, chain: Chain) -> Result<Self> {
        let parts = parts(&artifact, &chain)?;
        let confirm = parts.confirm.clone().ok_or_else(not_calibrated)?;
        Ok(Self {
            predictor: artifact.predictor,
            chain,
            history: VecDeque::with_capacity(parts.span + 1),
            parts,
            confirm,
        })
    }

    /// γ.
    pub fn gamma(&self) -> f64 {
        self.confirm.gamma
    }

    /// Processes one sample.
    ///
    /// # Errors
    /// Only engine errors (which a valid model does not produce); bad samples are
    /// [`Decision::Fault`]s.
    pub fn push(&mut self, s: &Sample) -> Result<DetectorOutput> {
        let mut out = DetectorOutput {
            t_secs: s.state.t_secs,
            score: None,
            normalized: None,
            force_world_n: None,
            decision: Decision::WarmingUp,
        };
        if let Err(kind) = self.parts.gate.check(s) {
            self.history.clear();
            self.confirm.count = 0;
            self.parts.scorer.restart();
            out.decision = Decision::Fault(kind);
            return Ok(out);
        }
        self.history.push_back(s.clone());
        if self.history.len() > self.parts.span {
            self.history.pop_front();
        }
        if self.history.len() < self.parts.span {
            return Ok(out);
        }
        let tau_hat = self
            .predictor
            .predict_torque_one(self.history.make_contiguous())?;
        let (v, f) = self.parts.scorer.score(&self.chain, s, &tau_hat)?;
        if !v.is_finite() {
            self.confirm.count = 0;
            out.decision = Decision::Fault(FaultKind::NonFiniteScore);
            return Ok(out);
        }
        out.score = Some(v);
        out.normalized = Some(v / self.confirm.gamma);
        out.force_world_n = f;
        out.decision = self.confirm.push(v);
        Ok(out)
    }
}

/// The detector's output over a whole run, with batched prediction: equal to pushing the
/// samples one by one into a fresh [`StreamingDetector`]. Without a calibration every scored
/// sample is [`Decision::NoContact`] and `normalized` is `None` (for calibration itself).
///
/// # Errors
/// [`Error::Artifact`] if the chain's joints are not the model's; engine errors.
pub fn evaluate_run(
    artifact: &ModelArtifact,
    chain: &Chain,
    samples: &[Sample],
) -> Result<Vec<DetectorOutput>> {
    let mut p = parts(artifact, chain)?;
    evaluate_with(artifact, chain, &mut p, samples)
}

/// The detector's output over recordings made one after another in a session, as if the
/// detector had kept running between them: each recording restarts the clock, the history,
/// the confirmation and any temporal filter, as [`evaluate_run`] does, but a tracked bias
/// ([`crate::drift`]) carries over from one recording to the next. Without bias tracking it
/// equals [`evaluate_run`] on each recording.
///
/// # Errors
/// As [`evaluate_run`].
pub fn evaluate_session(
    artifact: &ModelArtifact,
    chain: &Chain,
    recordings: &[&[Sample]],
) -> Result<Vec<Vec<DetectorOutput>>> {
    let mut p = parts(artifact, chain)?;
    let fresh = parts(artifact, chain)?;
    let mut out = Vec::with_capacity(recordings.len());
    for samples in recordings {
        p.gate = fresh.gate.clone();
        p.confirm.clone_from(&fresh.confirm);
        p.scorer.new_recording();
        out.push(evaluate_with(artifact, chain, &mut p, samples)?);
    }
    Ok(out)
}

fn evaluate_with(
    artifact: &ModelArtifact,
    chain: &Chain,
    p: &mut Parts,
    samples: &[Sample],
) -> Result<Vec<DetectorOutput>> {
    let (mut outs, ends) = gate_run(p, samples);
    let preds = artifact.predictor.predict_torque_batch(samples, &ends)?;
    let mut next = ends.iter().zip(preds).peekable();
    for (i, out) in outs.iter_mut().enumerate() {
        if let Decision::Fault(_) = out.decision {
            if let Some(c) = &mut p.confirm {
                c.count = 0;
            }
            p.scorer.restart();
            continue;
        }
        let Some((_, tau_hat)) = next.next_if(|(t, _)| **t == i) else {
            continue;
        };
        let (v, f) = p.scorer.score(chain, &samples[i], &tau_hat)?;
        if !v.is_finite() {
            if let Some(c) = &mut p.confirm {
                c.count = 0;
            }
            out.decision = Decision::Fault(FaultKind::NonFiniteScore);
            continue;
        }
        out.score = Some(v);
        out.force_world_n = f;
        out.decision = match &mut p.confirm {
            Some(c) => {
                out.normalized = Some(v / c.gamma);
                c.push(v)
            }
            None => Decision::NoContact,
        };
    }
    Ok(outs)
}

/// The gate over a whole run: an output per sample (warming up, or the fault) and the indices
/// of the samples with L + H good samples up to them (those the detector scores).
fn gate_run(p: &mut Parts, samples: &[Sample]) -> (Vec<DetectorOutput>, Vec<usize>) {
    let mut outs = Vec::with_capacity(samples.len());
    let mut ends = Vec::new();
    let mut good = 0usize;
    for s in samples {
        let mut out = DetectorOutput {
            t_secs: s.state.t_secs,
            score: None,
            normalized: None,
            force_world_n: None,
            decision: Decision::WarmingUp,
        };
        match p.gate.check(s) {
            Err(kind) => {
                good = 0;
                out.decision = Decision::Fault(kind);
            }
            Ok(()) => {
                good += 1;
                if good >= p.span {
                    ends.push(outs.len());
                }
            }
        }
        outs.push(out);
    }
    (outs, ends)
}

/// The faults the detector's gate finds in a run, with their sample indices, for `chain` at the
/// sample period `period_secs`: what [`evaluate_run`] reports as faults, without a model.
pub fn gate_faults(chain: &Chain, period_secs: f64, samples: &[Sample]) -> Vec<(usize, FaultKind)> {
    let mut gate = Gate::new(chain.dof(), period_secs, Some(&chain.limits()));
    samples
        .iter()
        .enumerate()
        .filter_map(|(i, s)| gate.check(s).err().map(|k| (i, k)))
        .collect()
}

/// The bias-corrected residuals `τ − τ̂ − b` (N·m) at every sample the detector scores in a
/// run, each with the sample's index: what the joint-space statistics are fitted on.
///
/// # Errors
/// As [`evaluate_run`].
pub fn run_residuals(
    artifact: &ModelArtifact,
    chain: &Chain,
    samples: &[Sample],
) -> Result<Vec<(usize, Vec<f64>)>> {
    let mut p = parts(artifact, chain)?;
    let (_, ends) = gate_run(&mut p, samples);
    let preds = artifact.predictor.predict_torque_batch(samples, &ends)?;
    let bias = &artifact.config.residual.bias_nm;
    Ok(ends
        .into_iter()
        .zip(preds)
        .map(|(i, tau_hat)| (i, bias_corrected(&samples[i].state.tau_nm, &tau_hat, bias)))
        .collect())
}

/// The bias-corrected residual `τ − τ̂ − b` at sample `i`, predicted from the L + H samples
/// ending there; `None` before a full window. The window is not gated: call it for samples the
/// detector scored.
///
/// # Errors
/// Engine errors.
pub fn residual_at(
    artifact: &ModelArtifact,
    samples: &[Sample],
    i: usize,
) -> Result<Option<Vec<f64>>> {
    if i >= samples.len() || i + 1 < artifact.config.window.span() {
        return Ok(None);
    }
    let Some(tau_hat) = artifact
        .predictor
        .predict_torque_batch(samples, &[i])?
        .pop()
    else {
        return Ok(None);
    };
    let bias = &artifact.config.residual.bias_nm;
    Ok(Some(bias_corrected(
        &samples[i].state.tau_nm,
        &tau_hat,
        bias,
    )))
}

/// `τ − τ̂ − b`, element by element.
fn bias_corrected(tau: &[f64], tau_hat: &[f64], bias: &[f64]) -> Vec<f64> {
    tau.iter()
        .zip(tau_hat)
        .zip(bias)
        .map(|((m, e), b)| m - e - b)
        .collect()
}

/// Per-sample scores of a run (`None` while warming up or at a fault), for calibration.
///
/// # Errors
/// As [`evaluate_run`].
pub fn score_run(
    artifact: &ModelArtifact,
    chain: &Chain,
    samples: &[Sample],
) -> Result<Vec<Option<f64>>> {
    Ok(evaluate_run(artifact, chain, samples)?
        .iter()
        .map(|o| o.score)
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gate() -> Gate {
        Gate::new(2, 0.01, None)
    }

    /// A sample at `t` whose readings change with `k` (as a live driver's do), those named in
    /// `frozen` holding their value at `k_frozen`; its command moves with `k` unless `still`.
    fn live(t: f64, k: usize, k_frozen: usize, frozen: &[&str], still: bool) -> Sample {
        let mut s = sample(t);
        let at = |name: &str| 1e-3 * if frozen.contains(&name) { k_frozen } else { k } as f64;
        let (x, y) = (at("tau"), at("q"));
        s.state.tau_nm = vec![x, -x];
        s.state.q_rad = vec![y, 2.0 * y];
        // A position held by stiction reads no velocity.
        s.state.qd_rad_s = vec![if frozen.contains(&"q") { 0.0 } else { 0.1 + y }, 0.0];
        if !still {
            s.command.q_rad = vec![1e-3 * k as f64, 0.0];
        }
        s
    }

    /// A driver that stopped updating (q, q̇ and τ frozen for 1.9 s while time and the commands
    /// went on) raised two false contacts and no fault; τ frozen alone raised one. Now either is
    /// a fault within [`FROZEN_SIGNAL_SECS`] plus a sample. Holding still (no command moving)
    /// with readings that do not change is not, nor is a position held by stiction while the
    /// torque reading lives, nor a freeze that began at rest and is broken once the command
    /// moves.
    #[test]
    fn frozen_readings_are_a_fault_while_the_commands_move() {
        // 50 Hz: inside the test gate's 30 ms gap bound.
        let dt = 0.02;
        for frozen in [&["tau", "q"][..], &["tau"]] {
            let mut g = gate();
            let mut first_fault = None;
            for k in 0..200 {
                let t = k as f64 * dt;
                let in_freeze = (1.0..2.9).contains(&t);
                let k_frozen = (1.0 / dt) as usize;
                // The command keeps moving while the readings are frozen.
                let s = live(t, k, k_frozen, if in_freeze { frozen } else { &[] }, false);
                match g.check(&s) {
                    Err(FaultKind::Frozen { secs, .. }) => {
                        assert!(in_freeze, "{frozen:?}: fault at {t}");
                        assert!(secs >= FROZEN_SIGNAL_SECS);
                        first_fault.get_or_insert(t);
                    }
                    Err(other) => panic!("{frozen:?}: {other:?} at {t}"),
                    Ok(()) => {}
                }
            }
            let t = first_fault.unwrap_or_else(|| panic!("{frozen:?}: no fault"));
            assert!(
                t - 1.0 < 0.5,
                "{frozen:?}: flagged {:.3} s into the freeze",
                t - 1.0
            );
        }
        // The position alone frozen (stiction) while the torque reading lives: no fault.
        let mut g = gate();
        for k in 0..100 {
            assert!(g.check(&live(k as f64 * dt, k, 0, &["q"], false)).is_ok());
        }
        // Frozen at rest for 1 s, then the command moves and the torque comes alive within
        // 0.2 s: no fault (the time at rest does not count).
        let mut g = gate();
        for k in 0..100 {
            let t = k as f64 * dt;
            let s = if t < 1.2 {
                live(t, k, 0, &["tau", "q"], t < 1.0)
            } else {
                live(t, k, 0, &[], false)
            };
            assert!(g.check(&s).is_ok(), "fault at {t}");
        }
        // Holding still: readings and commands constant, no fault.
        let mut g = gate();
        for k in 0..100 {
            assert!(
                g.check(&live(k as f64 * dt, k, 0, &["tau", "q"], true))
                    .is_ok()
            );
        }
    }

    /// One motor stuck while the others update (its torque flickering in the last bits, or its
    /// position stuck while its velocity reading says it moves) is a fault within
    /// [`STUCK_JOINT_SECS`] plus a sample; a torque held at the largest value read (a motor
    /// pressing at saturation) is not; readings beyond the URDF's limits are out of range.
    #[test]
    fn a_stuck_joint_and_an_impossible_reading_are_faults() {
        let dt = 0.02;
        let moving = |t: f64| {
            let mut s = sample(t);
            s.state.q_rad = vec![0.3 * t, -0.2 * t];
            s.state.qd_rad_s = vec![0.3, -0.2];
            s.state.tau_nm = vec![(7.0 * t).sin(), (5.0 * t).cos()];
            s.command.q_rad = vec![0.3 * t, -0.2 * t];
            s
        };
        let first_fault = |edit: &dyn Fn(&mut Sample, f64)| {
            let mut g = gate();
            (0..100).find_map(|k| {
                let t = k as f64 * dt;
                let mut s = moving(t);
                edit(&mut s, t);
                g.check(&s).err().map(|f| (t, f))
            })
        };
        // Joint 2's torque stuck from 0.5 s, flickering by 1e-9 N·m.
        let (t, f) = first_fault(&|s, t| {
            if t >= 0.5 {
                s.state.tau_nm[1] = 0.4 + 1e-9 * (t * 100.0).round() % 2.0;
            }
        })
        .expect("a stuck torque");
        assert!(
            matches!(
                f,
                FaultKind::StuckJoint {
                    joint: 1,
                    signal: FrozenSignal::Tau,
                    ..
                }
            ),
            "{f:?}"
        );
        assert!(t - 0.5 <= STUCK_JOINT_SECS + dt + 1e-9, "{t}");
        // Joint 1's position stuck while its velocity reads 0.3 rad/s.
        let (_, f) = first_fault(&|s, t| {
            if t >= 0.5 {
                s.state.q_rad[0] = 0.15;
            }
        })
        .expect("a stuck position");
        assert!(
            matches!(
                f,
                FaultKind::StuckJoint {
                    joint: 0,
                    signal: FrozenSignal::Position,
                    ..
                }
            ),
            "{f:?}"
        );
        // The same, its position flickering by one encoder count (0.4 mrad).
        let (_, f) = first_fault(&|s, t| {
            if t >= 0.5 {
                s.state.q_rad[0] = 0.15 + 4e-4 * ((t / dt).round() % 2.0);
            }
        })
        .expect("a stuck position flickering by a count");
        assert!(
            matches!(
                f,
                FaultKind::StuckJoint {
                    signal: FrozenSignal::Position,
                    ..
                }
            ),
            "{f:?}"
        );
        // A velocity read in deg/s (57.3 × the position's rate) is a unit, not a stuck position.
        assert!(
            first_fault(&|s, _| s.state.qd_rad_s[0] *= 57.3).is_none(),
            "a velocity in other units is not a stuck position"
        );
        // Saturated: the torque climbs to 2 N·m and holds there.
        assert!(
            first_fault(&|s, t| s.state.tau_nm[1] = (4.0 * t).min(2.0)).is_none(),
            "a saturated motor is not stuck"
        );
        // Out of range against limits ±1 rad, 2 rad/s, 3 N·m.
        let limits = copre_robot::JointLimits {
            joints: (0..2)
                .map(|j| copre_robot::JointLimit {
                    name: format!("j{j}"),
                    lower_rad: -1.0,
                    upper_rad: 1.0,
                    velocity_rad_s: 2.0,
                    effort_nm: 3.0,
                })
                .collect(),
        };
        let check = |edit: &dyn Fn(&mut Sample)| {
            let mut g = Gate::new(2, 0.01, Some(&limits));
            assert!(g.check(&sample(0.0)).is_ok());
            let mut s = sample(0.01);
            edit(&mut s);
            g.check(&s).err()
        };
        assert_eq!(check(&|_| {}), None);
        let signal = |f: Option<FaultKind>| match f {
            Some(FaultKind::OutOfRange { signal, .. }) => Some(signal),
            _ => None,
        };
        assert_eq!(
            signal(check(&|s| s.state.tau_nm[0] = 1e20)),
            Some(RangeSignal::Torque)
        );
        assert_eq!(
            signal(check(&|s| s.state.q_rad[1] = 1.6)),
            Some(RangeSignal::Position)
        );
        // A spike of 5 N·m on a 3 N·m joint: inside twice the limit, but no motor steps by
        // more than its rating in one sample; 2.5 N·m is a step it can make.
        assert_eq!(
            signal(check(&|s| s.state.tau_nm[1] = 5.0)),
            Some(RangeSignal::TorqueStep)
        );
        assert_eq!(check(&|s| s.state.tau_nm[1] = 2.5), None);
        // The same change after 60 ms of NaN samples is not one sample's step.
        let mut g = Gate::new(2, 0.01, Some(&limits));
        assert!(g.check(&sample(0.0)).is_ok());
        for k in 1..7 {
            let mut nan = sample(0.01 * f64::from(k));
            nan.state.q_rad[0] = f64::NAN;
            assert_eq!(g.check(&nan), Err(FaultKind::NonFinite));
        }
        let mut later = sample(0.07);
        later.state.tau_nm[1] = 5.0;
        assert_eq!(g.check(&later), Ok(()));
        // Commands no controller of the arm sends: 10 rad, 1e6 rad/s, a negative gain.
        assert_eq!(
            signal(check(&|s| s.command.q_rad[0] = 10.0)),
            Some(RangeSignal::CommandPosition)
        );
        assert_eq!(
            signal(check(&|s| s.command.qd_rad_s[1] = 1e6)),
            Some(RangeSignal::CommandVelocity)
        );
        assert_eq!(
            signal(check(&|s| s.command.kp[1] = -5.0)),
            Some(RangeSignal::Gain)
        );
        assert_eq!(
            signal(check(&|s| s.state.qd_rad_s[1] = -6.0)),
            Some(RangeSignal::Velocity)
        );
        // 0.2 rad in 10 ms is 20 rad/s, over the 5 rad/s bound.
        assert_eq!(
            signal(check(&|s| s.state.q_rad[0] = 0.2)),
            Some(RangeSignal::PositionStep)
        );
        // 0.04 rad in 10 ms (4 rad/s) while both velocity readings say 0: a position glitch;
        // a step of 2 rad/s while the velocity reading rises from 0 to 4 rad/s (a mean of 2) is
        // a motion.
        assert_eq!(
            signal(check(&|s| s.state.q_rad[0] = 0.04)),
            Some(RangeSignal::PositionVersusVelocity)
        );
        assert_eq!(
            check(&|s| {
                s.state.q_rad[0] = 0.02;
                s.state.qd_rad_s[0] = 4.0;
            }),
            None
        );
    }

    fn sample(t: f64) -> Sample {
        Sample {
            state: copre_robot::JointState {
                t_secs: t,
                q_rad: vec![0.0; 2],
                qd_rad_s: vec![0.0; 2],
                tau_nm: vec![0.0; 2],
            },
            command: copre_robot::JointCommand::hold(vec![0.0; 2], vec![1.0; 2], vec![0.1; 2]),
        }
    }

    #[test]
    fn the_gate_flags_every_fault_kind() {
        let mut g = gate();
        assert_eq!(g.check(&sample(0.0)), Ok(()));
        assert_eq!(g.check(&sample(0.01)), Ok(()));
        assert!(matches!(
            g.check(&sample(0.01)),
            Err(FaultKind::Stale { .. })
        ));
        assert!(matches!(
            g.check(&sample(0.005)),
            Err(FaultKind::Stale { .. })
        ));
        assert!(matches!(g.check(&sample(0.1)), Err(FaultKind::Gap { .. })));
        assert_eq!(g.check(&sample(0.11)), Ok(()));
        let mut nan = sample(0.12);
        nan.state.tau_nm[1] = f64::NAN;
        assert_eq!(g.check(&nan), Err(FaultKind::NonFinite));
        // A corrupt gain is a fault too, though the score does not read it: the command
        // record is damaged (`log info` names such samples).
        let mut nan_gain = sample(0.125);
        nan_gain.command.kd = vec![f64::NAN; 2];
        assert_eq!(g.check(&nan_gain), Err(FaultKind::NonFinite));
        let mut short = sample(0.13);
        short.command.qd_rad_s.pop();
        assert_eq!(
            g.check(&short),
            Err(FaultKind::MissingJoint {
                expected: 2,
                got: 1
            })
        );
        assert_eq!(g.check(&sample(0.14)), Ok(()));
    }

    #[test]
    fn confirmation_needs_k_scores_and_a_lower_score_resets() {
        let mut c = Confirm {
            gamma: 1.0,
            k: 3,
            count: 0,
        };
        let d: Vec<Decision> = [1.0, 2.0, 1.5, 0.9, 1.0, 1.0, 1.0, 5.0]
            .iter()
            .map(|&s| c.push(s))
            .collect();
        use Decision::*;
        assert_eq!(
            d,
            [
                NoContact, NoContact, Contact, NoContact, NoContact, NoContact, Contact, Contact
            ]
        );
    }
}
