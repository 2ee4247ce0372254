//! Which reader a file goes to, by extension, and the two entry points to the readers.

use super::{gltf, obj, off, ply, stl, RawMesh};
use crate::{Error, Result};
use std::path::Path;

/// The surface mesh formats `read` understands. (`.mesh`, MEDIT's tetrahedral meshes, has its
/// own reader, `read_medit`.)
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Format {
    Obj,
    Off,
    Ply,
    Stl,
    Gltf,
    Glb,
}

/// The extension of MEDIT's tetrahedral meshes.
pub const MEDIT_EXTENSION: &str = "mesh";

impl Format {
    /// Every surface format, in the order lists of them are shown.
    pub const ALL: [Format; 6] = [Format::Obj, Format::Off, Format::Ply, Format::Stl, Format::Gltf, Format::Glb];

    /// The file extension, lower case, without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            Format::Obj => "obj",
            Format::Off => "off",
            Format::Ply => "ply",
            Format::Stl => "stl",
            Format::Gltf => "gltf",
            Format::Glb => "glb",
        }
    }

    /// ".obj, .off, .ply, .stl, .gltf, .glb": for messages and help.
    pub fn extensions() -> String {
        Format::ALL.iter().map(|f| format!(".{}", f.extension())).collect::<Vec<_>>().join(", ")
    }

    /// The format named by the path's extension, case-insensitively.
    pub fn from_path(path: &Path) -> Result<Format> {
        let extension = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        let extension = extension.as_deref().unwrap_or_default();
        if let Some(format) = Format::ALL.into_iter().find(|f| f.extension() == extension) {
            return Ok(format);
        }
        if extension == MEDIT_EXTENSION {
            return Err(Error::InvalidArgument(format!(
                "{} is a tetrahedral MEDIT mesh, not a surface mesh: read it with read_medit",
                path.display()
            )));
        }
        let expected = format!("{} or .{MEDIT_EXTENSION}", Format::extensions());
        Err(Error::UnknownFormat { path: path.display().to_string(), expected })
    }

    fn name(self) -> &'static str {
        match self {
            Format::Obj => "OBJ",
            Format::Off => "OFF",
            Format::Ply => "PLY",
            Format::Stl => "STL",
            Format::Gltf => "glTF",
            Format::Glb => "GLB",
        }
    }
}

/// Reads a surface mesh, positions in file order, vertices no face uses included. A .gltf file's
/// external buffers are found relative to it.
pub fn read(path: &Path) -> Result<RawMesh> {
    let format = Format::from_path(path)?;
    let bytes = crate::files::read(path)?;
    let base = path.parent();
    parse(&bytes, format, base).map_err(|message| Error::parse(path, message))
}

/// Reads a surface mesh from memory (glTF buffers must then be embedded: GLB or data URIs).
pub fn read_bytes(bytes: &[u8], format: Format) -> Result<RawMesh> {
    parse(bytes, format, None).map_err(|message| Error::Parse { path: format!("<{} data>", format.name()), message })
}

fn parse(bytes: &[u8], format: Format, base: Option<&Path>) -> Result<RawMesh, String> {
    match format {
        Format::Obj => obj::parse(bytes),
        Format::Off => off::parse(bytes),
        Format::Ply => ply::parse(bytes),
        Format::Stl => stl::parse(bytes),
        Format::Gltf | Format::Glb => gltf::parse(bytes, base),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_by_extension() {
        assert_eq!(Format::from_path(Path::new("a/b.OBJ")).unwrap(), Format::Obj);
        assert_eq!(Format::from_path(Path::new("b.Off")).unwrap(), Format::Off);
        assert_eq!(Format::from_path(Path::new("b.ply")).unwrap(), Format::Ply);
        assert_eq!(Format::from_path(Path::new("b.stl")).unwrap(), Format::Stl);
        assert_eq!(Format::from_path(Path::new("b.glTF")).unwrap(), Format::Gltf);
        assert_eq!(Format::from_path(Path::new("b.GLB")).unwrap(), Format::Glb);
        assert!(matches!(Format::from_path(Path::new("b.fbx")), Err(Error::UnknownFormat { .. })));
        assert!(matches!(Format::from_path(Path::new("noextension")), Err(Error::UnknownFormat { .. })));
        assert!(matches!(Format::from_path(Path::new("t.mesh")), Err(Error::InvalidArgument(_))));
    }

    #[test]
    fn every_format_is_found_by_its_extension_and_listed() {
        for f in Format::ALL {
            assert_eq!(Format::from_path(Path::new(&format!("a.{}", f.extension()))).unwrap(), f);
        }
        assert_eq!(Format::extensions(), ".obj, .off, .ply, .stl, .gltf, .glb");
        let unknown = Format::from_path(Path::new("b.fbx")).unwrap_err().to_string();
        assert_eq!(unknown, "b.fbx: unknown mesh format (expected .obj, .off, .ply, .stl, .gltf, .glb or .mesh)");
    }

    #[test]
    fn errors_name_their_source() {
        let error = read_bytes(b"v 1 2\n", Format::Obj).unwrap_err();
        assert_eq!(error.to_string(), "<OBJ data>: line 1: a vertex needs 3 coordinates, this one has 2");
        let missing = read(Path::new("/nonexistent/teapot.obj")).unwrap_err();
        assert!(matches!(missing, Error::Io { .. }));
        assert!(missing.to_string().starts_with("cannot open /nonexistent/teapot.obj"));
    }
}
