//! One pass over an MCAP file: channels, metadata and the messages of the channels a reader
//! asks for, with every CRC and length checked.
//!
//! All readers of this module go through [`scan`], so a damaged file is refused the same way
//! everywhere: a missing or wrong magic, a record cut short, a chunk or data-section CRC that
//! does not match, or a message on an undeclared channel is an [`Error::Recording`] naming the
//! file.

use std::collections::BTreeMap;
use std::path::Path;

use mcap::records::op;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

use super::ros2_msgs::{Ros2Message, Time};
use crate::{Error, Result};

/// A channel and its schema as declared in the file.
#[derive(Clone, Debug)]
pub(crate) struct ChannelInfo {
    /// The topic.
    pub(crate) topic: String,
    /// The schema name ("" for a schemaless channel).
    pub(crate) schema_name: String,
    /// The schema encoding, for example `ros2msg` ("" for a schemaless channel).
    pub(crate) schema_encoding: String,
    /// The message encoding, for example `cdr`.
    pub(crate) message_encoding: String,
    /// The schema text or bytes (empty for a schemaless channel).
    pub(crate) schema_data: Vec<u8>,
    /// The channel's metadata.
    pub(crate) metadata: BTreeMap<String, String>,
}

/// One message as stored.
#[derive(Clone, Debug)]
pub(crate) struct RawMessage {
    /// Position among all messages of the file, from 0.
    pub(crate) order: u64,
    /// Sequence number the writer gave it.
    pub(crate) sequence: u32,
    /// Log time, ns.
    pub(crate) log_time_ns: u64,
    /// Publish time, ns.
    pub(crate) publish_time_ns: u64,
    /// The encoded message.
    pub(crate) data: Vec<u8>,
}

/// A channel with what the scan collected about it.
#[derive(Clone, Debug)]
pub(crate) struct ScannedChannel {
    /// Its declaration.
    pub(crate) info: ChannelInfo,
    /// Number of messages, whether kept or not.
    pub(crate) count: u64,
    /// Earliest and latest log time, ns (`None` without messages).
    pub(crate) log_time_range_ns: Option<(u64, u64)>,
    /// The messages, in file order, if the scan was asked to keep them.
    pub(crate) messages: Vec<RawMessage>,
}

/// Everything a pass over the file found.
#[derive(Clone, Debug, Default)]
pub(crate) struct Scan {
    /// The `library` field of the MCAP header (what wrote the file).
    pub(crate) library: String,
    /// The `profile` field of the MCAP header.
    pub(crate) profile: String,
    /// Channels in the order they were declared.
    pub(crate) channels: Vec<ScannedChannel>,
    /// Metadata records `(name, key/values)` in file order.
    pub(crate) metadata: Vec<(String, BTreeMap<String, String>)>,
}

impl Scan {
    /// The channel on `topic`, if any.
    pub(crate) fn channel(&self, topic: &str) -> Option<&ScannedChannel> {
        self.channels.iter().find(|c| c.info.topic == topic)
    }
}

/// The least record length the reader accepts, bytes (see `scan_bytes`).
const RECORD_LENGTH_FLOOR: usize = 64 << 20;

/// Builds the error for `path`.
pub(crate) fn recording_error(path: &Path, message: impl Into<String>) -> Error {
    Error::Recording {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// Reads `path` and keeps the messages of the channels for which `keep` is true.
///
/// # Errors
/// [`Error::Io`] if the file cannot be read, [`Error::Recording`] if it is not a complete,
/// intact MCAP file.
pub(crate) fn scan(path: &Path, keep: impl Fn(&ChannelInfo) -> bool) -> Result<Scan> {
    let bytes = crate::input::read_bounded(path, crate::input::MAX_RECORDING_BYTES, "recording")?;
    scan_bytes(&bytes, keep).map_err(|m| recording_error(path, m))
}

fn scan_bytes(bytes: &[u8], keep: impl Fn(&ChannelInfo) -> bool) -> Result<Scan, String> {
    let bad = |e: mcap::McapError| format!("not an intact MCAP file: {e}");
    // Bounds the buffer a corrupted length field can make the reader allocate (and zero).
    // A record cannot be longer than the file, except inside a compressed chunk: there, allow
    // a generous expansion of the file (robot signals compress about 4×).
    let record_length_limit = bytes.len().saturating_mul(16).max(RECORD_LENGTH_FLOOR);
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_record_length_limit(record_length_limit)
            .with_validate_chunk_crcs(true)
            .with_validate_data_section_crc(true)
            .with_validate_summary_section_crc(true)
            .with_check_finishes_after_end_magic(true),
    );
    let mut scan = Scan::default();
    let mut schemas: BTreeMap<u16, (String, String, Vec<u8>)> = BTreeMap::new();
    // channel id → (index in scan.channels, keep?)
    let mut channels: BTreeMap<u16, (usize, bool)> = BTreeMap::new();
    let mut rest = bytes;
    let mut seen_header = false;
    let mut message_count: u64 = 0;
    while let Some(event) = reader.next_event() {
        match event.map_err(bad)? {
            LinearReadEvent::ReadRequest(need) => {
                let n = need.min(rest.len());
                reader.insert(n).copy_from_slice(&rest[..n]);
                reader.notify_read(n);
                rest = &rest[n..];
            }
            LinearReadEvent::Record { opcode, data } => {
                // Only the records copre uses are parsed; indexes, statistics and attachments
                // are redundant with them and skipped.
                if !matches!(
                    opcode,
                    op::HEADER | op::SCHEMA | op::CHANNEL | op::MESSAGE | op::METADATA
                ) {
                    continue;
                }
                match mcap::parse_record(opcode, data).map_err(bad)? {
                    mcap::records::Record::Header(h) => {
                        scan.library = h.library;
                        scan.profile = h.profile;
                        seen_header = true;
                    }
                    mcap::records::Record::Schema { header, data } => {
                        if header.id == 0 {
                            return Err("a schema record has the reserved id 0".into());
                        }
                        schemas
                            .entry(header.id)
                            .or_insert_with(|| (header.name, header.encoding, data.into_owned()));
                    }
                    mcap::records::Record::Channel(c) => {
                        if channels.contains_key(&c.id) {
                            continue; // repeated in the summary section
                        }
                        let (schema_name, schema_encoding, schema_data) = if c.schema_id == 0 {
                            (String::new(), String::new(), Vec::new())
                        } else {
                            schemas.get(&c.schema_id).cloned().ok_or_else(|| {
                                format!(
                                    "channel `{}` refers to schema {} that is not declared \
                                     before it",
                                    c.topic, c.schema_id
                                )
                            })?
                        };
                        let info = ChannelInfo {
                            topic: c.topic,
                            schema_name,
                            schema_encoding,
                            message_encoding: c.message_encoding,
                            schema_data,
                            metadata: c.metadata,
                        };
                        let k = keep(&info);
                        channels.insert(c.id, (scan.channels.len(), k));
                        scan.channels.push(ScannedChannel {
                            info,
                            count: 0,
                            log_time_range_ns: None,
                            messages: Vec::new(),
                        });
                    }
                    mcap::records::Record::Message { header, data } => {
                        let &(i, k) = channels.get(&header.channel_id).ok_or_else(|| {
                            format!(
                                "message {} is on channel {} that is not declared before it",
                                header.sequence, header.channel_id
                            )
                        })?;
                        let ch = &mut scan.channels[i];
                        let t = header.log_time;
                        ch.count += 1;
                        ch.log_time_range_ns = Some(match ch.log_time_range_ns {
                            None => (t, t),
                            Some((a, b)) => (a.min(t), b.max(t)),
                        });
                        if k {
                            ch.messages.push(RawMessage {
                                order: message_count,
                                sequence: header.sequence,
                                log_time_ns: t,
                                publish_time_ns: header.publish_time,
                                data: data.into_owned(),
                            });
                        }
                        message_count += 1;
                    }
                    mcap::records::Record::Metadata(m) => scan.metadata.push((m.name, m.metadata)),
                    _ => {}
                }
            }
        }
    }
    if !seen_header {
        return Err("the MCAP file has no header record".into());
    }
    Ok(scan)
}

/// Decodes every kept message of `ch` as `M`, with its log time, in log-time order.
///
/// # Errors
/// The channel is not `M` in CDR, or a message does not decode; the message names the topic,
/// the message's index and its time.
pub(crate) fn decode_channel<M: Ros2Message>(
    path: &Path,
    ch: &ScannedChannel,
) -> Result<Vec<(u64, M)>> {
    let info = &ch.info;
    if !M::matches_schema(&info.schema_name) || info.message_encoding != "cdr" {
        return Err(recording_error(
            path,
            format!(
                "channel `{}` carries `{}` encoded as `{}`; copre expects `{}` encoded as `cdr`",
                info.topic,
                info.schema_name,
                info.message_encoding,
                M::NAME
            ),
        ));
    }
    let mut decoded = ch
        .messages
        .iter()
        .enumerate()
        .map(|(i, m)| {
            M::decode(&m.data)
                .map(|msg| (m.log_time_ns, msg))
                .map_err(|e| {
                    recording_error(
                        path,
                        format!(
                            "`{}` message {i} (log time {} ns) is not a valid {}: {e}",
                            info.topic,
                            m.log_time_ns,
                            M::NAME
                        ),
                    )
                })
        })
        .collect::<Result<Vec<_>>>()?;
    // MCAP lets a writer store messages out of log-time order (readers are to order them);
    // stable, so messages of one log time keep their file order.
    decoded.sort_by_key(|(t, _)| *t);
    Ok(decoded)
}

/// The time of a stamped message: its header stamp, or its log time when the stamp is zero
/// (publishers that do not stamp leave it so).
pub(crate) fn stamp_or_log_time_ns(stamp: Time, log_time_ns: u64) -> i64 {
    if stamp == Time::default() {
        i64::try_from(log_time_ns).unwrap_or(i64::MAX)
    } else {
        stamp.to_ns()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_what_is_not_mcap() {
        let e = scan_bytes(b"definitely not an mcap file", |_| true).unwrap_err();
        assert!(e.contains("not an intact MCAP file"), "{e}");
        assert!(scan_bytes(b"", |_| true).is_err());
    }

    #[test]
    fn stamps_fall_back_to_log_time_only_when_zero() {
        assert_eq!(stamp_or_log_time_ns(Time::default(), 42), 42);
        assert_eq!(
            stamp_or_log_time_ns(Time { sec: 1, nanosec: 2 }, 42),
            1_000_000_002
        );
    }
}
