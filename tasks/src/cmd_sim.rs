//! `copre sim ...`: the simulator's commands.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;
use clap::{Subcommand, ValueEnum};
use copre_sim::bench::{full_loop, push_scene};
use copre_sim::gauge::{GaugeConfig, measure};
use copre_sim::protocol::{Profile, RecordConfig, prepare_output_dir, record};
use copre_sim::stats::protocol_stats;
use copre_sim::{EeShape, RobotKind, SceneConfig, SimArmConfig, paper_stacks};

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

/// How much of the protocol `copre sim record` writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ProfileArg {
    /// The paper's protocol (ARX: 93 files, 23 simulated minutes; G1: 96 files, 24 minutes).
    Paper,
    /// One repeat per role and speed, 15 s broad runs, five contact trials (for CI).
    Quick,
}

impl From<ProfileArg> for Profile {
    fn from(p: ProfileArg) -> Self {
        match p {
            ProfileArg::Paper => Profile::Paper,
            ProfileArg::Quick => Profile::Quick,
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
    /// Time, on one thread: the push scene alone (2 s trials: table, a 930 g stack, the end
    /// effector closing a 20 mm gap and pushing at 0.04 m/s, 1 kHz, wrench read every step), and
    /// the full push loop (arm plant, motors, controller, engine, readout, user loop with IK:
    /// contact trials with the 930 g stack at 0.04 m/s). With `--protocol`, also the wall time of
    /// recording the robot's whole paper protocol into a temporary folder.
    Bench {
        /// Which robot.
        #[arg(long, value_enum, default_value = "arx")]
        robot: RobotArg,
        /// Simulated seconds of the scene-only benchmark.
        #[arg(long, default_value_t = 10.0)]
        seconds: f64,
        /// rapier solver iterations (substeps).
        #[arg(long, default_value_t = 2)]
        solver_iterations: usize,
        /// Contact trials of the full-loop benchmark (about 7 s each).
        #[arg(long, default_value_t = 5)]
        loop_trials: usize,
        /// Also time recording the whole paper protocol.
        #[arg(long)]
        protocol: bool,
        /// Worker threads for `--protocol`.
        #[arg(long, default_value_t = 1)]
        jobs: usize,
    },
    /// Record the paper's data protocol as MCAP files and a `manifest.json` naming each file's
    /// role (train, validation, calibration, heldout_task, heldout_broad, crossfit, contact),
    /// kind, stack and speed. The manifest is written last, atomically.
    Record {
        /// Which robot.
        #[arg(long, value_enum)]
        robot: RobotArg,
        /// Output folder (created if missing).
        #[arg(long)]
        out: PathBuf,
        /// The robot instance's seed (friction, readout gains, plant perturbation; each run's
        /// seed is derived from it).
        #[arg(long, default_value_t = 7)]
        seed: u64,
        /// How much to record.
        #[arg(long, value_enum, default_value = "paper")]
        profile: ProfileArg,
        /// Worker threads (the files do not depend on it).
        #[arg(long)]
        jobs: Option<usize>,
        /// 0: the runs `--seed` alone gives; any other value draws fresh runs (noise, jitter,
        /// broad paths) on the same robot instance, sharing none with those of 0: recordings
        /// to test a model on that it never saw.
        #[arg(long, default_value_t = 0)]
        runs_seed: u64,
        /// Multiplies the readout's current-noise σ (ARX 0.02 field units, G1 0.03 N·m; no
        /// source gives it, so it is an option to sweep). Default: ARX 3, G1 1.
        #[arg(long)]
        noise_scale: Option<f64>,
        /// Fastest segment speed of the broad contact-free motion, m/s (at least 0.03).
        /// Default: ARX 0.05, G1 0.15.
        #[arg(long)]
        broad_max_speed: Option<f64>,
        /// Fastest tip rotation of the broad contact-free motion, rad/s. Default: ARX 0.3, G1
        /// 0.8.
        #[arg(long)]
        broad_max_rotation: Option<f64>,
        /// Load-dependent gearbox friction: the fraction of the transmitted torque each gear
        /// stage loses to friction (ARX joints 1–3 have two stages, 4–6 one; G1 joints two).
        /// Default: ARX 0.1, G1 0.
        #[arg(long)]
        load_friction: Option<f64>,
    },
    /// For each stack of a recorded protocol, print the contact-induced joint-torque change
    /// against the contact-free variability of the torque around the nominal model's prediction.
    Stats {
        /// A folder written by `copre sim record`.
        dir: PathBuf,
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
            loop_trials,
            protocol,
            jobs,
        } => bench(
            robot.into(),
            seconds,
            solver_iterations,
            loop_trials,
            protocol.then_some(jobs),
        ),
        SimCommand::Record {
            robot,
            out,
            seed,
            profile,
            jobs,
            runs_seed,
            noise_scale,
            broad_max_speed,
            broad_max_rotation,
            load_friction,
        } => {
            let robot: RobotKind = robot.into();
            let d = copre_sim::realism::Realism::for_robot(robot);
            let realism = copre_sim::realism::Realism {
                noise_scale: noise_scale.unwrap_or(d.noise_scale),
                broad: copre_sim::realism::BroadEnvelope {
                    max_speed_m_s: broad_max_speed.unwrap_or(d.broad.max_speed_m_s),
                    max_rotation_rad_s: broad_max_rotation.unwrap_or(d.broad.max_rotation_rad_s),
                    ..d.broad
                },
                load_friction: load_friction.unwrap_or(d.load_friction),
            };
            record_cmd(robot, &out, seed, profile.into(), jobs, runs_seed, realism)
        }
        SimCommand::Stats { dir } => stats_cmd(&dir),
    }
}

fn default_jobs() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
        .min(8)
}

/// A realism value out of range, in the words of the flag that set it.
fn realism_flag_error(e: copre_sim::Error, r: &copre_sim::realism::Realism) -> anyhow::Error {
    let copre_sim::Error::InvalidParameter {
        name,
        value,
        expected,
    } = e
    else {
        return e.into();
    };
    let (flag, expected) = match name {
        "noise_scale" => ("--noise-scale", expected.to_owned()),
        "load_friction" => ("--load-friction", expected.to_owned()),
        "broad.max_speed_m_s" => (
            "--broad-max-speed",
            format!(
                "a speed from the broad motion's slowest, {} m/s, to 0.5 m/s",
                r.broad.min_speed_m_s
            ),
        ),
        "broad.max_rotation_rad_s" => ("--broad-max-rotation", expected.to_owned()),
        _ => return e.into(),
    };
    anyhow::anyhow!("{flag} {value}: expected {expected}")
}

fn record_cmd(
    robot: RobotKind,
    out: &Path,
    seed: u64,
    profile: Profile,
    jobs: Option<usize>,
    runs_seed: u64,
    realism: copre_sim::realism::Realism,
) -> anyhow::Result<ExitCode> {
    realism
        .validate()
        .map_err(|e| crate::usage(realism_flag_error(e, &realism)))?;
    let jobs = jobs.unwrap_or_else(default_jobs);
    if !(1..=64).contains(&jobs) {
        return Err(crate::usage(anyhow::anyhow!(
            "--jobs must be in 1..=64, got {jobs}"
        )));
    }
    prepare_output_dir(out).map_err(crate::usage)?;
    let config = RecordConfig {
        robot,
        seed,
        profile,
        scene: SimArmConfig::new(robot, 0, 0, Vec::new()).scene,
        jobs,
        producer: format!(
            "copre sim record {} --robot {} --seed {seed} --profile {}{}{}",
            env!("CARGO_PKG_VERSION"),
            robot.name(),
            profile.name(),
            if runs_seed == 0 {
                String::new()
            } else {
                format!(" --runs-seed {runs_seed}")
            },
            if realism.is_default_for(robot) {
                String::new()
            } else {
                format!(
                    " --noise-scale {} --broad-max-speed {} --broad-max-rotation {} \
                     --load-friction {}",
                    realism.noise_scale,
                    realism.broad.max_speed_m_s,
                    realism.broad.max_rotation_rad_s,
                    realism.load_friction
                )
            }
        ),
        runs_seed,
        realism,
    };
    let start = Instant::now();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let manifest = record(&config, out, &|e| {
        let k = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        if k.is_multiple_of(10) {
            eprintln!("recorded {k} files (latest {})", e.file);
        }
    })
    .with_context(|| format!("recording into {}", out.display()))?;
    let sim: f64 = manifest.files.iter().map(|e| e.duration_secs).sum();
    let wall = start.elapsed().as_secs_f64();
    println!(
        "recorded {} files ({:.0} simulated s) into {} in {wall:.1} s with {jobs} thread(s); manifest {}",
        manifest.files.len(),
        sim,
        out.display(),
        out.join(copre_sim::protocol::MANIFEST_FILE).display()
    );
    let worst = manifest
        .files
        .iter()
        .filter(|e| e.kind != copre_sim::protocol::RunKind::Contact)
        .map(|e| e.min_table_clearance_m)
        .fold(f64::INFINITY, f64::min);
    println!(
        "contact-free runs: lowest point {:.1} mm above the table",
        worst * 1e3
    );
    Ok(ExitCode::SUCCESS)
}

fn stats_cmd(dir: &Path) -> anyhow::Result<ExitCode> {
    let s = protocol_stats(dir).map_err(crate::usage)?;
    println!(
        "{}: contact-free residual τ − RNEA_nominal(q, q̇, q̈) over {} samples",
        s.robot, s.contact_free_samples
    );
    println!(
        "{:<28} {:>24} {:>22} {:>19}",
        "joint", "mean, task-matched (N·m)", "sd, task-matched (N·m)", "sd, all runs (N·m)"
    );
    for (j, name) in s.joint_names.iter().enumerate() {
        println!(
            "{:<28} {:>24.4} {:>22.4} {:>19.4}",
            name, s.mean_task_nm[j], s.sigma_task_nm[j], s.sigma_all_nm[j]
        );
    }
    println!(
        "{:<12} {:>15} {:>7} {:>9} {:<20} {:>9} {:>12} {:>11} {:>19}",
        "stack",
        "resistance (N)",
        "trials",
        "push (N)",
        "most affected joint",
        "Δτ (N·m)",
        "|Jᵀf| (N·m)",
        "Δτ / sd all",
        "Δτ / sd task-matched"
    );
    for st in &s.stacks {
        println!(
            "{:<12} {:>15.1} {:>7} {:>9.3} {:<20} {:>9.4} {:>12.4} {:>11.2} {:>19.2}",
            st.stack,
            st.f_ref_n,
            st.trials,
            st.push_force_n,
            s.joint_names.get(st.joint).map_or("?", String::as_str),
            st.change_nm[st.joint],
            st.expected_nm[st.joint],
            st.ratio,
            st.ratio_task
        );
    }
    println!(
        "resistance: the stack's reference sliding resistance; push: the engine's mean pushing \
         force; Δτ: the mean torque change over the steady push against the same-speed \
         task-matched twin, on the most affected joint; |Jᵀf|: the change the engine's force \
         explains there; Δτ / sd: Δτ over that joint's contact-free residual sd (around the \
         nominal model) over all contact-free runs, and over the task-matched runs only"
    );
    Ok(ExitCode::SUCCESS)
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

fn bench(
    robot: RobotKind,
    seconds: f64,
    solver_iterations: usize,
    loop_trials: usize,
    protocol_jobs: Option<usize>,
) -> anyhow::Result<ExitCode> {
    if !(1..=1000).contains(&loop_trials) {
        return Err(crate::usage(anyhow::anyhow!(
            "--loop-trials must be in 1..=1000, got {loop_trials}"
        )));
    }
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
    let l = full_loop(robot, stack, 0.04, loop_trials, &config)?;
    println!(
        "full loop ({}, {} trials pushing {} at 0.04 m/s): {:.1} s simulated in {:.3} s wall: \
         real-time factor {:.0}× (engine ran {} of {} steps; mean push {:.2} N)",
        robot.name(),
        l.trials,
        stack.name,
        l.sim_secs,
        l.wall_secs,
        l.real_time_factor(),
        l.engine_steps,
        l.steps,
        l.push_force_n
    );
    if let Some(jobs) = protocol_jobs {
        if !(1..=64).contains(&jobs) {
            return Err(crate::usage(anyhow::anyhow!(
                "--jobs must be in 1..=64, got {jobs}"
            )));
        }
        let dir = std::env::temp_dir().join(format!(
            "copre-bench-{}-{}",
            robot.name(),
            std::process::id()
        ));
        let rc = RecordConfig {
            robot,
            seed: 7,
            profile: Profile::Paper,
            scene: config.clone(),
            jobs,
            producer: "copre sim bench".into(),
            runs_seed: 0,
            realism: copre_sim::realism::Realism::for_robot(robot),
        };
        let start = Instant::now();
        let m = record(&rc, &dir, &|_| {});
        let wall = start.elapsed().as_secs_f64();
        let cleanup = std::fs::remove_dir_all(&dir);
        let m = m.with_context(|| format!("recording into {}", dir.display()))?;
        cleanup.with_context(|| format!("removing {}", dir.display()))?;
        let sim: f64 = m.files.iter().map(|e| e.duration_secs).sum();
        println!(
            "paper protocol ({}): {} files, {:.0} s simulated, recorded in {wall:.1} s wall with \
             {jobs} thread(s) ({:.0}× real time)",
            robot.name(),
            m.files.len(),
            sim,
            sim / wall.max(1e-9)
        );
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn is_usage(r: anyhow::Result<ExitCode>) -> bool {
        matches!(r, Err(e) if e.downcast_ref::<crate::UsageError>().is_some())
    }

    #[test]
    fn bad_arguments_and_unwritable_folders_are_usage_errors() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("a-file");
        std::fs::write(&file, "not a folder").unwrap();
        // A quick recording into `out` with `jobs` threads and the broad speed cap `broad`.
        let record = |robot: RobotArg, out: PathBuf, jobs: usize, broad: f64| SimCommand::Record {
            robot,
            out,
            seed: 1,
            profile: ProfileArg::Quick,
            jobs: Some(jobs),
            runs_seed: 0,
            noise_scale: None,
            broad_max_speed: Some(broad),
            broad_max_rotation: None,
            load_friction: None,
        };
        // An output folder below a regular file cannot be created.
        assert!(is_usage(run(record(
            RobotArg::Arx,
            file.join("protocol"),
            1,
            0.15
        ))));
        assert!(is_usage(run(record(
            RobotArg::G1,
            dir.path().join("x"),
            0,
            0.15
        ))));
        // A realism setting out of range, before anything is written.
        assert!(is_usage(run(record(
            RobotArg::Arx,
            dir.path().join("y"),
            1,
            0.01
        ))));
        assert!(!dir.path().join("y").exists());
        // A folder without a manifest has no statistics.
        assert!(is_usage(run(SimCommand::Stats {
            dir: dir.path().to_path_buf(),
        })));
        assert!(is_usage(run(SimCommand::Bench {
            robot: RobotArg::Arx,
            seconds: 1.0,
            solver_iterations: 2,
            loop_trials: 0,
            protocol: false,
            jobs: 1,
        })));
        assert!(!dir.path().join("x").join("manifest.json").exists());
    }
}
