//! The engine against PyTorch: the reference model of `shared/bench/torch_reference.py` at small
//! sizes, every parameter set by the same formula on both sides, must give the same prediction,
//! loss and gradients. The constants below were printed by `torch_golden.py` (next to this file)
//! with torch 2.15.0 on CPU (shortest decimals that read back as the same f32); the parameter
//! list doubles as a check that our tensor names and shapes are PyTorch's `state_dict` keys.

use copre_detector::nn::{
    CopreTransformer, Decoding, Grads, TransformerConfig, WindowBatch, group_mean_weights,
};

#[rustfmt::skip]
const PRED: [f32; 12] = [-1.5131484, -0.0964483, -0.49173856, -1.4165397, -0.18517357, -0.41381472, -1.4913011, -0.12591726, -0.71147895, -1.3921998, -0.21379757, -0.63770944];
const LOSS: f32 = 1.3089623;

#[rustfmt::skip]
const GRADS: &[(&str, [f32; 6])] = &[
    ("enc_in.weight", [4.568398e-05, 8.785963e-05, 0.00010852416, 0.00020417507, 0.00021301275, -0.00027316157]),
    ("enc_pos", [0.0004212416, 0.00017313048, -0.00026953252, -0.000378548, -0.00035333124, -1.2239161e-05]),
    ("dec_step", [0.005092096, -0.004034168, 0.00023724756, -0.029788386, -0.011771787, -0.011026862]),
    ("tf.encoder.layers.0.self_attn.in_proj_weight", [-1.5927846e-05, -6.87932e-07, 1.1051045e-05, -6.734748e-06, -4.56591e-06, 1.5753774e-05]),
    ("tf.encoder.layers.1.linear1.bias", [0.00061351864, 0.00074511324, -5.372727e-05, -0.00031769444, -0.0006928704, 0.0]),
    ("tf.encoder.norm.weight", [0.0019688993, -0.008172974, 0.0071848975, -0.008695731, 0.002230546, -0.0054385783]),
    ("tf.decoder.layers.0.self_attn.in_proj_bias", [0.00017543111, -0.00016684947, 0.00015278033, -0.0001336874, -0.00039412573, 0.0002985716]),
    ("tf.decoder.layers.1.multihead_attn.in_proj_weight", [-2.268737e-05, 6.067049e-06, -3.401857e-05, 2.340936e-05, -1.565574e-05, 1.7453673e-05]),
    ("tf.decoder.layers.1.norm3.bias", [-0.045409285, -0.25380102, -0.048039705, -0.27950132, -0.048367366, 0.038332596]),
    ("out.weight", [0.9230621, -0.33263823, 1.9305154, -1.2653723, -0.28693473, -1.2475768]),
];

#[rustfmt::skip]
const NAMES: &[(&str, &[usize])] = &[
    ("enc_pos", &[4, 8]),
    ("dec_step", &[2, 8]),
    ("enc_in.weight", &[8, 5]),
    ("enc_in.bias", &[8]),
    ("dec_in.weight", &[8, 5]),
    ("dec_in.bias", &[8]),
    ("tf.encoder.layers.0.self_attn.in_proj_weight", &[24, 8]),
    ("tf.encoder.layers.0.self_attn.in_proj_bias", &[24]),
    ("tf.encoder.layers.0.self_attn.out_proj.weight", &[8, 8]),
    ("tf.encoder.layers.0.self_attn.out_proj.bias", &[8]),
    ("tf.encoder.layers.0.linear1.weight", &[12, 8]),
    ("tf.encoder.layers.0.linear1.bias", &[12]),
    ("tf.encoder.layers.0.linear2.weight", &[8, 12]),
    ("tf.encoder.layers.0.linear2.bias", &[8]),
    ("tf.encoder.layers.0.norm1.weight", &[8]),
    ("tf.encoder.layers.0.norm1.bias", &[8]),
    ("tf.encoder.layers.0.norm2.weight", &[8]),
    ("tf.encoder.layers.0.norm2.bias", &[8]),
    ("tf.encoder.layers.1.self_attn.in_proj_weight", &[24, 8]),
    ("tf.encoder.layers.1.self_attn.in_proj_bias", &[24]),
    ("tf.encoder.layers.1.self_attn.out_proj.weight", &[8, 8]),
    ("tf.encoder.layers.1.self_attn.out_proj.bias", &[8]),
    ("tf.encoder.layers.1.linear1.weight", &[12, 8]),
    ("tf.encoder.layers.1.linear1.bias", &[12]),
    ("tf.encoder.layers.1.linear2.weight", &[8, 12]),
    ("tf.encoder.layers.1.linear2.bias", &[8]),
    ("tf.encoder.layers.1.norm1.weight", &[8]),
    ("tf.encoder.layers.1.norm1.bias", &[8]),
    ("tf.encoder.layers.1.norm2.weight", &[8]),
    ("tf.encoder.layers.1.norm2.bias", &[8]),
    ("tf.encoder.norm.weight", &[8]),
    ("tf.encoder.norm.bias", &[8]),
    ("tf.decoder.layers.0.self_attn.in_proj_weight", &[24, 8]),
    ("tf.decoder.layers.0.self_attn.in_proj_bias", &[24]),
    ("tf.decoder.layers.0.self_attn.out_proj.weight", &[8, 8]),
    ("tf.decoder.layers.0.self_attn.out_proj.bias", &[8]),
    ("tf.decoder.layers.0.multihead_attn.in_proj_weight", &[24, 8]),
    ("tf.decoder.layers.0.multihead_attn.in_proj_bias", &[24]),
    ("tf.decoder.layers.0.multihead_attn.out_proj.weight", &[8, 8]),
    ("tf.decoder.layers.0.multihead_attn.out_proj.bias", &[8]),
    ("tf.decoder.layers.0.linear1.weight", &[12, 8]),
    ("tf.decoder.layers.0.linear1.bias", &[12]),
    ("tf.decoder.layers.0.linear2.weight", &[8, 12]),
    ("tf.decoder.layers.0.linear2.bias", &[8]),
    ("tf.decoder.layers.0.norm1.weight", &[8]),
    ("tf.decoder.layers.0.norm1.bias", &[8]),
    ("tf.decoder.layers.0.norm2.weight", &[8]),
    ("tf.decoder.layers.0.norm2.bias", &[8]),
    ("tf.decoder.layers.0.norm3.weight", &[8]),
    ("tf.decoder.layers.0.norm3.bias", &[8]),
    ("tf.decoder.layers.1.self_attn.in_proj_weight", &[24, 8]),
    ("tf.decoder.layers.1.self_attn.in_proj_bias", &[24]),
    ("tf.decoder.layers.1.self_attn.out_proj.weight", &[8, 8]),
    ("tf.decoder.layers.1.self_attn.out_proj.bias", &[8]),
    ("tf.decoder.layers.1.multihead_attn.in_proj_weight", &[24, 8]),
    ("tf.decoder.layers.1.multihead_attn.in_proj_bias", &[24]),
    ("tf.decoder.layers.1.multihead_attn.out_proj.weight", &[8, 8]),
    ("tf.decoder.layers.1.multihead_attn.out_proj.bias", &[8]),
    ("tf.decoder.layers.1.linear1.weight", &[12, 8]),
    ("tf.decoder.layers.1.linear1.bias", &[12]),
    ("tf.decoder.layers.1.linear2.weight", &[8, 12]),
    ("tf.decoder.layers.1.linear2.bias", &[8]),
    ("tf.decoder.layers.1.norm1.weight", &[8]),
    ("tf.decoder.layers.1.norm1.bias", &[8]),
    ("tf.decoder.layers.1.norm2.weight", &[8]),
    ("tf.decoder.layers.1.norm2.bias", &[8]),
    ("tf.decoder.layers.1.norm3.weight", &[8]),
    ("tf.decoder.layers.1.norm3.bias", &[8]),
    ("tf.decoder.norm.weight", &[8]),
    ("tf.decoder.norm.bias", &[8]),
    ("out.weight", &[3, 8]),
    ("out.bias", &[3]),
];

fn config() -> TransformerConfig {
    TransformerConfig {
        d_model: 8,
        heads: 2,
        encoder_layers: 2,
        decoder_layers: 2,
        ff: 12,
        history_steps: 4,
        horizon_steps: 2,
        state_dim: 3,
        command_dim: 2,
        layer_norm_eps: 1e-5,
        state_exclusion: true,
        decoding: Decoding::Direct,
    }
}

/// `value` of torch_golden.py.
fn value(name: &str, i: usize) -> f32 {
    let salt: u32 = name.bytes().map(u32::from).sum();
    let v = (0.37 * i as f64 + 0.11 * f64::from(salt)).sin();
    if name.contains("norm") && name.ends_with(".weight") {
        (1.0 + 0.2 * v) as f32
    } else {
        (0.4 * v) as f32
    }
}

/// `filled` of torch_golden.py.
fn filled(n: usize, a: f64, b: f64) -> Vec<f32> {
    (0..n).map(|i| (a * i as f64 + b).sin() as f32).collect()
}

fn model() -> CopreTransformer {
    let mut model = CopreTransformer::new(&config(), 0).unwrap();
    let names: Vec<String> = model
        .params()
        .specs()
        .iter()
        .map(|s| s.name().to_owned())
        .collect();
    for name in names {
        for (i, v) in model
            .params_mut()
            .get_mut(&name)
            .unwrap()
            .iter_mut()
            .enumerate()
        {
            *v = value(&name, i);
        }
    }
    model
}

/// Within 2e-5 relative (measured: predictions 8e-7, the loss exactly).
fn close(got: f32, want: f32, scale: f32) -> bool {
    (got - want).abs() <= 2e-5 * want.abs().max(scale)
}

#[test]
fn tensor_names_and_shapes_are_pytorchs() {
    let model = model();
    let ours: Vec<(&str, &[usize])> = model
        .params()
        .specs()
        .iter()
        .map(|s| (s.name(), s.shape()))
        .collect();
    assert_eq!(ours, NAMES);
}

#[test]
fn prediction_loss_and_gradients_match_pytorch() {
    let model = model();
    let (b, l, h) = (2, 4, 2);
    let batch = WindowBatch {
        b,
        xs: filled(b * l * 3, 0.5, 0.1),
        us: filled(b * l * 2, 0.3, 0.7),
        uf: filled(b * h * 2, 0.9, 0.2),
        xq: Vec::new(),
    };
    let target: Vec<f32> = filled(b * h * 3, 0.21, 1.3)
        .iter()
        .map(|v| 0.5 * v)
        .collect();
    let pred = model.forward(&batch).unwrap();
    for (i, (&got, &want)) in pred.iter().zip(&PRED).enumerate() {
        assert!(
            close(got, want, 1.0),
            "prediction {i}: {got} vs PyTorch {want}"
        );
    }
    let weights = group_mean_weights(&[(3, 1.0)]);
    let mut grads = Grads::new(model.params());
    let loss = model
        .loss_and_grad(&batch, &target, &weights, &mut grads)
        .unwrap();
    assert!(close(loss, LOSS, 1.0), "loss {loss} vs PyTorch {LOSS}");
    for (name, want) in GRADS {
        let got = &grads.get(name).unwrap()[..6];
        let scale = want.iter().fold(0.0f32, |m, v| m.max(v.abs()));
        for (i, (&g, &w)) in got.iter().zip(want).enumerate() {
            // Relative to the tensor's largest checked entry (measured: at most 5e-6).
            assert!(
                (g - w).abs() <= 1e-4 * scale,
                "d/d {name}[{i}]: {g:e} vs PyTorch {w:e}"
            );
        }
    }
}
