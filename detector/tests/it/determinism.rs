//! Same seed → the same weights bit for bit after training, whatever the thread count; another
//! seed → other weights.

use copre_detector::nn::{AdamW, CopreTransformer, Grads, group_mean_weights};

use crate::learning::small_config;
use crate::synthetic::{JOINTS, simulate, stats, windows};

fn bits(model: &CopreTransformer) -> Vec<u32> {
    model
        .params()
        .as_slice()
        .iter()
        .map(|v| v.to_bits())
        .collect()
}

/// Five AdamW steps on a 100-window batch (several shards, one partial).
fn trained(seed: u64, threads: usize) -> CopreTransformer {
    let cfg = small_config();
    let dims = cfg.dims();
    let run = simulate(120, 3);
    let (batch, targets) = windows(
        &run,
        dims,
        &stats(&run.states, dims.state_dim),
        &stats(&run.commands, dims.command_dim),
    );
    assert!(batch.b > 100);
    let mut model = CopreTransformer::new(&cfg, seed).unwrap();
    model.set_threads(threads);
    let weights = group_mean_weights(&[(JOINTS, 0.1), (JOINTS, 0.1), (JOINTS, 1.0)]);
    let mut grads = Grads::new(model.params());
    let mut opt = AdamW::new(5e-4, 1e-4);
    for _ in 0..5 {
        model
            .loss_and_grad(&batch, &targets, &weights, &mut grads)
            .unwrap();
        opt.step(model.params_mut(), &grads).unwrap();
    }
    model
}

#[test]
fn the_same_seed_reproduces_the_weights_bit_for_bit_on_any_thread_count() {
    let reference = bits(&trained(7, 1));
    assert_eq!(bits(&trained(7, 1)), reference);
    assert_eq!(bits(&trained(7, 2)), reference);
    assert_eq!(bits(&trained(7, 3)), reference);
}

#[test]
fn another_seed_gives_other_weights() {
    let a = bits(&trained(7, 2));
    let b = bits(&trained(17, 2));
    let differing = a.iter().zip(&b).filter(|(x, y)| x != y).count();
    // Everything random differs; only the zero- or one-initialised tensors can coincide.
    assert!(differing > a.len() / 2, "{differing} of {} differ", a.len());
}

#[test]
fn initialisation_depends_only_on_the_seed() {
    let cfg = small_config();
    let a = CopreTransformer::new(&cfg, 27).unwrap();
    let b = CopreTransformer::new(&cfg, 27).unwrap();
    assert_eq!(bits(&a), bits(&b));
    // PyTorch's initial values: zero position and step embeddings, unit layer-norm gains.
    assert!(a.params().get("enc_pos").unwrap().iter().all(|&v| v == 0.0));
    let gain = a.params().get("tf.encoder.norm.weight").unwrap();
    assert!(gain.iter().all(|&v| v == 1.0));
    // Xavier-uniform bound of the packed in-projection: √(6 / (D + 3D)).
    let w = a
        .params()
        .get("tf.encoder.layers.0.self_attn.in_proj_weight")
        .unwrap();
    let bound = (6.0f32 / (4.0 * 32.0)).sqrt();
    assert!(w.iter().all(|v| v.abs() <= bound));
    assert!(w.iter().any(|v| v.abs() > 0.9 * bound));
}
