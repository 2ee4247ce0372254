//! `metahandles model FILE [--handle-names a,b,...]`: what a model file is (category, sizes,
//! training, metrics, handle names), and naming its handles after looking at contact sheets
//! (`metahandles eval`). The extension labels its sliders with these names and gives no slider
//! to a handle named "unused".

use metahandles::nets::Model;
use metahandles::{Error, Result};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    model: PathBuf,
    /// One name per handle, comma-separated, in handle order ("unused" for empty ranges).
    #[arg(long)]
    handle_names: Option<String>,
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
        model.metadata.extra.insert("handle_names".into(), json);
        metahandles::orient::prior::save_keeping_prior(&model, &args.model)?;
        eprintln!("named the {} handles of {}", names.len(), args.model.display());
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
