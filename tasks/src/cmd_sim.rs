//! `copre sim ...`: the simulator's commands.

use std::process::ExitCode;

use anyhow::Context;
use clap::{Subcommand, ValueEnum};
use copre_sim::bench::push_scene;
use copre_sim::gauge::{GaugeConfig, measure};
use copre_sim::{EeShape, RobotKind, SceneConfig, paper_stacks};

/// The robot a simulation models.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum RobotArg {
    /// ARX L5.
    Arx,
    /// Unitree G1, right arm.
    G1,
}

impl From<RobotArg> for RobotKind {
    fn from(r: RobotArg) -> Self {
        match r {
            RobotArg::Arx => RobotKind::Arx,
            RobotArg::G1 => RobotKind::G1,
        }
    }
}

/// Subcommands of `copre sim`.
#[derive(Debug, Subcommand)]
pub enum SimCommand {
    /// Measure each book stack's sliding resistance with the force gauge (a slow push through a
    /// spring probe shaped like the robot's end effector) and compare it with the paper's
    /// 1.5, 2.5, 3.5, 4.5 and 5.5 N. Exits with 1 if any stack is off by more than 5 %.
    Gauge {
        /// Whose end-effector shape the probe has.
        #[arg(long, value_enum)]
        robot: RobotArg,
        /// Probe speed, m/s.
        #[arg(long, default_value_t = 0.005)]
        speed_m_s: f64,
    },
    /// Time the push scene (2 s trials: table, a 930 g stack, the end effector closing a 20 mm gap
    /// and pushing at 0.04 m/s, 1 kHz, wrench read every step) on one thread and print the wall
    /// time per step and the real-time factor.
    Bench {
        /// Whose end-effector shape pushes.
        #[arg(long, value_enum, default_value = "arx")]
        robot: RobotArg,
        /// Simulated seconds.
        #[arg(long, default_value_t = 10.0)]
        seconds: f64,
        /// rapier solver iterations (substeps).
        #[arg(long, default_value_t = 4)]
        solver_iterations: usize,
    },
}

/// Runs a `copre sim` subcommand.
pub fn run(cmd: SimCommand) -> anyhow::Result<ExitCode> {
    match cmd {
        SimCommand::Gauge { robot, speed_m_s } => gauge(robot.into(), speed_m_s),
        SimCommand::Bench {
            robot,
            seconds,
            solver_iterations,
        } => bench(robot.into(), seconds, solver_iterations),
    }
}

fn gauge(robot: RobotKind, speed_m_s: f64) -> anyhow::Result<ExitCode> {
    if !(speed_m_s.is_finite() && speed_m_s > 0.0 && speed_m_s <= 0.05) {
        return Err(crate::usage(anyhow::anyhow!(
            "--speed-m-s must be in (0, 0.05] m/s (a slow push), got {speed_m_s}"
        )));
    }
    let config = GaugeConfig {
        speed_m_s,
        ..GaugeConfig::default()
    };
    let stacks = paper_stacks(config.scene.gravity_m_s2, config.scene.table_friction)?;
    let probe = EeShape::of(robot);
    println!(
        "gauge: {} probe ({}), spring {} N/m, {} mm/s, rapier dt {} s, {} solver iterations, Coulomb friction",
        robot.name(),
        probe.name,
        config.spring_n_m,
        speed_m_s * 1e3,
        config.scene.dt_secs,
        config.scene.solver_iterations
    );
    println!(
        "{:<12} {:>8} {:>8} {:>7} {:>7} {:>9} {:>9} {:>9} {:>8} {:>7}",
        "stack",
        "mass_kg",
        "h_mm",
        "mu",
        "kappa",
        "peak_n",
        "steady_n",
        "target_n",
        "err_%",
        "onset_s"
    );
    let mut all_ok = true;
    for stack in &stacks {
        let r =
            measure(stack, &probe, &config).with_context(|| format!("measuring {}", stack.name))?;
        let err = (r.peak_force_n - stack.target_resistance_n) / stack.target_resistance_n * 100.0;
        all_ok &= err.abs() <= 5.0;
        println!(
            "{:<12} {:>8.3} {:>8.1} {:>7.4} {:>7.4} {:>9.3} {:>9.3} {:>9.2} {:>+8.2} {:>7.2}",
            stack.name,
            stack.mass_kg,
            stack.height_m * 1e3,
            stack.mu,
            stack.engine_factor,
            r.peak_force_n,
            r.steady_force_n,
            stack.target_resistance_n,
            err,
            r.onset_t_secs
        );
    }
    if all_ok {
        println!("all stacks within ±5 % of their reference sliding resistance");
        Ok(ExitCode::SUCCESS)
    } else {
        eprintln!("some stacks are more than 5 % off their reference sliding resistance");
        Ok(ExitCode::from(1))
    }
}

fn bench(robot: RobotKind, seconds: f64, solver_iterations: usize) -> anyhow::Result<ExitCode> {
    if !(seconds.is_finite() && seconds > 0.0 && seconds <= 3600.0) {
        return Err(crate::usage(anyhow::anyhow!(
            "--seconds must be in (0, 3600], got {seconds}"
        )));
    }
    if !(1..=64).contains(&solver_iterations) {
        return Err(crate::usage(anyhow::anyhow!(
            "--solver-iterations must be in 1..=64, got {solver_iterations}"
        )));
    }
    let config = SceneConfig {
        solver_iterations,
        ..SceneConfig::default()
    };
    let stacks = paper_stacks(config.gravity_m_s2, config.table_friction)?;
    let stack = &stacks[2];
    let ee = EeShape::of(robot);
    let r = push_scene(stack, &ee, &config, seconds)?;
    println!(
        "push scene ({}, {}): dt {} s, {} solver iterations, Coulomb friction, no contact recycling",
        ee.name, stack.name, config.dt_secs, config.solver_iterations
    );
    println!(
        "{} steps ({} in contact) in {:.3} s wall: {:.2} µs/step, real-time factor {:.0}×",
        r.steps,
        r.contact_steps,
        r.wall_secs,
        r.us_per_step(),
        r.real_time_factor()
    );
    Ok(ExitCode::SUCCESS)
}
