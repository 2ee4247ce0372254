//! `metahandles train --data DIR... --out RUN`: trains the networks on preprocessed datasets
//! (`metahandles dataset ...`), checkpointing into RUN; the same command again resumes.

use crate::load_split::load_shapes;
use indicatif::{ProgressBar, ProgressStyle};
use metahandles::data::Split;
use metahandles::nets::ModelMetadata;
use metahandles::train::config::TrainOverrides;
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
    #[command(flatten)]
    overrides: TrainOverrides,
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
    config.apply(&args.overrides);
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
