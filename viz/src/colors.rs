//! Colour maps: obstruction probability and candidate rank.

use crate::rr::Color;

/// A colour for an obstruction probability in [0, 1]: blue (free) through yellow to red
/// (obstructed), with opacity rising with the probability so free cells fade out.
pub fn probability_color(probability: f64) -> Color {
    let p = if probability.is_finite() {
        probability.clamp(0.0, 1.0)
    } else {
        0.0
    };
    // Piecewise linear: 0 → (40, 90, 220), 0.5 → (240, 220, 40), 1 → (220, 30, 30).
    let lerp = |a: f64, b: f64, s: f64| (a + (b - a) * s).round() as u8;
    let (r, g, b) = if p < 0.5 {
        let s = p / 0.5;
        (
            lerp(40.0, 240.0, s),
            lerp(90.0, 220.0, s),
            lerp(220.0, 40.0, s),
        )
    } else {
        let s = (p - 0.5) / 0.5;
        (
            lerp(240.0, 220.0, s),
            lerp(220.0, 30.0, s),
            lerp(40.0, 30.0, s),
        )
    };
    let alpha = (40.0 + 200.0 * p).round() as u8;
    Color::from_unmultiplied_rgba(r, g, b, alpha)
}

/// A colour for the candidate at `rank` (0 = best) of `count`: green for the best, through
/// grey to dark for the worst.
pub fn rank_color(rank: usize, count: usize) -> Color {
    let s = if count > 1 {
        rank as f64 / (count - 1) as f64
    } else {
        0.0
    };
    let lerp = |a: f64, b: f64| (a + (b - a) * s).round() as u8;
    Color::from_rgb(lerp(40.0, 90.0), lerp(200.0, 90.0), lerp(80.0, 90.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn probability_colours_run_from_blue_to_red_and_fade_when_free() {
        let free = probability_color(0.0).to_array();
        let full = probability_color(1.0).to_array();
        assert!(free[2] > free[0], "{free:?}");
        assert!(full[0] > full[2], "{full:?}");
        assert!(free[3] < full[3]);
        assert_eq!(probability_color(f64::NAN), probability_color(0.0));
        assert_eq!(probability_color(2.0), probability_color(1.0));
    }

    #[test]
    fn the_best_rank_is_greenest() {
        assert!(rank_color(0, 5).to_array()[1] > rank_color(4, 5).to_array()[1]);
        assert_eq!(rank_color(0, 1), rank_color(0, 5));
    }
}
