//! Training end to end on procedural chairs: a short run lowers the target-driven fitting
//! error, a resumed run continues bit for bit, and a checkpoint refuses a different config.

use metahandles::data::{preprocess, Dataset, Settings, Shape, Split};
use metahandles::eval::distance::{chamfer, Cloud};
use metahandles::nets::{GeneratorConfig, Model, ModelMetadata, ShapeInput};
use metahandles::synth::{self, Kind};
use metahandles::train::losses::LossWeights;
use metahandles::train::trainer::{CHECKPOINT_FILE, LOG_FILE, MODEL_FILE};
use metahandles::train::{log, TrainConfig, Trainer};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

const SHAPES: usize = 6;

/// Six procedural chairs, preprocessed once per target dir (the cache makes reruns free).
fn chairs() -> &'static [Shape] {
    static SHAPES_CELL: OnceLock<Vec<Shape>> = OnceLock::new();
    SHAPES_CELL.get_or_init(|| {
        let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("training-chairs");
        if !dir.join("manifest.json").exists() {
            synth::import(Kind::Chair, SHAPES, 7, &dir, "tests/training.rs").unwrap();
        }
        // control points in mirror pairs, as the cpu preset's mirror-symmetric handles need
        let settings = Settings { points: 512, resolution: 16, mirror_pairs: true, ..Settings::default() };
        preprocess(&dir, &settings, &|_| {}).unwrap();
        let data = Dataset::open(&dir).unwrap();
        let mut names = data.names(Split::Train);
        names.extend(data.names(Split::Test));
        names.sort();
        names.iter().map(|n| data.load(n).unwrap()).collect()
    })
}

fn small_config(iterations: usize) -> TrainConfig {
    TrainConfig { batch: 4, points: 256, iterations, epoch_iterations: 1000, checkpoint_every: 3, ..TrainConfig::cpu() }
}

fn run_dir(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn input(s: &Shape) -> ShapeInput<'_> {
    ShapeInput {
        points: &s.points,
        point_weights: s.point_weights.view(),
        control_positions: &s.control_positions,
        floor_weights: None,
    }
}

/// Mean target-driven Chamfer distance over every ordered pair of the shapes.
fn mean_fit_error(model: &Model, shapes: &[Shape]) -> f64 {
    let mut total = 0.0;
    let mut n = 0;
    for (i, s) in shapes.iter().enumerate() {
        for (j, t) in shapes.iter().enumerate() {
            if i != j {
                let fit = model.predict_fit(input(s), &t.points).unwrap();
                total += chamfer(&Cloud::new(&fit.deformed_points).unwrap(), &Cloud::new(&t.points).unwrap());
                n += 1;
            }
        }
    }
    total / n as f64
}

#[test]
fn a_short_run_lowers_the_target_driven_fitting_error() {
    // Two chairs, fitted to each other: 60 iterations on six chairs moved the error by 0.5 % to 5 %
    // depending on the seed (the early ranges are narrow, and Adam's first steps are sign-like,
    // so rounding-level changes pick another trajectory), too little to tell learning from luck.
    // On one pair with the fitting term weighted 10 (the rest the authors' set) the drop is
    // 26 % to 64 % over seeds 0 to 3.
    let shapes = &chairs()[..2];
    let weights = LossWeights { fit: 10.0, ..LossWeights::default() };
    let config = TrainConfig { iterations: 60, checkpoint_every: 60, weights, ..small_config(60) };
    let g = GeneratorConfig { control_points: config.control_points, handles: config.handles };
    let untrained = Model::init(g, config.seed, ModelMetadata::default()).unwrap();
    let before = mean_fit_error(&untrained, shapes);
    let dir = run_dir("run-short");
    let mut trainer =
        Trainer::open(config, shapes, ModelMetadata { category: "chair".into(), ..Default::default() }, &dir).unwrap();
    trainer.run(&mut |_| {}).unwrap();
    let trained = Model::load(&dir.join(MODEL_FILE)).unwrap();
    let after = mean_fit_error(&trained, shapes);
    eprintln!("mean target-driven CD: untrained {before:.5}, after 60 iterations {after:.5}");
    // measured: 0.05951 -> 0.02158 (seed 0); the untrained network's own coefficients move
    // nothing (ranges about 0.06 wide), so any drop is learned
    assert!(after < 0.85 * before, "training did not lower the fitting error: {before} -> {after}");
    let records = log::read(&dir.join(LOG_FILE)).unwrap();
    assert_eq!(records.len(), 60);
    for key in [
        "fit",
        "symmetry",
        "laplacian",
        "normal",
        "adversarial",
        "svd",
        "sparsity",
        "orthogonality",
        "covariance",
        "decorrelation",
        "d_loss",
        "total",
    ] {
        assert!(records.iter().all(|r| r.losses[key].is_finite()), "{key} missing or not finite");
    }
}

fn model_tensors(path: &Path) -> Vec<(String, Vec<u8>)> {
    let bytes = std::fs::read(path).unwrap();
    let st = safetensors::SafeTensors::deserialize(&bytes).unwrap();
    let mut out: Vec<(String, Vec<u8>)> = st.tensors().into_iter().map(|(n, v)| (n, v.data().to_vec())).collect();
    out.sort();
    out
}

fn losses_of(dir: &Path) -> Vec<(usize, Vec<(String, u64)>)> {
    log::read(&dir.join(LOG_FILE))
        .unwrap()
        .into_iter()
        .map(|r| (r.iteration, r.losses.into_iter().map(|(k, v)| (k, v.to_bits())).collect()))
        .collect()
}

#[test]
fn a_resumed_run_continues_bit_for_bit() {
    let shapes = chairs();
    let meta = ModelMetadata { category: "chair".into(), ..Default::default() };
    let straight = run_dir("run-straight");
    Trainer::open(small_config(6), shapes, meta.clone(), &straight).unwrap().run(&mut |_| {}).unwrap();

    let resumed = run_dir("run-resumed");
    Trainer::open(small_config(3), shapes, meta.clone(), &resumed).unwrap().run(&mut |_| {}).unwrap();
    let mut again = Trainer::open(small_config(6), shapes, meta, &resumed).unwrap();
    assert_eq!(again.iteration, 3);
    again.run(&mut |_| {}).unwrap();

    assert_eq!(losses_of(&straight), losses_of(&resumed));
    assert_eq!(model_tensors(&straight.join(MODEL_FILE)), model_tensors(&resumed.join(MODEL_FILE)));
}

#[test]
fn a_checkpoint_refuses_another_config_and_bad_data_is_refused() {
    let shapes = chairs();
    let meta = ModelMetadata::default();
    let dir = run_dir("run-mismatch");
    Trainer::open(small_config(1), shapes, meta.clone(), &dir).unwrap().run(&mut |_| {}).unwrap();
    let err = Trainer::open(TrainConfig { batch: 2, ..small_config(2) }, shapes, meta.clone(), &dir).err().unwrap();
    assert!(err.to_string().contains("another config"), "{err}");

    let err =
        Trainer::open(TrainConfig { points: 100_000, ..small_config(1) }, shapes, meta.clone(), &run_dir("run-points"))
            .err()
            .unwrap();
    assert!(err.to_string().contains("cached surface samples"), "{err}");
    let err = Trainer::open(small_config(1), &shapes[..1], meta.clone(), &run_dir("run-one")).err().unwrap();
    assert!(err.to_string().contains("at least 2 shapes"), "{err}");
    // mirror-symmetric handles on control points that are not in mirror pairs
    let unpaired: Vec<Shape> = shapes
        .iter()
        .map(|s| {
            let mut s = s.clone();
            for c in &mut s.control_positions {
                c[0] += 0.2;
            }
            s
        })
        .collect();
    let err = Trainer::open(small_config(1), &unpaired, meta, &run_dir("run-unpaired")).err().unwrap();
    assert!(err.to_string().contains("--mirror-pairs"), "{err}");
}

/// Rewrites the checkpoint in `dir` with its metadata `key` set to `value`.
fn doctor_checkpoint(dir: &Path, key: &str, value: &str) {
    use safetensors::tensor::TensorView;
    let path = dir.join(CHECKPOINT_FILE);
    let bytes = std::fs::read(&path).unwrap();
    let (_, header) = safetensors::SafeTensors::read_metadata(&bytes).unwrap();
    let mut metadata = header.metadata().clone().unwrap();
    metadata.insert(key.into(), value.into());
    let st = safetensors::SafeTensors::deserialize(&bytes).unwrap();
    let views: Vec<(String, TensorView)> = st
        .tensors()
        .into_iter()
        .map(|(name, v)| (name, TensorView::new(v.dtype(), v.shape().to_vec(), v.data()).unwrap()))
        .collect();
    std::fs::write(&path, safetensors::serialize(views, Some(metadata)).unwrap()).unwrap();
}

#[test]
fn a_checkpoint_past_its_run_is_refused() {
    let shapes = chairs();
    let meta = ModelMetadata::default();
    let dir = run_dir("run-past");
    Trainer::open(small_config(1), shapes, meta.clone(), &dir).unwrap().run(&mut |_| {}).unwrap();
    // It was resumed as trained u64::MAX iterations, and recorded so.
    doctor_checkpoint(&dir, "iteration", &u64::MAX.to_string());
    let err = Trainer::open(small_config(1), shapes, meta.clone(), &dir).err().unwrap();
    assert!(
        err.to_string()
            .ends_with("checkpoint metadata says iteration 18446744073709551615, past the 1 iterations of its run"),
        "{err}"
    );
    doctor_checkpoint(&dir, "iteration", "1");
    assert_eq!(Trainer::open(small_config(1), shapes, meta, &dir).unwrap().iteration, 1);
}

fn cli(args: &[&str]) -> std::process::Output {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_metahandles")).args(args).output().unwrap();
    assert!(out.status.success(), "metahandles {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    out
}

#[test]
fn train_then_eval_through_the_cli_is_deterministic_and_records_metrics() {
    let data = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("eval-chairs");
    if !data.join("manifest.json").exists() {
        synth::import(Kind::Chair, 12, 11, &data, "tests/training.rs").unwrap();
    }
    preprocess(&data, &Settings { points: 512, resolution: 16, mirror_pairs: true, ..Settings::default() }, &|_| {})
        .unwrap();
    let held_out = Dataset::open(&data).unwrap().names(Split::Test).len();
    assert!(held_out >= 2, "the split holds out {held_out} of 12");
    let run = run_dir("run-cli");
    let (data_s, run_s) = (data.to_str().unwrap(), run.to_str().unwrap());
    cli(&[
        "train",
        "--data",
        data_s,
        "-o",
        run_s,
        "--category",
        "chair",
        "--iterations",
        "2",
        "--batch",
        "2",
        "--points",
        "128",
        "--epoch-iterations",
        "7",
        "--handles",
        "6",
    ]);
    let saved = metahandles::train::checkpoint::read_config(&run.join(CHECKPOINT_FILE)).unwrap();
    assert_eq!((saved.iterations, saved.epoch_iterations, saved.handles), (2, 7, 6), "the overrides asked for");
    let model = run.join(MODEL_FILE);
    let model_s = model.to_str().unwrap();

    let eval_of = |model_s: &str, out: &Path, record: bool| {
        let mut args = vec![
            "eval",
            model_s,
            "--data",
            data_s,
            "-o",
            out.to_str().unwrap(),
            "--pairs",
            "6",
            "--variants",
            "2",
            "--sources",
            "3",
            "--sheets",
            "2",
        ];
        if record {
            args.push("--record");
        }
        let run = cli(&args);
        (std::fs::read_to_string(out.join("report.json")).unwrap(), String::from_utf8_lossy(&run.stderr).into_owned())
    };
    let eval = |out: &Path, record: bool| eval_of(model_s, out, record).0;
    let (first, second) = (run_dir("eval-first"), run_dir("eval-second"));
    let report = eval(&first, false);
    assert_eq!(
        report.replace(first.to_str().unwrap(), ""),
        eval(&second, true).replace(second.to_str().unwrap(), ""),
        "same model, data and seed, same report"
    );

    let json: serde_json::Value = serde_json::from_str(&report).unwrap();
    assert_eq!(json["test_shapes"], held_out);
    let td = &json["target_driven"];
    assert_eq!(td["pairs"], 6);
    for key in ["cd_x100", "cd_undeformed_x100", "cotlap_x10"] {
        assert!(td[key].as_f64().unwrap().is_finite() && td[key].as_f64().unwrap() >= 0.0, "{key}: {td}");
    }
    assert!(td["cd_undeformed_x100"].as_f64().unwrap() > 0.0, "distinct chairs are apart");
    let markdown = std::fs::read_to_string(first.join("report.md")).unwrap();
    assert!(markdown.contains("6.28"), "the paper's chair CD is the comparison column:\n{markdown}");
    // COV and MMD are the means of three draws of the variants, with one draw's spread
    let g = &json["generation"];
    assert_eq!(g["draws"], 3);
    let (lo, mmd, hi) = (
        g["mmd_x100_spread"][0].as_f64().unwrap(),
        g["mmd_x100"].as_f64().unwrap(),
        g["mmd_x100_spread"][1].as_f64().unwrap(),
    );
    assert!(lo <= mmd && mmd <= hi, "{g}");
    assert!(markdown.contains("mean of 3 draws"), "{markdown}");
    assert_eq!(json["trained"], serde_json::json!([2, 2]));
    assert!(markdown.contains("Trained 2 of 2 iterations.\n"), "{markdown}");
    // a snapshot of a run still going says so, in the report and on the terminal
    let mut snapshot = Model::load(&model).unwrap();
    snapshot.metadata.extra.insert("training_iterations".into(), "1".into());
    let snapshot_path = run.join("snapshot.safetensors");
    snapshot.save(&snapshot_path).unwrap();
    let out = run_dir("eval-snapshot");
    let (_, stderr) = eval_of(snapshot_path.to_str().unwrap(), &out, false);
    assert!(stderr.contains("is a snapshot at iteration 1 of 2"), "{stderr}");
    let markdown_snapshot = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(markdown_snapshot.contains("Trained 1 of 2 iterations: a snapshot of a run still training."));
    let sheets: Vec<_> = std::fs::read_dir(&first)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with("sheet-"))
        .collect();
    assert_eq!(sheets.len(), 2);
    // the sliders' measures on the procedural held-out shapes (there are no real ones here)
    let groups = json["groups"].as_array().unwrap();
    assert_eq!(groups.len(), 1);
    let procedural = &groups[0];
    assert_eq!(procedural["group"], "procedural");
    assert_eq!(procedural["handles"]["shapes"], held_out);
    let travel = procedural["handles"]["travel_median"].as_f64().unwrap();
    let balance = procedural["handles"]["balance_median"].as_f64().unwrap();
    assert!(travel > 0.0 && travel.is_finite(), "{travel}");
    assert!((0.5 - 1e-6..=1.0).contains(&balance), "balanced ranges by construction: {balance}");
    assert!(markdown.contains("travel, median % of the diagonal"), "{markdown}");
    assert_eq!(json["slider_rule"], serde_json::json!([]), "the naming rule judges on real shapes, and there are none");
    let recorded = Model::load(&model).unwrap().metadata.metrics;
    assert_eq!(serde_json::from_str::<serde_json::Value>(&recorded).unwrap()["target_driven"], *td);
}
