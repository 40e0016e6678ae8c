//! [`read_recording`]: a recording's samples, metadata and URDF, as every detector reads them.
//! It never reads `/ground_truth/*`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::ros2_msgs::{Float64MultiArrayMsg, JointStateMsg, Ros2Message, StringMsg};
use super::scan::{ChannelInfo, Scan, decode_channel, recording_error, scan, stamp_or_log_time_ns};
use super::{
    GROUND_TRUTH_PREFIX, JOINT_COMMAND_GAINS_TOPIC, JOINT_COMMANDS_TOPIC, JOINT_STATES_TOPIC,
    METADATA_NAME, ROBOT_DESCRIPTION_TOPIC, RecordingMeta, TimingReport, t_secs_from_ns,
};
use crate::{JointCommand, JointState, Result, Sample};

/// Where the commands of a recording's samples come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CommandSource {
    /// `/joint_commands` and `/joint_command_gains` were recorded (every copre recording).
    Recorded,
    /// `/joint_commands` was recorded without gains (an imported file): `kp` and `kd` are 0.
    RecordedWithoutGains,
    /// No commands were recorded (an imported state log): every command is all zeros. Such a
    /// recording can be inspected, not used where commands matter (training, prediction).
    Absent,
}

/// A recording as read back.
#[derive(Clone, Debug, PartialEq)]
pub struct Recording {
    /// The file.
    pub path: PathBuf,
    /// Its metadata. For a file without a `copre` record (written by other tools) the robot
    /// is "", the joint names are those of the first state message, the period is the median
    /// sample interval, and the producer is the MCAP header's library.
    pub meta: RecordingMeta,
    /// The URDF from `/robot_description`, if recorded.
    pub urdf_text: Option<String>,
    /// Every state in file order with the command in force at its time: the latest command
    /// whose time is at or before the state's (equal times count as in force). States before
    /// the first command have none and are dropped; see
    /// [`states_before_first_command`](Self::states_before_first_command).
    pub samples: Vec<Sample>,
    /// The sampling flaws of `samples` (indices refer to `samples`).
    pub timing: TimingReport,
    /// Where the commands come from.
    pub command_source: CommandSource,
    /// How many states were dropped because no command had been sent yet.
    pub states_before_first_command: usize,
    /// The topic the states were read from (`/joint_states`, or the one JointState channel of
    /// an imported file).
    pub joint_states_topic: String,
}

/// Reads a recording: copre's own files, or JointState MCAP files from other tools.
///
/// Times are the messages' header stamps (their log time when a stamp is zero), in seconds.
/// Joint states must have position, velocity and effort for every joint; an imported file
/// whose messages list the joints in another order is reordered to the first message's order.
///
/// # Errors
/// [`Error::Io`](crate::Error::Io) if the file cannot be read; [`Error::Recording`](crate::Error::Recording)
/// naming the file and the problem if it is not intact MCAP, the `copre` metadata is
/// incomplete, a message does not decode, a message has arrays of mismatched lengths or
/// another joint count or joint names, a command has no gains at its time, or the file holds
/// no joint states and no `copre` metadata, or a state or command is stamped before time 0.
pub fn read_recording(path: &Path) -> Result<Recording> {
    let scan = scan(path, |c: &ChannelInfo| {
        !c.topic.starts_with(GROUND_TRUTH_PREFIX)
            && (c.topic == ROBOT_DESCRIPTION_TOPIC
                || c.topic == JOINT_COMMAND_GAINS_TOPIC
                || JointStateMsg::matches_schema(&c.schema_name))
    })?;
    let err = |m: String| recording_error(path, m);
    let copre_meta = match scan.metadata.iter().find(|(name, _)| name == METADATA_NAME) {
        Some((_, kv)) => Some(RecordingMeta::from_metadata(kv).map_err(err)?),
        None => None,
    };
    let states_topic = states_topic(&scan, copre_meta.is_some()).map_err(err)?;

    // States.
    let mut joint_names = copre_meta.as_ref().map(|m| m.joint_names.clone());
    let mut states = Vec::new();
    if let Some(ch) = scan.channel(&states_topic) {
        for (i, (log_ns, msg)) in decode_channel::<JointStateMsg>(path, ch)?
            .into_iter()
            .enumerate()
        {
            // An import without names in its messages gets joint1..jointN.
            let names = joint_names.get_or_insert_with(|| {
                if msg.name.is_empty() {
                    (1..=msg.position.len())
                        .map(|j| format!("joint{j}"))
                        .collect()
                } else {
                    msg.name.clone()
                }
            });
            let t_ns = stamp_or_log_time_ns(msg.header.stamp, log_ns);
            if t_ns < 0 {
                return Err(err(negative_time(&states_topic, i, t_ns)));
            }
            let [q, qd, tau] = joint_arrays(&msg, names)
                .map_err(|m| err(format!("`{states_topic}` message {i} at {t_ns} ns: {m}")))?;
            states.push((
                t_ns,
                JointState {
                    t_secs: t_secs_from_ns(t_ns),
                    q_rad: q,
                    qd_rad_s: qd,
                    tau_nm: tau,
                },
            ));
        }
    }
    let joint_names = joint_names.unwrap_or_default();
    if copre_meta.is_none() && joint_names.is_empty() {
        return Err(err(
            "the joint state messages name no joints and there is no `copre` \
                        metadata to name them"
                .into(),
        ));
    }
    let n = joint_names.len();

    // Commands, sorted by time (stable: of equal times the last written wins).
    let (mut commands, command_source) = read_commands(path, &scan, &joint_names)?;
    commands.sort_by_key(|(t, _)| *t);
    check_one_clock(path, &states, &commands)?;

    let mut samples = Vec::with_capacity(states.len());
    let mut states_before_first_command = 0;
    for (t_ns, state) in states {
        let command = match command_source {
            CommandSource::Absent => JointCommand {
                q_rad: vec![0.0; n],
                qd_rad_s: vec![0.0; n],
                tau_ff_nm: vec![0.0; n],
                kp: vec![0.0; n],
                kd: vec![0.0; n],
            },
            _ => match commands.partition_point(|(tc, _)| *tc <= t_ns) {
                0 => {
                    states_before_first_command += 1;
                    continue;
                }
                k => commands[k - 1].1.clone(),
            },
        };
        samples.push(Sample { state, command });
    }
    let times: Vec<f64> = samples.iter().map(|s| s.state.t_secs).collect();
    let timing = TimingReport::from_times(&times);

    let meta = match copre_meta {
        Some(m) => m,
        None => {
            if timing.median_period_secs <= 0.0 {
                return Err(err(
                    "the file has no `copre` metadata and fewer than two joint \
                                states at distinct times, so its sample period is unknown"
                        .into(),
                ));
            }
            RecordingMeta {
                robot: String::new(),
                joint_names,
                sample_period_secs: timing.median_period_secs,
                producer: scan.library.clone(),
                extra: BTreeMap::new(),
            }
        }
    };

    if let Some(name) = meta
        .joint_names
        .iter()
        .find(|n| n.chars().any(char::is_control))
    {
        return Err(err(format!(
            "joint name `{}` has a control character; expected a printable name",
            name.escape_debug()
        )));
    }
    let urdf_text = match scan.channel(ROBOT_DESCRIPTION_TOPIC) {
        Some(ch) => one_description(path, decode_channel::<StringMsg>(path, ch)?)?,
        None => None,
    };

    Ok(Recording {
        path: path.to_path_buf(),
        meta,
        urdf_text,
        samples,
        timing,
        command_source,
        states_before_first_command,
        joint_states_topic: states_topic,
    })
}

/// Refuses states and commands whose times do not overlap at all: every state after the last
/// command or before the first, by more than [`CLOCK_SLACK_NS`]. Such a file stamps the two on
/// different clocks (wall-clock states against commands from 0), and each state would be
/// paired with a command it never followed.
fn check_one_clock(
    path: &Path,
    states: &[(i64, JointState)],
    commands: &[(i64, JointCommand)],
) -> Result<()> {
    let (Some(s0), Some(s1), Some(c0), Some(c1)) = (
        states.iter().map(|(t, _)| *t).min(),
        states.iter().map(|(t, _)| *t).max(),
        commands.first().map(|(t, _)| *t),
        commands.last().map(|(t, _)| *t),
    ) else {
        return Ok(());
    };
    if s0 > c1.saturating_add(CLOCK_SLACK_NS) || s1.saturating_add(CLOCK_SLACK_NS) < c0 {
        return Err(recording_error(
            path,
            format!(
                "the joint states span {} – {} s and the commands {} – {} s: they do not \
                 overlap, so they are stamped on different clocks; expected both on one clock \
                 (re-export with the same time base)",
                t_secs_from_ns(s0),
                t_secs_from_ns(s1),
                t_secs_from_ns(c0),
                t_secs_from_ns(c1)
            ),
        ));
    }
    Ok(())
}

/// How far the states may lie beyond the commands' time span before [`check_one_clock`] calls
/// them another clock's, ns.
const CLOCK_SLACK_NS: i64 = 1_000_000_000;

/// The URDF of `/robot_description`: its one message, or several identical ones (a latched
/// topic republished); refused when two messages hold different URDFs, since which one
/// describes the arm is then unknown.
fn one_description(path: &Path, msgs: Vec<(u64, StringMsg)>) -> Result<Option<String>> {
    let mut texts = msgs.into_iter().map(|(_, m)| m.data).enumerate();
    let Some((_, first)) = texts.next() else {
        return Ok(None);
    };
    if let Some((i, _)) = texts.find(|(_, t)| *t != first) {
        return Err(recording_error(
            path,
            format!(
                "`{ROBOT_DESCRIPTION_TOPIC}` message {i} holds another URDF than message 0; \
                 expected one URDF (one message, or copies of it)"
            ),
        ));
    }
    Ok(Some(first))
}

/// Why a message stamped before time zero is refused: copre's times start at 0 (a recording
/// can hold nothing earlier), and such a sample would otherwise be dropped without a word.
fn negative_time(topic: &str, i: usize, t_ns: i64) -> String {
    format!(
        "`{topic}` message {i} is stamped {} s (header.stamp {t_ns} ns); expected a time at or \
         after 0",
        t_secs_from_ns(t_ns)
    )
}

/// The topic to read states from: `/joint_states`, or else the only JointState channel that
/// is not `/joint_commands` (for imports). `""` when a copre file has none.
fn states_topic(scan: &Scan, has_meta: bool) -> Result<String, String> {
    if scan.channel(JOINT_STATES_TOPIC).is_some() {
        return Ok(JOINT_STATES_TOPIC.into());
    }
    let candidates: Vec<&str> = scan
        .channels
        .iter()
        .filter(|c| {
            JointStateMsg::matches_schema(&c.info.schema_name)
                && c.info.topic != JOINT_COMMANDS_TOPIC
                && !c.info.topic.starts_with(GROUND_TRUTH_PREFIX)
        })
        .map(|c| c.info.topic.as_str())
        .collect();
    match candidates.as_slice() {
        [one] => Ok((*one).into()),
        [] if has_meta => Ok(String::new()),
        [] => Err(
            "no `sensor_msgs/msg/JointState` channel and no `copre` metadata: not a \
                   robot recording"
                .into(),
        ),
        many => Err(format!(
            "no `{JOINT_STATES_TOPIC}` channel and several JointState channels ({}); rename \
             the one to read to `{JOINT_STATES_TOPIC}`",
            many.join(", ")
        )),
    }
}

/// Position, velocity and effort of `msg` in the order of `names`, checking every length.
fn joint_arrays(msg: &JointStateMsg, names: &[String]) -> Result<[Vec<f64>; 3], String> {
    let n = names.len();
    for (field, len) in [
        (
            "name",
            if msg.name.is_empty() {
                n
            } else {
                msg.name.len()
            },
        ),
        ("position", msg.position.len()),
        ("velocity", msg.velocity.len()),
        ("effort", msg.effort.len()),
    ] {
        if len != n {
            return Err(format!(
                "{field} has {len} entries for {n} joints (copre needs position, velocity \
                 and effort of every joint)"
            ));
        }
    }
    let order = joint_order(&msg.name, names)?;
    let pick = |v: &[f64]| match &order {
        None => v.to_vec(),
        Some(o) => o.iter().map(|&j| v[j]).collect(),
    };
    Ok([pick(&msg.position), pick(&msg.velocity), pick(&msg.effort)])
}

/// `None` if `got` is `expected` (or empty: positional), else the index in `got` of each
/// expected joint.
fn joint_order(got: &[String], expected: &[String]) -> Result<Option<Vec<usize>>, String> {
    if got.is_empty() || got == expected {
        return Ok(None);
    }
    let order: Option<Vec<usize>> = expected
        .iter()
        .map(|e| got.iter().position(|g| g == e))
        .collect();
    match order {
        Some(o) if got.len() == expected.len() => Ok(Some(o)),
        _ => Err(format!(
            "names joints {}; the recording's joints are {}",
            got.join(", "),
            expected.join(", ")
        )),
    }
}

/// The recorded commands with their times, and where they came from.
fn read_commands(
    path: &Path,
    scan: &Scan,
    names: &[String],
) -> Result<(Vec<(i64, JointCommand)>, CommandSource)> {
    let n = names.len();
    let Some(ch) = scan.channel(JOINT_COMMANDS_TOPIC) else {
        return Ok((Vec::new(), CommandSource::Absent));
    };
    let err = |m: String| recording_error(path, m);
    // Gains by time; of equal times the last written wins.
    let gains: Option<BTreeMap<i64, Vec<f64>>> = match scan.channel(JOINT_COMMAND_GAINS_TOPIC) {
        None => None,
        Some(g) => {
            let mut map = BTreeMap::new();
            for (i, (log_ns, msg)) in decode_channel::<Float64MultiArrayMsg>(path, g)?
                .into_iter()
                .enumerate()
            {
                if msg.data.len() != 2 * n {
                    return Err(err(format!(
                        "`{JOINT_COMMAND_GAINS_TOPIC}` message {i} has {} values; expected \
                         kp and kd of {n} joints ({})",
                        msg.data.len(),
                        2 * n
                    )));
                }
                map.insert(i64::try_from(log_ns).unwrap_or(i64::MAX), msg.data);
            }
            Some(map)
        }
    };
    let mut out = Vec::new();
    for (i, (log_ns, msg)) in decode_channel::<JointStateMsg>(path, ch)?
        .into_iter()
        .enumerate()
    {
        let t_ns = stamp_or_log_time_ns(msg.header.stamp, log_ns);
        if t_ns < 0 {
            return Err(err(negative_time(JOINT_COMMANDS_TOPIC, i, t_ns)));
        }
        let at = |m: String| {
            err(format!(
                "`{JOINT_COMMANDS_TOPIC}` message {i} at {t_ns} ns: {m}"
            ))
        };
        let [q, qd, tau] = joint_arrays(&msg, names).map_err(at)?;
        let (kp, kd) = match &gains {
            None => (vec![0.0; n], vec![0.0; n]),
            Some(map) => {
                let g = map.get(&t_ns).ok_or_else(|| {
                    at(format!(
                        "no `{JOINT_COMMAND_GAINS_TOPIC}` message has the same time"
                    ))
                })?;
                let order = joint_order(&msg.name, names).map_err(at)?;
                let pick = |v: &[f64]| match &order {
                    None => v.to_vec(),
                    Some(o) => o.iter().map(|&j| v[j]).collect(),
                };
                (pick(&g[..n]), pick(&g[n..]))
            }
        };
        out.push((
            t_ns,
            JointCommand {
                q_rad: q,
                qd_rad_s: qd,
                tau_ff_nm: tau,
                kp,
                kd,
            },
        ));
    }
    let source = if gains.is_some() {
        CommandSource::Recorded
    } else {
        CommandSource::RecordedWithoutGains
    };
    Ok((out, source))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn joint_order_accepts_identity_positional_and_permutations_only() {
        let e = names(&["a", "b", "c"]);
        assert_eq!(joint_order(&e, &e).unwrap(), None);
        assert_eq!(joint_order(&[], &e).unwrap(), None);
        assert_eq!(
            joint_order(&names(&["c", "a", "b"]), &e).unwrap(),
            Some(vec![1, 2, 0])
        );
        assert!(joint_order(&names(&["a", "b", "x"]), &e).is_err());
        assert!(joint_order(&names(&["a", "b"]), &e).is_err());
    }

    #[test]
    fn joint_arrays_reorder_and_check_lengths() {
        let msg = JointStateMsg {
            name: names(&["b", "a"]),
            position: vec![2.0, 1.0],
            velocity: vec![20.0, 10.0],
            effort: vec![200.0, 100.0],
            ..Default::default()
        };
        let [q, qd, tau] = joint_arrays(&msg, &names(&["a", "b"])).unwrap();
        assert_eq!(
            (q, qd, tau),
            (vec![1.0, 2.0], vec![10.0, 20.0], vec![100.0, 200.0])
        );
        let short = JointStateMsg {
            effort: vec![1.0],
            ..msg
        };
        let e = joint_arrays(&short, &names(&["a", "b"])).unwrap_err();
        assert!(e.contains("effort has 1 entries for 2 joints"), "{e}");
    }
}
