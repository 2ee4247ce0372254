//! The public CLI of the networks: `handles` and `fit` on a real mesh with a small model file.

mod common;

use common::{cli_in as cli, data};
use metahandles::mesh;
use metahandles::nets::{GeneratorConfig, Model, ModelMetadata};
use ndarray::{Array1, Array2, Array3};
use ndarray_npy::NpzReader;
use std::path::{Path, PathBuf};

fn scratch() -> PathBuf {
    let d = std::env::temp_dir().join(format!("metahandles-nets-cli-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn small_model(dir: &Path) -> PathBuf {
    let meta = ModelMetadata { points: 512, category: "test".into(), ..Default::default() };
    let model = Model::init(GeneratorConfig { control_points: 12, handles: 4 }, 1, meta).unwrap();
    let path = dir.join("small.safetensors");
    model.save(&path).unwrap();
    path
}

#[test]
fn handles_and_fit_write_their_arrays() {
    let dir = scratch();
    let model = small_model(&dir);
    let mesh_path = data("meshes/clean/decimated-knight.off");
    let out = dir.join("handles.npz");
    let r = cli(
        &[
            "handles".as_ref(),
            mesh_path.as_os_str(),
            "--model".as_ref(),
            model.as_os_str(),
            "--resolution".as_ref(),
            "16".as_ref(),
            "-o".as_ref(),
            out.as_os_str(),
        ],
        &dir,
    );
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let mut npz = NpzReader::new(std::fs::File::open(&out).unwrap()).unwrap();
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
    let r = cli(
        &[
            "fit".as_ref(),
            mesh_path.as_os_str(),
            data("meshes/clean/cow.obj").as_os_str(),
            "--model".as_ref(),
            model.as_os_str(),
            "--resolution".as_ref(),
            "16".as_ref(),
            "-o".as_ref(),
            out.as_os_str(),
        ],
        &dir,
    );
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let mut npz = NpzReader::new(std::fs::File::open(&out).unwrap()).unwrap();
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
    let dir = scratch();
    let mesh_path = data("meshes/clean/decimated-knight.off");
    let out = dir.join("x.npz");
    // the default (shipped chair) model, run from a folder that is not the repository
    let r = cli(
        &[
            "handles".as_ref(),
            mesh_path.as_os_str(),
            "--resolution".as_ref(),
            "16".as_ref(),
            "-o".as_ref(),
            out.as_os_str(),
        ],
        &dir,
    );
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let mut npz = NpzReader::new(std::fs::File::open(&out).unwrap()).unwrap();
    let h: Array3<f64> = npz.by_name("handles").unwrap();
    let g: Array3<f64> = npz.by_name("global_handles").unwrap();
    assert_eq!(h.dim(), (15, 50, 3));
    assert_eq!(g.dim(), (4, 50, 3));
    // by name, and a name that is no model lists the ones there are
    let r = cli(
        &[
            "handles".as_ref(),
            mesh_path.as_os_str(),
            "--model".as_ref(),
            "sofa".as_ref(),
            "-o".as_ref(),
            out.as_os_str(),
        ],
        &dir,
    );
    assert!(!r.status.success());
    let msg = String::from_utf8_lossy(&r.stderr);
    assert!(msg.contains("sofa") && msg.contains("chair, table"), "{msg}");
    // a mesh file given as a model
    let r = cli(
        &[
            "handles".as_ref(),
            mesh_path.as_os_str(),
            "--model".as_ref(),
            mesh_path.as_os_str(),
            "-o".as_ref(),
            out.as_os_str(),
        ],
        &dir,
    );
    assert!(!r.status.success());
    assert!(String::from_utf8_lossy(&r.stderr).contains("not a usable metahandles model"));
}
