//! Tests of the networks on small sizes: shapes, the factored and fused layers against the
//! plain formulation (values and gradients), finite differences, model files.

use candle_core::{DType, Device, Tensor, Var};
use metahandles::nets::io::keep_handles;
use metahandles::nets::io::model_file::{self, ModelMetadata};
use metahandles::nets::model::discriminator::Discriminator;
use metahandles::nets::model::generator::{Generator, GeneratorConfig};
use metahandles::nets::model::layers::Mode;
use metahandles::nets::model::pair_block::PairBlock;
use metahandles::nets::{Model, ShapeInput};
use metahandles::Error;
use ndarray::Array2;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

const CPU: Device = Device::Cpu;

fn rand_tensor(rng: &mut ChaCha8Rng, shape: &[usize], lo: f32, hi: f32) -> Tensor {
    let n = shape.iter().product();
    let v: Vec<f32> = (0..n).map(|_| lo + (hi - lo) * rng.random::<f32>()).collect();
    Tensor::from_vec(v, shape, &CPU).unwrap()
}

/// Small inputs: points (B, N, 3), weights (B, N, K) with rows summing to 1, control points.
fn inputs(b: usize, n: usize, k: usize, seed: u64) -> (Tensor, Tensor, Tensor) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let p = rand_tensor(&mut rng, &[b, n, 3], -0.5, 0.5);
    let w = rand_tensor(&mut rng, &[b, n, k], 0.0, 1.0);
    let w = w.broadcast_div(&w.sum_keepdim(2).unwrap()).unwrap();
    let key = rand_tensor(&mut rng, &[b, k, 3], -0.5, 0.5);
    (p, w, key)
}

fn max_abs_diff(a: &Tensor, b: &Tensor) -> f32 {
    assert_eq!(a.dims(), b.dims());
    (a - b).unwrap().abs().unwrap().flatten_all().unwrap().max(0).unwrap().to_scalar::<f32>().unwrap()
}

fn max_abs(a: &Tensor) -> f32 {
    a.abs().unwrap().flatten_all().unwrap().max(0).unwrap().to_scalar::<f32>().unwrap()
}

fn small() -> GeneratorConfig {
    GeneratorConfig { control_points: 5, handles: 3 }
}

/// The authors' formulation: concatenate [D, w, c] into 68 channels per (k, n), conv21, BN,
/// ReLU, conv22, BN, max over n.
fn plain_pair(pb: &PairBlock, d: &Tensor, w: &Tensor, key: &Tensor, mode: Mode) -> Tensor {
    let (b, n, k) = w.dims3().unwrap();
    let dd = d.unsqueeze(1).unwrap().broadcast_as((b, k, n, 64)).unwrap();
    let ww = w.transpose(1, 2).unwrap().unsqueeze(3).unwrap();
    let kk = key.unsqueeze(2).unwrap().broadcast_as((b, k, n, 3)).unwrap();
    let x = Tensor::cat(&[&dd, &ww, &kk], 3).unwrap().reshape((b * k * n, 68)).unwrap();
    let h = pb.bn21.forward(&pb.conv21.forward(&x).unwrap(), mode).unwrap().relu().unwrap();
    let h = pb.bn22.forward(&pb.conv22.forward(&h).unwrap(), mode).unwrap();
    h.reshape((b, k, n, 64)).unwrap().max(2).unwrap()
}

/// A pair block with non-trivial BN parameters and running statistics.
fn pair_block(seed: u64) -> PairBlock {
    let mut store = metahandles::nets::model::param_store::ParamStore::new(seed, &CPU);
    let pb = PairBlock::new(&mut store).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed + 1);
    for bn in [&pb.bn21, &pb.bn22] {
        // one negative scale, to exercise the min branch of the fused max
        let mut g = rand_tensor(&mut rng, &[64], 0.5, 1.5).to_vec1::<f32>().unwrap();
        g[3] = -0.7;
        bn.weight.set(&Tensor::new(g.as_slice(), &CPU).unwrap()).unwrap();
        bn.bias.set(&rand_tensor(&mut rng, &[64], -0.3, 0.3)).unwrap();
        bn.running_mean.set(&rand_tensor(&mut rng, &[64], -0.2, 0.2)).unwrap();
        bn.running_var.set(&rand_tensor(&mut rng, &[64], 0.5, 2.0)).unwrap();
    }
    pb
}

/// A pair block's inputs: point weights and keys from `inputs(seeds.0)`, point features d (b, n,
/// 64) from a generator seeded with seeds.1, and that generator for what else the test draws.
fn pair_inputs(b: usize, n: usize, k: usize, seeds: (u64, u64)) -> (Tensor, Tensor, Tensor, ChaCha8Rng) {
    let (_, w, key) = inputs(b, n, k, seeds.0);
    let mut rng = ChaCha8Rng::seed_from_u64(seeds.1);
    let d = rand_tensor(&mut rng, &[b, n, 64], 0.0, 1.0);
    (w, key, d, rng)
}

#[test]
fn fused_pair_block_equals_the_plain_formulation() {
    let (b, n, k) = (2, 37, 4);
    let (w, key, d, _) = pair_inputs(b, n, k, (1, 2));
    for mode in [Mode::Eval, Mode::Train] {
        let (fused, plain) = (pair_block(7), pair_block(7));
        let a = fused.forward(&d, &w, &key, mode).unwrap();
        let e = plain_pair(&plain, &d, &w, &key, mode);
        assert_eq!(a.dims(), &[b, k, 64]);
        let err = max_abs_diff(&a, &e);
        assert!(err < 2e-5 * (1.0 + max_abs(&e)), "{mode:?}: {err}");
        // the running statistics move the same way
        for (x, y) in [(&fused.bn21, &plain.bn21), (&fused.bn22, &plain.bn22)] {
            assert!(max_abs_diff(x.running_mean.as_tensor(), y.running_mean.as_tensor()) < 1e-5);
            assert!(max_abs_diff(x.running_var.as_tensor(), y.running_var.as_tensor()) < 1e-4);
        }
    }
}

/// The fused block's gradients equal candle's autograd through the plain formulation, for the
/// inputs and every parameter, in both modes.
#[test]
fn fused_pair_block_gradients_equal_autograd_of_the_plain_formulation() {
    let (b, n, k) = (2, 29, 3);
    let (w, key, d0, mut rng) = pair_inputs(b, n, k, (3, 4));
    let r = rand_tensor(&mut rng, &[b, k, 64], -1.0, 1.0);
    for mode in [Mode::Train, Mode::Eval] {
        let grads = |fused: bool| {
            let pb = pair_block(11);
            let (d, kv) = (Var::from_tensor(&d0).unwrap(), Var::from_tensor(&key).unwrap());
            let out = if fused {
                pb.forward(d.as_tensor(), &w, kv.as_tensor(), mode).unwrap()
            } else {
                plain_pair(&pb, d.as_tensor(), &w, kv.as_tensor(), mode)
            };
            let g = (out * &r).unwrap().sum_all().unwrap().backward().unwrap();
            let mut all = vec![g.get(d.as_tensor()).unwrap().clone(), g.get(kv.as_tensor()).unwrap().clone()];
            for v in [
                &pb.conv21.weight,
                pb.conv21.bias.as_ref().unwrap(),
                &pb.conv22.weight,
                pb.conv22.bias.as_ref().unwrap(),
            ] {
                all.push(g.get(v.as_tensor()).unwrap().clone());
            }
            for bn in [&pb.bn21, &pb.bn22] {
                all.push(g.get(bn.weight.as_tensor()).unwrap().clone());
                all.push(g.get(bn.bias.as_tensor()).unwrap().clone());
            }
            all
        };
        let (a, e) = (grads(true), grads(false));
        for (i, (x, y)) in a.iter().zip(&e).enumerate() {
            let err = max_abs_diff(x, y);
            assert!(err < 1e-4 * (1.0 + max_abs(y)), "{mode:?} gradient {i}: {err} (scale {})", max_abs(y));
        }
    }
}

/// Central differences on the fused block in training mode (batch statistics included).
#[test]
fn fused_pair_block_gradient_matches_finite_differences() {
    let (b, n, k) = (2, 11, 3);
    let (_, w, key) = inputs(b, n, k, 5);
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let d0 = rand_tensor(&mut rng, &[b * n * 64], 0.0, 1.0).to_vec1::<f32>().unwrap();
    let r = rand_tensor(&mut rng, &[b, k, 64], -1.0, 1.0);
    let loss = |d: &[f32]| -> f64 {
        let pb = pair_block(13);
        let t = Tensor::from_vec(d.to_vec(), (b, n, 64), &CPU).unwrap();
        let out = pb.forward(&t, &w, &key, Mode::Train).unwrap();
        let prod = (out * &r).unwrap().to_dtype(DType::F64).unwrap();
        prod.sum_all().unwrap().to_scalar::<f64>().unwrap()
    };
    let pb = pair_block(13);
    let dv = Var::from_vec(d0.clone(), (b, n, 64), &CPU).unwrap();
    let out = pb.forward(dv.as_tensor(), &w, &key, Mode::Train).unwrap();
    let g = (out * &r).unwrap().sum_all().unwrap().backward().unwrap();
    let analytic = g.get(dv.as_tensor()).unwrap().flatten_all().unwrap().to_vec1::<f32>().unwrap();
    // small enough that no max over the points switches rows, large enough for f32 outputs
    let eps = 2e-3f32;
    let mut worst = 0.0f64;
    for i in (0..d0.len()).step_by(97) {
        let (mut plus, mut minus) = (d0.clone(), d0.clone());
        plus[i] += eps;
        minus[i] -= eps;
        let fd = (loss(&plus) - loss(&minus)) / (2.0 * eps as f64);
        worst = worst.max((fd - analytic[i] as f64).abs() / (1.0 + fd.abs()));
    }
    assert!(worst < 2e-2, "worst relative error {worst}");
}

#[test]
fn conv11_factored_over_the_point_feature_equals_the_concatenation() {
    let g = Generator::new(small(), 3, &CPU).unwrap();
    let (p, _, _) = inputs(2, 17, 5, 8);
    for mode in [Mode::Eval, Mode::Train] {
        let feats = g.encoder.forward(&p, &g.meta.last_layer_columns().unwrap(), mode).unwrap();
        let d = g.meta.point_features(&feats, mode).unwrap();
        let (b, n) = (2, 17);
        let tiled =
            feats.global.unsqueeze(1).unwrap().broadcast_as((b, n, 1024)).unwrap().reshape((b * n, 1024)).unwrap();
        // out5 itself, which the encoder only hands on projected
        let out5 = g.encoder.units[4].forward(&feats.layers[4], mode).unwrap();
        let mut parts = vec![feats.layers[0].clone(), tiled];
        parts.extend(feats.layers[1..].iter().cloned());
        parts.push(out5);
        let x = Tensor::cat(&parts, 1).unwrap();
        assert_eq!(x.dims(), &[b * n, 2883]);
        let e = g.meta.point_mlp.forward(&x, mode).unwrap().reshape((b, n, 64)).unwrap();
        assert!(max_abs_diff(&d, &e) < 1e-4 * (1.0 + max_abs(&e)));
    }
}

#[test]
fn every_layer_has_the_authors_shape() {
    let g = Generator::new(small(), 1, &CPU).unwrap();
    let shape = |name: &str| g.store.get(name).unwrap().var.dims().to_vec();
    assert_eq!(shape("pointnet.conv1.weight"), [64, 3]);
    assert_eq!(shape("pointnet.conv5.weight"), [1024, 512]);
    assert_eq!(shape("conv11.weight"), [128, 2883]);
    assert_eq!(shape("conv21.weight"), [64, 68]);
    assert_eq!(shape("conv31.weight"), [256, 67]);
    assert_eq!(shape("conv33.weight"), [9, 512]);
    assert_eq!(shape("conv41.weight"), [256, 2115]);
    assert_eq!(shape("conv51.weight"), [256, 134]);
    assert_eq!(shape("conv61.weight"), [64, 130]);
    assert_eq!(shape("conv71.weight"), [32, 70]);
    assert_eq!(shape("conv73.weight"), [2, 16]);
    assert!(g.store.get("conv33.bias").is_some() && g.store.get("bn33.weight").is_none());
    let (b, n, k, m) = (2, 33, 5, 3);
    let (p, w, key) = inputs(b, n, k, 2);
    let (t, _, _) = inputs(b, 21, k, 9);
    for mode in [Mode::Train, Mode::Eval] {
        let feats = g.encoder.forward(&p, &g.meta.last_layer_columns().unwrap(), mode).unwrap();
        let widths: Vec<usize> = feats.layers.iter().map(|l| l.dim(1).unwrap()).collect();
        assert_eq!(widths, [3, 64, 128, 128, 512]);
        assert_eq!(feats.last_projected.dims(), &[b * n, 128]);
        assert_eq!(feats.global.dims(), &[b, 1024]);
        assert_eq!(g.encoder.global(&p, mode).unwrap().dims(), &[b, 1024]);
        let out = g.forward(&p, &t, &key, &w, mode).unwrap();
        assert_eq!(out.meta.features.dims(), &[b, k, 64]);
        assert_eq!(out.meta.handles.dims(), &[b, m, k, 3]);
        assert_eq!(out.meta.ranges.dims(), &[b, m, 2]);
        assert_eq!(out.coefficients.dims(), &[b, m]);
        assert_eq!(out.deformed_controls.dims(), &[b, k, 3]);
        assert_eq!(out.deformed_points.dims(), &[b, n, 3]);
        // unit handles; coefficients between L and R
        let norms =
            out.meta.handles.sqr().unwrap().sum((2, 3)).unwrap().flatten_all().unwrap().to_vec1::<f32>().unwrap();
        assert!(norms.iter().all(|x| (x - 1.0).abs() < 1e-5), "{norms:?}");
        let r = out.meta.ranges.to_vec3::<f32>().unwrap();
        let a = out.coefficients.to_vec2::<f32>().unwrap();
        for bb in 0..b {
            for j in 0..m {
                let (lo, hi) = (r[bb][j][0].min(r[bb][j][1]), r[bb][j][0].max(r[bb][j][1]));
                assert!(a[bb][j] >= lo - 1e-6 && a[bb][j] <= hi + 1e-6);
            }
        }
    }
    let disc = Discriminator::new(0, &CPU).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let img = rand_tensor(&mut rng, &[2, 128, 128, 4], 0.0, 1.0);
    for mode in [Mode::Train, Mode::Eval] {
        let y = disc.forward(&img, mode).unwrap();
        assert_eq!(y.dims(), &[2, 1]);
        let v = y.flatten_all().unwrap().to_vec1::<f32>().unwrap();
        assert!(v.iter().all(|x| *x > 0.0 && *x < 1.0));
    }
    assert_eq!(disc.store.get("fc.weight").unwrap().var.dims(), &[1, 8192]);
    assert!(disc.logits(&rand_tensor(&mut rng, &[1, 64, 64, 4], 0.0, 1.0), Mode::Eval).is_err());
}

/// Training mode: every parameter gets a gradient, running statistics none and move.
#[test]
fn training_step_reaches_every_parameter() {
    let g = Generator::new(small(), 4, &CPU).unwrap();
    let (p, w, key) = inputs(2, 24, 5, 3);
    let (t, _, _) = inputs(2, 24, 5, 4);
    let before = g.store.get("bn22.running_mean").unwrap().var.as_tensor().copy().unwrap();
    let out = g.forward(&p, &t, &key, &w, Mode::Train).unwrap();
    let loss = ((out.deformed_points - &t).unwrap().sqr().unwrap().mean_all().unwrap()
        + out.meta.ranges.sum_all().unwrap())
    .unwrap();
    let grads = loss.backward().unwrap();
    for e in g.store.entries() {
        let got = grads.get(e.var.as_tensor());
        match e.kind {
            metahandles::nets::model::param_store::Kind::Parameter => {
                assert!(got.is_some(), "{} has no gradient", e.name)
            }
            metahandles::nets::model::param_store::Kind::Buffer => assert!(got.is_none(), "{} has a gradient", e.name),
        }
    }
    let after = g.store.get("bn22.running_mean").unwrap().var.as_tensor();
    assert!(max_abs_diff(&before, after) > 0.0);
    // the discriminator too
    let disc = Discriminator::new(1, &CPU).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let y = disc.logits(&rand_tensor(&mut rng, &[2, 128, 128, 4], 0.0, 1.0), Mode::Train).unwrap();
    let grads = y.sum_all().unwrap().backward().unwrap();
    for v in disc.store.parameters() {
        assert!(grads.get(v.as_tensor()).is_some());
    }
}

#[test]
fn momentum_setter_changes_the_running_update() {
    let (p, _, _) = inputs(1, 16, 5, 3);
    let run = |m: f64| {
        let g = Generator::new(small(), 4, &CPU).unwrap();
        g.set_momentum(m);
        g.encoder.global(&p, Mode::Train).unwrap();
        g.encoder.units[0].bn.as_ref().unwrap().running_mean.as_tensor().to_vec1::<f32>().unwrap()
    };
    let (a, b) = (run(0.1), run(0.05));
    for (x, y) in a.iter().zip(&b) {
        assert!((x - 2.0 * y).abs() < 1e-6);
    }
}

#[test]
fn same_seed_same_weights() {
    let a = Generator::new(small(), 42, &CPU).unwrap();
    let b = Generator::new(small(), 42, &CPU).unwrap();
    let c = Generator::new(small(), 43, &CPU).unwrap();
    let w = |g: &Generator| g.store.get("conv41.weight").unwrap().var.as_tensor().clone();
    assert_eq!(max_abs_diff(&w(&a), &w(&b)), 0.0);
    assert!(max_abs_diff(&w(&a), &w(&c)) > 0.0);
    // PyTorch's default bound 1/sqrt(fan_in)
    assert!(max_abs(&w(&a)) <= 1.0 / (2115f32).sqrt());
}

fn shape_input(n: usize, k: usize, seed: u64) -> (Vec<[f64; 3]>, Array2<f64>, Vec<[f64; 3]>) {
    let (p, w, key) = inputs(1, n, k, seed);
    let pts = |t: &Tensor| -> Vec<[f64; 3]> {
        t.squeeze(0)
            .unwrap()
            .to_vec2::<f32>()
            .unwrap()
            .iter()
            .map(|r| [r[0] as f64, r[1] as f64, r[2] as f64])
            .collect()
    };
    let wv: Vec<f64> = w.flatten_all().unwrap().to_vec1::<f32>().unwrap().iter().map(|&x| x as f64).collect();
    (pts(&p), Array2::from_shape_vec((n, k), wv).unwrap(), pts(&key))
}

#[test]
fn eval_inference_is_deterministic_and_consistent() {
    let model = Model::init(small(), 5, ModelMetadata::default()).unwrap();
    let (p, w, c) = shape_input(40, 5, 1);
    let s = ShapeInput { points: &p, point_weights: w.view(), control_positions: &c, floor_weights: None };
    let a = model.predict_handles(s).unwrap();
    let b = model.predict_handles(s).unwrap();
    assert_eq!(a.handles, b.handles);
    assert_eq!(a.ranges, b.ranges);
    assert_eq!(a.handles.dim(), (3, 5, 3));
    assert_eq!(a.ranges.dim(), (3, 2));
    let (t, _, _) = shape_input(50, 5, 2);
    let f = model.predict_fit(s, &t).unwrap();
    let f2 = model.predict_fit(s, &t).unwrap();
    assert_eq!(f.coefficients, f2.coefficients);
    assert_eq!(f.handles, a.handles);
    // P + W_pc sum_j a_j M_j
    let off = metahandles::nets::infer::control_offsets(&f.handles, &f.coefficients).unwrap();
    for (i, q) in f.deformed_points.iter().enumerate() {
        for d in 0..3 {
            let e = p[i][d] + (0..5).map(|k| w[[i, k]] * off[k][d]).sum::<f64>();
            assert!((q[d] - e).abs() < 1e-12);
        }
    }
    // wrong control point count: a clear error
    let (p3, w3, c3) = shape_input(40, 4, 1);
    let bad = ShapeInput { points: &p3, point_weights: w3.view(), control_positions: &c3, floor_weights: None };
    assert!(matches!(model.predict_handles(bad), Err(Error::InvalidArgument(_))));
}

fn temp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("metahandles-nets-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn save_then_load_is_exact() {
    let meta = ModelMetadata {
        category: "chair".into(),
        training_command: "metahandles train ...".into(),
        ..Default::default()
    };
    let model = Model::init(small(), 9, meta).unwrap();
    // move the running statistics off their defaults
    let (p, w, key) = inputs(2, 20, 5, 1);
    model.generator.meta_handles(&p, &w, &key, Mode::Train).unwrap();
    let path = temp("roundtrip.safetensors");
    model.save(&path).unwrap();
    let back = Model::load(&path).unwrap();
    assert_eq!(back.metadata, model.metadata);
    for (a, b) in model.generator.store.entries().iter().zip(back.generator.store.entries()) {
        assert_eq!(a.name, b.name);
        assert_eq!(max_abs_diff(a.var.as_tensor(), b.var.as_tensor()), 0.0, "{}", a.name);
    }
    let (pp, ww, cc) = shape_input(30, 5, 3);
    let s = ShapeInput { points: &pp, point_weights: ww.view(), control_positions: &cc, floor_weights: None };
    assert_eq!(model.predict_handles(s).unwrap().handles, back.predict_handles(s).unwrap().handles);
}

#[test]
fn bad_model_files_are_errors() {
    let model = Model::init(small(), 9, ModelMetadata::default()).unwrap();
    let path = temp("good.safetensors");
    model.save(&path).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let is_model_error = |b: &[u8]| matches!(Model::load_bytes(b, &path), Err(Error::Model { .. }));
    // truncated anywhere
    for cut in [0, 7, 8, 100, bytes.len() / 2, bytes.len() - 1] {
        assert!(is_model_error(&bytes[..cut]), "cut at {cut}");
    }
    // random bytes, and a zip (an .npz renamed)
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let noise: Vec<u8> = (0..5000).map(|_| rng.random::<u8>()).collect();
    assert!(is_model_error(&noise));
    let mut zip = b"PK\x03\x04".to_vec();
    zip.extend_from_slice(&noise);
    assert!(is_model_error(&zip));
    // a foreign safetensors file (no metadata), and one with a wrong shape
    let t = Tensor::zeros((3, 4), DType::F32, &CPU).unwrap();
    let foreign = safetensors::serialize(vec![("x", &t)], None).unwrap();
    assert!(is_model_error(&foreign));
    let mut tensors: Vec<(String, Tensor)> =
        model.generator.store.entries().iter().map(|e| (e.name.clone(), e.var.as_tensor().clone())).collect();
    tensors[3].1 = Tensor::zeros(7, DType::F32, &CPU).unwrap();
    let wrong = safetensors::serialize(tensors.clone(), Some(model.metadata.to_map())).unwrap();
    assert!(is_model_error(&wrong));
    // a NaN, a missing tensor, a newer format
    tensors[3].1 = (model.generator.store.entries()[3].var.as_tensor() * f64::NAN).unwrap();
    assert!(is_model_error(&safetensors::serialize(tensors.clone(), Some(model.metadata.to_map())).unwrap()));
    tensors.remove(3);
    assert!(is_model_error(&safetensors::serialize(tensors, Some(model.metadata.to_map())).unwrap()));
    let mut newer = model.metadata.to_map();
    newer.insert("format_version".into(), "99".into());
    let ok: Vec<(String, Tensor)> =
        model.generator.store.entries().iter().map(|e| (e.name.clone(), e.var.as_tensor().clone())).collect();
    assert!(is_model_error(&safetensors::serialize(ok, Some(newer)).unwrap()));
    // a missing file is an I/O error
    assert!(matches!(Model::load(&temp("absent.safetensors")), Err(Error::Io { .. })));
}

/// The fast eval path (folded BN, chunked per-point layers) gives the eval graph's results.
#[test]
fn fast_inference_equals_the_eval_graph() {
    let model = Model::init(small(), 6, ModelMetadata::default()).unwrap();
    // non-trivial running statistics
    let (p0, w0, k0) = inputs(3, 300, 5, 7);
    model.generator.forward(&p0, &p0, &k0, &w0, Mode::Train).unwrap();
    let (p, w, c) = shape_input(300, 5, 1);
    let (t, _, _) = shape_input(260, 5, 2);
    let s = ShapeInput { points: &p, point_weights: w.view(), control_positions: &c, floor_weights: None };
    let fast = model.predict_fit(s, &t).unwrap();
    let to_t = |v: &[[f64; 3]]| {
        Tensor::from_vec(v.iter().flatten().map(|&x| x as f32).collect::<Vec<_>>(), (1, v.len(), 3), &CPU).unwrap()
    };
    let wt = Tensor::from_vec(w.iter().map(|&x| x as f32).collect::<Vec<_>>(), (1, 300, 5), &CPU).unwrap();
    let graph = model.generator.forward(&to_t(&p), &to_t(&t), &to_t(&c), &wt, Mode::Eval).unwrap();
    let h = graph.meta.handles.flatten_all().unwrap().to_vec1::<f32>().unwrap();
    for (a, b) in fast.handles.iter().zip(&h) {
        assert!((a - *b as f64).abs() < 1e-4, "{a} {b}");
    }
    let a = graph.coefficients.flatten_all().unwrap().to_vec1::<f32>().unwrap();
    for (x, y) in fast.coefficients.iter().zip(&a) {
        assert!((x - *y as f64).abs() < 1e-5 * (1.0 + y.abs() as f64), "{x} {y}");
    }
}

/// A BatchNorm's scale and shift set to fixed random values (not PyTorch's 1 and 0), so the
/// tests below see them in every gradient.
fn randomize_batch_norm(bn: &metahandles::nets::model::layers::BatchNorm) {
    bn.weight.set(&rand_tensor(&mut ChaCha8Rng::seed_from_u64(2), bn.weight.dims(), -1.0, 2.0)).unwrap();
    bn.bias.set(&rand_tensor(&mut ChaCha8Rng::seed_from_u64(3), bn.bias.dims(), -1.0, 1.0)).unwrap();
}

/// Training BatchNorm written with candle's ops: batch mean, biased variance, the running
/// update, the normalization.
fn batch_norm_formula(bn: &metahandles::nets::model::layers::BatchNorm, v: &Tensor) -> Tensor {
    let mean = v.mean(0).unwrap();
    let var = v.broadcast_sub(&mean).unwrap().sqr().unwrap().mean(0).unwrap();
    bn.update_running(&mean.detach(), &var.detach(), v.dim(0).unwrap()).unwrap();
    bn.forward_with(v, &mean, &var).unwrap()
}

/// The fused training unit (conv, BatchNorm, ReLU in one op) equals the same unit in candle ops:
/// values, the gradients of the input and of every parameter, the running update.
#[test]
fn fused_unit_equals_the_formula() {
    for relu in [true, false] {
        let mut rng = ChaCha8Rng::seed_from_u64(22);
        let x0 = rand_tensor(&mut rng, &[700, 7], -1.0, 3.0);
        let r = rand_tensor(&mut rng, &[700, 9], -1.0, 1.0);
        let run = |fused: bool| {
            let mut store = metahandles::nets::model::param_store::ParamStore::new(1, &CPU);
            let unit = metahandles::nets::model::layers::Unit::new(&mut store, "conv", Some("bn"), 7, 9, relu).unwrap();
            let bn = unit.bn.as_ref().unwrap();
            randomize_batch_norm(bn);
            let x = Var::from_tensor(&x0).unwrap();
            let y = if fused {
                unit.forward(x.as_tensor(), Mode::Train).unwrap()
            } else {
                let y = batch_norm_formula(bn, &unit.conv.forward(x.as_tensor()).unwrap());
                if relu {
                    y.relu().unwrap()
                } else {
                    y
                }
            };
            let g = (&y * &r).unwrap().sum_all().unwrap().backward().unwrap();
            let conv_bias = unit.conv.bias.as_ref().unwrap();
            let grads: Vec<Tensor> = [
                x.as_tensor(),
                unit.conv.weight.as_tensor(),
                conv_bias.as_tensor(),
                bn.weight.as_tensor(),
                bn.bias.as_tensor(),
            ]
            .iter()
            .map(|t| g.get(t).unwrap().clone())
            .collect();
            (y, grads, bn.running_mean.as_tensor().clone(), bn.running_var.as_tensor().clone())
        };
        let (a, e) = (run(true), run(false));
        assert!(max_abs_diff(&a.0, &e.0) < 1e-5, "relu {relu}: {}", max_abs_diff(&a.0, &e.0));
        if relu {
            let clipped = a.0.flatten_all().unwrap().to_vec1::<f32>().unwrap().iter().filter(|&&v| v == 0.0).count();
            assert!(clipped > 700, "the ReLU clips some outputs ({clipped})");
        }
        for (x, y) in a.1.iter().zip(&e.1) {
            assert!(max_abs_diff(x, y) < 1e-4 * (1.0 + max_abs(y)), "relu {relu}: {}", max_abs_diff(x, y));
        }
        assert!(max_abs_diff(&a.2, &e.2) < 1e-6 && max_abs_diff(&a.3, &e.3) < 1e-5);
    }
}

/// PointNet's last unit with its max over each shape's rows, and optionally its output
/// projected, as one op (the encoders' last unit) equals the unit, candle's max and a matmul:
/// values, every gradient (the projection's too), the running update. Some BatchNorm scales are
/// negative, so the op's min path is exercised too.
#[test]
fn fused_unit_max_equals_the_formula() {
    let (shapes, rows, cin, cout, q) = (3, 240, 7, 9, 4);
    for projected in [false, true] {
        let mut rng = ChaCha8Rng::seed_from_u64(23);
        // ReLU'd inputs with a large mean, as the unit before it gives
        let x0 = rand_tensor(&mut rng, &[shapes * rows, cin], 0.0, 3.0);
        let r = rand_tensor(&mut rng, &[shapes, cout], -1.0, 1.0);
        let rp = rand_tensor(&mut rng, &[shapes * rows, q], -1.0, 1.0);
        let p0 = rand_tensor(&mut rng, &[q, cout], -1.0, 1.0);
        let run = |fused: bool| {
            let mut store = metahandles::nets::model::param_store::ParamStore::new(1, &CPU);
            let unit =
                metahandles::nets::model::layers::Unit::new(&mut store, "conv", Some("bn"), cin, cout, false).unwrap();
            let bn = unit.bn.as_ref().unwrap();
            randomize_batch_norm(bn);
            assert!(bn.weight.as_tensor().to_vec1::<f32>().unwrap().iter().any(|&g| g < 0.0));
            let x = Var::from_tensor(&x0).unwrap();
            let p = Var::from_tensor(&p0).unwrap();
            let proj = projected.then_some(p.as_tensor());
            let (y, yp) = if fused {
                unit.forward_max(x.as_tensor(), shapes, proj, Mode::Train).unwrap()
            } else {
                let y = batch_norm_formula(bn, &unit.conv.forward(x.as_tensor()).unwrap());
                let yp = proj.map(|p| y.matmul(&p.t().unwrap()).unwrap());
                (y.reshape((shapes, rows, cout)).unwrap().max(1).unwrap(), yp)
            };
            let mut loss = (&y * &r).unwrap().sum_all().unwrap();
            if let Some(yp) = &yp {
                loss = (loss + (yp * &rp).unwrap().sum_all().unwrap()).unwrap();
            }
            let g = loss.backward().unwrap();
            let conv_bias = unit.conv.bias.as_ref().unwrap();
            let mut wrt = vec![
                x.as_tensor(),
                unit.conv.weight.as_tensor(),
                conv_bias.as_tensor(),
                bn.weight.as_tensor(),
                bn.bias.as_tensor(),
            ];
            if projected {
                wrt.push(p.as_tensor());
            }
            let grads: Vec<Tensor> = wrt.iter().map(|t| g.get(t).unwrap().clone()).collect();
            (y, yp, grads, bn.running_mean.as_tensor().clone(), bn.running_var.as_tensor().clone())
        };
        let (a, e) = (run(true), run(false));
        assert_eq!(a.0.dims(), &[shapes, cout]);
        assert!(max_abs_diff(&a.0, &e.0) < 1e-5, "{}", max_abs_diff(&a.0, &e.0));
        if let (Some(x), Some(y)) = (&a.1, &e.1) {
            assert_eq!(x.dims(), &[shapes * rows, q]);
            assert!(max_abs_diff(x, y) < 1e-5 * (1.0 + max_abs(y)), "projected: {}", max_abs_diff(x, y));
        }
        assert_eq!(a.2.len(), if projected { 6 } else { 5 });
        for (i, (x, y)) in a.2.iter().zip(&e.2).enumerate() {
            let err = max_abs_diff(x, y);
            // The conv bias's gradient is 0 but for rounding (BatchNorm removes the bias): the
            // formula's is a cancelling sum over the rows, so it is judged on the scale of the
            // weight's gradient, and ours must be nearer 0 than the formula's noise allows.
            let scale = if i == 2 { max_abs(&e.2[1]) } else { max_abs(y) };
            assert!(err < 1e-4 * (1.0 + scale), "projected {projected}, gradient {i}: {err}");
            if i == 2 {
                assert!(max_abs(x) < 1e-5 * (1.0 + scale), "the bias gradient is {x}");
            }
        }
        // the input's gradient is dense (every row, through the batch statistics), not only the picked rows
        let dx = a.2[0].abs().unwrap().sum(1).unwrap().to_vec1::<f32>().unwrap();
        assert!(dx.iter().all(|&v| v > 0.0));
        assert!(max_abs_diff(&a.3, &e.3) < 1e-6 && max_abs_diff(&a.4, &e.4) < 1e-5);
    }
}

/// The fused training BatchNorm, with each activation it can end in, equals the formula and
/// the activation in candle ops (values, gradients, running update).
#[test]
fn fused_batch_norm_equals_the_formula() {
    use metahandles::nets::model::layers::Activation;
    for activation in [Activation::Identity, Activation::Relu, Activation::Leaky(0.2)] {
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        let x0 = rand_tensor(&mut rng, &[700, 9], -1.0, 3.0);
        let r = rand_tensor(&mut rng, &[700, 9], -1.0, 1.0);
        let run = |fused: bool| {
            let mut store = metahandles::nets::model::param_store::ParamStore::new(1, &CPU);
            let bn = metahandles::nets::model::layers::BatchNorm::new(&mut store, "bn", 9).unwrap();
            randomize_batch_norm(&bn);
            let x = Var::from_tensor(&x0).unwrap();
            let y = if fused {
                bn.forward_then(x.as_tensor(), Mode::Train, activation).unwrap()
            } else {
                let y = batch_norm_formula(&bn, x.as_tensor());
                match activation {
                    Activation::Identity => y,
                    Activation::Relu => y.relu().unwrap(),
                    Activation::Leaky(slope) => candle_nn::ops::leaky_relu(&y, slope as f64).unwrap(),
                }
            };
            let g = (&y * &r).unwrap().sum_all().unwrap().backward().unwrap();
            let grads: Vec<Tensor> = [x.as_tensor(), bn.weight.as_tensor(), bn.bias.as_tensor()]
                .iter()
                .map(|t| g.get(t).unwrap().clone())
                .collect();
            (y, grads, bn.running_mean.as_tensor().clone(), bn.running_var.as_tensor().clone())
        };
        let (a, e) = (run(true), run(false));
        let what = format!("{activation:?}");
        assert!(max_abs_diff(&a.0, &e.0) < 1e-5, "{what}: {}", max_abs_diff(&a.0, &e.0));
        let negative = a.0.flatten_all().unwrap().to_vec1::<f32>().unwrap().iter().filter(|&&v| v < 0.0).count();
        let clipped = a.0.flatten_all().unwrap().to_vec1::<f32>().unwrap().iter().filter(|&&v| v == 0.0).count();
        match activation {
            // the activation bites on a good share of the outputs
            Activation::Relu => assert!(clipped > 700 && negative == 0, "{what}: {clipped} clipped, {negative} < 0"),
            _ => assert!(negative > 700, "{what}: {negative} outputs < 0"),
        }
        for (x, y) in a.1.iter().zip(&e.1) {
            assert!(max_abs_diff(x, y) < 1e-4 * (1.0 + max_abs(y)), "{what}: {}", max_abs_diff(x, y));
        }
        assert!(max_abs_diff(&a.2, &e.2) < 1e-6 && max_abs_diff(&a.3, &e.3) < 1e-5);
    }
}

fn named(names: &[&str]) -> ModelMetadata {
    let mut meta = ModelMetadata { handles: names.len(), ..Default::default() };
    meta.extra.insert(model_file::HANDLE_NAMES.into(), serde_json::to_string(names).unwrap());
    meta
}

#[test]
fn a_model_kept_to_some_handles_predicts_exactly_those_handles() {
    let config = GeneratorConfig { control_points: 5, handles: 4 };
    let model = Model::init(config, 11, named(&["wider", "unused", "taller", "unused"])).unwrap();
    model.generator.meta.set_layout(metahandles::nets::HandleLayout::symmetric_balanced());
    let (p, w, c) = shape_input(40, 5, 4);
    let s = ShapeInput { points: &p, point_weights: w.view(), control_positions: &c, floor_weights: None };
    let (t, _, _) = shape_input(50, 5, 6);
    let keep = keep_handles::slider_indices(&model.metadata);
    assert_eq!(keep, [0, 2]);
    let small = keep_handles::keep_handles(&model, &keep).unwrap();
    assert_eq!(small.metadata.handles, 2);
    assert_eq!(small.metadata.handle_names().unwrap(), ["wider", "taller"]);
    assert_eq!(small.metadata.sliders(), [true, true]);
    assert_eq!(small.generator.meta.layout(), model.generator.meta.layout());
    let (full, kept) = (model.predict_fit(s, &t).unwrap(), small.predict_fit(s, &t).unwrap());
    for (i, &j) in keep.iter().enumerate() {
        let handle = (&full.handles.index_axis(ndarray::Axis(0), j) - &kept.handles.index_axis(ndarray::Axis(0), i))
            .iter()
            .fold(0.0f64, |m, x| m.max(x.abs()));
        assert!(handle < 1e-6, "handle {j}: {handle}");
        assert!((&full.ranges.row(j) - &kept.ranges.row(i)).iter().all(|x| x.abs() < 1e-7), "range {j}");
        assert!((full.coefficients[j] - kept.coefficients[i]).abs() < 1e-6, "coefficient {j}");
    }
    // saved and loaded, it says which handles of how many it kept; kept again, of the first model
    let path = temp("kept.safetensors");
    small.save(&path).unwrap();
    let back = Model::load(&path).unwrap();
    assert_eq!(back.metadata.extra[keep_handles::METADATA_KEY], r#"{"of":4,"kept":[0,2]}"#);
    let again = keep_handles::keep_handles(&back, &[1]).unwrap();
    assert_eq!(again.metadata.extra[keep_handles::METADATA_KEY], r#"{"of":4,"kept":[2]}"#);
    assert_eq!(again.metadata.handle_names().unwrap(), ["taller"]);
    for bad in [&[][..], &[2, 0], &[0, 0], &[4]] {
        assert!(matches!(keep_handles::keep_handles(&model, bad), Err(Error::InvalidArgument(_))), "{bad:?}");
    }
}

#[test]
fn a_fit_leaves_the_handles_without_a_slider_at_rest() {
    let config = GeneratorConfig { control_points: 5, handles: 3 };
    let all = Model::init(config, 12, ModelMetadata::default()).unwrap();
    let named = Model::init(config, 12, named(&["a", "unused", "Unused "])).unwrap();
    assert_eq!(named.metadata.sliders(), [true, false, false]);
    let (p, w, c) = shape_input(60, 5, 8);
    let s = ShapeInput { points: &p, point_weights: w.view(), control_positions: &c, floor_weights: None };
    let (t, _, _) = shape_input(60, 5, 9);
    let free = all.fit(s, &t).unwrap();
    assert!(free.coefficients.iter().skip(1).any(|a| a.abs() > 1e-3), "{}", free.coefficients);
    let fit = named.fit(s, &t).unwrap();
    assert_eq!(fit.coefficients.as_slice().unwrap()[1..], [0.0, 0.0]);
    assert!(fit.distance_after <= fit.distance_before);
    // the ranges reported are still the model's
    assert_eq!(fit.ranges, free.ranges);
}
