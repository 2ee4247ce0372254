//! The pixels a projected triangle may cover, shared by the two rasterizers (the preview and
//! the soft silhouette): its bounding box of pixel rows and columns, clipped to a band or tile.

use std::ops::Range;

/// Inclusive ranges of pixel rows and columns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct PixelBox {
    pub rows: (usize, usize),
    pub cols: (usize, usize),
}

impl PixelBox {
    /// The part inside rows `rows` and columns `cols` (half-open), or None when they miss it.
    pub fn within(&self, rows: Range<usize>, cols: Range<usize>) -> Option<PixelBox> {
        let clip = |(a, b): (usize, usize), r: &Range<usize>| {
            let (a, b) = (a.max(r.start), b.min(r.end.checked_sub(1)?));
            (a <= b).then_some((a, b))
        };
        Some(PixelBox { rows: clip(self.rows, &rows)?, cols: clip(self.cols, &cols)? })
    }
}

/// The least and the greatest coordinate of a triangle's corners, for x and for y.
pub(crate) fn extent(corners: &[[f64; 2]; 3]) -> ([f64; 2], [f64; 2]) {
    let lo = |k: usize| corners.iter().map(|p| p[k]).fold(f64::INFINITY, f64::min);
    let hi = |k: usize| corners.iter().map(|p| p[k]).fold(f64::NEG_INFINITY, f64::max);
    ([lo(0), lo(1)], [hi(0), hi(1)])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clipping_keeps_the_overlap_only() {
        let b = PixelBox { rows: (2, 9), cols: (0, 4) };
        assert_eq!(b.within(0..16, 0..16), Some(b));
        assert_eq!(b.within(8..16, 3..5), Some(PixelBox { rows: (8, 9), cols: (3, 4) }));
        assert_eq!(b.within(10..16, 0..16), None);
        assert_eq!(b.within(0..2, 0..16), None);
        assert_eq!(b.within(0..0, 0..16), None);
    }

    #[test]
    fn extent_of_a_triangle() {
        assert_eq!(extent(&[[1.0, -2.0], [0.5, 3.0], [4.0, 0.0]]), ([0.5, -2.0], [4.0, 3.0]));
    }
}
