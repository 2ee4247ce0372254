//! Fitting real furniture with the shipped models: a self-fit stays put, no fit ends worse than
//! the undeformed source or DeformNet's guess, the learned handles improve on the global ones,
//! and the CLI reports the distance before and after.

use metahandles::data::sweethome3d::{self, Selection, DEFAULT_FURNITURE_DIR};
use metahandles::fit::FitOptions;
use metahandles::geometry::{distance, norm, sub, Vec3};
use metahandles::mesh;
use metahandles::nets::infer::deform;
use metahandles::nets::{FitResult, Model, ShapeInput};
use metahandles::sampling::sample_surface;
use metahandles::weights::{compute_weights, Method, WeightOptions, Weights};
use ndarray::{Array0, Array1};
use ndarray_npy::NpzReader;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

const POINTS: usize = 4096;

/// Two chairs and a table from the Sweet Home 3D furniture package (installed by `make test`),
/// imported once into a scratch folder: their mesh files (Z up, cm). All three are in the
/// training split: the fit's stiffness was chosen on them, never on held-out shapes.
fn furniture() -> &'static Vec<PathBuf> {
    static FILES: OnceLock<Vec<PathBuf>> = OnceLock::new();
    FILES.get_or_init(|| {
        let out = std::env::temp_dir().join(format!("metahandles-fit-{}", std::process::id()));
        let names = vec!["osaka chair".into(), "cafe chair".into(), "round table".into()];
        let manifest = sweethome3d::import(Path::new(DEFAULT_FURNITURE_DIR), &Selection::Names(names), &out, "test")
            .expect("apt-get install sweethome3d-furniture (make test does)");
        let mut files: Vec<PathBuf> = manifest.shapes.iter().map(|s| out.join(&s.mesh)).collect();
        files.sort();
        files
    })
}

fn weights(model: &Model, path: &Path) -> (mesh::PreparedMesh, Weights) {
    let prepared = mesh::load(path).unwrap();
    let options = WeightOptions {
        method: Method::Lattice { resolution: 32 },
        control_points: model.control_point_placement(),
        points: POINTS,
        seed: 0,
    };
    let w = compute_weights(&prepared.mesh, &options).unwrap();
    (prepared, w)
}

fn input(w: &Weights) -> ShapeInput<'_> {
    ShapeInput {
        points: &w.points,
        point_weights: w.point_weights.view(),
        control_positions: &w.control_positions,
        floor_weights: None,
    }
}

fn diagonal(v: &[Vec3]) -> f64 {
    let lo = std::array::from_fn(|d| v.iter().map(|p| p[d]).fold(f64::INFINITY, f64::min));
    let hi = std::array::from_fn(|d| v.iter().map(|p| p[d]).fold(f64::NEG_INFINITY, f64::max));
    norm(sub(hi, lo))
}

fn largest_move(prepared: &mesh::PreparedMesh, w: &Weights, fit: &FitResult) -> f64 {
    let moved = deform(&prepared.mesh.vertices, w.weights.view(), &fit.offsets).unwrap();
    moved.iter().zip(&prepared.mesh.vertices).map(|(a, b)| distance(*a, *b)).fold(0.0, f64::max)
        / diagonal(&prepared.mesh.vertices)
}

#[test]
fn a_self_fit_stays_put() {
    let model = Model::load_named("chair").unwrap();
    for path in &furniture()[..2] {
        let (prepared, w) = weights(&model, path);
        // the same file as target: the CLI and the extension sample it as they sample the source
        let fit = model.fit(input(&w), &w.points).unwrap();
        let largest = fit.coefficients.iter().chain(&fit.global_coefficients).fold(0.0f64, |m, a| m.max(a.abs()));
        assert!(largest < 1e-3, "{}: a coefficient of {largest}", path.display());
        assert!(largest_move(&prepared, &w, &fit) < 0.002, "{}", path.display());
        // a fresh sample of the same surface: the fit follows the sampling noise somewhat (1.1 %
        // of the diagonal on the Osaka chair, measured; the stiffness term halves it); this
        // guards against it growing
        let fresh = sample_surface(&prepared.mesh.vertices, &prepared.mesh.faces, POINTS, 7).unwrap().points;
        let fit = model.fit(input(&w), &fresh).unwrap();
        let moved = largest_move(&prepared, &w, &fit);
        assert!(moved < 0.02, "{}: moved {:.3} % of the diagonal", path.display(), 100.0 * moved);
    }
}

#[test]
fn fits_never_end_worse_than_the_undeformed_source_and_beat_simpler_fits() {
    let model = Model::load_named("chair").unwrap();
    let shapes: Vec<_> = furniture().iter().map(|p| weights(&model, p)).collect();
    let mut learned_gain = 0;
    for (i, (_, src)) in shapes.iter().enumerate() {
        for (j, (_, tar)) in shapes.iter().enumerate() {
            if i == j {
                continue;
            }
            let fit = model.fit(input(src), &tar.points).unwrap();
            let net = model.predict_fit(input(src), &tar.points).unwrap();
            let global =
                model.fit_with(input(src), &tar.points, FitOptions { learned: false, ..Default::default() }).unwrap();
            assert!(
                fit.distance_after <= fit.distance_before,
                "{i}->{j}: {} > {}",
                fit.distance_after,
                fit.distance_before
            );
            assert!(fit.distance_after <= net.distance_after, "{i}->{j}: worse than DeformNet's guess");
            assert!(fit.distance_after <= global.distance_after, "{i}->{j}: worse than the global handles alone");
            assert_eq!(global.coefficients, Array1::<f64>::zeros(model.metadata.handles));
            if fit.distance_after < 0.95 * global.distance_after {
                learned_gain += 1;
            }
            // inside the sliders' hard limits
            for (a, r) in fit.coefficients.iter().zip(fit.ranges.rows()) {
                let (lo, hi) = metahandles::fit::hard_limits(r[0], r[1]);
                assert!(lo <= *a && *a <= hi, "{a} outside [{lo}, {hi}]");
            }
            // deterministic
            let again = model.fit(input(src), &tar.points).unwrap();
            assert_eq!(again.coefficients, fit.coefficients);
            assert_eq!(again.distance_after, fit.distance_after);
        }
    }
    assert!(
        learned_gain >= 4,
        "the fit beat the global handles by 5 % and DeformNet in only {learned_gain} of 6 pairs"
    );
}

#[test]
fn bad_targets_are_clear_errors() {
    let model = Model::load_named("chair").unwrap();
    let (_, w) = weights(&model, &furniture()[0]);
    assert!(model.fit(input(&w), &[]).is_err());
    let nan = vec![[f64::NAN, 0.0, 0.0]; 10];
    let err = model.fit(input(&w), &nan).err().unwrap().to_string();
    assert!(err.contains("finite"), "{err}");
}

#[test]
fn the_cli_fit_reports_the_distance_before_and_after() {
    let dir = std::env::temp_dir().join(format!("metahandles-fit-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (src, tar) = (&furniture()[0], &furniture()[1]);
    let out = dir.join("fit.npz");
    let r = Command::new(env!("CARGO_BIN_EXE_metahandles"))
        .args(["fit".as_ref(), src.as_os_str(), tar.as_os_str(), "-o".as_ref(), out.as_os_str()])
        .current_dir(&dir)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert!(r.status.success(), "{stderr}");
    assert!(stderr.contains("fitted: Chamfer distance"), "{stderr}");
    let mut npz = NpzReader::new(std::fs::File::open(&out).unwrap()).unwrap();
    let before: Array0<f64> = npz.by_name("distance_before").unwrap();
    let after: Array0<f64> = npz.by_name("distance_after").unwrap();
    let global: Array1<f64> = npz.by_name("global_coefficients").unwrap();
    assert!(after[()] < before[()], "{} -> {}", before[()], after[()]);
    assert_eq!(global.len(), 3);
}
