//! MEDIT `.mesh` (ASCII), the tetrahedral meshes fTetWild writes: keyword sections
//! (`Vertices`, `Tetrahedra`, ...) each followed by a count and that many entries. Whitespace,
//! not lines, separates tokens. Sections other than vertices and tetrahedra are skipped.

use super::lexer::{self as text, plural, show};
use crate::{Error, Result};
use std::io::Write;
use std::path::Path;

/// A tetrahedral mesh: `tets` index `vertices` (0-based).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TetMesh {
    pub vertices: Vec<[f64; 3]>,
    pub tets: Vec<[usize; 4]>,
}

pub fn read_medit(path: &Path) -> Result<TetMesh> {
    let bytes = crate::files::read(path)?;
    parse(&bytes).map_err(|message| Error::parse(path, message))
}

pub fn read_medit_bytes(bytes: &[u8]) -> Result<TetMesh> {
    parse(bytes).map_err(|message| Error::Parse { path: "<MEDIT data>".into(), message })
}

/// Writes an ASCII MEDIT file. Coordinates are written in Rust's shortest round-trip form, so
/// reading the file back gives the same numbers.
pub fn write_medit(path: &Path, mesh: &TetMesh) -> Result<()> {
    if let Some((i, tet)) = mesh.tets.iter().enumerate().find(|(_, t)| t.iter().any(|&v| v >= mesh.vertices.len())) {
        return Err(Error::InvalidArgument(format!(
            "tetrahedron {i} {tet:?} refers to a vertex past the mesh's {}",
            plural(mesh.vertices.len(), "vertex", "vertices")
        )));
    }
    crate::files::write_with(path, |file| {
        let mut out = std::io::BufWriter::new(file);
        writeln!(out, "MeshVersionFormatted 1\n\nDimension 3\n\nVertices\n{}", mesh.vertices.len())?;
        for [x, y, z] in &mesh.vertices {
            writeln!(out, "{x} {y} {z} 0")?;
        }
        writeln!(out, "\nTetrahedra\n{}", mesh.tets.len())?;
        for [a, b, c, d] in &mesh.tets {
            writeln!(out, "{} {} {} {} 0", a + 1, b + 1, c + 1, d + 1)?;
        }
        writeln!(out, "\nEnd")?;
        out.flush()
    })
}

pub(crate) fn parse(bytes: &[u8]) -> Result<TetMesh, String> {
    let text = text::decode(bytes)?;
    let mut tokens = Tokens {
        iter: Box::new(
            text::lines(&text)
                .flat_map(|(number, line)| text::tokens(text::strip_comment(line)).map(move |t| (number, t))),
        ),
        peeked: None,
        line: 1,
    };
    let first = tokens.next("its first keyword")?;
    if !first.eq_ignore_ascii_case(b"MeshVersionFormatted") {
        return Err(tokens.at("not a MEDIT .mesh file (it must start with MeshVersionFormatted)"));
    }
    tokens.next("the mesh version")?;
    // Each entry takes at least 2 bytes a token: bound what the counts may reserve.
    let most = bytes.len() / 8;
    let mut mesh = TetMesh::default();
    while let Some(keyword) = tokens.peek().map(<[u8]>::to_ascii_lowercase) {
        tokens.next("")?;
        match keyword.as_slice() {
            b"end" => break,
            b"dimension" => {
                let d = tokens.next("the dimension")?;
                if d != b"3" {
                    return Err(tokens.at(&format!("dimension {} is not supported (only 3)", show(d))));
                }
            }
            b"vertices" => {
                let vertices = tokens.section(["vertex count", "a vertex's reference"], most, |t| {
                    let token = t.next("the vertices end")?;
                    text::real(token).map_err(|e| t.at(&e))
                })?;
                mesh.vertices.extend(vertices);
            }
            b"tetrahedra" => {
                let tets = tokens.section(["tetrahedron count", "a tetrahedron's reference"], most, |t| {
                    t.count("vertex index")?
                        .checked_sub(1)
                        .ok_or_else(|| t.at("vertex index 0 is invalid (MEDIT indices start at 1)"))
                })?;
                mesh.tets.extend(tets);
            }
            // Triangles, Edges, Corners, Ridges, ...: their entries are numbers, so skipping to
            // the next token that starts with a letter skips the section whatever its layout.
            _ if keyword.first().is_some_and(u8::is_ascii_alphabetic) => {
                while tokens.peek().is_some_and(|t| !t.first().is_some_and(u8::is_ascii_alphabetic)) {
                    tokens.next("")?;
                }
            }
            _ => return Err(tokens.at(&format!("expected a section keyword, found '{}'", show(&keyword)))),
        }
    }
    let vertices = mesh.vertices.len();
    if let Some((i, tet)) = mesh.tets.iter().enumerate().find(|(_, t)| t.iter().any(|&v| v >= vertices)) {
        return Err(format!(
            "tetrahedron {} refers to vertex {} but the file has {}",
            i + 1,
            tet.iter().map(|v| v + 1).max().unwrap_or_default(),
            plural(vertices, "vertex", "vertices")
        ));
    }
    Ok(mesh)
}

/// Whitespace-separated tokens, remembering the line of the last one for messages.
struct Tokens<'a> {
    iter: Box<dyn Iterator<Item = (usize, &'a [u8])> + 'a>,
    peeked: Option<(usize, &'a [u8])>,
    line: usize,
}

impl<'a> Tokens<'a> {
    fn peek(&mut self) -> Option<&'a [u8]> {
        if self.peeked.is_none() {
            self.peeked = self.iter.next();
        }
        self.peeked.map(|(_, token)| token)
    }

    fn next(&mut self, what: &str) -> Result<&'a [u8], String> {
        let (line, token) = self
            .peeked
            .take()
            .or_else(|| self.iter.next())
            .ok_or_else(|| self.at(&format!("the file ends before {what} (truncated file?)")))?;
        self.line = line;
        Ok(token)
    }

    fn count(&mut self, what: &str) -> Result<usize, String> {
        let token = self.next(what)?;
        text::count(token, what).map_err(|e| self.at(&e))
    }

    /// A section's entries: their count, then each entry's N values (read by `value`) and a
    /// reference number, which is skipped. The two strings name the count and the reference for
    /// messages; `most` bounds what the count may reserve.
    fn section<T: Copy + Default, const N: usize>(
        &mut self,
        [count, reference]: [&str; 2],
        most: usize,
        mut value: impl FnMut(&mut Self) -> Result<T, String>,
    ) -> Result<Vec<[T; N]>, String> {
        let n = self.count(count)?;
        let mut entries = Vec::with_capacity(n.min(most));
        for _ in 0..n {
            let mut entry = [T::default(); N];
            for v in &mut entry {
                *v = value(self)?;
            }
            self.next(reference)?;
            entries.push(entry);
        }
        Ok(entries)
    }

    fn at(&self, message: &str) -> String {
        format!("line {}: {message}", self.line)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TET: &str = "MeshVersionFormatted 1\nDimension 3\nVertices\n4\n0 0 0 1\n1 0 0 1\n0 1 0 1\n0 0 1 1\nTetrahedra\n1\n1 2 3 4 0\nEnd\n";

    fn one_tet() -> TetMesh {
        TetMesh {
            vertices: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            tets: vec![[0, 1, 2, 3]],
        }
    }

    #[test]
    fn reads_vertices_and_tetrahedra() {
        assert_eq!(parse(TET.as_bytes()).unwrap(), one_tet());
    }

    #[test]
    fn layout_variants_and_skipped_sections() {
        // Dimension on the next line, comments, free whitespace, other sections before and
        // after (triangles, edges, corners, an unknown one), no End.
        let text = "# fTetWild output\nMeshVersionFormatted 2\nDimension\n3\n\nVertices 4\n0 0 0 1 1 0 0 1\n0 1 0 1\n0 0 1 1\n\
                    Edges\n1\n1 2 0\nTriangles\n2\n1 2 3 0\n1 2 4 0\nTetrahedra\n1\n1 2 3 4 0\nCorners 2 1 2\nSomethingNew\n3 1.5 2 3\n";
        assert_eq!(parse(text.as_bytes()).unwrap(), one_tet());
    }

    #[test]
    fn round_trips_through_write() {
        let dir = std::env::temp_dir().join(format!("metahandles-medit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.mesh");
        let mut mesh = one_tet();
        mesh.vertices[1] = [0.1, 1e-300, -123456.789];
        write_medit(&path, &mesh).unwrap();
        assert_eq!(read_medit(&path).unwrap(), mesh);
        mesh.tets[0][3] = 4;
        assert!(matches!(write_medit(&path, &mesh), Err(Error::InvalidArgument(_))));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn errors() {
        let error = |text: &str| parse(text.as_bytes()).unwrap_err();
        let (vertex_5, vertex_0) = (TET.replace("1 2 3 4 0", "1 2 3 5 0"), TET.replace("1 2 3 4 0", "0 2 3 4 0"));
        let head = "MeshVersionFormatted 1\n";
        let cases = [
            ("", "line 1: the file ends before its first keyword (truncated file?)"),
            ("Vertices 0\n", "line 1: not a MEDIT .mesh file (it must start with MeshVersionFormatted)"),
            (&format!("{head}Dimension 2\n"), "line 2: dimension 2 is not supported (only 3)"),
            (
                &format!("{head}Vertices\n2\n0 0 0 1\n"),
                "line 4: the file ends before the vertices end (truncated file?)",
            ),
            (&format!("{head}Vertices\n1\n0 x 0 1\n"), "line 4: 'x' is not a number"),
            (&format!("{head}Vertices\n-1\n"), "line 3: vertex count '-1' is not a non-negative integer"),
            (&vertex_5, "tetrahedron 1 refers to vertex 5 but the file has 4 vertices"),
            (&vertex_0, "line 11: vertex index 0 is invalid (MEDIT indices start at 1)"),
            (
                &format!("{head}Tetrahedra 1\n1 2 3 4"),
                "line 3: the file ends before a tetrahedron's reference (truncated file?)",
            ),
            (&format!("{head}12\n5\n"), "line 2: expected a section keyword, found '12'"),
        ];
        for (text, message) in cases {
            assert_eq!(error(text), message, "{text:?}");
        }
        // A huge count is not allocated up front.
        assert!(error(&format!("{head}Tetrahedra 99999999999999\n")).contains("truncated"));
    }
}
