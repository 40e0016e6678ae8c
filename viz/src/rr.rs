//! The Rerun SDK items copre logs with, in one place: recording streams, sinks and blueprints
//! from `re_sdk`, archetypes and components from `re_sdk_types` (the `rerun` crate re-exports
//! the same items; see the workspace Cargo.toml for why it is not used).

pub use re_sdk::{
    AsComponents, RecordingStream, RecordingStreamBuilder, RecordingStreamError, blueprint, sink,
};
pub use re_sdk_types::archetypes::{
    Arrows3D, Boxes3D, Capsules3D, Cylinders3D, Ellipsoids3D, LineStrips3D, Points3D, Scalars,
    SeriesLines, TextLog, Transform3D, ViewCoordinates,
};
pub use re_sdk_types::components::{Color, FillMode, TextLogLevel};
pub use re_sdk_types::datatypes::Quaternion;
