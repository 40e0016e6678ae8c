//! What every task's episode needs before its loop starts: the arm `--arm` names, resting where
//! the task starts, the loop's arm set-up (nominal model, gains, inverse kinematics), and the
//! recorder.

use copre_manip::{ArmSetup, LoopSettings};
use copre_motion::{IkConfig, IkSolver};
use copre_robot::math::Isometry3;
use copre_robot::{Arm, JointCommand};
use copre_sim::RobotKind;
use copre_sim::trial::start_configuration;
use copre_sim::workcell::Workcell;

use super::arms::{AppArm, ArmChoice, real_arx, sim_arm, virtual_arx};
use super::models::LoadedModel;
use super::recorder::{DrawnHeld, McapMeta, Outputs, Recorder};
use crate::usage;

/// How one episode runs: on which arm, with which seeds and limits, writing what.
#[derive(Clone, Debug)]
pub struct EpisodeSpec {
    /// The arm.
    pub arm: ArmChoice,
    /// The CAN interface of a real arm.
    pub can: Option<String>,
    /// The scene's seed (sensor noise, jitter, rehearsal stops).
    pub seed: u64,
    /// The simulated robot instance (friction, readout gains): the detector's training data
    /// must come from the same instance.
    pub instance_seed: u64,
    /// Attempts allowed.
    pub max_attempts: usize,
    /// Attempts of a contact-free scene that stop at a planned point (rehearsals).
    pub rehearsal_stops: usize,
    /// The outputs.
    pub outputs: Outputs,
}

/// An episode ready to run.
pub struct Prepared {
    /// The arm, resting at `q_start`.
    pub arm: Box<dyn AppArm>,
    /// The recorder.
    pub recorder: Recorder,
    /// The loop's arm set-up.
    pub setup: ArmSetup,
    /// Where the arm rests, rad.
    pub q_start: Vec<f64>,
}

impl EpisodeSpec {
    /// The loop's settings: rehearsal stops only in a contact-free scene.
    pub fn loop_settings(&self, contact_free: bool) -> LoopSettings {
        LoopSettings {
            max_attempts: self.max_attempts,
            rehearsal_stops: if contact_free {
                self.rehearsal_stops
            } else {
                0
            },
            rehearsal_seed: self.seed,
        }
    }
}

impl Prepared {
    /// Puts `grasp` in the simulated gripper and draws it as `drawn` until it is released.
    ///
    /// # Errors
    /// A scene failure.
    pub fn grasp(&mut self, grasp: copre_sim::Grasp, drawn: DrawnHeld) -> anyhow::Result<()> {
        self.arm.set_grasp(grasp)?;
        self.recorder.draw_held(drawn);
        Ok(())
    }
}

/// Builds the arm of `spec` at rest where its tool is at `start_tip` (a simulated arm) or where
/// it is (a real arm), and the recorder for task command `task` in scene `scene`.
///
/// # Errors
/// A usage error for `--arm arx` without `--can`; an unreachable start, a simulator, driver or
/// output failure.
pub fn prepare(
    spec: &EpisodeSpec,
    start_tip: &Isometry3,
    app_id: &'static str,
    task: &str,
    scene: &str,
    model: &LoadedModel,
) -> anyhow::Result<Prepared> {
    let cell = Workcell::of(RobotKind::Arx);
    let nominal = copre_sim::sim_arm::nominal_chain(RobotKind::Arx)?;
    let setup = ArmSetup {
        chain: nominal.clone(),
        kp: cell.kp.clone(),
        kd: cell.kd.clone(),
        command_lead_secs: cell.command_lead_secs,
        ik: IkConfig::default(),
    };
    let simulated_start = || {
        let solver = IkSolver::new(&nominal, IkConfig::default());
        start_configuration(&cell, &solver, start_tip)
    };
    let (arm, q_start): (Box<dyn AppArm>, Vec<f64>) = match spec.arm {
        ArmChoice::Sim => {
            let q0 = simulated_start()?;
            (Box::new(sim_arm(spec.instance_seed, spec.seed, &q0)?), q0)
        }
        ArmChoice::ArxVirtual => {
            let q0 = simulated_start()?;
            let d = virtual_arx(spec.instance_seed, spec.seed, &q0, &nominal)?;
            (Box::new(d), q0)
        }
        ArmChoice::Arx => {
            let can = spec.can.as_deref().ok_or_else(|| {
                usage(anyhow::anyhow!(
                    "--arm arx drives a real ARX L5: name its CAN interface with --can IFACE"
                ))
            })?;
            let mut d = real_arx(can, &nominal)?;
            let q = d.read_state()?.q_rad;
            (Box::new(d), q)
        }
    };
    let mut recorder = Recorder::new(
        &spec.outputs,
        app_id,
        &nominal,
        arm.nominal_period_secs(),
        McapMeta {
            producer: format!(
                "tasks {task} --scene {scene} --arm {} --seed {} --instance-seed {}",
                spec.arm.name(),
                spec.seed,
                spec.instance_seed
            ),
            extra: vec![
                ("scene".into(), scene.into()),
                ("detector".into(), model.choice().name().into()),
                ("arm".into(), spec.arm.name().into()),
            ],
        },
        (cell.table_top_m, cell.table_half_extents_m),
    )?;
    recorder.start_command(&JointCommand::hold(
        q_start.clone(),
        setup.kp.clone(),
        setup.kd.clone(),
    ))?;
    Ok(Prepared {
        arm,
        recorder,
        setup,
        q_start,
    })
}
