//! Contact on a link other than the end effector: the forearm sweeping into a box (the G1's on
//! the table, the ARX's on a pedestal).

use copre_robot::recording::{RecordingMeta, RecordingWriter, read_ground_truth};
use copre_sim::trial::{TrialKind, TrialSpec, run_trial};
use copre_sim::{RobotKind, paper_boxes};

#[test]
fn the_forearm_pushes_the_box_the_hand_stays_clear_and_the_truth_says_which_link() {
    for (robot, link, period) in [
        (RobotKind::G1, "right_elbow_link", 0.02),
        (RobotKind::Arx, "link3", 0.032),
    ] {
        forearm_pushes_the_box(robot, link, period);
    }
}

#[allow(clippy::unwrap_used)]
fn forearm_pushes_the_box(robot: RobotKind, forearm: &str, period: f64) {
    let cell = copre_sim::workcell::Workcell::of(robot);
    let o = cell.link_obstacle.clone().unwrap();
    let boxes = paper_boxes(9.81, 1.0, o.footprint_m, o.height_m).unwrap();
    let chain = copre_sim::sim_arm::nominal_chain(robot).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("link.mcap");
    let meta = RecordingMeta {
        robot: chain.robot_name().to_owned(),
        joint_names: chain.joint_names(),
        sample_period_secs: period,
        producer: "test".into(),
        extra: Default::default(),
    };
    let mut w = RecordingWriter::create(&path, &meta, Some(chain.urdf_text())).unwrap();
    let b = &boxes[2];
    let kind = TrialKind::LinkContact {
        stack: b.clone(),
        speed_m_s: 0.04,
    };
    let r = run_trial(&TrialSpec::new(robot, kind, 7, 3), Some(&mut w)).unwrap();
    w.finish().unwrap();
    // The end effector never touches anything; the forearm's links do.
    assert_eq!(r.contact_steps, 0, "{robot:?} {r:?}");
    let names: Vec<&str> = r.link_contacts.iter().map(|(n, _)| n.as_str()).collect();
    assert!(names.contains(&forearm), "{robot:?} {names:?}");
    assert!(
        !names.iter().any(|n| n.contains("hand") || *n == "link6"),
        "{robot:?} {names:?}"
    );
    // The geometric reference (the link reaching the box's initial volume) and the engine's
    // first contact agree to a few plant steps, within the push.
    let (t_ref, onset) = (r.t_ref_secs.unwrap(), r.contact_onset_secs.unwrap());
    let (t0, t1) = r.push_window_secs.unwrap();
    assert!(
        (t_ref - onset).abs() < 0.02,
        "{robot:?} t_ref {t_ref} onset {onset}"
    );
    assert!(
        t0 < t_ref && t_ref < t1,
        "{robot:?} {t_ref} outside {t0}–{t1}"
    );
    // The box slides along the push; in the steady push the force along it is of the order of
    // the box's sliding resistance (the link meets it at an angle, so part of the force is
    // lateral).
    assert!(r.stack_travel_m.unwrap() > 0.005, "{robot:?} {r:?}");
    let steady = r.steady_push_force_n.unwrap();
    assert!(
        steady > 0.4 * b.target_resistance_n && steady < 1.5 * b.target_resistance_n,
        "{robot:?} steady {steady} N against {} N",
        b.target_resistance_n
    );
    // The recording's label and wrench cover the link contact.
    let gt = read_ground_truth(&path).unwrap();
    assert!(gt.contact_label.iter().any(|(_, on)| *on));
    assert!(gt.contact_wrench.iter().any(|(_, f, _)| f[0] > 0.5));
}
