//! The single-window path agrees with the batch path; its batch form equals it bit for bit.

use copre_detector::nn::{CopreTransformer, TransformerConfig, WindowBatch};

fn batch(cfg: &TransformerConfig, b: usize) -> WindowBatch {
    let dims = cfg.dims();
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
fn predict_one_agrees_with_the_batch_forward_pass() {
    let cfg = TransformerConfig::paper(6);
    let model = CopreTransformer::new(&cfg, 7).unwrap();
    let b = batch(&cfg, 5);
    let all = model.forward(&b).unwrap();
    let dims = cfg.dims();
    let mut one = vec![0.0; dims.out_len()];
    for i in 0..b.b {
        let (xs, us, uf) = b.window(i, dims);
        model.predict_one(xs, us, uf, &mut one).unwrap();
        let want = &all[i * dims.out_len()..(i + 1) * dims.out_len()];
        for (g, w) in one.iter().zip(want) {
            assert!((g - w).abs() <= 1e-5 * w.abs().max(1.0), "{g} vs {w}");
        }
    }
}

#[test]
fn predict_windows_equals_predict_one_bit_for_bit_on_any_thread_count() {
    let cfg = TransformerConfig::paper(7);
    let mut model = CopreTransformer::new(&cfg, 17).unwrap();
    let b = batch(&cfg, 9);
    let dims = cfg.dims();
    let mut expected = Vec::new();
    let mut one = vec![0.0; dims.out_len()];
    for i in 0..b.b {
        let (xs, us, uf) = b.window(i, dims);
        model.predict_one(xs, us, uf, &mut one).unwrap();
        expected.extend_from_slice(&one);
    }
    for threads in [1, 2, 4] {
        model.set_threads(threads);
        assert_eq!(model.predict_windows(&b).unwrap(), expected);
    }
}

#[test]
fn the_single_window_path_sees_weight_updates() {
    let cfg = TransformerConfig::paper(6);
    let mut model = CopreTransformer::new(&cfg, 7).unwrap();
    let b = batch(&cfg, 1);
    let dims = cfg.dims();
    let mut before = vec![0.0; dims.out_len()];
    model.predict_one(&b.xs, &b.us, &b.uf, &mut before).unwrap();
    // Change a matrix (its transposed copy must be rebuilt) and compare with the batch path.
    for v in model.params_mut().get_mut("out.weight").unwrap() {
        *v *= 2.0;
    }
    let mut after = vec![0.0; dims.out_len()];
    model.predict_one(&b.xs, &b.us, &b.uf, &mut after).unwrap();
    assert_ne!(before, after);
    let want = model.forward(&b).unwrap();
    for (g, w) in after.iter().zip(&want) {
        assert!((g - w).abs() <= 1e-5 * w.abs().max(1.0), "{g} vs {w}");
    }
}
