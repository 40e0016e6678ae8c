//! `copre sim record` as a library: the quick protocol's files, their manifest, determinism, and
//! what a failed recording leaves behind.

use std::path::Path;

use copre_robot::recording::{read_ground_truth, read_recording};
use copre_sim::protocol::{
    MANIFEST_FILE, Manifest, Profile, RecordConfig, Role, RunKind, plan, record,
};
use copre_sim::stats::protocol_stats;
use copre_sim::{RobotKind, SceneConfig};

fn config(robot: RobotKind, seed: u64, jobs: usize) -> RecordConfig {
    RecordConfig {
        robot,
        seed,
        profile: Profile::Quick,
        scene: SceneConfig::default(),
        jobs,
        producer: "copre_sim integration test".into(),
        runs_seed: 0,
        realism: copre_sim::realism::Realism::for_robot(robot),
    }
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .expect("the folder lists")
        .map(|e| {
            e.expect("the entry reads")
                .file_name()
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    names.sort();
    names
}

/// Recording the quick ARX protocol twice with the same seed gives byte-identical files and
/// manifest, whatever the number of threads; another seed gives different files. The manifest
/// lists exactly the folder's recordings, each one readable with its samples, roles and ground
/// truth; `stats` reads the folder.
#[test]
fn quick_protocol_is_complete_and_deterministic() {
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    let c = tempfile::tempdir().unwrap();
    let ma = record(&config(RobotKind::Arx, 11, 2), a.path(), &|_| {}).unwrap();
    record(&config(RobotKind::Arx, 11, 1), b.path(), &|_| {}).unwrap();
    record(&config(RobotKind::Arx, 12, 2), c.path(), &|_| {}).unwrap();

    let names = files_in(a.path());
    assert_eq!(names, files_in(b.path()));
    for name in &names {
        let x = std::fs::read(a.path().join(name)).unwrap();
        let y = std::fs::read(b.path().join(name)).unwrap();
        assert!(x == y, "{name} differs between two runs with the same seed");
    }
    let mut differ = 0;
    for e in &ma.files {
        let x = std::fs::read(a.path().join(&e.file)).unwrap();
        let z = std::fs::read(c.path().join(&e.file)).unwrap();
        differ += usize::from(x != z);
    }
    assert_eq!(
        differ,
        ma.files.len(),
        "another seed must change every file"
    );

    // The manifest names every recording in the folder, and nothing else is there.
    let manifest = Manifest::read(a.path()).unwrap();
    assert_eq!(manifest, ma);
    let mut listed: Vec<String> = manifest.files.iter().map(|e| e.file.clone()).collect();
    listed.push(MANIFEST_FILE.into());
    listed.sort();
    assert_eq!(listed, names);
    assert_eq!(
        manifest.files.len(),
        plan(RobotKind::Arx, Profile::Quick, 11).len()
    );
    for role in [
        Role::Train,
        Role::Validation,
        Role::Calibration,
        Role::HeldoutTask,
        Role::HeldoutBroad,
        Role::Contact,
    ] {
        assert!(manifest.files.iter().any(|e| e.role == role), "{role:?}");
    }
    for e in &manifest.files {
        let path = a.path().join(&e.file);
        let rec = read_recording(&path).unwrap();
        assert_eq!(rec.samples.len(), e.samples, "{}", e.file);
        assert!(rec.timing.is_clean(), "{}: {:?}", e.file, rec.timing);
        assert_eq!(
            rec.meta.extra.get("role").map(String::as_str),
            Some(serde_json::to_value(e.role).unwrap().as_str().unwrap())
        );
        let gt = read_ground_truth(&path).unwrap();
        assert_eq!(gt.contact_label.len(), e.samples);
        if e.kind == RunKind::Contact {
            assert_eq!(gt.contact_wrench_frame_id.as_deref(), Some("world"));
            for kind in ["t_ref", "contact_onset", "push_end", "push_start"] {
                assert!(
                    gt.events
                        .iter()
                        .any(|(_, v)| v["kind"] == serde_json::json!(kind)),
                    "{}: no {kind}",
                    e.file
                );
            }
            assert!(gt.contact_label.iter().any(|(_, c)| *c));
            assert!(e.f_ref_n.is_some() && e.stack_mass_kg.is_some());
        } else {
            assert!(gt.contact_label.iter().all(|(_, c)| !*c), "{}", e.file);
            assert_eq!(e.contact_steps, 0, "{}", e.file);
            assert!(e.min_table_clearance_m > 0.0, "{}", e.file);
        }
    }
    let stats = protocol_stats(a.path()).unwrap();
    assert_eq!(stats.stacks.len(), 5);
    // Heavier stacks change the torques more.
    let first = &stats.stacks[0];
    let last = &stats.stacks[4];
    assert!(last.change_nm[last.joint] > 2.0 * first.change_nm[first.joint]);
}

/// A run that fails part-way leaves no manifest, so a folder whose recording broke never looks
/// complete; an earlier recording's manifest and files are removed before recording starts; a
/// folder holding anything a recording does not write is refused untouched.
#[test]
fn a_failed_recording_leaves_no_manifest() {
    let dir = tempfile::tempdir().unwrap();
    let runs = plan(RobotKind::G1, Profile::Quick, 5);
    // An earlier recording in the folder (of the ARX: its files must not survive).
    record(&config(RobotKind::Arx, 5, 1), dir.path(), &|_| {}).unwrap();
    let arx_files = files_in(dir.path());
    // A folder appears where a later recording should go once the first file is written
    // (one job: runs in order), so that run fails part-way.
    let blocked = dir.path().join(&runs[2].file);
    let r = record(&config(RobotKind::G1, 5, 1), dir.path(), &|_| {
        let _ = std::fs::create_dir(&blocked);
    });
    assert!(r.is_err());
    assert!(!dir.path().join(MANIFEST_FILE).exists());
    // No temporary files are left behind either, and none of the earlier recording's.
    for name in files_in(dir.path()) {
        assert!(name.ends_with(".mcap"), "{name}");
        assert!(
            !arx_files.contains(&name) || runs.iter().any(|r| r.file == name),
            "{name} is left from the earlier recording"
        );
    }
    // A folder holding a file no recording writes is refused, and left as it was.
    let other = tempfile::tempdir().unwrap();
    std::fs::write(other.path().join("notes.txt"), "mine").unwrap();
    let e = record(&config(RobotKind::G1, 5, 1), other.path(), &|_| {}).unwrap_err();
    assert!(e.to_string().contains("notes.txt"), "{e}");
    assert_eq!(files_in(other.path()), vec!["notes.txt".to_string()]);
}

/// The G1's quick protocol has three cross-fitting folds, each holding out its own runs.
#[test]
fn g1_manifest_lists_its_folds() {
    let runs = plan(RobotKind::G1, Profile::Quick, 5);
    assert!(
        runs.iter()
            .any(|r| r.role == Role::Crossfit && r.heldout_fold == Some(2))
    );
    assert!(
        runs.iter()
            .filter(|r| r.kind == RunKind::Contact)
            .all(|r| r.fold.is_some())
    );
    assert!(
        plan(RobotKind::Arx, Profile::Quick, 5)
            .iter()
            .all(|r| r.fold.is_none())
    );
}

/// Records one run of `spec` into `dir/name.mcap` and reads its samples back.
#[allow(clippy::unwrap_used)]
fn recorded(
    spec: &copre_sim::trial::TrialSpec,
    dir: &Path,
    name: &str,
) -> Vec<copre_robot::Sample> {
    let nominal = copre_sim::sim_arm::nominal_chain(spec.robot).unwrap();
    let meta = copre_robot::recording::RecordingMeta {
        robot: nominal.robot_name().to_owned(),
        joint_names: nominal.joint_names(),
        sample_period_secs: 0.032,
        producer: "realism test".into(),
        extra: Default::default(),
    };
    let path = dir.join(format!("{name}.mcap"));
    let mut w =
        copre_robot::recording::RecordingWriter::create(&path, &meta, Some(nominal.urdf_text()))
            .unwrap();
    copre_sim::trial::run_trial(spec, Some(&mut w)).unwrap();
    w.finish().unwrap();
    read_recording(&path).unwrap().samples
}

/// The realism options do what they say: `noise_scale` 4 makes the reported torque's
/// sample-to-sample spread at a held pose over 3× that of the default (measured 0.027 → 0.108
/// N·m on joint 1; σ 0.02 field units is 2.3 LSB of the 12-bit torque field), a broad envelope
/// capped at 0.05 m/s keeps the tip's 95th-percentile speed under half the default's (measured
/// 0.059 against 0.221 m/s; the segments' speed profile peaks above their mean),
/// and `record` writes the settings into the manifest and refuses invalid ones.
#[test]
fn realism_options_scale_the_noise_bound_the_broad_speed_and_are_recorded() {
    use copre_sim::realism::{BroadEnvelope, Realism};
    use copre_sim::trial::{TrialKind, TrialSpec};
    let dir = tempfile::tempdir().unwrap();
    let spread = |scale: f64| {
        let mut spec = TrialSpec::new(
            RobotKind::Arx,
            TrialKind::Hold { duration_secs: 4.0 },
            7,
            11,
        );
        spec.realism.noise_scale = scale;
        let s = recorded(&spec, dir.path(), &format!("hold_{scale}"));
        let d: Vec<f64> = s
            .windows(2)
            .filter(|w| w[0].state.t_secs > 1.0)
            .map(|w| w[1].state.tau_nm[0] - w[0].state.tau_nm[0])
            .collect();
        (d.iter().map(|x| x * x).sum::<f64>() / d.len() as f64).sqrt()
    };
    let (one, four) = (spread(1.0), spread(4.0));
    assert!(four > 3.0 * one && four < 4.5 * one, "{one} → {four}");

    let chain = copre_sim::sim_arm::nominal_chain(RobotKind::Arx).unwrap();
    let p95_speed = |envelope: BroadEnvelope| {
        let mut spec = TrialSpec::new(
            RobotKind::Arx,
            TrialKind::Broad {
                duration_secs: 20.0,
            },
            7,
            12,
        );
        spec.realism.broad = envelope;
        let s = recorded(
            &spec,
            dir.path(),
            &format!("broad_{}", envelope.max_speed_m_s),
        );
        let mut v: Vec<f64> = s
            .windows(2)
            .map(|w| {
                let a = chain.tool_pose(&w[0].state.q_rad).translation.vector;
                let b = chain.tool_pose(&w[1].state.q_rad).translation.vector;
                (b - a).norm() / (w[1].state.t_secs - w[0].state.t_secs)
            })
            .collect();
        v.sort_by(f64::total_cmp);
        v[v.len() * 95 / 100]
    };
    let default = p95_speed(BroadEnvelope::WIDE);
    let slow = p95_speed(BroadEnvelope::SLOW);
    assert!(
        slow < 0.5 * default,
        "p95 tip speed {slow} against {default} m/s"
    );

    let mut c = config(RobotKind::Arx, 3, 2);
    c.realism = Realism {
        noise_scale: 2.0,
        ..Realism::ARX
    };
    let out = dir.path().join("rec");
    record(&c, &out, &|_| {}).unwrap();
    let m = Manifest::read(&out).unwrap();
    assert_eq!(m.realism, Some(c.realism));
    let out2 = dir.path().join("rec_default");
    record(&config(RobotKind::Arx, 3, 2), &out2, &|_| {}).unwrap();
    let m2 = Manifest::read(&out2).unwrap();
    assert_eq!(
        m2.realism,
        Some(Realism::ARX),
        "the defaults are written too"
    );
    // A manifest that names no settings was recorded with the first defaults.
    let text = std::fs::read_to_string(out2.join(MANIFEST_FILE)).unwrap();
    let mut json: serde_json::Value = serde_json::from_str(&text).unwrap();
    json.as_object_mut().unwrap().remove("realism");
    let old: Manifest = serde_json::from_value(json).unwrap();
    assert_eq!(old.realism(), Realism::LEGACY);
    c.realism.noise_scale = f64::NAN;
    let out3 = dir.path().join("rec_bad");
    assert!(record(&c, &out3, &|_| {}).is_err());
    assert!(!out3.join(MANIFEST_FILE).exists());
}
