//! Signals and the [`Arm`] interface: what the simulator, the ARX driver and log replay implement,
//! and what the detector and planner talk to.

use crate::{Error, Result};
use serde::{Deserialize, Serialize};

/// One proprioceptive sample as the arm reports it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    /// Time of the sample, seconds since the start of the session.
    pub t_secs: f64,
    /// Joint positions, rad.
    pub q_rad: Vec<f64>,
    /// Joint velocities, rad/s.
    pub qd_rad_s: Vec<f64>,
    /// Joint torque estimates as the controller reports them (current-derived), N·m.
    pub tau_nm: Vec<f64>,
}

/// An MIT-style joint command, `τ = kp (q_cmd − q) + kd (qd_cmd − qd) + τ_ff`, as ARX and Unitree
/// motors take it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointCommand {
    /// Desired positions, rad.
    pub q_rad: Vec<f64>,
    /// Desired velocities, rad/s.
    pub qd_rad_s: Vec<f64>,
    /// Feed-forward torques, N·m.
    pub tau_ff_nm: Vec<f64>,
    /// Position gains, N·m/rad.
    pub kp: Vec<f64>,
    /// Velocity gains, N·m·s/rad.
    pub kd: Vec<f64>,
}

impl JointCommand {
    /// A position command holding `q_rad` at rest with the given gains and no feed-forward.
    pub fn hold(q_rad: Vec<f64>, kp: Vec<f64>, kd: Vec<f64>) -> Self {
        let n = q_rad.len();
        Self {
            q_rad,
            qd_rad_s: vec![0.0; n],
            tau_ff_nm: vec![0.0; n],
            kp,
            kd,
        }
    }

    /// Number of joints the command addresses.
    pub fn dof(&self) -> usize {
        self.q_rad.len()
    }
}

/// A state together with the command in force when it was measured.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// The measured state.
    pub state: JointState,
    /// The command in force at `state.t_secs`.
    pub command: JointCommand,
}

/// Limits of one joint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointLimit {
    /// Joint name as in the URDF.
    pub name: String,
    /// Lowest position, rad.
    pub lower_rad: f64,
    /// Highest position, rad.
    pub upper_rad: f64,
    /// Largest speed magnitude, rad/s.
    pub velocity_rad_s: f64,
    /// Largest torque magnitude, N·m.
    pub effort_nm: f64,
}

/// Limits of every joint of an arm, in joint order.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointLimits {
    /// One entry per joint.
    pub joints: Vec<JointLimit>,
}

impl JointLimits {
    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// Joint names in order.
    pub fn names(&self) -> Vec<String> {
        self.joints.iter().map(|j| j.name.clone()).collect()
    }

    /// Checks a command against these limits: every field finite, positions inside
    /// `[lower, upper]`, speeds and feed-forward torques inside their bounds, gains non-negative.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] for a vector of the wrong length, [`Error::NotFinite`] for
    /// NaN or infinity, [`Error::OutOfLimit`] naming the joint and the limit otherwise.
    pub fn validate_command(&self, cmd: &JointCommand) -> Result<()> {
        let n = self.dof();
        for (what, len) in [
            ("command q_rad", cmd.q_rad.len()),
            ("command qd_rad_s", cmd.qd_rad_s.len()),
            ("command tau_ff_nm", cmd.tau_ff_nm.len()),
            ("command kp", cmd.kp.len()),
            ("command kd", cmd.kd.len()),
        ] {
            if len != n {
                return Err(Error::DimensionMismatch {
                    what: what.into(),
                    expected: n,
                    got: len,
                });
            }
        }
        for (i, lim) in self.joints.iter().enumerate() {
            let fields: [(&'static str, f64); 5] = [
                ("q_rad", cmd.q_rad[i]),
                ("qd_rad_s", cmd.qd_rad_s[i]),
                ("tau_ff_nm", cmd.tau_ff_nm[i]),
                ("kp", cmd.kp[i]),
                ("kd", cmd.kd[i]),
            ];
            for (field, value) in fields {
                if !value.is_finite() {
                    return Err(Error::NotFinite {
                        joint: lim.name.clone(),
                        field,
                        value,
                    });
                }
            }
            let out = |field, value, limit: String| Error::OutOfLimit {
                joint: lim.name.clone(),
                field,
                value,
                limit,
            };
            let q = cmd.q_rad[i];
            if q < lim.lower_rad || q > lim.upper_rad {
                return Err(out(
                    "q_rad",
                    q,
                    format!("[{}, {}] rad", lim.lower_rad, lim.upper_rad),
                ));
            }
            let qd = cmd.qd_rad_s[i];
            if qd.abs() > lim.velocity_rad_s {
                return Err(out(
                    "qd_rad_s",
                    qd,
                    format!("±{} rad/s", lim.velocity_rad_s),
                ));
            }
            let tau = cmd.tau_ff_nm[i];
            if tau.abs() > lim.effort_nm {
                return Err(out("tau_ff_nm", tau, format!("±{} N·m", lim.effort_nm)));
            }
            if cmd.kp[i] < 0.0 {
                return Err(out("kp", cmd.kp[i], ">= 0".into()));
            }
            if cmd.kd[i] < 0.0 {
                return Err(out("kd", cmd.kd[i], ">= 0".into()));
            }
        }
        Ok(())
    }
}

/// A robot arm as the rest of copre sees it: the simulator, the ARX driver and log replay
/// implement it; the detector and the planner only talk to it.
pub trait Arm {
    /// Joint names in the order of every vector this arm exchanges.
    fn joint_names(&self) -> Vec<String> {
        self.limits().names()
    }

    /// Limits of every joint.
    fn limits(&self) -> &JointLimits;

    /// The nominal time between two samples delivered by [`Arm::read_state`], seconds.
    fn nominal_period_secs(&self) -> f64;

    /// The arm's clock now, seconds, on the clock of [`JointState::t_secs`]: a simulator's time,
    /// a driver's bus time, a replay's latest sample. Motions are timed by it.
    fn now_secs(&self) -> f64;

    /// Returns the next state sample, waiting for it if needed: a simulator advances its physics
    /// to it, a driver waits on its bus, a replay reads the next record.
    ///
    /// # Errors
    /// The arm is disconnected, faulted, or (for a replay) the log has ended.
    fn read_state(&mut self) -> Result<JointState>;

    /// Sends a command that stays in force until the next one. Implementations must validate it
    /// with [`JointLimits::validate_command`] first and send nothing when it fails.
    ///
    /// # Errors
    /// The command is invalid (nothing was sent) or the arm could not take it.
    fn send_command(&mut self, cmd: &JointCommand) -> Result<()>;

    /// Opens the gripper to let go of what it holds; the arm keeps following its commands. The
    /// gripper opens over the following samples (a simulator may let go at once).
    ///
    /// # Errors
    /// [`Error::Arm`] when the arm has no gripper (the default) or could not open it.
    fn release_grasp(&mut self) -> Result<()> {
        Err(Error::Arm {
            message: "this arm has no gripper to open".into(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> JointLimits {
        JointLimits {
            joints: (0..2)
                .map(|i| JointLimit {
                    name: format!("joint{}", i + 1),
                    lower_rad: -1.0,
                    upper_rad: 2.0,
                    velocity_rad_s: 3.0,
                    effort_nm: 10.0,
                })
                .collect(),
        }
    }

    fn ok_cmd() -> JointCommand {
        JointCommand::hold(vec![0.0, 1.5], vec![10.0; 2], vec![1.0; 2])
    }

    #[test]
    fn accepts_a_command_inside_the_limits() {
        limits().validate_command(&ok_cmd()).unwrap();
    }

    #[test]
    fn refuses_nan_naming_the_joint() {
        let mut c = ok_cmd();
        c.qd_rad_s[1] = f64::NAN;
        let e = limits().validate_command(&c).unwrap_err();
        assert!(
            matches!(e, Error::NotFinite { ref joint, field: "qd_rad_s", .. } if joint == "joint2")
        );
    }

    type Edit = fn(&mut JointCommand);

    #[test]
    fn refuses_each_limit_violation() {
        let cases: [(Edit, &str); 5] = [
            (|c| c.q_rad[0] = 2.5, "q_rad"),
            (|c| c.q_rad[0] = -1.5, "q_rad"),
            (|c| c.qd_rad_s[0] = -3.5, "qd_rad_s"),
            (|c| c.tau_ff_nm[0] = 11.0, "tau_ff_nm"),
            (|c| c.kd[0] = -0.1, "kd"),
        ];
        for (edit, want) in cases {
            let mut c = ok_cmd();
            edit(&mut c);
            match limits().validate_command(&c) {
                Err(Error::OutOfLimit { joint, field, .. }) => {
                    assert_eq!(joint, "joint1");
                    assert_eq!(field, want);
                }
                other => panic!("expected OutOfLimit on {want}, got {other:?}"),
            }
        }
    }

    #[test]
    fn refuses_wrong_length() {
        let mut c = ok_cmd();
        c.kp.pop();
        assert!(matches!(
            limits().validate_command(&c),
            Err(Error::DimensionMismatch {
                expected: 2,
                got: 1,
                ..
            })
        ));
    }
}
