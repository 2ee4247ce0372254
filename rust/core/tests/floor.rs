//! Floor contacts kept by construction: a model whose handle layout keeps the floor moves no
//! floor contact of a real chair or table vertically at any slider end or combination, while the
//! same networks without it lift feet or push them through the floor; the handles stay mirror
//! symmetric and keep most of their motion; training with the layout runs.

mod common;

use metahandles::floor::floor_rows;
use metahandles::geometry::Vec3;
use metahandles::mesh;
use metahandles::nets::{GeneratorConfig, HandleLayout, Mode, Model, ModelMetadata, ShapeInput};
use metahandles::orient::Frame;
use metahandles::weights::{compute_weights, Method, WeightOptions, Weights};
use ndarray::{Array2, Array3};

/// A furniture test mesh upright in the models' frame (the files are Y up, front +Z), and its
/// weights for `model`.
fn upright(name: &str, model: &Model) -> (Vec<Vec3>, Weights) {
    let mut m = mesh::load(&common::mesh(&format!("furniture/{name}.obj"))).unwrap().mesh;
    m.vertices = m.vertices.iter().map(|&v| Frame::Y_UP.to_model(v)).collect();
    let options = WeightOptions {
        method: Method::Lattice { resolution: 24 },
        control_points: model.control_point_placement(),
        points: 4096,
        seed: 0,
    };
    let w = compute_weights(&m, &options).unwrap();
    (m.vertices, w)
}

/// A shipped model with its handles keeping the floor or not (the shipped files keep it).
fn with_floor(name: &str, floor: bool) -> Model {
    let model = Model::load_named(name).unwrap();
    let layout = HandleLayout { floor, ..model.generator.meta.layout() };
    model.generator.meta.set_layout(layout);
    model
}

/// Per handle, the vertical vertex field W M_j,z (n x m) and the ranges.
fn vertical_fields(model: &Model, w: &Weights, floor: &Array2<f64>) -> (Array2<f64>, Array2<f64>) {
    let input = ShapeInput {
        points: &w.points,
        point_weights: w.point_weights.view(),
        control_positions: &w.control_positions,
        floor_weights: None,
    }
    .with_floor(floor.view());
    let h = model.predict_handles(input).unwrap();
    let (m, c, _) = h.handles.dim();
    let mz = Array2::from_shape_fn((c, m), |(k, j)| h.handles[[j, k, 2]]);
    (w.weights.dot(&mz), h.ranges)
}

/// The largest vertical move of a floor contact over every slider end, in shares of the height.
fn worst_floor_drift(vertices: &[Vec3], fields: &Array2<f64>, ranges: &Array2<f64>) -> f64 {
    let z: Vec<f64> = vertices.iter().map(|v| v[2]).collect();
    let height = z.iter().cloned().fold(f64::NEG_INFINITY, f64::max) - z.iter().cloned().fold(f64::INFINITY, f64::min);
    let rows = floor_rows(vertices);
    let mut worst = 0.0f64;
    for j in 0..fields.ncols() {
        for end in [ranges[[j, 0]], ranges[[j, 1]]] {
            for &i in &rows {
                worst = worst.max((end * fields[[i, j]]).abs() / height);
            }
        }
    }
    worst
}

#[test]
fn the_shipped_models_keep_the_floor() {
    for name in ["chair", "table"] {
        assert!(Model::load_named(name).unwrap().generator.meta.layout().floor, "{name}");
    }
}

#[test]
fn every_slider_end_of_a_floor_keeping_model_leaves_the_feet_on_the_floor() {
    for (name, category) in [("chair-teck-scopia", "chair"), ("table-bar-scopia", "table")] {
        let plain = with_floor(category, false);
        let (vertices, w) = upright(name, &plain);
        let floor = w.weights.select(ndarray::Axis(0), &floor_rows(&vertices));
        assert!(floor.nrows() >= 4, "{name}: {} floor contacts", floor.nrows());
        let (before, ranges_before) = vertical_fields(&plain, &w, &floor);
        let kept = with_floor(category, true);
        let (after, ranges_after) = vertical_fields(&kept, &w, &floor);
        let drift_before = worst_floor_drift(&vertices, &before, &ranges_before);
        let drift_after = worst_floor_drift(&vertices, &after, &ranges_after);
        // without the layout some slider lifts a foot or sinks it by over 1 % of the height
        assert!(drift_before > 0.01, "{name}: {drift_before}");
        assert!(drift_after < 1e-6, "{name}: {drift_after}");
        // and any combination keeps it too: the fields are linear in the coefficients
        let a: Vec<f64> = (0..after.ncols()).map(|j| ranges_after[[j, (j % 2)]]).collect();
        let combined = after.dot(&ndarray::Array1::from(a));
        let rows = floor_rows(&vertices);
        assert!(rows.iter().all(|&i| combined[i].abs() < 1e-6), "{name}");
    }
}

#[test]
fn floor_keeping_handles_stay_mirror_symmetric_and_keep_most_of_their_motion() {
    let plain = with_floor("chair", false);
    let kept = with_floor("chair", true);
    let (vertices, w) = upright("chair-teck-scopia", &plain);
    let floor = w.weights.select(ndarray::Axis(0), &floor_rows(&vertices));
    let predict = |model: &Model| -> Array3<f64> {
        let input = ShapeInput {
            points: &w.points,
            point_weights: w.point_weights.view(),
            control_positions: &w.control_positions,
            floor_weights: Some(floor.view()),
        };
        model.predict_handles(input).unwrap().handles
    };
    let (h0, h1) = (predict(&plain), predict(&kept));
    let (m, c, _) = h1.dim();
    let partners = metahandles::sampling::mirror_partners(&w.control_positions, 0.05);
    let sliders = plain.metadata.sliders();
    for j in 0..m {
        // the mirror image of each handle is itself: M(pi(k)) = S M(k)
        for k in 0..c {
            if let Some(p) = partners[k] {
                let s = [-1.0, 1.0, 1.0];
                for d in 0..3 {
                    assert!((h1[[j, p, d]] - s[d] * h1[[j, k, d]]).abs() < 1e-5, "handle {j}, point {k}");
                }
            }
        }
        // each slider keeps most of its motion: the projection turns it by a few degrees (an
        // unused handle that mostly pushed the feet down may turn into one raising the rest)
        let cos: f64 =
            (0..c).flat_map(|k| (0..3).map(move |d| (k, d))).map(|(k, d)| h0[[j, k, d]] * h1[[j, k, d]]).sum();
        if sliders[j] {
            assert!(cos > 0.9, "handle {j}: cos {cos}");
        }
    }
}

#[test]
fn a_floor_keeping_model_trains_and_its_handles_keep_the_sampled_floor() {
    let config = GeneratorConfig { control_points: 12, handles: 3 };
    let mut meta = ModelMetadata { points: 256, ..Default::default() };
    meta.set_layout(HandleLayout { floor: true, ..HandleLayout::symmetric_balanced() });
    let model = Model::init(config, 4, meta).unwrap();
    assert!(model.generator.meta.layout().floor);
    let plain = Model::load_named("chair").unwrap();
    let (_, w) = upright("chair-teck-scopia", &plain);
    // 12 control points of the chair's 50 (their weights renormalized), 256 samples
    let keep: Vec<usize> = (0..12).collect();
    let pw = w.point_weights.select(ndarray::Axis(1), &keep).slice(ndarray::s![..256, ..]).to_owned();
    let pw = &pw / &pw.sum_axis(ndarray::Axis(1)).insert_axis(ndarray::Axis(1));
    let points: Vec<f32> = w.points[..256].iter().flatten().map(|&x| x as f32).collect();
    let key: Vec<f32> = keep.iter().flat_map(|&k| w.control_positions[k]).map(|x| x as f32).collect();
    let dev = candle_core::Device::Cpu;
    let p = candle_core::Tensor::from_vec(points, (1, 256, 3), &dev).unwrap();
    let wt =
        candle_core::Tensor::from_vec(pw.iter().map(|&x| x as f32).collect::<Vec<_>>(), (1, 256, 12), &dev).unwrap();
    let k = candle_core::Tensor::from_vec(key, (1, 12, 3), &dev).unwrap();
    let out = model.generator.forward(&p, &p, &k, &wt, Mode::Train).unwrap();
    // a training step's graph reaches the parameters through the projected handles
    let loss = out.deformed_points.sqr().unwrap().sum_all().unwrap();
    assert!(loss.backward().is_ok());
    // the sampled floor contacts do not move vertically under any handle
    let h = out.meta.handles.squeeze(0).unwrap().to_vec3::<f32>().unwrap();
    let sampled: Vec<Vec3> = w.points[..256].to_vec();
    for &i in &floor_rows(&sampled) {
        for hj in &h {
            let dz: f64 = (0..12).map(|kk| pw[[i, kk]] * hj[kk][2] as f64).sum();
            assert!(dz.abs() < 1e-4, "sample {i}: {dz}");
        }
    }
}
