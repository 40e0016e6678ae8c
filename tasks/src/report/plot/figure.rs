//! What a figure shows, as plain data: panels with their axes and series, one legend.

/// Task-matched calibration γ_T (the paper's orange).
pub const ORANGE: [u8; 3] = [213, 94, 0];
/// Combined calibration γ_B (the paper's blue).
pub const BLUE: [u8; 3] = [0, 114, 178];
/// Thresholds, frames, text.
pub const BLACK3: [u8; 3] = [0, 0, 0];
/// Ground-truth contact spans.
pub const GREY: [u8; 3] = [150, 150, 150];
/// One colour per method in figures that compare methods (Okabe–Ito, colour-blind safe).
pub const METHOD_COLORS: [[u8; 3]; 6] = [
    [0, 114, 178],
    [213, 94, 0],
    [0, 158, 115],
    [204, 121, 167],
    [230, 159, 0],
    [86, 180, 233],
];

/// How a line is stroked.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dash {
    /// Solid.
    Solid,
    /// Long dashes (8 px on, 5 off).
    Dashed,
    /// Short dots (2 px on, 4 off).
    Dotted,
    /// Dash–dot-like long gaps (12 px on, 4 off).
    Long,
}

impl Dash {
    /// (on, off) in pixels, `None` for solid.
    pub(super) fn pattern(self) -> Option<(u32, u32)> {
        match self {
            Self::Solid => None,
            Self::Dashed => Some((8, 5)),
            Self::Dotted => Some((2, 4)),
            Self::Long => Some((14, 4)),
        }
    }
}

/// A marker shape.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Marker {
    /// A filled circle.
    Circle,
    /// A filled triangle.
    Triangle,
    /// A cross.
    Cross,
    /// A filled square.
    Square,
}

/// What a panel draws, in data coordinates. `label` puts the item in the figure's legend
/// (items with equal labels share one entry).
#[derive(Clone, Debug, PartialEq)]
pub enum Item {
    /// A polyline; NaN coordinates break it.
    Line {
        /// Legend text.
        label: Option<String>,
        /// Points (x, y).
        points: Vec<(f64, f64)>,
        /// RGB.
        color: [u8; 3],
        /// Stroke width, px.
        width: u32,
        /// Stroke.
        dash: Dash,
        /// Markers at the points.
        marker: Option<Marker>,
    },
    /// A filled band between `lo` and `hi` over `x`; NaN breaks it.
    Band {
        /// Legend text.
        label: Option<String>,
        /// Abscissae.
        x: Vec<f64>,
        /// Lower edge.
        lo: Vec<f64>,
        /// Upper edge.
        hi: Vec<f64>,
        /// RGB.
        color: [u8; 3],
        /// Opacity 0..1.
        alpha: f64,
    },
    /// A horizontal line across the panel.
    HLine {
        /// Legend text.
        label: Option<String>,
        /// Ordinate.
        y: f64,
        /// RGB.
        color: [u8; 3],
        /// Stroke width, px.
        width: u32,
        /// Stroke.
        dash: Dash,
    },
    /// A vertical line across the panel.
    VLine {
        /// Legend text.
        label: Option<String>,
        /// Abscissa.
        x: f64,
        /// RGB.
        color: [u8; 3],
        /// Stroke.
        dash: Dash,
    },
    /// Shaded x intervals over the panel's height.
    Spans {
        /// Legend text.
        label: Option<String>,
        /// `[start, end]`.
        spans: Vec<[f64; 2]>,
        /// RGB.
        color: [u8; 3],
        /// Opacity 0..1.
        alpha: f64,
    },
    /// Markers without a line.
    Points {
        /// Legend text.
        label: Option<String>,
        /// Points (x, y).
        points: Vec<(f64, f64)>,
        /// RGB.
        color: [u8; 3],
        /// Shape.
        marker: Marker,
    },
}

impl Item {
    /// Its legend text.
    pub fn label(&self) -> Option<&str> {
        match self {
            Self::Line { label, .. }
            | Self::Band { label, .. }
            | Self::HLine { label, .. }
            | Self::VLine { label, .. }
            | Self::Spans { label, .. }
            | Self::Points { label, .. } => label.as_deref(),
        }
    }
}

/// One set of axes.
#[derive(Clone, Debug, PartialEq)]
pub struct Panel {
    /// Text above the axes.
    pub caption: String,
    /// X axis title with its unit.
    pub x_label: String,
    /// Y axis title with its unit.
    pub y_label: String,
    /// X range.
    pub x_range: (f64, f64),
    /// Y range.
    pub y_range: (f64, f64),
    /// Whether x coordinates (and `x_range`) are decimal logarithms of the value: the ticks
    /// then show the value itself.
    pub x_log: bool,
    /// What it draws, in order (later on top).
    pub items: Vec<Item>,
}

/// A whole figure: title lines, panels on a grid, one legend.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    /// Title lines (the first larger).
    pub title: Vec<String>,
    /// Panels, row by row.
    pub panels: Vec<Panel>,
    /// Panels per row.
    pub cols: usize,
    /// Size of one panel, px.
    pub panel_px: (u32, u32),
}

impl Figure {
    /// The legend entries: the first item of each distinct label, in drawing order.
    pub fn legend(&self) -> Vec<&Item> {
        let mut seen: Vec<&str> = Vec::new();
        let mut out = Vec::new();
        for item in self.panels.iter().flat_map(|p| &p.items) {
            if let Some(l) = item.label()
                && !seen.contains(&l)
            {
                seen.push(l);
                out.push(item);
            }
        }
        out
    }

    /// Rows of the panel grid.
    pub(super) fn rows(&self) -> usize {
        self.panels.len().div_ceil(self.cols.max(1)).max(1)
    }
}
