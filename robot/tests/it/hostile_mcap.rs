//! Hostile but intact MCAP recordings (issue 15): stamps no ROS 2 tool writes are refused
//! naming the file, the topic and the message, never read as another time or dropped.

use copre_robot::recording::read_recording;

use crate::recording::{
    cdr_joint_state, cdr_joint_state_stamped, cdr_string, copre_metadata, recording_error_message,
    write_raw,
};

/// Three states of the two joints of [`copre_metadata`] at 0, 10 and 20 ms, the second
/// stamped `(sec, nanosec)` instead.
fn with_second_stamped(path: &std::path::Path, sec: i32, nanosec: u32) {
    let (p, v, e) = ([0.1, 0.2], [0.0, 0.0], [1.0, 2.0]);
    let names = ["a", "b"];
    write_raw(
        path,
        &[
            ("/joint_states", 0, cdr_joint_state(0, &names, &p, &v, &e)),
            (
                "/joint_states",
                10_000_000,
                cdr_joint_state_stamped(sec, nanosec, &names, &p, &v, &e),
            ),
            (
                "/joint_states",
                20_000_000,
                cdr_joint_state(20_000_000, &names, &p, &v, &e),
            ),
        ],
        Some(copre_metadata()),
    );
}

/// Regression: a stamp with `nanosec` ≥ 1e9 (ROS 2 keeps it below one second) was read as
/// `sec + nanosec / 1e9`, moving the sample by whole seconds without a word. It is now refused,
/// naming the message and the range.
#[test]
fn a_stamp_with_a_second_or_more_of_nanoseconds_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ns.mcap");
    with_second_stamped(&path, 0, 1_500_000_000);
    let e = recording_error_message(read_recording(&path));
    for want in [
        "ns.mcap",
        "`/joint_states` message 1",
        "nanosec is 1500000000",
        "expected 0 to 999999999",
    ] {
        assert!(e.contains(want), "{want:?} missing in: {e}");
    }
    with_second_stamped(&path, 0, 999_999_999);
    assert_eq!(read_recording(&path).unwrap().samples.len(), 3);
}

/// Regression: a state stamped before time zero was read, and `copre detect` then dropped it
/// from its output silently (a recording cannot hold negative times). Such a state, or
/// command, is now refused naming the message and its time.
#[test]
fn a_negative_stamp_is_refused_naming_the_message() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("neg.mcap");
    with_second_stamped(&path, -1, 500_000_000);
    let e = recording_error_message(read_recording(&path));
    for want in [
        "neg.mcap",
        "`/joint_states` message 1",
        "stamped -0.5 s",
        "expected a time at or after 0",
    ] {
        assert!(e.contains(want), "{want:?} missing in: {e}");
    }
}

/// Regression: a second `/robot_description` message with another URDF was ignored (the first
/// won without a word), so a check against the URDF could use the wrong arm's. Two different
/// URDFs are refused naming the message; copies of one (a latched topic) are read.
#[test]
fn two_different_robot_descriptions_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("two.mcap");
    let (p, v, e) = ([0.1, 0.2], [0.0, 0.0], [1.0, 2.0]);
    let names = ["a", "b"];
    let write = |second: &str| {
        write_raw(
            &path,
            &[
                ("/robot_description", 0, cdr_string("<robot name=\"x\"/>")),
                ("/robot_description", 0, cdr_string(second)),
                ("/joint_states", 0, cdr_joint_state(0, &names, &p, &v, &e)),
                (
                    "/joint_states",
                    10_000_000,
                    cdr_joint_state(10_000_000, &names, &p, &v, &e),
                ),
            ],
            Some(copre_metadata()),
        )
    };
    write("<robot name=\"y\"/>");
    let e = recording_error_message(read_recording(&path));
    for want in [
        "two.mcap",
        "`/robot_description` message 1 holds another URDF than message 0",
        "expected one URDF",
    ] {
        assert!(e.contains(want), "{want:?} missing in: {e}");
    }
    write("<robot name=\"x\"/>");
    let rec = read_recording(&path).unwrap();
    assert_eq!(rec.urdf_text.as_deref(), Some("<robot name=\"x\"/>"));
}

/// Regression: a recording whose joint names held a control character (a terminal escape)
/// was read, and `log info` printed it raw. It is refused, the name shown escaped.
#[test]
fn a_joint_name_with_a_control_character_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("esc.mcap");
    let (p, v, e) = ([0.1, 0.2], [0.0, 0.0], [1.0, 2.0]);
    let names = ["a\u{1b}[2J", "b"];
    write_raw(
        &path,
        &[
            ("/joint_states", 0, cdr_joint_state(0, &names, &p, &v, &e)),
            (
                "/joint_states",
                10_000_000,
                cdr_joint_state(10_000_000, &names, &p, &v, &e),
            ),
        ],
        None,
    );
    let e = recording_error_message(read_recording(&path));
    for want in ["esc.mcap", r"joint name `a\u{1b}[2J`", "control character"] {
        assert!(e.contains(want), "{want:?} missing in: {e}");
    }
}

/// Regression: messages stored out of log-time order (MCAP allows it) were read in file order,
/// so `detect` printed fault ranges that ran backwards. They are read in log-time order.
#[test]
fn messages_out_of_log_time_order_are_read_in_time_order() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("unsorted.mcap");
    let (p, v, e) = ([0.1, 0.2], [0.0, 0.0], [1.0, 2.0]);
    let names = ["a", "b"];
    let at = |ms: u64| {
        (
            "/joint_states",
            ms * 1_000_000,
            cdr_joint_state(ms * 1_000_000, &names, &p, &v, &e),
        )
    };
    write_raw(
        &path,
        &[at(20), at(0), at(10), at(30)],
        Some(copre_metadata()),
    );
    let rec = read_recording(&path).unwrap();
    let times: Vec<f64> = rec.samples.iter().map(|s| s.state.t_secs).collect();
    assert_eq!(times, [0.0, 0.01, 0.02, 0.03]);
    assert!(
        rec.timing.non_monotonic.is_empty(),
        "{:?}",
        rec.timing.non_monotonic
    );
}

/// Regression: states stamped in wall-clock time against commands stamped from 0 were paired
/// with the last command and scored ("contact at 1700000000.772 s"). Times of states and
/// commands that do not overlap at all are refused as two clocks.
#[test]
fn states_and_commands_on_two_clocks_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("clocks.mcap");
    let (p, v, e) = ([0.1, 0.2], [0.0, 0.0], [1.0, 2.0]);
    let names = ["a", "b"];
    let wall = 1_700_000_000_000_000_000u64;
    let mut msgs = Vec::new();
    for k in 0..5u64 {
        let t = k * 10_000_000;
        msgs.push(("/joint_commands", t, cdr_joint_state(t, &names, &p, &v, &e)));
        msgs.push((
            "/joint_states",
            t,
            cdr_joint_state(wall + t, &names, &p, &v, &e),
        ));
    }
    write_raw(&path, &msgs, Some(copre_metadata()));
    let err = recording_error_message(read_recording(&path));
    for want in [
        "clocks.mcap",
        "do not overlap",
        "different clocks",
        "1700000000",
    ] {
        assert!(err.contains(want), "{want:?} missing in: {err}");
    }
}
