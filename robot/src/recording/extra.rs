//! Readers for the extra channels other producers add (a detector's `/copre/score`,
//! `/copre/force`...).

use std::path::Path;

use super::ros2_msgs::{Float64MultiArrayMsg, Vector3StampedMsg};
use super::scan::{ScannedChannel, decode_channel, recording_error, scan, stamp_or_log_time_ns};
use super::{log_time_secs, t_secs_from_ns};
use crate::Result;

fn channel(path: &Path, topic: &str) -> Result<ScannedChannel> {
    let mut s = scan(path, |c| c.topic == topic)?;
    match s.channels.iter().position(|c| c.info.topic == topic) {
        Some(i) => Ok(s.channels.swap_remove(i)),
        None => Err(recording_error(
            path,
            format!("the file has no channel `{topic}`"),
        )),
    }
}

/// Reads a `std_msgs/msg/Float64MultiArray` channel: `(t_secs, values)` per message in file
/// order, with the message's log time.
///
/// # Errors
/// The file is damaged, has no channel `topic`, or the channel has another type.
pub fn read_float64_array(path: &Path, topic: &str) -> Result<Vec<(f64, Vec<f64>)>> {
    let ch = channel(path, topic)?;
    Ok(decode_channel::<Float64MultiArrayMsg>(path, &ch)?
        .into_iter()
        .map(|(log_ns, m)| (log_time_secs(log_ns), m.data))
        .collect())
}

/// Reads a `geometry_msgs/msg/Vector3Stamped` channel: `(t_secs, frame_id, vector)` per
/// message in file order, with the header stamp (the log time when the stamp is zero).
///
/// # Errors
/// As [`read_float64_array`].
pub fn read_vector3_stamped(path: &Path, topic: &str) -> Result<Vec<(f64, String, [f64; 3])>> {
    let ch = channel(path, topic)?;
    Ok(decode_channel::<Vector3StampedMsg>(path, &ch)?
        .into_iter()
        .map(|(log_ns, m)| {
            let t = t_secs_from_ns(stamp_or_log_time_ns(m.header.stamp, log_ns));
            (t, m.header.frame_id, m.vector)
        })
        .collect())
}
