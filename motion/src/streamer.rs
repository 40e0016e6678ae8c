//! The user loop's command generator: a [`CartesianPath`] turned into streamed joint commands by
//! the inverse kinematics, warm-started from the previous command, with the velocity feed-forward
//! from the path's twist, inside the joints' position and speed limits.

use copre_robot::JointCommand;

use crate::ik::IkSolver;
use crate::path::CartesianPath;
use crate::{Error, Result};

/// The user loop's command generator: inverse kinematics of a path, warm-started from the
/// previous command, with the velocity feed-forward from the path's twist.
#[derive(Clone, Debug)]
pub struct JointStreamer {
    solver: IkSolver,
    q_rad: Vec<f64>,
    kp: Vec<f64>,
    kd: Vec<f64>,
    lead_secs: f64,
    /// The time the last command was made for, s (`None` before the first).
    last_t_secs: Option<f64>,
    tolerance_m: f64,
    tolerance_rad: f64,
}

impl JointStreamer {
    /// A streamer solving with `solver` from `q_start_rad`, sending gains `kp`, `kd`, and
    /// commanding the path's pose `lead_secs` ahead of the time it is called at (ARX: one user
    /// period, the SDK's interpolation horizon; G1: half a period, centring the held command).
    pub fn new(
        solver: IkSolver,
        q_start_rad: &[f64],
        kp: Vec<f64>,
        kd: Vec<f64>,
        lead_secs: f64,
    ) -> Self {
        Self {
            solver,
            q_rad: q_start_rad.to_vec(),
            kp,
            kd,
            lead_secs,
            last_t_secs: None,
            tolerance_m: 1e-4,
            tolerance_rad: 1e-3,
        }
    }

    /// Forgets the time of the last command, so that the next call starts a new stream (a path
    /// whose clock restarts, as every motion's does); the position stays the warm start.
    pub fn restart_at(&mut self) {
        self.last_t_secs = None;
    }

    /// Checks that moving from the last command to `q_rad` in `dt_secs` keeps every joint within
    /// its speed bound (a step over a non-positive `dt_secs` is not checked).
    fn check_speed(&self, q_rad: &[f64], dt_secs: f64) -> Result<()> {
        if dt_secs <= 0.0 {
            return Ok(());
        }
        let names = self.solver.chain().joint_names();
        for (j, ((q, q_prev), lim)) in q_rad
            .iter()
            .zip(&self.q_rad)
            .zip(self.solver.speed_limits_rad_s())
            .enumerate()
        {
            let speed = (q - q_prev).abs() / dt_secs;
            if speed > *lim {
                return Err(Error::TooFast {
                    joint: names
                        .get(j)
                        .cloned()
                        .unwrap_or_else(|| format!("joint {j}")),
                    speed_rad_s: speed,
                    limit_rad_s: *lim,
                });
            }
        }
        Ok(())
    }

    /// The last commanded position, rad.
    pub fn q_rad(&self) -> &[f64] {
        &self.q_rad
    }

    /// The command for `path` at `t_secs`.
    ///
    /// # Errors
    /// [`Error::Unreachable`] if the inverse kinematics does not reach the path's pose within
    /// 0.1 mm and 1 mrad; [`Error::TooFast`] if reaching it from the previous command would move
    /// a joint faster than its speed bound ([`IkSolver::speed_limits_rad_s`]) since the time of
    /// the previous command (nothing is commanded: the path is too fast for the arm, or the
    /// solution jumped to another branch). Calls are expected in time order; the check starts
    /// with the second call (and the first after [`JointStreamer::restart_at`]).
    pub fn command(&mut self, path: &CartesianPath, t_secs: f64) -> Result<JointCommand> {
        let t = t_secs + self.lead_secs;
        let target = path.pose_at(t);
        let sol = self.solver.solve(&target, &self.q_rad);
        if !sol.within(self.tolerance_m, self.tolerance_rad) {
            return Err(Error::Unreachable {
                what: format!("the path's pose at {t:.3} s"),
                position_error_m: sol.position_error_m,
                orientation_error_rad: sol.orientation_error_rad,
            });
        }
        if let Some(t_prev) = self.last_t_secs {
            self.check_speed(&sol.q_rad, t_secs - t_prev)?;
        }
        let (v, w) = path.velocity_at(t);
        let qd = self.solver.joint_velocity(&sol.q_rad, &v, &w);
        self.last_t_secs = Some(t_secs);
        self.q_rad = sol.q_rad;
        let n = self.q_rad.len();
        Ok(JointCommand {
            q_rad: self.q_rad.clone(),
            qd_rad_s: qd,
            tau_ff_nm: vec![0.0; n],
            kp: self.kp.clone(),
            kd: self.kd.clone(),
        })
    }
}
