//! Datasets end to end: the Sweet Home 3D importer on the real package files (Debian
//! `sweethome3d-furniture`, installed by `make test`), units and frame against catalog sizes,
//! procedural shapes through preprocessing, determinism, resume, pruning, the face budget,
//! the split, several folders at once, folders of meshes, and bad input.

mod common;

use metahandles::data::frame::Frame;
use metahandles::data::sweethome3d::{self, Category, Selection, DEFAULT_FURNITURE_DIR};
use metahandles::data::{folder, preprocess, Dataset, Manifest, Settings, Split, Status};
use metahandles::geometry::bounding_box;
use metahandles::mesh;
use metahandles::synth::{self, Kind};
use metahandles::Error;
use std::path::{Path, PathBuf};

/// A fresh folder under the system's temp dir, removed when dropped.
struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> TempDir {
        let p = std::env::temp_dir().join(format!("mh-datasets-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).unwrap();
        TempDir(p)
    }

    fn join(&self, rel: &str) -> PathBuf {
        self.0.join(rel)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn furniture() -> &'static Path {
    let dir = Path::new(DEFAULT_FURNITURE_DIR);
    assert!(dir.is_dir(), "{DEFAULT_FURNITURE_DIR} is missing: apt-get install sweethome3d-furniture (make test does)");
    dir
}

/// Small settings: these tests are about the data flow, not the weights.
fn quick() -> Settings {
    Settings { control_points: 20, resolution: 16, points: 512, ..Settings::default() }
}

fn silent(_: &metahandles::data::ShapeEntry) {}

/// A folder of `count` procedural chairs from `seed`, preprocessed with `quick` settings.
fn preprocessed_chairs(tag: &str, count: usize, seed: u64) -> TempDir {
    let out = TempDir::new(tag);
    synth::import(Kind::Chair, count, seed, &out.0, "test").unwrap();
    preprocess(&out.0, &quick(), &silent).unwrap();
    out
}

fn catalog_model(catalog: &str, model_path: &str) -> sweethome3d::CatalogModel {
    let path = furniture().join(catalog);
    sweethome3d::read_catalog(&path).unwrap().into_iter().find(|m| m.model == model_path).unwrap()
}

#[test]
fn the_package_has_the_expected_furniture_with_creators_and_licenses() {
    let mut models = Vec::new();
    for file in sweethome3d::catalog_files(furniture()).unwrap() {
        models.extend(sweethome3d::read_catalog(&file).unwrap());
    }
    assert!(models.len() > 800, "{} models", models.len());
    for (category, at_least) in
        [(Category::Chair, 55), (Category::Table, 40), (Category::Sofa, 15), (Category::Car, 10)]
    {
        let picked: Vec<_> = models.iter().filter(|m| category.matches(m)).collect();
        assert!(picked.len() >= at_least, "{} {:?}", picked.len(), category);
        assert!(picked.iter().all(|m| !m.creator.is_empty() && !m.license.is_empty()), "{category:?}");
        // Each kind is its own: nothing is picked twice.
        for other in Category::ALL.into_iter().filter(|&c| c != category) {
            assert!(picked.iter().all(|m| !other.matches(m)), "{category:?} and {other:?}");
        }
    }
    let osaka = models.iter().find(|m| m.name == "Osaka chair").unwrap();
    assert_eq!(osaka.license, "Public domain");
    assert_eq!(osaka.creator, "Daniliescudsg");
    assert!(models.iter().any(|m| m.license.starts_with("Creative Commons Attribution 3.0")));
}

#[test]
fn catalog_size_in_cm_becomes_the_bounding_box_in_the_dataset_frame() {
    // Scopia's "Chair" is stored turned (modelRotation) and in other units: once placed it is
    // 42 wide (X), 47.4 deep (Y) and 88 high (Z), floor at 0, back towards +Y.
    let model = catalog_model("Scopia.sh3f", "scopia/chair/chair.obj");
    assert!(model.rotation.is_some());
    let zip = furniture().join("Scopia.sh3f");
    let mut archive = zip::ZipArchive::new(std::fs::File::open(&zip).unwrap()).unwrap();
    let raw = sweethome3d::load_model(&mut archive, &zip, &model).unwrap();
    let (lo, hi) = bounding_box(&raw.positions).unwrap();
    let size: Vec<f64> = (0..3).map(|k| hi[k] - lo[k]).collect();
    for (got, want) in size.iter().zip([42.0, 47.4, 88.0]) {
        assert!((got - want).abs() < 1e-9, "{size:?}");
    }
    assert!(lo[2].abs() < 1e-12 && (lo[0] + hi[0]).abs() < 1e-9 && (lo[1] + hi[1]).abs() < 1e-9);
    // In the unit sphere the ratios stay those of the catalog.
    let prepared = mesh::prepare(&raw).unwrap();
    let (nlo, nhi) = bounding_box(&prepared.mesh.vertices).unwrap();
    let n: Vec<f64> = (0..3).map(|k| nhi[k] - nlo[k]).collect();
    assert!((n[0] / n[2] - 42.0 / 88.0).abs() < 1e-9 && (n[1] / n[2] - 47.4 / 88.0).abs() < 1e-9, "{n:?}");
    let radius =
        prepared.mesh.vertices.iter().map(|v| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()).fold(0.0, f64::max);
    assert!((radius - 1.0).abs() < 1e-12);
}

#[test]
fn every_imported_chair_faces_minus_y_and_is_centred_in_x() {
    let out = TempDir::new("chairs");
    let manifest = sweethome3d::import(furniture(), &Selection::Category(Category::Chair), &out.0, "test").unwrap();
    assert!(manifest.shapes.len() >= 55);
    let mut backed = 0;
    for s in &manifest.shapes {
        assert_eq!(s.status, Status::Pending, "{}: {:?}", s.name, s.error);
        let raw = mesh::read(&out.join(&s.mesh)).unwrap();
        let [w, d, h] = s.size.unwrap();
        let (lo, hi) = bounding_box(&raw.positions).unwrap();
        assert!(
            (hi[2] - lo[2] - h).abs() < 1e-6 && (hi[1] - lo[1] - d).abs() < 1e-6 && (hi[0] - lo[0] - w).abs() < 1e-6
        );
        // The top 30% of a chair is its back (or the seat of a stool): behind or over the middle.
        let top: Vec<_> = raw.positions.iter().filter(|p| p[2] > 0.7 * h).collect();
        let y = top.iter().map(|p| p[1]).sum::<f64>() / top.len() as f64 / d;
        let x = top.iter().map(|p| p[0]).sum::<f64>() / top.len() as f64 / w;
        assert!(y > -0.05, "{} ({:?}) leans forwards: {y}", s.name, s.catalog_name);
        assert!(x.abs() < 0.06, "{} is off-centre in X: {x}", s.name);
        backed += usize::from(y > 0.2);
        assert!(s.creator.as_deref().is_some_and(|c| !c.is_empty()) && s.license.is_some());
    }
    assert!(backed >= 40, "only {backed} chairs with the back at +Y");
    let text = std::fs::read_to_string(out.join(&manifest.shapes[0].mesh)).unwrap();
    assert!(text.starts_with("# ") && text.contains("License"), "the mesh file names its license");
}

#[test]
fn sweethome3d_by_name_through_preprocessing_to_shapes() {
    let out = TempDir::new("byname");
    // Two chairs and a table with drawers on one side (not symmetric in X).
    let selection = Selection::Names(vec!["osaka chair".into(), "teck chair".into(), "wooden teak table".into()]);
    sweethome3d::import(furniture(), &selection, &out.0, "test").unwrap();
    let report = preprocess(&out.0, &quick(), &silent).unwrap();
    assert_eq!((report.ready, report.computed, report.failed), (3, 3, 0));
    let symmetric = Settings { max_asymmetry: Some(1.5), ..quick() };
    let report = preprocess(&out.0, &symmetric, &silent).unwrap();
    assert_eq!((report.ready, report.asymmetric, report.computed), (2, 1, 0));
    let data = Dataset::open(&out.0).unwrap();
    let table = data.manifest().shape("sh3d-scopia-wooden-office-teak-table").unwrap();
    assert_eq!(table.status, Status::Asymmetric);
    assert!(table.asymmetry.unwrap() > 2.0, "{:?}", table.asymmetry);
    let mut names = data.names(Split::Train);
    names.extend(data.names(Split::Test));
    names.sort();
    assert_eq!(names, ["sh3d-blendswap-cc-0-osakachair", "sh3d-scopia-silla-teca"]);
    for name in &names {
        let shape = data.load(name).unwrap();
        let entry = data.manifest().shape(name).unwrap();
        let [w, d, h] = entry.size.unwrap();
        let (lo, hi) = bounding_box(&shape.vertices).unwrap();
        assert!(((hi[0] - lo[0]) / (hi[2] - lo[2]) - w / h).abs() < 1e-9, "{name}");
        assert!(((hi[1] - lo[1]) / (hi[2] - lo[2]) - d / h).abs() < 1e-9, "{name}");
        // Normalized: mesh = center + scale * shape.
        assert!((entry.normalization_scale.unwrap() * (hi[2] - lo[2]) - h).abs() < 1e-9);
        assert_eq!(shape.weights.dim(), (shape.vertices.len(), 20));
        assert_eq!(shape.point_weights.dim(), (512, 20));
        assert!(shape.params.is_empty());
        assert_eq!(entry.faces, Some(shape.faces.len()));
        assert!(entry.asymmetry.unwrap() < 1.3, "{name}: asymmetry {:?}", entry.asymmetry);
    }
}

#[test]
fn procedural_shapes_keep_their_geometry_and_parameters() {
    let out = preprocessed_chairs("synth", 6, 11);
    let data = Dataset::open(&out.0).unwrap();
    assert_eq!(data.manifest().category, "chair");
    for index in 0..6 {
        let name = synth::shape_name(Kind::Chair, 11, index);
        let made = synth::generate(Kind::Chair, 11, index);
        let shape = data.load(&name).unwrap();
        let entry = data.manifest().shape(&name).unwrap();
        assert_eq!(shape.params, made.params);
        assert_eq!(entry.params, made.params);
        // Back in cm, every vertex is one the generator made, and its height is the one claimed.
        let (c, s) = (entry.normalization_center.unwrap(), entry.normalization_scale.unwrap());
        let cm: Vec<[f64; 3]> = shape.vertices.iter().map(|v| std::array::from_fn(|k| v[k] * s + c[k])).collect();
        for v in &cm {
            let d = made
                .mesh
                .positions
                .iter()
                .map(|p| (0..3).map(|k| (p[k] - v[k]).abs()).fold(0.0, f64::max))
                .fold(f64::MAX, f64::min);
            assert!(d < 1e-9, "{name}: vertex {v:?} is not the generator's");
        }
        let p = &made.params;
        let top = bounding_box(&cm).unwrap().1[2];
        let tilt = p["back_tilt"].to_radians();
        let claimed = if p["back_height"] > 0.0 {
            p["seat_height"] + p["back_height"] * tilt.cos() + p["back_thickness"] * tilt.sin()
        } else {
            p["seat_height"] + if p["arms"] == 1.0 { p["arm_height"] } else { 0.0 }
        };
        assert!((top - claimed.max(p["seat_height"] + p["arm_height"])).abs() < 1e-9, "{name}: top {top} vs {claimed}");
        assert!(entry.asymmetry.unwrap() < 1.15, "{name}: {:?}", entry.asymmetry);
    }
}

#[test]
fn preprocessing_is_deterministic_and_resumes_from_the_cache() {
    let (a, b) = (TempDir::new("det-a"), TempDir::new("det-b"));
    for dir in [&a, &b] {
        synth::import(Kind::Table, 4, 2, &dir.0, "test").unwrap();
    }
    let first = preprocess(&a.0, &quick(), &silent).unwrap();
    assert_eq!((first.computed, first.cached, first.ready), (4, 0, 4));
    preprocess(&b.0, &quick(), &silent).unwrap();
    let (da, db) = (Dataset::open(&a.0).unwrap(), Dataset::open(&b.0).unwrap());
    for name in da.names(Split::Train).iter().chain(&da.names(Split::Test)) {
        assert_eq!(da.load(name).unwrap(), db.load(name).unwrap(), "{name}");
    }
    // Resume: nothing is computed again, no cache file is rewritten.
    let cache = |n: u64| a.join(&format!("cache/{}.safetensors", synth::shape_name(Kind::Table, 2, n)));
    let stamp = std::fs::metadata(cache(0)).unwrap().modified().unwrap();
    let again = preprocess(&a.0, &quick(), &silent).unwrap();
    assert_eq!((again.computed, again.cached, again.ready), (0, 4, 4));
    assert_eq!(std::fs::metadata(cache(0)).unwrap().modified().unwrap(), stamp);
    // A changed mesh, or a lost cache file, is computed again; only that shape.
    let mesh1 = a.join(&format!("meshes/{}.obj", synth::shape_name(Kind::Table, 2, 1)));
    let text = std::fs::read_to_string(&mesh1).unwrap() + "# edited\n";
    std::fs::write(&mesh1, text).unwrap();
    std::fs::remove_file(cache(2)).unwrap();
    let partial = preprocess(&a.0, &quick(), &silent).unwrap();
    assert_eq!((partial.computed, partial.cached), (2, 2));
    // Other settings: everything again.
    let more = Settings { points: 600, ..quick() };
    assert_eq!(preprocess(&a.0, &more, &silent).unwrap().computed, 4);
    assert_eq!(Dataset::open(&a.0).unwrap().load(&synth::shape_name(Kind::Table, 2, 3)).unwrap().points.len(), 600);
}

#[test]
fn pruning_and_the_face_budget_select_shapes_without_losing_them() {
    let out = preprocessed_chairs("prune", 10, 4);
    let m = Manifest::read(&out.0).unwrap();
    let mut extremes: Vec<f64> = m.shapes.iter().map(|s| s.weight_max.unwrap().max(-s.weight_min.unwrap())).collect();
    extremes.sort_by(f64::total_cmp);
    let limit = (extremes[4] + extremes[5]) / 2.0;
    let pruned = preprocess(&out.0, &Settings { prune_weight_limit: Some(limit), ..quick() }, &silent).unwrap();
    assert_eq!((pruned.pruned, pruned.ready, pruned.computed), (5, 5, 0));
    let data = Dataset::open(&out.0).unwrap();
    let listed: Vec<String> = [data.names(Split::Train), data.names(Split::Test)].concat();
    for s in &data.manifest().shapes {
        let extreme = s.weight_min.unwrap() < -limit || s.weight_max.unwrap() > limit;
        assert_eq!(s.status == Status::Pruned, extreme, "{}", s.name);
        assert_eq!(listed.contains(&s.name), !extreme);
        // Pruned shapes keep their cache: a wider limit brings them back at no cost.
        assert!(data.load(&s.name).is_ok());
    }
    // Face budget, in a fresh folder: shapes over it are not computed at all.
    let fresh = TempDir::new("budget");
    synth::import(Kind::Chair, 10, 4, &fresh.0, "test").unwrap();
    let mut faces: Vec<usize> = m.shapes.iter().map(|s| s.faces.unwrap()).collect();
    faces.sort_unstable();
    let budget = faces[6];
    let under = faces.iter().filter(|&&f| f <= budget).count();
    let report = preprocess(&fresh.0, &Settings { max_faces: Some(budget), ..quick() }, &silent).unwrap();
    assert_eq!((report.computed, report.too_large, report.ready), (under, 10 - under, under));
    assert!(std::fs::read_dir(fresh.join("cache")).unwrap().count() == under);
}

#[test]
fn the_split_is_deterministic_stable_and_seeded() {
    let (small, large) = (TempDir::new("split-s"), TempDir::new("split-l"));
    synth::import(Kind::Table, 8, 1, &small.0, "test").unwrap();
    synth::import(Kind::Table, 20, 1, &large.0, "test").unwrap();
    let settings = Settings { train_fraction: 0.6, ..quick() };
    preprocess(&small.0, &settings, &silent).unwrap();
    preprocess(&large.0, &settings, &silent).unwrap();
    let (s, l) = (Dataset::open(&small.0).unwrap(), Dataset::open(&large.0).unwrap());
    let (train, test) = (l.names(Split::Train), l.names(Split::Test));
    assert_eq!(train.len() + test.len(), 20);
    assert!(train.iter().all(|n| !test.contains(n)));
    assert!(!train.is_empty() && !test.is_empty());
    let mut sorted = train.clone();
    sorted.sort();
    assert_eq!(sorted, train, "names come sorted");
    // Adding shapes moves none: the 8 of the small folder are where they are in the large one.
    assert!(s.names(Split::Train).iter().all(|n| train.contains(n)));
    assert!(s.names(Split::Test).iter().all(|n| test.contains(n)));
    assert_eq!(Dataset::open(&large.0).unwrap().names(Split::Train), train);
    // Another seed, another split.
    preprocess(&large.0, &Settings { split_seed: 1, ..settings }, &silent).unwrap();
    assert_ne!(Dataset::open(&large.0).unwrap().names(Split::Train), train);
}

#[test]
fn several_folders_open_as_one_dataset() {
    let (chairs, tables, other) = (TempDir::new("many-c"), TempDir::new("many-t"), TempDir::new("many-o"));
    synth::import(Kind::Chair, 3, 0, &chairs.0, "test").unwrap();
    synth::import(Kind::Table, 2, 0, &tables.0, "test").unwrap();
    synth::import(Kind::Table, 2, 0, &other.0, "test").unwrap();
    for dir in [&chairs, &tables] {
        preprocess(&dir.0, &quick(), &silent).unwrap();
    }
    preprocess(&other.0, &Settings { points: 256, ..quick() }, &silent).unwrap();
    let both = Dataset::open_many(&[&chairs.0, &tables.0]).unwrap();
    assert_eq!(both.manifest().category, "chair+table");
    assert_eq!(both.manifest().sources.len(), 2);
    let all = [both.names(Split::Train), both.names(Split::Test)].concat();
    assert_eq!(all.len(), 5);
    for name in &all {
        assert_eq!(&both.load(name).unwrap().name, name);
    }
    let twice = Dataset::open_many(&[&tables.0, &tables.0]);
    assert!(matches!(twice, Err(Error::InvalidArgument(m)) if m.contains("in two of the dataset folders")));
    let mixed = Dataset::open_many(&[&chairs.0, &other.0]);
    assert!(matches!(mixed, Err(Error::InvalidArgument(m)) if m.contains("other settings")));

    // A folder of training-only shapes joins one that holds some out; each splits its own way.
    let extra = TempDir::new("many-x");
    synth::import(Kind::Table, 6, 7, &extra.0, "test").unwrap();
    preprocess(&extra.0, &Settings { train_fraction: 1.0, ..quick() }, &silent).unwrap();
    let extra_names = Dataset::open(&extra.0).unwrap().names(Split::Train);
    assert_eq!(extra_names.len(), 6);
    let three = Dataset::open_many(&[&chairs.0, &tables.0, &extra.0]).unwrap();
    assert_eq!(three.names(Split::Test), both.names(Split::Test), "the held-out shapes stay the same");
    let mut train = [both.names(Split::Train), extra_names].concat();
    train.sort();
    assert_eq!(three.names(Split::Train), train);
}

#[test]
fn folders_of_meshes_flat_and_shapenet() {
    let data = common::mesh("clean");
    let out = TempDir::new("flat");
    let m = folder::import(&data, Frame::ZUp, "mixed", &out.0, "test").unwrap();
    assert!(m.shapes.iter().any(|s| s.name == "spot") && m.shapes.iter().any(|s| s.name == "bunny"));
    let spot = m.shapes.iter().find(|s| s.name == "spot").unwrap();
    assert_eq!(mesh::read(&out.join(&spot.mesh)).unwrap(), mesh::read(&data.join("spot.obj")).unwrap());

    // ShapeNet's layout, Y up: (x, y, z) -> (x, -z, y).
    let shapenet = TempDir::new("shapenet-src");
    for id in ["1a2b", "3c4d"] {
        std::fs::create_dir_all(shapenet.join(&format!("{id}/models"))).unwrap();
        std::fs::copy(data.join("spot.obj"), shapenet.join(&format!("{id}/models/model_normalized.obj"))).unwrap();
    }
    let out = TempDir::new("shapenet");
    let m = folder::import(&shapenet.0, Frame::YUp, "cow", &out.0, "test").unwrap();
    assert_eq!(m.shapes.iter().map(|s| s.name.as_str()).collect::<Vec<_>>(), ["1a2b", "3c4d"]);
    let original = mesh::read(&data.join("spot.obj")).unwrap();
    let turned = mesh::read(&out.join(&m.shapes[0].mesh)).unwrap();
    for (p, q) in original.positions.iter().zip(&turned.positions) {
        assert_eq!(*q, [p[0], -p[2], p[1]]);
    }
    let report = preprocess(&out.0, &quick(), &silent).unwrap();
    assert_eq!(report.ready, 2);
}

#[test]
fn bad_input_is_a_clear_error() {
    let empty = TempDir::new("bad");
    assert!(matches!(Dataset::open(&empty.0), Err(Error::Io { .. })));
    std::fs::write(empty.join("manifest.json"), "{ not json").unwrap();
    assert!(matches!(Dataset::open(&empty.0), Err(Error::Parse { .. })));
    // Imported but not preprocessed.
    let pending = TempDir::new("pending");
    synth::import(Kind::Chair, 1, 0, &pending.0, "test").unwrap();
    assert!(matches!(Dataset::open(&pending.0), Err(Error::InvalidArgument(m)) if m.contains("dataset preprocess")));
    // A damaged cache file fails to load with its path, and preprocessing computes it again.
    preprocess(&pending.0, &quick(), &silent).unwrap();
    let name = synth::shape_name(Kind::Chair, 0, 0);
    let cache = pending.join(&format!("cache/{name}.safetensors"));
    let bytes = std::fs::read(&cache).unwrap();
    std::fs::write(&cache, &bytes[..bytes.len() / 2]).unwrap();
    let data = Dataset::open(&pending.0).unwrap();
    match data.load(&name) {
        Err(Error::Parse { path, .. }) => assert!(path.ends_with(".safetensors")),
        other => panic!("expected a parse error, got {:?}", other.map(|s| s.name)),
    }
    assert!(matches!(data.load("nope"), Err(Error::InvalidArgument(_))));
    assert_eq!(preprocess(&pending.0, &quick(), &silent).unwrap().computed, 1);
    assert!(Dataset::open(&pending.0).unwrap().load(&name).is_ok());
    // A mesh that cannot be read fails that shape only, with the reader's message.
    let two = TempDir::new("broken");
    synth::import(Kind::Chair, 2, 0, &two.0, "test").unwrap();
    std::fs::write(two.join(&format!("meshes/{}.obj", synth::shape_name(Kind::Chair, 0, 1))), "v 1 2\n").unwrap();
    let report = preprocess(&two.0, &quick(), &silent).unwrap();
    assert_eq!((report.ready, report.failed), (1, 1));
    let failed = Manifest::read(&two.0).unwrap().shapes.into_iter().find(|s| s.status == Status::Failed).unwrap();
    assert!(failed.error.unwrap().contains("a vertex needs 3 coordinates"));
    // Bad settings and an empty furniture folder.
    assert!(matches!(
        preprocess(&two.0, &Settings { train_fraction: 1.5, ..quick() }, &silent),
        Err(Error::InvalidArgument(_))
    ));
    assert!(
        matches!(sweethome3d::catalog_files(&empty.0), Err(Error::InvalidArgument(m)) if m.contains("apt-get install"))
    );
}

/// Rewrites the cache file at `path` (header and metadata as they were) with tensor `name`'s
/// bytes passed through `edit`.
fn doctor_cache(path: &Path, name: &str, edit: impl Fn(&mut Vec<u8>)) {
    use safetensors::tensor::TensorView;
    let bytes = std::fs::read(path).unwrap();
    let (_, header) = safetensors::SafeTensors::read_metadata(&bytes).unwrap();
    let metadata = header.metadata().clone().unwrap();
    let st = safetensors::SafeTensors::deserialize(&bytes).unwrap();
    let tensors: Vec<(String, safetensors::Dtype, Vec<usize>, Vec<u8>)> = st
        .tensors()
        .into_iter()
        .map(|(n, v)| {
            let mut data = v.data().to_vec();
            if n == name {
                edit(&mut data);
            }
            (n, v.dtype(), v.shape().to_vec(), data)
        })
        .collect();
    let views: Vec<(String, TensorView)> =
        tensors.iter().map(|(n, d, s, b)| (n.clone(), TensorView::new(*d, s.clone(), b).unwrap())).collect();
    std::fs::write(path, safetensors::serialize(views, Some(metadata)).unwrap()).unwrap();
}

#[test]
fn a_folder_with_special_files_named_as_meshes_is_an_error() {
    let spot = common::mesh("clean/spot.obj");
    for odd in ["pipe.obj", "zero.obj", "loop.obj", "gone.obj"] {
        let source = TempDir::new("special-src");
        std::fs::copy(&spot, source.join("spot.obj")).unwrap();
        let path = source.join(odd);
        match odd {
            "pipe.obj" => assert!(std::process::Command::new("mkfifo").arg(&path).status().unwrap().success()),
            "zero.obj" => std::os::unix::fs::symlink("/dev/zero", &path).unwrap(),
            "loop.obj" => std::os::unix::fs::symlink(odd, &path).unwrap(),
            _ => std::os::unix::fs::symlink("nowhere.obj", &path).unwrap(),
        }
        let out = TempDir::new("special");
        // They were skipped: the import went on with spot alone.
        match folder::import(&source.0, Frame::ZUp, "cow", &out.0, "test") {
            Err(Error::InvalidArgument(m)) => {
                assert!(m.contains(odd) && m.contains("is named as a mesh but is not a regular file"), "{m}")
            }
            other => panic!("{odd}: expected an error, got {:?}", other.map(|m| m.shapes.len())),
        }
    }
}

#[test]
fn a_cache_that_lies_is_computed_again_and_named_when_loaded() {
    let out = preprocessed_chairs("lying-cache", 1, 0);
    let name = synth::shape_name(Kind::Chair, 0, 0);
    let cache = out.join(&format!("cache/{name}.safetensors"));
    let good = std::fs::read(&cache).unwrap();
    let nan = |b: &mut Vec<u8>| b[..8].copy_from_slice(&f64::NAN.to_le_bytes());
    let far_index = |b: &mut Vec<u8>| b[..8].copy_from_slice(&1_000_000_000i64.to_le_bytes());
    for (tensor, edit, expected) in [
        ("point_weights", &nan as &dyn Fn(&mut Vec<u8>), "array point_weights holds NaN or infinite values"),
        ("vertices", &nan, "array vertices holds NaN or infinite values"),
        ("control_points", &far_index, "control point index 1000000000 out of range"),
    ] {
        std::fs::write(&cache, &good).unwrap();
        doctor_cache(&cache, tensor, edit);
        // Loading names the file and what is wrong (training said "the loss became NaN").
        match Dataset::open(&out.0).unwrap().load(&name) {
            Err(Error::Parse { path, message }) => {
                assert!(path.ends_with(".safetensors") && message.contains(expected), "{tensor}: {message}")
            }
            other => panic!("{tensor}: expected a parse error, got {:?}", other.map(|s| s.name)),
        }
        // Its header matches, but it was "ready from the cache": now computed again.
        assert_eq!(preprocess(&out.0, &quick(), &silent).unwrap().computed, 1, "{tensor}");
        assert!(Dataset::open(&out.0).unwrap().load(&name).is_ok());
    }
    assert_eq!(preprocess(&out.0, &quick(), &silent).unwrap().computed, 0);
}

#[test]
fn a_folder_is_preprocessed_by_one_run_at_a_time() {
    let out = TempDir::new("locked");
    synth::import(Kind::Chair, 1, 0, &out.0, "test").unwrap();
    // Another run holds the folder (as `dataset preprocess` in another process would).
    let held = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(out.join(metahandles::data::preprocess::LOCK_FILE))
        .unwrap();
    held.lock().unwrap();
    match preprocess(&out.0, &quick(), &silent) {
        Err(Error::InvalidArgument(m)) => assert!(m.starts_with("another `dataset preprocess` is running on "), "{m}"),
        other => panic!("expected an error, got {other:?}"),
    }
    let r = common::cli(&["dataset", "preprocess", out.0.to_str().unwrap()]);
    assert_eq!(r.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&r.stderr).contains("another `dataset preprocess` is running"));
    assert!(!out.join("cache").exists());
    drop(held);
    assert_eq!(preprocess(&out.0, &quick(), &silent).unwrap().ready, 1);
}

#[test]
fn a_manifest_cannot_reach_outside_its_folder() {
    let out = TempDir::new("escape");
    let dir = out.join("a/b/data");
    synth::import(Kind::Chair, 1, 0, &dir, "test").unwrap();
    let escape = out.join("a/escape");
    std::fs::create_dir_all(&escape).unwrap();
    let original = std::fs::read_to_string(dir.join("manifest.json")).unwrap();
    let mesh = dir.join(format!("meshes/{}.obj", synth::shape_name(Kind::Chair, 0, 0)));
    let edit = |name: &str, mesh: &str| {
        let mut json: serde_json::Value = serde_json::from_str(&original).unwrap();
        json["shapes"][0]["name"] = name.into();
        json["shapes"][0]["mesh"] = mesh.into();
        std::fs::write(dir.join("manifest.json"), serde_json::to_string(&json).unwrap()).unwrap();
    };
    let own_mesh = format!("meshes/{}.obj", synth::shape_name(Kind::Chair, 0, 0));
    for (name, mesh_path, expected) in [
        // It read the absolute mesh and wrote a/escape/pwn.safetensors.
        ("../../../escape/pwn", mesh.to_str().unwrap(), "shape name \"../../../escape/pwn\" is not a plain name"),
        ("chair", mesh.to_str().unwrap(), "not a path inside the dataset folder"),
        ("chair", "../../../a/b/data/meshes/x.obj", "not a path inside the dataset folder"),
        ("..", own_mesh.as_str(), "shape name \"..\" is not a plain name"),
    ] {
        edit(name, mesh_path);
        match preprocess(&dir, &quick(), &silent) {
            Err(Error::Parse { message, .. }) => assert!(message.contains(expected), "{name} {mesh_path}: {message}"),
            other => panic!("{name} {mesh_path}: expected a parse error, got {:?}", other.map(|r| r.ready)),
        }
        let r = common::cli(&["dataset", "preprocess", dir.to_str().unwrap()]);
        assert_eq!(r.status.code(), Some(1));
        assert!(String::from_utf8_lossy(&r.stderr).contains(expected), "{}", String::from_utf8_lossy(&r.stderr));
    }
    assert_eq!(std::fs::read_dir(&escape).unwrap().count(), 0, "a file was written outside the folder");
    assert!(!dir.join("cache").exists() || std::fs::read_dir(dir.join("cache")).unwrap().count() == 0);
    // The folder's own manifest still works.
    std::fs::write(dir.join("manifest.json"), &original).unwrap();
    assert_eq!(preprocess(&dir, &quick(), &silent).unwrap().ready, 1);
}

#[test]
fn the_dataset_command_imports_preprocesses_and_resumes() {
    let out = TempDir::new("cli");
    let dir = out.join("synth");
    let run = |args: &[&str]| {
        let o = common::cli(args);
        (o.status.success(), String::from_utf8_lossy(&o.stderr).into_owned())
    };
    let small = ["--control-points", "20", "--resolution", "16", "--points", "256"];
    let d = dir.to_str().unwrap();
    let (ok, err) =
        run(&[&["dataset", "synth", "--kind", "table", "--count", "3", "--seed", "5", "-o", d][..], &small].concat());
    assert!(ok, "{err}");
    assert!(err.contains("3 ready") && err.contains("3 computed"), "{err}");
    let (ok, err) = run(&[&["dataset", "preprocess", d][..], &small].concat());
    assert!(ok && err.contains("0 computed") && err.contains("3 from the cache"), "{err}");
    let data = Dataset::open(&dir).unwrap();
    assert_eq!(data.manifest().sources[0].kind, "synth");
    assert!(data.manifest().sources[0].command.contains("--count 3"));
    assert_eq!(data.load(&synth::shape_name(Kind::Table, 5, 2)).unwrap().points.len(), 256);
    // Errors are messages, not panics.
    let (ok, err) = run(&["dataset", "synth", "--kind", "lamp", "-o", d]);
    assert!(!ok && err.contains("unknown kind \"lamp\""), "{err}");
    let (ok, err) = run(&["dataset", "sweethome3d", "--category", "bed", "-o", d]);
    assert!(!ok && err.contains("unknown category"), "{err}");
}
