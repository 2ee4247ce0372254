//! The public CLI of the networks: `handles` and `fit` on a real mesh with a small model file.

mod common;

use common::{cli_in as cli, data, scratch, small_model, utf8};
use metahandles::mesh;
use ndarray::{Array1, Array2, Array3};
use ndarray_npy::NpzReader;
use std::path::Path;

/// The CLI run with `args` and `-o out` in `cwd`, which must succeed; the arrays it wrote.
fn run_to_npz(args: &[&str], out: &Path, cwd: &Path) -> NpzReader<std::fs::File> {
    let r = cli(&[args, &["-o", utf8(out)]].concat(), cwd);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    NpzReader::new(std::fs::File::open(out).unwrap()).unwrap()
}

#[test]
fn handles_and_fit_write_their_arrays() {
    let dir = scratch("nets-cli-arrays");
    let model = small_model(&dir);
    let mesh_path = data("meshes/clean/decimated-knight.off");
    let out = dir.join("handles.npz");
    let mut npz = run_to_npz(&["handles", utf8(&mesh_path), "--model", utf8(&model), "--resolution", "16"], &out, &dir);
    let h: Array3<f64> = npz.by_name("handles").unwrap();
    let ranges: Array2<f64> = npz.by_name("ranges").unwrap();
    let w: Array2<f64> = npz.by_name("weights").unwrap();
    assert_eq!(h.dim(), (4, 12, 3));
    assert_eq!(ranges.dim(), (4, 2));
    assert_eq!(w.ncols(), 12);
    for j in 0..4 {
        let norm: f64 = h.index_axis(ndarray::Axis(0), j).iter().map(|x| x * x).sum::<f64>().sqrt();
        assert!((norm - 1.0).abs() < 1e-5);
    }

    let out = dir.join("fit.npz");
    let cow = data("meshes/clean/cow.obj");
    let fit = ["fit", utf8(&mesh_path), utf8(&cow), "--model", utf8(&model), "--resolution", "16"];
    let mut npz = run_to_npz(&fit, &out, &dir);
    let a: Array1<f64> = npz.by_name("coefficients").unwrap();
    let v: Array2<f64> = npz.by_name("deformed_vertices").unwrap();
    let h2: Array3<f64> = npz.by_name("handles").unwrap();
    assert_eq!(a.len(), 4);
    assert_eq!(h2, h);
    let raw = mesh::read(&mesh_path).unwrap();
    assert_eq!(v.dim(), (raw.positions.len(), 3));
    // a small deformation of the file's own vertices, in the file's units
    let moved = v
        .rows()
        .into_iter()
        .zip(&raw.positions)
        .map(|(r, p)| (0..3).map(|d| (r[d] - p[d]).abs()).fold(0.0, f64::max))
        .fold(0.0, f64::max);
    let size = raw.positions.iter().flat_map(|p| p.iter()).fold(0.0f64, |m, x| m.max(x.abs()));
    assert!(moved.is_finite() && moved < size, "moved {moved}, size {size}");
}

#[test]
fn shipped_models_by_name_from_any_folder_and_bad_models_are_clear_errors() {
    let dir = scratch("nets-cli-names");
    let mesh_path = data("meshes/clean/decimated-knight.off");
    let out = dir.join("x.npz");
    // the default (shipped chair) model, run from a folder that is not the repository
    let mut npz = run_to_npz(&["handles", utf8(&mesh_path), "--resolution", "16"], &out, &dir);
    let h: Array3<f64> = npz.by_name("handles").unwrap();
    let g: Array3<f64> = npz.by_name("global_handles").unwrap();
    assert_eq!(h.dim(), (12, 50, 3));
    assert_eq!(g.dim(), (3, 50, 3));
    // by name, and a name that is no model lists the ones there are
    let r = cli(&["handles", utf8(&mesh_path), "--model", "sofa", "-o", utf8(&out)], &dir);
    assert!(!r.status.success());
    let msg = String::from_utf8_lossy(&r.stderr);
    assert!(msg.contains("sofa") && msg.contains("chair, table"), "{msg}");
    // a mesh file given as a model
    let r = cli(&["handles", utf8(&mesh_path), "--model", utf8(&mesh_path), "-o", utf8(&out)], &dir);
    assert!(!r.status.success());
    assert!(String::from_utf8_lossy(&r.stderr).contains("not a usable metahandles model"));
}

#[test]
fn drop_unused_writes_the_sliders_alone_and_they_predict_as_before() {
    let dir = scratch("nets-cli-drop-unused");
    let full = common::repo().join("addon/models/table.safetensors");
    let names = metahandles::nets::Model::load(&full).unwrap().metadata.handle_names().unwrap();
    let kept: Vec<usize> = (0..names.len()).filter(|&j| names[j] != "unused").collect();
    assert!(!kept.is_empty() && kept.len() < names.len(), "{names:?}");
    let reduced = dir.join("table-sliders.safetensors");
    let r = cli(&["model", utf8(&full), "--drop-unused", "-o", utf8(&reduced)], &dir);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(utf8_out(&r).contains(&format!("handles: {},", kept.len())), "{}", utf8_out(&r));
    let model = metahandles::nets::Model::load(&reduced).unwrap();
    assert_eq!(model.metadata.handle_names().unwrap(), kept.iter().map(|&j| names[j].clone()).collect::<Vec<_>>());
    // the orientation prior rides along
    let prior = |path: &Path| metahandles::nets::Model::load(path).unwrap().prior;
    assert_eq!(prior(&reduced), prior(&full));
    assert!(prior(&full).is_some());

    // on a real table, the reduced model's handles and ranges are the full one's kept rows
    let mesh_path = common::mesh("furniture/table-bar-scopia.obj");
    let handles = |model: &Path, name: &str| {
        let out = dir.join(name);
        let mut npz =
            run_to_npz(&["handles", utf8(&mesh_path), "--model", utf8(model), "--resolution", "16"], &out, &dir);
        let h: Array3<f64> = npz.by_name("handles").unwrap();
        let ranges: Array2<f64> = npz.by_name("ranges").unwrap();
        (h, ranges)
    };
    let ((h, ranges), (h_kept, ranges_kept)) = (handles(&full, "full.npz"), handles(&reduced, "kept.npz"));
    assert_eq!(h_kept.dim().0, kept.len());
    for (i, &j) in kept.iter().enumerate() {
        let diff = (&h.index_axis(ndarray::Axis(0), j) - &h_kept.index_axis(ndarray::Axis(0), i)).mapv(f64::abs);
        assert!(diff.iter().all(|&x| x < 1e-6), "handle {j}");
        assert!((&ranges.row(j) - &ranges_kept.row(i)).iter().all(|x| x.abs() < 1e-6), "range {j}");
    }

    // without names there is nothing to tell which handles go, and --drop-unused needs -o
    let r = cli(&["model", utf8(&small_model(&dir)), "--drop-unused", "-o", utf8(&dir.join("x.safetensors"))], &dir);
    assert!(!r.status.success());
    assert!(String::from_utf8_lossy(&r.stderr).contains("names no handles"), "{}", String::from_utf8_lossy(&r.stderr));
    let r = cli(&["model", utf8(&full), "--drop-unused"], &dir);
    assert!(!r.status.success() && String::from_utf8_lossy(&r.stderr).contains("--output"));
}

fn utf8_out(r: &std::process::Output) -> String {
    String::from_utf8_lossy(&r.stdout).into_owned()
}
