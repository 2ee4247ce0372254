//! `metahandles model FILE [--handle-names a,b,...] [--drop-unused -o OUT]`: what a model file
//! is (category, sizes, training, metrics, handle names), naming its handles after looking at
//! contact sheets (`metahandles eval`), and writing the model without the handles named
//! "unused". The extension labels its sliders with these names and gives no slider to a handle
//! named "unused".

use metahandles::nets::io::keep_handles;
use metahandles::nets::io::model_file::HANDLE_NAMES;
use metahandles::nets::Model;
use metahandles::{Error, Result};
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct Args {
    model: PathBuf,
    /// One name per handle, comma-separated, in handle order ("unused" for empty ranges).
    #[arg(long)]
    handle_names: Option<String>,
    /// Write the model without its handles named "unused" to --output (after naming, when
    /// --handle-names is given too): the kept handles predict as before.
    #[arg(long, requires = "output")]
    drop_unused: bool,
    /// Where --drop-unused writes the reduced model.
    #[arg(short, long, requires = "drop_unused")]
    output: Option<PathBuf>,
}

pub fn run(args: Args) -> Result<()> {
    let mut model = Model::load(&args.model)?;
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
        metahandles::orient::prior::save_keeping_prior(&model, &args.model)?;
        eprintln!("named the {} handles of {}", names.len(), args.model.display());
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
    println!("metrics: {}", m.metrics);
    Ok(())
}

/// Writes `model` less its "unused" handles to `out`, with the orientation prior of `source`.
fn drop_unused(model: &Model, source: &Path, out: &Path) -> Result<Model> {
    if model.metadata.handle_names().is_none() {
        return Err(Error::InvalidArgument(format!(
            "{} names no handles: name them first (--handle-names), \"unused\" for the ones to drop",
            source.display()
        )));
    }
    let keep = keep_handles::slider_indices(&model.metadata);
    if keep.is_empty() {
        return Err(Error::InvalidArgument("every handle is named \"unused\": nothing would be left".into()));
    }
    let reduced = keep_handles::keep_handles(model, &keep)?;
    // read before writing: OUT may be the source itself
    let prior = metahandles::orient::prior::ShapePrior::from_model_file(source)?;
    metahandles::orient::prior::save_with_prior(&reduced, prior.as_ref(), out)?;
    eprintln!(
        "wrote {} with {} of the {} handles (the ones not named \"unused\": {keep:?})",
        out.display(),
        keep.len(),
        model.metadata.handles
    );
    Ok(reduced)
}
