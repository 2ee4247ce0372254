//! STL, ASCII and binary, by hand rather than with stl_io: stl_io takes a file for ASCII only if
//! it starts with "solid " (with a space), so `solid<TAB>name` or a bare `solid` line (both seen
//! in real files, e.g. Assimp's sphereWithHole.stl) are misread as binary and fail; it also stops
//! at the first `endsolid` and cannot read binary files whose header starts with "solid".
//!
//! Positions are each facet's three corners in file order (STL has no shared vertices: welding
//! them is `prepare`'s job).

use super::lexer::{self as text, show};
use super::RawMesh;

const HEADER: usize = 80;
const FACET: usize = 50; // normal, 3 corners (12 little-endian f32) and a 2-byte attribute

pub(crate) fn parse(bytes: &[u8]) -> Result<RawMesh, String> {
    // A binary file whose size matches its triangle count is binary whatever its header says.
    let declared = bytes
        .get(HEADER..HEADER + 4)
        .and_then(|count| <[u8; 4]>::try_from(count).ok())
        .map(|count| u32::from_le_bytes(count) as usize);
    let binary_size = declared.and_then(|n| n.checked_mul(FACET)).and_then(|n| n.checked_add(HEADER + 4));
    let unmarked = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let text_like = text::tokens(unmarked).next().is_some_and(|t| t.eq_ignore_ascii_case(b"solid"));
    match (declared, binary_size) {
        (Some(n), Some(size)) if size == bytes.len() || (!text_like && size < bytes.len()) => {
            Ok(binary(&bytes[HEADER + 4..], n))
        }
        _ if text_like => ascii(bytes),
        (Some(n), Some(_)) => Err(format!(
            "binary STL declares {n} triangles ({} bytes) but the file has {} bytes (truncated file?)",
            HEADER + 4 + n.saturating_mul(FACET),
            bytes.len()
        )),
        _ => Err("neither an ASCII STL (it does not start with 'solid') nor a binary STL (it is \
                  shorter than the 84-byte header)"
            .into()),
    }
}

/// `n` facets; the caller has checked `data` holds at least `n * FACET` bytes.
fn binary(data: &[u8], n: usize) -> RawMesh {
    let mut mesh = RawMesh::default();
    for (i, facet) in data.chunks_exact(FACET).take(n).enumerate() {
        let float = |at: usize| {
            let bytes = [facet[at], facet[at + 1], facet[at + 2], facet[at + 3]];
            f64::from(f32::from_le_bytes(bytes))
        };
        for corner in 0..3 {
            let at = 12 + 12 * corner;
            mesh.positions.push([float(at), float(at + 4), float(at + 8)]);
        }
        mesh.polygons.push(vec![3 * i, 3 * i + 1, 3 * i + 2]);
    }
    mesh
}

/// `solid`, `facet normal`, `outer loop`, `vertex x y z` (three or more), `endloop`, `endfacet`,
/// `endsolid`; several solids in one file merge. Keywords are matched case-insensitively.
fn ascii(bytes: &[u8]) -> Result<RawMesh, String> {
    let text = text::decode(bytes)?;
    let mut mesh = RawMesh::default();
    let mut corners: Option<Vec<usize>> = None; // Some while inside `outer loop`
    let mut last = 0;
    for (number, line) in text::lines(&text) {
        last = number;
        let mut tokens = text::tokens(line);
        let Some(keyword) = tokens.next() else {
            continue;
        };
        let keyword = keyword.to_ascii_lowercase();
        let at = |message: String| format!("line {number}: {message}");
        match (keyword.as_slice(), corners.as_mut()) {
            (b"vertex", Some(loop_corners)) => {
                let mut xyz = [0.0; 3];
                for value in &mut xyz {
                    let token = tokens.next().ok_or_else(|| at("a vertex needs 3 coordinates".into()))?;
                    *value = text::real(token).map_err(at)?;
                }
                loop_corners.push(mesh.positions.len());
                mesh.positions.push(xyz);
            }
            (b"outer", None) => corners = Some(Vec::with_capacity(3)),
            (b"endloop", Some(_)) => {
                let polygon = corners.take().unwrap_or_default();
                if polygon.len() < 3 {
                    return Err(at(format!("a facet needs 3 vertices, this one has {}", polygon.len())));
                }
                mesh.polygons.push(polygon);
            }
            (b"solid" | b"endsolid" | b"facet" | b"endfacet", None) => {}
            (_, Some(_)) => return Err(at(format!("expected 'vertex' or 'endloop', found '{}'", show(&keyword)))),
            (_, None) => return Err(at(format!("unexpected '{}' outside a facet's loop", show(&keyword)))),
        }
    }
    if corners.is_some() {
        return Err(format!("line {last}: the file ends inside a facet (truncated file?)"));
    }
    Ok(mesh)
}

#[cfg(test)]
mod tests {
    use super::*;

    const FACET: &str =
        "facet normal 0 0 1\n outer loop\n  vertex 0 0 0\n  vertex 1 0 0\n  vertex 0 1 0\n endloop\nendfacet\n";

    fn binary_stl(header: &[u8], triangles: &[[[f32; 3]; 3]]) -> Vec<u8> {
        let mut bytes = header.to_vec();
        bytes.resize(HEADER, b' ');
        bytes.extend((triangles.len() as u32).to_le_bytes());
        for t in triangles {
            bytes.extend([0f32; 3].iter().chain(t.iter().flatten()).flat_map(|x| x.to_le_bytes()));
            bytes.extend([0, 0]);
        }
        bytes
    }

    const TRIANGLE: [[f32; 3]; 3] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];

    fn expected(triangles: usize) -> RawMesh {
        RawMesh {
            positions: (0..triangles).flat_map(|_| TRIANGLE.map(|p| p.map(f64::from))).collect(),
            polygons: (0..triangles).map(|i| vec![3 * i, 3 * i + 1, 3 * i + 2]).collect(),
        }
    }

    #[test]
    fn ascii_variants() {
        for text in [
            format!("solid name\n{FACET}endsolid name\n"),
            format!("solid\t{FACET}endsolid"),
            format!("solid\r\n{}endsolid\r\n", FACET.replace('\n', "\r\n")),
            format!("SOLID x\n{}ENDSOLID x\n", FACET.to_uppercase()),
            format!("solid x\n{FACET}endsolid x\nsolid empty\nendsolid empty\n"),
            // No final endsolid: nothing is missing.
            format!("solid x\n{FACET}"),
        ] {
            assert_eq!(parse(text.as_bytes()).unwrap(), expected(1), "{text}");
        }
        let two = format!("solid a\n{FACET}endsolid a\nsolid b\n{FACET}endsolid b\n");
        assert_eq!(parse(two.as_bytes()).unwrap(), expected(2));
        assert_eq!(parse(b"solid empty\nendsolid empty\n").unwrap(), RawMesh::default());
    }

    #[test]
    fn binary_even_with_a_solid_header() {
        let triangles = [TRIANGLE, TRIANGLE];
        assert_eq!(parse(&binary_stl(b"exported", &triangles)).unwrap(), expected(2));
        assert_eq!(parse(&binary_stl(b"solid exported by a CAD tool", &triangles)).unwrap(), expected(2));
        assert_eq!(parse(&binary_stl(b"", &[])).unwrap(), RawMesh::default());
        // Trailing padding after the declared triangles is ignored.
        let mut padded = binary_stl(b"", &triangles);
        padded.extend([0; 7]);
        assert_eq!(parse(&padded).unwrap(), expected(2));
    }

    #[test]
    fn errors() {
        let mut truncated = binary_stl(b"", &[TRIANGLE, TRIANGLE]);
        truncated.truncate(120);
        assert_eq!(
            parse(&truncated).unwrap_err(),
            "binary STL declares 2 triangles (184 bytes) but the file has 120 bytes (truncated file?)"
        );
        assert!(parse(b"garbage").unwrap_err().starts_with("neither an ASCII STL"));
        let cut = format!("solid x\n{}", &FACET[..60]);
        assert_eq!(parse(cut.as_bytes()).unwrap_err(), "line 5: the file ends inside a facet (truncated file?)");
        let ascii: [(&[u8], &str); 5] = [
            (b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0\nendloop\n", "line 4: a vertex needs 3 coordinates"),
            (b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 zero\n", "line 4: 'zero' is not a number"),
            (
                b"solid x\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nendloop\n",
                "line 5: a facet needs 3 vertices, this one has 2",
            ),
            (b"solid x\nvertex 0 0 0\n", "line 2: unexpected 'vertex' outside a facet's loop"),
            (b"solid x\nouter loop\nendfacet\n", "line 3: expected 'vertex' or 'endloop', found 'endfacet'"),
        ];
        for (text, message) in ascii {
            assert_eq!(parse(text).unwrap_err(), message, "{}", String::from_utf8_lossy(text));
        }
    }
}
