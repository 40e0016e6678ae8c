//! Robot signal recordings as MCAP files that the Rerun viewer and Foxglove open and plot as
//! they are.
//!
//! # Layout of a copre recording
//! Every channel is a ROS 2 message (schema encoding `ros2msg` with the definition inline,
//! message encoding `cdr`, MCAP profile `ros2`); log and publish time are the sample time
//! `t_secs` in integer nanoseconds, so times are quantised to 1 ns ([`quantize_t_secs`]).
//!
//! | topic | type | content |
//! |---|---|---|
//! | `/joint_states` | `sensor_msgs/msg/JointState` | position = `q_rad`, velocity = `qd_rad_s`, effort = `tau_nm`, stamp = `t_secs`, names = joints |
//! | `/joint_commands` | `sensor_msgs/msg/JointState` | position = `q_rad`, velocity = `qd_rad_s`, effort = `tau_ff_nm` of the command sent at the stamp |
//! | `/joint_command_gains` | `std_msgs/msg/Float64MultiArray` | `[kp…, kd…]`, layout dims `kp_kd` (2) × `joint` (n), one per command, same time |
//! | `/robot_description` | `std_msgs/msg/String` | the URDF text, once, at time 0 |
//! | `/ground_truth/contact_wrench` | `geometry_msgs/msg/WrenchStamped` | the true contact force (N) and torque (N·m); `frame_id` names the frame |
//! | `/ground_truth/events` | `std_msgs/msg/String` | one JSON value per message, by convention an object with a `kind`, e.g. `{"kind":"t_ref","t_secs":1.25}` |
//! | `/ground_truth/contact_label` | `std_msgs/msg/Float64MultiArray` | one value, 1.0 in contact or 0.0 not, dim label `in_contact` |
//! | any other | `std_msgs/msg/Float64MultiArray` or `geometry_msgs/msg/Vector3Stamped` | extra channels, e.g. a detector's `/copre/score` |
//!
//! An MCAP metadata record named `copre` holds the robot name, the joint names (a JSON array),
//! the sample period, what produced the file, `format_version` and free key/values
//! ([`RecordingMeta`]).
//!
//! Channels under `/ground_truth/` are for evaluation only: [`read_recording`], the reader every
//! detector uses, never decodes them; [`read_ground_truth`] does.
//!
//! Writing is atomic and deterministic ([`RecordingWriter`]); reading checks every CRC, length
//! and joint count, and reports timing flaws ([`TimingReport`]) instead of bridging them.

mod cdr;
mod extra;
mod ground_truth;
mod meta;
mod reader;
mod ros2_msgs;
mod scan;
mod summary;
mod timing;
mod writer;

pub use self::extra::{read_float64_array, read_vector3_stamped};
pub use self::ground_truth::{GroundTruth, read_ground_truth};
pub use self::meta::RecordingMeta;
pub use self::reader::{CommandSource, Recording, read_recording};
pub use self::summary::{ChannelSummary, LogSummary, summarize};
pub use self::timing::{GAP_FACTOR, TimingReport};
pub use self::writer::RecordingWriter;

/// Topic of the measured joint states.
pub const JOINT_STATES_TOPIC: &str = "/joint_states";
/// Topic of the commanded positions, velocities and feed-forward torques.
pub const JOINT_COMMANDS_TOPIC: &str = "/joint_commands";
/// Topic of the command gains `[kp…, kd…]`.
pub const JOINT_COMMAND_GAINS_TOPIC: &str = "/joint_command_gains";
/// Topic of the URDF text.
pub const ROBOT_DESCRIPTION_TOPIC: &str = "/robot_description";
/// Prefix of every ground-truth topic; detectors never read these.
pub const GROUND_TRUTH_PREFIX: &str = "/ground_truth/";
/// Topic of the true contact wrench.
pub const CONTACT_WRENCH_TOPIC: &str = "/ground_truth/contact_wrench";
/// Topic of ground-truth events (JSON).
pub const EVENTS_TOPIC: &str = "/ground_truth/events";
/// Topic of the ground-truth in-contact label.
pub const CONTACT_LABEL_TOPIC: &str = "/ground_truth/contact_label";
/// Name of the MCAP metadata record copre writes.
pub const METADATA_NAME: &str = "copre";

/// The latest time a recording can hold: `int32` seconds of a ROS 2 stamp, about 68 years.
const MAX_T_SECS: f64 = i32::MAX as f64;

/// Nanoseconds for a time in seconds, or `None` if it is not finite, negative, or past
/// [`MAX_T_SECS`].
pub(crate) fn ns_from_t_secs(t_secs: f64) -> Option<u64> {
    if !(t_secs.is_finite() && (0.0..=MAX_T_SECS).contains(&t_secs)) {
        return None;
    }
    // In range by the check above, so the cast is exact after rounding.
    Some((t_secs * 1e9).round() as u64)
}

/// Seconds for a time in nanoseconds.
pub(crate) fn t_secs_from_ns(ns: i64) -> f64 {
    ns as f64 / 1e9
}

/// Seconds for an MCAP log time (messages without a header carry their time only there).
pub(crate) fn log_time_secs(log_ns: u64) -> f64 {
    log_ns as f64 / 1e9
}

/// The time a recording stores and reads back for `t_secs`: rounded to whole nanoseconds.
/// Non-finite or negative times (which the writer refuses) are returned unchanged.
pub fn quantize_t_secs(t_secs: f64) -> f64 {
    match ns_from_t_secs(t_secs) {
        Some(ns) => t_secs_from_ns(ns as i64),
        None => t_secs,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn times_quantise_to_nanoseconds_and_refuse_the_unrepresentable() {
        assert_eq!(ns_from_t_secs(1.5), Some(1_500_000_000));
        assert_eq!(ns_from_t_secs(0.002 * 3.0), Some(6_000_000));
        assert_eq!(ns_from_t_secs(-1e-3), None);
        assert_eq!(ns_from_t_secs(f64::NAN), None);
        assert_eq!(ns_from_t_secs(3e9), None);
        assert_eq!(quantize_t_secs(0.1 + 0.2), 0.3);
        assert_eq!(quantize_t_secs(1.0000000004), 1.0);
        let t = quantize_t_secs(12.345_678_901_234);
        assert_eq!(quantize_t_secs(t), t, "idempotent");
    }
}
