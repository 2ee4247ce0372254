//! `metahandles model MODEL [--handle-names a,b,...] [--drop-unused] [-o OUT]`: what a model
//! is (category, sizes, training, metrics, handle names, shape prior), naming its handles after looking at
//! contact sheets (`metahandles eval`), and writing the model without the handles named
//! "unused". The extension labels its sliders with these names and gives no slider to a handle
//! named "unused".

use metahandles::nets::io::model_file::HANDLE_NAMES;
use metahandles::nets::io::{keep_handles, shipped};
use metahandles::nets::{HandleLayout, Model};
use metahandles::{Error, Result};
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct Args {
    /// A shipped model by name (chair, table) or a model file (.safetensors).
    model: String,
    /// One name per handle, comma-separated, in handle order ("unused" for empty ranges).
    /// Written over MODEL's file, or to --output when given.
    #[arg(long)]
    handle_names: Option<String>,
    /// Write the model without its handles named "unused" to --output (after naming, when
    /// --handle-names is given too): the kept handles predict as before.
    #[arg(long, requires = "output")]
    drop_unused: bool,
    /// Make every handle keep the floor contacts on the floor (the handle layout's `floor`:
    /// each handle's vertical offsets projected, at Generate as in training). Written over
    /// MODEL's file, or to --output when given.
    #[arg(long)]
    keep_floor: bool,
    /// Where --drop-unused, --handle-names or --keep-floor write the model (MODEL itself is left
    /// as it was).
    #[arg(short, long)]
    output: Option<PathBuf>,
}

pub fn run(args: Args) -> Result<()> {
    let changes = args.handle_names.is_some() || args.keep_floor;
    if args.output.is_some() && !changes && !args.drop_unused {
        return Err(Error::InvalidArgument(
            "--output is where --handle-names, --keep-floor or --drop-unused write: give one".into(),
        ));
    }
    let mut model = Model::load_named(&args.model)?;
    if args.keep_floor {
        let layout = HandleLayout { floor: true, ..model.generator.meta.layout() };
        model.generator.meta.set_layout(layout);
        model.metadata.set_layout(layout);
    }
    if let Some(names) = &args.handle_names {
        let names: Vec<String> = names.split(',').map(|n| n.trim().to_string()).collect();
        if names.len() != model.metadata.handles || names.iter().any(String::is_empty) {
            return Err(Error::InvalidArgument(format!(
                "{} names for {} handles (give one non-empty name per handle, comma-separated)",
                names.len(),
                model.metadata.handles
            )));
        }
        let json = serde_json::to_string(&names).map_err(|e| Error::Network(e.to_string()))?;
        model.metadata.extra.insert(HANDLE_NAMES.into(), json);
    }
    if changes && !args.drop_unused {
        let out = match &args.output {
            Some(out) => out.as_path(),
            None => shipped::writable_path(&args.model, "--handle-names and --keep-floor")?,
        };
        model.save(out)?;
        let named = args.handle_names.as_ref().map(|_| format!("named the {} handles", model.metadata.handles));
        let floor = args.keep_floor.then(|| "made every handle keep the floor".to_string());
        eprintln!("{} of {}", [named, floor].into_iter().flatten().collect::<Vec<_>>().join(" and "), out.display());
    }
    if let Some(out) = args.output.as_deref().filter(|_| args.drop_unused) {
        model = drop_unused(&model, &args.model, out)?;
    }
    let m = &model.metadata;
    println!("category: {}", m.category);
    println!(
        "handles: {}, control points: {}, points: {}, range scale: {}",
        m.handles, m.control_points, m.points, m.range_scale
    );
    println!("created: {}", m.created);
    println!("training data: {}", m.training_data);
    println!("training command: {}", m.training_command);
    for (k, v) in &m.extra {
        if k != "training_config" {
            println!("{k}: {v}");
        }
    }
    match &model.prior {
        Some(p) => println!(
            "shape prior: {} shapes, {} of other categories, threshold {}, from {}",
            p.descriptors.len(),
            p.others.len(),
            p.info.threshold.map_or("unset".into(), |t| format!("{t:.4}")),
            p.info.source
        ),
        None => println!("shape prior: none (auto frames fall back to heuristics)"),
    }
    println!("metrics: {}", m.metrics);
    Ok(())
}

/// Writes `model` less its "unused" handles to `out`, with its shape prior.
fn drop_unused(model: &Model, source: &str, out: &Path) -> Result<Model> {
    if model.metadata.handle_names().is_none() {
        return Err(Error::InvalidArgument(format!(
            "{source} names no handles: name them first (--handle-names), \"unused\" for the ones to drop"
        )));
    }
    let keep = keep_handles::slider_indices(&model.metadata);
    if keep.is_empty() {
        return Err(Error::InvalidArgument("every handle is named \"unused\": nothing would be left".into()));
    }
    let reduced = keep_handles::keep_handles(model, &keep)?;
    reduced.save(out)?;
    eprintln!(
        "wrote {} with {} of the {} handles (the ones not named \"unused\": {keep:?})",
        out.display(),
        keep.len(),
        model.metadata.handles
    );
    Ok(reduced)
}
