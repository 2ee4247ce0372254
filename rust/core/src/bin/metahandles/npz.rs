//! Writing the weights file (.npz: float64 and int64 arrays, as numpy reads them).

use metahandles::geometry::Vec3;
use metahandles::{Error, Result};
use ndarray::{Array1, Array2};
use ndarray_npy::{NpzWriter, WritableElement};
use std::fs::File;
use std::path::Path;

pub struct Npz {
    path: String,
    writer: NpzWriter<File>,
}

impl Npz {
    pub fn create(path: &Path) -> Result<Npz> {
        let file = File::create(path).map_err(|e| Error::io(path, e))?;
        Ok(Npz { path: path.display().to_string(), writer: NpzWriter::new(file) })
    }

    pub fn add<A: WritableElement, D: ndarray::Dimension>(
        &mut self,
        name: &str,
        a: &ndarray::Array<A, D>,
    ) -> Result<()> {
        self.writer.add_array(name, a).map_err(|e| self.error(e))
    }

    pub fn add_points(&mut self, name: &str, points: &[Vec3]) -> Result<()> {
        let a = Array2::from_shape_fn((points.len(), 3), |(i, k)| points[i][k]);
        self.add(name, &a)
    }

    pub fn add_indices(&mut self, name: &str, indices: &[usize]) -> Result<()> {
        self.add(name, &Array1::from_iter(indices.iter().map(|&i| i as i64)))
    }

    pub fn add_triangles(&mut self, name: &str, faces: &[[usize; 3]]) -> Result<()> {
        let a = Array2::from_shape_fn((faces.len(), 3), |(i, k)| faces[i][k] as i64);
        self.add(name, &a)
    }

    pub fn finish(self) -> Result<()> {
        let path = self.path.clone();
        self.writer.finish().map(|_| ()).map_err(|e| Error::Parse { path, message: format!("cannot write: {e}") })
    }

    fn error(&self, e: impl std::fmt::Display) -> Error {
        Error::Parse { path: self.path.clone(), message: format!("cannot write: {e}") }
    }
}
