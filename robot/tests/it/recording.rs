//! Recordings: write → read back → equal, determinism, atomic writes, timing flaws, damaged
//! files, imports from other tools, and an independent decode with the reference ROS 2
//! decoder (`mcap_ros2`, Python).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use copre_robot::recording::{
    CommandSource, GroundTruth, RecordingMeta, RecordingWriter, quantize_t_secs,
    read_float64_array, read_ground_truth, read_recording, read_vector3_stamped, summarize,
};
use copre_robot::{Error, JointCommand, JointState, Sample};
use serde_json::json;

const URDF: &str = "<robot name=\"two_link\"><link name=\"base\"/></robot>";
const PERIOD_SECS: f64 = 0.002;

fn meta() -> RecordingMeta {
    RecordingMeta {
        robot: "two_link".into(),
        joint_names: vec!["shoulder".into(), "elbow".into(), "wrist".into()],
        sample_period_secs: PERIOD_SECS,
        producer: "copre_robot integration test".into(),
        extra: BTreeMap::from([
            ("seed".into(), "7".into()),
            ("trial".into(), "push 1.5 N".into()),
        ]),
    }
}

/// A sample at step `i`, with values that differ per joint, field and step.
fn sample(i: usize) -> Sample {
    let t = i as f64 * PERIOD_SECS;
    let f = |k: f64| {
        (0..3)
            .map(|j| (k + j as f64 * 0.37 + t * 3.1).sin() * (1.0 + k))
            .collect()
    };
    Sample {
        state: JointState {
            t_secs: quantize_t_secs(t),
            q_rad: f(0.0),
            qd_rad_s: f(1.0),
            tau_nm: f(2.0),
        },
        command: JointCommand {
            q_rad: f(3.0),
            qd_rad_s: f(4.0),
            tau_ff_nm: f(5.0),
            kp: vec![40.0 + i as f64, 30.0, 20.0],
            kd: vec![1.0, 0.5 + 1e-3 * i as f64, 0.25],
        },
    }
}

/// What [`write_full`] wrote besides the samples.
struct Written {
    samples: Vec<Sample>,
    ground_truth: GroundTruth,
    score: Vec<(f64, Vec<f64>)>,
    force: Vec<(f64, String, [f64; 3])>,
}

/// Writes a recording with every channel copre knows: 120 samples, ground truth, extras.
fn write_full(path: &Path) -> Written {
    let mut w = RecordingWriter::create(path, &meta(), Some(URDF)).unwrap();
    let samples: Vec<Sample> = (0..120).map(sample).collect();
    let mut gt = GroundTruth {
        contact_wrench_frame_id: Some("world".into()),
        ..Default::default()
    };
    let mut score = Vec::new();
    let mut force = Vec::new();
    for (i, s) in samples.iter().enumerate() {
        w.write_sample(s).unwrap();
        let t = s.state.t_secs;
        let fw = [0.1 * i as f64, -0.5, 1.5];
        let tw = [0.0, 0.01 * i as f64, -0.02];
        w.write_contact_wrench(t, "world", fw, tw).unwrap();
        gt.contact_wrench.push((t, fw, tw));
        let label = (40..80).contains(&i);
        w.write_contact_label(t, label).unwrap();
        gt.contact_label.push((t, label));
        let v = vec![i as f64 * 0.5, -(i as f64)];
        w.write_float64_array("/copre/score", t, &v, &["score", "normalised"])
            .unwrap();
        score.push((t, v));
        let f = [1.0, 2.0 * i as f64, -3.0];
        w.write_vector3_stamped("/copre/force", t, "world", f)
            .unwrap();
        force.push((t, "world".to_string(), f));
    }
    for (t, e) in [
        (
            0.0,
            json!({"kind": "trial", "stack_g": 300, "speed_m_s": 0.02}),
        ),
        (0.08, json!({"kind": "t_ref", "t_secs": 0.08})),
        (0.16, json!({"kind": "push_end", "t_secs": 0.16})),
    ] {
        w.write_event(t, &e).unwrap();
        gt.events.push((t, e));
    }
    w.write_float64_array("/ground_truth/penetration_m", 0.1, &[1e-4], &[])
        .unwrap();
    gt.other_arrays.insert(
        "/ground_truth/penetration_m".into(),
        vec![(0.1, vec![1e-4])],
    );
    w.finish().unwrap();
    Written {
        samples,
        ground_truth: gt,
        score,
        force,
    }
}

#[test]
fn write_then_read_gives_back_everything() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("full.mcap");
    let written = write_full(&path);
    let rec = read_recording(&path).unwrap();
    assert_eq!(rec.path, path);
    assert_eq!(rec.meta, meta());
    assert_eq!(rec.urdf_text.as_deref(), Some(URDF));
    assert_eq!(rec.command_source, CommandSource::Recorded);
    assert_eq!(rec.states_before_first_command, 0);
    assert_eq!(rec.joint_states_topic, "/joint_states");
    assert_eq!(rec.samples.len(), written.samples.len());
    for (got, want) in rec.samples.iter().zip(&written.samples) {
        assert_eq!(got, want, "bit-exact values, times on the nanosecond grid");
    }
    assert!(rec.timing.is_clean(), "{:?}", rec.timing);
    assert!((rec.timing.median_period_secs - PERIOD_SECS).abs() < 1e-9);
    assert_eq!(read_ground_truth(&path).unwrap(), written.ground_truth);
    assert_eq!(
        read_float64_array(&path, "/copre/score").unwrap(),
        written.score
    );
    assert_eq!(
        read_vector3_stamped(&path, "/copre/force").unwrap(),
        written.force
    );
    let e = read_float64_array(&path, "/copre/nothing")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("full.mcap") && e.contains("/copre/nothing"),
        "{e}"
    );
    let e = read_float64_array(&path, "/copre/force")
        .unwrap_err()
        .to_string();
    assert!(e.contains("Vector3Stamped"), "type mismatch is named: {e}");
}

#[test]
fn commands_stay_in_force_until_the_next_and_early_states_are_dropped() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("hold.mcap");
    let mut w = RecordingWriter::create(&path, &meta(), None).unwrap();
    let s: Vec<Sample> = (0..10).map(sample).collect();
    w.write_state(&s[0].state).unwrap(); // before any command: dropped
    w.write_command(s[1].state.t_secs, &s[1].command).unwrap();
    for x in &s[1..5] {
        w.write_state(&x.state).unwrap();
    }
    // A command between samples, then a state exactly at the time of a second command.
    w.write_command(s[5].state.t_secs - 0.001, &s[5].command)
        .unwrap();
    w.write_state(&s[5].state).unwrap();
    w.write_sample(&s[6]).unwrap();
    w.finish().unwrap();
    let rec = read_recording(&path).unwrap();
    assert_eq!(rec.states_before_first_command, 1);
    assert_eq!(rec.urdf_text, None);
    let cmds: Vec<&JointCommand> = rec.samples.iter().map(|x| &x.command).collect();
    assert_eq!(
        cmds,
        [
            &s[1].command,
            &s[1].command,
            &s[1].command,
            &s[1].command,
            &s[5].command,
            &s[6].command
        ]
    );
    assert_eq!(rec.samples[0].state, s[1].state);
}

#[test]
fn a_copy_keeps_the_chosen_channels_and_takes_new_ones() {
    // What `copre detect --out` does: copy the input without an earlier run's /copre/*
    // channels, then add its own.
    let dir = tempfile::tempdir().unwrap();
    let (src, out) = (dir.path().join("in.mcap"), dir.path().join("out.mcap"));
    let written = write_full(&src);
    let mut w = RecordingWriter::create_copy(&out, &src, |t| !t.starts_with("/copre/")).unwrap();
    let new_score: Vec<(f64, Vec<f64>)> = written
        .samples
        .iter()
        .map(|s| (s.state.t_secs, vec![7.0, s.state.t_secs]))
        .collect();
    for (t, v) in &new_score {
        w.write_float64_array("/copre/score", *t, v, &["score", "t"])
            .unwrap();
    }
    let detect = BTreeMap::from([("model".to_string(), "m1".to_string())]);
    w.write_metadata("copre_detect", &detect).unwrap();
    assert!(w.write_metadata("copre", &detect).is_err());
    let extra = sample(200);
    w.write_sample(&extra).unwrap();
    w.finish().unwrap();

    let rec = read_recording(&out).unwrap();
    assert_eq!(rec.meta, meta());
    assert_eq!(rec.urdf_text.as_deref(), Some(URDF));
    assert_eq!(rec.samples[..written.samples.len()], written.samples[..]);
    assert_eq!(rec.samples.last(), Some(&extra));
    assert_eq!(read_ground_truth(&out).unwrap(), written.ground_truth);
    assert_eq!(read_float64_array(&out, "/copre/score").unwrap(), new_score);
    assert!(
        read_vector3_stamped(&out, "/copre/force").is_err(),
        "dropped"
    );
    let s = summarize(&out).unwrap();
    assert_eq!(s.metadata["copre_detect"], detect);
    assert_eq!(s.profile, "ros2");
}

#[test]
fn the_same_calls_give_byte_identical_files() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.mcap"), dir.path().join("b.mcap"));
    write_full(&a);
    write_full(&b);
    let (ba, bb) = (std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    assert!(
        ba == bb,
        "files differ ({} vs {} bytes)",
        ba.len(),
        bb.len()
    );
    // Chunked and zstd-compressed.
    let summary = mcap::Summary::read(&ba).unwrap().unwrap();
    assert!(!summary.chunk_indexes.is_empty());
    for c in &summary.chunk_indexes {
        assert_eq!(c.compression, "zstd");
        assert!(c.compressed_size * 2 < c.uncompressed_size, "{c:?}");
    }
}

#[test]
fn writing_is_atomic() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("atomic.mcap");
    let mut w = RecordingWriter::create(&path, &meta(), Some(URDF)).unwrap();
    w.write_sample(&sample(0)).unwrap();
    assert!(!path.exists(), "nothing at the destination before finish");
    let names = |d: &Path| -> Vec<String> {
        std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect()
    };
    assert_eq!(
        names(dir.path()).len(),
        1,
        "only the temporary file, beside the destination"
    );
    drop(w);
    assert!(
        names(dir.path()).is_empty(),
        "a dropped writer leaves nothing"
    );

    // An existing file is replaced only on finish.
    std::fs::write(&path, b"old").unwrap();
    let mut w = RecordingWriter::create(&path, &meta(), None).unwrap();
    w.write_sample(&sample(0)).unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), b"old");
    w.finish().unwrap();
    assert_eq!(read_recording(&path).unwrap().samples, vec![sample(0)]);
    assert_eq!(
        names(dir.path()),
        vec!["atomic.mcap".to_string()],
        "no temporary file left"
    );

    // A missing folder, or a "folder" that is a file, gives an error naming it.
    let missing = dir.path().join("no_such_dir");
    let e = RecordingWriter::create(&missing.join("x.mcap"), &meta(), None)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains(&format!("the folder {} does not exist", missing.display())),
        "{e}"
    );
    let file_as_dir = dir.path().join("atomic.mcap").join("x.mcap");
    let e = RecordingWriter::create(&file_as_dir, &meta(), None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("atomic.mcap"), "{e}");
}

#[test]
fn timing_report_finds_a_gap_and_a_duplicate() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("flaws.mcap");
    let mut w = RecordingWriter::create(&path, &meta(), None).unwrap();
    // Steps 0..=9, then 14..=19 (a gap of 5 periods), and step 16 written twice.
    let steps = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 14, 15, 16, 16, 17, 18, 19];
    for &i in &steps {
        w.write_sample(&sample(i)).unwrap();
    }
    w.finish().unwrap();
    let rec = read_recording(&path).unwrap();
    assert_eq!(
        rec.samples.len(),
        steps.len(),
        "flaws are reported, not repaired"
    );
    assert_eq!(rec.timing.duplicates, vec![13]);
    assert_eq!(rec.timing.gaps.len(), 1);
    assert_eq!(rec.timing.gaps[0].0, 10);
    assert!((rec.timing.gaps[0].1 - 5.0 * PERIOD_SECS).abs() < 1e-9);
    assert!(rec.timing.non_monotonic.is_empty());
}

#[test]
fn the_normal_reader_never_decodes_ground_truth() {
    // A ground-truth channel of the wrong type: read_ground_truth refuses it, read_recording
    // does not even look at it.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("gt.mcap");
    let mut w = RecordingWriter::create(&path, &meta(), None).unwrap();
    w.write_sample(&sample(0)).unwrap();
    w.write_float64_array("/ground_truth/contact_wrench", 0.0, &[1.0], &[])
        .unwrap();
    w.finish().unwrap();
    assert_eq!(read_recording(&path).unwrap().samples.len(), 1);
    let e = read_ground_truth(&path).unwrap_err().to_string();
    assert!(
        e.contains("/ground_truth/contact_wrench") && e.contains("WrenchStamped"),
        "{e}"
    );
}

#[test]
fn summary_lists_channels_counts_times_and_metadata() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sum.mcap");
    write_full(&path);
    let s = summarize(&path).unwrap();
    assert_eq!(s.profile, "ros2");
    let topics: Vec<&str> = s.channels.iter().map(|c| c.topic.as_str()).collect();
    assert_eq!(
        topics,
        [
            "/copre/force",
            "/copre/score",
            "/ground_truth/contact_label",
            "/ground_truth/contact_wrench",
            "/ground_truth/events",
            "/ground_truth/penetration_m",
            "/joint_command_gains",
            "/joint_commands",
            "/joint_states",
            "/robot_description",
        ]
    );
    let js = s
        .channels
        .iter()
        .find(|c| c.topic == "/joint_states")
        .unwrap();
    assert_eq!(
        (
            js.schema_name.as_str(),
            js.schema_encoding.as_str(),
            js.message_encoding.as_str()
        ),
        ("sensor_msgs/msg/JointState", "ros2msg", "cdr")
    );
    assert_eq!(js.count, 120);
    assert_eq!(js.first_t_secs, 0.0);
    assert!((js.last_t_secs - 119.0 * PERIOD_SECS).abs() < 1e-9);
    assert!((js.rate_hz().unwrap() - 500.0).abs() < 1e-6);
    assert!((s.duration_secs - 119.0 * PERIOD_SECS).abs() < 1e-9);
    assert_eq!(s.metadata["copre"]["robot"], "two_link");
    assert_eq!(s.metadata["copre"]["seed"], "7");
    assert_eq!(s.message_count, 120 * 7 + 3 + 1 + 1);
}

// ---- damaged files ----

pub(crate) fn recording_error_message(r: copre_robot::Result<impl std::fmt::Debug>) -> String {
    match r {
        Err(e @ Error::Recording { .. }) => e.to_string(),
        other => panic!("expected Error::Recording, got {other:?}"),
    }
}

#[test]
fn a_missing_file_is_an_io_error_naming_it() {
    let path = PathBuf::from("/nonexistent/copre/x.mcap");
    let e = read_recording(&path).unwrap_err();
    assert!(
        matches!(e, Error::Io { ref path, .. } if path.ends_with("x.mcap")),
        "{e:?}"
    );
    assert!(e.to_string().contains("/nonexistent/copre/x.mcap"));
}

#[test]
fn bad_magic_and_garbage_are_refused_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("magic.mcap");
    write_full(&path);
    let mut bytes = std::fs::read(&path).unwrap();
    bytes[1] ^= 0xff;
    std::fs::write(&path, &bytes).unwrap();
    let e = recording_error_message(read_recording(&path));
    assert!(e.contains("magic.mcap") && e.contains("magic"), "{e}");
    std::fs::write(&path, "not an MCAP file at all").unwrap();
    assert!(recording_error_message(summarize(&path)).contains("magic.mcap"));
}

#[test]
fn every_truncation_is_an_error_and_never_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cut.mcap");
    write_full(&path);
    let bytes = std::fs::read(&path).unwrap();
    let cut_path = dir.path().join("cut_short.mcap");
    let mut tried = 0;
    for len in (0..bytes.len()).step_by(97).chain([bytes.len() - 1]) {
        std::fs::write(&cut_path, &bytes[..len]).unwrap();
        let e = recording_error_message(read_recording(&cut_path));
        assert!(e.contains("cut_short.mcap"), "{e}");
        assert!(read_ground_truth(&cut_path).is_err());
        assert!(summarize(&cut_path).is_err());
        tried += 1;
    }
    assert!(tried > 20, "{tried} truncations tried");
}

#[test]
fn flipped_bytes_give_an_error_or_a_valid_result_never_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("flip.mcap");
    let written = write_full(&path);
    let bytes = std::fs::read(&path).unwrap();
    let bad = dir.path().join("flipped.mcap");
    let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut next = move || {
        // xorshift64*: a fixed sequence, so a failure reproduces.
        state ^= state >> 12;
        state ^= state << 25;
        state ^= state >> 27;
        state.wrapping_mul(0x2545_f491_4f6c_dd1d)
    };
    let (mut refused, mut accepted) = (0, 0);
    for _ in 0..400 {
        let mut b = bytes.clone();
        for _ in 0..1 + next() % 3 {
            let at = (next() % b.len() as u64) as usize;
            b[at] ^= 1 + (next() % 255) as u8;
        }
        std::fs::write(&bad, &b).unwrap();
        match read_recording(&bad) {
            Err(Error::Recording { path, message }) => {
                assert_eq!(path, bad);
                assert!(!message.is_empty());
                refused += 1;
            }
            Err(e) => panic!("unexpected error kind {e:?}"),
            Ok(rec) => {
                // Flips the CRCs cannot see (an unused index, a skipped record) must not change
                // what is read.
                assert_eq!(rec.samples, written.samples);
                accepted += 1;
            }
        }
        let _ = read_ground_truth(&bad);
        let _ = summarize(&bad);
    }
    assert!(refused > 300, "refused {refused}, accepted {accepted}");
}

// ---- files made with the mcap crate directly: other tools' files and damaged messages ----

const JOINT_STATE_SCHEMA: &str = "std_msgs/Header header\nstring[] name\nfloat64[] position\n\
    float64[] velocity\nfloat64[] effort\n\
    ================================================================================\n\
    MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n\
    ================================================================================\n\
    MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n";

/// `(topic, log_time_ns, CDR bytes)` of one message written with the mcap crate directly.
pub(crate) type RawMessage<'a> = (&'a str, u64, Vec<u8>);

/// A damaged file: its messages, its copre metadata, and what the error must say.
type Case<'a> = (
    Vec<RawMessage<'a>>,
    Option<BTreeMap<String, String>>,
    &'a str,
);

/// A minimal little-endian CDR JointState encoder, written apart from the library's.
pub(crate) fn cdr_joint_state(
    t_ns: u64,
    names: &[&str],
    p: &[f64],
    v: &[f64],
    e: &[f64],
) -> Vec<u8> {
    let (sec, nanosec) = ((t_ns / 1_000_000_000) as i32, (t_ns % 1_000_000_000) as u32);
    cdr_joint_state_stamped(sec, nanosec, names, p, v, e)
}

/// [`cdr_joint_state`] with the stamp's two fields as given (also out of range).
pub(crate) fn cdr_joint_state_stamped(
    sec: i32,
    nanosec: u32,
    names: &[&str],
    p: &[f64],
    v: &[f64],
    e: &[f64],
) -> Vec<u8> {
    let mut b = vec![0u8, 1, 0, 0];
    let align = |b: &mut Vec<u8>, n: usize| {
        while !(b.len() - 4).is_multiple_of(n) {
            b.push(0)
        }
    };
    let u32_ = |b: &mut Vec<u8>, x: u32| {
        align(b, 4);
        b.extend_from_slice(&x.to_le_bytes())
    };
    u32_(&mut b, sec as u32);
    u32_(&mut b, nanosec);
    u32_(&mut b, 1);
    b.push(0); // frame_id ""
    u32_(&mut b, names.len() as u32);
    for n in names {
        u32_(&mut b, n.len() as u32 + 1);
        b.extend_from_slice(n.as_bytes());
        b.push(0);
    }
    for arr in [p, v, e] {
        u32_(&mut b, arr.len() as u32);
        for x in arr {
            align(&mut b, 8);
            b.extend_from_slice(&x.to_le_bytes());
        }
    }
    b
}

/// A little-endian CDR `std_msgs/msg/String`.
pub(crate) fn cdr_string(text: &str) -> Vec<u8> {
    let mut b = vec![0u8, 1, 0, 0];
    b.extend_from_slice(&(text.len() as u32 + 1).to_le_bytes());
    b.extend_from_slice(text.as_bytes());
    b.push(0);
    b
}

/// Writes `/joint_states`-like messages `(topic, log_time_ns, cdr)` with the mcap crate, as
/// another tool would, optionally with copre metadata; `/robot_description` messages are
/// `std_msgs/msg/String` ([`cdr_string`]).
pub(crate) fn write_raw(
    path: &Path,
    messages: &[RawMessage],
    copre_meta: Option<BTreeMap<String, String>>,
) {
    let file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .library("rosbag2 (test)")
        .create(file)
        .unwrap();
    if let Some(m) = copre_meta {
        w.write_metadata(&mcap::records::Metadata {
            name: "copre".into(),
            metadata: m,
        })
        .unwrap();
    }
    let schema = w
        .add_schema(
            "sensor_msgs/msg/JointState",
            "ros2msg",
            JOINT_STATE_SCHEMA.as_bytes(),
        )
        .unwrap();
    let string_schema = w
        .add_schema("std_msgs/msg/String", "ros2msg", b"string data\n")
        .unwrap();
    let mut channels = BTreeMap::new();
    for (i, (topic, t, data)) in messages.iter().enumerate() {
        let ch = *channels.entry(topic.to_string()).or_insert_with(|| {
            let s = if *topic == "/robot_description" {
                string_schema
            } else {
                schema
            };
            w.add_channel(s, topic, "cdr", &BTreeMap::new()).unwrap()
        });
        let header = mcap::records::MessageHeader {
            channel_id: ch,
            sequence: i as u32,
            log_time: *t,
            publish_time: *t,
        };
        w.write_to_known_channel(&header, data).unwrap();
    }
    w.finish().unwrap();
}

pub(crate) fn copre_metadata() -> BTreeMap<String, String> {
    BTreeMap::from([
        ("format_version".into(), "1".into()),
        ("robot".into(), "two_link".into()),
        ("joint_names".into(), r#"["a","b"]"#.into()),
        ("sample_period_secs".into(), "0.01".into()),
        ("producer".into(), "test".into()),
    ])
}

#[test]
fn imports_joint_states_written_by_other_tools() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("rosbag.mcap");
    // 20 ms samples on a namespaced topic, stamped 1.7e9 s; message 3 lists the joints in
    // another order; log times lag the stamps by 1 ms.
    let t0 = 1_700_000_000_000_000_000u64;
    let msgs: Vec<RawMessage> = (0..6u64)
        .map(|i| {
            let t = t0 + i * 20_000_000;
            let x = i as f64;
            let data = if i == 3 {
                cdr_joint_state(t, &["b", "a"], &[x + 0.5, x], &[-x, x], &[2.0 * x, x * x])
            } else {
                cdr_joint_state(t, &["a", "b"], &[x, x + 0.5], &[x, -x], &[x * x, 2.0 * x])
            };
            ("/arm/joint_states", t + 1_000_000, data)
        })
        .collect();
    write_raw(&path, &msgs, None);
    let rec = read_recording(&path).unwrap();
    assert_eq!(rec.joint_states_topic, "/arm/joint_states");
    assert_eq!(rec.meta.joint_names, vec!["a", "b"]);
    assert_eq!(rec.meta.producer, "rosbag2 (test)");
    assert!(
        (rec.meta.sample_period_secs - 0.02).abs() < 1e-6,
        "{}",
        rec.meta.sample_period_secs
    );
    assert_eq!(rec.command_source, CommandSource::Absent);
    assert_eq!(rec.samples.len(), 6);
    for (i, s) in rec.samples.iter().enumerate() {
        let x = i as f64;
        assert_eq!(
            s.state.q_rad,
            vec![x, x + 0.5],
            "sample {i} in the first message's order"
        );
        assert_eq!(s.state.tau_nm, vec![x * x, 2.0 * x]);
        assert_eq!(s.command.kp, vec![0.0, 0.0]);
    }
    assert!(
        (rec.samples[0].state.t_secs - 1.7e9).abs() < 1e-6,
        "header stamp, not log time"
    );
}

#[test]
fn damaged_messages_and_metadata_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.mcap");
    let ok = |t: u64| cdr_joint_state(t, &["a", "b"], &[0.0, 1.0], &[0.0, 1.0], &[0.0, 1.0]);
    let cases: Vec<Case> = vec![
        (
            vec![
                ("/joint_states", 0, ok(0)),
                ("/joint_states", 10, vec![0, 1, 0, 0, 9, 9]),
            ],
            Some(copre_metadata()),
            "`/joint_states` message 1",
        ),
        (
            vec![("/joint_states", 0, vec![7, 7, 7, 7, 7, 7, 7, 7])],
            None,
            "not plain CDR",
        ),
        (
            vec![(
                "/joint_states",
                0,
                cdr_joint_state(0, &["a", "b"], &[0.0, 1.0], &[0.0], &[0.0, 1.0]),
            )],
            Some(copre_metadata()),
            "velocity has 1 entries for 2 joints",
        ),
        (
            vec![
                ("/joint_states", 0, ok(0)),
                (
                    "/joint_states",
                    10,
                    cdr_joint_state(10, &["a", "b", "c"], &[0.0; 3], &[0.0; 3], &[0.0; 3]),
                ),
            ],
            None,
            "name has 3 entries for 2 joints",
        ),
        (
            vec![(
                "/joint_states",
                0,
                cdr_joint_state(0, &["x", "y"], &[0.0; 2], &[0.0; 2], &[0.0; 2]),
            )],
            Some(copre_metadata()),
            "names joints x, y; the recording's joints are a, b",
        ),
        (
            vec![("/joint_states", 0, ok(0))],
            Some({
                let mut m = copre_metadata();
                m.remove("joint_names");
                m
            }),
            "no `joint_names` entry",
        ),
        (
            vec![("/joint_states", 0, ok(0))],
            None,
            "sample period is unknown",
        ),
        (vec![], None, "not a robot recording"),
    ];
    for (msgs, m, want) in cases {
        write_raw(&path, &msgs, m);
        let e = recording_error_message(read_recording(&path));
        assert!(
            e.contains("bad.mcap") && e.contains(want),
            "expected {want:?} in: {e}"
        );
    }
}

// ---- independent check with the reference ROS 2 decoder ----

fn python_decode(path: &Path) -> Option<serde_json::Value> {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/it/decode_ros2.py");
    let ci = std::env::var("CI").is_ok_and(|v| v == "true");
    let out = match std::process::Command::new("python3")
        .arg(&script)
        .arg(path)
        .output()
    {
        Ok(out) => out,
        Err(e) => {
            assert!(!ci, "CI=true but python3 cannot run: {e}");
            eprintln!("SKIPPED: python3 not found ({e}); `pip install mcap mcap-ros2-support`");
            return None;
        }
    };
    if out.status.code() == Some(3) {
        let why = String::from_utf8_lossy(&out.stderr);
        assert!(!ci, "CI=true but {}", why.trim());
        eprintln!(
            "SKIPPED: {}; `pip install mcap mcap-ros2-support` to run this check",
            why.trim()
        );
        return None;
    }
    assert!(
        out.status.success(),
        "decode_ros2.py failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    Some(serde_json::from_slice(&out.stdout).unwrap())
}

/// A float as decode_ros2.py writes it: the hex string of its bits.
fn f64_of(v: &serde_json::Value) -> f64 {
    let s = v.as_str().unwrap_or_else(|| panic!("not a float: {v}"));
    f64::from_bits(u64::from_str_radix(s.trim_start_matches("0x"), 16).unwrap())
}

fn f64s(v: &serde_json::Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(f64_of).collect()
}

fn xyz(v: &serde_json::Value) -> [f64; 3] {
    [f64_of(&v["x"]), f64_of(&v["y"]), f64_of(&v["z"])]
}

fn ns(t_secs: f64) -> u64 {
    (t_secs * 1e9).round() as u64
}

#[test]
fn the_reference_ros2_decoder_reads_what_we_wrote() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("py.mcap");
    let written = write_full(&path);
    let Some(d) = python_decode(&path) else {
        return;
    };
    assert_eq!(d["profile"], "ros2");
    assert_eq!(d["metadata"]["copre"]["robot"], "two_link");
    assert_eq!(
        d["metadata"]["copre"]["joint_names"],
        r#"["shoulder","elbow","wrist"]"#
    );
    assert_eq!(d["metadata"]["copre"]["trial"], "push 1.5 N");
    assert_eq!(
        d["channels"]["/joint_states"]["schema"],
        "sensor_msgs/msg/JointState"
    );
    assert_eq!(d["channels"]["/joint_states"]["schema_encoding"], "ros2msg");
    assert_eq!(d["channels"]["/joint_states"]["message_encoding"], "cdr");
    let m = &d["messages"];
    assert_eq!(m["/robot_description"][0]["msg"]["data"], URDF);

    let states = m["/joint_states"].as_array().unwrap();
    let commands = m["/joint_commands"].as_array().unwrap();
    let gains = m["/joint_command_gains"].as_array().unwrap();
    assert_eq!(states.len(), written.samples.len());
    for (i, s) in written.samples.iter().enumerate() {
        let (js, jc, g) = (&states[i], &commands[i], &gains[i]["msg"]);
        let t = ns(s.state.t_secs);
        assert_eq!(js["log_time"], t);
        assert_eq!(js["publish_time"], t);
        let stamp = &js["msg"]["header"]["stamp"];
        assert_eq!(
            stamp["sec"].as_u64().unwrap() * 1_000_000_000 + stamp["nanosec"].as_u64().unwrap(),
            t
        );
        assert_eq!(js["msg"]["name"], json!(["shoulder", "elbow", "wrist"]));
        assert_eq!(f64s(&js["msg"]["position"]), s.state.q_rad);
        assert_eq!(f64s(&js["msg"]["velocity"]), s.state.qd_rad_s);
        assert_eq!(f64s(&js["msg"]["effort"]), s.state.tau_nm);
        assert_eq!(jc["log_time"], t);
        assert_eq!(f64s(&jc["msg"]["position"]), s.command.q_rad);
        assert_eq!(f64s(&jc["msg"]["velocity"]), s.command.qd_rad_s);
        assert_eq!(f64s(&jc["msg"]["effort"]), s.command.tau_ff_nm);
        let kpkd: Vec<f64> = s.command.kp.iter().chain(&s.command.kd).copied().collect();
        assert_eq!(f64s(&g["data"]), kpkd);
        assert_eq!(g["layout"]["dim"][0]["label"], "kp_kd");
        assert_eq!(
            g["layout"]["dim"][1],
            json!({"label": "joint", "size": 3, "stride": 3})
        );
    }

    let wrench = m["/ground_truth/contact_wrench"].as_array().unwrap();
    for (got, (t, f, tq)) in wrench.iter().zip(&written.ground_truth.contact_wrench) {
        assert_eq!(got["log_time"], ns(*t));
        assert_eq!(got["msg"]["header"]["frame_id"], "world");
        let w = &got["msg"]["wrench"];
        assert_eq!(xyz(&w["force"]), *f);
        assert_eq!(xyz(&w["torque"]), *tq);
    }
    let events = m["/ground_truth/events"].as_array().unwrap();
    for (got, (t, e)) in events.iter().zip(&written.ground_truth.events) {
        assert_eq!(got["log_time"], ns(*t));
        let parsed: serde_json::Value =
            serde_json::from_str(got["msg"]["data"].as_str().unwrap()).unwrap();
        assert_eq!(&parsed, e);
    }
    let labels = m["/ground_truth/contact_label"].as_array().unwrap();
    for (got, (_, l)) in labels.iter().zip(&written.ground_truth.contact_label) {
        assert_eq!(f64s(&got["msg"]["data"]), vec![if *l { 1.0 } else { 0.0 }]);
        assert_eq!(got["msg"]["layout"]["dim"][0]["label"], "in_contact");
    }
    let score = m["/copre/score"].as_array().unwrap();
    for (got, (_, v)) in score.iter().zip(&written.score) {
        assert_eq!(&f64s(&got["msg"]["data"]), v);
        assert_eq!(got["msg"]["layout"]["dim"][0]["label"], "score,normalised");
    }
    let force = m["/copre/force"].as_array().unwrap();
    for (got, (_, frame, v)) in force.iter().zip(&written.force) {
        assert_eq!(got["msg"]["header"]["frame_id"], frame.as_str());
        assert_eq!(xyz(&got["msg"]["vector"]), *v);
    }
    assert_eq!(
        (
            wrench.len(),
            events.len(),
            labels.len(),
            score.len(),
            force.len()
        ),
        (120, 3, 120, 120, 120)
    );
}
