//! The models shipped with the extension (addon/models/): each is trained to its preset's end,
//! records how it was made and how it scored, names every handle, and predicts usable ranges on
//! new shapes of its category through the CLI.

mod common;

use metahandles::nets::Model;
use metahandles::synth::{self, Kind};
use ndarray::Array2;
use ndarray_npy::NpzReader;
use std::ffi::OsStr;
use std::path::PathBuf;

fn models() -> Vec<PathBuf> {
    let dir = common::repo().join("addon/models");
    let mut found: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "safetensors"))
        .collect();
    found.sort();
    found
}

#[test]
fn shipped_models_are_trained_scored_and_named() {
    let found = models();
    let stems: Vec<String> = found.iter().map(|p| p.file_stem().unwrap().to_string_lossy().into_owned()).collect();
    assert!(stems.contains(&"chair".to_string()) && stems.contains(&"table".to_string()), "{stems:?}");
    for (path, stem) in found.iter().zip(&stems) {
        let model = Model::load(path).unwrap();
        let m = &model.metadata;
        assert_eq!(&m.category, stem);
        assert!(
            m.training_command.starts_with("metahandles train ")
                && m.training_command.contains(&format!("--category {stem}")),
            "{}",
            m.training_command
        );
        assert!(
            m.training_data.contains(&format!("sh3d-{stem}")) && m.training_data.contains(&format!("synth-{stem}")),
            "{}",
            m.training_data
        );
        let config: serde_json::Value = serde_json::from_str(&m.extra["training_config"]).unwrap();
        assert_eq!(
            m.extra["training_iterations"],
            config["iterations"].to_string(),
            "{stem} is trained to its preset's end"
        );

        let metrics: serde_json::Value = serde_json::from_str(&m.metrics).unwrap();
        let td = &metrics["target_driven"];
        let (cd, cd0) = (td["cd_x100"].as_f64().unwrap(), td["cd_undeformed_x100"].as_f64().unwrap());
        assert!(cd < cd0, "{stem}: the fits must beat the undeformed source ({cd} vs {cd0})");
        assert_eq!(metrics["motions"].as_array().unwrap().len(), m.handles);

        let names: Vec<String> = serde_json::from_str(&m.extra["handle_names"]).unwrap();
        assert_eq!(names.len(), m.handles);
        assert!(names.iter().all(|n| !n.trim().is_empty() && !n.starts_with("handle ")), "{stem}: {names:?}");
    }
}

#[test]
fn shipped_models_give_every_named_handle_a_range_around_the_rest_shape() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("shipped-models");
    for (kind, name) in [(Kind::Chair, "chair"), (Kind::Table, "table")] {
        // shapes the models never saw: another seed than the training sets'
        let shapes = dir.join(name);
        let manifest = synth::import(kind, 3, 99, &shapes, "tests/shipped_models.rs").unwrap();
        let path = models().into_iter().find(|p| p.file_stem().is_some_and(|s| s == name)).unwrap();
        let names: Vec<String> =
            serde_json::from_str(&Model::load(&path).unwrap().metadata.extra["handle_names"]).unwrap();
        for entry in &manifest.shapes {
            let out = dir.join(format!("{}.npz", entry.name));
            let mesh = shapes.join(&entry.mesh);
            let r = common::cli(&[
                OsStr::new("handles"),
                mesh.as_os_str(),
                "--model".as_ref(),
                path.as_os_str(),
                "-o".as_ref(),
                out.as_os_str(),
            ]);
            assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
            let ranges: Array2<f64> =
                NpzReader::new(std::fs::File::open(&out).unwrap()).unwrap().by_name("ranges").unwrap();
            for (row, handle) in ranges.rows().into_iter().zip(&names) {
                if handle != "unused" {
                    assert!(
                        row[0] < 0.0 && row[1] > 0.0 && row[1] - row[0] > 0.02,
                        "{name} {}: {handle} has range {row}",
                        entry.name
                    );
                }
            }
        }
    }
}
