//! The benchmark's figures as data ([`Figure`]), from `results.json`'s content:
//!
//! - [`rate_figure`]: the paper's main figure, detection rate against reference sliding
//!   resistance, one line per method, a panel per calibration (`plots/detection_rate.png`);
//! - [`curve_figure`]: one method's threshold-normalised score around t_ref, mean and 10–90 %
//!   band per level, both calibrations (`plots/METHOD.png`), on the y range every method of
//!   the report shares ([`curve_y_max`]);
//! - [`trace_figure`]: one method's raw score over a few contact trials with both thresholds,
//!   the engine's contact intervals and the confirmations (`plots/traces_METHOD.png`), on the
//!   y range every method with the same score unit shares ([`trace_y_max`]).
//!
//! When γ_B equals γ_T the combined lines are dashed over the solid task-matched ones and the
//! legend says so, so neither hides the other.

use super::plot::{BLACK3, BLUE, Dash, Figure, GREY, Item, METHOD_COLORS, Marker, ORANGE, Panel};
use super::results::{MethodResult, OperatingSummary, Results, TrialTrace};

/// Dash patterns given to the methods of a comparison, in order.
const METHOD_DASHES: [Dash; 4] = [Dash::Solid, Dash::Dashed, Dash::Dotted, Dash::Long];
/// Marker shapes given to the methods of a comparison, in order.
const METHOD_MARKERS: [Marker; 4] = [
    Marker::Circle,
    Marker::Triangle,
    Marker::Square,
    Marker::Cross,
];

fn robot_name(r: &Results) -> String {
    r.robot.to_uppercase()
}

fn cal_title(name: &str) -> &'static str {
    match name {
        "task" => "task-matched calibration (γ_T)",
        _ => "combined calibration (γ_B = max(γ_T, γ_br))",
    }
}

/// `n thing` or `n things`.
pub fn plural(n: usize, thing: &str) -> String {
    if n == 1 {
        format!("1 {thing}")
    } else {
        format!("{n} {thing}s")
    }
}

/// The calibration rule in a few words.
pub fn rule_words(rule: &str) -> String {
    match rule {
        "zero-alarm" => "zero confirmed alarms on the calibration runs".to_owned(),
        r => match r.strip_prefix("fa-budget=") {
            Some(p) => format!("at most {p} FA_t on each calibration motion set"),
            None => r.to_owned(),
        },
    }
}

/// The rule shared by `methods`, or "per method" when they differ.
fn shared_rule(methods: &[MethodResult]) -> String {
    let first = methods.first().map(|m| m.rule.as_str()).unwrap_or_default();
    if methods.iter().all(|m| m.rule == first) {
        rule_words(first)
    } else {
        "the rule of each method (see report.md)".to_owned()
    }
}

/// Whether every threshold of `m` has γ_B = γ_T (γ_br ≤ γ_T): its combined curves then lie
/// exactly on its task-matched ones.
pub fn combined_equals_task(m: &MethodResult) -> bool {
    !m.gammas.is_empty() && m.gammas.iter().all(|g| g.gamma_b == g.gamma_t)
}

/// The y axis top of the normalised-score figures, shared by all `methods`: a whole number
/// of γ covering every 90 % band (at least 2, at most 10).
pub fn curve_y_max(methods: &[MethodResult]) -> f64 {
    let top = methods
        .iter()
        .flat_map(|m| &m.curves)
        .flat_map(|c| c.p90.iter())
        .copied()
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    (top * 1.05).ceil().clamp(2.0, 10.0)
}

/// The y axis top of the trace figures of methods whose score is in `unit`: 5 % above the
/// highest score or 1.2 γ_B plotted by any of them.
pub fn trace_y_max(methods: &[MethodResult], unit: &str) -> f64 {
    let top = methods
        .iter()
        .filter(|m| m.score_unit == unit)
        .flat_map(|m| &m.traces)
        .flat_map(|t| {
            t.score
                .iter()
                .flatten()
                .copied()
                .chain([1.2 * t.gamma_b, 1.2 * t.gamma_t])
        })
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    if top > 0.0 { top * 1.05 } else { 1.0 }
}

/// The y axis title of a raw score in `unit`.
pub fn score_axis(unit: &str) -> String {
    match unit {
        "N" => "score: fitted contact force (N)".to_owned(),
        "N·m" => "score: residual L1 norm (N·m)".to_owned(),
        "1" | "" => "score (dimensionless)".to_owned(),
        u => format!("score ({u})"),
    }
}

/// A value with its unit (`1`: none).
pub fn with_unit(v: f64, unit: &str) -> String {
    match unit {
        "1" | "" => format!("{v:.3}"),
        u => format!("{v:.3} {u}"),
    }
}

/// The paper's main figure: detection rate (%) against reference sliding resistance (N), one
/// line per method, one panel per calibration.
pub fn rate_figure(r: &Results) -> Figure {
    let mut levels: Vec<f64> = r
        .methods
        .iter()
        .flat_map(|m| &m.calibrations)
        .flat_map(|c| c.rates.iter().map(|x| x.level))
        .collect();
    levels.sort_by(f64::total_cmp);
    levels.dedup();
    let (lo, hi) = match (levels.first(), levels.last()) {
        (Some(a), Some(b)) => (*a, *b),
        _ => (0.0, 1.0),
    };
    let evals: Vec<usize> = r
        .methods
        .iter()
        .flat_map(|m| &m.calibrations)
        .flat_map(|c| c.rates.iter().map(|x| x.evaluations))
        .collect();
    let per_level = match (evals.iter().min(), evals.iter().max()) {
        (Some(a), Some(b)) if a == b => format!("{} per level", plural(*a, "evaluation")),
        (Some(a), Some(b)) => format!("{a}–{b} evaluations per level"),
        _ => "no evaluations".to_owned(),
    };
    let panels = ["task", "combined"]
        .iter()
        .map(|cal| {
            let mut items = vec![Item::HLine {
                label: Some("90 % (the F90 criterion)".to_owned()),
                y: 90.0,
                color: GREY,
                width: 1,
                dash: Dash::Dotted,
            }];
            for (i, m) in r.methods.iter().enumerate() {
                let Some(c) = m.calibrations.iter().find(|c| c.name == *cal) else {
                    continue;
                };
                items.push(Item::Line {
                    label: Some(m.label.clone()),
                    points: c.rates.iter().map(|x| (x.level, x.rate * 100.0)).collect(),
                    color: METHOD_COLORS[i % METHOD_COLORS.len()],
                    width: 2,
                    dash: METHOD_DASHES[i % METHOD_DASHES.len()],
                    marker: Some(METHOD_MARKERS[i % METHOD_MARKERS.len()]),
                });
            }
            Panel {
                caption: cal_title(cal).to_owned(),
                x_label: "reference sliding resistance of the book stack (N)".to_owned(),
                y_label: "detection rate (%)".to_owned(),
                x_range: (lo - 0.5, hi + 0.5),
                y_range: (0.0, 105.0),
                x_log: false,
                items,
            }
        })
        .collect();
    Figure {
        title: vec![
            format!(
                "{}: detection rate against sliding resistance, per method",
                robot_name(r)
            ),
            format!(
                "profile {}, {per_level} (contact trials × seeds); thresholds by {}",
                r.profile,
                shared_rule(&r.methods)
            ),
        ],
        panels,
        cols: 2,
        panel_px: (620, 440),
    }
}

/// Operating curves: recall against pooled held-out FA_t per method, γ swept freely, with the
/// calibrated thresholds' points (`plots/operating.png`). FA_t on a log axis from 0.01 %;
/// a FA_t of 0 is drawn at its left edge.
pub fn operating_figure(r: &Results) -> Figure {
    let methods: Vec<(String, &OperatingSummary)> = r
        .methods
        .iter()
        .filter_map(|m| m.operating.as_ref().map(|o| (m.label.clone(), o)))
        .collect();
    operating_figure_of(
        &robot_name(r),
        &format!(
            "profile {}, mean over seeds {}; FA_t over the held-out task-matched and broad \
             contact-free runs pooled; markers: the calibrated thresholds",
            r.profile,
            crate::report::markdown::join_seeds(&r.seeds)
        ),
        "recall over the protocol's contact trials (%)",
        &methods,
    )
}

/// Operating curves of `methods` (label, summary): `robot` names the title, `subtitle` says
/// where FA_t and recall come from.
pub fn operating_figure_of(
    robot: &str,
    subtitle: &str,
    y_label: &str,
    methods: &[(String, &OperatingSummary)],
) -> Figure {
    const LEFT: f64 = -2.0;
    let x_of = |fa: f64| (fa * 100.0).max(10f64.powf(LEFT)).log10();
    let mut items = vec![Item::HLine {
        label: Some("90 %".to_owned()),
        y: 90.0,
        color: GREY,
        width: 1,
        dash: Dash::Dotted,
    }];
    for (i, (label, o)) in methods.iter().enumerate() {
        let color = METHOD_COLORS[i % METHOD_COLORS.len()];
        items.push(Item::Line {
            label: Some(label.clone()),
            points: o
                .curve
                .iter()
                .map(|(fa, rec)| (x_of(*fa), rec * 100.0))
                .collect(),
            color,
            width: 2,
            dash: METHOD_DASHES[i % METHOD_DASHES.len()],
            marker: None,
        });
        for (name, fa, rec) in &o.calibrated {
            let (marker, what) = match name.as_str() {
                "task" => (Marker::Triangle, "task-matched γ_T"),
                "combined" => (Marker::Circle, "combined γ_B"),
                other => (Marker::Circle, other),
            };
            items.push(Item::Points {
                label: Some(format!("{label}: {what}")),
                points: vec![(x_of(*fa), rec * 100.0)],
                color,
                marker,
            });
        }
    }
    Figure {
        title: vec![
            format!("{robot}: recall against false-alarm time, threshold swept, per method"),
            subtitle.to_owned(),
        ],
        panels: vec![Panel {
            caption: "recall at FA_t at most x (a FA_t of 0 at the left edge)".to_owned(),
            x_label: "false-alarm time FA_t (% of contact-free time, log scale)".to_owned(),
            y_label: y_label.to_owned(),
            x_range: (LEFT - 0.05, 50f64.log10()),
            y_range: (0.0, 105.0),
            x_log: true,
            items,
        }],
        cols: 1,
        panel_px: (820, 520),
    }
}

/// One method's threshold-normalised score around t_ref per level, on `[0, y_max]`.
pub fn curve_figure(r: &Results, m: &MethodResult, y_max: f64) -> Figure {
    let mut levels: Vec<f64> = m.curves.iter().map(|c| c.level).collect();
    levels.sort_by(f64::total_cmp);
    levels.dedup();
    let same = combined_equals_task(m);
    let combined_mean = if same {
        "combined γ_B: mean (dashed; γ_B = γ_T, so it lies on the task-matched line)".to_owned()
    } else {
        "combined γ_B: mean".to_owned()
    };
    let panels = levels
        .iter()
        .map(|level| {
            let mut items = vec![Item::VLine {
                label: Some("t_ref (geometric contact reference)".to_owned()),
                x: 0.0,
                color: [90, 90, 90],
                dash: Dash::Solid,
            }];
            let of = |cal: &str| {
                m.curves
                    .iter()
                    .find(|c| c.calibration == cal && c.level == *level)
            };
            for (cal, color, band) in [
                ("task", ORANGE, "task-matched γ_T: 10–90 % of traces"),
                ("combined", BLUE, "combined γ_B: 10–90 % of traces"),
            ] {
                if let Some(c) = of(cal) {
                    items.push(Item::Band {
                        label: Some(band.to_owned()),
                        x: c.t_rel_secs.clone(),
                        lo: c.p10.clone(),
                        hi: c.p90.clone(),
                        color,
                        alpha: 0.2,
                    });
                }
            }
            for (cal, color, label, dash) in [
                (
                    "task",
                    ORANGE,
                    "task-matched γ_T: mean".to_owned(),
                    Dash::Solid,
                ),
                ("combined", BLUE, combined_mean.clone(), Dash::Dashed),
            ] {
                if let Some(c) = of(cal) {
                    items.push(Item::Line {
                        label: Some(label),
                        points: c
                            .t_rel_secs
                            .iter()
                            .copied()
                            .zip(c.mean.iter().copied())
                            .collect(),
                        color,
                        width: 2,
                        dash,
                        marker: None,
                    });
                }
            }
            items.push(Item::HLine {
                label: Some("threshold (score = γ)".to_owned()),
                y: 1.0,
                color: BLACK3,
                width: 1,
                dash: Dash::Dashed,
            });
            let traces = of("task")
                .or_else(|| of("combined"))
                .map_or(0, |c| c.traces);
            Panel {
                caption: format!("{level} N stack ({})", plural(traces, "trace")),
                x_label: "time from t_ref (s)".to_owned(),
                y_label: "score / γ (1 = threshold)".to_owned(),
                x_range: super::harness::PLOT_RANGE_SECS,
                y_range: (0.0, y_max),
                x_log: false,
                items,
            }
        })
        .collect();
    Figure {
        title: vec![
            format!(
                "{} · {}: score / threshold around contact, pushes at {} m/s",
                robot_name(r),
                m.label,
                super::harness::PLOT_SPEED_M_S
            ),
            format!(
                "thresholds by {}; task-matched γ_T (orange) and combined γ_B (blue); y range \
                 shared by every method of this report",
                rule_words(&m.rule)
            ),
        ],
        cols: panels_per_row(levels.len()),
        panels,
        panel_px: (360, 320),
    }
}

fn panels_per_row(n: usize) -> usize {
    n.clamp(1, 5)
}

fn trace_panel(t: &TrialTrace, unit: &str, y_max: f64, same: bool) -> Panel {
    let score_at = |at: f64| {
        let i = t.t_secs.partition_point(|v| *v < at);
        t.score.get(i).copied().flatten().unwrap_or(f64::NAN)
    };
    let mut items = vec![
        Item::Spans {
            label: Some("in contact (engine's ground truth)".to_owned()),
            spans: t.contact_secs.clone(),
            color: GREY,
            alpha: 0.3,
        },
        Item::VLine {
            label: Some("t_ref (geometric contact reference)".to_owned()),
            x: t.t_ref_secs,
            color: [90, 90, 90],
            dash: Dash::Solid,
        },
        Item::VLine {
            label: Some("commanded push end".to_owned()),
            x: t.push_end_secs,
            color: [90, 90, 90],
            dash: Dash::Dotted,
        },
        Item::Line {
            label: Some("score".to_owned()),
            points: t
                .t_secs
                .iter()
                .zip(&t.score)
                .map(|(x, s)| (*x, s.unwrap_or(f64::NAN)))
                .collect(),
            color: [40, 40, 40],
            width: 2,
            dash: Dash::Solid,
            marker: None,
        },
        Item::HLine {
            label: Some("γ_T (task-matched threshold)".to_owned()),
            y: t.gamma_t,
            color: ORANGE,
            width: 2,
            dash: Dash::Solid,
        },
        Item::HLine {
            label: Some(if same {
                "γ_B (combined threshold; dashed: = γ_T here)".to_owned()
            } else {
                "γ_B (combined threshold)".to_owned()
            }),
            y: t.gamma_b,
            color: BLUE,
            width: 2,
            dash: Dash::Dashed,
        },
    ];
    if let Some(at) = t.detected_task_secs {
        items.push(Item::Points {
            label: Some("confirmed contact under γ_T".to_owned()),
            points: vec![(at, score_at(at))],
            color: ORANGE,
            marker: Marker::Triangle,
        });
    }
    if let Some(at) = t.detected_combined_secs {
        items.push(Item::Points {
            label: Some("confirmed contact under γ_B".to_owned()),
            points: vec![(at, score_at(at))],
            color: BLUE,
            marker: Marker::Square,
        });
    }
    let (x0, x1) = match (t.t_secs.first(), t.t_secs.last()) {
        (Some(a), Some(b)) if b > a => (*a, *b),
        _ => (t.t_ref_secs - 1.0, t.push_end_secs + 1.0),
    };
    let fold = t.fold.map(|f| format!(", fold {f}")).unwrap_or_default();
    let confirmed = |at: Option<f64>| {
        at.map_or_else(
            || "not confirmed".to_owned(),
            |a| format!("confirmed {:.0} ms after t_ref", (a - t.t_ref_secs) * 1e3),
        )
    };
    Panel {
        caption: format!(
            "{} N stack, {}: γ_T = {} ({}), γ_B = {} ({}); seed {}{fold}",
            t.level_n,
            t.file,
            with_unit(t.gamma_t, unit),
            confirmed(t.detected_task_secs),
            with_unit(t.gamma_b, unit),
            confirmed(t.detected_combined_secs),
            t.seed
        ),
        x_label: "time in the recording (s)".to_owned(),
        y_label: score_axis(unit),
        x_range: (x0, x1),
        y_range: (0.0, y_max),
        x_log: false,
        items,
    }
}

/// One method's raw score over its [`MethodResult::traces`], on `[0, y_max]` (in its unit).
pub fn trace_figure(r: &Results, m: &MethodResult, y_max: f64) -> Figure {
    let same = combined_equals_task(m);
    let panels = m
        .traces
        .iter()
        .map(|t| trace_panel(t, &m.score_unit, y_max, same))
        .collect();
    Figure {
        title: vec![
            format!(
                "{} · {}: raw score of single contact trials, pushes at {} m/s",
                robot_name(r),
                m.label,
                super::harness::PLOT_SPEED_M_S
            ),
            format!(
                "thresholds by {}; a contact is confirmed after K = {} samples at or above the \
                 threshold within the evaluation window",
                rule_words(&m.rule),
                r.settings.k
            ),
        ],
        panels,
        cols: 1,
        panel_px: (1100, 260),
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::report::results::{Curve, GammaRecord};

    pub(crate) fn curve(cal: &str, level: f64, v: f64) -> Curve {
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
    fn operating_figure_draws_a_curve_per_method_on_a_log_axis_with_its_calibrated_points() {
        let mut a = crate::report::tests::method("copre", "N");
        a.operating = Some(crate::report::results::OperatingSummary {
            recall_at: vec![(0.01, 0.8, 0.7, 0.9)],
            curve: vec![(0.0, 0.2), (0.001, 0.5), (0.01, 0.8)],
            calibrated: vec![("task".into(), 0.0, 0.9), ("combined".into(), 0.002, 0.6)],
            free_secs: 100.0,
        });
        let b = crate::report::tests::method("dynamics", "N");
        let fig = operating_figure(&crate::report::tests::results(vec![a, b]));
        let p = &fig.panels[0];
        assert!(p.x_log && p.x_label.contains("log scale"), "{}", p.x_label);
        let lines: Vec<&Item> = p
            .items
            .iter()
            .filter(|i| matches!(i, Item::Line { .. }))
            .collect();
        // Only the method with a curve draws one; a FA_t of 0 sits at the left edge (0.01 %).
        assert_eq!(lines.len(), 1);
        if let Item::Line { points, .. } = lines[0] {
            assert_eq!(points[0], (-2.0, 20.0));
            assert!((points[2].0 - 0.0).abs() < 1e-12 && (points[2].1 - 80.0).abs() < 1e-9);
        }
        let marks = p
            .items
            .iter()
            .filter(|i| matches!(i, Item::Points { .. }))
            .count();
        assert_eq!(marks, 2);
    }

    #[test]
    fn curve_y_max_covers_every_methods_bands() {
        let mut a = crate::report::tests::method("copre", "N");
        let mut b = crate::report::tests::method("dynamics", "N");
        a.curves = vec![curve("task", 1.5, 1.0)];
        b.curves = vec![curve("task", 1.5, 5.6)];
        // 6.1 × 1.05 → 7: the model-based method's band sets the neural one's range too.
        assert_eq!(curve_y_max(&[a.clone(), b.clone()]), 7.0);
        assert_eq!(curve_y_max(&[a]), 2.0);
    }

    #[test]
    fn equal_thresholds_dash_the_combined_line_and_say_so() {
        let mut m = crate::report::tests::method("copre", "N");
        m.curves = vec![curve("task", 1.5, 2.0), curve("combined", 1.5, 2.0)];
        let r = crate::report::tests::results(vec![m.clone()]);
        let fig = curve_figure(&r, &m, 3.0);
        let lines: Vec<(&str, Dash)> = fig.panels[0]
            .items
            .iter()
            .filter_map(|i| match i {
                Item::Line { label, dash, .. } => Some((label.as_deref().unwrap(), *dash)),
                _ => None,
            })
            .collect();
        assert_eq!(lines.len(), 2);
        assert_eq!(lines[0].1, Dash::Solid);
        assert_eq!(lines[1].1, Dash::Dashed);
        assert!(lines[1].0.contains("γ_B = γ_T"), "{}", lines[1].0);
        // With γ_B above γ_T the legend does not claim they coincide.
        m.gammas[0].gamma_b = 2.0 * m.gammas[0].gamma_t;
        let fig = curve_figure(&r, &m, 3.0);
        assert!(
            fig.legend()
                .iter()
                .all(|i| !i.label().unwrap().contains("γ_B = γ_T"))
        );
        assert!(fig.title[0].contains("ARX") && fig.title[0].contains(&m.label));
        assert!(fig.title[1].contains("zero confirmed alarms"));
        assert_eq!(fig.panels[0].y_range, (0.0, 3.0));
        assert!(fig.panels[0].y_label.contains("γ"));
        assert!(fig.panels[0].x_label.ends_with("(s)"));
    }

    #[test]
    fn rate_figure_has_a_line_per_method_and_calibration() {
        let a = crate::report::tests::method("copre", "N");
        let b = crate::report::tests::method("next", "N·m");
        let r = crate::report::tests::results(vec![a, b]);
        let fig = rate_figure(&r);
        assert_eq!(fig.panels.len(), 2);
        for p in &fig.panels {
            let lines: Vec<&Item> = p
                .items
                .iter()
                .filter(|i| matches!(i, Item::Line { .. }))
                .collect();
            assert_eq!(lines.len(), 2, "one line per method");
            let Item::Line { points, .. } = lines[1] else {
                unreachable!()
            };
            // Rates in % at the levels in N.
            assert_eq!(points, &vec![(1.5, 50.0), (2.5, 100.0)]);
            assert_eq!(p.y_range, (0.0, 105.0));
        }
        let labels: Vec<&str> = fig.legend().iter().filter_map(|i| i.label()).collect();
        assert!(labels.contains(&"CoPRE") && labels.contains(&"NEXT"));
        // The methods differ by dash as well as colour.
        let dashes: Vec<Dash> = fig.panels[0]
            .items
            .iter()
            .filter_map(|i| match i {
                Item::Line { dash, .. } => Some(*dash),
                _ => None,
            })
            .collect();
        assert_ne!(dashes[0], dashes[1]);
    }

    #[test]
    fn trace_figure_shows_thresholds_contact_and_confirmations_in_the_score_unit() {
        let mut m = crate::report::tests::method("copre", "N");
        m.traces = vec![crate::report::tests::trace()];
        m.gammas = vec![GammaRecord {
            seed: 7,
            fold: None,
            gamma_t: 0.5,
            gamma_br: 0.8,
            gamma_b: 0.8,
        }];
        let r = crate::report::tests::results(vec![m.clone()]);
        let y = trace_y_max(&r.methods, "N");
        assert!((y - 2.0 * 1.05).abs() < 1e-12, "{y}");
        assert_eq!(trace_y_max(&r.methods, "N·m"), 1.0);
        let fig = trace_figure(&r, &m, y);
        let p = &fig.panels[0];
        assert_eq!(p.y_label, "score: fitted contact force (N)");
        assert!(p.caption.contains("γ_T = 0.500 N"), "{}", p.caption);
        assert!(
            p.caption.contains("confirmed 200 ms after t_ref"),
            "{}",
            p.caption
        );
        let has = |f: &dyn Fn(&Item) -> bool| p.items.iter().any(f);
        assert!(has(
            &|i| matches!(i, Item::Spans { spans, .. } if spans == &vec![[5.1, 7.0]])
        ));
        assert!(has(&|i| matches!(i, Item::HLine { y, .. } if *y == 0.5)));
        assert!(has(
            &|i| matches!(i, Item::HLine { y, dash: Dash::Dashed, .. } if *y == 0.8)
        ));
        assert!(has(
            &|i| matches!(i, Item::Points { points, .. } if points[0].0 == 5.2 && points[0].1 == 1.0)
        ));
    }

    #[test]
    fn rule_words_name_the_rule() {
        assert_eq!(
            rule_words("zero-alarm"),
            "zero confirmed alarms on the calibration runs"
        );
        assert_eq!(
            rule_words("fa-budget=1%"),
            "at most 1% FA_t on each calibration motion set"
        );
    }
}
