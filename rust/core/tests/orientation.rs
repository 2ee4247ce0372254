//! Orientation on real furniture: held-out Sweet Home 3D meshes (tests/data/meshes/furniture,
//! stored Y up as most files are) written into all 24 axis-aligned frames are found back by the
//! shipped models' shape priors; the category check tells a chair from a table; the CLI's
//! --up/--front parse both ways and keep outputs in the file's frame.

use metahandles::mesh;
use metahandles::nets::Model;
use metahandles::orient::evaluate::trials;
use metahandles::orient::{detect, Frame, FrameRequest, Method, ShapePrior};
use ndarray::Array2;
use ndarray_npy::NpzReader;
use std::path::{Path, PathBuf};
use std::process::Command;

fn repo(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(rel)
}

fn furniture(name: &str) -> PathBuf {
    repo(&format!("tests/data/meshes/furniture/{name}.obj"))
}

fn prior(category: &str) -> ShapePrior {
    Model::load_named(category).unwrap().prior.expect("the shipped models carry a shape prior")
}

/// The mesh upright in the models' frame (the files are Y up, front +Z).
fn upright(name: &str) -> (Vec<[f64; 3]>, Vec<[usize; 3]>) {
    let m = mesh::load(&furniture(name)).unwrap().mesh;
    (m.vertices.iter().map(|&v| Frame::Y_UP.to_model(v)).collect(), m.faces)
}

#[test]
fn real_chairs_and_tables_are_found_back_in_all_24_frames() {
    for (name, category) in
        [("chair-teck-scopia", "chair"), ("table-bar-scopia", "table"), ("table-technical-redsymbzone", "table")]
    {
        let (v, f) = upright(name);
        let p = prior(category);
        let t = trials(&v, &f, Some(&p)).unwrap();
        assert_eq!(t.len(), 24);
        let wrong: Vec<String> =
            t.iter().filter(|t| !t.equivalent).map(|t| format!("{} -> {}", t.truth, t.outcome())).collect();
        assert!(wrong.is_empty(), "{name}: {wrong:?}");
        assert!(t.iter().all(|t| t.detection.method == Method::Prior));
    }
}

#[test]
fn the_file_as_stored_is_y_up_and_a_given_axis_is_kept() {
    let m = mesh::load(&furniture("chair-teck-scopia")).unwrap().mesh;
    let p = prior("chair");
    let d = detect(&m.vertices, &m.faces, FrameRequest::AUTO, Some(&p)).unwrap();
    assert_eq!(d.frame, Frame::Y_UP);
    // Up given, front found; both given: taken as given.
    let up_only = FrameRequest::parse("y", "auto").unwrap();
    assert_eq!(detect(&m.vertices, &m.faces, up_only, Some(&p)).unwrap().frame, Frame::Y_UP);
    let both = FrameRequest::parse("-z", "x").unwrap();
    let d = detect(&m.vertices, &m.faces, both, Some(&p)).unwrap();
    assert_eq!(
        (d.frame, d.method),
        (Frame::new(metahandles::orient::Axis::NEG_Z, metahandles::orient::Axis::X).unwrap(), Method::Given)
    );
}

#[test]
fn the_category_check_tells_chairs_from_tables() {
    let looks = |name: &str, category: &str| {
        let (v, f) = upright(name);
        detect(&v, &f, FrameRequest::AUTO, Some(&prior(category))).unwrap().looks_like_category
    };
    assert_eq!(looks("chair-teck-scopia", "chair"), Some(true));
    assert_eq!(looks("chair-teck-scopia", "table"), Some(false));
    assert_eq!(looks("table-technical-redsymbzone", "table"), Some(true));
    assert_eq!(looks("table-technical-redsymbzone", "chair"), Some(false));
}

#[test]
fn priors_round_trip_and_files_without_one_fall_back_to_heuristics() {
    let dir = std::env::temp_dir().join(format!("metahandles-orient-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bare = dir.join("bare.safetensors");
    let mut model = Model::load_named("chair").unwrap();
    let p = model.prior.take().expect("the shipped chair carries a prior");
    model.save(&bare).unwrap();
    let prior_of = |path: &Path| Model::load(path).unwrap().prior;
    assert_eq!(prior_of(&bare), None);
    let m = mesh::load(&furniture("chair-teck-scopia")).unwrap().mesh;
    let d = detect(&m.vertices, &m.faces, FrameRequest::AUTO, None).unwrap();
    assert_eq!((d.method, d.looks_like_category), (Method::Heuristics, None));
    // Saved with the model: read back the same, and the file is the shipped one byte for byte.
    model.prior = Some(p.clone());
    model.save(&bare).unwrap();
    assert_eq!(prior_of(&bare), Some(p.clone()));
    assert_eq!(std::fs::read(&bare).unwrap(), std::fs::read(repo("addon/models/chair.safetensors")).unwrap());
    // Naming handles (saving the model over its file) keeps the prior.
    let names = vec!["h"; model.metadata.handles].join(",");
    let r = cli(&["model".as_ref(), bare.as_os_str(), "--handle-names".as_ref(), names.as_ref()]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert_eq!(prior_of(&bare), Some(p));
}

fn cli(args: &[&std::ffi::OsStr]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_metahandles")).args(args).output().unwrap()
}

#[test]
fn cli_frame_options_parse_both_ways_and_outputs_stay_in_the_file_frame() {
    let dir = std::env::temp_dir().join(format!("metahandles-orient-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mesh_path = furniture("chair-teck-scopia");
    let model = repo("addon/models/chair.safetensors");
    let run = |extra: &[&str], out: &Path| {
        let mut args: Vec<&std::ffi::OsStr> =
            vec!["weights".as_ref(), mesh_path.as_os_str(), "-o".as_ref(), out.as_os_str()];
        args.extend(
            ["--resolution", "12", "--control-points", "20", "--points", "256"].iter().map(std::ffi::OsStr::new),
        );
        args.extend(extra.iter().map(std::ffi::OsStr::new));
        let r = cli(&args);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        let mut npz = NpzReader::new(std::fs::File::open(out).unwrap()).unwrap();
        let get = |npz: &mut NpzReader<std::fs::File>, name: &str| -> Array2<f64> { npz.by_name(name).unwrap() };
        let arrays = (
            get(&mut npz, "vertices"),
            get(&mut npz, "frame_rotation"),
            get(&mut npz, "weights"),
            get(&mut npz, "control_positions"),
        );
        (String::from_utf8_lossy(&r.stderr).to_string(), arrays)
    };
    let (log_eq, given) = run(&["--up", "y", "--front=z"], &dir.join("given.npz"));
    assert!(log_eq.contains("up y, front z (given)"), "{log_eq}");
    let (log_sp, spaced) = run(&["--up", "y", "--front", "-z"], &dir.join("spaced.npz"));
    assert!(log_sp.contains("up y, front -z (given)"), "{log_sp}");
    let (log_auto, auto) = run(&["--model", model.to_str().unwrap()], &dir.join("auto.npz"));
    assert!(log_auto.contains("up y, front z (auto, by the model's shape prior"), "{log_auto}");
    assert!(!log_auto.contains("warning"), "{log_auto}");
    // Same file-frame vertices whatever the frame; the rotation says which frame was used.
    assert_eq!(given.0, spaced.0);
    assert_eq!(given.0, auto.0);
    assert_eq!(given.1, auto.1);
    assert_eq!(given.1, ndarray::arr2(&[[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]));
    assert_ne!(given.1, spaced.1);
    // Linear precision holds in the file's frame: W C0 = V.
    let err = (&auto.2.dot(&auto.3) - &auto.0).iter().fold(0.0f64, |m, x| m.max(x.abs()));
    assert!(err < 1e-8, "{err}");
    // A bad axis is refused by the parser, naming the choices.
    let out = dir.join("bad.npz");
    let r = cli(&[
        "weights".as_ref(),
        mesh_path.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
        "--up".as_ref(),
        "w".as_ref(),
    ]);
    assert!(!r.status.success());
    assert!(String::from_utf8_lossy(&r.stderr).contains("not an axis"));
    let r = cli(&[
        "weights".as_ref(),
        mesh_path.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
        "--up=y".as_ref(),
        "--front=-y".as_ref(),
    ]);
    assert!(String::from_utf8_lossy(&r.stderr).contains("one axis"), "{}", String::from_utf8_lossy(&r.stderr));
}

#[test]
fn the_table_model_warns_on_a_chair() {
    let dir = std::env::temp_dir().join(format!("metahandles-orient-warn-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let r = cli(&[
        "orient".as_ref(),
        "detect".as_ref(),
        furniture("chair-teck-scopia").as_os_str(),
        "--model".as_ref(),
        repo("addon/models/table.safetensors").as_os_str(),
    ]);
    assert!(r.status.success());
    let log = String::from_utf8_lossy(&r.stderr);
    assert!(log.contains("does not look like a table"), "{log}");
}
