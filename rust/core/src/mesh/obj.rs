//! Wavefront OBJ, by hand. tobj reindexes vertices per object and drops vertices that no face
//! uses; we need every `v` in file order, because deformed vertices are written back in the
//! file's own vertex order. Only `v` and `f` matter: every other element (vt, vn, l, p, o, g,
//! usemtl, ...) is skipped, and all groups and objects merge into one mesh.

use super::lexer::{self as text, plural, show};
use super::RawMesh;

pub(crate) fn parse(bytes: &[u8]) -> Result<RawMesh, String> {
    let text = text::decode(bytes)?;
    let mut mesh = RawMesh::default();
    // Positive indices may point forward (the spec numbers vertices over the whole file), so the
    // largest one is checked once the file is read.
    let mut largest: Option<(usize, usize)> = None; // (index, line)
    let mut logical = Vec::new();
    let mut start = 0;
    for (number, line) in text::lines(&text) {
        let line = text::strip_comment(line).trim_ascii_end();
        if logical.is_empty() {
            start = number;
        }
        // A trailing backslash continues the element on the next line.
        if let Some(head) = line.strip_suffix(b"\\") {
            logical.extend_from_slice(head);
            logical.push(b' ');
            continue;
        }
        let element = if logical.is_empty() {
            line
        } else {
            logical.extend_from_slice(line);
            &logical[..]
        };
        element_into(element, start, &mut mesh, &mut largest).map_err(|e| format!("line {start}: {e}"))?;
        logical.clear();
    }
    element_into(&logical, start, &mut mesh, &mut largest).map_err(|e| format!("line {start}: {e}"))?;
    if let Some((index, line)) = largest {
        if index > mesh.positions.len() {
            return Err(format!(
                "line {line}: face index {index} is out of range (the file has {})",
                plural(mesh.positions.len(), "vertex", "vertices")
            ));
        }
    }
    Ok(mesh)
}

fn element_into(
    element: &[u8],
    line: usize,
    mesh: &mut RawMesh,
    largest: &mut Option<(usize, usize)>,
) -> Result<(), String> {
    let mut tokens = text::tokens(element);
    match tokens.next() {
        Some(b"v") => {
            // `v x y z [w]` or `v x y z r g b`: what follows the position is ignored.
            let mut xyz = [0.0; 3];
            for (k, value) in xyz.iter_mut().enumerate() {
                let token = tokens.next().ok_or_else(|| format!("a vertex needs 3 coordinates, this one has {k}"))?;
                *value = text::real(token)?;
            }
            mesh.positions.push(xyz);
        }
        Some(b"f") => {
            let face =
                tokens.map(|corner| corner_index(corner, mesh.positions.len())).collect::<Result<Vec<_>, _>>()?;
            if face.len() < 3 {
                return Err(format!("a face needs at least 3 vertices, this one has {}", face.len()));
            }
            for &index in &face {
                if largest.is_none_or(|(max, _)| index + 1 > max) {
                    *largest = Some((index + 1, line));
                }
            }
            mesh.polygons.push(face);
        }
        _ => {}
    }
    Ok(())
}

/// The vertex of a face corner `v`, `v/vt`, `v//vn` or `v/vt/vn`, 0-based. Negative indices
/// count back from the last vertex read so far.
fn corner_index(corner: &[u8], vertices_so_far: usize) -> Result<usize, String> {
    let vertex = corner.split(|&b| b == b'/').next().unwrap_or(corner);
    let index: i64 = std::str::from_utf8(vertex)
        .ok()
        .and_then(|s| s.parse().ok())
        .ok_or_else(|| format!("face corner '{}' does not start with a vertex index", show(corner)))?;
    if index > 0 {
        usize::try_from(index - 1).map_err(|_| format!("face index {index} is out of range"))
    } else if index < 0 {
        usize::try_from(index.unsigned_abs()).ok().and_then(|back| vertices_so_far.checked_sub(back)).ok_or_else(|| {
            format!(
                "relative face index {index} points before the first vertex (the file has {} so far)",
                plural(vertices_so_far, "vertex", "vertices")
            )
        })
    } else {
        Err("face index 0 is invalid (OBJ indices start at 1)".into())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn obj(text: &str) -> RawMesh {
        parse(text.as_bytes()).unwrap()
    }

    fn error(text: &str) -> String {
        parse(text.as_bytes()).unwrap_err()
    }

    #[test]
    fn vertices_in_file_order_with_unused_ones_kept() {
        let mesh = obj("v 0 0 0\nv 1 0 0 1.0\nv 0 1 0 0.5 0.5 0.5\nv 9 9 9\nf 3 2 1\n");
        assert_eq!(mesh.positions, vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [9.0, 9.0, 9.0]]);
        assert_eq!(mesh.polygons, vec![vec![2, 1, 0]]);
    }

    #[test]
    fn face_corner_forms_and_ngons() {
        let mesh = obj("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\n\
                        f 1/1 2/1 3/1\nf 1//1 2//1 3//1\nf 1/1/1 2/1/1 3/1/1 4/1/1\n");
        assert_eq!(mesh.polygons, vec![vec![0, 1, 2], vec![0, 1, 2], vec![0, 1, 2, 3]]);
    }

    #[test]
    fn negative_indices_count_back_from_the_last_vertex() {
        let mesh = obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\nv 5 5 5\nf -4 -1 2\n");
        assert_eq!(mesh.polygons, vec![vec![0, 1, 2], vec![0, 3, 1]]);
    }

    #[test]
    fn groups_merge_and_other_elements_are_skipped() {
        let mesh = obj("mtllib a.mtl\no first\ng g1\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl red\ns 1\nf 1 2 3\n\
                        o second\nv 0 0 1\nl 1 4\np 4\nf 1 2 4\n");
        assert_eq!(mesh.positions.len(), 4);
        assert_eq!(mesh.polygons, vec![vec![0, 1, 2], vec![0, 1, 3]]);
    }

    #[test]
    fn layout_variants() {
        // Comments (whole line and trailing), continuation, CRLF, tabs and runs of spaces, no
        // final newline, odd number formats.
        let text = "# header\r\nv 1e-3 +1.0 .5 # trailing\r\nv\t1.  \t -0   2.e1\r\nv 0 \\\r\n 0 1\r\nf 1 2 \\\n3";
        let mesh = obj(text);
        assert_eq!(mesh.positions, vec![[1e-3, 1.0, 0.5], [1.0, -0.0, 20.0], [0.0, 0.0, 1.0]]);
        assert_eq!(mesh.polygons, vec![vec![0, 1, 2]]);
    }

    #[test]
    fn utf16_and_bom_files_decode() {
        let text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
        let mut le = vec![0xFF, 0xFE];
        let mut be = vec![0xFE, 0xFF];
        for unit in text.encode_utf16() {
            le.extend(unit.to_le_bytes());
            be.extend(unit.to_be_bytes());
        }
        let plain = obj(text);
        assert_eq!(parse(&le).unwrap(), plain);
        assert_eq!(parse(&be).unwrap(), plain);
        assert_eq!(parse(&[b"\xEF\xBB\xBF", text.as_bytes()].concat()).unwrap(), plain);
        // Non-UTF-8 bytes in names and comments are fine.
        assert_eq!(parse(&[b"usemtl Mat\xE9riau\n# caf\xE9\n", text.as_bytes()].concat()).unwrap(), plain);
    }

    #[test]
    fn forward_references_are_allowed() {
        assert_eq!(obj("f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 0\n").polygons, vec![vec![0, 1, 2]]);
    }

    #[test]
    fn errors_name_the_line() {
        assert_eq!(
            error("v 0 0 0\nv 1 0 0\nv 0 1 0\n\nf 1 2 900\n"),
            "line 5: face index 900 is out of range (the file has 3 vertices)"
        );
        assert_eq!(error("v 0 0 0\nf 0 1 1\n"), "line 2: face index 0 is invalid (OBJ indices start at 1)");
        assert_eq!(
            error("v 0 0 0\nf -1 -2 -1\n"),
            "line 2: relative face index -2 points before the first vertex (the file has 1 vertex so far)"
        );
        assert_eq!(error("v 0 zero 0\n"), "line 1: 'zero' is not a number");
        assert_eq!(error("v 1 2\n"), "line 1: a vertex needs 3 coordinates, this one has 2");
        assert_eq!(error("v 0 0 0\nf a b c\n"), "line 2: face corner 'a' does not start with a vertex index");
        assert_eq!(error("v 0 0 0\nf /1 1 1\n"), "line 2: face corner '/1' does not start with a vertex index");
        assert_eq!(error("v 0 0 0\nf 1 1\n"), "line 2: a face needs at least 3 vertices, this one has 2");
        assert_eq!(error("v 0 0 \\\n nan\n"), "line 1: 'nan' is not a finite number");
        assert!(error("v 0 0 0\nf 99999999999999999999 1 1\n").contains("does not start with a vertex index"));
        assert!(error("v 0 0 0\nf 9223372036854775807 1 1\n").contains("out of range"));
        assert!(error("v 0 0 0\nf -9223372036854775808 1 1\n").contains("before the first vertex"));
    }
}
