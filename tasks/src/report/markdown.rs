//! `report.md` from [`Results`]: every number printed comes from `results.json`, rounded as
//! follows: rates, recall and its CI in % with one decimal ([`pct1`]), FA_t in % with two
//! ([`pct2`]), threshold ratios with three decimals ([`ratio3`]), F90 as a level or `>max`.

use std::fmt::Write as _;

use super::results::{MethodResult, OperatingSummary, Results, Summary};

/// A fraction as a percentage with one decimal.
pub fn pct1(x: f64) -> String {
    format!("{:.1}", x * 100.0)
}

/// A fraction as a percentage with two decimals.
pub fn pct2(x: f64) -> String {
    format!("{:.2}", x * 100.0)
}

/// A ratio with three decimals.
pub fn ratio3(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.3}")
    } else {
        "n/a".to_owned()
    }
}

/// Seeds as `7, 17, 27`.
pub fn join_seeds(seeds: &[u64]) -> String {
    seeds
        .iter()
        .map(u64::to_string)
        .collect::<Vec<_>>()
        .join(", ")
}

fn opt1(x: Option<f64>) -> String {
    x.map_or_else(|| "–".to_owned(), |v| format!("{v:.1}"))
}

fn spread(s: &Summary) -> String {
    match (s.p10, s.p90) {
        (Some(a), Some(b)) => format!("{a:.1}–{b:.1}"),
        _ => "–".to_owned(),
    }
}

fn cal_label(name: &str) -> &'static str {
    match name {
        "task" => "task-matched (γ_T)",
        _ => "combined (γ_B)",
    }
}

fn levels(methods: &[MethodResult]) -> Vec<f64> {
    let mut v: Vec<f64> = methods
        .iter()
        .flat_map(|m| {
            m.calibrations
                .iter()
                .flat_map(|c| c.rates.iter().map(|r| r.level))
        })
        .collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

/// Every (method, calibration) pair whose calibration `keep` accepts, in report order.
fn calibration_rows(
    r: &Results,
    keep: impl Fn(&crate::report::results::CalibrationResult) -> bool,
) -> Vec<(&MethodResult, &crate::report::results::CalibrationResult)> {
    r.methods
        .iter()
        .flat_map(|m| m.calibrations.iter().map(move |c| (m, c)))
        .filter(|(_, c)| keep(c))
        .collect()
}

/// Appends the later-session table (nothing without a later session).
fn later_table(s: &mut String, r: &Results) {
    let rows = calibration_rows(r, |c| c.ground_truth.later.is_some());
    let Some(first) = rows
        .first()
        .and_then(|(_, c)| c.ground_truth.later.as_ref())
    else {
        return;
    };
    let _ = writeln!(s, "### A later session: the motors warm\n");
    let _ = writeln!(
        s,
        "The same robot {:.0} min after the calibration session, in one power cycle: warm \
         motors read 1.2–3.6 % more torque than they give (the magnets' −0.12 %/K over an \
         assumed 10–30 K rise), friction has fallen to its warm level, and the current-sensor \
         offsets are the session's. Task-matched and broad contact-free runs and a contact \
         trial per stack at 0.04 m/s, in the order they were made; a detector with bias \
         tracking runs through them in that order. Thresholds as calibrated above. \
         \"predicted\" is the calibration's own FA_t interval (the table above); \"inside\" \
         counts the seeds whose later FA_t (γ_T: task-matched runs; γ_B: all runs) lies in it.\n",
        first.after_secs / 60.0
    );
    let _ = writeln!(
        s,
        "| method | calibration | recall (%) | 95 % CI (%) | task FA_t (%) | broad FA_t (%) | \
         predicted FA_t interval (%) | inside |\n|---|---|---:|---:|---:|---:|---:|---:|"
    );
    for (m, c) in rows {
        let Some(l) = &c.ground_truth.later else {
            continue;
        };
        let interval = c.predicted.as_ref().map_or_else(
            || "–".to_owned(),
            |p| format!("{}–{}", pct2(p.interval.0), pct2(p.interval.1)),
        );
        let _ = writeln!(
            s,
            "| {} | {} | {} | {}–{} | {} | {} | {interval} | {}/{} |",
            m.label,
            c.name,
            pct1(l.recall.recall),
            pct1(l.recall.lo),
            pct1(l.recall.hi),
            pct2(l.fa_t_task),
            pct2(l.fa_t_broad),
            l.seeds_inside,
            l.seeds
        );
    }
    let _ = writeln!(s);
}

/// Appends the link-contact table (nothing without link-contact trials).
fn link_table(s: &mut String, r: &Results) {
    let rows = calibration_rows(r, |c| c.ground_truth.link.is_some());
    let Some(first) = rows.first().and_then(|(_, c)| c.ground_truth.link.as_ref()) else {
        return;
    };
    let _ = writeln!(s, "### Contact on a link other than the end effector\n");
    let links: Vec<String> = first
        .links
        .iter()
        .map(|(name, n)| format!("{name} ({n})"))
        .collect();
    let _ = writeln!(
        s,
        "The forearm sweeps into a box beside the push line, clear of the hand: the engine's \
         contacts on the links act on the arm through each link's Jacobian. The boxes have the \
         stacks' masses and sliding resistances; t_ref is the first plant step at which the \
         link's shape reaches the box's initial volume, and the window is the protocol's. The \
         link that pressed hardest, with its trials: {}. Thresholds as calibrated above (the \
         same γ as every other table). \"Link named\": of the detections, how many name the \
         link that pressed hardest as the likely link at the confirmation (the link `copre \
         detect` names: the residual fitted by one force on each link through its Jacobian).\n",
        links.join(", ")
    );
    let levels: Vec<f64> = first.rates.iter().map(|x| x.level).collect();
    let head: String = levels.iter().map(|l| format!(" {l} N |")).collect();
    let rule: String = levels.iter().map(|_| "---:|").collect();
    let _ = writeln!(
        s,
        "| method | calibration | recall (%) | 95 % CI (%) |{head} latency (ms) | link named |\n\
         |---|---|---:|---:|{rule}---:|---:|"
    );
    for (m, c) in rows {
        let Some(l) = &c.ground_truth.link else {
            continue;
        };
        let rates: String = levels
            .iter()
            .map(|lv| {
                l.rates
                    .iter()
                    .find(|x| x.level == *lv)
                    .map_or(" – |".to_owned(), |x| format!(" {} |", pct1(x.rate)))
            })
            .collect();
        let (right, named) = l.isolated();
        let isolated = if named == 0 {
            "–".to_owned()
        } else {
            format!("{right} of {named}")
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {}–{} |{rates} {} | {isolated} |",
            m.label,
            c.name,
            pct1(l.recall.recall),
            pct1(l.recall.lo),
            pct1(l.recall.hi),
            opt1(l.latency_ms.median)
        );
    }
    let _ = writeln!(s);
    let swept: Vec<(&str, &OperatingSummary)> = r
        .methods
        .iter()
        .filter_map(|m| Some((m.label.as_str(), m.link_operating.as_ref()?)))
        .collect();
    if !swept.is_empty() {
        let _ = writeln!(
            s,
            "The same trials with each method's threshold swept freely, at equal false-alarm \
             time on the held-out contact-free runs (as in \"Recall at equal false-alarm \
             time\"):\n"
        );
        operating_rows(s, &swept, "link recall", &[]);
        let _ = writeln!(s);
    }
}

/// Appends the table of the data's roles, kinds, sizes and uses.
pub fn data_table(s: &mut String, rows: &[crate::report::results::DataRow]) {
    let _ = writeln!(
        s,
        "| role | kind | files | samples | time (s) | used for |\n|---|---|---:|---:|---:|---|"
    );
    for d in rows {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {:.1} | {} |",
            d.role, d.kind, d.files, d.samples, d.secs, d.used_for
        );
    }
}

/// Why a calibration that had no confirmed alarm can show a non-zero FA_t: the FA_t columns
/// are measured on held-out runs, never on the runs γ was calibrated on; and γ_T is calibrated
/// on task-matched motion only. Names the rows this applies to.
pub fn fa_t_explanation(r: &Results) -> String {
    let mut s = "Why an FA_t can be above zero although the calibration reported none: every \
                 FA_t above is measured on the held-out contact-free runs, never on the \
                 calibration runs. Under the zero-alarm rule γ is the lowest threshold with no \
                 confirmed alarm on the calibration runs, so on those runs FA_t is 0 by \
                 construction (and under an FA_t budget at most the budget); a held-out run of \
                 the same kind is other motion, and its score can reach above γ where the \
                 calibration run's did not. Broad runs in particular follow seeded random \
                 waypoints: the held-out broad run passes through poses, speeds and \
                 accelerations that the broad calibration run (a single run on the ARX) never \
                 reached, so γ_br, which that run alone sets, need not cover it. The task-matched γ_T is calibrated on task-matched \
                 motion only: its broad FA_t shows what that threshold does on broad motion it \
                 never saw, and is expected to be the larger; γ_B = max(γ_T, γ_br) is the \
                 threshold meant for broad motion."
        .to_owned();
    let rows: Vec<String> = r
        .methods
        .iter()
        .flat_map(|m| {
            m.calibrations
                .iter()
                .filter(|c| c.fa_t_broad > 0.0 || c.fa_t_task > 0.0)
                .map(move |c| {
                    format!(
                        "{} {} (task {} %, broad {} %)",
                        m.label,
                        c.name,
                        pct2(c.fa_t_task),
                        pct2(c.fa_t_broad)
                    )
                })
        })
        .collect();
    if rows.is_empty() {
        s.push_str(" Here no row has a held-out alarm.\n");
    } else {
        let _ = writeln!(s, " Rows with held-out alarms here: {}.", rows.join("; "));
    }
    s
}

/// What each calibration predicted for new contact-free data against what the held-out runs
/// measured.
fn prediction_table(s: &mut String, r: &Results) {
    let rows: Vec<_> = r
        .methods
        .iter()
        .flat_map(|m| {
            m.calibrations
                .iter()
                .filter_map(move |c| c.predicted.as_ref().map(|p| (m, c, p)))
        })
        .collect();
    if rows.is_empty() {
        return;
    }
    let _ = writeln!(s, "## Predicted against measured false-alarm time\n");
    let _ = writeln!(
        s,
        "What each threshold's calibration predicted for new contact-free data (`copre \
         calibrate`'s out-of-bag bootstrap over 10 s segments of its calibration runs, 200 \
         resamples; γ_B resamples the task-matched and broad sets together), against the \
         held-out runs: γ_T against the held-out task-matched runs, γ_B against all held-out runs \
         pooled. Means over seeds (and folds); `inside`: seeds whose measured FA_t lies in their \
         own interval. The prediction cannot foresee a change between calibration and use.\n"
    );
    let _ = writeln!(
        s,
        "| method | calibration | predicted FA_t (%) | 95 % interval (%) | measured held-out FA_t (%) | inside |\n\
         |---|---|---:|---:|---:|---:|"
    );
    for (m, c, p) in rows {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {}–{} | {} | {}/{} |",
            m.label,
            c.name,
            pct2(p.fa_t),
            pct2(p.interval.0),
            pct2(p.interval.1),
            pct2(p.measured),
            p.seeds_inside,
            p.seeds
        );
    }
    let _ = writeln!(s);
}

/// The rows of a recall-at-equal-FA_t table: per method (label, summary) its `what` (recall or
/// event recall) at each reported budget, mean (lowest–highest) over seeds, then for each
/// (calibration name, column title) of `calibrated` that calibration's point (FA_t, recall).
pub fn operating_rows(
    s: &mut String,
    rows: &[(&str, &OperatingSummary)],
    what: &str,
    calibrated: &[(&str, &str)],
) {
    let Some((_, first)) = rows.first() else {
        return;
    };
    let mut head = "| method |".to_owned();
    let mut rule = "|---|".to_owned();
    for (b, ..) in &first.recall_at {
        let _ = write!(head, " {what} (%) at FA_t ≤ {} % |", b * 100.0);
        rule.push_str("---:|");
    }
    for (_, title) in calibrated {
        let _ = write!(head, " {title} |");
        rule.push_str("---:|");
    }
    let _ = writeln!(s, "{head}\n{rule}");
    for (label, o) in rows {
        let mut row = format!("| {label} |");
        for (_, mean, lo, hi) in &o.recall_at {
            let _ = write!(row, " {} ({}–{}) |", pct1(*mean), pct1(*lo), pct1(*hi));
        }
        for (name, _) in calibrated {
            match o.calibrated.iter().find(|(n, ..)| n == name) {
                Some((_, fa, rec)) => {
                    let _ = write!(row, " {} %, {} % |", pct2(*fa), pct1(*rec));
                }
                None => row.push_str(" – |"),
            }
        }
        let _ = writeln!(s, "{row}");
    }
}

/// Recall at equal false-alarm time: each method's operating curve read at the reported
/// budgets, beside its calibrated thresholds' points.
fn operating_table(s: &mut String, r: &Results) {
    let rows: Vec<(&str, &OperatingSummary)> = r
        .methods
        .iter()
        .filter_map(|m| m.operating.as_ref().map(|o| (m.label.as_str(), o)))
        .collect();
    let Some((_, first)) = rows.first() else {
        return;
    };
    let _ = writeln!(s, "## Recall at equal false-alarm time\n");
    let _ = writeln!(
        s,
        "Each method's threshold swept freely (no calibration): recall over the protocol's \
         contact trials against FA_t over all held-out contact-free runs pooled (task-matched \
         and broad, time-weighted: {:.0} s per seed), the best recall whose FA_t is at most the \
         budget; mean over seeds (lowest–highest). `plots/operating.png` draws the curves. The \
         last columns place the calibrated thresholds on the same axes.\n",
        first.free_secs
    );
    operating_rows(
        s,
        &rows,
        "recall",
        &[
            ("task", "γ_T: FA_t, recall"),
            ("combined", "γ_B: FA_t, recall"),
        ],
    );
    let _ = writeln!(s);
}

/// The report's text.
pub fn render(r: &Results) -> String {
    let mut s = String::new();
    let title = match &r.study {
        Some(study) => format!("CoPRE ablation `{study}`"),
        None => "CoPRE benchmark".to_owned(),
    };
    let _ = writeln!(
        s,
        "# {title}: {} (profile `{}`)\n",
        r.robot.to_uppercase(),
        r.profile
    );
    let _ = writeln!(
        s,
        "Simulated {} (robot instance seed {}), model seeds {}, total time {:.1} s. Every \
         number below is in `results.json`.\n",
        r.robot.to_uppercase(),
        r.settings.instance_seed,
        join_seeds(&r.seeds),
        r.timing.total_secs
    );
    let _ = writeln!(s, "## Commands\n\n```");
    for c in &r.commands {
        let _ = writeln!(s, "{c}");
    }
    let _ = writeln!(s, "```\n");

    let _ = writeln!(s, "## Data and what it was used for\n");
    let _ = writeln!(
        s,
        "Recordings in `{}` ({}).\n",
        r.data_dir,
        if r.recorded {
            "recorded by this run"
        } else {
            "reused"
        }
    );
    data_table(&mut s, &r.data);
    let _ = writeln!(
        s,
        "\nNothing is tuned on contact trials: models are fitted on training runs (checkpoints \
         chosen on validation runs), every threshold comes from contact-free calibration runs \
         only, false-alarm rates from held-out contact-free runs, and contact trials are only \
         evaluated.\n"
    );

    let st = &r.settings;
    let _ = writeln!(s, "## Settings\n");
    let _ = writeln!(
        s,
        "- training, every method alike: at most {} epochs, patience {}\n{}- decision: K = {} consecutive samples at or \
         above γ; the first {} s of each contact-free run are not monitored\n- calibration: {}\n\
         - evaluation window: {}\n- recall CI: 95 % percentile bootstrap over physical trials \
         (seed evaluations grouped per trial), {} resamples, seed {}\n",
        st.max_epochs,
        st.patience,
        if st.windows.is_empty() {
            String::new()
        } else {
            format!("- windows: {}\n", st.windows)
        },
        st.k,
        st.skip_secs,
        st.calibration_rule,
        st.evaluation_window,
        st.bootstrap_resamples,
        st.bootstrap_seed
    );

    let lv = levels(&r.methods);
    let _ = writeln!(s, "## Detection rate by reference sliding resistance (%)\n");
    for cal in ["task", "combined"] {
        let _ = writeln!(s, "### Calibration: {}\n", cal_label(cal));
        let mut head = "| method |".to_owned();
        let mut rule = "|---|".to_owned();
        for l in &lv {
            let _ = write!(head, " {l} N |");
            rule.push_str("---:|");
        }
        let _ = writeln!(s, "{head}\n{rule}");
        for m in &r.methods {
            let Some(c) = m.calibrations.iter().find(|c| c.name == cal) else {
                continue;
            };
            let mut row = format!("| {} |", m.label);
            for l in &lv {
                match c.rates.iter().find(|x| x.level == *l) {
                    Some(x) => {
                        let _ = write!(row, " {} |", pct1(x.rate));
                    }
                    None => row.push_str(" – |"),
                }
            }
            let _ = writeln!(s, "{row}");
        }
        let _ = writeln!(s);
    }

    let _ = writeln!(s, "## Operating characteristics\n");
    let _ = writeln!(
        s,
        "F90: the lowest tested resistance with at least 90 % detection at that and all higher \
         levels (`>max`: not reached). Recall pools all trials and seeds. FA_t: % of held-out \
         contact-free time in confirmed alarm (mean over seeds).\n"
    );
    let _ = writeln!(
        s,
        "| method | calibration | F90 (N) | recall (%) | 95 % CI (%) | task FA_t (%) | broad FA_t (%) | γ_br/γ_T |\n\
         |---|---|---:|---:|---:|---:|---:|---:|"
    );
    for m in &r.methods {
        for c in &m.calibrations {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {}–{} | {} | {} | {} |",
                m.label,
                c.name,
                c.f90,
                pct1(c.recall.recall),
                pct1(c.recall.lo),
                pct1(c.recall.hi),
                pct2(c.fa_t_task),
                pct2(c.fa_t_broad),
                ratio3(m.gamma_ratio)
            );
        }
    }
    let _ = writeln!(s);
    let _ = writeln!(s, "{}", fa_t_explanation(r));
    operating_table(&mut s, r);
    prediction_table(&mut s, r);

    let _ = writeln!(s, "## Beyond the paper: simulator ground truth\n");
    let _ = writeln!(
        s,
        "Over detected evaluations: latency of the confirmation from the first engine contact \
         (ms), the true contact force at the confirmation (N), and the angle between f̂ and the \
         true force (degrees; f̂ in the arm's base frame, the force in the world frame: for the \
         G1 the swaying torso rotates one against the other by a few degrees). Median and \
         10–90 % range.\n"
    );
    let _ = writeln!(
        s,
        "| method | calibration | detected | latency (ms) | 10–90 % | force (N) | 10–90 % | angle (°) | 10–90 % | unseen speed | recall (%) | 95 % CI (%) |\n\
         |---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    );
    for m in &r.methods {
        for c in &m.calibrations {
            let g = &c.ground_truth;
            let (speed, rec, ci) = match (&g.unseen_speed_recall, g.unseen_speed_m_s) {
                (Some(u), Some(v)) => (
                    format!("{v} m/s"),
                    pct1(u.recall),
                    format!("{}–{}", pct1(u.lo), pct1(u.hi)),
                ),
                _ => ("–".into(), "–".into(), "–".into()),
            };
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                m.label,
                c.name,
                g.latency_ms.n,
                opt1(g.latency_ms.median),
                spread(&g.latency_ms),
                opt1(g.force_at_detection_n.median),
                spread(&g.force_at_detection_n),
                opt1(g.angle_deg.median),
                spread(&g.angle_deg),
                speed,
                rec,
                ci
            );
        }
    }
    let _ = writeln!(s);

    let payloads: Vec<f64> = r
        .methods
        .iter()
        .flat_map(|m| &m.calibrations)
        .flat_map(|c| c.ground_truth.payload.iter().map(|p| p.payload_kg))
        .fold(Vec::new(), |mut v, kg| {
            if !v.contains(&kg) {
                v.push(kg);
            }
            v
        });
    if !payloads.is_empty() {
        let _ = writeln!(s, "### Payload change\n");
        let _ = writeln!(
            s,
            "A payload in the gripper that no model was trained or calibrated with, and that the \
             controller's gravity compensation does not know: contact trials at 0.04 m/s (recall, \
             seed evaluations grouped per trial) and their task-matched contact-free twins \
             (FA_t), with the thresholds calibrated as above.\n"
        );
        let _ = writeln!(
            s,
            "| method | calibration | payload (g) | recall (%) | 95 % CI (%) | task FA_t (%) |\n\
             |---|---|---:|---:|---:|---:|"
        );
        for m in &r.methods {
            for c in &m.calibrations {
                for p in &c.ground_truth.payload {
                    let (rec, ci) = match &p.recall {
                        Some(u) => (pct1(u.recall), format!("{}–{}", pct1(u.lo), pct1(u.hi))),
                        None => ("–".into(), "–".into()),
                    };
                    let _ = writeln!(
                        s,
                        "| {} | {} | {:.0} | {} | {} | {} |",
                        m.label,
                        c.name,
                        p.payload_kg * 1000.0,
                        rec,
                        ci,
                        p.fa_t_task.map_or_else(|| "–".to_owned(), pct2)
                    );
                }
            }
        }
        let _ = writeln!(s);
    }

    link_table(&mut s, r);
    later_table(&mut s, r);

    let _ = writeln!(s, "## Thresholds\n");
    let _ = writeln!(
        s,
        "In each method's score unit: N for an equivalent end-effector force ‖f̂‖, N·m for a \
         torque-residual norm, none for a dimensionless score.\n"
    );
    let _ = writeln!(
        s,
        "| method | seed | fold | γ_T | γ_br | γ_B |\n|---|---:|---:|---:|---:|---:|"
    );
    for m in &r.methods {
        let u = |v: f64| match m.score_unit.as_str() {
            "" | "1" => format!("{v:.4}"),
            unit => format!("{v:.4} {unit}"),
        };
        for g in &m.gammas {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} |",
                m.label,
                g.seed,
                g.fold.map_or_else(|| "–".to_owned(), |f| f.to_string()),
                u(g.gamma_t),
                u(g.gamma_br),
                u(g.gamma_b)
            );
        }
    }
    let _ = writeln!(s);

    let _ = writeln!(s, "## Plots\n");
    if let Some(p) = &r.rate_plot {
        let _ = writeln!(
            s,
            "**Detection rate against sliding resistance** (`{p}`, the paper's main figure): \
             one line per method, the task-matched calibration on the left and the combined one \
             on the right; the dotted line is the 90 % of F90.\n\n![detection rate]({p})\n"
        );
    }
    let _ = writeln!(
        s,
        "**Score around contact** (`plots/METHOD.png`): the threshold-normalised score s/γ \
         against time from t_ref (s), trials at {} m/s, one panel per reference sliding \
         resistance: mean line and 10–90 % band over trials and seeds; orange (solid): \
         task-matched γ_T, blue (dashed): combined γ_B, so where γ_B = γ_T the blue line lies \
         dashed on the orange one; dashed black: the threshold s/γ = 1. Every method's plot has \
         the same y range.\n\n**Score traces** (`plots/traces_METHOD.png`): the raw score, in \
         the method's unit, of one contact trial per stack (first seed), with γ_T and γ_B, the \
         engine's contact intervals shaded and the confirmations marked. Methods whose scores \
         share a unit share the y range.\n",
        super::harness::PLOT_SPEED_M_S
    );
    for m in &r.methods {
        if let Some(p) = &m.plot {
            let _ = writeln!(
                s,
                "**{}**: score around contact (`{p}`)\n\n![{} score around contact]({p})\n",
                m.label, m.label
            );
        }
        if let Some(p) = &m.trace_plot {
            let _ = writeln!(
                s,
                "**{}**: score traces (`{p}`)\n\n![{} score traces]({p})\n",
                m.label, m.label
            );
        }
    }

    let _ = writeln!(s, "## Methods and training\n");
    for m in &r.methods {
        let _ = writeln!(s, "- **{}** (`{}`): {}", m.label, m.name, m.description);
    }
    let _ = writeln!(
        s,
        "\n| method | seed | epochs | best epoch | best val. loss | train windows | time (s) |\n\
         |---|---:|---:|---:|---:|---:|---:|"
    );
    for m in &r.methods {
        for t in &m.training {
            // The model-based baselines are fitted in one pass, with no epochs.
            let (epochs, best) = if t.epochs == 0 {
                ("fitted (no epochs)".to_owned(), "–".to_owned())
            } else {
                (t.epochs.to_string(), t.best_epoch.to_string())
            };
            let _ = writeln!(
                s,
                "| {} | {} | {epochs} | {best} | {:.5} | {} | {:.1} |",
                m.label, t.seed, t.best_val_loss, t.train_windows, t.secs
            );
        }
    }
    let _ = writeln!(s);

    let t = &r.timing;
    let _ = writeln!(s, "## Timing\n");
    let _ = writeln!(
        s,
        "recording {:.1} s, reading {:.1} s, training {:.1} s, scoring and evaluation {:.1} s, \
         total {:.1} s.\n",
        t.record_secs, t.load_secs, t.train_secs, t.evaluate_secs, t.total_secs
    );
    if !r.notes.is_empty() {
        let _ = writeln!(s, "## Notes\n");
        for n in &r.notes {
            let _ = writeln!(s, "- {n}");
        }
        let _ = writeln!(s);
    }
    s
}
