//! `metahandles dataset ...`: import shapes into a dataset folder and preprocess them (control
//! points, weights, samples) into its cache, with a progress bar. See README.md, "Datasets".

use clap::{Args as ClapArgs, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use metahandles::data::frame::Frame;
use metahandles::data::sweethome3d::{self, Category, Selection, DEFAULT_FURNITURE_DIR};
use metahandles::data::{folder, preprocess, Manifest, Settings, ShapeEntry, Status};
use metahandles::synth::{self, Kind};
use metahandles::{Error, Result};
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(ClapArgs)]
pub struct Args {
    #[command(subcommand)]
    command: DatasetCommand,
}

#[derive(Subcommand)]
enum DatasetCommand {
    /// Furniture of the Sweet Home 3D catalogs (Debian package sweethome3d-furniture), by
    /// category or catalog name; cm and Y up are converted to the dataset frame.
    Sweethome3d {
        /// chair (with stools and armchairs), table (with desks), sofa or car.
        #[arg(long, required_unless_present = "name")]
        category: Option<String>,
        /// Catalog names containing this text (repeatable), instead of a category.
        #[arg(long, conflicts_with = "category")]
        name: Vec<String>,
        /// Folder of .sh3f files.
        #[arg(long, default_value = DEFAULT_FURNITURE_DIR)]
        furniture: PathBuf,
        #[arg(short, long)]
        output: PathBuf,
        #[command(flatten)]
        settings: SettingsArgs,
    },
    /// Procedural chairs or tables with known generative parameters.
    Synth {
        /// chair, table (legs, dining height) or table-varied (pedestals, trestles, panel ends,
        /// stretchers; coffee to bar height).
        #[arg(long)]
        kind: String,
        #[arg(long, default_value_t = 200)]
        count: usize,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        #[arg(short, long)]
        output: PathBuf,
        #[command(flatten)]
        settings: SettingsArgs,
    },
    /// Every mesh of a folder (flat, or ShapeNet's <id>/models/model_normalized.obj).
    Folder {
        dir: PathBuf,
        /// z-up (kept as is) or y-up (ShapeNet, Sweet Home 3D: front +Z becomes -Y).
        #[arg(long, default_value = "z-up")]
        frame: String,
        /// Category recorded in the manifest.
        #[arg(long, default_value = "mixed")]
        category: String,
        #[arg(short, long)]
        output: PathBuf,
        #[command(flatten)]
        settings: SettingsArgs,
    },
    /// (Re)preprocess an imported folder: only shapes not cached with these settings are computed.
    Preprocess {
        dir: PathBuf,
        #[command(flatten)]
        settings: SettingsArgs,
    },
}

#[derive(ClapArgs)]
struct SettingsArgs {
    #[arg(long, default_value_t = Settings::default().control_points)]
    control_points: usize,
    /// Lattice cells along the longest side.
    #[arg(long, default_value_t = Settings::default().resolution)]
    resolution: usize,
    /// Surface samples per shape.
    #[arg(long, default_value_t = Settings::default().points)]
    points: usize,
    #[arg(long, default_value_t = 0)]
    sample_seed: u64,
    /// The authors' pruning: drop shapes with a weight outside [-1.5, 1.5].
    #[arg(long)]
    prune: bool,
    /// Pruning bound (implies --prune).
    #[arg(long)]
    prune_limit: Option<f64>,
    /// Skip shapes with more triangles than this.
    #[arg(long)]
    max_faces: Option<usize>,
    /// Leave out shapes further from X symmetry than this (1 is symmetric; try 1.5).
    #[arg(long)]
    max_asymmetry: Option<f64>,
    /// Place the control points in mirror pairs about X = 0 (what models with mirror-symmetric
    /// handles are trained on).
    #[arg(long)]
    mirror_pairs: bool,
    #[arg(long, default_value_t = 0)]
    split_seed: u64,
    /// Fraction of the shapes in the training split.
    #[arg(long, default_value_t = 0.8)]
    train_fraction: f64,
    /// Import only: do not preprocess.
    #[arg(long)]
    no_preprocess: bool,
}

impl SettingsArgs {
    fn settings(&self) -> Settings {
        Settings {
            control_points: self.control_points,
            resolution: self.resolution,
            points: self.points,
            sample_seed: self.sample_seed,
            prune_weight_limit: self.prune_limit.or(if self.prune { Some(1.5) } else { None }),
            max_faces: self.max_faces,
            max_asymmetry: self.max_asymmetry,
            mirror_pairs: self.mirror_pairs,
            split_seed: self.split_seed,
            train_fraction: self.train_fraction,
        }
    }
}

pub fn run(args: Args) -> Result<()> {
    let command = std::env::args().collect::<Vec<_>>().join(" ");
    let (out, settings): (PathBuf, &SettingsArgs) = match &args.command {
        DatasetCommand::Sweethome3d { category, name, furniture, output, settings } => {
            let selection = match category {
                Some(c) => Selection::Category(Category::parse(c).ok_or_else(|| {
                    Error::InvalidArgument(format!("unknown category {c:?}: use chair, table, sofa or car"))
                })?),
                None => Selection::Names(name.clone()),
            };
            let m = sweethome3d::import(furniture, &selection, output, &command)?;
            eprintln!("imported {} models into {}", m.shapes.len(), output.display());
            (output.clone(), settings)
        }
        DatasetCommand::Synth { kind, count, seed, output, settings } => {
            let kind = Kind::parse(kind).ok_or_else(|| {
                Error::InvalidArgument(format!("unknown kind {kind:?}: use chair, table or table-varied"))
            })?;
            let m = synth::import(kind, *count, *seed, output, &command)?;
            eprintln!("generated {} shapes into {}", m.shapes.len(), output.display());
            (output.clone(), settings)
        }
        DatasetCommand::Folder { dir, frame, category, output, settings } => {
            let frame = Frame::parse(frame)
                .ok_or_else(|| Error::InvalidArgument(format!("unknown frame {frame:?}: use z-up or y-up")))?;
            let m = folder::import(dir, frame, category, output, &command)?;
            eprintln!("imported {} meshes into {}", m.shapes.len(), output.display());
            (output.clone(), settings)
        }
        DatasetCommand::Preprocess { dir, settings } => (dir.clone(), settings),
    };
    let preprocess_only = matches!(args.command, DatasetCommand::Preprocess { .. });
    if settings.no_preprocess && !preprocess_only {
        return Ok(());
    }
    run_preprocess(&out, &settings.settings())
}

fn run_preprocess(dir: &Path, settings: &Settings) -> Result<()> {
    let total = Manifest::read(dir)?.shapes.len();
    let bar = ProgressBar::new(total as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} shapes [{elapsed_precise}, ETA {eta}] {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let start = Instant::now();
    let report = preprocess(dir, settings, &|entry: &ShapeEntry| {
        bar.set_message(entry.name.clone());
        bar.inc(1);
    })?;
    bar.finish_and_clear();
    let wall = start.elapsed().as_secs_f64();
    let manifest = Manifest::read(dir)?;
    let mean = if report.computed == 0 { 0.0 } else { report.compute_seconds / report.computed as f64 };
    eprintln!(
        "{}: {} ready, {} pruned, {} over the face budget, {} asymmetric, {} failed; {} computed (mean {:.2} s \
         per shape, wall {:.1} s), {} from the cache",
        dir.display(),
        report.ready,
        report.pruned,
        report.too_large,
        report.asymmetric,
        report.failed,
        report.computed,
        mean,
        wall,
        report.cached
    );
    for s in manifest.shapes.iter().filter(|s| s.status == Status::Failed) {
        eprintln!("  failed: {}: {}", s.name, s.error.as_deref().unwrap_or("?"));
    }
    Ok(())
}
