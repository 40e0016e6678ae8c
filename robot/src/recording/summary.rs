//! [`summarize`]: what an MCAP file holds, for `copre log info`.

use std::collections::BTreeMap;
use std::path::Path;

use super::log_time_secs;
use super::scan::scan;
use crate::Result;

/// One channel of a file.
#[derive(Clone, Debug, PartialEq)]
pub struct ChannelSummary {
    /// The topic.
    pub topic: String,
    /// The schema name, for example `sensor_msgs/msg/JointState` ("" if schemaless).
    pub schema_name: String,
    /// The schema encoding, for example `ros2msg`.
    pub schema_encoding: String,
    /// The message encoding, for example `cdr`.
    pub message_encoding: String,
    /// Number of messages.
    pub count: u64,
    /// Log time of the earliest message, seconds (0 without messages).
    pub first_t_secs: f64,
    /// Log time of the latest message, seconds (0 without messages).
    pub last_t_secs: f64,
}

impl ChannelSummary {
    /// Mean message rate, Hz: `(count − 1) / (last − first)`; `None` with fewer than two
    /// messages or all at one time.
    pub fn rate_hz(&self) -> Option<f64> {
        let span = self.last_t_secs - self.first_t_secs;
        (self.count >= 2 && span > 0.0).then(|| (self.count - 1) as f64 / span)
    }
}

/// What an MCAP file holds.
#[derive(Clone, Debug, PartialEq)]
pub struct LogSummary {
    /// The MCAP header's `library` (what wrote the file).
    pub library: String,
    /// The MCAP header's `profile` (`ros2` for copre files).
    pub profile: String,
    /// Every channel, sorted by topic.
    pub channels: Vec<ChannelSummary>,
    /// Metadata records by name (the first record of each name).
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    /// Latest minus earliest log time over all messages, seconds (0 without messages).
    pub duration_secs: f64,
    /// Number of messages over all channels.
    pub message_count: u64,
}

/// Summarises any intact MCAP file (copre's or not) without decoding messages.
///
/// # Errors
/// [`Error::Io`](crate::Error::Io) if it cannot be read, [`Error::Recording`](crate::Error::Recording)
/// naming the file if it is not intact MCAP.
pub fn summarize(path: &Path) -> Result<LogSummary> {
    let s = scan(path, |_| false)?;
    let mut channels: Vec<ChannelSummary> = s
        .channels
        .iter()
        .map(|c| {
            let (a, b) = c.log_time_range_ns.unwrap_or((0, 0));
            ChannelSummary {
                topic: c.info.topic.clone(),
                schema_name: c.info.schema_name.clone(),
                schema_encoding: c.info.schema_encoding.clone(),
                message_encoding: c.info.message_encoding.clone(),
                count: c.count,
                first_t_secs: log_time_secs(a),
                last_t_secs: log_time_secs(b),
            }
        })
        .collect();
    channels.sort_by(|a, b| a.topic.cmp(&b.topic));
    let ranges = s.channels.iter().filter_map(|c| c.log_time_range_ns);
    let duration_secs = match ranges.reduce(|(a0, b0), (a1, b1)| (a0.min(a1), b0.max(b1))) {
        Some((a, b)) => log_time_secs(b - a),
        None => 0.0,
    };
    let mut metadata = BTreeMap::new();
    for (name, kv) in s.metadata {
        metadata.entry(name).or_insert(kv);
    }
    Ok(LogSummary {
        library: s.library,
        profile: s.profile,
        message_count: s.channels.iter().map(|c| c.count).sum(),
        channels,
        metadata,
        duration_secs,
    })
}
