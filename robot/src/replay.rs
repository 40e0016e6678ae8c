//! [`ReplayArm`]: an [`Arm`] over an MCAP recording, so that the detector and the tasks run on
//! logged data.
//!
//! [`Arm::read_state`] returns the recording's samples in file order (the samples of
//! [`read_recording`]: states before the first command are not included), then fails with
//! [`Error::Arm`] "the log has ended". [`Arm::send_command`] cannot move a log: it validates the
//! command against the limits (the recording's URDF, or unbounded without one) and records it
//! with the time of the latest sample ([`ReplayArm::sent_commands`]); it changes nothing that is
//! read back. [`ReplayArm::logged_command`] is the command that was in force in the log at the
//! latest sample, which is what a detector pairs with the state.

use std::path::Path;

use crate::recording::{Recording, read_recording};
use crate::{Arm, Chain, Error, JointCommand, JointLimit, JointLimits, JointState, Result, Sample};

/// An arm that plays a recording back.
#[derive(Clone, Debug)]
pub struct ReplayArm {
    recording: Recording,
    limits: JointLimits,
    next: usize,
    sent: Vec<(f64, JointCommand)>,
}

impl ReplayArm {
    /// Opens the recording at `path`.
    ///
    /// # Errors
    /// As [`read_recording`]; [`Error::Urdf`] if the recording's URDF does not load or its
    /// joints differ from the recording's.
    pub fn open(path: &Path) -> Result<Self> {
        Self::new(read_recording(path)?)
    }

    /// Plays an already read recording.
    ///
    /// # Errors
    /// As [`ReplayArm::open`] for the URDF.
    pub fn new(recording: Recording) -> Result<Self> {
        let names = &recording.meta.joint_names;
        let limits = match &recording.urdf_text {
            Some(urdf) => {
                let origin = recording.path.display().to_string();
                let (base, tip) = match recording.meta.robot.as_str() {
                    "g1_right_arm" => (Some(crate::models::G1_BASE), Some(crate::models::G1_TIP)),
                    r if r.starts_with("arx") => {
                        (Some(crate::models::ARX_BASE), Some(crate::models::ARX_TIP))
                    }
                    _ => (None, None),
                };
                let chain = Chain::from_urdf_str(urdf, &origin, base, tip)?;
                let limits = chain.limits();
                if &limits.names() != names {
                    return Err(Error::Urdf {
                        origin,
                        message: format!(
                            "the URDF's chain has joints {}; the recording's are {}",
                            limits.names().join(", "),
                            names.join(", ")
                        ),
                    });
                }
                limits
            }
            None => JointLimits {
                joints: names
                    .iter()
                    .map(|n| JointLimit {
                        name: n.clone(),
                        lower_rad: f64::NEG_INFINITY,
                        upper_rad: f64::INFINITY,
                        velocity_rad_s: f64::INFINITY,
                        effort_nm: f64::INFINITY,
                    })
                    .collect(),
            },
        };
        Ok(Self {
            recording,
            limits,
            next: 0,
            sent: Vec::new(),
        })
    }

    /// The recording being played.
    pub fn recording(&self) -> &Recording {
        &self.recording
    }

    /// How many samples have been read.
    pub fn position(&self) -> usize {
        self.next
    }

    /// Samples left to read.
    pub fn remaining(&self) -> usize {
        self.recording.samples.len() - self.next
    }

    /// The next sample (state and the logged command), advancing.
    ///
    /// # Errors
    /// [`Error::Arm`] when the log has ended.
    pub fn read_sample(&mut self) -> Result<Sample> {
        let s = self
            .recording
            .samples
            .get(self.next)
            .cloned()
            .ok_or_else(|| Error::Arm {
                message: format!(
                    "replay of {}: the log has ended after {} samples",
                    self.recording.path.display(),
                    self.recording.samples.len()
                ),
            })?;
        self.next += 1;
        Ok(s)
    }

    /// The command in force in the log at the latest sample read (`None` before the first).
    pub fn logged_command(&self) -> Option<&JointCommand> {
        self.next
            .checked_sub(1)
            .map(|i| &self.recording.samples[i].command)
    }

    /// Every command sent so far, with the time of the latest sample read when it was sent
    /// (0 before the first).
    pub fn sent_commands(&self) -> &[(f64, JointCommand)] {
        &self.sent
    }

    /// Starts over from the first sample (sent commands are kept).
    pub fn rewind(&mut self) {
        self.next = 0;
    }
}

impl Arm for ReplayArm {
    fn joint_names(&self) -> Vec<String> {
        self.recording.meta.joint_names.clone()
    }

    fn limits(&self) -> &JointLimits {
        &self.limits
    }

    fn nominal_period_secs(&self) -> f64 {
        self.recording.meta.sample_period_secs
    }

    fn now_secs(&self) -> f64 {
        self.next
            .checked_sub(1)
            .map_or(0.0, |i| self.recording.samples[i].state.t_secs)
    }

    fn read_state(&mut self) -> Result<JointState> {
        Ok(self.read_sample()?.state)
    }

    fn send_command(&mut self, cmd: &JointCommand) -> Result<()> {
        self.limits.validate_command(cmd)?;
        let t = self.now_secs();
        self.sent.push((t, cmd.clone()));
        Ok(())
    }
}
