//! `metahandles eval MODEL --data DIR...`: the paper's metrics on the held-out splits, as a
//! markdown table (and JSON), a contact sheet of every meta-handle at three values, and
//! optionally the metrics recorded into the model file.

use crate::load_split::load_shapes;
use indicatif::ProgressBar;
use metahandles::data::Split;
use metahandles::eval::{self, EvalOptions};
use metahandles::nets::io::shipped;
use metahandles::nets::Model;
use metahandles::{Error, Result};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// A shipped model by name (chair, table) or a model file (.safetensors).
    model: String,
    /// Preprocessed dataset folders: their test splits are held out, their training splits
    /// give the sources of variants.
    #[arg(long = "data", required = true)]
    data: Vec<PathBuf>,
    /// Folder for report.md, report.json and the contact sheets.
    #[arg(short, long)]
    out: PathBuf,
    #[arg(long, default_value_t = 100)]
    pairs: usize,
    #[arg(long, default_value_t = 20)]
    variants: usize,
    /// Independent draws of the variants: COV and MMD are their means (one draw's MMD moves by
    /// a few hundredths).
    #[arg(long, default_value_t = 3)]
    draws: usize,
    #[arg(long, default_value_t = 50)]
    sources: usize,
    /// Held-out shapes drawn on contact sheets (one sheet each), spread evenly over the split so
    /// that every dataset folder gets some.
    #[arg(long, default_value_t = 3)]
    sheets: usize,
    /// Real held-out shapes (no generative parameters) on the joint sheet: every slider at a
    /// soft end together (joint-sheet.png; 0 for none).
    #[arg(long, default_value_t = 4)]
    joint_shapes: usize,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Write the metrics into the model file's metadata (a file, not a shipped model).
    #[arg(long)]
    record: bool,
}

pub fn run(args: Args) -> Result<()> {
    let mut model = Model::load_named(&args.model)?;
    let record_into = args.record.then(|| shipped::writable_path(&args.model, "--record")).transpose()?;
    if let Some((done, planned)) = model.metadata.training_progress().filter(|(done, planned)| done < planned) {
        eprintln!("note: {} is a snapshot at iteration {done} of {planned}; its run may still be training", args.model);
    }
    let (test, _) = load_shapes(&args.data, Split::Test)?;
    let (train, _) = load_shapes(&args.data, Split::Train)?;
    let opts = EvalOptions {
        pairs: args.pairs,
        variants: args.variants,
        draws: args.draws,
        generation_sources: args.sources,
        seed: args.seed,
        ..EvalOptions::default()
    };
    let bar = ProgressBar::new(1);
    let name = args.model.clone();
    let report = eval::evaluate(&model, &name, &train, &test, &opts, &mut |stage, i, n| {
        bar.set_length(n as u64);
        bar.set_position(i as u64);
        bar.set_message(stage.to_string());
    })?;
    bar.finish_and_clear();
    std::fs::create_dir_all(&args.out).map_err(|e| Error::io(&args.out, e))?;
    let markdown = eval::report::markdown(&report);
    let json = serde_json::to_string_pretty(&report).map_err(|e| Error::Network(e.to_string()))?;
    let (md_path, json_path) = (args.out.join("report.md"), args.out.join("report.json"));
    metahandles::files::write(&md_path, markdown.as_bytes())?;
    metahandles::files::write(&json_path, json.as_bytes())?;
    let sheets = args.sheets.min(test.len());
    for i in 0..sheets {
        let shape = &test[i * test.len() / sheets];
        let path = args.out.join(format!("sheet-{i}-{}.png", sanitize(&shape.name)));
        eval::handle_sheets::contact_sheet(&model, shape, &path)?;
        eprintln!("wrote {}", path.display());
    }
    let real: Vec<_> = test.iter().filter(|s| eval::group_of(s) == "real").collect();
    let joint = args.joint_shapes.min(real.len());
    if joint > 0 {
        let spread: Vec<_> = (0..joint).map(|i| real[i * real.len() / joint]).collect();
        let path = args.out.join("joint-sheet.png");
        eval::handle_sheets::joint_sheet(&model, &spread, args.seed, &path)?;
        eprintln!("wrote {}", path.display());
    }
    println!("{markdown}");
    if let Some(path) = record_into {
        model.metadata.metrics = serde_json::to_string(&report).map_err(|e| Error::Network(e.to_string()))?;
        model.save(path)?;
        eprintln!("recorded the metrics in {}", path.display());
    }
    Ok(())
}

fn sanitize(name: &str) -> String {
    name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect()
}
