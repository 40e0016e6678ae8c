//! Drawing a [`Figure`] with plotters into an RGB buffer, and encoding it as PNG.

use std::path::Path;

use anyhow::Context as _;
use plotters::coord::Shift;
use plotters::element::{DashedPathElement, PathElement};
use plotters::prelude::*;

use super::figure::{Dash, Figure, Item, Marker, Panel};
use super::text::{
    AXIS_PX, CAPTION_PX, FONT, LEGEND_PX, LEGEND_ROW_PX, TICK_PX, TITLE_PX, ensure_font,
    log_tick_text, text_width, tick_text, wrap,
};

impl Figure {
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
fn rgb(c: [u8; 3]) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}
fn plot_err<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow::anyhow!("drawing a plot: {e}")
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

/// The axes of `p` in `area`: caption, axis titles with their units, ticks, grid.
fn panel_chart<'a, 'b>(
    area: &'a DrawingArea<BitMapBackend<'b>, Shift>,
    p: &Panel,
) -> anyhow::Result<Chart<'a, 'b>> {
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
    Ok(chart)
}

fn draw_panel(area: &DrawingArea<BitMapBackend<'_>, Shift>, p: &Panel) -> anyhow::Result<()> {
    let mut chart = panel_chart(area, p)?;
    for item in &p.items {
        draw_item(&mut chart, item, p.x_range, p.y_range)?;
    }
    Ok(())
}

/// The polygons of a band between `lo` and `hi` over `x`: one per finite stretch of two points
/// or more, its y clamped to `y_range`.
fn band_polygons(x: &[f64], lo: &[f64], hi: &[f64], (y0, y1): (f64, f64)) -> Vec<Vec<(f64, f64)>> {
    let clamp_y = |y: f64| y.clamp(y0, y1);
    let pts = x.iter().zip(lo).zip(hi).map(|((x, l), h)| (*x, *l, *h));
    let mut run: Vec<(f64, f64, f64)> = Vec::new();
    let mut polys = Vec::new();
    for p in pts.chain(std::iter::once((f64::NAN, 0.0, 0.0))) {
        if p.0.is_finite() && p.1.is_finite() && p.2.is_finite() {
            run.push(p);
            continue;
        }
        if run.len() >= 2 {
            let mut poly: Vec<(f64, f64)> = run.iter().map(|(x, _, h)| (*x, clamp_y(*h))).collect();
            poly.extend(run.iter().rev().map(|(x, l, _)| (*x, clamp_y(*l))));
            polys.push(poly);
        }
        run.clear();
    }
    polys
}

/// Draws one item of a panel with ranges `(x0, x1)` and `(y0, y1)`.
fn draw_item(
    chart: &mut Chart<'_, '_>,
    item: &Item,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> anyhow::Result<()> {
    let clamp = |points: &[(f64, f64)]| -> Vec<(f64, f64)> {
        points.iter().map(|(x, y)| (*x, y.clamp(y0, y1))).collect()
    };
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
            let polys = band_polygons(x, lo, hi, (y0, y1));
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
            let clipped = clamp(points);
            for seg in segments(&clipped) {
                draw_line(chart, seg, *color, *width, *dash)?;
            }
            if let Some(m) = marker {
                draw_markers(chart, &clipped, *color, *m)?;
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
                draw_line(chart, vec![(x0, *y), (x1, *y)], *color, *width, *dash)?;
            }
        }
        Item::VLine { x, color, dash, .. } => {
            if (x0..=x1).contains(x) {
                draw_line(chart, vec![(*x, y0), (*x, y1)], *color, 1, *dash)?;
            }
        }
        Item::Points {
            points,
            color,
            marker,
            ..
        } => draw_markers(chart, &clamp(points), *color, *marker)?,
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
    super::super::write_bytes_atomically(path, &bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_band_is_one_polygon_per_finite_stretch_clamped_to_the_range() {
        let x = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0];
        let lo = [0.0, 0.0, f64::NAN, 0.0, -5.0, 0.0];
        let hi = [1.0, 9.0, 1.0, 1.0, 1.0, 1.0];
        let polys = band_polygons(&x, &lo, &hi, (0.0, 2.0));
        assert_eq!(
            polys,
            vec![
                vec![(0.0, 1.0), (1.0, 2.0), (1.0, 0.0), (0.0, 0.0)],
                vec![
                    (3.0, 1.0),
                    (4.0, 1.0),
                    (5.0, 1.0),
                    (5.0, 0.0),
                    (4.0, 0.0),
                    (3.0, 0.0)
                ],
            ]
        );
    }

    #[test]
    fn segments_break_at_nan() {
        let s = segments(&[(0.0, 1.0), (1.0, f64::NAN), (2.0, 1.0), (3.0, 2.0)]);
        assert_eq!(s, vec![vec![(0.0, 1.0)], vec![(2.0, 1.0), (3.0, 2.0)]]);
    }
}
