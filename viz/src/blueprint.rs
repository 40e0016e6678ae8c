//! The viewer layout sent with every recording.

use crate::rr::blueprint::{
    Blueprint, Horizontal, Spatial3DView, TextLogView, TimeSeriesView, Vertical,
};

use crate::paths;

/// The default layout: the 3D scene (`world`) on the left, two thirds of the width; on the
/// right the detector's normalised score against its threshold above the event log.
pub fn default_blueprint() -> Blueprint {
    Blueprint::new(
        Horizontal::new([
            Spatial3DView::new("scene").with_origin(paths::WORLD).into(),
            Vertical::new([
                TimeSeriesView::new("detector score / threshold")
                    .with_origin(paths::DETECTOR)
                    .into(),
                TextLogView::new("events").with_origin(paths::EVENTS).into(),
            ])
            .with_row_shares([0.6, 0.4])
            .into(),
        ])
        .with_column_shares([0.66, 0.34]),
    )
}
