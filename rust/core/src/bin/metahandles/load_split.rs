//! Shapes of one split pooled from several preprocessed dataset folders, with a line that says
//! where they came from (recorded in model files).

use indicatif::ProgressBar;
use metahandles::data::{Dataset, Shape, Split};
use metahandles::Result;
use std::path::PathBuf;

pub fn load_shapes(dirs: &[PathBuf], split: Split) -> Result<(Vec<Shape>, String)> {
    let mut shapes = Vec::new();
    let mut sources = Vec::new();
    for dir in dirs {
        let dataset = Dataset::open(dir)?;
        let names = dataset.names(split);
        let bar = ProgressBar::new(names.len() as u64).with_message(format!("loading {}", dir.display()));
        for name in &names {
            shapes.push(dataset.load(name)?);
            bar.inc(1);
        }
        bar.finish_and_clear();
        sources.push(format!("{} ({} {:?} shapes)", dir.display(), names.len(), split));
    }
    Ok((shapes, sources.join(", ")))
}
