//! `metahandles orient`: the frame detector on its own.
//! - `detect MESH --model NAME|FILE`: the frame of a mesh file and whether it looks like the model's
//!   category.
//! - `prior MODEL --data DIR... [--other DIR...]`: store the model's shape prior (descriptors of
//!   the training splits of DIR) in the model file, with the category threshold calibrated on
//!   the held-out splits of DIR against every shape of the --other folders.
//! - `bench --model NAME|FILE --data DIR...`: each held-out shape written in all 24 frames and
//!   detected back, per folder: exact and up-to-symmetry accuracy, with the prior and with the
//!   heuristics; the category distances against --other folders.

use crate::frame_args::{report, FrameArgs, Judge};
use clap::ValueEnum;
use metahandles::data::{Dataset, Shape, Split};
use metahandles::mesh;
use metahandles::nets::Model;
use metahandles::orient::evaluate::{calibrate, category_score, trials};
use metahandles::orient::{descriptor, upright_descriptor, ShapePrior};
use metahandles::Result;
use rayon::prelude::*;
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(clap::Subcommand)]
enum Command {
    /// The frame of a mesh file, and whether it looks like the model's category.
    Detect {
        mesh: PathBuf,
        /// A shipped model by name (chair, table) or a model file, whose shape prior judges
        /// (without one: heuristics, no category check).
        #[arg(long)]
        model: Option<String>,
        #[command(flatten)]
        frame: FrameArgs,
    },
    /// Store a shape prior (and its calibrated category threshold) in a model file.
    Prior {
        model: PathBuf,
        /// The model's training data: descriptors of their training splits; their test splits
        /// calibrate the category threshold.
        #[arg(long = "data", required = true)]
        data: Vec<PathBuf>,
        /// Folders of other categories: their training splits are the counter-examples, their
        /// test splits should be flagged.
        #[arg(long = "other")]
        other: Vec<PathBuf>,
    },
    /// Detection accuracy over all 24 frames of held-out shapes, per folder.
    Bench {
        /// A shipped model by name (chair, table) or a model file.
        #[arg(long)]
        model: String,
        #[arg(long = "data", required = true)]
        data: Vec<PathBuf>,
        /// Which shapes of each folder: test (held out), train, or all; a shape of the prior is
        /// judged without its own entry (leave one out).
        #[arg(long, value_enum, default_value_t = Which::Test)]
        split: Which,
        /// Folders of other categories for the category check (the same --split of them).
        #[arg(long = "other")]
        other: Vec<PathBuf>,
    },
}

pub fn run(args: Args) -> Result<()> {
    match args.command {
        Command::Detect { mesh, model, frame } => detect(&mesh, model.as_deref(), &frame),
        Command::Prior { model, data, other } => prior(&model, &data, &other),
        Command::Bench { model, data, split, other } => bench(&model, &data, split, &other),
    }
}

fn detect(path: &Path, model: Option<&str>, frame: &FrameArgs) -> Result<()> {
    let prepared = mesh::load(path)?;
    let model = model.map(Model::load_named).transpose()?;
    let judge = Judge {
        prior: model.as_ref().and_then(|m| m.prior.as_ref()),
        category: model.as_ref().map_or("", |m| &m.metadata.category),
    };
    let detection =
        metahandles::orient::detect(&prepared.mesh.vertices, &prepared.mesh.faces, frame.request()?, judge.prior)?;
    report(path, &detection, &judge);
    println!("up {} front {}", detection.frame.up, detection.frame.front);
    Ok(())
}

/// Which shapes of a dataset folder.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Which {
    Test,
    Train,
    All,
}

fn shapes(dir: &Path, which: Which) -> Result<Vec<Shape>> {
    let dataset = Dataset::open(dir)?;
    let names = match which {
        Which::Test => dataset.names(Split::Test),
        Which::Train => dataset.names(Split::Train),
        Which::All => [dataset.names(Split::Train), dataset.names(Split::Test)].concat(),
    };
    names.iter().map(|n| dataset.load(n)).collect()
}

fn scores(shapes: &[Shape], prior: &ShapePrior) -> Result<Vec<f64>> {
    shapes.par_iter().map(|s| category_score(&s.vertices, &s.faces, prior)).collect()
}

fn descriptors(shapes: &[Shape]) -> Result<Vec<Vec<f32>>> {
    shapes.par_iter().map(|s| upright_descriptor(&s.vertices, &s.faces)).collect()
}

fn prior(path: &Path, data: &[PathBuf], other: &[PathBuf]) -> Result<()> {
    let mut model = Model::load(path)?;
    // Descriptors of the training splits; the test splits are held out for the calibration.
    let (mut own, mut counter) = (Vec::new(), Vec::new());
    let mut sources = Vec::new();
    for dir in data {
        let train = shapes(dir, Which::Train)?;
        own.extend(descriptors(&train)?);
        sources.push(format!("{} ({} Train shapes)", dir.display(), train.len()));
    }
    for dir in other {
        let train = shapes(dir, Which::Train)?;
        counter.extend(descriptors(&train)?);
        sources.push(format!("{} ({} Train shapes, other category)", dir.display(), train.len()));
    }
    let mut prior = ShapePrior::new(own, counter, sources.join(", "))?;
    let mut held_out = Vec::new();
    for dir in data {
        held_out.extend(scores(&shapes(dir, Which::Test)?, &prior)?);
    }
    let mut others = Vec::new();
    for dir in other {
        others.extend(scores(&shapes(dir, Which::Test)?, &prior)?);
    }
    if !held_out.is_empty() && !others.is_empty() {
        let (threshold, calibration) = calibrate(&held_out, &others);
        eprintln!(
            "category threshold {threshold:.4}: {} of {} held-out shapes of the category flagged (false alarms), {} of \
             {} held-out shapes of other categories let through (misses)",
            calibration.false_alarms, calibration.in_category, calibration.misses, calibration.other
        );
        prior.info.threshold = Some(threshold);
        prior.info.calibration = Some(calibration);
    } else {
        eprintln!("no held-out shapes or no --other folder: the category threshold is left unset (no warning)");
    }
    let shapes = prior.descriptors.len();
    model.prior = Some(prior);
    model.save(path)?;
    eprintln!("wrote a shape prior of {shapes} shapes into {}", path.display());
    Ok(())
}

/// The prior less the descriptors equal to `own` (the shape's own entry, if it has one).
fn without(prior: &ShapePrior, own: &[f32]) -> ShapePrior {
    let descriptors = prior.descriptors.iter().filter(|d| descriptor::distance(d, own) > 1e-6).cloned().collect();
    ShapePrior { descriptors, others: prior.others.clone(), info: prior.info.clone() }
}

fn percent(k: usize, n: usize) -> f64 {
    100.0 * k as f64 / n.max(1) as f64
}

fn bench(model: &str, data: &[PathBuf], split: Which, other: &[PathBuf]) -> Result<()> {
    let Model { metadata, prior, .. } = Model::load_named(model)?;
    let category = metadata.category;
    let split_name = split.to_possible_value().map_or(String::new(), |v| v.get_name().to_string());
    println!("model {model} ({category}), {split_name} split");
    println!("| folder | shapes | trials | prior exact | prior up to symmetry | heuristics exact | heuristics up to symmetry |");
    println!("|---|---|---|---|---|---|---|");
    for dir in data {
        let set = shapes(dir, split)?;
        let run = |p: Option<&ShapePrior>| -> Result<(usize, usize, usize, Vec<String>)> {
            let all: Vec<(String, Vec<_>)> = set
                .par_iter()
                .map(|s| {
                    // A training shape is judged by the prior without itself (leave one out).
                    let own = match p {
                        Some(p) if split != Which::Test => {
                            Some(without(p, &upright_descriptor(&s.vertices, &s.faces)?))
                        }
                        _ => None,
                    };
                    trials(&s.vertices, &s.faces, own.as_ref().or(p)).map(|t| (s.name.clone(), t))
                })
                .collect::<Result<_>>()?;
            let n = all.iter().map(|(_, t)| t.len()).sum();
            let exact = all.iter().flat_map(|(_, t)| t).filter(|t| t.exact).count();
            let equivalent = all.iter().flat_map(|(_, t)| t).filter(|t| t.equivalent).count();
            let wrong = all
                .iter()
                .filter(|(_, t)| t.iter().any(|t| !t.equivalent))
                .map(|(name, t)| {
                    let w = t.iter().find(|t| !t.equivalent).map(|t| t.outcome()).unwrap_or_default();
                    let count = t.iter().filter(|t| !t.equivalent).count();
                    format!("{name} ({count} of 24 wrong, e.g. turned to {w})")
                })
                .collect();
            Ok((n, exact, equivalent, wrong))
        };
        let (n, pe, pq, wrong) = match &prior {
            Some(p) => run(Some(p))?,
            None => (0, 0, 0, Vec::new()),
        };
        let (hn, he, hq, _) = run(None)?;
        let with_prior = |k: usize| if prior.is_some() { format!("{:.1} %", percent(k, n)) } else { "-".into() };
        println!(
            "| {} | {} | {hn} | {} | {} | {:.1} % | {:.1} % |",
            dir.display(),
            set.len(),
            with_prior(pe),
            with_prior(pq),
            percent(he, hn),
            percent(hq, hn)
        );
        for w in wrong {
            eprintln!("  {}: wrong: {w}", dir.display());
        }
    }
    if let Some(p) = &prior {
        if let Some(t) = p.info.threshold {
            let mut held_out = Vec::new();
            for dir in data {
                held_out.extend(scores(&shapes(dir, split)?, p)?);
            }
            let mut others = Vec::new();
            for dir in other {
                others.extend(scores(&shapes(dir, split)?, p)?);
            }
            let fa = held_out.iter().filter(|&&d| d > t).count();
            let miss = others.iter().filter(|&&d| d <= t).count();
            println!(
                "category check at threshold {t:.4}: false alarms {fa} of {} ({:.1} %), misses {miss} of {} ({:.1} %)",
                held_out.len(),
                percent(fa, held_out.len()),
                others.len(),
                percent(miss, others.len())
            );
        }
    }
    Ok(())
}
