//! Weights to and from safetensors: bit-for-bit round trips and refusals that name the tensor.

use copre_detector::Error;
use copre_detector::nn::{CopreTransformer, Mlp, MlpConfig, TransformerConfig, WindowBatch};

use crate::learning::small_config;

fn batch(cfg: &TransformerConfig) -> WindowBatch {
    let dims = cfg.dims();
    let b = 3;
    let wave = |n: usize, a: f32| (0..n).map(|i| (a * i as f32).sin()).collect::<Vec<_>>();
    WindowBatch {
        b,
        xs: wave(b * dims.xs_len(), 0.3),
        us: wave(b * dims.us_len(), 0.7),
        uf: wave(b * dims.uf_len(), 1.1),
        xq: Vec::new(),
    }
}

#[test]
fn a_saved_model_loads_back_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("model.safetensors");
    let cfg = small_config();
    let model = CopreTransformer::new(&cfg, 7).unwrap();
    model.save_safetensors(&path).unwrap();
    let back = CopreTransformer::load_safetensors(&path, &cfg).unwrap();
    let bits = |m: &CopreTransformer| -> Vec<u32> {
        m.params().as_slice().iter().map(|v| v.to_bits()).collect()
    };
    assert_eq!(bits(&back), bits(&model));
    let b = batch(&cfg);
    assert_eq!(back.forward(&b).unwrap(), model.forward(&b).unwrap());
    // No temporary file is left behind.
    let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(names.len(), 1);
}

#[test]
fn a_missing_tensor_is_refused_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("one_decoder_layer.safetensors");
    let mut fewer = small_config();
    fewer.decoder_layers = 0;
    CopreTransformer::new(&fewer, 7)
        .unwrap()
        .save_safetensors(&path)
        .unwrap();
    let err = CopreTransformer::load_safetensors(&path, &small_config()).unwrap_err();
    assert!(
        matches!(&err, Error::MissingTensor { name, .. }
            if name == "tf.decoder.layers.0.self_attn.in_proj_weight"),
        "{err}"
    );
    assert!(
        err.to_string()
            .contains("tf.decoder.layers.0.self_attn.in_proj_weight")
    );
    // The other way round the file holds tensors the model lacks.
    let path2 = dir.path().join("full.safetensors");
    CopreTransformer::new(&small_config(), 7)
        .unwrap()
        .save_safetensors(&path2)
        .unwrap();
    let err = CopreTransformer::load_safetensors(&path2, &fewer).unwrap_err();
    assert!(matches!(&err, Error::UnexpectedTensor { .. }), "{err}");
}

#[test]
fn a_misshaped_tensor_is_refused_naming_it_and_the_shapes() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("wider.safetensors");
    let mut wider = small_config();
    wider.ff = 80;
    CopreTransformer::new(&wider, 7)
        .unwrap()
        .save_safetensors(&path)
        .unwrap();
    let err = CopreTransformer::load_safetensors(&path, &small_config()).unwrap_err();
    assert!(
        matches!(&err, Error::MisshapedTensor { name, expected, got, .. }
            if name == "tf.encoder.layers.0.linear1.weight"
                && expected == &[64, 32] && got == &[80, 32]),
        "{err}"
    );
}

#[test]
fn a_missing_file_is_an_io_error_naming_the_path() {
    let err = CopreTransformer::load_safetensors(
        std::path::Path::new("/nonexistent/model.safetensors"),
        &small_config(),
    )
    .unwrap_err();
    assert!(matches!(&err, Error::Io { .. }), "{err}");
    assert!(err.to_string().contains("/nonexistent/model.safetensors"));
}

#[test]
fn the_mlp_round_trips_too() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("mlp.safetensors");
    let cfg = MlpConfig::paper(2);
    let model = Mlp::new(&cfg, 3).unwrap();
    model.save_safetensors(&path).unwrap();
    let back = Mlp::load_safetensors(&path, &cfg).unwrap();
    assert_eq!(back.params().as_slice(), model.params().as_slice());
}
