//! Hostile and huge input through the library and the CLI: sizes in model files and options
//! bounded before anything is allocated, models that overflow refused at load, outputs written
//! atomically (a failed write keeps the old file), special files refused without blocking.

mod common;

use common::{data, scratch, small_model, utf8};
use metahandles::nets::{GeneratorConfig, Model, ModelMetadata};
use metahandles::train::{TrainConfig, Trainer};
use metahandles::Error;
use safetensors::tensor::TensorView;
use safetensors::SafeTensors;
use std::collections::HashMap;
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// A copy of the model file at `from` with metadata `changes` and tensors passed through `edit`.
fn doctored(from: &Path, to: &Path, changes: &[(&str, &str)], edit: impl Fn(&str, &mut Vec<u8>)) {
    let bytes = std::fs::read(from).unwrap();
    let (_, header) = SafeTensors::read_metadata(&bytes).unwrap();
    let mut metadata: HashMap<String, String> = header.metadata().clone().unwrap();
    for (k, v) in changes {
        metadata.insert(k.to_string(), v.to_string());
    }
    let st = SafeTensors::deserialize(&bytes).unwrap();
    let tensors: Vec<(String, safetensors::Dtype, Vec<usize>, Vec<u8>)> = st
        .tensors()
        .into_iter()
        .map(|(name, view)| {
            let mut data = view.data().to_vec();
            edit(&name, &mut data);
            (name, view.dtype(), view.shape().to_vec(), data)
        })
        .collect();
    let views: Vec<(String, TensorView)> = tensors
        .iter()
        .map(|(name, dtype, shape, data)| (name.clone(), TensorView::new(*dtype, shape.clone(), data).unwrap()))
        .collect();
    std::fs::write(to, safetensors::serialize(views, Some(metadata)).unwrap()).unwrap();
}

fn load_error(path: &Path) -> String {
    match Model::load(path) {
        Ok(_) => panic!("{} loaded", path.display()),
        Err(e) => {
            assert!(matches!(e, Error::Model { .. }), "{e:?}");
            e.to_string()
        }
    }
}

#[test]
fn model_sizes_are_bounded_and_must_match_the_tensors() {
    let dir = scratch("hostile-model-sizes");
    let model = small_model(&dir);
    let bad = dir.join("bad.safetensors");
    for (key, value, expected) in [
        ("handles", "100000000", "metadata \"handles\" is 100000000, outside 1 to 1024"),
        ("control_points", "1000000000", "metadata \"control_points\" is 1000000000, outside 1 to 10000"),
        ("points", "1000000000000", "metadata \"points\" is 1000000000000, outside 1 to 4194304"),
        ("handles", "5", "metadata says 5 handles, but tensor conv33.weight has shape [12, 512] (3 x handles rows)"),
    ] {
        doctored(&model, &bad, &[(key, value)], |_, _| {});
        let error = load_error(&bad);
        assert!(error.ends_with(expected), "{key} = {value}: {error}");
    }
    // The CLI says the same and exits 1 (it aborted with 614 GB asked for).
    doctored(&model, &bad, &[("handles", "100000000")], |_, _| {});
    let r = Command::new(env!("CARGO_BIN_EXE_metahandles")).arg("model").arg(&bad).output().unwrap();
    assert_eq!(r.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&r.stderr).contains("outside 1 to 1024"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn models_that_overflow_are_refused_at_load() {
    let dir = scratch("hostile-overflow");
    let model = small_model(&dir);
    let bad = dir.join("bad.safetensors");
    doctored(&model, &bad, &[("range_scale", "1e308")], |_, _| {});
    let error = load_error(&bad);
    assert!(
        error.ends_with(
            "its ranges on a test shape are not finite (NaN or infinite): the weights or range_scale overflow"
        ),
        "{error}"
    );
    doctored(&model, &bad, &[], |name, data| {
        if name == "conv33.weight" {
            for chunk in data.chunks_exact_mut(4) {
                chunk.copy_from_slice(&3e38f32.to_le_bytes());
            }
        }
    });
    let error = load_error(&bad);
    assert!(error.contains("on a test shape are not finite"), "{error}");
    // The untouched file loads.
    assert!(Model::load(&model).is_ok());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn init_and_training_sizes_are_bounded() {
    let init = |handles, control_points| {
        Model::init(GeneratorConfig { control_points, handles }, 0, ModelMetadata::default()).err().unwrap().to_string()
    };
    assert_eq!(init(100_000_000, 50), "invalid argument: handles is 100000000: it must be between 1 and 1024");
    assert_eq!(
        init(15, 1_000_000_000),
        "invalid argument: control points is 1000000000: it must be between 1 and 10000"
    );
    let dir = scratch("hostile-train-sizes");
    let open = |config: TrainConfig| Trainer::open(config, &[], ModelMetadata::default(), &dir).err().unwrap();
    let e = open(TrainConfig { batch: 100_000, ..TrainConfig::cpu() });
    assert_eq!(e.to_string(), "invalid argument: the batch is 100000: it must be between 1 and 1024");
    // Within the limits, but past any machine's memory: refused before anything is allocated.
    let e = open(TrainConfig { batch: 1024, points: 1 << 22, ..TrainConfig::cpu() });
    assert!(matches!(e, Error::OutOfMemory(_)), "{e:?}");
    assert!(e.to_string().starts_with("training with batch 1024 and 4194304 points needs about "), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

fn cli(args: &[&str]) -> Output {
    run_with_timeout(Command::new(env!("CARGO_BIN_EXE_metahandles")).args(args))
}

/// Runs a command, failing the test if it has not finished within 60 s (a read that blocks).
fn run_with_timeout(command: &mut Command) -> Output {
    let mut child = command.stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > Duration::from_secs(60) {
            child.kill().unwrap();
            panic!("the command did not finish within 60 s");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

fn stderr(r: &Output) -> String {
    String::from_utf8_lossy(&r.stderr).into_owned()
}

#[test]
fn weights_options_are_bounded() {
    let dir = scratch("hostile-options");
    let out = dir.join("w.npz");
    let mesh = data("meshes/clean/spot.obj");
    let r = cli(&["weights", utf8(&mesh), "-o", utf8(&out), "--points", "1000000000"]);
    assert_eq!(r.status.code(), Some(1));
    assert!(stderr(&r).contains("points is 1000000000: it must be between 1 and 4194304"), "{}", stderr(&r));
    // A resolution whose lattice no machine here holds: refused before it is built, naming the
    // option, the estimate, the free memory and the largest resolution that fits.
    let bunny = data("meshes/clean/bunny.off");
    let r = cli(&["weights", utf8(&bunny), "-o", utf8(&out), "--resolution", "256"]);
    assert_eq!(r.status.code(), Some(1));
    let text = stderr(&r);
    let message = text.lines().find(|l| l.starts_with("error: ")).unwrap_or_default();
    assert!(message.starts_with("error: lattice resolution 256 needs about "), "{text}");
    assert!(message.contains(" GB; this machine has ") && message.contains(" free; use "), "{text}");
    let suggested: usize = message.split("; use ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
    assert!((16..256).contains(&suggested), "{message}");
    assert!(!out.exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_failed_write_keeps_the_old_output_and_says_why() {
    let dir = scratch("hostile-atomic");
    let out = dir.join("w.npz");
    std::fs::write(&out, b"the old weights").unwrap();
    let mesh = data("meshes/clean/spot.obj");
    // A file size limit of 64 blocks: the weights of spot (over 1 MB) cannot be written.
    let r = run_with_timeout(
        Command::new("bash")
            .arg("-c")
            .arg("ulimit -f 64 && exec \"$@\"")
            .arg("bash")
            .arg(env!("CARGO_BIN_EXE_metahandles"))
            .args(["weights", utf8(&mesh), "-o", utf8(&out)])
            .args(["--resolution", "16"]),
    );
    assert_eq!(r.status.code(), Some(1), "{}", stderr(&r));
    let text = stderr(&r);
    assert!(
        text.contains(&format!(
            "error: cannot write {}: the file would be larger than this process may write (its file size limit); the file was left as it was",
            out.display()
        )),
        "{text}"
    );
    assert!(!text.contains("ZipWriter"), "{text}");
    assert_eq!(std::fs::read(&out).unwrap(), b"the old weights");
    let names: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names, vec![std::ffi::OsString::from("w.npz")], "a temporary file was left behind");
    // Without the limit the same command replaces the file.
    let r = cli(&["weights", utf8(&mesh), "-o", utf8(&out), "--resolution", "16"]);
    assert!(r.status.success(), "{}", stderr(&r));
    assert!(std::fs::read(&out).unwrap().starts_with(b"PK"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn special_files_are_refused_without_blocking() {
    let dir = scratch("hostile-special");
    let out = dir.join("w.npz");
    let zero = dir.join("zero.obj");
    std::os::unix::fs::symlink("/dev/zero", &zero).unwrap();
    let fifo = dir.join("pipe.obj");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    for input in [&zero, &fifo] {
        let r = cli(&["weights", utf8(input), "-o", utf8(&out)]);
        assert_eq!(r.status.code(), Some(1));
        assert!(stderr(&r).contains("is not a regular file (a device, pipe or socket): give a file"), "{}", stderr(&r));
    }
    let folder = dir.join("folder.obj");
    std::fs::create_dir_all(&folder).unwrap();
    let r = cli(&["weights", utf8(&folder), "-o", utf8(&out)]);
    assert!(stderr(&r).contains("is a folder"), "{}", stderr(&r));
    let _ = std::fs::remove_dir_all(&dir);
}
