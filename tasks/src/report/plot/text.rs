//! Text in the figures: the compiled-in font, text widths and wrapping, tick labels.

use std::sync::OnceLock;

use plotters::prelude::*;

/// The family the font is registered under.
pub(super) const FONT: &str = "sans-serif";
/// Title text height, px.
pub(super) const TITLE_PX: u32 = 22;
/// Panel caption height, px.
pub(super) const CAPTION_PX: u32 = 18;
/// Axis title height, px.
pub(super) const AXIS_PX: u32 = 16;
/// Tick label height, px.
pub(super) const TICK_PX: u32 = 14;
/// Legend text height, px.
pub(super) const LEGEND_PX: u32 = 16;
/// One legend row, px.
pub(super) const LEGEND_ROW_PX: u32 = 26;

/// The width of `text` at `px`, from the font (an estimate if the font is unavailable).
pub(super) fn text_width(text: &str, px: u32) -> u32 {
    if ensure_font().is_ok()
        && let Ok((w, _)) = (FONT, px).into_font().box_size(text)
    {
        return w;
    }
    text.chars().count() as u32 * px / 2
}

/// `text` broken at spaces into lines no wider than `max_px` at `px`.
pub(super) fn wrap(text: &str, px: u32, max_px: u32) -> Vec<String> {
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
/// Registers the compiled-in font once. Plotters' text calls panic without a font, so every
/// figure goes through here first.
pub(super) fn ensure_font() -> anyhow::Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, epaint_default_fonts::UBUNTU_LIGHT)
            .is_ok()
    });
    anyhow::ensure!(ok, "the plots' built-in font could not be read");
    Ok(())
}
/// Tick labels with as many decimals as the tick spacing needs.
pub(super) fn tick_text(v: f64, span: f64) -> String {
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
pub(super) fn log_tick_text(v: f64) -> String {
    let x = 10f64.powf(v);
    let decimals = (-x.log10().floor()).clamp(0.0, 6.0) as usize;
    format!("{x:.decimals$}")
}

#[cfg(test)]
mod tests {
    use super::*;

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
