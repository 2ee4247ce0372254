//! Every real mesh under tests/data/meshes loads, or fails with a clear error, and what loads
//! agrees with independent counts and with the other encodings of the same model.

mod common;

use metahandles::geometry::{add, cross, dot, norm, sub};
use metahandles::mesh::{load, prepare, read, read_bytes, read_medit, write_medit, Format, PreparedMesh, RawMesh};
use std::path::{Path, PathBuf};

fn data() -> PathBuf {
    common::data("meshes")
}

fn mesh_files() -> Vec<PathBuf> {
    let mut files = Vec::new();
    for folder in ["clean", "hard", "bad", "gltf"] {
        let entries = std::fs::read_dir(data().join(folder)).expect("test data folder");
        for entry in entries {
            let path = entry.expect("directory entry").path();
            if Format::from_path(&path).is_ok() {
                files.push(path);
            }
        }
    }
    files.sort();
    files
}

fn name(path: &Path) -> String {
    path.strip_prefix(data()).unwrap_or(path).display().to_string()
}

/// The files that must fail, and a piece of their message.
const EXPECTED_ERRORS: [(&str, &str); 2] = [
    // A face of 0 vertices, then one of 2 vertices with index 20 of 3.
    ("bad/invalid.off", "line 6: a face needs at least 3 vertices, this one has 0"),
    // `3.1+e2` is no number.
    ("bad/number_formats.obj", "line 11: '3.1+e2' is not a number"),
];

#[test]
fn every_file_loads_or_fails_clearly() {
    let files = mesh_files();
    assert!(files.len() >= 40, "found only {} mesh files", files.len());
    for path in &files {
        let name = name(path);
        match (load(path), EXPECTED_ERRORS.iter().find(|(file, _)| *file == name)) {
            (Ok(prepared), None) => check_prepared(&name, &read(path).expect("read after load"), &prepared),
            (Err(error), Some((_, expected))) => {
                let message = error.to_string();
                assert!(message.contains(expected), "{name}: {message}");
                assert!(message.contains(&name), "{name}: the message should name the file: {message}");
            }
            (Ok(_), Some(_)) => panic!("{name} should fail"),
            (Err(error), None) => panic!("{name}: {error}"),
        }
    }
}

/// Normalized into the unit sphere, centred; each file vertex maps to a mesh vertex within
/// the weld tolerance; the report adds up.
fn check_prepared(name: &str, raw: &RawMesh, prepared: &PreparedMesh) {
    let vertices = &prepared.mesh.vertices;
    let radius = vertices.iter().map(|p| norm(*p)).fold(0.0, f64::max);
    if vertices.len() > 1 {
        assert!((radius - 1.0).abs() < 1e-12, "{name}: max radius {radius}");
    }
    for k in 0..3 {
        let lo = vertices.iter().map(|p| p[k]).fold(f64::INFINITY, f64::min);
        let hi = vertices.iter().map(|p| p[k]).fold(f64::NEG_INFINITY, f64::max);
        assert!((lo + hi).abs() < 1e-12, "{name}: bounding box centre {} on axis {k}", (lo + hi) / 2.0);
    }
    assert_eq!(prepared.vertex_map.len(), raw.positions.len(), "{name}");
    for (i, &p) in raw.positions.iter().enumerate() {
        let q = vertices[prepared.vertex_map[i]];
        let moved = norm(sub(prepared.normalization.apply(p), q));
        // The tolerance is 1e-9 of the file's diagonal, at most 2 once normalized.
        assert!(moved < 2.1e-9, "{name}: file vertex {i} is {moved} from its mesh vertex");
    }
    let report = prepared.report;
    assert_eq!(report.file_vertices, raw.positions.len(), "{name}");
    assert_eq!(report.welded, raw.positions.len() - vertices.len(), "{name}");
    assert_eq!(report.polygons, raw.polygons.len(), "{name}");
    assert_eq!(report.triangles, prepared.mesh.faces.len(), "{name}");
    if raw.polygons.iter().all(|p| p.len() == 3) {
        assert_eq!(
            report.triangles + report.degenerate_dropped + report.duplicates_dropped,
            raw.polygons.len(),
            "{name}"
        );
    }
    let mut used = vec![false; vertices.len()];
    prepared.mesh.faces.iter().flatten().for_each(|&i| used[i] = true);
    assert_eq!(report.loose_vertices, used.iter().filter(|u| !**u).count(), "{name}");
}

#[test]
fn counts_match_the_files_own() {
    for path in mesh_files() {
        let name = name(&path);
        let text = std::fs::read_to_string(&path).unwrap_or_default();
        let expected = match path.extension().and_then(|e| e.to_str()) {
            Some("obj") if !name.starts_with("bad/") => obj_counts(&text),
            Some("off") if !name.starts_with("bad/") => off_counts(&text),
            _ => continue,
        };
        let raw = read(&path).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!((raw.positions.len(), raw.polygons.len()), expected, "{name}");
    }
}

/// `v` and `f` lines.
fn obj_counts(text: &str) -> (usize, usize) {
    let count = |keyword: &str| text.lines().filter(|l| l.split_whitespace().next() == Some(keyword)).count();
    (count("v"), count("f"))
}

/// The header's vertex and face counts.
fn off_counts(text: &str) -> (usize, usize) {
    let mut numbers = text
        .lines()
        .map(|l| l.split('#').next().unwrap_or(""))
        .flat_map(str::split_whitespace)
        .skip_while(|t| t.ends_with("OFF"))
        .map(|t| t.parse::<usize>().expect("OFF count"));
    (numbers.next().expect("vertex count"), numbers.next().expect("face count"))
}

#[test]
fn cubes_in_every_format_are_eight_vertices_and_twelve_triangles() {
    for file in [
        "bad/box_UTF16BE.obj",
        "bad/box_without_lineending.obj",
        "bad/cube.ply",
        "bad/cube_binary.ply",
        "hard/cube-shuffled.off",
    ] {
        let prepared = load(&data().join(file)).unwrap();
        assert_eq!((prepared.mesh.vertices.len(), prepared.mesh.faces.len()), (8, 12), "{file}");
        assert_eq!(prepared.report.loose_vertices, 0, "{file}");
    }
    // The ASCII and binary PLY cubes have the same vertices in the same order.
    let ascii = read(&data().join("bad/cube.ply")).unwrap();
    let binary = read(&data().join("bad/cube_binary.ply")).unwrap();
    assert_eq!(ascii.positions, binary.positions);
}

#[test]
fn utf16_box_equals_the_utf8_box() {
    let utf16 = read(&data().join("bad/box_UTF16BE.obj")).unwrap();
    let utf8 = read(&data().join("bad/box_without_lineending.obj")).unwrap();
    assert!(utf16 == utf8);
}

#[test]
fn points_and_lines_give_loose_vertices_only() {
    for (file, vertices) in
        [("bad/point_cloud.obj", 3), ("bad/testpoints.obj", 8), ("bad/testline.obj", 8), ("bad/points.ply", 4)]
    {
        let prepared = load(&data().join(file)).unwrap();
        assert!(prepared.mesh.faces.is_empty(), "{file}");
        assert_eq!(prepared.report.loose_vertices, vertices, "{file}");
    }
}

#[test]
fn stl_files() {
    // One triangle, then an empty solid.
    let prepared = load(&data().join("bad/triangle_with_empty_solid.stl")).unwrap();
    assert_eq!((prepared.mesh.vertices.len(), prepared.mesh.faces.len()), (3, 1));
    // `solid<TAB>name`: ASCII (stl_io would misread it as binary).
    let sphere = read(&data().join("bad/sphereWithHole.stl")).unwrap();
    assert_eq!(sphere.polygons.len(), 285);
}

#[test]
fn binary_and_ascii_encodings_give_the_same_mesh() {
    // Spider_binary.stl rewritten as ASCII STL: f32 values printed in shortest round-trip form.
    let bytes = std::fs::read(data().join("bad/Spider_binary.stl")).unwrap();
    let binary = read_bytes(&bytes, Format::Stl).unwrap();
    let mut ascii = String::from("solid spider\n");
    for polygon in &binary.polygons {
        ascii += "facet normal 0 0 0\nouter loop\n";
        for &i in polygon {
            let [x, y, z] = binary.positions[i].map(|c| c as f32);
            ascii += &format!("vertex {x:?} {y:?} {z:?}\n");
        }
        ascii += "endloop\nendfacet\n";
    }
    ascii += "endsolid spider\n";
    // ASCII STL is read in double precision: the same numbers once rounded to f32.
    let from_ascii = read_bytes(ascii.as_bytes(), Format::Stl).unwrap();
    assert!(from_ascii.polygons == binary.polygons);
    let as_f32 = |mesh: &RawMesh| mesh.positions.iter().map(|p| p.map(|c| c as f32)).collect::<Vec<_>>();
    assert!(as_f32(&from_ascii) == as_f32(&binary), "ASCII and binary STL positions differ");

    // bunny.off rewritten as ASCII, little- and big-endian PLY (float32 vertices).
    let bunny = read(&data().join("clean/bunny.off")).unwrap();
    let header = |format: &str| {
        format!(
            "ply\nformat {format} 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\n\
             element face {}\nproperty list uchar int vertex_indices\nend_header\n",
            bunny.positions.len(),
            bunny.polygons.len()
        )
        .into_bytes()
    };
    let mut ascii = header("ascii");
    let mut little = header("binary_little_endian");
    let mut big = header("binary_big_endian");
    for p in &bunny.positions {
        let p = p.map(|c| c as f32);
        ascii.extend(format!("{:?} {:?} {:?}\n", p[0], p[1], p[2]).bytes());
        p.iter().for_each(|c| little.extend(c.to_le_bytes()));
        p.iter().for_each(|c| big.extend(c.to_be_bytes()));
    }
    for polygon in &bunny.polygons {
        let line: Vec<String> = polygon.iter().map(|i| i.to_string()).collect();
        ascii.extend(format!("{} {}\n", polygon.len(), line.join(" ")).bytes());
        little.push(polygon.len() as u8);
        big.push(polygon.len() as u8);
        for &i in polygon {
            little.extend((i as i32).to_le_bytes());
            big.extend((i as i32).to_be_bytes());
        }
    }
    let from_ascii = read_bytes(&ascii, Format::Ply).unwrap();
    // Compared with assert! rather than assert_eq!: a failure would print thousands of vertices.
    assert!(read_bytes(&little, Format::Ply).unwrap() == from_ascii, "little-endian PLY differs from ASCII");
    assert!(read_bytes(&big, Format::Ply).unwrap() == from_ascii, "big-endian PLY differs from ASCII");
    assert!(from_ascii.polygons == bunny.polygons);
    // And the prepared meshes agree with the OFF file's up to the f32 rounding.
    let (off, ply) = (prepare(&bunny).unwrap(), prepare(&from_ascii).unwrap());
    assert!(off.mesh.faces == ply.mesh.faces);
    for (a, b) in off.mesh.vertices.iter().zip(&ply.mesh.vertices) {
        assert!(norm(sub(*a, *b)) < 1e-6);
    }
}

#[test]
fn concave_polygon_is_triangulated_over_exactly_its_area() {
    // One 66-corner polygon: a ring cut open along a bridge edge (corners 31 and 32 repeat).
    let raw = read(&data().join("bad/concave_polygon.obj")).unwrap();
    assert_eq!(raw.polygons.len(), 1);
    let polygon = &raw.polygons[0];
    let prepared = prepare(&raw).unwrap();
    let v = &prepared.mesh.vertices;
    // Newell's normal: twice the polygon's vector area.
    let mut normal = [0.0; 3];
    for (k, &i) in polygon.iter().enumerate() {
        let (p, q) = (v[prepared.vertex_map[i]], v[prepared.vertex_map[polygon[(k + 1) % polygon.len()]]]);
        normal = add(normal, cross(p, q));
    }
    let polygon_area = norm(normal) / 2.0;
    let unit = normal.map(|x| x / (2.0 * polygon_area));
    let mut total = 0.0;
    for &[a, b, c] in &prepared.mesh.faces {
        let along = dot(cross(sub(v[b], v[a]), sub(v[c], v[a])), unit) / 2.0;
        assert!(along > 0.0, "triangle {a} {b} {c} is turned against the polygon");
        total += along;
    }
    assert!((total - polygon_area).abs() < 1e-12 * polygon_area, "{total} vs {polygon_area}");
}

#[test]
fn gltf_node_transforms_are_applied() {
    let gltf = read(&data().join("gltf/two_nodes.gltf")).unwrap();
    let glb = read(&data().join("gltf/two_nodes.glb")).unwrap();
    assert!(gltf == glb);
    // Node 0: the quad moved by (2, 0, 0). Node 2 under node 1: p -> Rz90(2 p + (0, 0, 1)).
    let expected = [
        [2.0, 0.0, 0.0],
        [3.0, 0.0, 0.0],
        [3.0, 1.0, 0.0],
        [2.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 2.0, 1.0],
        [-2.0, 2.0, 1.0],
        [-2.0, 0.0, 1.0],
    ];
    assert_eq!(gltf.positions.len(), expected.len());
    for (got, want) in gltf.positions.iter().zip(expected) {
        assert!(norm(sub(*got, want)) < 1e-6, "{got:?} vs {want:?}");
    }
    assert_eq!(gltf.polygons, vec![vec![0, 1, 2], vec![0, 2, 3], vec![4, 5, 6], vec![4, 6, 7]]);
    // From bytes, the GLB reads the same; the .gltf cannot find its external buffer.
    let bytes = std::fs::read(data().join("gltf/two_nodes.glb")).unwrap();
    assert_eq!(read_bytes(&bytes, Format::Glb).unwrap(), glb);
    let text = std::fs::read(data().join("gltf/two_nodes.gltf")).unwrap();
    assert!(read_bytes(&text, Format::Gltf).unwrap_err().to_string().contains("two_nodes.bin"));
}

#[test]
fn ftetwild_medit_files_read_and_round_trip() {
    // The project's fTetWild tet meshes (tests/data/tets, see tests/data/make_tets.py).
    let folder = data().join("../tets");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&folder)
        .expect("tests/data/tets")
        .map(|e| e.expect("directory entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "mesh"))
        .collect();
    files.sort();
    assert!(!files.is_empty());
    for path in &files {
        let text = std::fs::read_to_string(path).unwrap();
        // The counts on the line after each section keyword.
        let lines: Vec<&str> = text.lines().collect();
        let count = |keyword: &str| {
            let at = lines.iter().position(|l| l.trim() == keyword).expect(keyword);
            lines[at + 1].trim().parse::<usize>().unwrap()
        };
        let mesh = read_medit(path).unwrap();
        assert_eq!(
            (mesh.vertices.len(), mesh.tets.len()),
            (count("Vertices"), count("Tetrahedra")),
            "{}",
            path.display()
        );
    }
    let mesh = read_medit(&files[0]).unwrap();
    let copy = std::env::temp_dir().join(format!("metahandles-round-trip-{}.mesh", std::process::id()));
    write_medit(&copy, &mesh).unwrap();
    let again = read_medit(&copy);
    std::fs::remove_file(&copy).unwrap();
    assert!(again.unwrap() == mesh, "write_medit then read_medit changed the mesh");
}
