//! Writes the imported meshes of a dataset folder as OBJ (readable by any tool, read back by
//! crate::mesh). Coordinates use Rust's shortest round-trip formatting, so nothing is lost.

use crate::mesh::RawMesh;
use crate::Result;
use std::fmt::Write;
use std::path::Path;

/// A named run of polygons (`o name` in the file): the parts of a procedural shape.
pub struct Part {
    pub name: String,
    pub polygons: std::ops::Range<usize>,
}

pub fn write_obj(path: &Path, mesh: &RawMesh, parts: &[Part], comment: &str) -> Result<()> {
    let mut text = String::new();
    for line in comment.lines() {
        let _ = writeln!(text, "# {line}");
    }
    for p in &mesh.positions {
        let _ = writeln!(text, "v {} {} {}", p[0], p[1], p[2]);
    }
    let mut next_part = parts.iter().peekable();
    for (j, polygon) in mesh.polygons.iter().enumerate() {
        if let Some(part) = next_part.next_if(|p| p.polygons.start == j) {
            let _ = writeln!(text, "o {}", part.name);
        }
        text.push('f');
        for &i in polygon {
            let _ = write!(text, " {}", i + 1);
        }
        text.push('\n');
    }
    crate::files::write(path, text.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{read, Format};

    #[test]
    fn round_trips_through_the_obj_reader() {
        let mesh = RawMesh {
            positions: vec![[0.1, 0.2, 0.3], [1.0 / 3.0, -2.5e-7, 4.0], [1e10, 0.0, -0.0], [5.0, 6.0, 7.0]],
            polygons: vec![vec![0, 1, 2], vec![0, 2, 3, 1]],
        };
        let dir = std::env::temp_dir().join(format!("mh-objfile-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("m.obj");
        let parts = [Part { name: "a".into(), polygons: 0..1 }, Part { name: "b".into(), polygons: 1..2 }];
        write_obj(&path, &mesh, &parts, "two parts").unwrap();
        assert_eq!(Format::from_path(&path).unwrap(), Format::Obj);
        assert_eq!(read(&path).unwrap(), mesh);
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.starts_with("# two parts\n"));
        assert_eq!(text.matches("\no ").count(), 2);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
