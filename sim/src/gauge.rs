//! The sliding-resistance gauge: the paper's separate measurement of each stack, a slow push
//! through a force probe, reading the peak force that starts the stack sliding.
//!
//! The probe is a spring scale: its base moves at a constant `speed_m_s` along +x; the tip (the
//! robot's end-effector contact shape, a light dynamic body on a guide) is pulled by a spring and
//! a damper in parallel; the reading is the force they transmit,
//! `F = k·(x_base − x_tip) + c·(v_base − v_tip)`. The compliance loads the stack gradually, as a
//! hand-held gauge does, instead of the impact a rigid probe would deliver. The tip touches the
//! stack's −x face with its lowest point `clearance_m` above the table, so the push acts low on
//! the side and cannot tip the stack (tipping needs `F·h > m·g·L/2`, far beyond these forces).
//!
//! The sliding onset is when the stack has moved `slide_threshold_m`; the peak reading up to then
//! is the force that started it sliding. The mean reading while sliding steadily is reported too.

use nalgebra::{Isometry3, Vector3};
use parry3d::math::Pose;

use crate::{BookStack, EeShape, Error, Result, Scene, SceneConfig};

/// Settings of a gauge measurement.
#[derive(Clone, Debug, PartialEq)]
pub struct GaugeConfig {
    /// The physics scene (table, step, solver).
    pub scene: SceneConfig,
    /// Probe base speed, m/s.
    pub speed_m_s: f64,
    /// Gauge spring stiffness, N/m (a 10 N spring scale with 50 mm travel is 200 N/m).
    pub spring_n_m: f64,
    /// Gauge damping, N·s/m.
    pub damping_n_s_m: f64,
    /// Mass of the probe tip, kg.
    pub tip_mass_kg: f64,
    /// Friction coefficient of the tip's surface. A force gauge pushes through a smooth plate
    /// (default 0): with friction, rapier's solver lets the side contact carry part of the stack's
    /// weight (the problem is statically indeterminate), which biases the reading by several %.
    pub tip_friction: f64,
    /// Gap between the tip and the stack at the start, m.
    pub start_gap_m: f64,
    /// Height of the tip's lowest point above the table, m.
    pub clearance_m: f64,
    /// Stack displacement that counts as sliding, m.
    pub slide_threshold_m: f64,
    /// Time the stack settles on the table before the push, s.
    pub settle_secs: f64,
    /// Stack travel after the onset over which the steady sliding force is averaged, m (the
    /// average covers the second half of it).
    pub steady_travel_m: f64,
    /// Base travel after which the measurement gives up, m.
    pub max_travel_m: f64,
}

impl Default for GaugeConfig {
    fn default() -> Self {
        Self {
            scene: SceneConfig::default(),
            speed_m_s: 0.005,
            spring_n_m: 200.0,
            damping_n_s_m: 3.0,
            tip_mass_kg: 0.05,
            tip_friction: 0.0,
            start_gap_m: 0.002,
            clearance_m: 0.002,
            slide_threshold_m: 0.001,
            settle_secs: 0.3,
            steady_travel_m: 0.02,
            max_travel_m: 0.15,
        }
    }
}

/// One recorded instant of a gauge push.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GaugeSample {
    /// Time since the push started, s.
    pub t_secs: f64,
    /// The gauge reading, N.
    pub force_n: f64,
    /// Push-direction component of the engine's contact force of the tip on the stack, N.
    pub contact_force_n: f64,
    /// Stack displacement along the push since the start, m.
    pub stack_displacement_m: f64,
}

/// The result of measuring one stack.
#[derive(Clone, Debug, PartialEq)]
pub struct GaugeReading {
    /// The peak gauge reading up to the sliding onset: the force that starts sliding, N.
    pub peak_force_n: f64,
    /// Mean reading over the steady part of the slide, N.
    pub steady_force_n: f64,
    /// Time of the sliding onset since the push started, s.
    pub onset_t_secs: f64,
    /// Every step of the push.
    pub trace: Vec<GaugeSample>,
}

/// Measures `stack`'s sliding resistance with a probe of `probe` shape. Fails on a bad
/// configuration, or with [`Error::NoSliding`] if the stack never slides within `max_travel_m`.
pub fn measure(stack: &BookStack, probe: &EeShape, config: &GaugeConfig) -> Result<GaugeReading> {
    for (name, value) in [
        ("speed_m_s", config.speed_m_s),
        ("spring_n_m", config.spring_n_m),
        ("tip_mass_kg", config.tip_mass_kg),
        ("slide_threshold_m", config.slide_threshold_m),
        ("steady_travel_m", config.steady_travel_m),
        ("max_travel_m", config.max_travel_m),
    ] {
        if !(value.is_finite() && value > 0.0) {
            return Err(Error::InvalidParameter {
                name,
                value,
                expected: "a finite value > 0",
            });
        }
    }
    for (name, value) in [
        ("damping_n_s_m", config.damping_n_s_m),
        ("start_gap_m", config.start_gap_m),
        ("clearance_m", config.clearance_m),
        ("tip_friction", config.tip_friction),
        ("settle_secs", config.settle_secs),
    ] {
        if !(value.is_finite() && value >= 0.0) {
            return Err(Error::InvalidParameter {
                name,
                value,
                expected: "a finite value ≥ 0",
            });
        }
    }

    let mut scene = Scene::new(&config.scene)?;
    let top = scene.table_top_z_m();
    let [cx, cy, _] = config.scene.table_top_m;
    let stack_id = scene.add_object(&stack.object(), &stack.resting_pose(top, [cx, cy]))?;
    let settle_steps = (config.settle_secs / scene.dt_secs()).round() as usize;
    for _ in 0..settle_steps {
        scene.step();
    }
    let x_stack0 = scene.world_from_object(stack_id)?.translation.x;

    // Place the tip so that its +x extreme is `start_gap_m` from the stack's −x face and its
    // lowest point `clearance_m` above the table.
    let shape = probe.shared_shape();
    let aabb = shape.compute_aabb(&Pose::IDENTITY);
    let face_x = x_stack0 - stack.footprint_m[0] / 2.0;
    let tip_x0 = face_x - config.start_gap_m - f64::from(aabb.maxs.x);
    let tip_z = top + config.clearance_m - f64::from(aabb.mins.z);
    let tip_pose = Isometry3::translation(tip_x0, cy, tip_z);
    let probe_id = scene.add_probe(
        shape,
        config.tip_friction,
        config.tip_mass_kg,
        &tip_pose,
        Vector3::x(),
    )?;

    let dt = scene.dt_secs();
    let max_steps = (config.max_travel_m / config.speed_m_s / dt).ceil() as usize;
    let mut trace = Vec::with_capacity(max_steps.min(1 << 20));
    let mut onset: Option<(usize, f64)> = None;
    let mut peak = 0.0f64;
    for k in 0..max_steps {
        let t = k as f64 * dt;
        let x_base = tip_x0 + config.speed_m_s * t;
        let force = config.spring_n_m * (x_base - scene.probe_position_m(probe_id)?)
            + config.damping_n_s_m * (config.speed_m_s - scene.probe_velocity_m_s(probe_id)?);
        let contact = -scene.probe_contact_wrench(probe_id)?.force_n.x;
        let displacement = scene.world_from_object(stack_id)?.translation.x - x_stack0;
        trace.push(GaugeSample {
            t_secs: t,
            force_n: force,
            contact_force_n: contact,
            stack_displacement_m: displacement,
        });
        match onset {
            None => {
                peak = peak.max(force);
                if displacement > config.slide_threshold_m {
                    onset = Some((k, displacement));
                }
            }
            Some((k0, d0)) if displacement - d0 >= config.steady_travel_m => {
                let half = d0 + config.steady_travel_m / 2.0;
                let steady: Vec<f64> = trace[k0..]
                    .iter()
                    .filter(|s| s.stack_displacement_m >= half)
                    .map(|s| s.force_n)
                    .collect();
                let steady_force_n = steady.iter().sum::<f64>() / steady.len().max(1) as f64;
                return Ok(GaugeReading {
                    peak_force_n: peak,
                    steady_force_n,
                    onset_t_secs: trace[k0].t_secs,
                    trace,
                });
            }
            Some(_) => {}
        }
        scene.set_probe_force(probe_id, force)?;
        scene.step();
    }
    Err(Error::NoSliding {
        travel_m: config.max_travel_m,
        peak_force_n: peak,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{RobotKind, paper_stacks};

    #[test]
    fn light_stack_reads_its_resistance() {
        let stacks = paper_stacks(9.81, 1.0).unwrap();
        let reading = measure(
            &stacks[0],
            &EeShape::of(RobotKind::Arx),
            &GaugeConfig::default(),
        )
        .unwrap();
        let err = (reading.peak_force_n - 1.5) / 1.5;
        assert!(err.abs() < 0.05, "peak {} N", reading.peak_force_n);
        assert!(
            reading.onset_t_secs > 0.5,
            "the spring must load before the stack slides"
        );
    }

    #[test]
    fn bad_configuration_is_an_error() {
        let stacks = paper_stacks(9.81, 1.0).unwrap();
        let config = GaugeConfig {
            speed_m_s: 0.0,
            ..GaugeConfig::default()
        };
        assert!(measure(&stacks[0], &EeShape::of(RobotKind::G1), &config).is_err());
    }
}
