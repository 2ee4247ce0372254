//! Shapes of one split pooled from several preprocessed dataset folders (through
//! `Dataset::open_many`, so folders preprocessed with other settings are refused), folder by
//! folder, with a line that says where they came from (recorded in model files).

use indicatif::ProgressBar;
use metahandles::data::{Dataset, Shape, Split};
use metahandles::Result;
use std::path::PathBuf;

pub fn load_shapes(dirs: &[PathBuf], split: Split) -> Result<(Vec<Shape>, String)> {
    let dataset = Dataset::open_many(dirs)?;
    let names = dataset.names(split);
    let mut shapes = Vec::new();
    let mut sources = Vec::new();
    for (d, dir) in dirs.iter().enumerate() {
        let ours: Vec<&String> = names.iter().filter(|n| dataset.folder_index(n) == Some(d)).collect();
        let bar = ProgressBar::new(ours.len() as u64).with_message(format!("loading {}", dir.display()));
        for name in &ours {
            shapes.push(dataset.load(name)?);
            bar.inc(1);
        }
        bar.finish_and_clear();
        sources.push(format!("{} ({} {:?} shapes)", dir.display(), ours.len(), split));
    }
    Ok((shapes, sources.join(", ")))
}
