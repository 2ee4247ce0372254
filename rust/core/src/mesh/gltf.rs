//! glTF 2.0, both .gltf (JSON) and .glb (binary), through the gltf crate, which parses and
//! validates the document. Buffers and accessors are read here instead of with `gltf::import`
//! and its accessor reader: import also decodes every texture (a missing or odd image would
//! stop the geometry from loading, and pulls in an image decoder), `import_buffers` unwraps
//! the percent-decoding of buffer URIs, and the reader panics or loops on malformed accessors
//! (a byte stride smaller than an element, a zero count, short sparse data).
//!
//! The default scene (or every scene, or with no scene every root node) is walked with world
//! transforms applied; each mesh instance adds its vertices in primitive order. Triangle
//! lists, strips and fans become faces; points and lines keep their vertices, loose.

use super::RawMesh;
use ::gltf::accessor::{sparse::IndexType, DataType, Dimensions};
use ::gltf::json::{self, validation::Validate as _};
use ::gltf::{buffer::Source, mesh::Mode, Accessor, Document, Node, Primitive, Semantic};
use base64::Engine as _;
use std::borrow::Cow;
use std::path::{Path, PathBuf};

/// Column-major, as glTF stores matrices.
type Matrix = [[f64; 4]; 4];

/// `base` is the folder external buffer files are relative to; None when reading from memory.
pub(crate) fn parse(bytes: &[u8], base: Option<&Path>) -> Result<RawMesh, String> {
    let (document, blob) = document(bytes)?;
    check_images(&document, base)?;
    let buffers = load_buffers(&document, blob, base)?;
    let instances = instances(&document)?;
    check_expanded_size(&instances)?;
    let mut mesh = RawMesh::default();
    for (node, world) in instances {
        let Some(node_mesh) = node.mesh() else {
            continue;
        };
        for primitive in node_mesh.primitives() {
            primitive_into(&primitive, &world, &buffers, bytes.len(), &mut mesh)
                .map_err(|e| format!("mesh {} primitive {}: {e}", node_mesh.index(), primitive.index()))?;
        }
    }
    Ok(mesh)
}

/// The validated document and the GLB binary chunk. Validation is gltf's own, except that it
/// tolerates missing or malformed POSITION min/max: the spec requires them, exporters omit
/// them, and we never read them.
fn document(bytes: &[u8]) -> Result<(Document, Option<Vec<u8>>), String> {
    let invalid = |e: &dyn std::fmt::Display| format!("not a valid glTF file: {e}");
    let (json, blob) = if bytes.starts_with(b"glTF") {
        check_glb_length(bytes)?;
        let glb = ::gltf::Glb::from_slice(bytes).map_err(|e| invalid(&e))?;
        (glb.json, glb.bin.map(Cow::into_owned))
    } else {
        (Cow::Borrowed(bytes), None)
    };
    let root: json::Root = json::deserialize::from_slice(&json).map_err(|e| invalid(&e))?;
    // gltf-json's validation indexes each POSITION accessor before checking it exists.
    let positions = json::validation::Checked::Valid(json::mesh::Semantic::Positions);
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            if primitive.attributes.get(&positions).is_some_and(|a| a.value() >= root.accessors.len()) {
                return Err(invalid(&format_args!(
                    "meshes[{m}].primitives[{p}].attributes[\"POSITION\"]: Index out of bounds"
                )));
            }
        }
    }
    let mut problems = Vec::new();
    root.validate(&root, json::Path::new, &mut |path, error| {
        let path = path();
        let bound = ["min", "max"].map(|end| format!("[\"POSITION\"].{end}"));
        if !bound.iter().any(|end| path.as_str().ends_with(end.as_str())) {
            problems.push(format!("{path}: {error}"));
        }
    });
    match problems.as_slice() {
        [] => {}
        [only] => return Err(invalid(only)),
        [first, rest @ ..] => return Err(invalid(&format_args!("{first} (and {} more problems)", rest.len()))),
    }
    Ok((Document::from_json_without_validation(root), blob))
}

/// The gltf crate subtracts the 12-byte header from the declared GLB length unchecked.
fn check_glb_length(bytes: &[u8]) -> Result<(), String> {
    let length = bytes.get(8..12).and_then(|b| <[u8; 4]>::try_from(b).ok()).map(u32::from_le_bytes);
    match length {
        Some(length) if length >= 12 => Ok(()),
        Some(length) => Err(format!("the GLB header declares {length} bytes, less than the header itself")),
        None => Err("the GLB file ends inside its 12-byte header (truncated file?)".into()),
    }
}

fn load_buffers(document: &Document, mut blob: Option<Vec<u8>>, base: Option<&Path>) -> Result<Vec<Vec<u8>>, String> {
    document
        .buffers()
        .map(|buffer| {
            let data = match buffer.source() {
                Source::Bin => blob.take().ok_or_else(|| {
                    format!("buffer {} is the GLB binary chunk, which the file lacks", buffer.index())
                })?,
                Source::Uri(uri) => read_uri(uri, base)?,
            };
            if data.len() < buffer.length() {
                return Err(format!(
                    "buffer {} has {} bytes, fewer than its declared {} (truncated file?)",
                    buffer.index(),
                    data.len(),
                    buffer.length()
                ));
            }
            Ok(data)
        })
        .collect()
}

fn read_uri(uri: &str, base: Option<&Path>) -> Result<Vec<u8>, String> {
    if let Some(data) = uri.strip_prefix("data:") {
        let (_, payload) = data.split_once(";base64,").ok_or("only base64 data URIs are supported")?;
        return base64::engine::general_purpose::STANDARD
            .decode(payload)
            .map_err(|e| format!("buffer data URI is not valid base64: {e}"));
    }
    let relative = relative_path("buffer", uri)?;
    let base = base.ok_or_else(|| {
        format!(
            "the buffer is the external file '{}', which cannot be found from bytes in memory: read the .gltf from its path",
            shown(uri)
        )
    })?;
    let path = base.join(relative);
    let inside = confined("buffer", uri, base, &path)
        .map_err(|e| e.unwrap_or_else(|io| format!("cannot read buffer file {}: {io}", path.display())))?;
    crate::files::read(&inside).map_err(|e| format!("buffer file: {e}"))
}

/// Images are never read (only geometry is), but they follow the buffers' rule: a file in the
/// asset's folder (it may be missing) or a data URI.
fn check_images(document: &Document, base: Option<&Path>) -> Result<(), String> {
    for image in document.images() {
        let ::gltf::image::Source::Uri { uri, .. } = image.source() else {
            continue;
        };
        if uri.starts_with("data:") {
            continue;
        }
        let relative = relative_path("image", uri)?;
        if let Some(base) = base {
            match confined("image", uri, base, &base.join(relative)) {
                Ok(_) | Err(Err(_)) => {}
                Err(Ok(outside)) => return Err(outside),
            }
        }
    }
    Ok(())
}

/// The file a relative URI names, percent-decoded; an absolute path, a URI with a scheme
/// (`file:`, `https:`) or a drive letter is refused.
fn relative_path(what: &str, uri: &str) -> Result<String, String> {
    let rule = "a glTF file may only use files in its own folder (relative URIs) or data URIs";
    if uri.contains(':') {
        return Err(format!("{what} URI '{}' is neither a relative file nor a data URI: {rule}", shown(uri)));
    }
    let decoded =
        percent_decode(uri).ok_or_else(|| format!("{what} URI '{}' is not UTF-8 once decoded", shown(uri)))?;
    if decoded.starts_with('/') || decoded.starts_with('\\') || decoded.contains('\0') {
        return Err(format!("{what} URI '{}' is an absolute path: {rule}", shown(uri)));
    }
    Ok(decoded)
}

/// `path` after resolving `..` and symbolic links, when it lies inside `base` (resolved too).
/// Err(Ok(message)) when it lies outside; Err(Err(io)) when it cannot be resolved (missing).
fn confined(what: &str, uri: &str, base: &Path, path: &Path) -> Result<PathBuf, Result<String, std::io::Error>> {
    let base = if base.as_os_str().is_empty() { Path::new(".") } else { base };
    let folder = base.canonicalize().map_err(Err)?;
    let resolved = path.canonicalize().map_err(Err)?;
    if resolved.starts_with(&folder) {
        Ok(resolved)
    } else {
        Err(Ok(format!(
            "{what} URI '{}' resolves to {}, outside the glTF file's folder {}: a glTF file may only use files in its own folder",
            shown(uri),
            resolved.display(),
            folder.display()
        )))
    }
}

/// A URI for messages, cut short.
fn shown(uri: &str) -> String {
    uri.chars().take(60).collect()
}

/// URIs are percent-encoded (`my%20model.bin`).
fn percent_decode(uri: &str) -> Option<String> {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while let Some(&byte) = bytes.get(i) {
        let hex = bytes
            .get(i + 1..i + 3)
            .filter(|h| h.iter().all(u8::is_ascii_hexdigit))
            .and_then(|h| std::str::from_utf8(h).ok())
            .and_then(|h| u8::from_str_radix(h, 16).ok());
        match (byte, hex) {
            (b'%', Some(value)) => {
                out.push(value);
                i += 3;
            }
            _ => {
                out.push(byte);
                i += 1;
            }
        }
    }
    String::from_utf8(out).ok()
}

/// Every node reached from the roots, with its world transform, parents before children.
fn instances(document: &Document) -> Result<Vec<(Node<'_>, Matrix)>, String> {
    // glTF nodes have at most one parent: checking it keeps shared subtrees from multiplying
    // and, with the depth bound below, cycles from looping.
    let mut parents = vec![0usize; document.nodes().len()];
    for child in document.nodes().flat_map(|node| node.children()) {
        if let Some(count) = parents.get_mut(child.index()) {
            *count += 1;
            if *count > 1 {
                return Err(format!("node {} is the child of several nodes", child.index()));
            }
        }
    }
    let roots: Vec<Node> = match document.default_scene() {
        Some(scene) => scene.nodes().collect(),
        None if document.scenes().len() > 0 => document.scenes().flat_map(|s| s.nodes()).collect(),
        None => document.nodes().filter(|n| parents.get(n.index()) == Some(&0)).collect(),
    };
    let mut stack: Vec<(Node, Matrix, usize)> = roots.into_iter().rev().map(|n| (n, IDENTITY, 0)).collect();
    let mut out = Vec::new();
    while let Some((node, parent, depth)) = stack.pop() {
        if depth > parents.len() {
            return Err(format!("the node hierarchy has a cycle through node {}", node.index()));
        }
        let world = multiply(&parent, &node.transform().matrix().map(|column| column.map(f64::from)));
        let children: Vec<Node> = node.children().collect();
        stack.extend(children.into_iter().rev().map(|child| (child, world, depth + 1)));
        out.push((node, world));
    }
    Ok(out)
}

/// Vertices a scene may expand to, every instance counted (real scenes have well under 10^7).
const MAX_EXPANDED_VERTICES: u64 = 100_000_000;

/// Bytes per expanded vertex and per polygon corner while reading: a position (24 bytes), an
/// index read (8) and a polygon's share of its allocation (about 24 per corner).
const BYTES_PER_VERTEX: u64 = 24;
const BYTES_PER_CORNER: u64 = 32;

/// The scene's size once every instance is expanded, bounded before anything is expanded: each
/// accessor is bounded by the file, but 20000 nodes instancing one accessor of 10^6 vertices
/// would need hundreds of GB.
fn check_expanded_size(instances: &[(Node<'_>, Matrix)]) -> Result<(), String> {
    let (mut vertices, mut corners, mut meshes) = (0u64, 0u64, 0usize);
    for mesh in instances.iter().filter_map(|(node, _)| node.mesh()) {
        meshes += 1;
        for primitive in mesh.primitives() {
            let count = primitive.get(&Semantic::Positions).map_or(0, |a| a.count() as u64);
            vertices = vertices.saturating_add(count);
            corners = corners.saturating_add(primitive.indices().map_or(count, |a| a.count() as u64));
        }
    }
    if vertices > MAX_EXPANDED_VERTICES {
        return Err(format!(
            "its {meshes} mesh instances expand to {vertices} vertices, more than {MAX_EXPANDED_VERTICES}: \
             not a mesh metahandles can work on"
        ));
    }
    let needed = vertices * BYTES_PER_VERTEX + corners.saturating_mul(BYTES_PER_CORNER);
    crate::limits::check_free_memory(
        &format!("its {meshes} mesh instances ({vertices} vertices)"),
        needed,
        "the scene is too large to read here",
    )
    .map_err(|e| e.to_string())
}

const IDENTITY: Matrix = [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]];

fn multiply(a: &Matrix, b: &Matrix) -> Matrix {
    std::array::from_fn(|column| std::array::from_fn(|row| (0..4).map(|k| a[k][row] * b[column][k]).sum()))
}

fn transform(m: &Matrix, p: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|row| m[0][row] * p[0] + m[1][row] * p[1] + m[2][row] * p[2] + m[3][row])
}

fn primitive_into(
    primitive: &Primitive,
    world: &Matrix,
    buffers: &[Vec<u8>],
    file_size: usize,
    mesh: &mut RawMesh,
) -> Result<(), String> {
    let positions = primitive.get(&Semantic::Positions).ok_or("it has no POSITION attribute")?;
    if (positions.data_type(), positions.dimensions()) != (DataType::F32, Dimensions::Vec3) {
        return Err("POSITION must be float VEC3 (quantized positions are not supported)".into());
    }
    let first = mesh.positions.len();
    for bytes in elements::<12>(&positions, buffers, file_size)? {
        let float = |at: usize| f64::from(f32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]]));
        mesh.positions.push(transform(world, [float(0), float(4), float(8)]));
    }
    let count = mesh.positions.len() - first;
    let indices = match primitive.indices() {
        Some(accessor) => indices(&accessor, buffers, file_size, count)?,
        None => (0..count).collect(),
    };
    let corners = |a: usize, b: usize, c: usize| vec![first + a, first + b, first + c];
    match primitive.mode() {
        Mode::Triangles => {
            mesh.polygons.extend(indices.chunks_exact(3).map(|t| corners(t[0], t[1], t[2])));
        }
        // Every other strip triangle is flipped so all keep the strip's winding.
        Mode::TriangleStrip => mesh.polygons.extend(indices.windows(3).enumerate().map(|(i, t)| {
            if i % 2 == 0 {
                corners(t[0], t[1], t[2])
            } else {
                corners(t[0], t[2], t[1])
            }
        })),
        Mode::TriangleFan => {
            if let Some((&hub, rim)) = indices.split_first() {
                mesh.polygons.extend(rim.windows(2).map(|e| corners(e[0], e[1], hub)));
            }
        }
        Mode::Points | Mode::Lines | Mode::LineLoop | Mode::LineStrip => {}
    }
    Ok(())
}

fn indices(accessor: &Accessor, buffers: &[Vec<u8>], file_size: usize, vertices: usize) -> Result<Vec<usize>, String> {
    if accessor.dimensions() != Dimensions::Scalar {
        return Err(format!("index accessor {} is not SCALAR", accessor.index()));
    }
    let indices: Vec<usize> = match accessor.data_type() {
        DataType::U8 => elements::<1>(accessor, buffers, file_size)?.into_iter().map(|[a]| usize::from(a)).collect(),
        DataType::U16 => elements::<2>(accessor, buffers, file_size)?
            .into_iter()
            .map(|b| usize::from(u16::from_le_bytes(b)))
            .collect(),
        DataType::U32 => {
            elements::<4>(accessor, buffers, file_size)?.into_iter().map(|b| u32::from_le_bytes(b) as usize).collect()
        }
        _ => return Err(format!("index accessor {} is not of an unsigned integer type", accessor.index())),
    };
    match indices.iter().find(|&&i| i >= vertices) {
        Some(bad) => Err(format!("vertex index {bad} is out of range (the primitive has {vertices} vertices)")),
        None => Ok(indices),
    }
}

/// The accessor's elements of `N` bytes each, bounds-checked, sparse substitutions applied.
fn elements<const N: usize>(
    accessor: &Accessor,
    buffers: &[Vec<u8>],
    file_size: usize,
) -> Result<Vec<[u8; N]>, String> {
    let name = accessor.index();
    let count = accessor.count();
    let mut out = match accessor.view() {
        Some(view) => {
            let stride = view.stride().unwrap_or(N);
            if stride < N {
                return Err(format!("accessor {name}: byte stride {stride} is smaller than its {N}-byte elements"));
            }
            strided::<N>(view_bytes(&view, buffers)?, accessor.offset(), stride, count)
                .ok_or_else(|| format!("accessor {name}: its {count} elements overrun buffer view {}", view.index()))?
        }
        // No buffer view means all zeros: bound the count, which nothing else does.
        None if count <= file_size => vec![[0; N]; count],
        None => return Err(format!("accessor {name}: {count} elements without data is more than the file could hold")),
    };
    if let Some(sparse) = accessor.sparse() {
        let n = sparse.count();
        let at = sparse.indices();
        let at_bytes = view_bytes(&at.view(), buffers)?;
        let positions: Option<Vec<usize>> = match at.index_type() {
            IndexType::U8 => {
                strided::<1>(at_bytes, at.offset(), 1, n).map(|v| v.into_iter().map(|[a]| usize::from(a)).collect())
            }
            IndexType::U16 => strided::<2>(at_bytes, at.offset(), 2, n)
                .map(|v| v.into_iter().map(|b| usize::from(u16::from_le_bytes(b))).collect()),
            IndexType::U32 => strided::<4>(at_bytes, at.offset(), 4, n)
                .map(|v| v.into_iter().map(|b| u32::from_le_bytes(b) as usize).collect()),
        };
        let values = sparse.values();
        let values = strided::<N>(view_bytes(&values.view(), buffers)?, values.offset(), N, n);
        let (Some(positions), Some(values)) = (positions, values) else {
            return Err(format!("accessor {name}: its {n} sparse elements overrun their buffer views"));
        };
        for (at, value) in positions.into_iter().zip(values) {
            *out.get_mut(at)
                .ok_or_else(|| format!("accessor {name}: sparse index {at} is past its {count} elements"))? = value;
        }
    }
    Ok(out)
}

fn view_bytes<'a>(view: &::gltf::buffer::View, buffers: &'a [Vec<u8>]) -> Result<&'a [u8], String> {
    let buffer = buffers.get(view.buffer().index()).map(Vec::as_slice).unwrap_or_default();
    view.offset()
        .checked_add(view.length())
        .and_then(|end| buffer.get(view.offset()..end))
        .ok_or_else(|| format!("buffer view {} overruns buffer {}", view.index(), view.buffer().index()))
}

/// `count` elements of `N` bytes, `stride` bytes apart from `offset`; None if they overrun.
fn strided<const N: usize>(bytes: &[u8], offset: usize, stride: usize, count: usize) -> Option<Vec<[u8; N]>> {
    (0..count)
        .map(|i| {
            let start = i.checked_mul(stride)?.checked_add(offset)?;
            bytes.get(start..start.checked_add(N)?)?.try_into().ok()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const TRIANGLE: [[f32; 3]; 3] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];

    fn floats(points: &[[f32; 3]]) -> Vec<u8> {
        points.iter().flatten().flat_map(|x| x.to_le_bytes()).collect()
    }

    /// A glTF with one base64 buffer; `rest` holds the JSON members after "buffers".
    fn gltf(buffer: &[u8], rest: &str) -> Vec<u8> {
        let data = base64::engine::general_purpose::STANDARD.encode(buffer);
        format!(
            r#"{{"asset":{{"version":"2.0"}},"buffers":[{{"byteLength":{},"uri":"data:application/octet-stream;base64,{data}"}}],{rest}}}"#,
            buffer.len()
        )
        .into_bytes()
    }

    /// One mesh of one primitive over positions (accessor 0) and optional indices (accessor 1).
    fn single(points: &[[f32; 3]], indices: Option<&[u16]>, mode: u32) -> Vec<u8> {
        let mut buffer = floats(points);
        let position_bytes = buffer.len();
        let mut views = format!(r#"{{"buffer":0,"byteLength":{position_bytes}}}"#);
        let mut accessors =
            format!(r#"{{"bufferView":0,"componentType":5126,"count":{},"type":"VEC3"}}"#, points.len());
        let mut index_member = String::new();
        if let Some(indices) = indices {
            buffer.extend(indices.iter().flat_map(|i| i.to_le_bytes()));
            views += &format!(r#",{{"buffer":0,"byteOffset":{position_bytes},"byteLength":{}}}"#, 2 * indices.len());
            accessors +=
                &format!(r#",{{"bufferView":1,"componentType":5123,"count":{},"type":"SCALAR"}}"#, indices.len());
            index_member = r#","indices":1"#.into();
        }
        gltf(
            &buffer,
            &format!(
                r#""bufferViews":[{views}],"accessors":[{accessors}],"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}{index_member},"mode":{mode}}}]}}],"nodes":[{{"mesh":0}}],"scenes":[{{"nodes":[0]}}],"scene":0"#
            ),
        )
    }

    fn read(bytes: &[u8]) -> RawMesh {
        parse(bytes, None).unwrap()
    }

    #[test]
    fn triangles_with_and_without_indices() {
        let quad = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
        let indexed = read(&single(&quad, Some(&[0, 1, 2, 0, 2, 3]), 4));
        assert_eq!(indexed.positions.len(), 4);
        assert_eq!(indexed.polygons, vec![vec![0, 1, 2], vec![0, 2, 3]]);
        let plain = read(&single(&TRIANGLE, None, 4));
        assert_eq!(plain.positions, TRIANGLE.map(|p| p.map(f64::from)));
        assert_eq!(plain.polygons, vec![vec![0, 1, 2]]);
    }

    #[test]
    fn strips_fans_points_and_lines() {
        let points = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 2.0, 0.0]];
        // Strip: every other triangle flipped so all keep the first one's winding.
        assert_eq!(read(&single(&points, None, 5)).polygons, vec![vec![0, 1, 2], vec![1, 3, 2], vec![2, 3, 4]]);
        // Fan: (v_i+1, v_i+2, v_0).
        assert_eq!(read(&single(&points, None, 6)).polygons, vec![vec![1, 2, 0], vec![2, 3, 0], vec![3, 4, 0]]);
        for mode in [0, 1, 2, 3] {
            let mesh = read(&single(&points, None, mode));
            assert_eq!(mesh.positions.len(), 5, "mode {mode}");
            assert!(mesh.polygons.is_empty(), "mode {mode}");
        }
    }

    #[test]
    fn node_transforms_apply_down_the_hierarchy() {
        let buffer = floats(&TRIANGLE);
        let document = gltf(
            &buffer,
            r#""bufferViews":[{"buffer":0,"byteLength":36}],
               "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3"}],
               "meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],
               "nodes":[{"mesh":0,"translation":[10,0,0]},
                        {"scale":[2,2,2],"children":[2]},
                        {"mesh":0,"translation":[0,5,0]}],
               "scenes":[{"nodes":[0,1]}],"scene":0"#,
        );
        let mesh = read(&document);
        assert_eq!(
            mesh.positions,
            vec![
                [10.0, 0.0, 0.0],
                [11.0, 0.0, 0.0],
                [10.0, 1.0, 0.0],
                [0.0, 10.0, 0.0],
                [2.0, 10.0, 0.0],
                [0.0, 12.0, 0.0]
            ]
        );
        assert_eq!(mesh.polygons, vec![vec![0, 1, 2], vec![3, 4, 5]]);
    }

    #[test]
    fn without_a_default_scene() {
        let buffer = floats(&TRIANGLE);
        let parts = r#""bufferViews":[{"buffer":0,"byteLength":36}],
               "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3"}],
               "meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],
               "nodes":[{"mesh":0},{"mesh":0,"children":[0]}]"#;
        // No scene at all: the root nodes (node 1, whose child is node 0).
        assert_eq!(read(&gltf(&buffer, parts)).positions.len(), 6);
        // Scenes but no default one: all of them.
        let scenes = format!(r#"{parts},"scenes":[{{"nodes":[0]}},{{"nodes":[1]}}]"#);
        assert_eq!(read(&gltf(&buffer, &scenes)).positions.len(), 9);
    }

    #[test]
    fn interleaved_u8_indices_and_sparse_positions() {
        // Positions interleaved with 4 padding bytes (stride 16); u8 indices; a sparse accessor
        // moving vertex 2 to (0, 3, 0).
        let mut buffer = Vec::new();
        for p in TRIANGLE {
            buffer.extend(floats(&[p]));
            buffer.extend([0xAA; 4]);
        }
        buffer.extend([2u8, 1, 0, 0]); // indices, padded to 4
        buffer.extend([2u8, 0, 0, 0]); // sparse index
        buffer.extend(floats(&[[0.0, 3.0, 0.0]]));
        let document = gltf(
            &buffer,
            r#""bufferViews":[{"buffer":0,"byteLength":48,"byteStride":16},{"buffer":0,"byteOffset":48,"byteLength":3},
                              {"buffer":0,"byteOffset":52,"byteLength":1},{"buffer":0,"byteOffset":56,"byteLength":12}],
               "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3",
                             "sparse":{"count":1,"indices":{"bufferView":2,"componentType":5121},"values":{"bufferView":3}}},
                            {"bufferView":1,"componentType":5121,"count":3,"type":"SCALAR"}],
               "meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":1}]}],
               "nodes":[{"mesh":0}],"scenes":[{"nodes":[0]}]"#,
        );
        let mesh = read(&document);
        assert_eq!(mesh.positions, vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 3.0, 0.0]]);
        assert_eq!(mesh.polygons, vec![vec![2, 1, 0]]);
    }

    #[test]
    fn glb_with_binary_chunk() {
        let json = br#"{"asset":{"version":"2.0"},"buffers":[{"byteLength":36}],"bufferViews":[{"buffer":0,"byteLength":36}],
            "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3"}],
            "meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],"nodes":[{"mesh":0}],"scenes":[{"nodes":[0]}],"scene":0}"#;
        let mut json = json.to_vec();
        while !json.len().is_multiple_of(4) {
            json.push(b' ');
        }
        let bin = floats(&TRIANGLE);
        let mut glb = b"glTF".to_vec();
        glb.extend(2u32.to_le_bytes());
        glb.extend(((12 + 8 + json.len() + 8 + bin.len()) as u32).to_le_bytes());
        glb.extend((json.len() as u32).to_le_bytes());
        glb.extend(b"JSON");
        glb.extend(&json);
        glb.extend((bin.len() as u32).to_le_bytes());
        glb.extend(b"BIN\0");
        glb.extend(&bin);
        assert_eq!(read(&glb).polygons, vec![vec![0, 1, 2]]);
        // A GLB header declaring fewer bytes than itself (the gltf crate would underflow).
        let mut short = glb.clone();
        short[8..12].copy_from_slice(&4u32.to_le_bytes());
        assert_eq!(parse(&short, None).unwrap_err(), "the GLB header declares 4 bytes, less than the header itself");
        assert!(parse(&glb[..8], None).unwrap_err().contains("truncated"));
        assert!(parse(&glb[..40], None).unwrap_err().starts_with("not a valid glTF file"));
    }

    #[test]
    fn errors() {
        let error = |bytes: &[u8]| parse(bytes, None).unwrap_err();
        assert!(error(b"{").starts_with("not a valid glTF file"));
        assert_eq!(
            error(&single(&TRIANGLE, Some(&[0, 1, 3]), 4)),
            "mesh 0 primitive 0: vertex index 3 is out of range (the primitive has 3 vertices)"
        );
        let buffer = floats(&TRIANGLE);
        let with = |views: &str, accessors: &str, nodes: &str| {
            error(&gltf(
                &buffer,
                &format!(
                    r#""bufferViews":[{views}],"accessors":[{accessors}],"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}],"nodes":[{nodes}],"scenes":[{{"nodes":[0]}}]"#
                ),
            ))
        };
        let view = r#"{"buffer":0,"byteLength":36}"#;
        let positions = r#"{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3"}"#;
        assert_eq!(
            with(view, r#"{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3"}"#, r#"{"mesh":0}"#),
            "mesh 0 primitive 0: accessor 0: its 4 elements overrun buffer view 0"
        );
        assert_eq!(
            with(r#"{"buffer":0,"byteLength":36,"byteStride":4}"#, positions, r#"{"mesh":0}"#),
            "mesh 0 primitive 0: accessor 0: byte stride 4 is smaller than its 12-byte elements"
        );
        assert_eq!(
            with(r#"{"buffer":0,"byteOffset":8,"byteLength":36}"#, positions, r#"{"mesh":0}"#),
            "mesh 0 primitive 0: buffer view 0 overruns buffer 0"
        );
        assert_eq!(
            with(view, r#"{"bufferView":0,"componentType":5121,"count":3,"type":"VEC3"}"#, r#"{"mesh":0}"#),
            "mesh 0 primitive 0: POSITION must be float VEC3 (quantized positions are not supported)"
        );
        assert_eq!(
            with(
                view,
                r#"{"componentType":5126,"count":50000000,"type":"VEC3","sparse":{"count":1,
                    "indices":{"bufferView":0,"componentType":5121},"values":{"bufferView":0}}}"#,
                r#"{"mesh":0}"#
            ),
            "mesh 0 primitive 0: accessor 0: 50000000 elements without data is more than the file could hold"
        );
        assert_eq!(
            with(view, positions, r#"{"mesh":0,"children":[1]},{"children":[0]}"#),
            "the node hierarchy has a cycle through node 1"
        );
        assert_eq!(
            with(view, positions, r#"{"mesh":0,"children":[2]},{"children":[2]},{"mesh":0}"#),
            "node 2 is the child of several nodes"
        );
        let external = br#"{"asset":{"version":"2.0"},"buffers":[{"byteLength":36,"uri":"my%20mesh.bin"}]}"#;
        assert!(error(external).contains("cannot be found from bytes in memory"));
        let missing = parse(external, Some(Path::new("/nonexistent"))).unwrap_err();
        assert!(missing.starts_with("cannot read buffer file /nonexistent/my mesh.bin"), "{missing}");
        let bad_base64 = br#"{"asset":{"version":"2.0"},"buffers":[{"byteLength":3,"uri":"data:application/octet-stream;base64,@@@@"}]}"#;
        assert!(error(bad_base64).starts_with("buffer data URI is not valid base64"));
        let short = br#"{"asset":{"version":"2.0"},"buffers":[{"byteLength":30,"uri":"data:application/octet-stream;base64,AAAA"}]}"#;
        assert_eq!(error(short), "buffer 0 has 3 bytes, fewer than its declared 30 (truncated file?)");
        let web = br#"{"asset":{"version":"2.0"},"buffers":[{"byteLength":3,"uri":"https://example.com/a.bin"}]}"#;
        assert!(error(web).contains("neither a relative file nor a data URI"));
    }

    #[test]
    fn instances_are_bounded_before_they_are_expanded() {
        // 20000 nodes instancing one accessor of 300000 vertices (zeros but for one sparse
        // element): 6e9 vertices, 144 GB, in a file of 300 kB. It aborted.
        let buffer = floats(&TRIANGLE);
        let nodes = vec![r#"{"mesh":0}"#; 20_000].join(",");
        let scene = (0..20_000).map(|i| i.to_string()).collect::<Vec<_>>().join(",");
        let bytes = gltf(
            &buffer,
            &format!(
                r#""bufferViews":[{{"buffer":0,"byteLength":36}}],"accessors":[{{"componentType":5126,"count":300000,"type":"VEC3","sparse":{{"count":1,"indices":{{"bufferView":0,"componentType":5121}},"values":{{"bufferView":0}}}}}}],"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"mode":0}}]}}],"nodes":[{nodes}],"scenes":[{{"nodes":[{scene}]}}]"#
            ),
        );
        assert!(bytes.len() > 300_000);
        assert_eq!(
            parse(&bytes, None).unwrap_err(),
            "its 20000 mesh instances expand to 6000000000 vertices, more than 100000000: not a mesh metahandles can work on"
        );
    }

    /// A folder holding `inside.bin` (a triangle), with `outside.bin` beside it.
    fn asset_folder(name: &str) -> PathBuf {
        let root = std::env::temp_dir().join(format!("metahandles-gltf-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        std::fs::create_dir_all(root.join("asset")).unwrap();
        std::fs::write(root.join("asset/inside.bin"), floats(&TRIANGLE)).unwrap();
        std::fs::write(root.join("outside.bin"), floats(&TRIANGLE)).unwrap();
        root
    }

    fn with_buffer_uri(uri: &str) -> Vec<u8> {
        format!(
            r#"{{"asset":{{"version":"2.0"}},"buffers":[{{"byteLength":36,"uri":"{uri}"}}],
               "bufferViews":[{{"buffer":0,"byteLength":36}}],
               "accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3"}}],
               "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}],"nodes":[{{"mesh":0}}]}}"#
        )
        .into_bytes()
    }

    #[test]
    fn buffer_files_stay_in_the_assets_folder() {
        let root = asset_folder("buffers");
        let base = root.join("asset");
        assert_eq!(parse(&with_buffer_uri("inside.bin"), Some(&base)).unwrap().positions.len(), 3);
        assert_eq!(parse(&with_buffer_uri("./inside.bin"), Some(&base)).unwrap().positions.len(), 3);
        let outside = parse(&with_buffer_uri("../outside.bin"), Some(&base)).unwrap_err();
        assert!(outside.starts_with("buffer URI '../outside.bin' resolves to"), "{outside}");
        assert!(outside.contains("outside the glTF file's folder"), "{outside}");
        let encoded = parse(&with_buffer_uri("%2E%2E/outside.bin"), Some(&base)).unwrap_err();
        assert!(encoded.contains("outside the glTF file's folder"), "{encoded}");
        let absolute = root.join("outside.bin").display().to_string();
        let error = parse(&with_buffer_uri(&absolute), Some(&base)).unwrap_err();
        assert!(error.contains("is an absolute path"), "{error}");
        assert!(parse(&with_buffer_uri("/dev/zero"), Some(&base)).unwrap_err().contains("is an absolute path"));
        assert!(parse(&with_buffer_uri("file:///etc/passwd"), Some(&base)).unwrap_err().contains("neither a relative"));
        // Symbolic links inside the folder that lead out of it, to a file or to a device.
        std::os::unix::fs::symlink(root.join("outside.bin"), base.join("link.bin")).unwrap();
        std::os::unix::fs::symlink("/dev/zero", base.join("zero.bin")).unwrap();
        for link in ["link.bin", "zero.bin"] {
            let error = parse(&with_buffer_uri(link), Some(&base)).unwrap_err();
            assert!(error.contains("outside the glTF file's folder"), "{error}");
        }
        // A link that stays inside is fine.
        std::os::unix::fs::symlink(base.join("inside.bin"), base.join("alias.bin")).unwrap();
        assert_eq!(parse(&with_buffer_uri("alias.bin"), Some(&base)).unwrap().positions.len(), 3);
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn image_uris_follow_the_same_rule() {
        let root = asset_folder("images");
        let base = root.join("asset");
        let with_image = |uri: &str| {
            let mut json = String::from_utf8(with_buffer_uri("inside.bin")).unwrap();
            json.pop();
            json + &format!(r#","images":[{{"uri":"{uri}"}}]}}"#)
        };
        // Images are not read: a missing one is fine, one outside the folder is not.
        assert!(parse(with_image("missing.png").as_bytes(), Some(&base)).is_ok());
        assert!(parse(with_image("data:image/png;base64,AAAA").as_bytes(), Some(&base)).is_ok());
        let error = parse(with_image("../outside.bin").as_bytes(), Some(&base)).unwrap_err();
        assert!(error.starts_with("image URI '../outside.bin' resolves to"), "{error}");
        assert!(parse(with_image("/etc/passwd").as_bytes(), Some(&base)).unwrap_err().contains("absolute path"));
        assert!(parse(with_image("https://example.com/a.png").as_bytes(), Some(&base)).is_err());
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn position_accessor_out_of_range() {
        // Regression (fuzz_gltf): gltf-json's validation panicked indexing the missing accessor.
        let json = br#"{"asset":{"version":"2.0"},"meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}]}"#;
        assert_eq!(
            parse(json, None).unwrap_err(),
            r#"not a valid glTF file: meshes[0].primitives[0].attributes["POSITION"]: Index out of bounds"#
        );
    }

    #[test]
    fn percent_decoding() {
        assert_eq!(percent_decode("a%20b%2Fc").as_deref(), Some("a b/c"));
        assert_eq!(percent_decode("100%").as_deref(), Some("100%"));
        assert_eq!(percent_decode("%+F").as_deref(), Some("%+F"));
        // Regression: gltf's own import unwraps this (invalid UTF-8 once decoded).
        assert_eq!(percent_decode("%FF"), None);
    }
}
