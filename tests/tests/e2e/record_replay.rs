//! A swinging arm is recorded to MCAP, read back and checked against the physics that made it.

use copre_robot::recording::{RecordingMeta, RecordingWriter, read_recording, summarize};
use copre_robot::{math::default_gravity, models};
use copre_tests::passive_swing;

fn record(dir: &std::path::Path, name: &str) -> (std::path::PathBuf, Vec<copre_robot::Sample>) {
    let chain = models::arx_l5().unwrap();
    let q0 = [0.3, 1.2, 1.0, -0.4, 0.2, 0.1];
    let samples = passive_swing(&chain, &q0, &default_gravity(), 1e-3, 2000, 20);
    let meta = RecordingMeta {
        robot: chain.robot_name().to_string(),
        joint_names: chain.joint_names(),
        sample_period_secs: 0.02,
        producer: "copre_tests record_replay".into(),
        extra: Default::default(),
    };
    let path = dir.join(name);
    let mut w = RecordingWriter::create(&path, &meta, Some(chain.urdf_text())).unwrap();
    for s in &samples {
        w.write_sample(s).unwrap();
    }
    w.finish().unwrap();
    (path, samples)
}

#[test]
fn replay_equals_what_was_recorded_and_obeys_the_model() {
    let dir = tempfile::tempdir().unwrap();
    let (path, samples) = record(dir.path(), "swing.mcap");
    let rec = read_recording(&path).unwrap();
    assert_eq!(rec.samples.len(), samples.len());
    for (a, b) in rec.samples.iter().zip(&samples) {
        assert_eq!(a.state.q_rad, b.state.q_rad);
        assert_eq!(a.state.qd_rad_s, b.state.qd_rad_s);
        assert_eq!(a.state.tau_nm, b.state.tau_nm);
        assert_eq!(a.command, b.command);
        assert!((a.state.t_secs - b.state.t_secs).abs() < 1e-9);
    }
    assert!(rec.timing.is_clean(), "{:?}", rec.timing);
    assert!((rec.timing.median_period_secs - 0.02).abs() < 1e-9);

    // The URDF travels with the recording: the chain rebuilt from it predicts the recorded
    // gravity torques exactly, and the swing conserved energy (RK4 at 1 kHz).
    let chain = copre_robot::Chain::from_urdf_str(
        rec.urdf_text.as_deref().unwrap(),
        "recording",
        Some(models::ARX_BASE),
        Some(models::ARX_TIP),
    )
    .unwrap();
    let g = default_gravity();
    let energy = |s: &copre_robot::Sample| {
        chain.kinetic_energy(&s.state.q_rad, &s.state.qd_rad_s)
            + chain.potential_energy(&s.state.q_rad, &g)
    };
    let e0 = energy(&rec.samples[0]);
    let mut max_ke: f64 = 0.0;
    for s in &rec.samples {
        let tau = chain.gravity_torques(&s.state.q_rad, &g);
        for (a, b) in tau.iter().zip(&s.state.tau_nm) {
            assert!((a - b).abs() < 1e-12);
        }
        max_ke = max_ke.max(chain.kinetic_energy(&s.state.q_rad, &s.state.qd_rad_s));
        assert!(
            (energy(s) - e0).abs() < 1e-6 * max_ke.max(1.0),
            "energy drifted"
        );
    }
    assert!(max_ke > 0.1, "the arm did swing ({max_ke} J)");

    let summary = summarize(&path).unwrap();
    let states = summary
        .channels
        .iter()
        .find(|c| c.topic == "/joint_states")
        .unwrap();
    assert_eq!(states.count as usize, samples.len());
}

#[test]
fn the_same_run_gives_the_same_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let (a, _) = record(dir.path(), "a.mcap");
    let (b, _) = record(dir.path(), "b.mcap");
    assert_eq!(std::fs::read(a).unwrap(), std::fs::read(b).unwrap());
}
