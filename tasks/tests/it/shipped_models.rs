//! The models the repository ships (`models/arx-copre/`, `models/g1-copre/`, made by
//! `models/build.sh`): each loads, raises no confirmed alarm on fresh contact-free motion of the
//! robot it was trained for (runs it never saw: `--runs-seed 11`), and detects the 3.5 N push.

#![allow(clippy::unwrap_used)]

use std::path::Path;

use super::copre_ok;

/// `(start, end)` of each event `copre detect` prints.
fn events(out: &str) -> Vec<(f64, f64)> {
    out.lines()
        .filter_map(|l| {
            let rest = l.strip_prefix("contact ")?;
            let mut it = rest.split_whitespace();
            let a = it.next()?.parse().ok()?;
            let _s = it.next()?;
            let _dash = it.next()?;
            let b = it.next()?.parse().ok()?;
            Some((a, b))
        })
        .collect()
}

fn check(robot: &str, model: &str, contact_free: &[&str]) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    assert!(
        root.join(model).join("config.json").is_file(),
        "{model} is missing: run models/build.sh"
    );
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("fresh");
    let d = data.to_str().unwrap();
    copre_ok(&[
        "sim",
        "record",
        "--robot",
        robot,
        "--profile",
        "quick",
        "--seed",
        "7",
        "--runs-seed",
        "11",
        "--out",
        d,
    ]);
    for f in contact_free {
        let file = data.join(f);
        let out = copre_ok(&["detect", "--model", model, file.to_str().unwrap()]);
        assert!(out.contains("0 contact event(s)"), "{robot} {f}:\n{out}");
    }
    // The 930 g stack resists with 3.5 N; its push starts at 2.3 s.
    let manifest = std::fs::read_to_string(data.join("manifest.json")).unwrap();
    assert!(
        manifest.contains("contact_0930g_v040_r0.mcap"),
        "{manifest}"
    );
    let file = data.join("contact_0930g_v040_r0.mcap");
    let out = copre_ok(&["detect", "--model", model, file.to_str().unwrap()]);
    let ev = events(&out);
    assert!(
        ev.iter().any(|&(a, _)| a > 2.3),
        "{robot}: no detection of the 3.5 N push:\n{out}"
    );
    assert!(
        ev.iter().all(|&(a, _)| a > 2.3),
        "{robot}: an alarm before the push:\n{out}"
    );
}

#[test]
fn the_shipped_arx_model_is_quiet_without_contact_and_detects_3_5_n() {
    check(
        "arx",
        "models/arx-copre",
        &[
            "heldout_task_task_v020_r0.mcap",
            "heldout_task_task_v040_r0.mcap",
            "heldout_task_task_v060_r0.mcap",
            "calibration_task_v040_r0.mcap",
        ],
    );
}

#[test]
fn the_shipped_g1_model_is_quiet_without_contact_and_detects_3_5_n() {
    check(
        "g1",
        "models/g1-copre",
        &[
            "crossfit_task_v040_r0.mcap",
            "crossfit_task_v040_r1.mcap",
            "validation_task_v020_r0.mcap",
            "validation_task_v060_r0.mcap",
        ],
    );
}

/// A driver that stopped updating — q, q̇ and τ unchanged for 1.9 s while time and the commands
/// went on — raised two false contacts and no fault with the shipped ARX model (τ frozen alone
/// raised one). Now `copre detect` reports a fault within 0.5 s of the freeze and no contact;
/// so does a one-sample torque spike.
#[test]
fn a_frozen_signal_is_a_fault_within_half_a_second_not_a_contact() {
    use copre_robot::recording::read_recording;
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("fresh");
    copre_ok(&[
        "sim",
        "record",
        "--robot",
        "arx",
        "--profile",
        "quick",
        "--seed",
        "7",
        "--runs-seed",
        "11",
        "--out",
        data.to_str().unwrap(),
    ]);
    let rec = read_recording(&data.join("heldout_task_task_v040_r0.mcap")).unwrap();
    // The third: the torque frozen at a reading 1.5 N·m off on joint 2 (a driver that stopped
    // after a glitch), which the detector confirms before the gate can tell a frozen reading:
    // the event is retracted, not counted.
    for (frozen_tau_only, offset_nm) in [(false, 0.0), (true, 0.0), (true, 1.5)] {
        let out_path = dir
            .path()
            .join(format!("frozen_{frozen_tau_only}_{offset_nm}.mcap"));
        // Freeze from the push's start (2.3 s), while the commands move, for 1.9 s.
        let (t0, t1) = (2.3, 4.2);
        let held = rec
            .samples
            .iter()
            .find(|s| s.state.t_secs >= t0)
            .unwrap()
            .state
            .clone();
        let mut held = held;
        held.tau_nm[1] += offset_nm;
        rewrite(&rec, &out_path, |_, state| {
            if (t0..t1).contains(&state.t_secs) {
                state.tau_nm.clone_from(&held.tau_nm);
                if !frozen_tau_only {
                    state.q_rad.clone_from(&held.q_rad);
                    state.qd_rad_s.clone_from(&held.qd_rad_s);
                }
            }
        });
        let out = detect_no_contact(&out_path);
        let fault = out
            .lines()
            .find_map(|l| l.strip_prefix("fault "))
            .unwrap_or_else(|| panic!("no fault reported:\n{out}"));
        let start: f64 = fault.split_whitespace().next().unwrap().parse().unwrap();
        assert!(
            start >= t0 && start < t0 + 0.5,
            "fault at {start} s:\n{out}"
        );
        assert!(fault.contains("has not changed"), "{out}");
        if offset_nm > 0.0 {
            assert!(out.contains("retracted "), "{out}");
        }
    }
    // A one-sample spike of the torque reading, +15 N·m on joint 5 (rated 10 N·m) during the
    // motion: a jump no motor makes in one sample, a fault and never a contact.
    let out_path = dir.path().join("spike.mcap");
    let spike_at = rec
        .samples
        .iter()
        .position(|s| s.state.t_secs >= 3.0)
        .unwrap();
    rewrite(&rec, &out_path, |i, state| {
        if i == spike_at {
            state.tau_nm[4] += 15.0;
        }
    });
    let out = detect_no_contact(&out_path);
    assert!(
        out.contains("joint 5's torque step over one sample (N·m) reads"),
        "{out}"
    );
}

/// Writes `rec` to `path` with each sample's state edited by `edit(index, state)`, the
/// commands as recorded.
fn rewrite(
    rec: &copre_robot::recording::Recording,
    path: &Path,
    edit: impl Fn(usize, &mut copre_robot::JointState),
) {
    let mut w =
        copre_robot::recording::RecordingWriter::create(path, &rec.meta, rec.urdf_text.as_deref())
            .unwrap();
    let mut last_cmd = None;
    for (i, s) in rec.samples.iter().enumerate() {
        let mut state = s.state.clone();
        edit(i, &mut state);
        if last_cmd.as_ref() != Some(&s.command) {
            w.write_command(state.t_secs, &s.command).unwrap();
            last_cmd = Some(s.command.clone());
        }
        w.write_state(&state).unwrap();
    }
    w.finish().unwrap();
}

/// `copre detect` with the shipped ARX model on `path`, asserting it reports no contact; its
/// output.
fn detect_no_contact(path: &Path) -> String {
    let out = copre_ok(&[
        "detect",
        "--model",
        "models/arx-copre",
        path.to_str().unwrap(),
    ]);
    assert!(out.contains("0 contact event(s)"), "{out}");
    out
}
