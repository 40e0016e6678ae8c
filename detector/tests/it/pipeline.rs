//! The detector pipeline end to end on synthetic recordings: train → artefact → calibrate →
//! stream, with the refusals of damaged or mismatched artefacts and the streaming faults.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use copre_detector::artifact::{CONFIG_FILE, WEIGHTS_FILE};
use copre_detector::calibrate::CalibrationRule;
use copre_detector::dataset::RunData;
use copre_detector::{
    Decision, Error, FaultKind, ModelArtifact, StreamingDetector, TrainConfig, evaluate_run, train,
};
use copre_robot::recording::{RecordingMeta, RecordingWriter};
use copre_robot::{Chain, JointCommand, JointState, Sample, models};

const DT: f64 = 0.02;

/// A known linear dynamic on the ARX's six joints: q follows the command with a first-order lag,
/// q̇ is its finite difference, τ = 3(q_cmd − q) + 0.4 q̇_cmd − 0.5 q (no noise).
pub fn synthetic_run(seed: u64, n: usize) -> Vec<Sample> {
    let d = 6;
    let mut q = vec![0.0; d];
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let t = i as f64 * DT;
        let w = 0.7 + 0.13 * seed as f64;
        let cmd: Vec<f64> = (0..d)
            .map(|j| 0.5 * (w * t + j as f64 + seed as f64).sin())
            .collect();
        let cmd_qd: Vec<f64> = (0..d)
            .map(|j| 0.5 * w * (w * t + j as f64 + seed as f64).cos())
            .collect();
        let next: Vec<f64> = q.iter().zip(&cmd).map(|(q, c)| q + 0.3 * (c - q)).collect();
        let qd: Vec<f64> = next.iter().zip(&q).map(|(a, b)| (a - b) / DT).collect();
        let tau: Vec<f64> = (0..d)
            .map(|j| 3.0 * (cmd[j] - q[j]) + 0.4 * cmd_qd[j] - 0.5 * q[j])
            .collect();
        out.push(Sample {
            state: JointState {
                t_secs: t,
                q_rad: q.clone(),
                qd_rad_s: qd,
                tau_nm: tau,
            },
            command: JointCommand {
                q_rad: cmd,
                qd_rad_s: cmd_qd,
                tau_ff_nm: vec![0.0; d],
                kp: vec![10.0; d],
                kd: vec![1.0; d],
            },
        });
        q = next;
    }
    out
}

/// Writes a run as a recording and reads it back as detector data.
pub fn write_run(dir: &Path, name: &str, samples: &[Sample]) -> PathBuf {
    let chain = models::arx_l5().unwrap();
    let meta = RecordingMeta {
        robot: "arx_l5".into(),
        joint_names: chain.joint_names(),
        sample_period_secs: DT,
        producer: "pipeline test".into(),
        extra: BTreeMap::new(),
    };
    let path = dir.join(name);
    let mut w = RecordingWriter::create(&path, &meta, Some(chain.urdf_text())).unwrap();
    for s in samples {
        w.write_sample(s).unwrap();
    }
    w.finish().unwrap();
    path
}

fn small_config() -> TrainConfig {
    TrainConfig {
        max_epochs: 8,
        patience: 8,
        batch_size: 64,
        lr: 2e-3,
        d_model: 32,
        heads: 4,
        ff: 64,
        layers: 1,
        ..TrainConfig::default()
    }
}

struct Fixture {
    _dir: tempfile::TempDir,
    model_dir: PathBuf,
    artifact: ModelArtifact,
    chain: Chain,
    calibration: RunData,
    best_val_loss: f64,
}

/// Trained once for all tests of this module.
fn fixture() -> &'static Fixture {
    static FIXTURE: std::sync::OnceLock<Fixture> = std::sync::OnceLock::new();
    FIXTURE.get_or_init(build_fixture)
}

fn build_fixture() -> Fixture {
    let dir = tempfile::tempdir().unwrap();
    let read = |name: &str, seed: u64, n: usize| {
        RunData::read(&write_run(dir.path(), name, &synthetic_run(seed, n)), None).unwrap()
    };
    let tr = vec![read("a.mcap", 1, 600), read("b.mcap", 2, 600)];
    let va = vec![read("v.mcap", 3, 300)];
    let calibration = read("c.mcap", 4, 300);
    let mut epochs = Vec::new();
    let outcome = train(&tr, &va, &small_config(), &mut |e| epochs.push(e.clone())).unwrap();
    assert_eq!(epochs.len(), outcome.summary.epochs);
    assert!(
        epochs
            .iter()
            .all(|e| e.windows_per_sec > 0.0 && e.val_loss.is_finite())
    );
    let chain = models::arx_l5().unwrap();
    let best_val_loss = outcome.summary.best_val_loss;
    let mut artifact = ModelArtifact::from_training(outcome, &chain, "arx_l5", DT);
    artifact
        .calibrate(
            &chain,
            &[("all".into(), vec![&calibration])],
            CalibrationRule::ZeroAlarm,
        )
        .unwrap();
    let model_dir = dir.path().join("model");
    artifact.save(&model_dir).unwrap();
    Fixture {
        _dir: dir,
        model_dir,
        artifact,
        chain,
        calibration,
        best_val_loss,
    }
}

/// Calibrates `a` on the fixture's calibration run (zero alarms), saves it to a fresh folder
/// and loads it back, asserting the config survives; the folder (kept alive) and the model.
fn calibrated_round_trip(f: &Fixture, a: &mut ModelArtifact) -> (tempfile::TempDir, ModelArtifact) {
    a.calibrate(
        &f.chain,
        &[("all".into(), vec![&f.calibration])],
        CalibrationRule::ZeroAlarm,
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    a.save(dir.path()).unwrap();
    let back = ModelArtifact::load(dir.path()).unwrap();
    assert_eq!(back.config, a.config);
    (dir, back)
}

#[test]
fn the_pipeline_learns_round_trips_and_streams_like_the_batch() {
    let f = fixture();
    // The normalised validation loss starts near 1 (targets have unit variance); the known
    // linear dynamic is learnt well below it in a few epochs.
    assert!(
        f.best_val_loss < 0.05,
        "best validation loss {}",
        f.best_val_loss
    );

    // Round trip, bit for bit.
    let back = ModelArtifact::load(&f.model_dir).unwrap();
    assert_eq!(back.config, f.artifact.config);
    let (a, b) = (
        f.artifact.predictor.as_transformer().unwrap().model(),
        back.predictor.as_transformer().unwrap().model(),
    );
    assert_eq!(a.params().as_slice(), b.params().as_slice());
    let cal = back.config.calibration.as_ref().unwrap();
    assert!(cal.gamma > 0.0 && cal.fa_t_per_set[0].1 == 0.0);

    // Streaming equals batch, sample for sample; the calibration run has no confirmed alarm.
    let samples = &f.calibration.samples;
    let batch = evaluate_run(&back, &f.chain, samples).unwrap();
    let mut det = StreamingDetector::new(back, f.chain.clone()).unwrap();
    for (s, want) in samples.iter().zip(&batch) {
        assert_eq!(&det.push(s).unwrap(), want);
    }
    assert!(
        batch[..22]
            .iter()
            .all(|o| o.decision == Decision::WarmingUp)
    );
    assert!(
        batch[23..]
            .iter()
            .all(|o| o.score.is_some() && o.force_world_n.is_some())
    );
    assert!(batch.iter().all(|o| o.decision != Decision::Contact));

    // A torque offset on every joint (a push) is detected as contact.
    let mut pushed = synthetic_run(4, 300);
    for s in &mut pushed[150..] {
        for v in &mut s.state.tau_nm {
            *v += 2.0;
        }
    }
    let out = evaluate_run(&f.artifact, &f.chain, &pushed).unwrap();
    assert!(out[..150].iter().all(|o| o.decision != Decision::Contact));
    assert!(out[160..].iter().any(|o| o.decision == Decision::Contact));
}

#[test]
fn faults_are_reported_and_the_history_restarts() {
    let f = fixture();
    let mut det = StreamingDetector::new(f.artifact.clone(), f.chain.clone()).unwrap();
    let mut samples = f.calibration.samples[..140].to_vec();
    samples[30].state.q_rad[2] = f64::NAN;
    samples[55].state.tau_nm.pop();
    samples[80].state.t_secs = samples[79].state.t_secs; // stale
    for s in &mut samples[105..] {
        s.state.t_secs += 1.0; // a 1 s gap before sample 105
    }
    let outs: Vec<_> = samples.iter().map(|s| det.push(s).unwrap()).collect();
    assert_eq!(outs[30].decision, Decision::Fault(FaultKind::NonFinite));
    assert_eq!(
        outs[55].decision,
        Decision::Fault(FaultKind::MissingJoint {
            expected: 6,
            got: 5
        })
    );
    assert!(matches!(
        outs[80].decision,
        Decision::Fault(FaultKind::Stale { .. })
    ));
    assert!(matches!(
        outs[105].decision,
        Decision::Fault(FaultKind::Gap { .. })
    ));
    // After each fault the detector warms up again over L + H = 23 samples.
    for k in [31, 56, 81, 106] {
        assert!(
            outs[k..k + 22]
                .iter()
                .all(|o| o.decision == Decision::WarmingUp),
            "{k}"
        );
    }
    assert!(outs[31 + 22].score.is_some());
    let batch = evaluate_run(&f.artifact, &f.chain, &samples).unwrap();
    assert_eq!(batch, outs);
}

#[test]
fn damaged_or_mismatched_artefacts_are_refused_naming_the_problem() {
    let f = fixture();
    let copy = |name: &str| {
        let d = f.model_dir.with_file_name(name);
        std::fs::create_dir_all(&d).unwrap();
        for file in [CONFIG_FILE, WEIGHTS_FILE] {
            std::fs::copy(f.model_dir.join(file), d.join(file)).unwrap();
        }
        d
    };
    let text = std::fs::read_to_string(f.model_dir.join(CONFIG_FILE)).unwrap();

    let d = copy("truncated");
    std::fs::write(d.join(CONFIG_FILE), &text[..text.len() / 2]).unwrap();
    let e = ModelArtifact::load(&d).unwrap_err().to_string();
    assert!(e.contains("config.json") && e.contains("invalid"), "{e}");

    let d = copy("urdf");
    std::fs::write(d.join(CONFIG_FILE), text.replace("joint6", "joint7")).unwrap();
    let e = ModelArtifact::load(&d).unwrap_err().to_string();
    assert!(e.contains("urdf_sha256"), "{e}");

    let d = copy("names");
    let mut cfg: serde_json::Value = serde_json::from_str(&text).unwrap();
    cfg["joint_names"][0] = "shoulder".into();
    std::fs::write(d.join(CONFIG_FILE), cfg.to_string()).unwrap();
    let e = ModelArtifact::load(&d).unwrap_err().to_string();
    assert!(e.contains("joint_names"), "{e}");

    let d = copy("joints");
    let mut cfg: serde_json::Value = serde_json::from_str(&text).unwrap();
    cfg["residual"]["sigma_nm"].as_array_mut().unwrap().pop();
    std::fs::write(d.join(CONFIG_FILE), cfg.to_string()).unwrap();
    let e = ModelArtifact::load(&d).unwrap_err().to_string();
    assert!(e.contains("residual.sigma_nm"), "{e}");

    let d = copy("shape");
    let mut cfg: serde_json::Value = serde_json::from_str(&text).unwrap();
    cfg["architecture"]["ff"] = 48.into();
    std::fs::write(d.join(CONFIG_FILE), cfg.to_string()).unwrap();
    let e = ModelArtifact::load(&d).unwrap_err();
    assert!(matches!(e, Error::MisshapedTensor { .. }), "{e}");

    let d = copy("missing");
    let mut cfg: serde_json::Value = serde_json::from_str(&text).unwrap();
    cfg["architecture"]["encoder_layers"] = 2.into();
    std::fs::write(d.join(CONFIG_FILE), cfg.to_string()).unwrap();
    let e = ModelArtifact::load(&d).unwrap_err();
    assert!(matches!(e, Error::MissingTensor { .. }), "{e}");

    let d = copy("noweights");
    std::fs::remove_file(d.join(WEIGHTS_FILE)).unwrap();
    let e = ModelArtifact::load(&d).unwrap_err().to_string();
    assert!(e.contains(WEIGHTS_FILE), "{e}");

    // A recording with other joints is refused by name.
    let other: Vec<String> = (1..=6).map(|i| format!("j{i}")).collect();
    let e = f
        .artifact
        .check_joints(Path::new("x.mcap"), &other)
        .unwrap_err()
        .to_string();
    assert!(e.contains("x.mcap") && e.contains("`j1`"), "{e}");
    // An uncalibrated model cannot stream decisions.
    let mut raw = f.artifact.clone();
    raw.config.calibration = None;
    let e = StreamingDetector::new(raw, f.chain.clone())
        .unwrap_err()
        .to_string();
    assert!(e.contains("copre calibrate"), "{e}");
}

#[test]
fn training_reproduces_bit_for_bit_with_the_seed() {
    let dir = tempfile::tempdir().unwrap();
    let tr = vec![
        RunData::read(
            &write_run(dir.path(), "a.mcap", &synthetic_run(1, 200)),
            None,
        )
        .unwrap(),
    ];
    let cfg = TrainConfig {
        max_epochs: 2,
        ..small_config()
    };
    let a = train(&tr, &tr, &cfg, &mut |_| {}).unwrap();
    let b = train(
        &tr,
        &tr,
        &TrainConfig {
            threads: Some(1),
            ..cfg.clone()
        },
        &mut |_| {},
    )
    .unwrap();
    let c = train(&tr, &tr, &TrainConfig { seed: 17, ..cfg }, &mut |_| {}).unwrap();
    let p = |o: &copre_detector::TrainOutcome| o.predictor.model().params().as_slice().to_vec();
    assert_eq!(p(&a), p(&b));
    assert_eq!(a.residual, b.residual);
    assert_ne!(p(&a), p(&c));
}

#[test]
fn a_temporal_filter_is_fitted_saved_and_streams_like_the_batch_across_faults() {
    use copre_detector::temporal::TemporalFilter;
    let f = fixture();
    for filter in [TemporalFilter::paper_slow(), TemporalFilter::paper_fast()] {
        let mut a = f.artifact.clone();
        let scale = a
            .set_temporal_filter(&f.chain, filter, &[&f.calibration])
            .unwrap()
            .scale;
        assert!(scale > 0.0 && scale.is_finite(), "{scale}");
        // γ was in the instantaneous score's units: it is dropped.
        assert!(a.config.calibration.is_none());
        let (_dir, back) = calibrated_round_trip(f, &mut a);
        assert_eq!(back.config.temporal.unwrap().filter, filter);

        // The filter restarts at every fault; streaming and batch agree sample for sample.
        let mut samples = f.calibration.samples[..200].to_vec();
        samples[60].state.q_rad[1] = f64::NAN;
        for s in &mut samples[130..] {
            s.state.t_secs += 1.0;
        }
        let batch = evaluate_run(&back, &f.chain, &samples).unwrap();
        let mut det = StreamingDetector::new(back.clone(), f.chain.clone()).unwrap();
        for (s, want) in samples.iter().zip(&batch) {
            assert_eq!(&det.push(s).unwrap(), want);
        }
        // The filtered score differs from the instantaneous one.
        let inst = evaluate_run(&f.artifact, &f.chain, &samples).unwrap();
        assert!(
            batch
                .iter()
                .zip(&inst)
                .any(|(x, y)| x.score.is_some() && x.score != y.score)
        );
    }
    // A filter needs f̂: the standardised norm has none.
    let mut a = f.artifact.clone();
    a.config.aggregation = copre_detector::score::Aggregation::StandardizedNorm;
    assert!(
        a.set_temporal_filter(&f.chain, TemporalFilter::paper_slow(), &[&f.calibration])
            .is_err()
    );
}

#[test]
fn the_joint_space_scores_are_fitted_saved_checked_and_see_a_torque_the_tool_force_cannot() {
    use copre_detector::score::Aggregation;
    let f = fixture();
    let train: Vec<&RunData> = vec![&f.calibration];
    for aggregation in [Aggregation::WhitenedNorm, Aggregation::Combined] {
        let mut a = f.artifact.clone();
        a.set_aggregation(&f.chain, aggregation, &train).unwrap();
        assert!(a.config.calibration.is_none(), "γ was in another unit");
        let js = a.config.residual.joint_space.clone().unwrap();
        assert!(js.is_valid(f.chain.dof()));
        // On the runs it was fitted on, 1 % of the combined score's components exceed 1.
        let out = evaluate_run(&a, &f.chain, &f.calibration.samples).unwrap();
        let scores: Vec<f64> = out.iter().filter_map(|o| o.score).collect();
        assert!(scores.iter().all(|s| s.is_finite() && *s >= 0.0));
        if aggregation == Aggregation::Combined {
            let above = scores.iter().filter(|s| **s > 1.0).count() as f64;
            let frac = above / scores.len() as f64;
            assert!(frac > 0.005 && frac < 0.03, "{frac}");
            assert!(out.iter().any(|o| o.force_world_n.is_some()));
        }
        let (dir, back) = calibrated_round_trip(f, &mut a);

        // A torque on the first joint alone, as a push on the first link gives.
        let mut pushed = synthetic_run(4, 300);
        for s in &mut pushed[150..] {
            s.state.tau_nm[0] += 3.0;
        }
        let out = evaluate_run(&back, &f.chain, &pushed).unwrap();
        assert!(out[..150].iter().all(|o| o.decision != Decision::Contact));
        assert!(out[160..].iter().any(|o| o.decision == Decision::Contact));

        // A model without its covariance is refused when read, naming the field.
        let mut text = std::fs::read_to_string(dir.path().join("config.json")).unwrap();
        let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
        v["residual"].as_object_mut().unwrap().remove("joint_space");
        text = serde_json::to_string(&v).unwrap();
        std::fs::write(dir.path().join("config.json"), text).unwrap();
        let err = ModelArtifact::load(dir.path()).unwrap_err().to_string();
        assert!(err.contains("residual.joint_space"), "{err}");
    }
}

/// Bias tracking: fitted on contact-free runs, saved and checked; streams like the batch across
/// faults; carries its b from one recording of a session to the next and lowers the score of a
/// torque offset that appears after calibration (as a warm motor's reading does; the
/// predictor, which sees past torques, absorbs part of it itself); and does not learn a contact
/// as bias.
#[test]
fn bias_tracking_follows_a_drift_carries_it_through_a_session_and_freezes_on_contact() {
    let f = fixture();
    let mut a = f.artifact.clone();
    a.set_bias_tracking(&f.chain, Some(2.0), &[&f.calibration])
        .unwrap();
    assert!(a.config.calibration.is_none(), "γ is dropped");
    let tracking = a.config.bias_tracking.unwrap();
    assert!(tracking.freeze_score > 0.0 && tracking.freeze_score.is_finite());
    let (dir, back) = calibrated_round_trip(f, &mut a);

    // Streaming equals the batch, across a fault and a gap.
    let mut samples = f.calibration.samples[..250].to_vec();
    samples[60].state.tau_nm[2] = f64::NAN;
    for s in &mut samples[130..] {
        s.state.t_secs += 1.0;
    }
    let batch = evaluate_run(&back, &f.chain, &samples).unwrap();
    let mut det = StreamingDetector::new(back.clone(), f.chain.clone()).unwrap();
    for (s, want) in samples.iter().zip(&batch) {
        assert_eq!(&det.push(s).unwrap(), want);
    }

    // Without tracking a session is its recordings one at a time.
    let run = &f.calibration.samples;
    let plain = copre_detector::evaluate_session(&f.artifact, &f.chain, &[run, run]).unwrap();
    assert_eq!(plain[1], evaluate_run(&f.artifact, &f.chain, run).unwrap());

    // A drift after calibration: the readings gain the torque of a steady 0.15 N at the tool
    // (Jᵀf), in every recording of the session: a bias below the freeze level.
    let drifted: Vec<Sample> = run
        .iter()
        .map(|s| {
            let mut s = s.clone();
            let j = f.chain.jacobian_translational(&s.state.q_rad);
            for (k, t) in s.state.tau_nm.iter_mut().enumerate() {
                *t += 0.15 * (j[(0, k)] + j[(2, k)]) / 2f64.sqrt();
            }
            s
        })
        .collect();
    let mean_score = |outs: &[copre_detector::DetectorOutput]| {
        let v: Vec<f64> = outs[outs.len() / 2..]
            .iter()
            .filter_map(|o| o.score)
            .collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let fixed =
        copre_detector::evaluate_session(&f.artifact, &f.chain, &[&drifted, &drifted]).unwrap();
    let tracked = copre_detector::evaluate_session(&back, &f.chain, &[&drifted, &drifted]).unwrap();
    let clean = mean_score(&evaluate_run(&f.artifact, &f.chain, run).unwrap());
    let (fixed2, tracked2) = (mean_score(&fixed[1]), mean_score(&tracked[1]));
    assert!(fixed2 > clean, "the drift should show: {fixed2} vs {clean}");
    assert!(
        tracked2 < fixed2,
        "tracking should lower it: {tracked2} (fixed {fixed2}, clean {clean})"
    );
    // The second recording starts from the first one's tracked b, not from the trained one.
    let fresh = evaluate_run(&back, &f.chain, &drifted).unwrap();
    assert_eq!(tracked[0], fresh);
    let first = |outs: &[copre_detector::DetectorOutput]| outs.iter().find_map(|o| o.score);
    assert_ne!(first(&tracked[1]), first(&fresh));

    // A contact: a large residual on joint 2 for 2 s is not learnt as bias: its score does
    // not fade towards its end more than with b fixed (absorbing it would).
    let mut pushed = run.clone();
    for s in &mut pushed[120..220] {
        s.state.tau_nm[1] += 2.0;
    }
    let out = evaluate_run(&back, &f.chain, &pushed).unwrap();
    assert!(
        out[120..220]
            .iter()
            .any(|o| o.decision == Decision::Contact)
    );
    let fixed_out = evaluate_run(&f.artifact, &f.chain, &pushed).unwrap();
    let late_over_early = |o: &[copre_detector::DetectorOutput]| {
        let m = |r: std::ops::Range<usize>| {
            let v: Vec<f64> = o[r].iter().filter_map(|x| x.score).collect();
            v.iter().sum::<f64>() / v.len() as f64
        };
        m(200..220) / m(125..145)
    };
    let (tracked_ratio, fixed_ratio) = (late_over_early(&out), late_over_early(&fixed_out));
    assert!(
        tracked_ratio >= 0.95 * fixed_ratio,
        "tracked {tracked_ratio}, fixed {fixed_ratio}"
    );

    // A bad setting is refused at load, naming the field.
    let mut bad = back.config.clone();
    bad.bias_tracking.as_mut().unwrap().time_constant_secs = -1.0;
    std::fs::write(
        dir.path().join(CONFIG_FILE),
        serde_json::to_string_pretty(&bad).unwrap(),
    )
    .unwrap();
    let err = ModelArtifact::load(dir.path()).unwrap_err().to_string();
    assert!(err.contains("bias_tracking.time_constant_secs"), "{err}");
}
