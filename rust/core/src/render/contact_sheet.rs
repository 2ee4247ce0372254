//! Contact sheets: a grid of equal-sized tiles (rows x columns) on white, with optional row
//! labels on the left and column labels on top, for naming meta-handles by eye.

use super::font::{draw_text, text_width};
use super::image::{Channels, Image};
use crate::{Error, Result};

const GAP: usize = 6;
const MARGIN: usize = 10;
const TEXT_COLOUR: [u8; 3] = [20, 20, 20];

/// Tiles row by row (every tile the same size; any channel layout, shown over white); labels,
/// when given, one per row and one per column.
pub fn contact_sheet(
    tiles: &[Vec<Image>],
    row_labels: Option<&[String]>,
    column_labels: Option<&[String]>,
) -> Result<Image> {
    let cols = tiles.first().map_or(0, |r| r.len());
    let first = tiles
        .first()
        .and_then(|r| r.first())
        .ok_or_else(|| Error::InvalidArgument("a contact sheet needs at least one tile".into()))?;
    let (tw, th) = (first.width, first.height);
    if let Some((r, row)) = tiles.iter().enumerate().find(|(_, row)| row.len() != cols) {
        return Err(Error::InvalidArgument(format!("row {r} has {} tiles, row 0 has {cols}", row.len())));
    }
    if let Some(t) = tiles.iter().flatten().find(|t| (t.width, t.height) != (tw, th)) {
        return Err(Error::InvalidArgument(format!("tiles must all be {tw}x{th}, found {}x{}", t.width, t.height)));
    }
    for (what, labels, want) in [("row", row_labels, tiles.len()), ("column", column_labels, cols)] {
        if let Some(l) = labels {
            if l.len() != want {
                return Err(Error::InvalidArgument(format!("{} {what} labels for {want} {what}s", l.len())));
            }
        }
    }
    // labels scale with the tiles, within readable bounds
    let size = (th as f32 / 10.0).clamp(13.0, 22.0);
    let line = (size * 1.3).ceil() as usize;
    let left = row_labels.map_or(0, |l| l.iter().map(|s| text_width(s, size)).max().unwrap_or(0) + GAP);
    let top = if column_labels.is_some() { line } else { 0 };
    let width = 2 * MARGIN + left + cols * tw + (cols - 1) * GAP;
    let height = 2 * MARGIN + top + tiles.len() * th + (tiles.len() - 1) * GAP;
    let mut sheet = Image::filled(width, height, &[255, 255, 255])?;
    for (r, row) in tiles.iter().enumerate() {
        let y = MARGIN + top + r * (th + GAP);
        for (c, tile) in row.iter().enumerate() {
            blit(&mut sheet, &tile.to_rgb(), MARGIN + left + c * (tw + GAP), y);
        }
        if let Some(l) = row_labels {
            draw_text(&mut sheet, MARGIN as i64, (y + th / 2) as i64 - line as i64 / 2, &l[r], size, &TEXT_COLOUR);
        }
    }
    if let Some(l) = column_labels {
        for (c, label) in l.iter().enumerate() {
            let x = MARGIN + left + c * (tw + GAP) + tw / 2;
            draw_text(
                &mut sheet,
                x as i64 - text_width(label, size) as i64 / 2,
                MARGIN as i64,
                label,
                size,
                &TEXT_COLOUR,
            );
        }
    }
    Ok(sheet)
}

fn blit(dst: &mut Image, src: &Image, x: usize, y: usize) {
    debug_assert!(dst.channels == Channels::Rgb && src.channels == Channels::Rgb);
    for row in 0..src.height {
        let d = ((y + row) * dst.width + x) * 3;
        dst.data[d..d + src.width * 3].copy_from_slice(&src.data[row * src.width * 3..(row + 1) * src.width * 3]);
    }
}
