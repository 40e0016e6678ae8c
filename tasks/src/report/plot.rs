//! The benchmark's PNG figures, drawn with plotters and a font compiled into the binary.
//!
//! A figure is first described as plain data ([`Figure`]: a title, panels with their axes and
//! series, one legend for the figure), built by the functions of [`super::figures`]; then
//! [`render`] draws it. The split keeps what a figure shows testable without reading pixels,
//! and every figure drawn the same way: a title naming the robot, the method and the
//! calibration, axes with units, a legend below the panels.
//!
//! Text goes through plotters' `ab_glyph` backend with Ubuntu Light from
//! `epaint_default_fonts` (egui's font crate, Ubuntu Font Licence 1.0), registered once as
//! `sans-serif`: no system font or font file is read at run time. The pixels are encoded by the
//! `png` crate (plotters' own encoder would build a second `image` crate beside rerun's).

use std::path::Path;
use std::sync::OnceLock;

use anyhow::Context as _;
use plotters::coord::Shift;
use plotters::element::{DashedPathElement, PathElement};
use plotters::prelude::*;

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

/// The family the font is registered under.
const FONT: &str = "sans-serif";
/// Title text height, px.
const TITLE_PX: u32 = 22;
/// Panel caption height, px.
const CAPTION_PX: u32 = 18;
/// Axis title height, px.
const AXIS_PX: u32 = 16;
/// Tick label height, px.
const TICK_PX: u32 = 14;
/// Legend text height, px.
const LEGEND_PX: u32 = 16;
/// One legend row, px.
const LEGEND_ROW_PX: u32 = 26;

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
    fn pattern(self) -> Option<(u32, u32)> {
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
    fn rows(&self) -> usize {
        self.panels.len().div_ceil(self.cols.max(1)).max(1)
    }

    /// Where everything goes: the image size, the title wrapped to it, each legend entry's
    /// position in the legend strip.
    fn layout(&self) -> Layout {
        let cols = self.cols.clamp(1, self.panels.len().max(1)) as u32;
        let w = cols * self.panel_px.0 + 20;
        let mut title = Vec::new();
        for (i, line) in self.title.iter().enumerate() {
            let px = if i == 0 { TITLE_PX } else { AXIS_PX };
            for part in wrap(line, px, w.saturating_sub(24)) {
                title.push((part, px));
            }
        }
        let title_h = 12 + title.iter().map(|(_, px)| px + 8).sum::<u32>();
        // Legend entries packed left to right, a new row when the next one does not fit.
        let mut legend = Vec::new();
        let (mut x, mut row) = (16u32, 0u32);
        for item in self.legend() {
            let need = 44 + text_width(item.label().unwrap_or_default(), LEGEND_PX) + 28;
            if x > 16 && x + need > w {
                x = 16;
                row += 1;
            }
            legend.push((x as i32, (12 + row * LEGEND_ROW_PX) as i32));
            x += need;
        }
        let legend_h = if legend.is_empty() {
            8
        } else {
            (row + 1) * LEGEND_ROW_PX + 12
        };
        let h = title_h + self.rows() as u32 * self.panel_px.1 + legend_h;
        Layout {
            size: (w, h),
            title,
            title_h,
            legend,
        }
    }

    /// Pixel size of the image.
    pub fn size(&self) -> (u32, u32) {
        self.layout().size
    }
}

/// A figure's computed placement.
struct Layout {
    size: (u32, u32),
    /// Title lines after wrapping, with their text heights.
    title: Vec<(String, u32)>,
    title_h: u32,
    /// Top-left of each legend entry (in [`Figure::legend`] order) in the legend strip.
    legend: Vec<(i32, i32)>,
}

/// The width of `text` at `px`, from the font (an estimate if the font is unavailable).
fn text_width(text: &str, px: u32) -> u32 {
    if ensure_font().is_ok()
        && let Ok((w, _)) = (FONT, px).into_font().box_size(text)
    {
        return w;
    }
    text.chars().count() as u32 * px / 2
}

/// `text` broken at spaces into lines no wider than `max_px` at `px`.
fn wrap(text: &str, px: u32, max_px: u32) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    let mut current = String::new();
    for word in text.split(' ') {
        let candidate = if current.is_empty() {
            word.to_owned()
        } else {
            format!("{current} {word}")
        };
        if !current.is_empty() && text_width(&candidate, px) > max_px {
            lines.push(std::mem::take(&mut current));
            current = word.to_owned();
        } else {
            current = candidate;
        }
    }
    lines.push(current);
    lines
}

fn rgb(c: [u8; 3]) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}

/// Registers the compiled-in font once. Plotters' text calls panic without a font, so every
/// figure goes through here first.
fn ensure_font() -> anyhow::Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, epaint_default_fonts::UBUNTU_LIGHT)
            .is_ok()
    });
    anyhow::ensure!(ok, "the plots' built-in font could not be read");
    Ok(())
}

fn plot_err<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow::anyhow!("drawing a plot: {e}")
}

/// Tick labels with as many decimals as the tick spacing needs.
fn tick_text(v: f64, span: f64) -> String {
    let decimals = if span >= 20.0 {
        0
    } else if span >= 2.0 {
        1
    } else if span >= 0.2 {
        2
    } else {
        3
    };
    let s = format!("{v:.decimals$}");
    if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
        s[1..].to_owned()
    } else {
        s
    }
}

/// The value of a decimal-log coordinate, with the decimals it needs (0.001, 0.03, 2, 50).
fn log_tick_text(v: f64) -> String {
    let x = 10f64.powf(v);
    let decimals = (-x.log10().floor()).clamp(0.0, 6.0) as usize;
    format!("{x:.decimals$}")
}

/// The finite stretches of a polyline.
fn segments(points: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
    for &(x, y) in points {
        if x.is_finite() && y.is_finite() {
            if let Some(last) = out.last_mut() {
                last.push((x, y));
            }
        } else if out.last().is_some_and(|l| !l.is_empty()) {
            out.push(Vec::new());
        }
    }
    out.retain(|s| !s.is_empty());
    out
}

fn stroke(color: [u8; 3], width: u32) -> ShapeStyle {
    ShapeStyle {
        color: rgb(color).to_rgba(),
        filled: false,
        stroke_width: width,
    }
}

fn draw_panel(area: &DrawingArea<BitMapBackend<'_>, Shift>, p: &Panel) -> anyhow::Result<()> {
    let (x0, x1) = p.x_range;
    let (y0, y1) = p.y_range;
    let mut chart = ChartBuilder::on(area)
        .caption(&p.caption, (FONT, CAPTION_PX))
        .margin(10)
        .x_label_area_size(44)
        .y_label_area_size(62)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(plot_err)?;
    let (xs, ys) = (x1 - x0, y1 - y0);
    let x_log = p.x_log;
    let x_fmt = move |v: &f64| {
        if x_log {
            log_tick_text(*v)
        } else {
            tick_text(*v, xs)
        }
    };
    let y_fmt = move |v: &f64| tick_text(*v, ys);
    chart
        .configure_mesh()
        .x_desc(&p.x_label)
        .y_desc(&p.y_label)
        .axis_desc_style((FONT, AXIS_PX))
        .label_style((FONT, TICK_PX))
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .x_labels(8)
        .y_labels(6)
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(215, 215, 215))
        .draw()
        .map_err(plot_err)?;
    let clamp_y = |y: f64| y.clamp(y0, y1);
    for item in &p.items {
        match item {
            Item::Spans {
                spans,
                color,
                alpha,
                ..
            } => {
                let style = rgb(*color).mix(*alpha).filled();
                chart
                    .draw_series(spans.iter().filter_map(|[a, b]| {
                        let (a, b) = (a.max(x0), b.min(x1));
                        (a < b).then(|| Rectangle::new([(a, y0), (b, y1)], style))
                    }))
                    .map_err(plot_err)?;
            }
            Item::Band {
                x,
                lo,
                hi,
                color,
                alpha,
                ..
            } => {
                let style = rgb(*color).mix(*alpha).filled();
                let pts: Vec<(f64, f64, f64)> = x
                    .iter()
                    .zip(lo)
                    .zip(hi)
                    .map(|((x, l), h)| (*x, *l, *h))
                    .collect();
                let mut run: Vec<(f64, f64, f64)> = Vec::new();
                let mut polys = Vec::new();
                for p in pts.iter().chain(std::iter::once(&(f64::NAN, 0.0, 0.0))) {
                    if p.0.is_finite() && p.1.is_finite() && p.2.is_finite() {
                        run.push(*p);
                    } else if run.len() >= 2 {
                        let mut poly: Vec<(f64, f64)> =
                            run.iter().map(|(x, _, h)| (*x, clamp_y(*h))).collect();
                        poly.extend(run.iter().rev().map(|(x, l, _)| (*x, clamp_y(*l))));
                        polys.push(poly);
                        run.clear();
                    } else {
                        run.clear();
                    }
                }
                chart
                    .draw_series(polys.into_iter().map(|poly| Polygon::new(poly, style)))
                    .map_err(plot_err)?;
            }
            Item::Line {
                points,
                color,
                width,
                dash,
                marker,
                ..
            } => {
                let clipped: Vec<(f64, f64)> =
                    points.iter().map(|(x, y)| (*x, clamp_y(*y))).collect();
                for seg in segments(&clipped) {
                    draw_line(&mut chart, seg, *color, *width, *dash)?;
                }
                if let Some(m) = marker {
                    draw_markers(&mut chart, &clipped, *color, *m)?;
                }
            }
            Item::HLine {
                y,
                color,
                width,
                dash,
                ..
            } => {
                if (y0..=y1).contains(y) {
                    draw_line(&mut chart, vec![(x0, *y), (x1, *y)], *color, *width, *dash)?;
                }
            }
            Item::VLine { x, color, dash, .. } => {
                if (x0..=x1).contains(x) {
                    draw_line(&mut chart, vec![(*x, y0), (*x, y1)], *color, 1, *dash)?;
                }
            }
            Item::Points {
                points,
                color,
                marker,
                ..
            } => {
                let clipped: Vec<(f64, f64)> =
                    points.iter().map(|(x, y)| (*x, clamp_y(*y))).collect();
                draw_markers(&mut chart, &clipped, *color, *marker)?;
            }
        }
    }
    Ok(())
}

type Chart<'a, 'b> = ChartContext<
    'a,
    BitMapBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

fn draw_line(
    chart: &mut Chart<'_, '_>,
    points: Vec<(f64, f64)>,
    color: [u8; 3],
    width: u32,
    dash: Dash,
) -> anyhow::Result<()> {
    let style = stroke(color, width);
    match dash.pattern() {
        None => {
            chart
                .draw_series(LineSeries::new(points, style))
                .map_err(plot_err)?;
        }
        Some((on, off)) => {
            chart
                .draw_series(DashedLineSeries::new(points, on, off, style))
                .map_err(plot_err)?;
        }
    }
    Ok(())
}

fn draw_markers(
    chart: &mut Chart<'_, '_>,
    points: &[(f64, f64)],
    color: [u8; 3],
    marker: Marker,
) -> anyhow::Result<()> {
    let c = rgb(color);
    let finite = points
        .iter()
        .copied()
        .filter(|(x, y)| x.is_finite() && y.is_finite());
    match marker {
        Marker::Circle => chart
            .draw_series(finite.map(|p| Circle::new(p, 4, c.filled())))
            .map(|_| ()),
        Marker::Triangle => chart
            .draw_series(finite.map(|p| TriangleMarker::new(p, 6, c.filled())))
            .map(|_| ()),
        Marker::Cross => chart
            .draw_series(finite.map(|p| Cross::new(p, 5, c.stroke_width(2))))
            .map(|_| ()),
        Marker::Square => chart
            .draw_series(
                finite
                    .map(|p| EmptyElement::at(p) + Rectangle::new([(-4, -4), (4, 4)], c.filled())),
            )
            .map(|_| ()),
    }
    .map_err(plot_err)
}

/// Draws one legend entry's sample at (x, y) (the sample's left middle), 36 px wide.
fn legend_sample(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    item: &Item,
    (x, y): (i32, i32),
) -> anyhow::Result<()> {
    let line = |color: [u8; 3], width: u32, dash: Dash| -> anyhow::Result<()> {
        let pts = vec![(x, y), (x + 36, y)];
        let style = stroke(color, width);
        match dash.pattern() {
            None => area.draw(&PathElement::new(pts, style)),
            Some((on, off)) => area.draw(&DashedPathElement::new(pts, on, off, style)),
        }
        .map_err(plot_err)
    };
    let marker = |color: [u8; 3], m: Marker, at: (i32, i32)| -> anyhow::Result<()> {
        let c = rgb(color);
        match m {
            Marker::Circle => area.draw(&Circle::new(at, 4, c.filled())),
            Marker::Triangle => area.draw(&TriangleMarker::new(at, 6, c.filled())),
            Marker::Cross => area.draw(&Cross::new(at, 5, c.stroke_width(2))),
            Marker::Square => area.draw(&Rectangle::new(
                [(at.0 - 4, at.1 - 4), (at.0 + 4, at.1 + 4)],
                c.filled(),
            )),
        }
        .map_err(plot_err)
    };
    match item {
        Item::Line {
            color,
            width,
            dash,
            marker: m,
            ..
        } => {
            line(*color, *width, *dash)?;
            if let Some(m) = m {
                marker(*color, *m, (x + 18, y))?;
            }
        }
        Item::HLine {
            color, width, dash, ..
        } => line(*color, *width, *dash)?,
        Item::VLine { color, dash, .. } => line(*color, 1, *dash)?,
        Item::Band { color, alpha, .. } | Item::Spans { color, alpha, .. } => area
            .draw(&Rectangle::new(
                [(x, y - 7), (x + 36, y + 7)],
                rgb(*color).mix(*alpha).filled(),
            ))
            .map_err(plot_err)?,
        Item::Points {
            color, marker: m, ..
        } => marker(*color, *m, (x + 18, y))?,
    }
    Ok(())
}

/// Draws `fig` into an RGB buffer (row-major, 3 bytes a pixel) of [`Figure::size`].
///
/// # Errors
/// A figure plotters cannot draw (an empty range, say).
pub fn render(fig: &Figure) -> anyhow::Result<Vec<u8>> {
    ensure_font()?;
    let layout = fig.layout();
    let (w, h) = layout.size;
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let (top, rest) = root.split_vertically(layout.title_h);
        let mut y = 10;
        for (line, px) in &layout.title {
            top.draw(&Text::new(
                line.as_str(),
                (12, y),
                TextStyle::from((FONT, *px).into_font()).color(&BLACK),
            ))
            .map_err(plot_err)?;
            y += (*px + 8) as i32;
        }
        let grid_h = fig.rows() as u32 * fig.panel_px.1;
        let (grid, legend) = rest.split_vertically(grid_h);
        let cols = fig.cols.clamp(1, fig.panels.len().max(1));
        let cells = grid.split_evenly((fig.rows(), cols));
        for (panel, cell) in fig.panels.iter().zip(&cells) {
            draw_panel(cell, panel)?;
        }
        for (item, &(x, y)) in fig.legend().into_iter().zip(&layout.legend) {
            legend_sample(&legend, item, (x, y))?;
            legend
                .draw(&Text::new(
                    item.label().unwrap_or_default(),
                    (x + 44, y - 9),
                    TextStyle::from((FONT, LEGEND_PX).into_font()).color(&BLACK),
                ))
                .map_err(plot_err)?;
        }
        root.present().map_err(plot_err)?;
    }
    Ok(buf)
}

/// Encodes an RGB buffer as PNG bytes.
///
/// # Errors
/// Encoder errors (a buffer of the wrong size).
pub fn encode_png(w: u32, h: u32, rgb: &[u8]) -> anyhow::Result<Vec<u8>> {
    let mut out = Vec::new();
    let mut enc = png::Encoder::new(&mut out, w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut writer = enc.write_header().context("encoding a PNG")?;
    writer.write_image_data(rgb).context("encoding a PNG")?;
    writer.finish().context("encoding a PNG")?;
    Ok(out)
}

/// Draws `fig` and writes it to `path` as PNG (atomically).
///
/// # Errors
/// Drawing errors; I/O errors naming the file.
pub fn save(fig: &Figure, path: &Path) -> anyhow::Result<()> {
    let (w, h) = fig.size();
    let pixels = render(fig)?;
    let bytes = encode_png(w, h, &pixels)?;
    super::write_bytes_atomically(path, &bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Decodes a PNG into (width, height, RGB bytes).
    pub(crate) fn decode(bytes: &[u8]) -> (u32, u32, Vec<u8>) {
        let dec = png::Decoder::new(std::io::Cursor::new(bytes));
        let mut reader = dec.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!(info.color_type, png::ColorType::Rgb);
        buf.truncate(info.buffer_size());
        (info.width, info.height, buf)
    }

    fn one_panel(items: Vec<Item>) -> Figure {
        Figure {
            title: vec!["ARX · test".into(), "second line".into()],
            panels: vec![Panel {
                caption: "a panel".into(),
                x_label: "time (s)".into(),
                y_label: "score (N)".into(),
                x_range: (0.0, 10.0),
                y_range: (0.0, 5.0),
                x_log: false,
                items,
            }],
            cols: 1,
            panel_px: (400, 300),
        }
    }

    #[test]
    fn renders_text_lines_and_a_legend_into_a_png_of_its_size() {
        let fig = one_panel(vec![
            Item::Line {
                label: Some("mean".into()),
                points: vec![(0.0, 1.0), (5.0, f64::NAN), (6.0, 2.0), (10.0, 4.0)],
                color: ORANGE,
                width: 3,
                dash: Dash::Solid,
                marker: None,
            },
            Item::HLine {
                label: Some("γ_B".into()),
                y: 3.0,
                color: BLUE,
                width: 3,
                dash: Dash::Dashed,
            },
        ]);
        let (w, h) = fig.size();
        let bytes = encode_png(w, h, &render(&fig).unwrap()).unwrap();
        let (dw, dh, px) = decode(&bytes);
        assert_eq!((dw, dh), (w, h));
        let count = |c: [u8; 3]| px.chunks(3).filter(|p| *p == c).count();
        assert!(count(ORANGE) > 50, "the solid line is drawn");
        assert!(count(BLUE) > 50, "the dashed line is drawn");
        // Text (title, caption, axis titles, ticks, legend) leaves dark pixels in the title
        // strip and under the panel, where no series is drawn.
        let dark_in = |y0: u32, y1: u32| {
            (y0..y1)
                .flat_map(|y| (0..w).map(move |x| (x, y)))
                .filter(|(x, y)| {
                    let i = ((y * w + x) * 3) as usize;
                    px[i] < 160 && px[i + 1] < 160 && px[i + 2] < 160
                })
                .count()
        };
        assert!(dark_in(0, 40) > 100, "the title is drawn");
        assert!(dark_in(h - 30, h) > 50, "the legend's text is drawn");
    }

    #[test]
    fn legend_lists_each_label_once_in_drawing_order() {
        let line = |l: &str| Item::Line {
            label: Some(l.into()),
            points: vec![(0.0, 0.0), (1.0, 1.0)],
            color: BLUE,
            width: 2,
            dash: Dash::Solid,
            marker: None,
        };
        let mut fig = one_panel(vec![line("b"), line("a"), line("b")]);
        fig.panels.push(fig.panels[0].clone());
        let labels: Vec<&str> = fig.legend().iter().filter_map(|i| i.label()).collect();
        assert_eq!(labels, ["b", "a"]);
    }

    #[test]
    fn segments_break_at_nan() {
        let s = segments(&[(0.0, 1.0), (1.0, f64::NAN), (2.0, 1.0), (3.0, 2.0)]);
        assert_eq!(s, vec![vec![(0.0, 1.0)], vec![(2.0, 1.0), (3.0, 2.0)]]);
    }

    #[test]
    fn log_ticks_show_the_value() {
        assert_eq!(log_tick_text(-2.0), "0.01");
        assert_eq!(log_tick_text(0.0), "1");
        assert_eq!(log_tick_text(1.0), "10");
        assert_eq!(log_tick_text(-1.5), "0.03");
    }

    #[test]
    fn tick_text_has_the_decimals_of_the_range() {
        assert_eq!(tick_text(1.5, 3.0), "1.5");
        assert_eq!(tick_text(50.0, 100.0), "50");
        assert_eq!(tick_text(-0.0001, 3.0), "0.0");
        assert_eq!(tick_text(0.25, 1.0), "0.25");
    }
}
