//! PLY (ASCII, binary little and big endian) through ply-rs-bw. Elements are parsed straight
//! into small structs rather than ply-rs's default per-element hash maps, which cost a map and
//! its key strings per vertex.

use super::RawMesh;
use ply_rs_bw::parser::{ParseError, Parser, Reader};
use ply_rs_bw::ply::{ElementDef, Property, PropertyAccess, PropertyAccessResult};

pub(crate) fn parse(bytes: &[u8]) -> Result<RawMesh, String> {
    let mut reader = Reader::new(bytes);
    let header = Parser::<Skip>::new().read_header(&mut reader).map_err(one_line)?;
    let mut positions = None;
    let mut faces = None;
    // Elements are stored one after the other: each is read (or skipped) in header order,
    // up to the last one we need.
    for element in header.elements.values() {
        if positions.is_some() && faces.is_some() {
            break;
        }
        let read = |e: ParseError| format!("element '{}': {}", element.name, one_line(e));
        match element.name.as_str() {
            "vertex" if positions.is_none() => {
                for axis in ["x", "y", "z"] {
                    if !element.properties.contains_key(axis) {
                        return Err(format!("the vertex element has no '{axis}' property"));
                    }
                }
                let vertices = Parser::<Vertex>::new().read_payload_for_element(&mut reader, element, &header);
                positions = Some(vertices.map_err(read)?.into_iter().map(|v| v.0).collect::<Vec<_>>());
            }
            "face" if faces.is_none() => {
                let list = face_list(element)?;
                let read_faces = Parser::<Face>::new().read_payload_for_element(&mut reader, element, &header);
                faces = Some((read_faces.map_err(read)?, list));
            }
            _ => {
                Parser::<Skip>::new().read_payload_for_element(&mut reader, element, &header).map_err(read)?;
            }
        }
    }
    let positions = positions.ok_or("the file has no vertex element")?;
    let polygons = match faces {
        Some((faces, list)) => faces
            .into_iter()
            .enumerate()
            .map(|(i, face)| polygon(face.0, positions.len()).map_err(|e| format!("face {i} ({list}): {e}")))
            .collect::<Result<_, _>>()?,
        None => Vec::new(),
    };
    Ok(RawMesh { positions, polygons })
}

/// ply-rs's messages span several tab-indented lines, and for a bad header line end in the
/// grammar's set of expected tokens, printed in hash order: cut that to keep errors stable.
fn one_line(error: ParseError) -> String {
    let text = error.to_string().split_whitespace().collect::<Vec<_>>().join(" ");
    match text.split_once(" Error: ParseError {") {
        Some((head, _)) => head.to_string(),
        None => text,
    }
}

/// The name of the face element's index list.
fn face_list(element: &ElementDef) -> Result<&'static str, String> {
    ["vertex_indices", "vertex_index"]
        .into_iter()
        .find(|name| element.properties.contains_key(*name))
        .ok_or_else(|| "the face element has no 'vertex_indices' (or 'vertex_index') list".into())
}

fn polygon(indices: Vec<i64>, vertices: usize) -> Result<Vec<usize>, String> {
    if indices.len() < 3 {
        return Err(format!("a face needs at least 3 vertices, this one has {}", indices.len()));
    }
    indices
        .into_iter()
        .map(|index| {
            usize::try_from(index).ok().filter(|&i| i < vertices).ok_or_else(|| {
                format!("vertex index {index} is out of range (the file has {vertices} vertices, numbered from 0)")
            })
        })
        .collect()
}

/// A vertex's x, y, z, of any scalar type; other properties (normals, colors) are ignored.
struct Vertex([f64; 3]);

impl PropertyAccess for Vertex {
    fn new() -> Self {
        Vertex([0.0; 3])
    }

    fn set_property(&mut self, name: &str, property: Property) -> PropertyAccessResult {
        let axis = match name {
            "x" => 0,
            "y" => 1,
            "z" => 2,
            _ => return PropertyAccessResult::Ignored,
        };
        let value = match property {
            Property::Char(v) => f64::from(v),
            Property::UChar(v) => f64::from(v),
            Property::Short(v) => f64::from(v),
            Property::UShort(v) => f64::from(v),
            Property::Int(v) => f64::from(v),
            Property::UInt(v) => f64::from(v),
            Property::Float(v) => f64::from(v),
            Property::Double(v) => v,
            _ => return PropertyAccessResult::UnsupportedType,
        };
        self.0[axis] = value;
        PropertyAccessResult::Set
    }
}

/// A face's vertex index list, of any integer type (signed: negative indices are reported).
struct Face(Vec<i64>);

impl PropertyAccess for Face {
    fn new() -> Self {
        Face(Vec::new())
    }

    fn set_property(&mut self, name: &str, property: Property) -> PropertyAccessResult {
        if name != "vertex_indices" && name != "vertex_index" {
            return PropertyAccessResult::Ignored;
        }
        self.0 = match property {
            Property::ListChar(v) => v.into_iter().map(i64::from).collect(),
            Property::ListUChar(v) => v.into_iter().map(i64::from).collect(),
            Property::ListShort(v) => v.into_iter().map(i64::from).collect(),
            Property::ListUShort(v) => v.into_iter().map(i64::from).collect(),
            Property::ListInt(v) => v.into_iter().map(i64::from).collect(),
            Property::ListUInt(v) => v.into_iter().map(i64::from).collect(),
            _ => return PropertyAccessResult::UnsupportedType,
        };
        PropertyAccessResult::Set
    }
}

/// An element we do not need, read only to get past it.
struct Skip;

impl PropertyAccess for Skip {
    fn new() -> Self {
        Skip
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SQUARE: [[f64; 3]; 4] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];

    fn header(format: &str, vertex: &str, face: &str) -> Vec<u8> {
        format!("ply\nformat {format} 1.0\ncomment test\nelement vertex 4\n{vertex}element face 2\n{face}end_header\n")
            .into_bytes()
    }

    #[test]
    fn ascii_with_extra_properties_and_elements() {
        let text = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n\
                    property uchar red\nelement face 2\nproperty list uchar int vertex_indices\nproperty uchar flags\n\
                    element edge 1\nproperty int vertex1\nproperty int vertex2\nend_header\n\
                    0 0 0 255\n1 0 0 255\n1 1 0 255\n0 1 0 255\n4 0 1 2 3 7\n3 0 1 2 7\n0 1\n";
        let mesh = parse(text.as_bytes()).unwrap();
        assert_eq!(mesh.positions, SQUARE);
        assert_eq!(mesh.polygons, vec![vec![0, 1, 2, 3], vec![0, 1, 2]]);
    }

    #[test]
    fn binary_both_endians_any_types() {
        // Vertices as double, short and uchar coordinates; faces as ushort-counted uint lists.
        for big in [false, true] {
            let vertex = "property double x\nproperty short y\nproperty uchar z\n";
            let face = "property list ushort uint vertex_index\n";
            let format = if big { "binary_big_endian" } else { "binary_little_endian" };
            let mut bytes = header(format, vertex, face);
            let e2 = |v: u16| {
                if big {
                    v.to_be_bytes()
                } else {
                    v.to_le_bytes()
                }
            };
            let e4 = |v: u32| {
                if big {
                    v.to_be_bytes()
                } else {
                    v.to_le_bytes()
                }
            };
            for p in SQUARE {
                bytes.extend(if big { p[0].to_be_bytes() } else { p[0].to_le_bytes() });
                bytes.extend(e2(p[1] as u16));
                bytes.push(p[2] as u8);
            }
            for face in [&[0u32, 1, 2, 3][..], &[0, 1, 2]] {
                bytes.extend(e2(face.len() as u16));
                face.iter().for_each(|&i| bytes.extend(e4(i)));
            }
            let mesh = parse(&bytes).unwrap();
            assert_eq!(mesh.positions, SQUARE, "{format}");
            assert_eq!(mesh.polygons, vec![vec![0, 1, 2, 3], vec![0, 1, 2]], "{format}");
        }
    }

    #[test]
    fn point_cloud_has_no_faces() {
        let text = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n1 1 1\n";
        let mesh = parse(text.as_bytes()).unwrap();
        assert_eq!(mesh.positions.len(), 2);
        assert!(mesh.polygons.is_empty());
    }

    #[test]
    fn errors() {
        let xyz = "property float x\nproperty float y\nproperty float z\n";
        let list = "property list uchar int vertex_indices\n";
        let body = "0 0 0\n1 0 0\n1 1 0\n0 1 0\n";
        let ply = |vertex: &str, face: &str, data: &str| {
            parse(&[header("ascii", vertex, face), data.as_bytes().to_vec()].concat()).unwrap_err()
        };
        assert_eq!(
            ply(xyz, list, &format!("{body}3 0 1 4\n3 0 1 2\n")),
            "face 0 (vertex_indices): vertex index 4 is out of range (the file has 4 vertices, numbered from 0)"
        );
        assert!(ply(xyz, list, &format!("{body}3 0 -1 2\n3 0 1 2\n")).contains("vertex index -1 is out of range"));
        assert_eq!(
            ply(xyz, list, &format!("{body}2 0 1\n3 0 1 2\n")),
            "face 0 (vertex_indices): a face needs at least 3 vertices, this one has 2"
        );
        assert_eq!(ply("property float x\nproperty float y\n", list, ""), "the vertex element has no 'z' property");
        assert_eq!(
            ply(xyz, "property list uchar int corners\n", body),
            "the face element has no 'vertex_indices' (or 'vertex_index') list"
        );
        assert!(ply(xyz, "property list uchar float vertex_indices\n", &format!("{body}3 0 1 2\n3 0 1 2\n"))
            .starts_with("element 'face'"));
        let truncated = ply(xyz, list, "0 0 0\n1 0 0\n");
        assert!(truncated.starts_with("element 'vertex'"), "{truncated}");
        assert!(parse(b"not a ply file\n").is_err());
        assert_eq!(parse(b"ply\nformat ascii 1.0\nend_header\n").unwrap_err(), "the file has no vertex element");
    }
}
