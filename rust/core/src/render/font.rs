//! Text in images without system fonts: the bundled DejaVu Sans subset (assets/fonts/), drawn
//! anti-aliased with ab_glyph, and registered once as plotters' "sans-serif".

use super::image::{Channels, Image};
use ab_glyph::{Font, FontRef, PxScale, ScaleFont};
use std::sync::{Once, OnceLock};

static FONT_BYTES: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans-subset.ttf");

fn font() -> &'static FontRef<'static> {
    static FONT: OnceLock<FontRef<'static>> = OnceLock::new();
    FONT.get_or_init(|| FontRef::try_from_slice(FONT_BYTES).expect("the bundled font is a valid TTF"))
}

pub(crate) fn register_plot_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        plotters::style::register_font("sans-serif", plotters::style::FontStyle::Normal, FONT_BYTES)
            .unwrap_or_else(|_| panic!("the bundled font is a valid TTF"));
    });
}

/// Width in pixels of `text` at `size` pixels (characters outside the subset take a box's width).
pub fn text_width(text: &str, size: f32) -> usize {
    let f = font().as_scaled(PxScale::from(size));
    let mut w = 0.0;
    let mut prev = None;
    for c in text.chars() {
        let g = f.glyph_id(c);
        if let Some(p) = prev {
            w += f.kern(p, g);
        }
        w += f.h_advance(g);
        prev = Some(g);
    }
    w.ceil() as usize
}

/// Draws `text` with its top-left corner at (x, y), `size` pixels high, in `colour` (as many
/// channels as the image; an alpha channel is set to opaque where text covers), clipped.
pub fn draw_text(image: &mut Image, x: i64, y: i64, text: &str, size: f32, colour: &[u8]) {
    let f = font().as_scaled(PxScale::from(size));
    let nc = image.channels.count();
    // per channel: the colour's (its last channel where it has fewer), opaque alpha
    let target: Vec<f32> = (0..nc)
        .map(|k| match (image.channels, k) {
            (Channels::Rgba, 3) => 255.0,
            _ => colour.get(k).or(colour.last()).copied().unwrap_or(0) as f32,
        })
        .collect();
    let mut caret = x as f32;
    let mut prev = None;
    for c in text.chars() {
        let id = f.glyph_id(c);
        if let Some(p) = prev {
            caret += f.kern(p, id);
        }
        let glyph = id.with_scale_and_position(PxScale::from(size), ab_glyph::point(caret, y as f32 + f.ascent()));
        caret += f.h_advance(id);
        prev = Some(id);
        let Some(outline) = font().outline_glyph(glyph) else { continue };
        let b = outline.px_bounds();
        outline.draw(|gx, gy, cover| {
            let (px, py) = (b.min.x as i64 + gx as i64, b.min.y as i64 + gy as i64);
            if px < 0 || py < 0 || px >= image.width as i64 || py >= image.height as i64 {
                return;
            }
            let at = (py as usize * image.width + px as usize) * nc;
            let cover = cover.clamp(0.0, 1.0);
            for (k, &t) in target.iter().enumerate() {
                let old = image.data[at + k] as f32;
                image.data[at + k] = (old + (t - old) * cover).round() as u8;
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_drawn_where_it_is_measured_and_clipped_at_the_border() {
        let mut img = Image::filled(200, 40, &[255, 255, 255]).unwrap();
        let w = text_width("legs longer", 20.0);
        assert!(w > 60 && w < 160, "width {w}");
        draw_text(&mut img, 10, 5, "legs longer", 20.0, &[0, 0, 0]);
        let dark: Vec<(usize, usize)> =
            (0..40).flat_map(|y| (0..200).map(move |x| (x, y))).filter(|&(x, y)| img.pixel(x, y)[0] < 128).collect();
        assert!(dark.len() > 100);
        let (minx, maxx) = (dark.iter().map(|p| p.0).min().unwrap(), dark.iter().map(|p| p.0).max().unwrap());
        assert!((10..=13).contains(&minx) && maxx <= 10 + w && maxx + 4 >= 10 + w, "{minx}..{maxx} for width {w}");
        assert!(dark.iter().all(|p| p.1 >= 5 && p.1 < 30));
        // an RGBA image gets opaque text from an RGB colour
        let mut clear = Image::filled(40, 30, &[0, 0, 0, 0]).unwrap();
        draw_text(&mut clear, 2, 2, "A", 24.0, &[200, 10, 10]);
        assert!(clear.data.chunks_exact(4).any(|p| p == [200, 10, 10, 255]));
        // off the image: nothing drawn, no panic
        draw_text(&mut img, -500, -500, "x", 20.0, &[0, 0, 0]);
        draw_text(&mut img, 190, 30, "overflow", 20.0, &[0, 0, 0]);
    }
}
