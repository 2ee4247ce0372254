//! Hostile and huge input through the library and the CLI: sizes in model files and options
//! bounded before anything is allocated, models that overflow refused at load, outputs written
//! atomically (a failed write keeps the old file), special files refused without blocking.

mod common;

use common::{data, repo, scratch, small_model, utf8};
use metahandles::nets::{GeneratorConfig, Model, ModelMetadata};
use metahandles::train::{TrainConfig, Trainer};
use metahandles::Error;
use safetensors::tensor::TensorView;
use safetensors::SafeTensors;
use std::collections::HashMap;
use std::os::unix::fs::FileTypeExt;
use std::os::unix::process::CommandExt;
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
fn a_model_of_many_control_points_loads_in_little_memory() {
    let dir = scratch("hostile-many-controls");
    let model = small_model(&dir);
    let many = dir.join("many.safetensors");
    doctored(&model, &many, &[("control_points", "10000")], |_, _| {});
    // Its load self-test ran on 10000 control points: 20 s and 3.8 GB, an abort under this limit.
    let r = cli_under_ulimit("-v 2000000", &["model", utf8(&many)]);
    assert!(r.status.success(), "{}", stderr(&r));
    assert!(String::from_utf8_lossy(&r.stdout).contains("control points: 10000"));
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
    // Finite but absurd outputs: they loaded, with every handle zero or ranges of 1e22 and 3.5e30.
    doctored(&model, &bad, &[("range_scale", "1e30")], |_, _| {});
    let error = load_error(&bad);
    assert!(error.contains("its ranges reach ") && error.contains("past 4 diagonals"), "{error}");
    for (tensor, value, expected) in [
        ("conv33.weight", 1e30f32, "every meta-handle on a test shape is zero: the weights are out of scale"),
        ("conv71.weight", 1e20, "its ranges reach 3.564e17 on a test shape of diagonal 1.58: past 4 diagonals"),
    ] {
        doctored(&model, &bad, &[], |name, data| {
            if name == tensor {
                for chunk in data.chunks_exact_mut(4) {
                    chunk.copy_from_slice(&value.to_le_bytes());
                }
            }
        });
        let error = load_error(&bad);
        assert!(error.contains(expected), "{value}: {error}");
    }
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

/// The CLI with `args` under `ulimit LIMIT` (a file size or address-space limit of its own).
fn cli_under_ulimit(limit: &str, args: &[&str]) -> Output {
    run_with_timeout(
        Command::new("bash")
            .arg("-c")
            .arg(format!("ulimit {limit} && exec \"$@\""))
            .arg("bash")
            .arg(env!("CARGO_BIN_EXE_metahandles"))
            .args(args),
    )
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
    let r = cli_under_ulimit("-f 64", &["weights", utf8(&mesh), "-o", utf8(&out), "--resolution", "16"]);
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

#[test]
fn eval_counts_are_bounded_and_zero_is_refused() {
    let dir = scratch("hostile-eval-counts");
    let model = Model::load(&small_model(&dir)).unwrap();
    let evaluate = |opts: metahandles::eval::EvalOptions| {
        metahandles::eval::evaluate(&model, "small", &[], &[], &opts, &mut |_, _, _| {}).unwrap_err().to_string()
    };
    let defaults = metahandles::eval::EvalOptions::default;
    // --pairs 0 was evaluated as one pair and reported as "1 pairs"; 1e8 variants aborted.
    for (opts, expected) in [
        (metahandles::eval::EvalOptions { pairs: 0, ..defaults() }, "pairs is 0: it must be between 1 and 10000"),
        (
            metahandles::eval::EvalOptions { pairs: 100_000_000, ..defaults() },
            "pairs is 100000000: it must be between 1 and 10000",
        ),
        (
            metahandles::eval::EvalOptions { variants: 100_000_000, ..defaults() },
            "variants is 100000000: it must be between 1 and 1000",
        ),
        (
            metahandles::eval::EvalOptions { draws: 100_000_000, ..defaults() },
            "draws is 100000000: it must be between 1 and 100",
        ),
    ] {
        assert_eq!(evaluate(opts), format!("invalid argument: {expected}"));
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A binary STL of a fan of `n` triangles around the origin: the centre once per triangle.
fn fan_stl(path: &Path, n: usize) {
    let mut bytes = vec![0u8; 80];
    bytes.extend((n as u32).to_le_bytes());
    let rim = |i: usize| {
        let a = (i % n) as f32 * std::f32::consts::TAU / n as f32;
        [a.cos(), a.sin(), 0.0]
    };
    for i in 0..n {
        // The normal, then the corners.
        for p in [[0.0, 0.0, 1.0], [0.0; 3], rim(i), rim(i + 1)] {
            bytes.extend(p.iter().flat_map(|x: &f32| x.to_le_bytes()));
        }
        bytes.extend([0u8; 2]);
    }
    std::fs::write(path, bytes).unwrap();
}

#[test]
fn a_fan_of_coincident_vertices_loads_in_little_memory() {
    let dir = scratch("hostile-fan");
    let fan = dir.join("fan.stl");
    fan_stl(&fan, 50_000);
    let out = dir.join("fan.png");
    // Every copy of the centre was paired with every earlier one: 1.25e9 pairs, 20 GB, an abort.
    // Under a 4 GB address space the file now previews.
    let r = cli_under_ulimit("-v 4000000", &["preview", utf8(&fan), "-o", utf8(&out), "--size", "64"]);
    assert!(r.status.success(), "{}", stderr(&r));
    let prepared = metahandles::mesh::load(&fan).unwrap();
    assert_eq!(prepared.report.file_vertices, 150_000);
    assert_eq!(prepared.mesh.vertices.len(), 50_001);
    assert_eq!(prepared.mesh.faces.len(), 50_000);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn naming_handles_is_one_write_that_keeps_the_shape_prior() {
    let dir = scratch("hostile-handle-names");
    let path = dir.join("chair.safetensors");
    std::fs::copy(repo().join("addon/models/chair.safetensors"), &path).unwrap();
    let before = std::fs::read(&path).unwrap();
    assert!(Model::load(&path).unwrap().prior.is_some(), "the shipped chair has a shape prior");
    let handles = Model::load(&path).unwrap().metadata.handles;
    // Longer names than the shipped ones, so the named file is larger than the old one.
    let names: Vec<String> =
        (0..handles).map(|i| format!("part{i}-with-a-name-long-enough-to-grow-the-file")).collect();
    let names = names.join(",");
    let limit = before.len() as u64;
    // A file size limit of the file's own size: the model without its prior fits, the named
    // model with it does not. Written in two steps, the first replaced the file and the second
    // failed, losing the prior while saying the file was left as it was.
    let mut command = Command::new(env!("CARGO_BIN_EXE_metahandles"));
    command.args(["model", utf8(&path), "--handle-names", &names]);
    // SAFETY: setrlimit between fork and exec touches nothing of the parent's.
    unsafe {
        command.pre_exec(move || {
            let rlimit = libc::rlimit { rlim_cur: limit, rlim_max: limit };
            if libc::setrlimit(libc::RLIMIT_FSIZE, &rlimit) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    let r = run_with_timeout(&mut command);
    assert_eq!(r.status.code(), Some(1), "{}", stderr(&r));
    assert!(stderr(&r).contains("the file was left as it was"), "{}", stderr(&r));
    assert!(std::fs::read(&path).unwrap() == before, "the model file changed");
    let names_left: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names_left, vec![std::ffi::OsString::from("chair.safetensors")], "a temporary file was left");
    // Without the limit the handles are named and the prior stays.
    let r = cli(&["model", utf8(&path), "--handle-names", &names]);
    assert!(r.status.success(), "{}", stderr(&r));
    assert_eq!(
        Model::load(&path).unwrap().metadata.handle_names().unwrap()[0],
        "part0-with-a-name-long-enough-to-grow-the-file"
    );
    assert!(Model::load(&path).unwrap().prior.is_some());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn memory_checks_read_the_process_limit() {
    let dir = scratch("hostile-ulimit");
    let out = dir.join("w.npz");
    let bunny = data("meshes/clean/bunny.off");
    // Under a 2 GB address space, a resolution the machine has memory for (about 6 GB) aborted:
    // the check read the machine's free memory only. Now refused, naming the limit and a
    // resolution that fits.
    let r = cli_under_ulimit("-v 2000000", &["weights", utf8(&bunny), "-o", utf8(&out), "--resolution", "112"]);
    let text = stderr(&r);
    assert_eq!(r.status.code(), Some(1), "{text}");
    let message = text.lines().find(|l| l.starts_with("error: ")).unwrap_or_default();
    assert!(message.starts_with("error: lattice resolution 112 needs about "), "{text}");
    assert!(message.contains("; this process's memory limit (ulimit -v or its cgroup) leaves it "), "{text}");
    let suggested: usize = message.split("; use ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
    assert!((16..112).contains(&suggested), "{message}");
    assert!(!out.exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// The temporary files in `dir`.
fn temporaries(dir: &Path) -> Vec<String> {
    let names =
        std::fs::read_dir(dir).unwrap().filter_map(|e| e.ok()).map(|e| e.file_name().to_string_lossy().into_owned());
    names.filter(|n| n.ends_with(".tmp")).collect()
}

#[test]
fn an_interrupted_write_removes_its_temporary_file() {
    let dir = scratch("hostile-sigint");
    let out = dir.join("w.npz");
    let mesh = data("meshes/clean/bunny.off");
    // Caught while its output is being written (stopped as soon as the temporary file appears,
    // then interrupted), the CLI left a 60 MB .w.npz.PID.N.tmp behind: now it removes it, keeps
    // the old output and exits 130 as shells expect. A run that finished before it was caught
    // proves nothing, so it is tried again.
    for _ in 0..20 {
        std::fs::write(&out, b"the old weights").unwrap();
        let mut child = Command::new(env!("CARGO_BIN_EXE_metahandles"))
            .args(["weights", utf8(&mesh), "-o", utf8(&out), "--resolution", "24", "--points", "200000"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let pid = child.id() as libc::pid_t;
        let start = Instant::now();
        while temporaries(&dir).is_empty() && child.try_wait().unwrap().is_none() {
            assert!(start.elapsed() < Duration::from_secs(60), "no output was written within 60 s");
        }
        // SAFETY: signals to the child this test started and has not reaped.
        unsafe { libc::kill(pid, libc::SIGSTOP) };
        let caught = !temporaries(&dir).is_empty();
        unsafe {
            libc::kill(pid, libc::SIGINT);
            libc::kill(pid, libc::SIGCONT);
        }
        let status = child.wait().unwrap();
        if !caught || status.success() {
            continue;
        }
        assert_eq!(status.code(), Some(130), "{status:?}");
        assert_eq!(temporaries(&dir), Vec::<String>::new(), "the temporary file was left");
        assert_eq!(std::fs::read(&out).unwrap(), b"the old weights");
        let _ = std::fs::remove_dir_all(&dir);
        return;
    }
    panic!("no run was caught while writing");
}

#[test]
fn outputs_onto_devices_and_links_through_the_cli() {
    let dir = scratch("hostile-outputs");
    let mesh = data("meshes/clean/spot.obj");
    // A link to /dev/null and a FIFO were replaced by regular files (as root, /dev/null itself).
    let null = dir.join("null.npz");
    std::os::unix::fs::symlink("/dev/null", &null).unwrap();
    let fifo = dir.join("pipe.npz");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    for target in [&null, &fifo] {
        let r = cli(&["weights", utf8(&mesh), "-o", utf8(target), "--resolution", "16"]);
        assert_eq!(r.status.code(), Some(1), "{}", stderr(&r));
        assert!(stderr(&r).contains("is not a regular file (a device, pipe or socket)"), "{}", stderr(&r));
    }
    assert!(std::fs::symlink_metadata(&null).unwrap().file_type().is_symlink());
    assert!(std::fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo());
    // A link to a file: the file is written, the link stays.
    let real = dir.join("real.npz");
    std::fs::write(&real, b"old").unwrap();
    let link = dir.join("link.npz");
    std::os::unix::fs::symlink("real.npz", &link).unwrap();
    let r = cli(&["weights", utf8(&mesh), "-o", utf8(&link), "--resolution", "16"]);
    assert!(r.status.success(), "{}", stderr(&r));
    assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
    assert!(std::fs::read(&real).unwrap().starts_with(b"PK"));
    let _ = std::fs::remove_dir_all(&dir);
}
