//! The arms a task runs on (`--arm`): the simulated ARX (`sim`), the real ARX driver over the
//! virtual CAN bus whose motors are the same simulated plant in the same scene (`arx-virtual`),
//! and the real ARX driver over SocketCAN (`arx --can IFACE`).
//!
//! [`AppArm`] is what the application (never the loop) sees of an arm beyond `robot::Arm`: the
//! simulated world for the scene set-up, the evaluator and the recording, and the driver's own
//! signals for the recording. A real arm has no world.

use anyhow::Context as _;
use clap::ValueEnum;
use copre_robot::arx::{ArxDriver, ArxDriverConfig, ArxModel, CanBus, SdkMode, open_socketcan};
use copre_robot::{Arm, Chain};
use copre_sim::virtual_bus::{VirtualArxBus, VirtualArxBusConfig};
use copre_sim::workcell::Workcell;
use copre_sim::{ArmWorld, Grasp, RobotKind, SimArm, SimArmConfig};

use crate::usage;

/// An arm on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ArmChoice {
    /// The simulated ARX L5 (plant, SDK, readout and scene in one process).
    Sim,
    /// The ARX driver (MIT frames, the SDK's 500 Hz loop, gravity compensation, safety) over a
    /// virtual CAN bus whose motors drive the same simulated plant and scene.
    #[value(name = "arx-virtual")]
    ArxVirtual,
    /// A real ARX L5 over SocketCAN (`--can IFACE`; a build with the `socketcan` feature).
    Arx,
}

impl ArmChoice {
    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Sim => "sim",
            Self::ArxVirtual => "arx-virtual",
            Self::Arx => "arx",
        }
    }
}

/// What the application sees of an arm beyond `robot::Arm`.
pub trait AppArm: Arm {
    /// The simulated plant and scene (`None` on a real arm).
    fn world(&self) -> Option<&ArmWorld>;

    /// The simulated plant and scene, to put objects in (`None` on a real arm).
    fn world_mut(&mut self) -> Option<&mut ArmWorld>;

    /// Sets what the simulated gripper holds (a real gripper holds what it holds: nothing to
    /// do).
    ///
    /// # Errors
    /// A scene failure.
    fn set_grasp(&mut self, grasp: Grasp) -> anyhow::Result<()>;

    /// The time from which the last command sent acts, s (the recordings' command stamps: a
    /// state measured at or before it keeps the previous command).
    fn command_t_secs(&self) -> f64;

    /// The driver's own signals to record, `(name, value)` (none for the in-process simulator).
    fn driver_signals(&self) -> Vec<(&'static str, f64)>;
}

impl AppArm for SimArm {
    fn world(&self) -> Option<&ArmWorld> {
        Some(SimArm::world(self))
    }

    fn world_mut(&mut self) -> Option<&mut ArmWorld> {
        Some(SimArm::world_mut(self))
    }

    fn set_grasp(&mut self, grasp: Grasp) -> anyhow::Result<()> {
        Ok(SimArm::world_mut(self).set_grasp(Some(grasp))?)
    }

    fn command_t_secs(&self) -> f64 {
        SimArm::command_t_secs(self)
    }

    fn driver_signals(&self) -> Vec<(&'static str, f64)> {
        Vec::new()
    }
}

/// The ARX driver's signals: its mode, its timing, the gripper.
fn arx_signals<B: CanBus>(d: &ArxDriver<B>) -> Vec<(&'static str, f64)> {
    let mut out = vec![
        (
            "driver/damping",
            f64::from(u8::from(matches!(d.mode(), SdkMode::Damping(_)))),
        ),
        ("driver/missed_deadlines", d.missed_deadlines() as f64),
    ];
    if let Some(g) = d.gripper() {
        out.push(("driver/gripper_q_rad", g.q_rad));
    }
    out
}

impl AppArm for ArxDriver<VirtualArxBus> {
    fn world(&self) -> Option<&ArmWorld> {
        Some(self.bus().world())
    }

    fn world_mut(&mut self) -> Option<&mut ArmWorld> {
        Some(self.bus_mut().world_mut())
    }

    fn set_grasp(&mut self, grasp: Grasp) -> anyhow::Result<()> {
        Ok(self.bus_mut().set_grasp(Some(grasp))?)
    }

    fn command_t_secs(&self) -> f64 {
        self.bus().now_secs()
    }

    fn driver_signals(&self) -> Vec<(&'static str, f64)> {
        arx_signals(self)
    }
}

impl AppArm for ArxDriver<Box<dyn CanBus + Send>> {
    fn world(&self) -> Option<&ArmWorld> {
        None
    }

    fn world_mut(&mut self) -> Option<&mut ArmWorld> {
        None
    }

    fn set_grasp(&mut self, _: Grasp) -> anyhow::Result<()> {
        Ok(())
    }

    fn command_t_secs(&self) -> f64 {
        self.bus().now_secs()
    }

    fn driver_signals(&self) -> Vec<(&'static str, f64)> {
        arx_signals(self)
    }
}

/// The simulated ARX at rest at `q0_rad` on its work cell's table.
///
/// # Errors
/// A simulator failure.
pub fn sim_arm(instance_seed: u64, seed: u64, q0_rad: &[f64]) -> anyhow::Result<SimArm> {
    let cell = Workcell::of(RobotKind::Arx);
    let mut config = SimArmConfig::new(RobotKind::Arx, instance_seed, seed, q0_rad.to_vec());
    config.scene = cell.scene_config(&config.scene);
    Ok(SimArm::new(config)?)
}

/// The ARX driver connected over a virtual bus to the simulated ARX at rest at `q0_rad` on its
/// work cell's table (the same plant, realism and scene as [`sim_arm`]'s).
///
/// # Errors
/// A simulator or driver failure.
pub fn virtual_arx(
    instance_seed: u64,
    seed: u64,
    q0_rad: &[f64],
    nominal: &Chain,
) -> anyhow::Result<ArxDriver<VirtualArxBus>> {
    let cell = Workcell::of(RobotKind::Arx);
    let mut config = VirtualArxBusConfig::new(ArxModel::L5, instance_seed, seed, q0_rad.to_vec());
    config.world.scene = cell.scene_config(&config.world.scene);
    let bus = VirtualArxBus::new(config)?;
    ArxDriver::connect(bus, nominal.clone(), ArxDriverConfig::new(ArxModel::L5))
        .context("connecting the ARX driver to the virtual bus")
}

/// The ARX driver on the real arm behind CAN interface `can`.
///
/// # Errors
/// A usage error when the interface is missing or this build has no SocketCAN; a driver failure.
pub fn real_arx(can: &str, nominal: &Chain) -> anyhow::Result<ArxDriver<Box<dyn CanBus + Send>>> {
    let bus = open_socketcan(can).map_err(usage)?;
    ArxDriver::connect(bus, nominal.clone(), ArxDriverConfig::new(ArxModel::L5))
        .with_context(|| format!("connecting the ARX driver on {can}"))
}
