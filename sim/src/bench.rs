//! The benchmarks: the push scene alone ([`push_scene`]) and the full push loop with the arm
//! ([`full_loop`]), wall time and real-time factor on one thread.
//!
//! [`push_scene`] is the contact trials' scene without the arm: the table, one book stack, and the
//! robot's end effector driven kinematically at 1 kHz, approaching, pushing the stack at
//! 0.04 m/s and reading the contact wrench every step, trial after trial: the engine's share of
//! the cost. [`full_loop`] runs whole contact trials, arm included.

use std::time::Instant;

use nalgebra::Isometry3;

use crate::{BookStack, EeShape, Error, Result, Scene, SceneConfig};

/// Figures of one benchmark run.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchReport {
    /// Physics steps taken.
    pub steps: usize,
    /// Simulated time, s.
    pub sim_secs: f64,
    /// Wall time of the stepping loop (scene update, step and wrench read), s.
    pub wall_secs: f64,
    /// Steps in which the end effector pushed on the stack (normal force > 0).
    pub contact_steps: usize,
}

impl BenchReport {
    /// Mean wall time per step, µs.
    pub fn us_per_step(&self) -> f64 {
        self.wall_secs * 1e6 / self.steps.max(1) as f64
    }

    /// Simulated seconds per wall second.
    pub fn real_time_factor(&self) -> f64 {
        self.sim_secs / self.wall_secs.max(1e-12)
    }
}

/// Length of one push trial, s: 0.1 s still, 0.5 s closing the 20 mm gap, 1.4 s pushing.
pub const TRIAL_SECS: f64 = 2.0;

/// Runs push trials with `stack` and the end effector `ee` for `sim_secs` in all: each trial
/// builds a fresh scene, waits 0.1 s, then drives the end effector from 20 mm before the stack
/// at 0.04 m/s until the trial's [`TRIAL_SECS`] are up. Scene construction is timed too (it is part
/// of recording many trials).
pub fn push_scene(
    stack: &BookStack,
    ee: &EeShape,
    config: &SceneConfig,
    sim_secs: f64,
) -> Result<BenchReport> {
    if !(sim_secs.is_finite() && sim_secs > 0.0) {
        return Err(Error::InvalidParameter {
            name: "sim_secs",
            value: sim_secs,
            expected: "a finite value > 0",
        });
    }
    let dt = config.dt_secs;
    let total_steps = (sim_secs / dt).round().max(1.0) as usize;
    let trial_steps = (TRIAL_SECS / dt).round() as usize;
    let outer = ee.outer_half_extents_m();
    let mut contact_steps = 0;
    let mut done = 0;
    let start = Instant::now();
    while done < total_steps {
        let mut scene = Scene::new(config)?;
        let top = scene.table_top_z_m();
        scene.add_object(&stack.object(), &stack.resting_pose(top, [0.0, 0.0]))?;
        let x0 = -stack.footprint_m[0] / 2.0 - outer[0] - 0.02;
        let z = top + 0.002 + outer[2];
        scene.set_end_effector(
            ee.shared_shape(),
            ee.friction,
            &Isometry3::translation(x0, 0.0, z),
        )?;
        let steps = trial_steps.min(total_steps - done);
        for k in 1..=steps {
            let t = k as f64 * dt;
            let x = x0 + 0.04 * (t - 0.1).max(0.0);
            scene.set_ee_pose(&Isometry3::translation(x, 0.0, z))?;
            scene.step();
            if scene.ee_contact_wrench()?.normal_force_n > 1e-6 {
                contact_steps += 1;
            }
        }
        done += steps;
    }
    let wall_secs = start.elapsed().as_secs_f64();
    Ok(BenchReport {
        steps: total_steps,
        sim_secs: total_steps as f64 * dt,
        wall_secs,
        contact_steps,
    })
}

/// Figures of the full push loop.
#[derive(Clone, Debug, PartialEq)]
pub struct LoopReport {
    /// Trials run.
    pub trials: usize,
    /// Simulated time, s.
    pub sim_secs: f64,
    /// Wall time, s (setup included: path, inverse kinematics, scene).
    pub wall_secs: f64,
    /// Plant steps simulated.
    pub steps: u64,
    /// Steps the engine ran (the others it skipped: nothing movable near).
    pub engine_steps: u64,
    /// Mean steady push force, N.
    pub push_force_n: f64,
}

impl LoopReport {
    /// Simulated seconds per wall second.
    pub fn real_time_factor(&self) -> f64 {
        self.sim_secs / self.wall_secs.max(1e-12)
    }
}

/// Runs `trials` contact trials of `robot` pushing `stack` at `speed_m_s` through the whole
/// loop (plant, motors, SDK or `LowState`, engine, readout, user loop with IK), unrecorded, on
/// the calling thread, and times them.
///
/// # Errors
/// As [`crate::trial::run_trial`]; `trials` = 0 is an error.
pub fn full_loop(
    robot: crate::RobotKind,
    stack: &BookStack,
    speed_m_s: f64,
    trials: usize,
    scene: &SceneConfig,
) -> Result<LoopReport> {
    if trials == 0 {
        return Err(Error::InvalidParameter {
            name: "trials",
            value: 0.0,
            expected: "at least 1",
        });
    }
    let mut report = LoopReport {
        trials,
        sim_secs: 0.0,
        wall_secs: 0.0,
        steps: 0,
        engine_steps: 0,
        push_force_n: 0.0,
    };
    let start = Instant::now();
    for k in 0..trials {
        let mut spec = crate::trial::TrialSpec::new(
            robot,
            crate::trial::TrialKind::Contact {
                stack: stack.clone(),
                speed_m_s,
            },
            1,
            k as u64 + 1,
        );
        spec.scene = scene.clone();
        let r = crate::trial::run_trial(&spec, None)?;
        report.sim_secs += r.sim_secs;
        report.steps += (r.sim_secs / scene.dt_secs).round() as u64;
        report.engine_steps += r.engine_steps;
        report.push_force_n += r.steady_push_force_n.unwrap_or(0.0) / trials as f64;
    }
    report.wall_secs = start.elapsed().as_secs_f64();
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{RobotKind, paper_stacks};

    #[test]
    fn push_scene_reaches_the_stack() {
        let stack = &paper_stacks(9.81, 1.0).unwrap()[2];
        let ee = EeShape::of(RobotKind::Arx);
        let r = push_scene(stack, &ee, &SceneConfig::default(), 3.0).unwrap();
        assert_eq!(r.steps, 3000);
        // Contact starts once the 20 mm gap is closed at 0.04 m/s after 0.1 s still, at 0.6 s of
        // each trial: 1.4 s of the first trial and 0.4 s of the second.
        assert!(
            (1700..=1850).contains(&r.contact_steps),
            "{}",
            r.contact_steps
        );
        assert!(r.real_time_factor() > 0.0);
    }
}
