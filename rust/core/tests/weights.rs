//! The weights pipeline on real meshes: every method's promises (partition of unity, linear
//! precision, identity at the control points), determinism, robustness, and never a silent
//! singular solve.

mod common;

use common::data;
use metahandles::bihar::{biharmonic_coordinates, Elements};
use metahandles::embed::lattice::Lattice;
use metahandles::mesh::{self, Mesh};
use metahandles::weights::{compute_weights, ControlPoints, Method, WeightOptions, Weights};
use metahandles::Error;
use ndarray::Array2;
use std::path::PathBuf;

fn meshes_in(folder: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(data(folder)).unwrap().map(|e| e.unwrap().path()).collect();
    v.sort();
    v
}

fn lattice(resolution: usize) -> WeightOptions<'static> {
    WeightOptions { method: Method::Lattice { resolution }, ..WeightOptions::default() }
}

fn max_abs(a: impl IntoIterator<Item = f64>) -> f64 {
    a.into_iter().fold(0.0, |m, x| m.max(x.abs()))
}

fn partition_error(w: &Array2<f64>) -> f64 {
    max_abs(w.rows().into_iter().map(|r| r.sum() - 1.0))
}

fn linear_precision_error(w: &Array2<f64>, c0: &[[f64; 3]], v: &[[f64; 3]]) -> f64 {
    let c = Array2::from_shape_fn((c0.len(), 3), |(i, k)| c0[i][k]);
    let wc = w.dot(&c);
    max_abs((0..v.len()).flat_map(|i| (0..3).map(move |k| (i, k))).map(|(i, k)| wc[(i, k)] - v[i][k]))
}

fn check_lattice_promises(name: &str, m: &Mesh, w: &Weights) {
    assert!(w.weights.iter().all(|x| x.is_finite()), "{name}: non-finite weights");
    assert_eq!(w.weights.dim(), (m.vertices.len(), w.control_points.len()));
    let pou = partition_error(&w.weights);
    let lin = linear_precision_error(&w.weights, &w.control_positions, &m.vertices);
    assert!(pou < 1e-9, "{name}: partition of unity error {pou:e}");
    assert!(lin < 1e-8, "{name}: linear precision error {lin:e}");
    let pou_pc = partition_error(&w.point_weights);
    let lin_pc = linear_precision_error(&w.point_weights, &w.control_positions, &w.points);
    assert!(pou_pc < 1e-9 && lin_pc < 1e-8, "{name}: samples {pou_pc:e} {lin_pc:e}");
}

#[test]
fn lattice_weights_on_every_clean_and_hard_mesh() {
    for path in meshes_in("meshes/clean").into_iter().chain(meshes_in("meshes/hard")) {
        let name = path.display().to_string();
        let prepared = mesh::load(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
        let m = &prepared.mesh;
        let surface_vertices = {
            let mut u = vec![false; m.vertices.len()];
            m.faces.iter().flatten().for_each(|&v| u[v] = true);
            u.iter().filter(|&&x| x).count()
        };
        let c = 50.min(surface_vertices);
        let options = WeightOptions { control_points: ControlPoints::Count(c), ..lattice(32) };
        match compute_weights(m, &options) {
            Ok(w) => check_lattice_promises(&name, m, &w),
            // only meshes too small for 4 control points not on one plane may refuse
            Err(e) => assert!(c < 8, "{name}: {e}"),
        }
    }
}

#[test]
fn lattice_weights_are_the_identity_at_the_control_nodes() {
    let m = mesh::load(&data("meshes/clean/truck.obj")).unwrap().mesh;
    let control = metahandles::sampling::farthest_point_sampling(&m.vertices, &m.faces, 30).unwrap();
    let lattice = Lattice::build(&m.vertices, &m.faces, &control, 24).unwrap();
    let w = biharmonic_coordinates(&lattice.nodes, Elements::Tets(&lattice.tets), &lattice.handles).unwrap();
    for (j, &h) in lattice.handles.iter().enumerate() {
        for k in 0..control.len() {
            assert_eq!(w[(h, k)], if j == k { 1.0 } else { 0.0 });
        }
    }
    // and the nodes themselves have linear precision
    let c0: Vec<[f64; 3]> = lattice.handles.iter().map(|&h| lattice.nodes[h]).collect();
    assert!(linear_precision_error(&w, &c0, &lattice.nodes) < 1e-9);
}

#[test]
fn weights_are_deterministic() {
    let m = mesh::load(&data("meshes/clean/fandisk.obj")).unwrap().mesh;
    let a = compute_weights(&m, &lattice(24)).unwrap();
    let b = compute_weights(&m, &lattice(24)).unwrap();
    assert_eq!(a.control_points, b.control_points);
    assert_eq!(a.weights, b.weights);
    assert_eq!(a.point_weights, b.point_weights);
    assert_eq!(a.points, b.points);
}

#[test]
fn surface_weights_keep_partition_of_unity_and_identity() {
    for name in ["spot.obj", "bunny.off", "fertility.off"] {
        let m = mesh::load(&data(&format!("meshes/clean/{name}"))).unwrap().mesh;
        let w = compute_weights(&m, &WeightOptions { method: Method::Surface, ..WeightOptions::default() }).unwrap();
        assert!(partition_error(&w.weights) < 1e-9, "{name}");
        for (j, &v) in w.control_points.iter().enumerate() {
            for k in 0..w.control_points.len() {
                assert_eq!(w.weights[(v, k)], if j == k { 1.0 } else { 0.0 });
            }
        }
    }
}

#[test]
fn tet_weights_on_ftetwild_meshes() {
    for name in ["spot", "knight", "blobby_3cc"] {
        let surface = mesh::load(&data(&format!("tets/{name}_surface.obj"))).unwrap();
        let mut tet = mesh::read_medit(&data(&format!("tets/{name}.mesh"))).unwrap();
        for v in &mut tet.vertices {
            *v = surface.normalization.apply(*v);
        }
        let options = WeightOptions {
            method: Method::Tet { vertices: &tet.vertices, tets: &tet.tets },
            ..WeightOptions::default()
        };
        let w = compute_weights(&surface.mesh, &options).unwrap();
        let m = &surface.mesh;
        assert!(partition_error(&w.weights) < 1e-9, "{name}");
        assert!(linear_precision_error(&w.weights, &w.control_positions, &m.vertices) < 1e-8, "{name}");
        for (j, &v) in w.control_points.iter().enumerate() {
            for k in 0..w.control_points.len() {
                assert_eq!(w.weights[(v, k)], if j == k { 1.0 } else { 0.0 }, "{name}");
            }
        }
    }
}

/// Two unit cubes of Kuhn tets far apart, as one tet mesh.
fn two_cubes() -> (Vec<[f64; 3]>, Vec<[usize; 4]>) {
    let mut v = Vec::new();
    let mut t = Vec::new();
    for offset in [0.0, 5.0] {
        let base = v.len();
        for b in 0..8usize {
            v.push([offset + (b & 1) as f64, ((b >> 1) & 1) as f64, ((b >> 2) & 1) as f64]);
        }
        for order in [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]] {
            let mut corner = 0usize;
            let mut tet = [base; 4];
            for (s, axis) in order.iter().enumerate() {
                corner |= 1 << axis;
                tet[s + 1] = base + corner;
            }
            t.push(metahandles::embed::tet::orient_positive(&v, tet));
        }
    }
    (v, t)
}

#[test]
fn a_piece_without_enough_handles_is_an_error_not_a_singular_solve() {
    let (v, t) = two_cubes();
    // all handles on the first cube
    let err = biharmonic_coordinates(&v, Elements::Tets(&t), &[0, 3, 5, 6, 7]).unwrap_err();
    assert!(matches!(err, Error::Solve(_)), "{err}");
    assert!(err.to_string().contains("piece 1"), "{err}");
    // handles on both, but coplanar on the second
    let err = biharmonic_coordinates(&v, Elements::Tets(&t), &[0, 3, 5, 6, 8, 9, 10, 11]).unwrap_err();
    assert!(err.to_string().contains("on one plane"), "{err}");
    // enough on both: fine
    let w = biharmonic_coordinates(&v, Elements::Tets(&t), &[0, 3, 5, 6, 8, 11, 13, 14]).unwrap();
    assert!(partition_error(&w) < 1e-12);
}

#[test]
fn a_repeated_element_is_an_error_not_wrong_weights() {
    let (v, mut t) = two_cubes();
    let handles = [0, 3, 5, 6, 8, 11, 13, 14];
    // The same tet again, its vertices in another order: the weights lost linear precision
    // with no error.
    t.push([t[2][1], t[2][0], t[2][3], t[2][2]]);
    let err = biharmonic_coordinates(&v, Elements::Tets(&t), &handles).unwrap_err();
    assert!(matches!(err, Error::InvalidMesh(_)), "{err}");
    assert_eq!(
        err.to_string(),
        "invalid mesh: element 12 repeats element 2 (the same vertices): give each element once"
    );
    t.pop();
    let w = biharmonic_coordinates(&v, Elements::Tets(&t), &handles).unwrap();
    let c0: Vec<[f64; 3]> = handles.iter().map(|&h| v[h]).collect();
    assert!(linear_precision_error(&w, &c0, &v) < 1e-12);
}

#[test]
fn a_mesh_out_of_scale_is_named_as_such() {
    let (v, t) = two_cubes();
    let handles = [0, 3, 5, 6, 8, 11, 13, 14];
    // Every tet was "degenerate (zero volume)".
    for (scale, span) in [(1e100, "6.0e100"), (1e-100, "6.0e-100")] {
        let scaled: Vec<[f64; 3]> = v.iter().map(|p| p.map(|x| x * scale)).collect();
        let err = biharmonic_coordinates(&scaled, Elements::Tets(&t), &handles).unwrap_err();
        assert_eq!(
            err.to_string(),
            format!(
                "invalid mesh: the vertices span {span}, outside 1e-40 to 1e40: scale the mesh to a size near 1 \
                 (its volumes would overflow or vanish in double precision)"
            )
        );
    }
    let scaled: Vec<[f64; 3]> = v.iter().map(|p| p.map(|x| x * 1e20)).collect();
    assert!(biharmonic_coordinates(&scaled, Elements::Tets(&t), &handles).is_ok());
}

#[test]
fn lattice_bridges_a_part_that_got_no_control_point() {
    // spot, plus a small closed box far from it that no control point is on
    let mut m = mesh::load(&data("meshes/clean/spot.obj")).unwrap().mesh;
    let control = metahandles::sampling::farthest_point_sampling(&m.vertices, &m.faces, 50).unwrap();
    let base = m.vertices.len();
    for b in 0..8usize {
        m.vertices.push([1.6 + 0.1 * (b & 1) as f64, 0.1 * ((b >> 1) & 1) as f64, 0.1 * ((b >> 2) & 1) as f64]);
    }
    for q in [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]] {
        m.faces.push([base + q[0], base + q[1], base + q[2]]);
        m.faces.push([base + q[0], base + q[2], base + q[3]]);
    }
    let options = WeightOptions { control_points: ControlPoints::Vertices(control), ..lattice(32) };
    let w = compute_weights(&m, &options).unwrap();
    check_lattice_promises("spot + box", &m, &w);
    assert!(w.lattice.unwrap().bridges >= 1);
}

#[test]
fn a_flat_mesh_gets_lattice_weights() {
    // one planar quad grid: every nearest lattice corner would lie on one grid plane
    let n = 6;
    let vertices: Vec<[f64; 3]> =
        (0..n * n).map(|i| [(i % n) as f64 / 5.0 - 0.5, (i / n) as f64 / 5.0 - 0.5, 0.0]).collect();
    let mut faces = Vec::new();
    for y in 0..n - 1 {
        for x in 0..n - 1 {
            let i = y * n + x;
            faces.push([i, i + 1, i + n + 1]);
            faces.push([i, i + n + 1, i + n]);
        }
    }
    let m = Mesh { vertices, faces };
    let w = compute_weights(&m, &WeightOptions { control_points: ControlPoints::Count(8), ..lattice(16) }).unwrap();
    check_lattice_promises("plane", &m, &w);
}

#[test]
fn bad_meshes_give_weights_or_clear_errors() {
    for path in meshes_in("meshes/bad") {
        let name = path.display().to_string();
        let Ok(prepared) = mesh::load(&path) else { continue };
        match compute_weights(&prepared.mesh, &WeightOptions { control_points: ControlPoints::Count(4), ..lattice(16) })
        {
            Ok(w) => check_lattice_promises(&name, &prepared.mesh, &w),
            Err(e) => assert!(!e.to_string().is_empty(), "{name}"),
        }
    }
}

#[test]
fn arguments_are_checked() {
    let m = mesh::load(&data("meshes/clean/decimated-knight.off")).unwrap().mesh;
    let too_many = WeightOptions { control_points: ControlPoints::Count(100_000), ..WeightOptions::default() };
    assert!(matches!(compute_weights(&m, &too_many), Err(Error::InvalidArgument(_))));
    assert!(matches!(compute_weights(&m, &lattice(1)), Err(Error::InvalidArgument(_))));
    let twice = WeightOptions { control_points: ControlPoints::Vertices(vec![1, 2, 3, 1]), ..WeightOptions::default() };
    assert!(compute_weights(&m, &twice).is_err());
    let out_of_range =
        WeightOptions { control_points: ControlPoints::Vertices(vec![1, 2, 3, 1 << 40]), ..WeightOptions::default() };
    assert!(matches!(compute_weights(&m, &out_of_range), Err(Error::InvalidArgument(_))));
    let nan = Mesh { vertices: vec![[f64::NAN, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], faces: vec![[0, 1, 2]] };
    assert!(matches!(compute_weights(&nan, &WeightOptions::default()), Err(Error::InvalidMesh(_))));
    let bad_face = Mesh { vertices: vec![[0.0; 3]; 3], faces: vec![[0, 1, 7]] };
    assert!(matches!(compute_weights(&bad_face, &WeightOptions::default()), Err(Error::InvalidMesh(_))));
    let empty = Mesh { vertices: vec![[0.0; 3]; 3], faces: vec![] };
    assert!(matches!(compute_weights(&empty, &WeightOptions::default()), Err(Error::InvalidMesh(_))));
}
