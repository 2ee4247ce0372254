//! Geomview OFF, by hand (no crate handles its variants well). Line based: one vertex or face a
//! line, `#` comments. The header keyword `[ST][C][N]OFF` (or none) may carry the counts on its
//! own line; per-vertex colors, normals and texture coordinates and per-face colors are ignored.

use super::lexer::{self as text, plural, show};
use super::RawMesh;

pub(crate) fn parse(bytes: &[u8]) -> Result<RawMesh, String> {
    let text = text::decode(bytes)?;
    let mut lines = text::lines(&text)
        .map(|(number, line)| (number, text::tokens(text::strip_comment(line)).collect::<Vec<_>>()))
        .filter(|(_, tokens)| !tokens.is_empty());

    let (number, mut header) = lines.next().ok_or("the file is empty")?;
    // The keyword is optional: a first token that is a count starts a headerless file.
    if let Some(keyword) = header.first().filter(|k| text::count(k, "").is_err()) {
        check_keyword(keyword).map_err(|e| format!("line {number}: {e}"))?;
        header.remove(0);
        if header.first().is_some_and(|t| t.eq_ignore_ascii_case(b"BINARY")) {
            return Err(format!("line {number}: binary OFF files are not supported"));
        }
    }
    let (number, counts) = if header.is_empty() {
        lines.next().ok_or("the file ends before the vertex and face counts")?
    } else {
        (number, header)
    };
    let (vertices, faces) = match counts.as_slice() {
        [v, f] | [v, f, _] => text::count(v, "vertex count").and_then(|v| Ok((v, text::count(f, "face count")?))),
        _ => Err("expected 'vertices faces [edges]' counts".into()),
    }
    .map_err(|e| format!("line {number}: {e}"))?;

    // Never trust the counts for allocation: each vertex or face takes at least 6 bytes.
    let most = bytes.len() / 6;
    let mut mesh =
        RawMesh { positions: Vec::with_capacity(vertices.min(most)), polygons: Vec::with_capacity(faces.min(most)) };
    for i in 0..vertices {
        let (number, tokens) = lines.next().ok_or_else(|| truncated(i, vertices, "vertex", "vertices"))?;
        let position = match tokens.as_slice() {
            [x, y, z, ..] => [text::real(x), text::real(y), text::real(z)],
            _ => return Err(format!("line {number}: a vertex needs 3 coordinates")),
        };
        let mut xyz = [0.0; 3];
        for (value, parsed) in xyz.iter_mut().zip(position) {
            *value = parsed.map_err(|e| format!("line {number}: {e}"))?;
        }
        mesh.positions.push(xyz);
    }
    for i in 0..faces {
        let (number, tokens) = lines.next().ok_or_else(|| truncated(i, faces, "face", "faces"))?;
        let face = face(&tokens, vertices).map_err(|e| format!("line {number}: {e}"))?;
        mesh.polygons.push(face);
    }
    Ok(mesh)
}

fn check_keyword(keyword: &[u8]) -> Result<(), String> {
    let prefix = keyword
        .strip_suffix(b"OFF")
        .ok_or_else(|| format!("'{}' is not an OFF header (expected OFF, COFF, NOFF, STOFF, ...)", show(keyword)))?;
    let prefix = prefix.strip_prefix(b"ST").unwrap_or(prefix);
    let prefix = prefix.strip_prefix(b"C").unwrap_or(prefix);
    let prefix = prefix.strip_prefix(b"N").unwrap_or(prefix);
    if prefix.is_empty() {
        Ok(())
    } else {
        Err(format!("'{}' OFF files (4D or n-dimensional) are not supported", show(keyword)))
    }
}

/// `n i_1 ... i_n [color]`: a polygon of `n` 0-based vertex indices.
fn face(tokens: &[&[u8]], vertices: usize) -> Result<Vec<usize>, String> {
    let (size, rest) = tokens.split_first().ok_or("empty face")?;
    let size = text::count(size, "face size")?;
    if size < 3 {
        return Err(format!("a face needs at least 3 vertices, this one has {size}"));
    }
    let indices = rest.get(..size).ok_or_else(|| format!("the face lists {} of its {size} vertices", rest.len()))?;
    indices
        .iter()
        .map(|token| {
            let index = text::count(token, "vertex index")?;
            if index < vertices {
                Ok(index)
            } else {
                Err(format!(
                    "vertex index {index} is out of range (the file has {}, numbered from 0)",
                    plural(vertices, "vertex", "vertices")
                ))
            }
        })
        .collect()
}

fn truncated(read: usize, expected: usize, one: &str, many: &str) -> String {
    format!("the file ends after {read} of its {} (truncated file?)", plural(expected, one, many))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn off(text: &str) -> RawMesh {
        parse(text.as_bytes()).unwrap()
    }

    fn error(text: &str) -> String {
        parse(text.as_bytes()).unwrap_err()
    }

    const SQUARE: [[f64; 3]; 4] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];

    #[test]
    fn plain_off_with_comments_and_any_polygon_size() {
        let mesh =
            off("OFF\n# a square and a triangle\n4 2 0\n0 0 0\n1 0 0\n1 1 0 # corner\n0 1 0\n\n4 0 1 2 3\n3 0 1 2\n");
        assert_eq!(mesh.positions, SQUARE);
        assert_eq!(mesh.polygons, vec![vec![0, 1, 2, 3], vec![0, 1, 2]]);
    }

    #[test]
    fn counts_on_the_header_line_and_without_edges() {
        let a = off("OFF 4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n");
        let b = off("OFF\n4 1\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n");
        let headerless = off("4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n");
        assert_eq!(a, b);
        assert_eq!(a, headerless);
    }

    #[test]
    fn per_vertex_and_per_face_extras_are_ignored() {
        let plain = off("OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n");
        let coff = off("COFF\n4 1 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n1 1 0 0 0 255 255\n0 1 0 1 1 1 1\n4 0 1 2 3 0.5 0.5 0.5\n");
        let noff = off("NOFF\n4 1 0\n0 0 0 0 0 1\n1 0 0 0 0 1\n1 1 0 0 0 1\n0 1 0 0 0 1\n4 0 1 2 3 255 0 0\n");
        let stcnoff = off("STCNOFF\r\n4 1 0\r\n0 0 0 0 0 1 1 1 1 1 0 0\r\n1 0 0 0 0 1 1 1 1 1 1 0\r\n1 1 0 0 0 1 1 1 1 1 1 1\r\n0 1 0 0 0 1 1 1 1 1 0 1\r\n4 0 1 2 3\r\n");
        assert_eq!(coff, plain);
        assert_eq!(noff, plain);
        assert_eq!(stcnoff, plain);
    }

    #[test]
    fn point_cloud() {
        let mesh = off("OFF\n2 0 0\n0 0 0\n1 1 1\n");
        assert_eq!(mesh.positions.len(), 2);
        assert!(mesh.polygons.is_empty());
    }

    #[test]
    fn errors() {
        assert_eq!(error(""), "the file is empty");
        assert_eq!(error("# only a comment\n"), "the file is empty");
        assert_eq!(error("OFF\n"), "the file ends before the vertex and face counts");
        assert_eq!(error("PLY\n"), "line 1: 'PLY' is not an OFF header (expected OFF, COFF, NOFF, STOFF, ...)");
        assert_eq!(error("4OFF\n1 0 0\n"), "line 1: '4OFF' OFF files (4D or n-dimensional) are not supported");
        assert_eq!(error("OFF BINARY\n"), "line 1: binary OFF files are not supported");
        assert_eq!(error("OFF\n3\n"), "line 2: expected 'vertices faces [edges]' counts");
        assert_eq!(error("OFF\n-3 1 0\n"), "line 2: vertex count '-3' is not a non-negative integer");
        assert_eq!(error("OFF\n3 x 0\n"), "line 2: face count 'x' is not a non-negative integer");
        assert_eq!(error("OFF\n3 1 0\n0 0 0\n1 0 0\n"), "the file ends after 2 of its 3 vertices (truncated file?)");
        assert_eq!(
            error("OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"),
            "the file ends after 1 of its 2 faces (truncated file?)"
        );
        assert_eq!(error("OFF\n1 0 0\n0 0\n"), "line 3: a vertex needs 3 coordinates");
        assert_eq!(error("OFF\n1 0 0\n0 0 x\n"), "line 3: 'x' is not a number");
        assert_eq!(
            error("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n"),
            "line 6: vertex index 3 is out of range (the file has 3 vertices, numbered from 0)"
        );
        assert_eq!(
            error("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n"),
            "line 6: vertex index '-1' is not a non-negative integer"
        );
        assert_eq!(
            error("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n2 0 1\n"),
            "line 6: a face needs at least 3 vertices, this one has 2"
        );
        assert_eq!(error("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1\n"), "line 6: the face lists 2 of its 3 vertices");
        // A huge declared size is caught before anything is allocated for it.
        assert_eq!(
            error("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n99999999999 0 1 2\n"),
            "line 6: the face lists 3 of its 99999999999 vertices"
        );
    }

    #[test]
    fn huge_counts_do_not_allocate() {
        assert_eq!(
            error("OFF\n18446744073709551615 18446744073709551615 0\n0 0 0\n"),
            "the file ends after 1 of its 18446744073709551615 vertices (truncated file?)"
        );
    }
}
