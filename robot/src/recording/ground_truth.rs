//! [`read_ground_truth`]: the `/ground_truth/*` channels a simulator adds, for evaluation.
//! Detectors must never call it.

use std::collections::BTreeMap;
use std::path::Path;

use super::ros2_msgs::{Float64MultiArrayMsg, Ros2Message, StringMsg, WrenchStampedMsg};
use super::scan::{decode_channel, recording_error, scan, stamp_or_log_time_ns};
use super::{CONTACT_LABEL_TOPIC, CONTACT_WRENCH_TOPIC, EVENTS_TOPIC, GROUND_TRUTH_PREFIX};
use super::{log_time_secs, t_secs_from_ns};
use crate::Result;

/// The ground truth of a recording. Every list is in file order; times are seconds.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GroundTruth {
    /// `(t_secs, force_n, torque_nm)` of the true contact wrench.
    pub contact_wrench: Vec<(f64, [f64; 3], [f64; 3])>,
    /// The frame of `contact_wrench` (`None` when none was recorded).
    pub contact_wrench_frame_id: Option<String>,
    /// `(t_secs, event)`: t_ref, contact onset, push end, trial labels...
    pub events: Vec<(f64, serde_json::Value)>,
    /// `(t_secs, in_contact)` from `/ground_truth/contact_label`.
    pub contact_label: Vec<(f64, bool)>,
    /// Every other `/ground_truth/*` channel of type `Float64MultiArray`, by topic:
    /// `(t_secs, values)`.
    pub other_arrays: BTreeMap<String, Vec<(f64, Vec<f64>)>>,
}

/// Reads the `/ground_truth/*` channels of a recording. A recording without any gives an
/// empty [`GroundTruth`]. Ground-truth channels of other types are ignored.
///
/// # Errors
/// As [`read_recording`](super::read_recording) for a damaged file; also a contact wrench
/// whose frame changes, an event that is not JSON, or a contact label that is not one value
/// of 0 or 1.
pub fn read_ground_truth(path: &Path) -> Result<GroundTruth> {
    let scan = scan(path, |c| c.topic.starts_with(GROUND_TRUTH_PREFIX))?;
    let err = |m: String| recording_error(path, m);
    let mut gt = GroundTruth::default();
    for ch in &scan.channels {
        let topic = ch.info.topic.as_str();
        if !topic.starts_with(GROUND_TRUTH_PREFIX) {
            continue;
        }
        if topic == CONTACT_WRENCH_TOPIC {
            for (i, (log_ns, m)) in decode_channel::<WrenchStampedMsg>(path, ch)?
                .into_iter()
                .enumerate()
            {
                match &gt.contact_wrench_frame_id {
                    Some(f) if *f != m.header.frame_id => {
                        return Err(err(format!(
                            "`{topic}` message {i} is in frame `{}`, earlier ones in `{f}`",
                            m.header.frame_id
                        )));
                    }
                    Some(_) => {}
                    None => gt.contact_wrench_frame_id = Some(m.header.frame_id.clone()),
                }
                let t = t_secs_from_ns(stamp_or_log_time_ns(m.header.stamp, log_ns));
                gt.contact_wrench.push((t, m.force, m.torque));
            }
        } else if topic == EVENTS_TOPIC {
            for (i, (log_ns, m)) in decode_channel::<StringMsg>(path, ch)?
                .into_iter()
                .enumerate()
            {
                let v = serde_json::from_str(&m.data)
                    .map_err(|e| err(format!("`{topic}` message {i} is not JSON: {e}")))?;
                gt.events.push((log_time_secs(log_ns), v));
            }
        } else if topic == CONTACT_LABEL_TOPIC {
            for (i, (log_ns, m)) in decode_channel::<Float64MultiArrayMsg>(path, ch)?
                .into_iter()
                .enumerate()
            {
                let label = match m.data.as_slice() {
                    [v] if *v == 1.0 => true,
                    [v] if *v == 0.0 => false,
                    other => {
                        let held: Vec<String> = other.iter().map(f64::to_string).collect();
                        return Err(err(format!(
                            "`{topic}` message {i} holds [{}]; expected one value, 0 or 1",
                            held.join(", ")
                        )));
                    }
                };
                gt.contact_label.push((log_time_secs(log_ns), label));
            }
        } else if Float64MultiArrayMsg::matches_schema(&ch.info.schema_name) {
            let values = decode_channel::<Float64MultiArrayMsg>(path, ch)?
                .into_iter()
                .map(|(log_ns, m)| (log_time_secs(log_ns), m.data))
                .collect();
            gt.other_arrays.insert(topic.to_string(), values);
        }
    }
    Ok(gt)
}
