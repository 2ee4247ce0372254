//! `metahandles train --data DIR... --out RUN`: trains the networks on preprocessed datasets
//! (`metahandles dataset ...`), checkpointing into RUN; the same command again resumes.

use crate::load_split::load_shapes;
use indicatif::{ProgressBar, ProgressStyle};
use metahandles::data::Split;
use metahandles::nets::ModelMetadata;
use metahandles::train::losses::Term;
use metahandles::train::trainer::{CHECKPOINT_FILE, LOG_FILE, MODEL_FILE, PLOT_FILE};
use metahandles::train::{TrainConfig, Trainer};
use metahandles::Result;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Preprocessed dataset folders; their training splits are pooled.
    #[arg(long = "data", required = true)]
    data: Vec<PathBuf>,
    /// Run folder: checkpoint, log, loss plot and the model file.
    #[arg(short, long)]
    out: PathBuf,
    /// What the model is of, recorded in the model file ("chair", "table").
    #[arg(long)]
    category: String,
    /// "cpu" (about 90 minutes on 2 cores) or "paper" (the authors' schedule).
    #[arg(long, default_value = "cpu")]
    preset: String,
    /// Overrides of the preset.
    #[arg(long)]
    iterations: Option<usize>,
    /// Iterations per epoch of the schedule, which halves the learning rate and the BatchNorm
    /// momentum every 5 epochs (cpu: 80, a 30th of its 2400 iterations). A longer run from the
    /// start sets it to stretch the schedule (4800 iterations: 160); extending a finished run
    /// by resuming keeps the epoch it was trained with.
    #[arg(long)]
    epoch_iterations: Option<usize>,
    #[arg(long)]
    batch: Option<usize>,
    /// Meta-handles the model learns (15, the authors' count). Fewer is fine for a category
    /// whose artists need only a handful of distinct sliders.
    #[arg(long)]
    handles: Option<usize>,
    #[arg(long)]
    points: Option<usize>,
    #[arg(long)]
    lr: Option<f64>,
    #[arg(long)]
    checkpoint_every: Option<usize>,
    /// Scale of the range head's output (the authors': 0.01).
    #[arg(long)]
    range_scale: Option<f64>,
    /// Weight of our decorrelation loss on the ratios r of distinct handles (cpu preset 0.02, paper 0).
    #[arg(long)]
    decorrelation: Option<f64>,
    #[arg(long = "weight", value_name = "TERM=VALUE", value_parser = parse_weight, help = weight_help())]
    weights: Vec<(Term, f64)>,
    /// The share of the bounding-box diagonal the travel term asks each handle to move some
    /// point by (0.1).
    #[arg(long)]
    travel_target: Option<f64>,
    /// The share of the diagonal past which the travel term costs again, keeping each handle's
    /// farther end between the target and this cap (none).
    #[arg(long)]
    travel_cap: Option<f64>,
    /// Share of the shapes sampled for the plausibility terms that put every handle at one end
    /// of its range, all L or all R (0).
    #[arg(long)]
    joint_extremes: Option<f64>,
    /// Mirror-symmetric handles (cpu true, paper false): needs data preprocessed with --mirror-pairs.
    #[arg(long)]
    mirror_handles: Option<bool>,
    /// Balanced ranges, the shorter end at least half the longer (cpu true, paper false).
    #[arg(long)]
    balanced_ranges: Option<bool>,
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

pub fn run(args: Args) -> Result<()> {
    // candle's elementwise ops run on their own spinning thread pool; on 2 shared cores it costs
    // more than it gains (2.1 vs 2.8 s per batch-8 iteration measured). gemm keeps rayon's threads.
    if std::env::var_os("CANDLE_NUM_THREADS").is_none() {
        std::env::set_var("CANDLE_NUM_THREADS", "1");
    }
    let (shapes, sources) = load_shapes(&args.data, Split::Train)?;
    let mut config = TrainConfig::preset(&args.preset, shapes.len())?;
    config.seed = args.seed;
    if let Some(v) = args.iterations {
        config.iterations = v;
    }
    if let Some(v) = args.epoch_iterations {
        config.epoch_iterations = v;
    }
    if let Some(v) = args.batch {
        config.batch = v;
    }
    if let Some(v) = args.handles {
        config.handles = v;
    }
    if let Some(v) = args.points {
        config.points = v;
    }
    if let Some(v) = args.lr {
        config.lr = v;
    }
    if let Some(v) = args.range_scale {
        config.range_scale = v;
    }
    if let Some(v) = args.decorrelation {
        config.weights.set(Term::Decorrelation, v);
    }
    for &(term, v) in &args.weights {
        config.weights.set(term, v);
    }
    if let Some(v) = args.travel_target {
        config.weights.travel_target = v;
    }
    if args.travel_cap.is_some() {
        config.weights.travel_cap = args.travel_cap;
    }
    if let Some(v) = args.joint_extremes {
        config.joint_extremes = v;
    }
    if let Some(v) = args.mirror_handles {
        config.layout.mirror = v;
    }
    if let Some(v) = args.balanced_ranges {
        config.layout.balanced_ranges = v;
    }
    if let Some(v) = args.checkpoint_every {
        config.checkpoint_every = v;
    }
    let metadata = ModelMetadata {
        category: args.category.clone(),
        training_data: sources,
        // the program by its name, not by the path it happened to run from
        training_command: std::iter::once("metahandles".to_string())
            .chain(std::env::args().skip(1))
            .collect::<Vec<_>>()
            .join(" "),
        created: humantime::format_rfc3339_seconds(std::time::SystemTime::now()).to_string(),
        ..ModelMetadata::default()
    };
    let mut trainer = Trainer::open(config.clone(), &shapes, metadata, &args.out)?;
    eprintln!(
        "training on {} shapes: batch {}, {} points, {} iterations{}",
        shapes.len(),
        config.batch,
        config.points,
        config.iterations,
        if trainer.iteration > 0 { format!(", resumed at {}", trainer.iteration) } else { String::new() }
    );
    let bar = ProgressBar::new(config.iterations as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} [{elapsed_precise} < {eta_precise}] {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_position(trainer.iteration as u64);
    bar.reset_eta();
    trainer.run(&mut |r| {
        bar.set_position(r.iteration as u64);
        bar.set_message(format!(
            "fit {:.4} sym {:.4} total {:.4} ({:.1} s/it)",
            r.term(Term::Fit),
            r.term(Term::Symmetry),
            r.total(),
            r.seconds
        ));
        if !bar.is_hidden() {
            return;
        }
        // not a terminal (a log file, CI): one line every 10 iterations
        if r.iteration % 10 == 0 || r.iteration == 1 {
            eprintln!(
                "iteration {}/{}: fit {:.5} total {:.5} ({:.2} s)",
                r.iteration,
                config.iterations,
                r.term(Term::Fit),
                r.total(),
                r.seconds
            );
        }
    })?;
    bar.finish_and_clear();
    // a finished run opened again still gets its model file and plot redrawn
    trainer.checkpoint()?;
    for f in [MODEL_FILE, CHECKPOINT_FILE, LOG_FILE, PLOT_FILE] {
        eprintln!("wrote {}", args.out.join(f).display());
    }
    Ok(())
}

/// The help of --weight, listing the terms.
fn weight_help() -> String {
    let names: Vec<&str> = Term::ALL.iter().map(|t| t.name()).collect();
    format!("The weight of any loss term, as TERM=VALUE (repeatable): {}", names.join(", "))
}

fn parse_weight(s: &str) -> std::result::Result<(Term, f64), String> {
    let (term, value) = s.split_once('=').ok_or_else(|| format!("{s:?} is not TERM=VALUE"))?;
    let term: Term = term.parse().map_err(|e: metahandles::Error| e.to_string())?;
    let value: f64 = value.parse().map_err(|_| format!("{value:?} is not a number"))?;
    if !(value >= 0.0 && value.is_finite()) {
        return Err(format!("the weight of {} must be a finite number >= 0", term.name()));
    }
    Ok((term, value))
}
