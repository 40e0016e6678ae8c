//! The predictor learns a known dynamic system (see `synthetic`).

use copre_detector::nn::{
    AdamW, CopreTransformer, Decoding, Grads, Mlp, MlpConfig, TransformerConfig, WindowModel,
    group_mean_weights,
};

use crate::synthetic::{JOINTS, gather, simulate, stats, windows_with_queries};

pub fn small_config() -> TransformerConfig {
    TransformerConfig {
        d_model: 32,
        heads: 4,
        encoder_layers: 1,
        decoder_layers: 1,
        ff: 64,
        history_steps: 8,
        horizon_steps: 3,
        state_dim: 3 * JOINTS,
        command_dim: 2 * JOINTS,
        layer_norm_eps: 1e-5,
        state_exclusion: true,
        decoding: Decoding::Direct,
    }
}

/// Validation losses of a training run.
pub struct Outcome {
    /// Before training.
    pub initial: f32,
    /// After training.
    pub trained: f32,
    /// Of predicting "no change" (every step equals the anchor state).
    pub no_change: f32,
}

/// Trains `model` for `steps` AdamW steps on batches of 64 windows from 12 simulated runs, drawn
/// in a fixed order, and validates on a 13th run.
pub fn train_and_validate(model: &mut dyn WindowModel, steps: usize, lr: f32) -> Outcome {
    let dims = model.dims();
    let queries = model.takes_query_states();
    let train: Vec<_> = (0..12).map(|r| simulate(300, r)).collect();
    let valid = simulate(600, 12);
    let all_states: Vec<f32> = train.iter().flat_map(|t| t.states.clone()).collect();
    let all_commands: Vec<f32> = train.iter().flat_map(|t| t.commands.clone()).collect();
    let (xs_stats, us_stats) = (
        stats(&all_states, dims.state_dim),
        stats(&all_commands, dims.command_dim),
    );
    let mut batch = copre_detector::nn::WindowBatch::default();
    let mut targets = Vec::new();
    for t in &train {
        let (b, y) = windows_with_queries(t, dims, &xs_stats, &us_stats, queries);
        batch.xs.extend(b.xs);
        batch.us.extend(b.us);
        batch.uf.extend(b.uf);
        batch.xq.extend(b.xq);
        batch.b += b.b;
        targets.extend(y);
    }
    let (vb, vy) = windows_with_queries(&valid, dims, &xs_stats, &us_stats, queries);
    let weights = group_mean_weights(&[(JOINTS, 0.1), (JOINTS, 0.1), (JOINTS, 1.0)]);
    let initial = model.loss(&vb, &vy, &weights).unwrap();
    let mut grads = Grads::new(model.params());
    let mut opt = AdamW::new(lr, 1e-4);
    // A fixed pseudo-random visiting order (a multiplicative stride coprime to the count).
    let n = batch.b;
    for step in 0..steps {
        let picks: Vec<usize> = (0..64).map(|k| ((step * 64 + k) * 7919) % n).collect();
        let (b, y) = gather(&batch, &targets, dims, &picks);
        model.loss_and_grad(&b, &y, &weights, &mut grads).unwrap();
        opt.step(model.params_mut(), &grads).unwrap();
    }
    let trained = model.loss(&vb, &vy, &weights).unwrap();
    // "No change": every predicted step equals the anchor state.
    let (l, h, sx) = (dims.history_steps, dims.horizon_steps, dims.state_dim);
    let mut hold = Vec::with_capacity(vy.len());
    for w in 0..vb.b {
        let anchor = &vb.xs[(w * l + l - 1) * sx..(w * l + l) * sx];
        for _ in 0..h {
            hold.extend_from_slice(anchor);
        }
    }
    let no_change: f32 = hold
        .chunks_exact(sx)
        .zip(vy.chunks_exact(sx))
        .map(|(p, y)| {
            p.iter()
                .zip(y)
                .zip(&weights)
                .map(|((a, b), w)| w * (a - b) * (a - b))
                .sum::<f32>()
        })
        .sum::<f32>()
        / (vb.b * h) as f32;
    Outcome {
        initial,
        trained,
        no_change,
    }
}

/// Bound: after 1000 steps (lr 2e-3) the validation loss is below 8 % of the "no change"
/// predictor's (measured 2.8 %); before training it is above it (measured 86×).
#[test]
fn the_transformer_learns_a_damped_pd_system() {
    let mut model = CopreTransformer::new(&small_config(), 7).unwrap();
    let o = train_and_validate(&mut model, 1000, 2e-3);
    assert!(
        o.initial > o.no_change,
        "untrained {} vs no-change {}",
        o.initial,
        o.no_change
    );
    assert!(
        o.trained < 0.08 * o.no_change,
        "validation loss {} vs no-change {}",
        o.trained,
        o.no_change
    );
}

/// The MLP ablation learns the same system: below 10 % of "no change" after 400 steps
/// (measured 3.5 %; 3.3× before training).
#[test]
fn the_mlp_learns_a_damped_pd_system() {
    let cfg = MlpConfig {
        hidden: 64,
        history_steps: 8,
        ..MlpConfig::paper(JOINTS)
    };
    let mut model = Mlp::new(&cfg, 7).unwrap();
    let o = train_and_validate(&mut model, 400, 2e-3);
    assert!(
        o.initial > o.no_change,
        "untrained {} vs no-change {}",
        o.initial,
        o.no_change
    );
    assert!(
        o.trained < 0.1 * o.no_change,
        "validation loss {} vs no-change {}",
        o.trained,
        o.no_change
    );
}

fn variant(exclusion: bool, decoding: Decoding) -> TransformerConfig {
    TransformerConfig {
        state_exclusion: exclusion,
        decoding,
        ..small_config()
    }
}

/// Exclusion off (decoder query h takes the measured state at anchor + h − 1) learns the same
/// system: below 8 % of "no change" after 1000 steps (measured 2.3 %; the paper's variant 2.8 %).
#[test]
fn the_transformer_learns_a_damped_pd_system_with_exclusion_off() {
    let mut model = CopreTransformer::new(&variant(false, Decoding::Direct), 7).unwrap();
    let o = train_and_validate(&mut model, 1000, 2e-3);
    assert!(
        o.initial > o.no_change,
        "untrained {} vs no-change {}",
        o.initial,
        o.no_change
    );
    assert!(
        o.trained < 0.08 * o.no_change,
        "validation loss {} vs no-change {}",
        o.trained,
        o.no_change
    );
}

/// The autoregressive rollout, trained through the rollout, learns the system too: below 30 %
/// of "no change" after 1000 steps (measured 16 %; it starts far worse, 390×, as its untrained
/// errors compound over the fed-back steps).
#[test]
fn the_autoregressive_transformer_learns_a_damped_pd_system() {
    let mut model = CopreTransformer::new(&variant(true, Decoding::Autoregressive), 7).unwrap();
    let o = train_and_validate(&mut model, 1000, 2e-3);
    assert!(
        o.initial > o.no_change,
        "untrained {} vs no-change {}",
        o.initial,
        o.no_change
    );
    assert!(
        o.trained < 0.3 * o.no_change,
        "validation loss {} vs no-change {}",
        o.trained,
        o.no_change
    );
}

/// The horizon sweep of the ablations trains at every H = 1..5 with either exclusion setting:
/// after 200 steps each is below half the "no change" loss (measured 4–37 %); at H = 1 both
/// settings are the same model (the paper: "at H = 1, both variants use identical inputs"),
/// bit for bit; from H = 2 on, seeing the measured states inside the interval gives a lower
/// loss (measured 0.37–0.56× of exclusion on's).
#[test]
fn every_horizon_from_1_to_5_trains_with_and_without_exclusion() {
    for h in 1..=5 {
        let mut trained = Vec::new();
        for exclusion in [true, false] {
            let cfg = TransformerConfig {
                horizon_steps: h,
                ..variant(exclusion, Decoding::Direct)
            };
            let mut model = CopreTransformer::new(&cfg, 7).unwrap();
            let o = train_and_validate(&mut model, 200, 2e-3);
            assert!(
                o.trained < 0.5 * o.no_change,
                "H {h} exclusion {exclusion}: validation loss {} vs no-change {}",
                o.trained,
                o.no_change
            );
            trained.push(o.trained);
        }
        if h == 1 {
            assert_eq!(trained[0], trained[1]);
        } else {
            assert!(
                trained[1] < trained[0],
                "H {h}: off {} vs on {}",
                trained[1],
                trained[0]
            );
        }
    }
}
