//! Writing the output files (.npz: float64 and int64 arrays, as numpy reads them), atomically:
//! the arrays go to a temporary file that replaces OUT only once it is whole and synced, so a
//! failed write (disk full, a file size limit) leaves the previous OUT as it was. Float arrays
//! are checked finite before they are written.

use metahandles::files::AtomicFile;
use metahandles::geometry::Vec3;
use metahandles::{finite, Error, Result};
use ndarray::{Array1, Array2};
use ndarray_npy::{NpzWriter, WritableElement, WriteNpzError};
use std::fs::File;
use std::io::{Seek, SeekFrom, Write};
use std::path::Path;

pub struct Npz {
    out: AtomicFile,
    writer: NpzWriter<Latched>,
}

impl Npz {
    pub fn create(path: &Path) -> Result<Npz> {
        let mut out = AtomicFile::create(path)?;
        // A second handle on the temporary file: the zip writer owns one, `out` syncs and
        // renames through the other.
        let file = out.file().try_clone().map_err(|e| out.error(&e))?;
        Ok(Npz { out, writer: NpzWriter::new(Latched { file, failed: None }) })
    }

    /// A float64 array, refused when it holds NaN or infinite values.
    pub fn add<D: ndarray::Dimension>(&mut self, name: &str, a: &ndarray::Array<f64, D>) -> Result<()> {
        finite::check(&format!("the output array {name:?}"), a)?;
        self.add_array(name, a)
    }

    pub fn add_points(&mut self, name: &str, points: &[Vec3]) -> Result<()> {
        let a = Array2::from_shape_fn((points.len(), 3), |(i, k)| points[i][k]);
        self.add(name, &a)
    }

    pub fn add_indices(&mut self, name: &str, indices: &[usize]) -> Result<()> {
        self.add_array(name, &Array1::from_iter(indices.iter().map(|&i| i as i64)))
    }

    pub fn add_triangles(&mut self, name: &str, faces: &[[usize; 3]]) -> Result<()> {
        let a = Array2::from_shape_fn((faces.len(), 3), |(i, k)| faces[i][k] as i64);
        self.add_array(name, &a)
    }

    pub fn finish(self) -> Result<()> {
        let Npz { out, writer } = self;
        let file = writer.finish().map_err(|e| out.error(&io_error(e)))?;
        drop(file);
        out.commit()
    }

    fn add_array<A: WritableElement, D: ndarray::Dimension>(
        &mut self,
        name: &str,
        a: &ndarray::Array<A, D>,
    ) -> Result<()> {
        let written = self.writer.add_array(name, a);
        written.map_err(|e| -> Error { self.out.error(&io_error(e)) })
    }
}

/// The temporary file as the zip writer sees it. Once a write has failed, later writes and
/// seeks only move a cursor, without touching the file: the zip writer, dropped on the error
/// path, then finishes quietly instead of printing its own raw error (the failure is reported
/// once, by `Npz`, and the temporary file is removed).
struct Latched {
    file: File,
    /// After a failure: the cursor and the end of what the zip writer believes it wrote.
    failed: Option<(u64, u64)>,
}

impl Latched {
    fn latch<T>(&mut self, result: std::io::Result<T>) -> std::io::Result<T> {
        if result.is_err() && self.failed.is_none() {
            let at = self.file.stream_position().unwrap_or(0);
            let end = self.file.metadata().map(|m| m.len()).unwrap_or(at).max(at);
            self.failed = Some((at, end));
        }
        result
    }
}

impl Write for Latched {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        if let Some((at, end)) = &mut self.failed {
            *at += buf.len() as u64;
            *end = (*end).max(*at);
            return Ok(buf.len());
        }
        let written = self.file.write(buf);
        self.latch(written)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        if self.failed.is_some() {
            return Ok(());
        }
        let flushed = self.file.flush();
        self.latch(flushed)
    }
}

impl Seek for Latched {
    fn seek(&mut self, to: SeekFrom) -> std::io::Result<u64> {
        if let Some((at, end)) = &mut self.failed {
            *at = match to {
                SeekFrom::Start(n) => n,
                SeekFrom::Current(d) => at.saturating_add_signed(d),
                SeekFrom::End(d) => end.saturating_add_signed(d),
            };
            return Ok(*at);
        }
        let at = self.file.seek(to);
        self.latch(at)
    }
}

/// The I/O failure underneath the zip writer's error, so the message says it in plain words.
fn io_error(e: WriteNpzError) -> std::io::Error {
    let mut cause: Option<&(dyn std::error::Error + 'static)> = Some(&e);
    while let Some(c) = cause {
        if let Some(io) = c.downcast_ref::<std::io::Error>() {
            return match io.raw_os_error() {
                Some(code) => std::io::Error::from_raw_os_error(code),
                None => std::io::Error::new(io.kind(), io.to_string()),
            };
        }
        cause = c.source();
    }
    std::io::Error::other(e.to_string())
}
