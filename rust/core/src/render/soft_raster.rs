//! The rasterization behind the soft silhouette, as pytorch3d 0.4.0 does it for the authors
//! (rasterize_meshes with blur, perspective_correct off, then sigmoid_alpha_blend), fast on the
//! CPU: faces are binned into square tiles by their screen bounding box grown by the blur
//! radius, and each tile's pixels only look at the faces of their tile (rayon over tiles).
//! The bins only skip faces that cannot reach a pixel, so the result is the brute-force one.
//!
//! Per pixel p and face f: d = squared NDC distance from p to f's projected triangle, negative
//! inside; f is kept when inside or d < blur; the `faces_per_pixel` nearest in depth (depth at p
//! from clipped barycentric weights) are kept; alpha = 1 - prod_k sigmoid(d_k / sigma).

use super::camera::{Camera, Projected};
use super::pixel_box::{extent, PixelBox};
use crate::geometry::sigmoid;
use rayon::prelude::*;

/// pytorch3d's threshold below which a face's (doubled) NDC area counts as zero.
const ZERO_AREA: f64 = 1e-8;
/// Pixels per tile side: small enough that a tile's face list is mostly faces its pixels need.
const TILE: usize = 8;

/// Settings of one rasterization (validated by the caller).
#[derive(Debug, Clone, Copy)]
pub(crate) struct RasterSettings {
    pub size: usize,
    pub sigma: f64,
    pub blur_radius: f64,
    pub faces_per_pixel: usize,
}

/// What the backward pass needs: the projected vertices and, for every (pixel, face) pair
/// that was kept, d alpha / d dist and where the distance was measured (zero-gradient pairs
/// are left out).
pub(crate) struct Fragments {
    pub alpha: Vec<f64>,
    pub projected: Vec<Projected>,
    pub pairs: Vec<PixelFace>,
}

#[derive(Debug, Clone, Copy)]
pub(crate) struct PixelFace {
    pub pixel: u32,
    pub face: u32,
    pub dalpha_ddist: f64,
    pub nearest: NearestEdge,
}

/// Which edge of a face is nearest to a pixel (0: v0v1, 1: v1v2, 2: v2v0), and whether the
/// pixel is inside the face: found by the forward pass, so that the backward pass measures
/// one edge only.
#[derive(Debug, Clone, Copy)]
pub(crate) struct NearestEdge {
    pub edge: u8,
    pub inside: bool,
}

/// NDC coordinate of pixel centre i (a column for x, a row for y): row 0 is the top (+y), column
/// 0 the left (+x), so this is pytorch3d's -1 + (2 i' + 1) / S with i' = S - 1 - i.
pub(crate) fn pixel_ndc(i: usize, size: usize) -> f64 {
    1.0 - (2 * i + 1) as f64 / size as f64
}

/// A face that can be seen, in NDC, with the pixels its blurred bounding box covers.
struct ScreenFace {
    v: [[f64; 2]; 3],
    z: [f64; 3],
    pixels: PixelBox,
    area: f64,
    /// The area's sign as 1 or -1: a pixel is outside edge k where orientation * e_k < 0.
    orientation: f64,
    zmin: f64,
    /// zmin as a rank below every face's at that depth: a pixel whose farthest kept face ranks
    /// below it cannot take this face (depths are positive, where the ranks order as the values).
    zmin_rank: DepthRank,
    /// blur_radius times the squared lengths of the edges v1v2, v2v0, v0v1 (opposite v0, v1,
    /// v2): a pixel outside edge k with e_k^2 at least this is beyond the blur from its line.
    reject_l2: [f64; 3],
}

pub(crate) fn rasterize(
    settings: &RasterSettings,
    camera: &Camera,
    vertices: &[[f64; 3]],
    faces: &[[u32; 3]],
) -> Fragments {
    let projected: Vec<Projected> = vertices.par_iter().map(|&p| camera.project(p)).collect();
    let s = settings.size;
    let screen: Vec<Option<ScreenFace>> =
        faces.par_iter().map(|f| screen_face(f.map(|i| projected[i as usize]), s, settings.blur_radius)).collect();

    let tiles_per_side = s.div_ceil(TILE);
    let mut bins: Vec<Vec<u32>> = vec![Vec::new(); tiles_per_side * tiles_per_side];
    for (fi, sf) in screen.iter().enumerate() {
        if let Some(sf) = sf {
            let PixelBox { rows, cols } = sf.pixels;
            for ty in rows.0 / TILE..=rows.1 / TILE {
                for tx in cols.0 / TILE..=cols.1 / TILE {
                    bins[ty * tiles_per_side + tx].push(fi as u32);
                }
            }
        }
    }
    // nearest faces first, so that pixels holding k faces turn the farther ones away at once
    let zmin = |fi: &u32| screen[*fi as usize].as_ref().map_or(f64::INFINITY, |sf| sf.zmin);
    bins.par_iter_mut().for_each(|b| b.sort_by(|a, c| zmin(a).total_cmp(&zmin(c)).then(a.cmp(c))));

    let k = settings.faces_per_pixel;
    // per tile: (pixel, alpha) and its gradient pairs
    type Tile = (Vec<(u32, f64)>, Vec<PixelFace>);
    let tiles: Vec<Tile> = (0..bins.len())
        .into_par_iter()
        .map(|t| {
            let (ty, tx) = (t / tiles_per_side, t % tiles_per_side);
            let (rows, cols) = ((ty * TILE, ((ty + 1) * TILE).min(s)), (tx * TILE, ((tx + 1) * TILE).min(s)));
            // face by face over the pixels of the tile it covers, keeping each pixel's nearest
            let mut kept: Vec<Vec<Kept>> = (0..TILE * TILE).map(|_| Vec::with_capacity(k)).collect();
            let xs: [f64; TILE] = std::array::from_fn(|i| pixel_ndc(cols.0 + i, s));
            let ys: [f64; TILE] = std::array::from_fn(|i| pixel_ndc(rows.0 + i, s));
            for &fi in &bins[t] {
                let sf = screen[fi as usize].as_ref().expect("binned faces are visible");
                let Some(part) = sf.pixels.within(rows.0..rows.1, cols.0..cols.1) else { continue };
                for row in part.rows.0..=part.rows.1 {
                    for col in part.cols.0..=part.cols.1 {
                        let p = [xs[col - cols.0], ys[row - rows.0]];
                        let here = &mut kept[(row - rows.0) * TILE + col - cols.0];
                        // the face's depth at p is at least its nearest vertex's
                        if here.len() == k && sf.zmin_rank > here[0].rank {
                            continue;
                        }
                        let Some((inside, z)) = candidate(sf, p) else { continue };
                        let rank = DepthRank::new(z, fi);
                        // a full pixel only takes faces nearer than its farthest: test that
                        // before the distances
                        if here.len() == k && rank >= here[0].rank {
                            continue;
                        }
                        let (dist, edge) = nearest_edge(sf.v, p);
                        if !inside && dist >= settings.blur_radius {
                            continue;
                        }
                        let nearest = NearestEdge { edge, inside };
                        keep_nearest(here, k, Kept { rank, dist: if inside { -dist } else { dist }, nearest });
                    }
                }
            }
            let mut alphas = Vec::with_capacity(TILE * TILE);
            let mut pairs = Vec::new();
            for row in rows.0..rows.1 {
                for col in cols.0..cols.1 {
                    let pixel = (row * s + col) as u32;
                    let here = &kept[(row - rows.0) * TILE + col - cols.0];
                    alphas.push((pixel, blend(here, settings.sigma, pixel, &mut pairs)));
                }
            }
            (alphas, pairs)
        })
        .collect();

    let mut alpha = vec![0.0; s * s];
    let mut pairs = Vec::new();
    for (a, p) in tiles {
        for (pixel, value) in a {
            alpha[pixel as usize] = value;
        }
        pairs.extend(p);
    }
    Fragments { alpha, projected, pairs }
}

fn screen_face(q: [Projected; 3], size: usize, blur_radius: f64) -> Option<ScreenFace> {
    // A face touching or behind the camera plane has no meaningful projection (pytorch3d drops
    // faces wholly behind and pixels whose depth is negative; in front of the camera, as the
    // authors' views always are, the two agree).
    if q.iter().any(|v| v.z.is_nan() || v.z <= 0.0) {
        return None;
    }
    let v = q.map(|v| [v.x, v.y]);
    let area = edge(v[2], v[0], v[1]);
    if area.abs() <= ZERO_AREA {
        return None;
    }
    let ([xmin, ymin], [xmax, ymax]) = extent(&v);
    let reach = blur_radius.sqrt();
    // ndc = 1 - (2 i + 1) / S, so i = ((1 - ndc) S - 1) / 2 runs opposite to ndc
    let cols = pixel_range(xmin - reach, xmax + reach, size)?;
    let rows = pixel_range(ymin - reach, ymax + reach, size)?;
    let l2 = |a: [f64; 2], b: [f64; 2]| (b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2);
    let reject_l2 = [l2(v[1], v[2]), l2(v[2], v[0]), l2(v[0], v[1])].map(|l| blur_radius * l);
    let z = q.map(|v| v.z);
    let orientation = if area > 0.0 { 1.0 } else { -1.0 };
    let zmin = z[0].min(z[1]).min(z[2]);
    Some(ScreenFace {
        v,
        z,
        pixels: PixelBox { rows, cols },
        area,
        orientation,
        zmin,
        zmin_rank: DepthRank::new(zmin, 0),
        reject_l2,
    })
}

/// Pixel indices whose centres lie in the NDC interval [lo, hi], or None when none do.
fn pixel_range(lo: f64, hi: f64, size: usize) -> Option<(usize, usize)> {
    let s = size as f64;
    let first = (((1.0 - hi) * s - 1.0) / 2.0).ceil().max(0.0);
    let last = (((1.0 - lo) * s - 1.0) / 2.0).floor().min(s - 1.0);
    (first <= last).then_some((first as usize, last as usize))
}

/// pytorch3d's edge function: twice the signed area of (a, b, p).
fn edge(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (p[0] - a[0]) * (b[1] - a[1]) - (p[1] - a[1]) * (b[0] - a[0])
}

/// Whether pixel p is inside the face, and the face's depth there; None when p is farther than
/// the blur radius from one of its edge lines (so surely from the face).
fn candidate(sf: &ScreenFace, p: [f64; 2]) -> Option<(bool, f64)> {
    let [a, b, c] = sf.v;
    let e = [edge(p, b, c), edge(p, c, a), edge(p, a, b)];
    // Outside edge k (its weight e_k / area < 0) and beyond the blur from its line: rejected by
    // signs, before the divisions. The two tests agree: the quotient is negative exactly when the
    // signs differ, save when it underflows to -0, and then e_k^2 is far below the bound.
    if (0..3).any(|k| sf.orientation * e[k] < 0.0 && e[k] * e[k] >= sf.reject_l2[k]) {
        return None;
    }
    // divided, not multiplied by 1/area: depth ties between neighbours (clipped to a shared
    // vertex) then break exactly as pytorch3d's and the reference's
    let w = e.map(|x| x / sf.area);
    let inside = w.iter().all(|&x| x > 0.0);
    // depth from barycentric weights clipped to the triangle (pytorch3d clips when blurring)
    let clipped = w.map(|x| x.max(0.0));
    let sum = (clipped[0] + clipped[1] + clipped[2]).max(1e-5);
    Some((inside, (clipped[0] * sf.z[0] + clipped[1] * sf.z[1] + clipped[2] * sf.z[2]) / sum))
}

/// Squared distance from p to the nearest edge of the triangle, and that edge (0: v0v1, 1: v1v2,
/// 2: v2v0; the first on ties).
fn nearest_edge(v: [[f64; 2]; 3], p: [f64; 2]) -> (f64, u8) {
    let mut best = (f64::INFINITY, 0);
    for e in 0..3u8 {
        let d = segment_distance(p, v[e as usize], v[(e as usize + 1) % 3]).0;
        if d < best.0 {
            best = (d, e);
        }
    }
    best
}

/// Squared distance from p to segment ab, and the parameter t of the nearest point a + t (b - a).
fn segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> (f64, f64) {
    let ab = [b[0] - a[0], b[1] - a[1]];
    let l2 = ab[0] * ab[0] + ab[1] * ab[1];
    let t = if l2 > 0.0 { (((p[0] - a[0]) * ab[0] + (p[1] - a[1]) * ab[1]) / l2).clamp(0.0, 1.0) } else { 0.0 };
    let q = [a[0] + t * ab[0] - p[0], a[1] + t * ab[1] - p[1]];
    (q[0] * q[0] + q[1] * q[1], t)
}

/// Depth order of the kept faces as one integer: by depth (f64::total_cmp's order, mapped onto
/// i64), ties to the lower face index. One comparison instead of a float ordering and a tie-break.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
struct DepthRank(i128);

impl DepthRank {
    fn new(z: f64, face: u32) -> DepthRank {
        // total_cmp's key: negative floats' magnitude bits flipped, so integer order is its order
        let bits = z.to_bits() as i64;
        let key = bits ^ (((bits >> 63) as u64) >> 1) as i64;
        DepthRank(((key as i128) << 32) | face as i128)
    }

    fn face(self) -> u32 {
        self.0 as u32
    }
}

#[derive(Clone, Copy)]
struct Kept {
    rank: DepthRank,
    dist: f64,
    nearest: NearestEdge,
}

/// Keeps the k nearest faces in depth as a max-heap on depth order (the farthest at 0). Sifting
/// moves a hole rather than swapping: the same layout, so the blend's product order is the same.
fn keep_nearest(heap: &mut Vec<Kept>, k: usize, new: Kept) {
    if heap.len() < k {
        let mut i = heap.len();
        heap.push(new);
        while i > 0 && heap[(i - 1) / 2].rank < new.rank {
            heap[i] = heap[(i - 1) / 2];
            i = (i - 1) / 2;
        }
        heap[i] = new;
    } else if new.rank < heap[0].rank {
        let mut i = 0;
        loop {
            let (l, r) = (2 * i + 1, 2 * i + 2);
            let mut top = new.rank;
            let mut to = i;
            if l < heap.len() && top < heap[l].rank {
                (top, to) = (heap[l].rank, l);
            }
            if r < heap.len() && top < heap[r].rank {
                to = r;
            }
            if to == i {
                break;
            }
            heap[i] = heap[to];
            i = to;
        }
        heap[i] = new;
    }
}

/// alpha = 1 - prod_k sigmoid(d_k / sigma); records d alpha / d d_k = -T p_k / sigma for each
/// kept face (T = 1 - alpha, p_k = sigmoid(-d_k / sigma)).
fn blend(kept: &[Kept], sigma: f64, pixel: u32, pairs: &mut Vec<PixelFace>) -> f64 {
    let transmittance: f64 = kept.iter().map(|k| sigmoid(k.dist / sigma)).product();
    for k in kept {
        let dalpha_ddist = -transmittance * sigmoid(-k.dist / sigma) / sigma;
        if dalpha_ddist != 0.0 {
            pairs.push(PixelFace { pixel, face: k.rank.face(), dalpha_ddist, nearest: k.nearest });
        }
    }
    1.0 - transmittance
}

/// Gradient of the signed squared distance of face `v` at pixel p with respect to its three
/// projected vertices (NDC x, y each), on the nearest edge the forward pass found.
/// The nearest point moves with the nearest edge only.
pub(crate) fn signed_distance_gradient(v: [[f64; 2]; 3], p: [f64; 2], nearest: NearestEdge) -> [[f64; 2]; 3] {
    let sign = if nearest.inside { -1.0 } else { 1.0 };
    let e = nearest.edge as usize;
    let (a, b) = (v[e], v[(e + 1) % 3]);
    let (_, t) = segment_distance(p, a, b);
    // dist = |a + t (b - a) - p|^2; t's own variation is orthogonal to the residual (or t is
    // clamped), so d dist / d a = 2 r (1 - t), d dist / d b = 2 r t with r = q - p
    let r = [a[0] + t * (b[0] - a[0]) - p[0], a[1] + t * (b[1] - a[1]) - p[1]];
    let mut g = [[0.0; 2]; 3];
    for k in 0..2 {
        g[e][k] = sign * 2.0 * r[k] * (1.0 - t);
        g[(e + 1) % 3][k] = sign * 2.0 * r[k] * t;
    }
    g
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn depth_rank_orders_as_total_cmp_then_face() {
        let depths =
            [-f64::INFINITY, -2.5, -1e-300, -0.0, 0.0, 1e-300, 0.5, 0.5000000000000001, 3.0, f64::INFINITY, f64::NAN];
        for (za, zb) in depths.iter().flat_map(|&a| depths.iter().map(move |&b| (a, b))) {
            for (fa, fb) in [(0, 0), (1, 7), (7, 1), (u32::MAX, 0)] {
                let expected = za.total_cmp(&zb).then(fa.cmp(&fb));
                assert_eq!(DepthRank::new(za, fa).cmp(&DepthRank::new(zb, fb)), expected, "{za} {fa} vs {zb} {fb}");
            }
        }
        assert_eq!(DepthRank::new(0.25, 12345).face(), 12345);
    }

    #[test]
    fn zmin_rank_turns_away_exactly_the_pixels_the_depth_would() {
        // faces have positive depths; the rank of (zmin, face 0) is above a kept face's rank
        // exactly when zmin is beyond that face's depth
        let depths = [1e-300, 1e-3, 0.5, 0.5000000000000001, 1.0, 7.25, 1e300];
        for (zmin, z) in depths.iter().flat_map(|&a| depths.iter().map(move |&b| (a, b))) {
            for face in [0, 1, u32::MAX] {
                assert_eq!(DepthRank::new(zmin, 0) > DepthRank::new(z, face), zmin > z, "{zmin} vs {z} of face {face}");
            }
        }
    }

    #[test]
    fn the_heap_keeps_the_nearest_with_the_farthest_on_top() {
        let k = 5;
        let mut heap = Vec::new();
        // depths in a scrambled order, with a tie broken by the face index
        let depths = [0.9, 0.1, 0.5, 0.7, 0.3, 0.2, 0.8, 0.3, 0.05, 0.6];
        for (face, &z) in depths.iter().enumerate() {
            let nearest = NearestEdge { edge: 0, inside: true };
            keep_nearest(&mut heap, k, Kept { rank: DepthRank::new(z, face as u32), dist: 0.0, nearest });
            for i in 1..heap.len() {
                assert!(heap[(i - 1) / 2].rank > heap[i].rank, "heap order broken at {i}");
            }
        }
        let mut faces: Vec<u32> = heap.iter().map(|h| h.rank.face()).collect();
        faces.sort();
        assert_eq!(faces, vec![1, 4, 5, 7, 8]);
        assert_eq!(heap[0].rank.face(), 7, "the farthest kept (0.3, the later face) is on top");
    }
}
