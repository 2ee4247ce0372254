//! Shaded previews and contact sheets on real meshes; the PNGs land in target/render/ for a look.

use super::camera::Camera;
use super::contact_sheet::contact_sheet;
use super::image::{write_png, Image};
use super::preview::{Colouring, Preview, DEFAULT_COLOUR};
use super::silhouette_tests::{box_chair, load};
use crate::ops::silhouette::SoftRasterizer;
use crate::Error;
use candle_core::{Device, Tensor};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::PathBuf;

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
