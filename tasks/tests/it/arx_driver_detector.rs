//! The CoPRE detector watching the real ARX driver over the virtual bus: a model trained and
//! calibrated on simulated protocol data (the `copre` binary, as a user runs it) stays quiet
//! while the driver holds the arm at the push path's start, and confirms contact while a 5 N
//! push (the heaviest stack's sliding resistance) acts on the end effector; a detector fault then
//! damps the arm.

use copre_detector::{Decision, ModelArtifact, StreamingDetector};
use copre_motion::{IkConfig, IkSolver};
use copre_robot::arx::{ArxDriver, ArxDriverConfig, ArxModel, DampingCause, SdkMode};
use copre_robot::math::Vector3;
use copre_robot::{Arm, JointCommand, Sample, Wrench, models};
use copre_sim::RobotKind;
use copre_sim::trial::start_configuration;
use copre_sim::virtual_bus::{VirtualArxBus, VirtualArxBusConfig};
use copre_sim::workcell::Workcell;

#[test]
fn detector_on_the_driver_detects_a_push() {
    let dir = tempfile::tempdir().unwrap();
    let (_, model, _, _) = super::quick_arx_model(dir.path(), 15);
    let artifact = ModelArtifact::load(&model).unwrap();
    let chain = artifact.chain().unwrap();
    let mut detector = StreamingDetector::new(artifact, chain).unwrap();

    // The driver on a virtual arm of another instance and run than any recorded one.
    let cell = Workcell::of(RobotKind::Arx);
    let nominal = models::arx_l5().unwrap();
    let solver = IkSolver::new(&nominal, IkConfig::default());
    let q0 = start_configuration(&cell, &solver, cell.push_path(0.04).start()).unwrap();
    let bus =
        VirtualArxBus::new(VirtualArxBusConfig::new(ArxModel::L5, 11, 12, q0.clone())).unwrap();
    let mut arm = ArxDriver::connect(bus, nominal, ArxDriverConfig::new(ArxModel::L5)).unwrap();
    let cmd = JointCommand::hold(q0, cell.kp.clone(), cell.kd.clone());
    arm.send_command(&cmd).unwrap();

    let (push_on, push_off) = (4.0, 6.0);
    let mut first_contact = None;
    let mut false_alarm = None;
    while arm.latest().t_secs < push_off {
        let state = arm.read_state().unwrap();
        let t = state.t_secs;
        // The push ramps to 5 N against the push direction (+x) over 0.2 s.
        let f = 5.0 * ((t - push_on) / 0.2).clamp(0.0, 1.0);
        arm.bus_mut().set_external_wrench((f > 0.0).then(|| Wrench {
            force_n: Vector3::new(-f, 0.0, 0.0),
            torque_nm: Vector3::zeros(),
        }));
        let out = detector
            .push(&Sample {
                state,
                command: cmd.clone(),
            })
            .unwrap();
        if out.decision == Decision::Contact {
            if t < push_on {
                false_alarm.get_or_insert(t);
            } else {
                first_contact.get_or_insert(t);
            }
        }
        arm.send_command(&cmd).unwrap();
    }
    assert_eq!(false_alarm, None, "contact confirmed before the push");
    let t = first_contact.expect("the push was not detected");
    assert!(
        t < push_on + 1.0,
        "detected {:.3} s after the push began",
        t - push_on
    );

    // A sample the detector cannot use (a NaN reading) is a fault; the arm is then damped.
    let mut bad = arm.read_state().unwrap();
    bad.tau_nm[1] = f64::NAN;
    let out = detector
        .push(&Sample {
            state: bad,
            command: cmd.clone(),
        })
        .unwrap();
    assert!(matches!(out.decision, Decision::Fault(_)));
    arm.enter_damping(DampingCause::DetectorFault);
    arm.read_state().unwrap();
    assert_eq!(arm.mode(), SdkMode::Damping(DampingCause::DetectorFault));
}
