//! Contact sheets: each meta-handle of a shape at three values (L, 0, R), shaded renders in a
//! grid, so a person can see and name what each handle does. Vertices are tinted by how far
//! the handle moves them (full tint at FULL_TINT of the unit sphere), so small moves still show
//! and a handle that moves nothing stays grey. Every sheet also shows the shapes from the side,
//! nearly level with the floor, where a seat turned into a wedge or a lifted foot shows.

use crate::data::Shape;
use crate::nets::infer::{control_offsets, deform};
use crate::nets::Model;
use crate::render::preview::DEFAULT_COLOUR;
use crate::render::{contact_sheet as grid, write_png, Colouring, Preview};
use crate::Result;
use ndarray::Array1;
use std::path::Path;

const MOVED_COLOUR: [f64; 3] = [0.95, 0.45, 0.1];
/// Displacement (normalized frame) that gets the full tint.
const FULL_TINT: f64 = 0.05;

/// The view from the right side (+X), a little above the floor.
fn side_view(preview: &Preview) -> Preview {
    Preview { camera: crate::render::Camera::look_at(2.3, 5.0, 90.0), ..*preview }
}

pub fn contact_sheet(model: &Model, shape: &Shape, path: &Path) -> Result<()> {
    let input = super::input(shape);
    let h = model.predict_handles(input)?;
    let m = h.ranges.nrows();
    let preview = Preview { size: 200, ..Preview::default() };
    let side = side_view(&preview);
    let names = model.metadata.handle_names();
    let mut rows = Vec::with_capacity(m);
    let mut labels = Vec::with_capacity(m);
    for j in 0..m {
        let (lo, hi) = (h.ranges[[j, 0]], h.ranges[[j, 1]]);
        let moved = |a: f64| -> Result<Vec<[f64; 3]>> {
            let mut coefficients = Array1::zeros(m);
            coefficients[j] = a;
            deform(&shape.vertices, shape.weights.view(), &control_offsets(&h.handles, &coefficients)?)
        };
        // tint by the displacement at the end of the range that moves most
        let far = moved(if hi.abs() >= lo.abs() { hi } else { lo })?;
        let shift: Vec<f64> =
            far.iter().zip(&shape.vertices).map(|(a, b)| crate::geometry::norm(crate::geometry::sub(*a, *b))).collect();
        let colours: Vec<[f64; 3]> = shift
            .iter()
            .map(|s| {
                let t = (s / FULL_TINT).min(1.0);
                std::array::from_fn(|c| DEFAULT_COLOUR[c] + (MOVED_COLOUR[c] - DEFAULT_COLOUR[c]) * t)
            })
            .collect();
        let mut tiles = Vec::with_capacity(6);
        for view in [&preview, &side] {
            for a in [lo, 0.0, hi] {
                tiles.push(view.render(&moved(a)?, &shape.faces, Colouring::PerVertex(&colours))?);
            }
        }
        rows.push(tiles);
        let name = names.as_ref().map_or(format!("handle {j}"), |n| format!("{j}: {}", n[j]));
        labels.push(format!("{name} [{lo:.3}, {hi:.3}]"));
    }
    let columns: Vec<String> = ["L", "0", "R", "L side", "0 side", "R side"].map(String::from).to_vec();
    write_png(path, &grid(&rows, Some(&labels), Some(&columns))?)
}

/// Columns of `joint_sheet` beyond the rest shape: every slider at its low end, at its high end,
/// and `JOINT_MIXES` seeded draws with each slider at one of its two ends.
pub const JOINT_MIXES: usize = 3;

/// Every slider handle at a soft end together, on several shapes (one row each): what the
/// ranges call plausible when an artist pushes all sliders at once. Handles named "unused" stay
/// at 0.
pub fn joint_sheet(model: &Model, shapes: &[&Shape], seed: u64, path: &Path) -> Result<()> {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let sliders = model.metadata.sliders();
    let preview = Preview { size: 200, ..Preview::default() };
    let side = side_view(&preview);
    let mut rows = Vec::with_capacity(shapes.len());
    let mut labels = Vec::with_capacity(shapes.len());
    for shape in shapes {
        let input = super::input(shape);
        let h = model.predict_handles(input)?;
        let m = h.ranges.nrows();
        let mut ends: Vec<Vec<usize>> = vec![vec![0; m], vec![1; m]];
        for _ in 0..JOINT_MIXES {
            ends.push((0..m).map(|_| rng.random_range(0..2usize)).collect());
        }
        let grey = Colouring::Uniform(DEFAULT_COLOUR);
        let mut tiles = vec![preview.render(&shape.vertices, &shape.faces, grey)?];
        let mut side_tiles = vec![side.render(&shape.vertices, &shape.faces, grey)?];
        for (i, e) in ends.iter().enumerate() {
            let a: Array1<f64> = (0..m).map(|j| if sliders[j] { h.ranges[[j, e[j]]] } else { 0.0 }).collect();
            let moved = deform(&shape.vertices, shape.weights.view(), &control_offsets(&h.handles, &a)?)?;
            tiles.push(preview.render(&moved, &shape.faces, grey)?);
            if i < 2 {
                side_tiles.push(side.render(&moved, &shape.faces, grey)?);
            }
        }
        tiles.extend(side_tiles);
        rows.push(tiles);
        labels.push(shape.name.clone());
    }
    let mut columns = vec!["rest".to_string(), "all L".to_string(), "all R".to_string()];
    columns.extend((1..=JOINT_MIXES).map(|i| format!("mix {i}")));
    columns.extend(["rest side", "all L side", "all R side"].map(String::from));
    write_png(path, &grid(&rows, Some(&labels), Some(&columns))?)
}
