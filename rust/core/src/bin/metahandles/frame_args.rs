//! `--up` and `--front` of `weights`, `handles` and `fit`: the mesh file's frame, each axis
//! given (`x`, `-x`, `y`, `-y`, `z`, `-z`) or found from the mesh (`auto`, the default). The
//! frame used goes to stderr, with a warning when the mesh does not look like the model's
//! category.

use metahandles::mesh::Mesh;
use metahandles::orient::{self, detect::Detection, Frame, FrameRequest, ShapePrior};
use metahandles::{Error, Result};
use std::path::Path;

#[derive(clap::Args, Clone)]
pub struct FrameArgs {
    /// The mesh's up axis in its file: x, -x, y, -y, z, -z, or auto (told from the mesh).
    #[arg(long, default_value = "auto", allow_hyphen_values = true, value_parser = axis_or_auto)]
    pub up: String,
    /// The axis its front faces (across the up axis): x, -x, y, -y, z, -z, or auto.
    #[arg(long, default_value = "auto", allow_hyphen_values = true, value_parser = axis_or_auto)]
    pub front: String,
}

fn axis_or_auto(text: &str) -> std::result::Result<String, String> {
    FrameRequest::parse(text, "auto").map(|_| text.to_string()).map_err(|e| e.to_string())
}

/// The model whose judgment detection uses: its shape prior and category, when it has them.
pub struct Judge<'a> {
    pub prior: Option<&'a ShapePrior>,
    pub category: &'a str,
}

impl FrameArgs {
    pub fn request(&self) -> Result<FrameRequest> {
        FrameRequest::parse(&self.up, &self.front)
    }

    /// The frame of a mesh (any normalization), printed with how it was found.
    pub fn resolve(&self, label: &Path, mesh: &Mesh, judge: &Judge<'_>) -> Result<Frame> {
        let request = self.request()?;
        match orient::detect(&mesh.vertices, &mesh.faces, request, judge.prior) {
            Ok(detection) => {
                report(label, &detection, judge);
                Ok(detection.frame)
            }
            // No surface to judge: the pipeline's own checks say what is wrong with the mesh.
            Err(Error::InvalidMesh(_)) => Ok(request.fixed().unwrap_or(Frame::MODEL)),
            Err(e) => Err(e),
        }
    }
}

pub fn report(label: &Path, detection: &Detection, judge: &Judge<'_>) {
    eprintln!("frame of {}: {}", label.display(), detection.describe());
    if detection.looks_like_category == Some(false) {
        let threshold = judge.prior.and_then(|p| p.info.threshold).unwrap_or(f64::NAN);
        eprintln!(
            "warning: {} does not look like a {} (category score {:.3}, over the model's threshold \
             {threshold:.3}): its meta-handles may make little sense; use a model of its category",
            label.display(),
            judge.category,
            detection.category_score.unwrap_or(f64::NAN),
        );
    }
}
