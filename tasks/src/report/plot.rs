//! The paper-style score plots as PNG: one image per method, one panel per reference sliding
//! resistance, the threshold-normalised score against time around t_ref (mean line and
//! 10–90 % band over trials and seeds), task-matched calibration in orange and combined in
//! blue, the threshold 1 dashed.
//!
//! The pixels are drawn here and encoded by the `png` crate. A plotting library would need a
//! system font (or a font file shipped in the repository) for its text, which a fresh machine
//! may lack; the few labels a panel needs (its level, tick values) come from the small bitmap
//! font in [`super::font`], and the legend is in `report.md`.

use std::path::Path;

use anyhow::Context as _;

use super::font;
use super::results::Curve;

/// Task-matched calibration (the paper's orange).
pub const ORANGE: [u8; 3] = [213, 94, 0];
/// Combined calibration (the paper's blue).
pub const BLUE: [u8; 3] = [43, 108, 176];

const PANEL_W: usize = 300;
const PANEL_H: usize = 230;
const MARGIN_L: usize = 34;
const MARGIN_T: usize = 26;
const MARGIN_B: usize = 24;
const GAP: usize = 12;

/// An RGB image.
struct Canvas {
    w: usize,
    h: usize,
    px: Vec<u8>,
}

impl Canvas {
    fn new(w: usize, h: usize) -> Self {
        Self {
            w,
            h,
            px: vec![255; w * h * 3],
        }
    }

    /// Blends `c` over the pixel with opacity `a` (0..1).
    fn blend(&mut self, x: i64, y: i64, c: [u8; 3], a: f64) {
        if x < 0 || y < 0 || x as usize >= self.w || y as usize >= self.h {
            return;
        }
        let i = (y as usize * self.w + x as usize) * 3;
        for (p, ck) in self.px[i..i + 3].iter_mut().zip(c) {
            let old = f64::from(*p);
            *p = (old + (f64::from(ck) - old) * a).round() as u8;
        }
    }

    fn hline(&mut self, x0: i64, x1: i64, y: i64, c: [u8; 3], dash: Option<(i64, i64)>) {
        for x in x0..=x1 {
            if dash.is_none_or(|(on, off)| (x - x0).rem_euclid(on + off) < on) {
                self.blend(x, y, c, 1.0);
            }
        }
    }

    fn vline(&mut self, x: i64, y0: i64, y1: i64, c: [u8; 3]) {
        for y in y0.min(y1)..=y0.max(y1) {
            self.blend(x, y, c, 1.0);
        }
    }

    /// A line of width `w` pixels from (x0, y0) to (x1, y1).
    fn line(&mut self, p0: (f64, f64), p1: (f64, f64), c: [u8; 3], w: i64) {
        let n = ((p1.0 - p0.0).abs().max((p1.1 - p0.1).abs()).ceil() as usize).max(1);
        for i in 0..=n {
            let s = i as f64 / n as f64;
            let x = (p0.0 + (p1.0 - p0.0) * s).round() as i64;
            let y = (p0.1 + (p1.1 - p0.1) * s).round() as i64;
            for dx in 0..w {
                for dy in 0..w {
                    self.blend(x + dx - w / 2, y + dy - w / 2, c, 1.0);
                }
            }
        }
    }

    fn text(&mut self, x: i64, y: i64, s: &str, c: [u8; 3], scale: i64) {
        let mut cx = x;
        for ch in s.chars() {
            if let Some(rows) = font::glyph(ch) {
                for (r, bits) in rows.iter().enumerate() {
                    for col in 0..5 {
                        if bits & (1 << (4 - col)) != 0 {
                            for dx in 0..scale {
                                for dy in 0..scale {
                                    self.blend(
                                        cx + col * scale + dx,
                                        y + r as i64 * scale + dy,
                                        c,
                                        1.0,
                                    );
                                }
                            }
                        }
                    }
                }
            }
            cx += 6 * scale;
        }
    }

    fn save(&self, path: &Path) -> anyhow::Result<()> {
        let tmp = path.with_extension("png.tmp");
        let file =
            std::fs::File::create(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
        let mut enc =
            png::Encoder::new(std::io::BufWriter::new(file), self.w as u32, self.h as u32);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc
            .write_header()
            .with_context(|| format!("writing {}", tmp.display()))?;
        writer
            .write_image_data(&self.px)
            .with_context(|| format!("writing {}", tmp.display()))?;
        writer
            .finish()
            .with_context(|| format!("writing {}", tmp.display()))?;
        std::fs::rename(&tmp, path).with_context(|| format!("renaming to {}", path.display()))
    }
}

/// The y range of a set of curves: 0 to a whole number of units covering the 90 % bands
/// (at least 2, at most 10).
fn y_max(curves: &[Curve]) -> f64 {
    let top = curves
        .iter()
        .flat_map(|c| c.p90.iter())
        .copied()
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    (top * 1.05).ceil().clamp(2.0, 10.0)
}

/// Draws the curves of one method (calibrations `task` and `combined`, one panel per level)
/// into `path`. Returns the y range used (for the report's legend).
///
/// # Errors
/// I/O errors writing the file.
pub fn draw_method(path: &Path, curves: &[Curve]) -> anyhow::Result<f64> {
    let mut levels: Vec<f64> = curves.iter().map(|c| c.level).collect();
    levels.sort_by(f64::total_cmp);
    levels.dedup();
    let panels = levels.len().max(1);
    let w = panels * (MARGIN_L + PANEL_W) + (panels - 1) * GAP + 8;
    let h = MARGIN_T + PANEL_H + MARGIN_B;
    let mut cv = Canvas::new(w, h);
    let ymax = y_max(curves);
    let grey = [200, 200, 200];
    let dark = [60, 60, 60];
    for (p, level) in levels.iter().enumerate() {
        let x0 = (p * (MARGIN_L + PANEL_W + GAP) + MARGIN_L) as i64;
        let y0 = MARGIN_T as i64;
        let (pw, ph) = (PANEL_W as i64, PANEL_H as i64);
        let (ta, tb) = super::harness::PLOT_RANGE_SECS;
        let xs = |t: f64| x0 as f64 + (t - ta) / (tb - ta) * pw as f64;
        let ys = |v: f64| y0 as f64 + ph as f64 - v.clamp(0.0, ymax) / ymax * ph as f64;
        // Grid: every 0.5 s and every unit; t_ref (t = 0) darker.
        let mut t = ta;
        while t <= tb + 1e-9 {
            let x = xs(t).round() as i64;
            cv.vline(x, y0, y0 + ph, if t.abs() < 1e-9 { dark } else { grey });
            if (t - t.round()).abs() < 1e-9 {
                let label = format!("{}", t.round() as i64);
                cv.text(x - 6 * label.len() as i64, y0 + ph + 6, &label, dark, 2);
            }
            t += 0.5;
        }
        let mut v = 0.0;
        while v <= ymax + 1e-9 {
            let y = ys(v).round() as i64;
            cv.hline(x0, x0 + pw, y, grey, None);
            let label = format!("{}", v as i64);
            cv.text(x0 - 6 - 12 * label.len() as i64, y - 7, &label, dark, 2);
            v += 1.0;
        }
        // Bands, then mean lines, task first so that combined lies on top.
        for (name, color) in [("task", ORANGE), ("combined", BLUE)] {
            let Some(c) = curves
                .iter()
                .find(|c| c.calibration == name && c.level == *level)
            else {
                continue;
            };
            for i in 0..c.t_rel_secs.len() {
                let (lo, hi) = (c.p10[i], c.p90[i]);
                if !(lo.is_finite() && hi.is_finite()) {
                    continue;
                }
                let xa = xs(c.t_rel_secs[i]);
                let xb = c.t_rel_secs.get(i + 1).map_or(xa + 1.0, |t| xs(*t));
                for x in xa.round() as i64..xb.round().max(xa.round() + 1.0) as i64 {
                    for y in ys(hi).round() as i64..=ys(lo).round() as i64 {
                        cv.blend(x, y, color, 0.22);
                    }
                }
            }
        }
        for (name, color) in [("task", ORANGE), ("combined", BLUE)] {
            let Some(c) = curves
                .iter()
                .find(|c| c.calibration == name && c.level == *level)
            else {
                continue;
            };
            for i in 1..c.t_rel_secs.len() {
                let (a, b) = (c.mean[i - 1], c.mean[i]);
                if a.is_finite() && b.is_finite() {
                    cv.line(
                        (xs(c.t_rel_secs[i - 1]), ys(a)),
                        (xs(c.t_rel_secs[i]), ys(b)),
                        color,
                        2,
                    );
                }
            }
        }
        // Threshold 1, dashed black; the frame; the level.
        cv.hline(x0, x0 + pw, ys(1.0).round() as i64, [0, 0, 0], Some((6, 4)));
        cv.hline(x0, x0 + pw, y0, dark, None);
        cv.hline(x0, x0 + pw, y0 + ph, dark, None);
        cv.vline(x0, y0, y0 + ph, dark);
        cv.vline(x0 + pw, y0, y0 + ph, dark);
        cv.text(x0 + 4, 5, &format!("{level} N"), [0, 0, 0], 2);
    }
    cv.save(path)?;
    Ok(ymax)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curve(cal: &str, level: f64, v: f64) -> Curve {
        let t: Vec<f64> = (0..31).map(|i| -1.0 + 0.1 * f64::from(i)).collect();
        Curve {
            calibration: cal.into(),
            level,
            traces: 3,
            mean: t.iter().map(|x| if *x > 0.0 { v } else { 0.5 }).collect(),
            p10: vec![0.2; t.len()],
            p90: vec![v + 0.5; t.len()],
            t_rel_secs: t,
        }
    }

    #[test]
    fn draws_a_png_with_both_colours() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("m.png");
        let curves = [
            curve("task", 1.5, 3.0),
            curve("combined", 1.5, 1.5),
            curve("task", 2.5, 4.0),
        ];
        let ymax = draw_method(&path, &curves).unwrap();
        assert_eq!(ymax, 5.0);
        let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&path).unwrap()));
        let mut reader = dec.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!(info.width as usize, 2 * (MARGIN_L + PANEL_W) + GAP + 8);
        let px = &buf[..info.buffer_size()];
        let has = |c: [u8; 3]| px.chunks(3).any(|p| p == c);
        assert!(has(ORANGE) && has(BLUE), "both mean lines are drawn");
    }
}
