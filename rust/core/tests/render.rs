//! The soft silhouette against a brute-force f64 reference (every face at every pixel, the
//! formula written out again), its gradient against finite differences of that reference, and
//! the conventions, culling and bad input; shaded previews and contact sheets on real meshes.

mod common;

use candle_core::{DType, Device, Tensor, Var};
use metahandles::nets::model::discriminator::discriminator_images;
use metahandles::nets::model::discriminator::Discriminator;
use metahandles::nets::Mode;
use metahandles::render::camera::Camera;
use metahandles::render::contact_sheet::contact_sheet;
use metahandles::render::image::{write_png, Image};
use metahandles::render::preview::{Colouring, Preview, DEFAULT_COLOUR};
use metahandles::render::SoftRasterizer;
use metahandles::Error;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::PathBuf;
use std::sync::Arc;

fn mesh_path(name: &str) -> PathBuf {
    common::mesh(name)
}

/// A real mesh, normalized into the unit sphere, as the rasterizer takes it: f32 positions.
fn load(name: &str) -> (Vec<[f32; 3]>, Arc<Vec<[u32; 3]>>) {
    let m = metahandles::mesh::load(&mesh_path(name)).unwrap().mesh;
    let v = m.vertices.iter().map(|p| p.map(|x| x as f32)).collect();
    let f = m.faces.iter().map(|f| f.map(|i| i as u32)).collect();
    (v, Arc::new(f))
}

/// A chair of boxes (seat, back, four legs), Z up, front towards -Y, inside the unit sphere:
/// several parts overlapping in depth, thin legs whose width is a few pixels.
fn box_chair() -> (Vec<[f32; 3]>, Arc<Vec<[u32; 3]>>) {
    let boxes: [([f32; 3], [f32; 3]); 6] = [
        ([-0.35, -0.35, -0.05], [0.35, 0.35, 0.02]), // seat
        ([-0.35, 0.28, 0.02], [0.35, 0.35, 0.75]),   // back
        ([-0.35, -0.35, -0.7], [-0.29, -0.29, -0.05]),
        ([0.29, -0.35, -0.7], [0.35, -0.29, -0.05]),
        ([-0.35, 0.29, -0.7], [-0.29, 0.35, -0.05]),
        ([0.29, 0.29, -0.7], [0.35, 0.35, -0.05]),
    ];
    let (mut v, mut f) = (Vec::new(), Vec::new());
    for (lo, hi) in boxes {
        let o = v.len() as u32;
        for i in 0..8 {
            v.push([[lo[0], hi[0]][i & 1], [lo[1], hi[1]][(i >> 1) & 1], [lo[2], hi[2]][(i >> 2) & 1]]);
        }
        for q in [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]] {
            f.push([o + q[0], o + q[1], o + q[2]]);
            f.push([o + q[0], o + q[2], o + q[3]]);
        }
    }
    (v, Arc::new(f))
}

fn tensor(v: &[[f32; 3]]) -> Tensor {
    Tensor::from_vec(v.concat(), (v.len(), 3), &Device::Cpu).unwrap()
}

fn render(r: &SoftRasterizer, v: &[[f32; 3]], f: &Arc<Vec<[u32; 3]>>, c: &Camera) -> Vec<f32> {
    r.silhouette(&tensor(v), f, c).unwrap().flatten_all().unwrap().to_vec1().unwrap()
}

// ---- the brute-force reference: every face at every pixel, in f64 ----

fn sq(a: f64) -> f64 {
    a * a
}

fn point_segment_sq(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let t = if len2 == 0.0 { 0.0 } else { (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0) };
    sq(a[0] + t * dx - p[0]) + sq(a[1] + t * dy - p[1])
}

fn reference(r: &SoftRasterizer, v: &[[f64; 3]], faces: &[[u32; 3]], cam: &Camera) -> Vec<f64> {
    let s = r.size;
    let blur = (1.0f64 / 1e-4 - 1.0).ln() * r.sigma;
    let q: Vec<_> = v.iter().map(|&p| cam.project(p)).collect();
    let mut out = vec![0.0; s * s];
    for row in 0..s {
        for col in 0..s {
            // pytorch3d: pixel centres -1 + (2 i + 1) / S with i counted from the right / bottom
            let (xi, yi) = (s - 1 - col, s - 1 - row);
            let p = [-1.0 + (2 * xi + 1) as f64 / s as f64, -1.0 + (2 * yi + 1) as f64 / s as f64];
            let mut hits: Vec<(f64, usize, f64)> = Vec::new();
            for (fi, f) in faces.iter().enumerate() {
                let t = f.map(|i| q[i as usize]);
                if t.iter().any(|x| x.z <= 0.0) {
                    continue;
                }
                let [a, b, c] = t.map(|x| [x.x, x.y]);
                let area = (c[0] - a[0]) * (b[1] - a[1]) - (c[1] - a[1]) * (b[0] - a[0]);
                if area.abs() <= 1e-8 {
                    continue;
                }
                let e = |p: [f64; 2], u: [f64; 2], w: [f64; 2]| {
                    (p[0] - u[0]) * (w[1] - u[1]) - (p[1] - u[1]) * (w[0] - u[0])
                };
                let w = [e(p, b, c) / area, e(p, c, a) / area, e(p, a, b) / area];
                let inside = w.iter().all(|&x| x > 0.0);
                let dist = point_segment_sq(p, a, b).min(point_segment_sq(p, b, c)).min(point_segment_sq(p, c, a));
                if !inside && dist >= blur {
                    continue;
                }
                let wc = w.map(|x| x.max(0.0));
                let z = (wc[0] * t[0].z + wc[1] * t[1].z + wc[2] * t[2].z) / (wc[0] + wc[1] + wc[2]).max(1e-5);
                hits.push((z, fi, if inside { -dist } else { dist }));
            }
            hits.sort_by(|a, b| (a.0, a.1).partial_cmp(&(b.0, b.1)).unwrap());
            let keep = &hits[..hits.len().min(r.faces_per_pixel)];
            let none: f64 = keep.iter().map(|h| 1.0 - 1.0 / (1.0 + (h.2 / r.sigma).exp())).product();
            out[row * s + col] = 1.0 - none;
        }
    }
    out
}

fn to_f64(v: &[[f32; 3]]) -> Vec<[f64; 3]> {
    v.iter().map(|p| p.map(|x| x as f64)).collect()
}

fn assert_matches_reference(r: &SoftRasterizer, v: &[[f32; 3]], f: &Arc<Vec<[u32; 3]>>, cam: &Camera) -> Vec<f32> {
    let got = render(r, v, f, cam);
    let want = reference(r, &to_f64(v), f, cam);
    let worst = got.iter().zip(&want).map(|(&g, &w)| (g as f64 - w).abs()).fold(0.0, f64::max);
    // alpha is computed in f64 and rounded once to f32
    assert!(worst <= 1e-7, "max |fast - reference| = {worst:e}");
    got
}

#[test]
fn forward_matches_brute_force_on_real_meshes_from_random_views() {
    let r = SoftRasterizer { size: 64, ..SoftRasterizer::default() };
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for (v, f) in [load("clean/spot.obj"), box_chair(), load("clean/decimated-knight.off")] {
        for _ in 0..2 {
            let img = assert_matches_reference(&r, &v, &f, &Camera::random(&mut rng));
            // a real silhouette: solid inside, empty outside, soft in between
            let (full, empty) = (img.iter().filter(|&&a| a > 0.999).count(), img.iter().filter(|&&a| a == 0.0).count());
            assert!(full > 200 && empty > 200 && full + empty < img.len(), "{full} full, {empty} empty");
        }
    }
}

#[test]
fn forward_matches_brute_force_at_full_size_and_with_few_faces_per_pixel() {
    let (v, f) = load("clean/spot.obj");
    let cam = Camera::look_at(2.0, 10.0, 35.0);
    assert_matches_reference(&SoftRasterizer::default(), &v, &f, &cam);
    // with 2 faces per pixel the choice of the nearest matters wherever spot overlaps itself
    let few = SoftRasterizer { size: 64, faces_per_pixel: 2, ..SoftRasterizer::default() };
    let (v, f) = box_chair();
    let cam = Camera::look_at(2.0, 12.0, 150.0);
    let two = assert_matches_reference(&few, &v, &f, &cam);
    let all = render(&SoftRasterizer { faces_per_pixel: 40, ..few }, &v, &f, &cam);
    assert!(two.iter().zip(&all).any(|(a, b)| (a - b).abs() > 1e-3), "truncation to 2 faces changed nothing");
}

/// One big triangle in the plane y = 0 facing the front camera, with a vertical edge at x = 0.2.
fn triangle() -> (Vec<[f32; 3]>, Arc<Vec<[u32; 3]>>) {
    (vec![[0.2, 0.0, -0.8], [0.2, 0.0, 0.8], [-0.9, 0.0, 0.0]], Arc::new(vec![[0, 1, 2]]))
}

#[test]
fn one_triangle_is_solid_inside_empty_far_away_and_follows_the_sigmoid_at_its_edge() {
    let r = SoftRasterizer::default();
    let (v, f) = triangle();
    let cam = Camera::look_at(2.0, 0.0, 0.0);
    let img = render(&r, &v, &f, &cam);
    let s = r.size;
    let (row, focal) = (s / 2, cam.focal);
    // world x = 0.2 at depth 2 is NDC x = -focal 0.2 / 2 (+X is the image's right)
    let edge_x = -focal * 0.2 / 2.0;
    let mut seen_soft = 0;
    // columns whose nearest edge is the vertical one (the other two meet at x = -0.9)
    for col in s / 4..s {
        let x = 1.0 - (2 * col + 1) as f64 / s as f64;
        let signed = if x > edge_x { -sq(x - edge_x) } else { sq(x - edge_x) };
        let want = if signed >= r.blur_radius() { 0.0 } else { 1.0 / (1.0 + (signed / r.sigma).exp()) };
        let got = img[row * s + col] as f64;
        assert!((got - want).abs() < 1e-6, "column {col}: {got} vs {want}");
        if got > 0.01 && got < 0.99 {
            seen_soft += 1;
        }
    }
    assert!(seen_soft >= 2, "the edge falls off over about 2 pixels");
    // deep inside: 1; the corners, far from the triangle: 0
    assert_eq!(img[row * s + s / 2 - 10], 1.0);
    assert_eq!(img[0], 0.0);
    assert_eq!(img[s * s - 1], 0.0);
}

/// d/dv of sum_pixels w_pixel alpha_pixel from the op's backward (through candle's autograd).
fn analytic_gradient(r: &SoftRasterizer, v: &[[f32; 3]], f: &Arc<Vec<[u32; 3]>>, cam: &Camera, w: &[f32]) -> Vec<f32> {
    let var = Var::from_tensor(&tensor(v)).unwrap();
    let alpha = r.silhouette(var.as_tensor(), f, cam).unwrap();
    let weights = Tensor::from_vec(w.to_vec(), (r.size, r.size), &Device::Cpu).unwrap();
    let loss = (alpha * weights).unwrap().sum_all().unwrap();
    let grads = loss.backward().unwrap();
    grads.get(var.as_tensor()).unwrap().flatten_all().unwrap().to_vec1().unwrap()
}

/// Central differences of the f64 reference, vertex i, coordinate k.
fn numeric_gradient(
    r: &SoftRasterizer,
    v: &[[f64; 3]],
    f: &[[u32; 3]],
    cam: &Camera,
    w: &[f32],
    i: usize,
    k: usize,
) -> f64 {
    let h = 1e-7;
    let loss = |d: f64| {
        let mut v = v.to_vec();
        v[i][k] += d;
        reference(r, &v, f, cam).iter().zip(w).map(|(a, &w)| a * w as f64).sum::<f64>()
    };
    (loss(h) - loss(-h)) / (2.0 * h)
}

fn check_gradient(r: &SoftRasterizer, v: &[[f32; 3]], f: &Arc<Vec<[u32; 3]>>, cam: &Camera, seed: u64, checks: usize) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let w: Vec<f32> = (0..r.size * r.size).map(|_| rng.random::<f32>() * 2.0 - 1.0).collect();
    let g = analytic_gradient(r, v, f, cam, &w);
    // the vertices with the largest gradients: those on the silhouette's edge
    let mut order: Vec<usize> = (0..v.len()).collect();
    let norm = |i: usize| (0..3).map(|k| sq(g[i * 3 + k] as f64)).sum::<f64>();
    order.sort_by(|&a, &b| norm(b).partial_cmp(&norm(a)).unwrap());
    assert!(norm(order[0]) > 1.0, "no vertex has a gradient: nothing was tested");
    let v64 = to_f64(v);
    for &i in order.iter().take(checks) {
        for k in 0..3 {
            let num = numeric_gradient(r, &v64, f, cam, &w, i, k);
            let ana = g[i * 3 + k] as f64;
            let scale = norm(i).sqrt();
            assert!(
                (num - ana).abs() <= 1e-4 * scale + 1e-6,
                "vertex {i} coordinate {k}: analytic {ana}, numeric {num}"
            );
        }
    }
}

#[test]
fn gradient_matches_finite_differences_on_one_triangle() {
    let r = SoftRasterizer { size: 32, ..SoftRasterizer::default() };
    let (v, f) = triangle();
    check_gradient(&r, &v, &f, &Camera::look_at(2.0, 7.0, 20.0), 1, 3);
}

#[test]
fn gradient_matches_finite_differences_on_real_meshes() {
    let r = SoftRasterizer { size: 32, ..SoftRasterizer::default() };
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let (v, f) = load("clean/decimated-knight.off");
    check_gradient(&r, &v, &f, &Camera::random(&mut rng), 2, 6);
    let (v, f) = box_chair();
    check_gradient(&r, &v, &f, &Camera::random(&mut rng), 3, 6);
}

/// Centroid (column, row) of an image's alpha.
fn centroid(img: &[f32], s: usize) -> (f64, f64) {
    let total: f64 = img.iter().map(|&a| a as f64).sum();
    let (mut cx, mut cy) = (0.0, 0.0);
    for (i, &a) in img.iter().enumerate() {
        cx += (i % s) as f64 * a as f64;
        cy += (i / s) as f64 * a as f64;
    }
    (cx / total, cy / total)
}

#[test]
fn image_orientation_world_right_is_image_right_and_up_is_up() {
    let r = SoftRasterizer { size: 64, ..SoftRasterizer::default() };
    // a small triangle in the upper right (+X, +Z) of the front view, pointing right
    let v = vec![[0.3f32, 0.0, 0.3], [0.3, 0.0, 0.6], [0.7, 0.0, 0.45]];
    let f = Arc::new(vec![[0u32, 1, 2]]);
    let img = render(&r, &v, &f, &Camera::look_at(2.0, 0.0, 0.0));
    let (cx, cy) = centroid(&img, 64);
    assert!(cx > 40.0 && cy < 24.0, "centroid ({cx}, {cy})");
    // its tip (largest x) is to the right of its base: more alpha in the left part of its box
    let cols: Vec<f64> = (0..64).map(|c| (0..64).map(|row| img[row * 64 + c] as f64).sum()).collect();
    let first = cols.iter().position(|&a| a > 0.5).unwrap();
    let last = cols.iter().rposition(|&a| a > 0.5).unwrap();
    assert!(cols[first + 1] > cols[last - 1], "the base is on the left, the tip on the right");
    // from the right side (azimuth 90: the camera on +X looking towards -X), +Y is on the right
    let side = vec![[0.0f32, 0.3, 0.0], [0.0, 0.6, 0.3], [0.0, 0.6, -0.3]];
    let (cx, cy) = centroid(&render(&r, &side, &f, &Camera::look_at(2.0, 0.0, 90.0)), 64);
    assert!(cx > 40.0 && (cy - 31.5).abs() < 2.0, "centroid ({cx}, {cy})");
    // looking down from elevation 15 lifts the image of a point in front of the origin
    let near = vec![[-0.1f32, -0.5, -0.1], [0.1, -0.5, -0.1], [0.0, -0.5, 0.1]];
    let level = centroid(&render(&r, &near, &f, &Camera::look_at(2.0, 0.0, 0.0)), 64).1;
    let above = centroid(&render(&r, &near, &f, &Camera::look_at(2.0, 15.0, 0.0)), 64).1;
    assert!(above > level + 3.0, "a higher camera sees it lower: rows {level} -> {above}");
}

#[test]
fn same_input_gives_bit_identical_images_and_gradients() {
    let r = SoftRasterizer::default();
    let (v, f) = load("clean/spot.obj");
    let cam = Camera::look_at(2.0, -5.0, 120.0);
    let w: Vec<f32> = (0..r.size * r.size).map(|i| ((i * 7919) % 13) as f32 - 6.0).collect();
    let a = (render(&r, &v, &f, &cam), analytic_gradient(&r, &v, &f, &cam, &w));
    for _ in 0..3 {
        let b = (render(&r, &v, &f, &cam), analytic_gradient(&r, &v, &f, &cam, &w));
        assert!(a.0.iter().zip(&b.0).all(|(x, y)| x.to_bits() == y.to_bits()));
        assert!(a.1.iter().zip(&b.1).all(|(x, y)| x.to_bits() == y.to_bits()));
    }
}

#[test]
fn faces_behind_or_through_the_camera_plane_are_dropped() {
    let r = SoftRasterizer { size: 32, ..SoftRasterizer::default() };
    let cam = Camera::look_at(2.0, 0.0, 0.0); // eye at y = -2, looking towards +y
    let f = Arc::new(vec![[0u32, 1, 2]]);
    let behind = vec![[-0.5f32, -3.0, -0.5], [0.5, -3.0, -0.5], [0.0, -3.0, 0.5]];
    assert!(render(&r, &behind, &f, &cam).iter().all(|&a| a == 0.0));
    // one vertex behind the eye: its projection would wrap around the screen
    let through = vec![[-0.5f32, 0.0, -0.5], [0.5, 0.0, -0.5], [0.0, -2.5, 0.5]];
    assert!(render(&r, &through, &f, &cam).iter().all(|&a| a == 0.0));
    // the same face in front is drawn
    let front = vec![[-0.5f32, 0.0, -0.5], [0.5, 0.0, -0.5], [0.0, 0.0, 0.5]];
    assert!(render(&r, &front, &f, &cam).contains(&1.0));
}

#[test]
fn empty_and_degenerate_meshes_give_zero_images_and_zero_gradients() {
    let r = SoftRasterizer { size: 16, ..SoftRasterizer::default() };
    let cam = Camera::look_at(2.0, 0.0, 0.0);
    let none = Tensor::zeros((0, 3), DType::F32, &Device::Cpu).unwrap();
    let img = r.silhouette(&none, &Arc::new(vec![]), &cam).unwrap();
    assert_eq!(img.dims(), [16, 16]);
    assert_eq!(img.sum_all().unwrap().to_scalar::<f32>().unwrap(), 0.0);
    // collinear and repeated vertices: zero area, nothing drawn, zero gradient
    let v = vec![[0.0f32, 0.0, 0.0], [0.5, 0.0, 0.5], [1.0, 0.0, 1.0]];
    let f = Arc::new(vec![[0u32, 1, 2], [0, 0, 1]]);
    assert!(render(&r, &v, &f, &cam).iter().all(|&a| a == 0.0));
    let g = analytic_gradient(&r, &v, &f, &cam, &[1.0; 256]);
    assert!(g.iter().all(|&x| x == 0.0));
}

#[test]
fn bad_input_is_a_clear_error() {
    let r = SoftRasterizer::default();
    let cam = Camera::look_at(2.0, 0.0, 0.0);
    let (v, f) = triangle();
    let t = tensor(&v);
    let msg = |e: Error| e.to_string();
    let bad_index = Arc::new(vec![[0u32, 1, 3]]);
    assert!(msg(r.silhouette(&t, &bad_index, &cam).unwrap_err()).contains("indexes past the 3 vertices"));
    let flat = Tensor::zeros((3, 2), DType::F32, &Device::Cpu).unwrap();
    assert!(msg(r.silhouette(&flat, &f, &cam).unwrap_err()).contains("(n, 3)"));
    let f64s = t.to_dtype(DType::F64).unwrap();
    assert!(msg(r.silhouette(&f64s, &f, &cam).unwrap_err()).contains("f32"));
    let nan = tensor(&[[0.0, 0.0, f32::NAN], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]);
    assert!(msg(r.silhouette(&nan, &f, &cam).unwrap_err()).contains("vertex 0 is not finite"));
    for bad in [
        SoftRasterizer { size: 0, ..r },
        SoftRasterizer { sigma: 0.0, ..r },
        SoftRasterizer { faces_per_pixel: 0, ..r },
    ] {
        assert!(matches!(bad.silhouette(&t, &f, &cam), Err(Error::InvalidArgument(_))));
    }
    assert!(discriminator_images(&[]).is_err());
    let small = SoftRasterizer { size: 64, ..r }.silhouette(&t, &f, &cam).unwrap();
    assert!(discriminator_images(&[small]).is_err());
}

#[test]
fn a_strided_view_of_the_vertices_renders_the_same() {
    let r = SoftRasterizer { size: 32, ..SoftRasterizer::default() };
    let (v, f) = load("clean/decimated-knight.off");
    let cam = Camera::look_at(2.0, 3.0, -40.0);
    let t = tensor(&v).t().unwrap().contiguous().unwrap().t().unwrap();
    assert!(!t.is_contiguous());
    let a: Vec<f32> = r.silhouette(&t, &f, &cam).unwrap().flatten_all().unwrap().to_vec1().unwrap();
    assert_eq!(a, render(&r, &v, &f, &cam));
}

#[test]
fn discriminator_takes_the_images_and_its_gradient_reaches_the_vertices() {
    let r = SoftRasterizer::default();
    let (v, f) = box_chair();
    let var = Var::from_tensor(&tensor(&v)).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let sils: Vec<Tensor> =
        (0..2).map(|_| r.silhouette(var.as_tensor(), &f, &Camera::random(&mut rng)).unwrap()).collect();
    let images = discriminator_images(&sils).unwrap();
    assert_eq!(images.dims(), [2, 128, 128, 4]);
    let white = images.narrow(3, 0, 3).unwrap().flatten_all().unwrap().to_vec1::<f32>().unwrap();
    assert!(white.iter().all(|&x| x == 1.0));
    let alpha = images.narrow(3, 3, 1).unwrap().squeeze(3).unwrap();
    assert_eq!(
        alpha.get(1).unwrap().flatten_all().unwrap().to_vec1::<f32>().unwrap(),
        sils[1].flatten_all().unwrap().to_vec1::<f32>().unwrap()
    );
    let d = Discriminator::new(0, &Device::Cpu).unwrap();
    let logits = d.logits(&images, Mode::Train).unwrap();
    assert_eq!(logits.dims(), [2, 1]);
    let grads = logits.sum_all().unwrap().backward().unwrap();
    let g = grads.get(var.as_tensor()).unwrap().abs().unwrap().sum_all().unwrap().to_scalar::<f32>().unwrap();
    assert!(g > 0.0 && g.is_finite());
}

// Shaded previews and contact sheets on real meshes; the PNGs land in target/render/ for a look.

fn out_dir() -> PathBuf {
    let d = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../target/render");
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn geometry(v: &[[f32; 3]], f: &[[u32; 3]]) -> (Vec<[f64; 3]>, Vec<[usize; 3]>) {
    (v.iter().map(|p| p.map(|x| x as f64)).collect(), f.iter().map(|t| t.map(|i| i as usize)).collect())
}

fn is_white(p: &[u8]) -> bool {
    p == [255, 255, 255]
}

#[test]
fn chair_in_three_quarter_view_shows_distinct_shades_on_white() {
    let (v, f) = box_chair();
    let (v, f) = geometry(&v, &f);
    let img = Preview::default().render(&v, &f, Colouring::Uniform(DEFAULT_COLOUR)).unwrap();
    write_png(&out_dir().join("preview_box_chair.png"), &img).unwrap();
    assert_eq!((img.width, img.height), (256, 256));
    for (x, y) in [(0, 0), (255, 0), (0, 255), (255, 255)] {
        assert!(is_white(img.pixel(x, y)));
    }
    let covered = img.data.chunks_exact(3).filter(|p| !is_white(p)).count();
    assert!(covered > 256 * 256 / 10, "the chair covers {covered} pixels");
    // front, side and top of the boxes face the lamp differently: at least three solid shades
    let mut shades = std::collections::BTreeMap::new();
    for p in img.data.chunks_exact(3).filter(|p| !is_white(p)) {
        *shades.entry(p[0]).or_insert(0usize) += 1;
    }
    let big = shades.values().filter(|&&n| n > 300).count();
    assert!(big >= 3, "solid shades: {shades:?}");
}

#[test]
fn nearer_faces_hide_farther_ones_whatever_their_order() {
    // two overlapping squares' worth of triangles in front of the camera (eye at y = -2.3)
    let v = vec![
        [-0.5, 0.3, -0.5],
        [0.5, 0.3, -0.5],
        [0.0, 0.3, 0.5], // far
        [-0.3, -0.3, -0.3],
        [0.3, -0.3, -0.3],
        [0.0, -0.3, 0.3], // near
    ];
    let colours = [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]];
    let p = Preview { camera: Camera::look_at(2.3, 0.0, 0.0), ..Preview::default() };
    let a = p.render(&v, &[[0, 1, 2], [3, 4, 5]], Colouring::PerFace(&colours)).unwrap();
    let b = p.render(&v, &[[3, 4, 5], [0, 1, 2]], Colouring::PerFace(&[colours[1], colours[0]])).unwrap();
    assert_eq!(a, b);
    let centre = a.pixel(128, 140);
    assert!(centre[2] > 100 && centre[0] == 0, "the near blue face is in front: {centre:?}");
    assert!(a.data.chunks_exact(3).any(|p| p[0] > 100 && p[2] == 0), "the far red face shows around it");
}

#[test]
fn per_vertex_colours_blend_and_supersampling_softens_edges() {
    let (v, f) = load("clean/spot.obj");
    let (v, f) = geometry(&v, &f);
    // colour by height: blue at the bottom, orange at the top
    let colours: Vec<[f64; 3]> = v
        .iter()
        .map(|p| {
            let t = (p[2] + 1.0) / 2.0;
            [t, 0.5 * t + 0.2, 1.0 - t]
        })
        .collect();
    let img = Preview::default().render(&v, &f, Colouring::PerVertex(&colours)).unwrap();
    write_png(&out_dir().join("preview_spot_height.png"), &img).unwrap();
    let blueish = img.data.chunks_exact(3).filter(|p| p[2] > p[0] + 40).count();
    let warm = img.data.chunks_exact(3).filter(|p| p[0] > p[2] + 40).count();
    assert!(blueish > 500 && warm > 500, "{blueish} blue, {warm} warm pixels");
    // supersampling gives intermediate values along the outline, one sample per pixel does not
    let hard = Preview { supersample: 1, ..Preview::default() };
    let grey = |img: &Image| img.data.chunks_exact(3).filter(|p| !is_white(p) && p.iter().all(|&c| c > 235)).count();
    let flat = |p: Preview| p.render(&v, &f, Colouring::Uniform([0.2, 0.2, 0.2])).unwrap();
    assert!(grey(&flat(Preview::default())) > 4 * grey(&flat(hard)) + 20);
}

#[test]
fn preview_bad_input_is_a_clear_error_and_no_faces_is_white() {
    let v = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]];
    let p = Preview { size: 32, ..Preview::default() };
    let white = p.render(&v, &[], Colouring::Uniform(DEFAULT_COLOUR)).unwrap();
    assert!(white.data.iter().all(|&b| b == 255));
    let e = |r: Result<Image, Error>| r.unwrap_err().to_string();
    assert!(e(p.render(&v, &[[0, 1, 3]], Colouring::Uniform(DEFAULT_COLOUR))).contains("indexes past"));
    assert!(e(p.render(&v, &[[0, 1, 2]], Colouring::PerVertex(&[[0.0; 3]; 2]))).contains("2 vertex colours for 3"));
    assert!(e(p.render(&v, &[[0, 1, 2]], Colouring::PerFace(&[]))).contains("0 face colours for 1"));
    let nan = vec![[f64::NAN, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]];
    assert!(e(p.render(&nan, &[[0, 1, 2]], Colouring::Uniform(DEFAULT_COLOUR))).contains("not finite"));
    assert!(Preview { size: 0, ..p }.render(&v, &[], Colouring::Uniform(DEFAULT_COLOUR)).is_err());
    assert!(Preview { supersample: 0, ..p }.render(&v, &[], Colouring::Uniform(DEFAULT_COLOUR)).is_err());
}

#[test]
fn contact_sheet_lays_out_tiles_with_labels() {
    let (v, f) = box_chair();
    let (v, f) = geometry(&v, &f);
    let p = Preview { size: 128, ..Preview::default() };
    // rows: the chair with its legs stretched by -0.2, 0, +0.2 (a meta-handle-like edit)
    let names = ["legs shorter", "as is", "legs longer"].map(String::from);
    let tiles: Vec<Vec<Image>> = [-0.2, 0.0, 0.2]
        .iter()
        .map(|&a| {
            let moved: Vec<[f64; 3]> =
                v.iter().map(|q| if q[2] < -0.5 { [q[0], q[1], q[2] - a] } else { *q }).collect();
            [20.0, 35.0, 90.0]
                .iter()
                .map(|&azim| {
                    Preview { camera: Camera::look_at(2.3, 20.0, azim), ..p }
                        .render(&moved, &f, Colouring::Uniform(DEFAULT_COLOUR))
                        .unwrap()
                })
                .collect()
        })
        .collect();
    let cols = ["azim 20", "azim 35", "azim 90"].map(String::from);
    let sheet = contact_sheet(&tiles, Some(&names), Some(&cols)).unwrap();
    write_png(&out_dir().join("contact_sheet_box_chair.png"), &sheet).unwrap();
    let plain = contact_sheet(&tiles, None, None).unwrap();
    assert_eq!((plain.width, plain.height), (2 * 10 + 3 * 128 + 2 * 6, 2 * 10 + 3 * 128 + 2 * 6));
    assert!(sheet.width > plain.width + 60 && sheet.height > plain.height + 10);
    // the row labels are dark text left of the tiles
    let label_area = (0..sheet.height).flat_map(|y| (0..sheet.width - plain.width).map(move |x| (x, y)));
    assert!(label_area.filter(|&(x, y)| sheet.pixel(x, y)[0] < 100).count() > 150);
    // the tile at row 1, column 2 is the one rendered
    let (x0, y0) = (sheet.width - plain.width + 10 + 2 * 134, sheet.height - plain.height + 10 + 134);
    assert!((0..128).all(|y| (0..128).all(|x| sheet.pixel(x0 + x, y0 + y) == tiles[1][2].pixel(x, y))));
    // bad layouts
    let ragged = vec![tiles[0].clone(), tiles[1][..2].to_vec()];
    assert!(contact_sheet(&ragged, None, None).unwrap_err().to_string().contains("row 1 has 2 tiles"));
    assert!(contact_sheet(&tiles, Some(&names[..2]), None).unwrap_err().to_string().contains("2 row labels for 3"));
    let mut mixed = tiles.clone();
    mixed[2][0] = Image::filled(10, 10, &[0]).unwrap();
    assert!(contact_sheet(&mixed, None, None).is_err());
    assert!(contact_sheet(&[], None, None).is_err());
}

#[test]
fn silhouettes_for_inspection() {
    let r = SoftRasterizer::default();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut tiles = Vec::new();
    for (name, (v, f)) in [("spot", load("clean/spot.obj")), ("box_chair", box_chair())] {
        let t = Tensor::from_vec(v.concat(), (v.len(), 3), &Device::Cpu).unwrap();
        let row: Vec<Image> = (0..4)
            .map(|_| Image::from_silhouette(&r.silhouette(&t, &f, &Camera::random(&mut rng)).unwrap()).unwrap())
            .collect();
        write_png(&out_dir().join(format!("silhouette_{name}.png")), &row[0]).unwrap();
        tiles.push(row);
    }
    let sheet = contact_sheet(&tiles, Some(&["spot".into(), "box chair".into()]), None).unwrap();
    write_png(&out_dir().join("silhouettes_random_views.png"), &sheet).unwrap();
}
