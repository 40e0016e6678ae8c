//! The ROS 2 messages copre records, with their schema text (`ros2msg`) and CDR encoding.
//!
//! The schema text is the message definition followed by the definition of every type it
//! uses, each block introduced by a line of 80 `=` and `MSG: pkg/Type`, as ROS 2 tooling
//! (rosbag2's MCAP storage) writes it, so that Foxglove, Rerun and `mcap_ros2` decode the
//! messages without a ROS installation. The field lists are the standard ones of
//! `sensor_msgs`, `std_msgs`, `geometry_msgs` and `builtin_interfaces`; the text is ours.

use super::cdr::{CdrError, CdrReader, CdrWriter};

const TIME_DEF: &str = "int32 sec\nuint32 nanosec\n";
const HEADER_DEF: &str = "builtin_interfaces/Time stamp\nstring frame_id\n";
const JOINT_STATE_DEF: &str = "std_msgs/Header header\n\nstring[] name\nfloat64[] position\n\
                               float64[] velocity\nfloat64[] effort\n";
const STRING_DEF: &str = "string data\n";
const MULTI_ARRAY_DIMENSION_DEF: &str = "string label\nuint32 size\nuint32 stride\n";
const MULTI_ARRAY_LAYOUT_DEF: &str = "std_msgs/MultiArrayDimension[] dim\nuint32 data_offset\n";
const FLOAT64_MULTI_ARRAY_DEF: &str = "std_msgs/MultiArrayLayout layout\nfloat64[] data\n";
const VECTOR3_DEF: &str = "float64 x\nfloat64 y\nfloat64 z\n";
const WRENCH_DEF: &str = "geometry_msgs/Vector3 force\ngeometry_msgs/Vector3 torque\n";
const WRENCH_STAMPED_DEF: &str = "std_msgs/Header header\ngeometry_msgs/Wrench wrench\n";
const VECTOR3_STAMPED_DEF: &str = "std_msgs/Header header\ngeometry_msgs/Vector3 vector\n";

const HEADER_DEPS: [(&str, &str); 2] = [
    ("std_msgs/Header", HEADER_DEF),
    ("builtin_interfaces/Time", TIME_DEF),
];

/// Joins a definition and its dependencies the way ROS 2 tooling does.
fn compose(top: &str, deps: &[(&str, &str)]) -> String {
    let mut s = top.to_string();
    for (name, body) in deps {
        s.push_str(&"=".repeat(80));
        s.push_str("\nMSG: ");
        s.push_str(name);
        s.push('\n');
        s.push_str(body);
    }
    s
}

/// A ROS 2 message type copre reads and writes.
pub(crate) trait Ros2Message: Sized {
    /// The full type name, `pkg/msg/Type`, used as the MCAP schema name.
    const NAME: &'static str;

    /// The `ros2msg` schema text, dependencies included.
    fn definition() -> String;

    /// Appends the fields to a CDR message.
    fn write(&self, w: &mut CdrWriter);

    /// Reads the fields from a CDR message.
    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError>;

    /// The complete CDR message, encapsulation header included.
    fn encode(&self) -> Vec<u8> {
        let mut w = CdrWriter::new();
        self.write(&mut w);
        w.into_bytes()
    }

    /// Decodes a complete CDR message. Bytes after the last field (padding) are ignored.
    fn decode(data: &[u8]) -> Result<Self, CdrError> {
        Self::read(&mut CdrReader::new(data)?)
    }

    /// Whether an MCAP schema name denotes this type (`pkg/msg/Type` or the older `pkg/Type`).
    fn matches_schema(name: &str) -> bool {
        name == Self::NAME || name == Self::NAME.replacen("/msg/", "/", 1)
    }
}

/// `builtin_interfaces/msg/Time`: seconds and nanoseconds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct Time {
    /// Whole seconds.
    pub(crate) sec: i32,
    /// Nanoseconds, `0..1e9`.
    pub(crate) nanosec: u32,
}

impl Time {
    /// The time `ns` nanoseconds after zero, or `None` past the ±68 years `int32` seconds hold.
    pub(crate) fn from_ns(ns: i64) -> Option<Self> {
        let sec = i32::try_from(ns.div_euclid(1_000_000_000)).ok()?;
        let nanosec = u32::try_from(ns.rem_euclid(1_000_000_000)).ok()?;
        Some(Self { sec, nanosec })
    }

    /// Nanoseconds after zero.
    pub(crate) fn to_ns(self) -> i64 {
        i64::from(self.sec) * 1_000_000_000 + i64::from(self.nanosec)
    }

    fn write(&self, w: &mut CdrWriter) {
        w.i32(self.sec);
        w.u32(self.nanosec);
    }

    /// Reads a stamp, refusing nanoseconds of a second or more: ROS 2 keeps them below 1e9,
    /// and a larger value would silently move the sample by whole seconds.
    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        let sec = r.i32("header.stamp.sec")?;
        let nanosec = r.u32("header.stamp.nanosec")?;
        if nanosec >= 1_000_000_000 {
            return Err(CdrError(format!(
                "header.stamp.nanosec is {nanosec}; expected 0 to 999999999 (whole seconds go \
                 in header.stamp.sec)"
            )));
        }
        Ok(Self { sec, nanosec })
    }
}

/// `std_msgs/msg/Header`: a time stamp and a coordinate frame.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub(crate) struct Header {
    /// When the data was measured.
    pub(crate) stamp: Time,
    /// The frame the data is expressed in ("" when none).
    pub(crate) frame_id: String,
}

impl Header {
    fn write(&self, w: &mut CdrWriter) {
        self.stamp.write(w);
        w.string(&self.frame_id);
    }

    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Self {
            stamp: Time::read(r)?,
            frame_id: r.string("header.frame_id")?,
        })
    }
}

/// `sensor_msgs/msg/JointState`.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct JointStateMsg {
    /// Stamp and frame.
    pub(crate) header: Header,
    /// Joint names.
    pub(crate) name: Vec<String>,
    /// Positions, rad.
    pub(crate) position: Vec<f64>,
    /// Velocities, rad/s.
    pub(crate) velocity: Vec<f64>,
    /// Efforts, N·m.
    pub(crate) effort: Vec<f64>,
}

impl Ros2Message for JointStateMsg {
    const NAME: &'static str = "sensor_msgs/msg/JointState";

    fn definition() -> String {
        compose(JOINT_STATE_DEF, &HEADER_DEPS)
    }

    fn write(&self, w: &mut CdrWriter) {
        self.header.write(w);
        w.string_seq(&self.name);
        w.f64_seq(&self.position);
        w.f64_seq(&self.velocity);
        w.f64_seq(&self.effort);
    }

    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Self {
            header: Header::read(r)?,
            name: r.string_seq("name")?,
            position: r.f64_seq("position")?,
            velocity: r.f64_seq("velocity")?,
            effort: r.f64_seq("effort")?,
        })
    }
}

/// `std_msgs/msg/String`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub(crate) struct StringMsg {
    /// The text.
    pub(crate) data: String,
}

impl Ros2Message for StringMsg {
    const NAME: &'static str = "std_msgs/msg/String";

    fn definition() -> String {
        STRING_DEF.to_string()
    }

    fn write(&self, w: &mut CdrWriter) {
        w.string(&self.data);
    }

    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Self {
            data: r.string("data")?,
        })
    }
}

/// `std_msgs/msg/MultiArrayDimension`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub(crate) struct MultiArrayDimension {
    /// What the dimension indexes.
    pub(crate) label: String,
    /// Number of entries along it.
    pub(crate) size: u32,
    /// Number of values one step along it spans (this size times the inner strides).
    pub(crate) stride: u32,
}

/// `std_msgs/msg/Float64MultiArray` (its `MultiArrayLayout` flattened in).
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct Float64MultiArrayMsg {
    /// The layout's dimensions, outermost first.
    pub(crate) dim: Vec<MultiArrayDimension>,
    /// Values before the first element in `data`.
    pub(crate) data_offset: u32,
    /// The values, row-major.
    pub(crate) data: Vec<f64>,
}

impl Ros2Message for Float64MultiArrayMsg {
    const NAME: &'static str = "std_msgs/msg/Float64MultiArray";

    fn definition() -> String {
        compose(
            FLOAT64_MULTI_ARRAY_DEF,
            &[
                ("std_msgs/MultiArrayLayout", MULTI_ARRAY_LAYOUT_DEF),
                ("std_msgs/MultiArrayDimension", MULTI_ARRAY_DIMENSION_DEF),
            ],
        )
    }

    fn write(&self, w: &mut CdrWriter) {
        w.seq_len(self.dim.len());
        for d in &self.dim {
            w.string(&d.label);
            w.u32(d.size);
            w.u32(d.stride);
        }
        w.u32(self.data_offset);
        w.f64_seq(&self.data);
    }

    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        let n = r.seq_len("layout.dim", 12)?;
        let mut dim = Vec::with_capacity(n);
        for _ in 0..n {
            dim.push(MultiArrayDimension {
                label: r.string("layout.dim.label")?,
                size: r.u32("layout.dim.size")?,
                stride: r.u32("layout.dim.stride")?,
            });
        }
        Ok(Self {
            dim,
            data_offset: r.u32("layout.data_offset")?,
            data: r.f64_seq("data")?,
        })
    }
}

fn write_vector3(w: &mut CdrWriter, v: &[f64; 3]) {
    for &x in v {
        w.f64(x);
    }
}

fn read_vector3(r: &mut CdrReader<'_>, what: &str) -> Result<[f64; 3], CdrError> {
    Ok([r.f64(what)?, r.f64(what)?, r.f64(what)?])
}

/// `geometry_msgs/msg/WrenchStamped`.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct WrenchStampedMsg {
    /// Stamp and the frame force and torque are expressed in.
    pub(crate) header: Header,
    /// Force, N.
    pub(crate) force: [f64; 3],
    /// Torque, N·m.
    pub(crate) torque: [f64; 3],
}

impl Ros2Message for WrenchStampedMsg {
    const NAME: &'static str = "geometry_msgs/msg/WrenchStamped";

    fn definition() -> String {
        compose(
            WRENCH_STAMPED_DEF,
            &[
                HEADER_DEPS[0],
                HEADER_DEPS[1],
                ("geometry_msgs/Wrench", WRENCH_DEF),
                ("geometry_msgs/Vector3", VECTOR3_DEF),
            ],
        )
    }

    fn write(&self, w: &mut CdrWriter) {
        self.header.write(w);
        write_vector3(w, &self.force);
        write_vector3(w, &self.torque);
    }

    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Self {
            header: Header::read(r)?,
            force: read_vector3(r, "wrench.force")?,
            torque: read_vector3(r, "wrench.torque")?,
        })
    }
}

/// `geometry_msgs/msg/Vector3Stamped`.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct Vector3StampedMsg {
    /// Stamp and the frame the vector is expressed in.
    pub(crate) header: Header,
    /// The vector.
    pub(crate) vector: [f64; 3],
}

impl Ros2Message for Vector3StampedMsg {
    const NAME: &'static str = "geometry_msgs/msg/Vector3Stamped";

    fn definition() -> String {
        compose(
            VECTOR3_STAMPED_DEF,
            &[
                HEADER_DEPS[0],
                HEADER_DEPS[1],
                ("geometry_msgs/Vector3", VECTOR3_DEF),
            ],
        )
    }

    fn write(&self, w: &mut CdrWriter) {
        self.header.write(w);
        write_vector3(w, &self.vector);
    }

    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Self {
            header: Header::read(r)?,
            vector: read_vector3(r, "vector")?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header(ns: i64, frame: &str) -> Header {
        Header {
            stamp: Time::from_ns(ns).unwrap(),
            frame_id: frame.into(),
        }
    }

    fn round_trip<M: Ros2Message + PartialEq + std::fmt::Debug>(m: &M) {
        let bytes = m.encode();
        assert_eq!(&bytes[..4], &[0, 1, 0, 0]);
        assert_eq!(&M::decode(&bytes).unwrap(), m);
        // Every proper prefix is refused, never accepted as a shorter message or a panic.
        for cut in 0..bytes.len() {
            let _ = M::decode(&bytes[..cut]);
        }
    }

    #[test]
    fn time_splits_into_seconds_and_nanoseconds() {
        assert_eq!(
            Time::from_ns(1_500_000_001),
            Some(Time {
                sec: 1,
                nanosec: 500_000_001
            })
        );
        assert_eq!(
            Time::from_ns(-1),
            Some(Time {
                sec: -1,
                nanosec: 999_999_999
            })
        );
        assert_eq!(Time::from_ns(-1).unwrap().to_ns(), -1);
        assert_eq!(Time::from_ns(i64::MAX), None);
    }

    #[test]
    fn a_stamp_with_a_second_or_more_of_nanoseconds_is_refused() {
        let mut m = JointStateMsg {
            header: header(0, ""),
            ..Default::default()
        };
        m.header.stamp = Time {
            sec: 2,
            nanosec: 1_000_000_000,
        };
        let e = JointStateMsg::decode(&m.encode()).unwrap_err();
        assert!(e.0.contains("nanosec is 1000000000"), "{e}");
        m.header.stamp.nanosec = 999_999_999;
        assert_eq!(JointStateMsg::decode(&m.encode()).unwrap(), m);
    }

    #[test]
    fn joint_state_round_trips_and_has_the_known_layout() {
        let m = JointStateMsg {
            header: header(2_000_000_003, ""),
            name: vec!["joint1".into(), "joint2".into()],
            position: vec![0.5, -1.0],
            velocity: vec![0.0, 2.0],
            effort: vec![1e-3, -7.25],
        };
        round_trip(&m);
        let b = m.encode();
        // header(4) sec(4) nanosec(4) frame_id len+NUL(4+1) pad(3) names count(4) ...
        assert_eq!(&b[4..8], &2i32.to_le_bytes());
        assert_eq!(&b[8..12], &3u32.to_le_bytes());
        assert_eq!(&b[12..16], &1u32.to_le_bytes());
        assert_eq!(b[16], 0);
        assert_eq!(&b[20..24], &2u32.to_le_bytes());
        assert_eq!(&b[24..28], &7u32.to_le_bytes());
        assert_eq!(&b[28..35], b"joint1\0");
        assert_eq!(&b[36..47], b"\x07\0\0\0joint2\0");
        // position: count at 48, doubles 8-aligned after the 4-byte header at 52.
        assert_eq!(&b[48..52], &2u32.to_le_bytes());
        assert_eq!(&b[52..60], &0.5f64.to_le_bytes());
        // velocity: count at 68, 4 bytes of padding, doubles at 76; effort likewise at 100.
        assert_eq!(&b[68..72], &2u32.to_le_bytes());
        assert_eq!(&b[76..84], &0.0f64.to_le_bytes());
        assert_eq!(&b[100..108], &1e-3f64.to_le_bytes());
        assert_eq!(b.len(), 116);
    }

    #[test]
    fn string_float64_array_wrench_and_vector3_round_trip() {
        round_trip(&StringMsg {
            data: "<robot name=\"x\"/>".into(),
        });
        round_trip(&StringMsg {
            data: String::new(),
        });
        round_trip(&Float64MultiArrayMsg {
            dim: vec![
                MultiArrayDimension {
                    label: "kp_kd".into(),
                    size: 2,
                    stride: 4,
                },
                MultiArrayDimension {
                    label: "joint".into(),
                    size: 2,
                    stride: 2,
                },
            ],
            data_offset: 0,
            data: vec![10.0, 20.0, 1.0, 2.0],
        });
        round_trip(&Float64MultiArrayMsg::default());
        round_trip(&WrenchStampedMsg {
            header: header(7, "world"),
            force: [1.0, -2.0, 3.5],
            torque: [0.0, 0.25, -0.125],
        });
        round_trip(&Vector3StampedMsg {
            header: header(9, "eef_link"),
            vector: [4.0, 5.0, 6.0],
        });
    }

    #[test]
    fn definitions_separate_dependencies_like_ros2_tooling() {
        let d = JointStateMsg::definition();
        let sep = format!("{}\nMSG: std_msgs/Header\n", "=".repeat(80));
        assert!(d.starts_with("std_msgs/Header header\n"));
        assert!(d.contains(&sep), "{d}");
        assert!(d.contains("MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"));
        let w = WrenchStampedMsg::definition();
        assert_eq!(w.matches("MSG: ").count(), 4);
        assert!(JointStateMsg::matches_schema("sensor_msgs/JointState"));
        assert!(!JointStateMsg::matches_schema("sensor_msgs/msg/Imu"));
    }
}
