//! [`RecordingWriter`]: writes a recording atomically and deterministically.

use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use tempfile::NamedTempFile;

use super::ros2_msgs::{
    Float64MultiArrayMsg, Header, JointStateMsg, MultiArrayDimension, Ros2Message, StringMsg, Time,
    Vector3StampedMsg, WrenchStampedMsg,
};
use super::scan::{recording_error, scan};
use super::{
    CONTACT_LABEL_TOPIC, CONTACT_WRENCH_TOPIC, EVENTS_TOPIC, JOINT_COMMAND_GAINS_TOPIC,
    JOINT_COMMANDS_TOPIC, JOINT_STATES_TOPIC, METADATA_NAME, ROBOT_DESCRIPTION_TOPIC,
    RecordingMeta, ns_from_t_secs,
};
use crate::{Error, JointCommand, JointState, Result, Sample};

/// The MCAP header's `library`: fixed text, so the same calls give the same bytes.
const LIBRARY: &str = concat!("copre_robot ", env!("CARGO_PKG_VERSION"));

/// Label of the one dimension of `/ground_truth/contact_label`.
pub(crate) const CONTACT_LABEL_DIM: &str = "in_contact";

/// Writes a recording (see [`crate::recording`] for the layout).
///
/// Everything goes to a temporary file beside the destination; [`RecordingWriter::finish`]
/// renames it into place, so the destination never holds a partial file, and dropping the
/// writer without `finish` (an error, a panic) leaves nothing behind; an application's
/// Ctrl-C handler removes it with [`crate::staging::remove_staged`]. The same sequence of
/// calls gives a byte-identical file: no wall-clock time is stored, the MCAP library string
/// and all options are fixed, and zstd compresses on the calling thread.
pub struct RecordingWriter {
    mcap: mcap::Writer<BufWriter<NamedTempFile>>,
    path: PathBuf,
    joint_names: Vec<String>,
    /// schema name → MCAP schema id.
    schemas: BTreeMap<&'static str, u16>,
    /// topic → (schema name, channel id, next sequence number).
    channels: BTreeMap<String, (String, u16, u32)>,
    contact_wrench_frame: Option<String>,
    /// The temporary file, registered for [`crate::staging::remove_staged`] (Ctrl-C).
    staged: crate::staging::Staged,
}

impl std::fmt::Debug for RecordingWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RecordingWriter")
            .field("path", &self.path)
            .finish_non_exhaustive()
    }
}

/// A temporary recording (`.NAME.RANDOM.partial`) untouched for this long belongs to a writer
/// that was killed before it could finish or clean up, s.
pub const STALE_PARTIAL_SECS: u64 = 60;

/// Removes the temporary recordings in `dir` whose writer is gone (its process id, in the
/// name, no longer runs) or that no writer has touched for [`STALE_PARTIAL_SECS`] (left by a
/// writer killed with SIGKILL, which cannot clean up). A writer that is alive writes its file
/// continuously, so its own is never that old. Best effort: a file that cannot be inspected
/// or removed is left alone.
fn remove_stale_partials(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let now = std::time::SystemTime::now();
    for entry in entries.flatten() {
        let name = entry.file_name();
        let name = name.to_string_lossy();
        if !(name.starts_with('.') && name.ends_with(".partial")) {
            continue;
        }
        let orphaned =
            crate::output::partial_pid(&name).is_some_and(crate::staging::process_is_gone);
        let stale = orphaned
            || entry
                .metadata()
                .and_then(|m| m.modified())
                .ok()
                .and_then(|t| now.duration_since(t).ok())
                .is_some_and(|age| age.as_secs() >= STALE_PARTIAL_SECS);
        if stale && entry.file_type().is_ok_and(|t| t.is_file()) {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

impl RecordingWriter {
    /// Starts a recording that will appear at `path` on [`finish`](Self::finish): writes the
    /// `copre` metadata and, if given, the URDF on `/robot_description` at time 0.
    ///
    /// # Errors
    /// [`Error::Recording`] if `meta` is invalid (no joints, repeated names, a non-positive
    /// period, a reserved `extra` key), `path` is a folder, or its folder is missing or takes no
    /// files; [`Error::Io`] naming the folder if the temporary file cannot be created there.
    pub fn create(path: &Path, meta: &RecordingMeta, urdf_text: Option<&str>) -> Result<Self> {
        meta.validate().map_err(|m| recording_error(path, m))?;
        let mut w = Self::open(path, meta.joint_names.clone(), "ros2")?;
        w.mcap
            .write_metadata(&mcap::records::Metadata {
                name: METADATA_NAME.into(),
                metadata: meta.to_metadata(),
            })
            .map_err(|e| w.mcap_error(e))?;
        if let Some(urdf) = urdf_text {
            w.write(
                ROBOT_DESCRIPTION_TOPIC,
                0,
                &StringMsg {
                    data: urdf.to_string(),
                },
            )?;
        }
        Ok(w)
    }

    /// Starts a recording at `path` holding a copy of `source`: its metadata records and every
    /// channel whose topic `keep_topic` accepts, with their messages byte for byte in their
    /// order (ground truth included: it is copied, not decoded). New channels and messages can
    /// then be added, for example a detector's output: `create_copy(out, input, |t|
    /// !t.starts_with("/copre/"))` drops an earlier run's output before writing new.
    ///
    /// The joint names, for [`write_state`](Self::write_state) and
    /// [`write_command`](Self::write_command), are those of the source's `copre` metadata; a
    /// source without it (written by other tools) takes extra channels only.
    ///
    /// # Errors
    /// As [`read_recording`](super::read_recording) for a damaged source (including malformed
    /// `copre` metadata), and as [`create`](Self::create) for the destination.
    pub fn create_copy(
        path: &Path,
        source: &Path,
        keep_topic: impl Fn(&str) -> bool,
    ) -> Result<Self> {
        let src = scan(source, |c| keep_topic(&c.topic))?;
        let joint_names = match src.metadata.iter().find(|(name, _)| name == METADATA_NAME) {
            Some((_, kv)) => {
                RecordingMeta::from_metadata(kv)
                    .map_err(|m| recording_error(source, m))?
                    .joint_names
            }
            None => Vec::new(),
        };
        let mut w = Self::open(path, joint_names, &src.profile)?;
        for (name, metadata) in &src.metadata {
            let record = mcap::records::Metadata {
                name: name.clone(),
                metadata: metadata.clone(),
            };
            w.mcap
                .write_metadata(&record)
                .map_err(|e| w.mcap_error(e))?;
        }
        let mut messages = Vec::new();
        for ch in src.channels.iter().filter(|c| keep_topic(&c.info.topic)) {
            let info = &ch.info;
            let schema_id = if info.schema_name.is_empty() {
                0
            } else {
                w.mcap
                    .add_schema(&info.schema_name, &info.schema_encoding, &info.schema_data)
                    .map_err(|e| w.mcap_error(e))?
            };
            let id = w
                .mcap
                .add_channel(
                    schema_id,
                    &info.topic,
                    &info.message_encoding,
                    &info.metadata,
                )
                .map_err(|e| w.mcap_error(e))?;
            let next_seq = ch
                .messages
                .iter()
                .map(|m| m.sequence.wrapping_add(1))
                .max()
                .unwrap_or(0);
            w.channels
                .insert(info.topic.clone(), (info.schema_name.clone(), id, next_seq));
            messages.extend(ch.messages.iter().map(|m| (id, m)));
        }
        messages.sort_by_key(|(_, m)| m.order);
        for (channel_id, m) in messages {
            let header = mcap::records::MessageHeader {
                channel_id,
                sequence: m.sequence,
                log_time: m.log_time_ns,
                publish_time: m.publish_time_ns,
            };
            w.mcap
                .write_to_known_channel(&header, &m.data)
                .map_err(|e| w.mcap_error(e))?;
        }
        Ok(w)
    }

    /// Adds a metadata record, for example what produced the extra channels of a copy.
    ///
    /// # Errors
    /// [`Error::Recording`] if `name` is `copre` (written by [`create`](Self::create) alone)
    /// or writing fails.
    pub fn write_metadata(
        &mut self,
        name: &str,
        metadata: &BTreeMap<String, String>,
    ) -> Result<()> {
        if name == METADATA_NAME {
            return Err(recording_error(
                &self.path,
                format!("the metadata record `{METADATA_NAME}` is written by create only"),
            ));
        }
        let record = mcap::records::Metadata {
            name: name.into(),
            metadata: metadata.clone(),
        };
        self.mcap
            .write_metadata(&record)
            .map_err(|e| self.mcap_error(e))
    }

    /// The writer itself: a temporary file beside `path` (stale ones of killed writers in the
    /// same folder are removed first) and fixed MCAP options.
    fn open(path: &Path, joint_names: Vec<String>, profile: &str) -> Result<Self> {
        if path.is_dir() {
            return Err(recording_error(
                path,
                "is a folder; give a file name ending in .mcap",
            ));
        }
        crate::output::check_output_file(path, &[]).map_err(|m| recording_error(path, m))?;
        let dir = crate::output::folder_of(path).to_path_buf();
        remove_stale_partials(&dir);
        let tmp =
            crate::output::temp_beside(path).map_err(|source| Error::Io { path: dir, source })?;
        let staged = crate::staging::Staged::new(tmp.path());
        let options = mcap::WriteOptions::new()
            .profile(profile)
            .library(LIBRARY)
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(3)
            .compression_threads(0)
            .chunk_size(Some(mcap::WriteOptions::DEFAULT_CHUNK_SIZE));
        let mcap = mcap::Writer::with_options(BufWriter::new(tmp), options)
            .map_err(|e| recording_error(path, format!("cannot start the MCAP file: {e}")))?;
        Ok(Self {
            mcap,
            path: path.to_path_buf(),
            joint_names,
            schemas: BTreeMap::new(),
            channels: BTreeMap::new(),
            contact_wrench_frame: None,
            staged,
        })
    }

    /// The destination path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn mcap_error(&self, e: mcap::McapError) -> Error {
        recording_error(&self.path, format!("writing MCAP: {e}"))
    }

    fn time_ns(&self, t_secs: f64) -> Result<u64> {
        ns_from_t_secs(t_secs).ok_or_else(|| {
            recording_error(
                &self.path,
                format!("t_secs = {t_secs} cannot be recorded; times must be in [0, 2^31) s"),
            )
        })
    }

    fn stamp(&self, t_ns: u64, frame_id: &str) -> Header {
        // ns_from_t_secs bounds t below 2^31 s, which Time holds.
        let stamp = i64::try_from(t_ns)
            .ok()
            .and_then(Time::from_ns)
            .unwrap_or_default();
        Header {
            stamp,
            frame_id: frame_id.to_string(),
        }
    }

    fn check_len(&self, what: &str, got: usize) -> Result<()> {
        let expected = self.joint_names.len();
        if got != expected {
            return Err(Error::DimensionMismatch {
                what: what.into(),
                expected,
                got,
            });
        }
        Ok(())
    }

    fn check_topic(&self, topic: &str) -> Result<()> {
        if !topic.starts_with('/') || topic.len() < 2 {
            return Err(recording_error(
                &self.path,
                format!("topic `{topic}` must start with `/`"),
            ));
        }
        Ok(())
    }

    /// Writes one message on `topic`, declaring its schema and channel on first use.
    fn write<M: Ros2Message>(&mut self, topic: &str, t_ns: u64, msg: &M) -> Result<()> {
        let channel_id = match self.channels.get(topic) {
            Some((schema, id, _)) if schema == M::NAME => *id,
            Some((schema, ..)) => {
                return Err(recording_error(
                    &self.path,
                    format!(
                        "topic `{topic}` already carries `{schema}`, not `{}`",
                        M::NAME
                    ),
                ));
            }
            None => {
                let schema_id = match self.schemas.get(M::NAME) {
                    Some(&id) => id,
                    None => {
                        let id = self
                            .mcap
                            .add_schema(M::NAME, "ros2msg", M::definition().as_bytes())
                            .map_err(|e| self.mcap_error(e))?;
                        self.schemas.insert(M::NAME, id);
                        id
                    }
                };
                let id = self
                    .mcap
                    .add_channel(schema_id, topic, "cdr", &BTreeMap::new())
                    .map_err(|e| self.mcap_error(e))?;
                self.channels
                    .insert(topic.to_string(), (M::NAME.to_string(), id, 0));
                id
            }
        };
        let sequence = match self.channels.get_mut(topic) {
            Some(entry) => {
                let s = entry.2;
                entry.2 = s.wrapping_add(1);
                s
            }
            None => 0,
        };
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence,
            log_time: t_ns,
            publish_time: t_ns,
        };
        self.mcap
            .write_to_known_channel(&header, &msg.encode())
            .map_err(|e| self.mcap_error(e))
    }

    /// Writes a measured state on `/joint_states`.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] if a vector does not have one entry per joint;
    /// [`Error::Recording`] if `t_secs` is negative or not finite, or writing fails.
    pub fn write_state(&mut self, state: &JointState) -> Result<()> {
        self.check_len("JointState q_rad", state.q_rad.len())?;
        self.check_len("JointState qd_rad_s", state.qd_rad_s.len())?;
        self.check_len("JointState tau_nm", state.tau_nm.len())?;
        let t_ns = self.time_ns(state.t_secs)?;
        let msg = JointStateMsg {
            header: self.stamp(t_ns, ""),
            name: self.joint_names.clone(),
            position: state.q_rad.clone(),
            velocity: state.qd_rad_s.clone(),
            effort: state.tau_nm.clone(),
        };
        self.write(JOINT_STATES_TOPIC, t_ns, &msg)
    }

    /// Writes the command sent at `t_secs` on `/joint_commands` and its gains on
    /// `/joint_command_gains`; it is in force for every state at or after `t_secs` until the
    /// next command.
    ///
    /// # Errors
    /// As [`write_state`](Self::write_state).
    pub fn write_command(&mut self, t_secs: f64, cmd: &JointCommand) -> Result<()> {
        self.check_len("JointCommand q_rad", cmd.q_rad.len())?;
        self.check_len("JointCommand qd_rad_s", cmd.qd_rad_s.len())?;
        self.check_len("JointCommand tau_ff_nm", cmd.tau_ff_nm.len())?;
        self.check_len("JointCommand kp", cmd.kp.len())?;
        self.check_len("JointCommand kd", cmd.kd.len())?;
        let t_ns = self.time_ns(t_secs)?;
        let msg = JointStateMsg {
            header: self.stamp(t_ns, ""),
            name: self.joint_names.clone(),
            position: cmd.q_rad.clone(),
            velocity: cmd.qd_rad_s.clone(),
            effort: cmd.tau_ff_nm.clone(),
        };
        self.write(JOINT_COMMANDS_TOPIC, t_ns, &msg)?;
        let n = u32::try_from(self.joint_names.len()).unwrap_or(u32::MAX);
        let gains = Float64MultiArrayMsg {
            dim: vec![
                MultiArrayDimension {
                    label: "kp_kd".into(),
                    size: 2,
                    stride: 2 * n,
                },
                MultiArrayDimension {
                    label: "joint".into(),
                    size: n,
                    stride: n,
                },
            ],
            data_offset: 0,
            data: cmd.kp.iter().chain(&cmd.kd).copied().collect(),
        };
        self.write(JOINT_COMMAND_GAINS_TOPIC, t_ns, &gains)
    }

    /// Writes a command on `/joint_commands` alone, for logs that do not know the gains (an
    /// imported file): a recording written only this way reads back with
    /// [`CommandSource::RecordedWithoutGains`](super::CommandSource::RecordedWithoutGains) and
    /// `kp = kd = 0`. Do not mix it with [`write_command`](Self::write_command) in one file.
    ///
    /// # Errors
    /// As [`write_state`](Self::write_state).
    pub fn write_command_without_gains(
        &mut self,
        t_secs: f64,
        q_rad: &[f64],
        qd_rad_s: &[f64],
        tau_ff_nm: &[f64],
    ) -> Result<()> {
        self.check_len("JointCommand q_rad", q_rad.len())?;
        self.check_len("JointCommand qd_rad_s", qd_rad_s.len())?;
        self.check_len("JointCommand tau_ff_nm", tau_ff_nm.len())?;
        let t_ns = self.time_ns(t_secs)?;
        let msg = JointStateMsg {
            header: self.stamp(t_ns, ""),
            name: self.joint_names.clone(),
            position: q_rad.to_vec(),
            velocity: qd_rad_s.to_vec(),
            effort: tau_ff_nm.to_vec(),
        };
        self.write(JOINT_COMMANDS_TOPIC, t_ns, &msg)
    }

    /// Writes a sample: its command, then its state, both at the state's time.
    ///
    /// # Errors
    /// As [`write_state`](Self::write_state).
    pub fn write_sample(&mut self, sample: &Sample) -> Result<()> {
        self.write_command(sample.state.t_secs, &sample.command)?;
        self.write_state(&sample.state)
    }

    /// Writes the true contact wrench on `/ground_truth/contact_wrench`.
    ///
    /// `frame_id` names the frame force and torque are expressed in (and about which point,
    /// by the frame's origin); one recording uses one frame.
    ///
    /// # Errors
    /// [`Error::Recording`] if `frame_id` differs from an earlier call's, or as
    /// [`write_state`](Self::write_state).
    pub fn write_contact_wrench(
        &mut self,
        t_secs: f64,
        frame_id: &str,
        force_n: [f64; 3],
        torque_nm: [f64; 3],
    ) -> Result<()> {
        match &self.contact_wrench_frame {
            Some(f) if f != frame_id => {
                return Err(recording_error(
                    &self.path,
                    format!("contact wrench frame `{frame_id}` differs from this file's `{f}`"),
                ));
            }
            Some(_) => {}
            None => self.contact_wrench_frame = Some(frame_id.to_string()),
        }
        let t_ns = self.time_ns(t_secs)?;
        let msg = WrenchStampedMsg {
            header: self.stamp(t_ns, frame_id),
            force: force_n,
            torque: torque_nm,
        };
        self.write(CONTACT_WRENCH_TOPIC, t_ns, &msg)
    }

    /// Writes a ground-truth event on `/ground_truth/events` as compact JSON; by convention an
    /// object with a `kind`, for example `{"kind":"t_ref","t_secs":1.25}` or a trial label.
    ///
    /// # Errors
    /// As [`write_state`](Self::write_state).
    pub fn write_event(&mut self, t_secs: f64, event: &serde_json::Value) -> Result<()> {
        let t_ns = self.time_ns(t_secs)?;
        let data = serde_json::to_string(event)
            .map_err(|e| recording_error(&self.path, format!("event is not serialisable: {e}")))?;
        self.write(EVENTS_TOPIC, t_ns, &StringMsg { data })
    }

    /// Writes the ground-truth contact label on `/ground_truth/contact_label`: a
    /// `Float64MultiArray` holding 1.0 while in contact and 0.0 otherwise (so viewers plot it),
    /// with one dimension labelled `in_contact`.
    ///
    /// # Errors
    /// As [`write_state`](Self::write_state).
    pub fn write_contact_label(&mut self, t_secs: f64, in_contact: bool) -> Result<()> {
        let t_ns = self.time_ns(t_secs)?;
        let msg = Float64MultiArrayMsg {
            dim: vec![MultiArrayDimension {
                label: CONTACT_LABEL_DIM.into(),
                size: 1,
                stride: 1,
            }],
            data_offset: 0,
            data: vec![if in_contact { 1.0 } else { 0.0 }],
        };
        self.write(CONTACT_LABEL_TOPIC, t_ns, &msg)
    }

    /// Writes values on an extra `std_msgs/msg/Float64MultiArray` channel, for example a
    /// detector's `/copre/score`. `labels` is empty or names each value; the names are stored
    /// comma-separated as the label of the array's one dimension.
    ///
    /// # Errors
    /// [`Error::Recording`] if the topic does not start with `/`, is one copre writes itself
    /// with another meaning, carries another type already, or a label count or label is wrong
    /// (a label must not contain `,`); otherwise as [`write_state`](Self::write_state).
    pub fn write_float64_array(
        &mut self,
        topic: &str,
        t_secs: f64,
        values: &[f64],
        labels: &[&str],
    ) -> Result<()> {
        self.check_topic(topic)?;
        if topic == JOINT_COMMAND_GAINS_TOPIC || topic == CONTACT_LABEL_TOPIC {
            return Err(recording_error(
                &self.path,
                format!("topic `{topic}` is written by copre itself; choose another"),
            ));
        }
        if !labels.is_empty() && labels.len() != values.len() {
            return Err(recording_error(
                &self.path,
                format!(
                    "`{topic}`: {} labels for {} values",
                    labels.len(),
                    values.len()
                ),
            ));
        }
        if let Some(l) = labels.iter().find(|l| l.contains(',')) {
            return Err(recording_error(
                &self.path,
                format!("`{topic}`: label `{l}` has a comma"),
            ));
        }
        let t_ns = self.time_ns(t_secs)?;
        let n = u32::try_from(values.len()).unwrap_or(u32::MAX);
        let msg = Float64MultiArrayMsg {
            dim: vec![MultiArrayDimension {
                label: labels.join(","),
                size: n,
                stride: n,
            }],
            data_offset: 0,
            data: values.to_vec(),
        };
        self.write(topic, t_ns, &msg)
    }

    /// Writes a vector on an extra `geometry_msgs/msg/Vector3Stamped` channel, for example a
    /// detector's force estimate `/copre/force` in `world`.
    ///
    /// # Errors
    /// As [`write_float64_array`](Self::write_float64_array).
    pub fn write_vector3_stamped(
        &mut self,
        topic: &str,
        t_secs: f64,
        frame_id: &str,
        v: [f64; 3],
    ) -> Result<()> {
        self.check_topic(topic)?;
        let t_ns = self.time_ns(t_secs)?;
        let msg = Vector3StampedMsg {
            header: self.stamp(t_ns, frame_id),
            vector: v,
        };
        self.write(topic, t_ns, &msg)
    }

    /// Completes the file (summary, indexes, footer), flushes it to disk and renames it to
    /// the destination, replacing any file there.
    ///
    /// # Errors
    /// [`Error::Recording`] or [`Error::Io`] naming the destination; nothing is left at it.
    pub fn finish(self) -> Result<()> {
        // `staged` is dropped (unregistered) on return, after the rename or its failure.
        let Self {
            mut mcap,
            path,
            staged: _staged,
            ..
        } = self;
        mcap.finish()
            .map_err(|e| recording_error(&path, format!("finishing MCAP: {e}")))?;
        let tmp = mcap.into_inner().into_inner().map_err(|e| Error::Io {
            path: path.clone(),
            source: e.into_error(),
        })?;
        tmp.as_file().sync_all().map_err(|source| Error::Io {
            path: path.clone(),
            source,
        })?;
        tmp.persist(&path).map_err(|e| Error::Io {
            path: path.clone(),
            source: e.error,
        })?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn meta() -> RecordingMeta {
        RecordingMeta {
            robot: "test".into(),
            joint_names: vec!["a".into(), "b".into()],
            sample_period_secs: 0.01,
            producer: "writer unit test".into(),
            extra: BTreeMap::new(),
        }
    }

    /// `kill -9` during `copre sim record` or `import csv` left hidden `.NAME.*.partial` files
    /// (up to 51 MB) that later runs never removed. The next writer in the folder removes those
    /// untouched for a minute, and leaves a live writer's fresh one and other files alone.
    #[test]
    fn the_next_writer_removes_stale_partials_of_killed_writers() {
        let dir = tempfile::tempdir().unwrap();
        let old = dir.path().join(".run.mcap.abc123.partial");
        let fresh = dir.path().join(".other.mcap.def456.partial");
        let mine = dir.path().join("notes.partial");
        // A fresh one whose writer's process is gone (pid 2^31 − 2 does not run), and a fresh
        // one of this live process.
        let orphan = dir.path().join(".third.mcap.p2147483646.ghi789.partial");
        let live = dir.path().join(format!(
            ".fourth.mcap.p{}.jkl012.partial",
            std::process::id()
        ));
        assert_eq!(
            crate::output::partial_pid(&orphan.file_name().unwrap().to_string_lossy()),
            Some(2147483646)
        );
        for p in [&old, &fresh, &mine, &orphan, &live] {
            std::fs::write(p, b"half a recording").unwrap();
        }
        let long_ago =
            std::time::SystemTime::now() - std::time::Duration::from_secs(STALE_PARTIAL_SECS + 5);
        for p in [&old, &mine] {
            std::fs::File::options()
                .write(true)
                .open(p)
                .unwrap()
                .set_modified(long_ago)
                .unwrap();
        }
        let w = RecordingWriter::create(&dir.path().join("run.mcap"), &meta(), None).unwrap();
        assert!(!old.exists(), "the stale partial is still there");
        assert!(fresh.exists(), "a fresh partial was removed");
        assert!(
            !orphan.exists() || !cfg!(target_os = "linux"),
            "a dead writer's partial is still there"
        );
        assert!(live.exists(), "a live writer's partial was removed");
        assert!(
            mine.exists(),
            "a file that is not a hidden partial was removed"
        );
        w.finish().unwrap();
    }

    #[test]
    fn refuses_wrong_lengths_times_and_topics_and_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("x.mcap");
        let mut w = RecordingWriter::create(&path, &meta(), None).unwrap();
        let bad = JointState {
            t_secs: 0.0,
            q_rad: vec![0.0],
            qd_rad_s: vec![0.0; 2],
            tau_nm: vec![0.0; 2],
        };
        assert!(matches!(
            w.write_state(&bad),
            Err(Error::DimensionMismatch {
                expected: 2,
                got: 1,
                ..
            })
        ));
        let neg = JointState {
            t_secs: -0.5,
            q_rad: vec![0.0; 2],
            ..bad.clone()
        };
        let e = w.write_state(&neg).unwrap_err().to_string();
        assert!(e.contains("x.mcap") && e.contains("-0.5"), "{e}");
        assert!(w.write_float64_array("no_slash", 0.0, &[1.0], &[]).is_err());
        assert!(
            w.write_float64_array("/joint_command_gains", 0.0, &[1.0], &[])
                .is_err()
        );
        assert!(
            w.write_float64_array("/x", 0.0, &[1.0, 2.0], &["only one"])
                .is_err()
        );
        w.write_vector3_stamped("/v", 0.0, "world", [0.0; 3])
            .unwrap();
        let e = w
            .write_float64_array("/v", 0.0, &[1.0], &[])
            .unwrap_err()
            .to_string();
        assert!(e.contains("already carries"), "{e}");
        w.write_contact_wrench(0.0, "world", [0.0; 3], [0.0; 3])
            .unwrap();
        assert!(
            w.write_contact_wrench(0.1, "eef_link", [0.0; 3], [0.0; 3])
                .is_err()
        );
        drop(w);
        assert_eq!(
            std::fs::read_dir(dir.path()).unwrap().count(),
            0,
            "no temporary file left"
        );
    }

    #[test]
    fn refuses_invalid_metadata_and_a_folder_as_destination() {
        let dir = tempfile::tempdir().unwrap();
        let m = RecordingMeta {
            sample_period_secs: 0.0,
            ..meta()
        };
        assert!(RecordingWriter::create(&dir.path().join("y.mcap"), &m, None).is_err());
        let e = RecordingWriter::create(dir.path(), &meta(), None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("folder"), "{e}");
    }
}
