//! Same seed → identical numbers, across the scene and the proprioception models.

use copre_robot::JointState;
use copre_sim::friction::FrictionModel;
use copre_sim::gauge::{GaugeConfig, measure};
use copre_sim::motor::{ArxMotor, MitSetpoint};
use copre_sim::readout::ArxReadout;
use copre_sim::sdk::{ArxSdk, ArxSdkConfig, SdkCommand};
use copre_sim::{EeShape, RobotKind, paper_stacks};

#[test]
fn gauge_runs_are_bit_identical() {
    let config = GaugeConfig {
        max_travel_m: 0.05,
        ..GaugeConfig::default()
    };
    let stack = &paper_stacks(9.81, 1.0).unwrap()[1];
    let a = measure(stack, &EeShape::of(RobotKind::G1), &config).unwrap();
    let b = measure(stack, &EeShape::of(RobotKind::G1), &config).unwrap();
    assert_eq!(a.trace.len(), b.trace.len());
    for (x, y) in a.trace.iter().zip(&b.trace) {
        assert_eq!(x.force_n.to_bits(), y.force_n.to_bits());
        assert_eq!(
            x.stack_displacement_m.to_bits(),
            y.stack_displacement_m.to_bits()
        );
    }
}

/// A toy closed loop of the ARX models (no arm dynamics: a unit-inertia joint per motor) run twice
/// with the same seed gives bit-identical readings; another seed differs.
fn closed_loop(seed: u64) -> copre_sim::Result<Vec<JointState>> {
    let friction = FrictionModel::sample(RobotKind::Arx, seed);
    let mut readout = ArxReadout::l5(seed);
    let mut motors: Vec<ArxMotor> = ArxReadout::L5_MOTORS
        .iter()
        .map(|&k| ArxMotor::new(k))
        .collect();
    let mut q = vec![0.2; 6];
    let mut qd = vec![0.0; 6];
    let mut tau = vec![0.0; 6];
    let mut sdk = ArxSdk::new(ArxSdkConfig::l5(), &q)?;
    let target = SdkCommand {
        q_rad: vec![0.4; 6],
        qd_rad_s: vec![0.0; 6],
        tau_ff_nm: vec![0.0; 6],
    };
    sdk.set_command(&target, Some(0.5))?;
    let mut out = Vec::new();
    let mut setpoints = vec![MitSetpoint::PASSIVE; 6];
    let dt = 0.001;
    for k in 0..1000 {
        let t = k as f64 * dt;
        if k % 2 == 0 {
            let reading = readout.read(t, &q, &qd, &tau)?;
            setpoints = sdk.step(&reading, &[0.0; 6])?;
            out.push(reading);
        }
        for j in 0..6 {
            motors[j].command(&setpoints[j]);
            tau[j] = motors[j].torque_nm(q[j], qd[j]);
            let qdd = (tau[j] - friction.torque_nm(j, qd[j], t)) / 0.05;
            qd[j] += qdd * dt;
            q[j] += qd[j] * dt;
        }
    }
    Ok(out)
}

#[test]
fn proprioception_models_are_deterministic_per_seed() {
    let a = closed_loop(11).unwrap();
    let b = closed_loop(11).unwrap();
    let c = closed_loop(12).unwrap();
    assert_eq!(a, b);
    assert_ne!(a, c);
    // The loop really moved the joints towards the target.
    let last = a.last().unwrap();
    assert!(last.q_rad.iter().all(|&q| q > 0.3), "{:?}", last.q_rad);
}
