//! `metahandles preview MESH... -o SHEET.png`: a contact sheet of shaded previews, one row per
//! mesh (normalized into the unit sphere, as the networks see it), one column per azimuth.

use clap::Args as ClapArgs;
use metahandles::render::preview::DEFAULT_COLOUR;
use metahandles::render::{contact_sheet, write_png, Camera, Colouring, Preview};
use metahandles::Result;
use std::path::PathBuf;

#[derive(ClapArgs)]
pub struct Args {
    #[arg(required = true)]
    meshes: Vec<PathBuf>,
    /// The PNG to write.
    #[arg(short, long)]
    output: PathBuf,
    /// Azimuths of the columns, degrees (0: the front, from -Y; 90: from +X).
    #[arg(long, value_delimiter = ',', default_value = "35,-35,90,180", value_parser = degrees)]
    azimuths: Vec<f64>,
    #[arg(long, default_value_t = 20.0, value_parser = degrees)]
    elevation: f64,
    /// Tile side in pixels.
    #[arg(long, default_value_t = 256)]
    size: usize,
}

pub fn run(args: Args) -> Result<()> {
    let mut rows = Vec::new();
    let mut names = Vec::new();
    for path in &args.meshes {
        let m = metahandles::mesh::load(path)?.mesh;
        let row = args
            .azimuths
            .iter()
            .map(|&azim| {
                let p = Preview {
                    size: args.size,
                    camera: Camera::look_at(2.3, args.elevation, azim),
                    ..Preview::default()
                };
                p.render(&m.vertices, &m.faces, Colouring::Uniform(DEFAULT_COLOUR))
            })
            .collect::<Result<Vec<_>>>()?;
        rows.push(row);
        names.push(path.file_stem().map_or_else(String::new, |s| s.to_string_lossy().into_owned()));
    }
    let columns: Vec<String> = args.azimuths.iter().map(|a| format!("azimuth {a}")).collect();
    write_png(&args.output, &contact_sheet(&rows, Some(&names), Some(&columns))?)?;
    println!("wrote {}", args.output.display());
    Ok(())
}

/// An angle in degrees: a finite number (NaN or infinity drew blank tiles).
fn degrees(text: &str) -> std::result::Result<f64, String> {
    match text.trim().parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(x),
        Ok(_) => Err("not a finite number of degrees".into()),
        Err(e) => Err(e.to_string()),
    }
}
