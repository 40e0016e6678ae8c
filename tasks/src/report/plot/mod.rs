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

mod draw;
mod figure;
mod text;

pub use draw::save;
pub use figure::{BLACK3, BLUE, Dash, Figure, GREY, Item, METHOD_COLORS, Marker, ORANGE, Panel};

#[cfg(test)]
mod tests {
    use super::draw::{encode_png, render};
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
}
