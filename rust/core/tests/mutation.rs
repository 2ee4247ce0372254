//! Mutation test: damaged copies of real files (bit flips, truncations, size fields set to huge
//! values) through the mesh readers and the model loader. Every case must end in Ok or a clean
//! Err, never a panic, and within a bounded address space (a huge allocation would abort the
//! process and fail the test). Fixed seed, so a failure names a case that can be replayed;
//! cargo-fuzz (rust/fuzz) stays for long runs by hand.

use metahandles::mesh;
use metahandles::nets::{GeneratorConfig, Model, ModelMetadata};
use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};

const SEED: u64 = 13;
/// Cases per mesh file and for the model file.
const MESH_CASES: usize = 220;
const MODEL_CASES: usize = 160;
/// Mesh files up to this size (the larger ones add time, not new structure).
const MAX_MESH_BYTES: u64 = 70_000;
/// Address space of the whole test process; the cases' own data are a few MB.
const ADDRESS_SPACE: u64 = 8 << 30;
/// Peak resident memory the whole run may reach.
const MAX_RESIDENT_MB: u64 = 1500;

fn data() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/data")
}

fn mesh_files() -> Vec<PathBuf> {
    let mut files = Vec::new();
    for folder in ["meshes/clean", "meshes/hard", "meshes/bad", "meshes/gltf", "tets"] {
        for entry in std::fs::read_dir(data().join(folder)).unwrap() {
            let path = entry.unwrap().path();
            let extension = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
            let known = ["obj", "off", "ply", "stl", "gltf", "glb", "mesh"].contains(&extension.as_str());
            if known && std::fs::metadata(&path).unwrap().len() <= MAX_MESH_BYTES {
                files.push(path);
            }
        }
    }
    files.sort();
    files
}

#[derive(Debug, Clone, Copy)]
enum Mutation {
    BitFlips,
    Truncate,
    HugeNumber,
    HugeWord,
}

/// Values a hostile or damaged size field takes.
const HUGE_TEXT: [&str; 7] =
    ["4294967295", "18446744073709551615", "99999999999999999999", "1000000000", "2147483648", "-1", "1e308"];
const HUGE_WORDS: [u32; 4] = [u32::MAX, 0x7FFF_FFFF, 0x1000_0000, 0x8000_0000];

/// A damaged copy of `bytes`; `hot` is the prefix where the structure lives (a header), which
/// bit flips and huge words favour.
fn mutate(bytes: &[u8], hot: usize, mutation: Mutation, rng: &mut impl Rng) -> Vec<u8> {
    let mut out = bytes.to_vec();
    if out.is_empty() {
        return out;
    }
    let position = |rng: &mut dyn FnMut() -> f64, len: usize| -> usize {
        let range = if rng() < 0.7 { hot.clamp(1, len) } else { len };
        ((rng() * range as f64) as usize).min(len - 1)
    };
    match mutation {
        Mutation::BitFlips => {
            for _ in 0..rng.random_range(1..=8) {
                let at = position(&mut || rng.random::<f64>(), out.len());
                out[at] ^= 1 << rng.random_range(0..8);
            }
        }
        Mutation::Truncate => out.truncate(rng.random_range(0..out.len())),
        Mutation::HugeNumber => {
            // A run of ASCII digits (a count, an index, a length in a text header) made huge.
            let scan = &bytes[..bytes.len().min(1 << 16)];
            let runs: Vec<(usize, usize)> = scan
                .iter()
                .enumerate()
                .filter(|&(i, b)| b.is_ascii_digit() && (i == 0 || !scan[i - 1].is_ascii_digit()))
                .map(|(i, _)| (i, scan[i..].iter().take_while(|b| b.is_ascii_digit()).count()))
                .collect();
            if let Some(&(start, len)) = runs.get(rng.random_range(0..runs.len().max(1))) {
                let huge = HUGE_TEXT[rng.random_range(0..HUGE_TEXT.len())].as_bytes();
                out.splice(start..start + len, huge.iter().copied());
            }
        }
        Mutation::HugeWord => {
            // A binary length or count (STL triangles, GLB chunk lengths, a safetensors header
            // length) made huge.
            let word = HUGE_WORDS[rng.random_range(0..HUGE_WORDS.len())].to_le_bytes();
            let at = 4 * (position(&mut || rng.random::<f64>(), out.len()) / 4);
            for (k, b) in word.iter().enumerate() {
                if let Some(slot) = out.get_mut(at + k) {
                    *slot = *b;
                }
            }
        }
    }
    out
}

const MUTATIONS: [Mutation; 4] = [Mutation::BitFlips, Mutation::Truncate, Mutation::HugeNumber, Mutation::HugeWord];

/// Runs `case`; a panic is recorded with what reproduces it.
fn guarded(failures: &mut Vec<String>, label: String, case: impl FnOnce()) {
    if catch_unwind(AssertUnwindSafe(case)).is_err() {
        failures.push(label);
    }
}

fn limit_address_space() {
    let limit = libc::rlimit { rlim_cur: ADDRESS_SPACE, rlim_max: ADDRESS_SPACE };
    // SAFETY: setrlimit only reads the struct.
    assert_eq!(unsafe { libc::setrlimit(libc::RLIMIT_AS, &limit) }, 0);
}

fn peak_resident_mb() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    let line = status.lines().find(|l| l.starts_with("VmHWM:")).unwrap();
    line.split_whitespace().nth(1).unwrap().parse::<u64>().unwrap() / 1024
}

#[test]
fn damaged_meshes_and_models_end_in_ok_or_a_clean_error() {
    limit_address_space();
    let mut rng = ChaCha8Rng::seed_from_u64(SEED);
    let mut failures = Vec::new();
    let (mut ok, mut errors) = (0usize, 0usize);
    let scratch = std::env::temp_dir().join(format!("metahandles-mutation-{}", std::process::id()));
    std::fs::create_dir_all(&scratch).unwrap();
    // The .gltf fixture's external buffer, beside the damaged copies.
    std::fs::copy(data().join("meshes/gltf/two_nodes.bin"), scratch.join("two_nodes.bin")).unwrap();

    let files = mesh_files();
    assert!(files.len() >= 25, "{} mesh files", files.len());
    for file in &files {
        let bytes = std::fs::read(file).unwrap();
        let name = file.file_name().unwrap().to_string_lossy().into_owned();
        let target = scratch.join(&name);
        let hot = if name.ends_with(".glb") || name.ends_with(".stl") { 128 } else { 512 };
        for i in 0..MESH_CASES {
            let mutation = MUTATIONS[i % MUTATIONS.len()];
            let damaged = mutate(&bytes, hot, mutation, &mut rng);
            std::fs::write(&target, &damaged).unwrap();
            guarded(&mut failures, format!("{name} case {i} ({mutation:?})"), || {
                let result = if name.ends_with(".mesh") {
                    mesh::read_medit(&target).map(|_| ())
                } else {
                    mesh::read(&target).and_then(|raw| mesh::prepare(&raw)).map(|_| ())
                };
                match result {
                    Ok(()) => ok += 1,
                    Err(e) => {
                        assert!(!e.to_string().is_empty());
                        errors += 1;
                    }
                }
            });
        }
    }

    let model = Model::init(GeneratorConfig { control_points: 16, handles: 4 }, 1, ModelMetadata::default()).unwrap();
    let model_path = scratch.join("model.safetensors");
    model.save(&model_path).unwrap();
    let bytes = std::fs::read(&model_path).unwrap();
    let header = 8 + u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    let target = scratch.join("damaged.safetensors");
    for i in 0..MODEL_CASES {
        let mutation = MUTATIONS[i % MUTATIONS.len()];
        let damaged = mutate(&bytes, header, mutation, &mut rng);
        std::fs::write(&target, &damaged).unwrap();
        guarded(&mut failures, format!("model case {i} ({mutation:?})"), || match Model::load(&target) {
            Ok(_) => ok += 1,
            Err(_) => errors += 1,
        });
    }
    let _ = std::fs::remove_dir_all(&scratch);

    assert!(failures.is_empty(), "{} cases panicked: {failures:?}", failures.len());
    let total = files.len() * MESH_CASES + MODEL_CASES;
    assert_eq!(ok + errors, total);
    // The mutations must reach the readers' error paths, and leave some files readable.
    assert!(errors > total / 4 && ok > total / 20, "{ok} ok, {errors} errors");
    let peak = peak_resident_mb();
    assert!(peak < MAX_RESIDENT_MB, "peak resident memory {peak} MB");
    eprintln!("{total} damaged files: {ok} read, {errors} refused with an error; peak {peak} MB");
}
