//! The benchmark's and ablations' engine and outputs: [`harness`] trains, calibrates and
//! evaluates; [`results`] is `results.json`; [`markdown`] writes `report.md` from it;
//! [`figures`] describes the PNG figures and [`plot`] draws them.

pub mod figures;
pub mod harness;
pub mod markdown;
pub mod plot;
pub mod results;

use std::path::Path;

use anyhow::Context as _;

use self::results::Results;

/// Writes `text` to `path` atomically: to a hidden temporary file beside it
/// (`.NAME.*.partial`, removed on an error or Ctrl-C), then renamed into place.
///
/// # Errors
/// I/O errors naming the file.
pub fn write_atomically(path: &Path, text: &str) -> anyhow::Result<()> {
    write_bytes_atomically(path, text.as_bytes())
}

/// Writes `bytes` to `path` atomically, as [`write_atomically`].
///
/// # Errors
/// I/O errors naming the file.
pub fn write_bytes_atomically(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    write_files_atomically(&[(path, bytes)])
}

/// Writes every `(path, bytes)` atomically and together: each to a temporary sibling first,
/// and only when all are written are they renamed into place, so a failure leaves every
/// earlier file as it was (a CSV is never left without its map).
///
/// # Errors
/// I/O errors naming the file.
pub fn write_files_atomically(files: &[(&Path, &[u8])]) -> anyhow::Result<()> {
    let mut staged = Vec::with_capacity(files.len());
    for &(path, bytes) in files {
        staged.push(stage_file(path, bytes)?);
    }
    for ((tmp, _guard), &(path, _)) in staged.into_iter().zip(files) {
        tmp.persist(path)
            .with_context(|| format!("renaming to {}", path.display()))?;
    }
    Ok(())
}

/// `bytes` in a temporary file beside `path`, registered for removal on an interrupt.
fn stage_file(
    path: &Path,
    bytes: &[u8],
) -> anyhow::Result<(tempfile::NamedTempFile, copre_robot::staging::Staged)> {
    use std::io::Write as _;
    copre_robot::output::check_output_file(path, &[])
        .map_err(|m| crate::usage(anyhow::anyhow!("{}: {m}", path.display())))?;
    let mut tmp = copre_robot::output::temp_beside(path)
        .with_context(|| format!("writing {}", path.display()))?;
    let staged = copre_robot::staging::Staged::new(tmp.path());
    tmp.write_all(bytes)
        .with_context(|| format!("writing {}", path.display()))?;
    Ok((tmp, staged))
}

/// Draws the figures into `out/plots/` (`detection_rate.png`, and per method `METHOD.png`
/// and `traces_METHOD.png`), then writes `out/results.json` and `out/report.md`.
///
/// # Errors
/// Drawing errors; I/O errors naming the file.
pub fn write_outputs(out: &Path, results: &mut Results) -> anyhow::Result<()> {
    let plots = out.join("plots");
    std::fs::create_dir_all(&plots).with_context(|| format!("creating {}", plots.display()))?;
    if results.methods.iter().any(|m| !m.calibrations.is_empty()) {
        let rel = "plots/detection_rate.png".to_owned();
        plot::save(&figures::rate_figure(results), &out.join(&rel))?;
        results.rate_plot = Some(rel);
    }
    if results.methods.iter().any(|m| m.operating.is_some()) {
        plot::save(
            &figures::operating_figure(results),
            &plots.join("operating.png"),
        )?;
    }
    let curve_top = figures::curve_y_max(&results.methods);
    for i in 0..results.methods.len() {
        let m = &results.methods[i];
        let (curve, trace) = (!m.curves.is_empty(), !m.traces.is_empty());
        let curve_fig = curve.then(|| figures::curve_figure(results, m, curve_top));
        let trace_fig = trace.then(|| {
            let top = figures::trace_y_max(&results.methods, &m.score_unit);
            figures::trace_figure(results, m, top)
        });
        let name = m.name.clone();
        if let Some(fig) = curve_fig {
            let rel = format!("plots/{name}.png");
            plot::save(&fig, &out.join(&rel))?;
            results.methods[i].plot = Some(rel);
        }
        if let Some(fig) = trace_fig {
            let rel = format!("plots/traces_{name}.png");
            plot::save(&fig, &out.join(&rel))?;
            results.methods[i].trace_plot = Some(rel);
        }
    }
    let json = serde_json::to_string_pretty(results).context("serialising results.json")?;
    write_atomically(&out.join("results.json"), &(json + "\n"))?;
    write_atomically(&out.join("report.md"), &markdown::render(results))?;
    Ok(())
}

#[cfg(test)]
pub(crate) mod tests {
    use copre_detector::metrics::{F90, LevelRate, RecallCi};

    use super::results::{
        CalibrationResult, GammaRecord, GroundTruthResult, MethodResult, Results, Settings, Timing,
        TrialTrace,
    };
    use super::*;

    /// A method with rates 50 % at 1.5 N and 100 % at 2.5 N under both calibrations, γ_T = γ_B
    /// = 0.5 (in `unit`), no curves or traces.
    pub(crate) fn method(name: &str, unit: &str) -> MethodResult {
        let rates = vec![
            LevelRate {
                level: 1.5,
                rate: 0.5,
                evaluations: 2,
                trials: 2,
            },
            LevelRate {
                level: 2.5,
                rate: 1.0,
                evaluations: 2,
                trials: 2,
            },
        ];
        let cal = |n: &str| CalibrationResult {
            name: n.to_owned(),
            rates: rates.clone(),
            f90: F90::Level { level: 2.5 },
            recall: RecallCi {
                recall: 0.75,
                lo: 0.5,
                hi: 1.0,
                confidence: 0.95,
                trials: 4,
                evaluations: 4,
                resamples: 10,
            },
            fa_t_task: 0.0,
            fa_t_broad: 0.01,
            ground_truth: GroundTruthResult::default(),
            predicted: None,
        };
        MethodResult {
            name: name.to_owned(),
            label: if name == "copre" {
                "CoPRE".to_owned()
            } else {
                name.to_uppercase()
            },
            description: "a test method".to_owned(),
            seeds: vec![7],
            training: Vec::new(),
            gammas: vec![GammaRecord {
                seed: 7,
                fold: None,
                gamma_t: 0.5,
                gamma_br: 0.4,
                gamma_b: 0.5,
            }],
            gamma_ratio: 0.8,
            calibrations: vec![cal("task"), cal("combined")],
            plot: None,
            curves: Vec::new(),
            rule: "zero-alarm".to_owned(),
            score_unit: unit.to_owned(),
            traces: Vec::new(),
            trace_plot: None,
            operating: None,
            link_operating: None,
        }
    }

    /// A trace from 3 s to 8 s at 0.1 s: score 0.2, 1.0 from t_ref = 5 s, peak 2.0 at 6 s;
    /// contact 5.1–7 s; confirmed at 5.2 s under γ_T only.
    pub(crate) fn trace() -> TrialTrace {
        let t: Vec<f64> = (0..51).map(|i| 3.0 + 0.1 * f64::from(i)).collect();
        TrialTrace {
            file: "contact_0150g_v040_r0.mcap".to_owned(),
            level_n: 1.5,
            speed_m_s: 0.04,
            seed: 7,
            fold: None,
            score: t
                .iter()
                .enumerate()
                .map(|(i, x)| {
                    (i > 2).then_some(if (*x - 6.0).abs() < 1e-9 {
                        2.0
                    } else if *x >= 5.0 - 1e-9 {
                        1.0
                    } else {
                        0.2
                    })
                })
                .collect(),
            t_secs: t,
            gamma_t: 0.5,
            gamma_b: 0.8,
            t_ref_secs: 5.0,
            push_end_secs: 7.5,
            contact_secs: vec![[5.1, 7.0]],
            detected_task_secs: Some(5.2),
            detected_combined_secs: None,
        }
    }

    pub(crate) fn results(methods: Vec<MethodResult>) -> Results {
        Results {
            format: results::RESULTS_FORMAT.to_owned(),
            version: results::RESULTS_VERSION,
            kind: "benchmark".to_owned(),
            study: None,
            robot: "arx".to_owned(),
            profile: "tiny".to_owned(),
            seeds: vec![7],
            command: "copre benchmark".to_owned(),
            commands: Vec::new(),
            data_dir: "data".to_owned(),
            recorded: true,
            settings: Settings {
                max_epochs: 1,
                patience: 1,
                k: 3,
                windows: String::new(),
                skip_secs: 0.5,
                calibration_rule: "zero alarms".to_owned(),
                evaluation_window: "t_ref to push end".to_owned(),
                bootstrap_resamples: 10,
                bootstrap_seed: 1,
                instance_seed: 7,
            },
            data: Vec::new(),
            timing: Timing::default(),
            methods,
            notes: Vec::new(),
            rate_plot: None,
        }
    }

    fn decode(path: &Path) -> (u32, u32, Vec<u8>) {
        let bytes = std::fs::read(path).unwrap();
        let dec = png::Decoder::new(std::io::Cursor::new(bytes));
        let mut reader = dec.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        buf.truncate(info.buffer_size());
        (info.width, info.height, buf)
    }

    #[test]
    fn write_outputs_draws_every_figure_and_links_it_from_the_report() {
        let dir = tempfile::tempdir().unwrap();
        let mut a = method("copre", "N");
        a.curves = vec![
            figures::tests::curve("task", 1.5, 3.0),
            figures::tests::curve("combined", 1.5, 1.5),
            figures::tests::curve("task", 2.5, 4.0),
        ];
        a.traces = vec![trace()];
        let mut b = method("dynamics", "N");
        b.curves = vec![figures::tests::curve("task", 1.5, 1.0)];
        let mut r = results(vec![a, b]);
        write_outputs(dir.path(), &mut r).unwrap();
        let report = std::fs::read_to_string(dir.path().join("report.md")).unwrap();
        let mut files = vec![r.rate_plot.clone().unwrap()];
        for m in &r.methods {
            files.push(m.plot.clone().unwrap());
        }
        files.push(r.methods[0].trace_plot.clone().unwrap());
        assert!(
            r.methods[1].trace_plot.is_none(),
            "no traces, no trace plot"
        );
        assert_eq!(
            files,
            [
                "plots/detection_rate.png",
                "plots/copre.png",
                "plots/dynamics.png",
                "plots/traces_copre.png"
            ]
        );
        for f in &files {
            assert!(report.contains(&format!("]({f})")), "{f} not linked");
            let (w, h, px) = decode(&dir.path().join(f));
            assert!(w >= 300 && h >= 300, "{f}: {w} × {h}");
            let white = px.chunks(3).filter(|p| *p == [255, 255, 255]).count();
            let n = px.len() / 3;
            assert!(white < n * 97 / 100, "{f} is nearly blank");
            assert!(white > n / 2, "{f} is mostly background");
        }
        // Both mean lines of the score plot are drawn in their colours.
        let (_, _, px) = decode(&dir.path().join("plots/copre.png"));
        let has = |c: [u8; 3]| px.chunks(3).any(|p| p == c);
        assert!(has(plot::ORANGE) && has(plot::BLUE));
        // results.json names the plots.
        let json: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.path().join("results.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(json["rate_plot"], "plots/detection_rate.png");
        assert_eq!(json["methods"][0]["trace_plot"], "plots/traces_copre.png");
        assert_eq!(json["methods"][0]["score_unit"], "N");
    }

    #[test]
    fn the_link_contact_tables_give_each_calibration_and_the_swept_recall() {
        use super::results::{LinkResult, OperatingSummary, Summary};
        let mut m = method("copre", "N");
        for c in &mut m.calibrations {
            c.ground_truth.link = Some(LinkResult {
                recall: c.recall,
                rates: c.rates.clone(),
                latency_ms: Summary::of(&[60.0, 80.0]),
                links: vec![("right_elbow_link".to_owned(), 4)],
                isolation: vec![
                    (
                        "right_elbow_link".to_owned(),
                        "right_elbow_link".to_owned(),
                        3,
                    ),
                    (
                        "right_elbow_link".to_owned(),
                        "right_wrist_roll_link".to_owned(),
                        1,
                    ),
                ],
            });
        }
        m.link_operating = Some(OperatingSummary {
            recall_at: vec![(0.01, 0.25, 0.2, 0.3)],
            curve: Vec::new(),
            calibrated: Vec::new(),
            free_secs: 100.0,
        });
        let plain = method("next", "N·m");
        let md = markdown::render(&results(vec![m, plain]));
        let at = md.find("### Contact on a link").expect("the link section");
        let section = &md[at..];
        assert!(section.contains("right_elbow_link (4)"), "{section}");
        assert!(section.contains("| 1.5 N | 2.5 N |"), "{section}");
        assert!(
            section.contains("| CoPRE | task | 75.0 | 50.0–100.0 | 50.0 | 100.0 | 70.0 | 3 of 4 |")
        );
        assert!(section.contains("| CoPRE | combined | 75.0 |"));
        // The method without link trials has no row; the swept table has CoPRE's.
        assert!(!section[..section.find("## Thresholds").unwrap()].contains("| NEXT |"));
        assert!(
            section.contains("link recall (%) at FA_t ≤ 1 %"),
            "{section}"
        );
        assert!(
            section.contains("| CoPRE | 25.0 (20.0–30.0) |"),
            "{section}"
        );
        // Without link trials there is no section at all.
        assert!(
            !markdown::render(&results(vec![method("copre", "N")])).contains("Contact on a link")
        );
    }

    #[test]
    fn the_later_session_table_sets_each_calibration_against_its_prediction() {
        use super::results::{LaterResult, PredictedFa};
        let mut m = method("copre", "N");
        for c in &mut m.calibrations {
            c.ground_truth.later = Some(LaterResult {
                after_secs: 3600.0,
                recall: c.recall,
                fa_t_task: 0.012,
                fa_t_broad: 0.034,
                fa_t_all: 0.02,
                seeds_inside: 1,
                seeds: 3,
            });
            c.predicted = Some(PredictedFa {
                fa_t: 0.01,
                interval: (0.005, 0.015),
                measured: 0.011,
                seeds_inside: 3,
                seeds: 3,
            });
        }
        let md = markdown::render(&results(vec![m, method("next", "N·m")]));
        let at = md
            .find("### A later session")
            .expect("the later-session section");
        let section = &md[at..md[at..].find("## Thresholds").map_or(md.len(), |e| at + e)];
        assert!(
            section.contains("60 min after the calibration session"),
            "{section}"
        );
        assert!(
            section
                .contains("| CoPRE | task | 75.0 | 50.0–100.0 | 1.20 | 3.40 | 0.50–1.50 | 1/3 |"),
            "{section}"
        );
        assert!(section.contains("| CoPRE | combined |"), "{section}");
        assert!(!section.contains("| NEXT |"), "{section}");
        assert!(
            !markdown::render(&results(vec![method("copre", "N")])).contains("A later session")
        );
    }
}
