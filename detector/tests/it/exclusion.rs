//! The ablation variant "state exclusion off" end to end: train → model folder → load →
//! streaming detector, on the synthetic recordings of `pipeline`.

use copre_detector::calibrate::CalibrationRule;
use copre_detector::dataset::RunData;
use copre_detector::{ModelArtifact, StreamingDetector, TrainConfig, evaluate_run, train};
use copre_robot::models;

use crate::pipeline::{synthetic_run, write_run};

/// Bound: the best validation loss (normalised units, the targets have unit variance) is below
/// 0.01 after 6 epochs (measured 0.0006; the paper's variant reaches 0.0012 on the same data).
/// The stored model keeps exclusion off, and streaming equals the batch evaluation sample for
/// sample, bit for bit.
#[test]
fn exclusion_off_trains_round_trips_and_streams_like_the_batch() {
    let dir = tempfile::tempdir().unwrap();
    let read = |name: &str, seed: u64, n: usize| {
        RunData::read(&write_run(dir.path(), name, &synthetic_run(seed, n)), None).unwrap()
    };
    let tr = vec![read("a.mcap", 1, 600), read("b.mcap", 2, 600)];
    let va = vec![read("v.mcap", 3, 300)];
    let cfg = TrainConfig {
        state_exclusion: false,
        max_epochs: 6,
        patience: 6,
        batch_size: 64,
        lr: 2e-3,
        d_model: 32,
        heads: 4,
        ff: 64,
        layers: 1,
        ..TrainConfig::default()
    };
    let outcome = train(&tr, &va, &cfg, &mut |_| {}).unwrap();
    let best = outcome.summary.best_val_loss;
    assert!(best < 0.01, "best validation loss {best}");
    assert!(!outcome.predictor.model().config().state_exclusion);

    let chain = models::arx_l5().unwrap();
    let mut artifact = ModelArtifact::from_training(outcome, &chain, "arx_l5", 0.02);
    let calibration = read("c.mcap", 4, 300);
    artifact
        .calibrate(
            &chain,
            &[("all".into(), vec![&calibration])],
            CalibrationRule::ZeroAlarm,
        )
        .unwrap();
    assert!(!artifact.config.window.state_exclusion);
    let model_dir = dir.path().join("model");
    artifact.save(&model_dir).unwrap();
    let back = ModelArtifact::load(&model_dir).unwrap();
    assert_eq!(back.config, artifact.config);
    assert!(
        !back
            .config
            .architecture
            .as_transformer()
            .unwrap()
            .state_exclusion
    );
    let (a, b) = (
        artifact.predictor.as_transformer().unwrap().model(),
        back.predictor.as_transformer().unwrap().model(),
    );
    assert_eq!(a.params().as_slice(), b.params().as_slice());

    let samples = synthetic_run(5, 200);
    let batch = evaluate_run(&back, &chain, &samples).unwrap();
    let mut det = StreamingDetector::new(back, chain.clone()).unwrap();
    for (i, (s, want)) in samples.iter().zip(&batch).enumerate() {
        assert_eq!(&det.push(s).unwrap(), want, "sample {i}");
    }
    assert!(batch[23..].iter().all(|o| o.score.is_some()));
}
