//! Files in and out, the one way every part of metahandles touches them.
//!
//! - Inputs must be regular files (a FIFO would block the reader, a device such as `/dev/zero`
//!   would be read until memory runs out), and a read never goes past the size the file had
//!   when it was opened.
//! - Outputs are written to a temporary file in the target's folder, synced, then renamed over
//!   the target: a failed or interrupted write leaves the old file exactly as it was, and the
//!   error says why in plain words.

use crate::{Error, Result};
use std::ffi::OsString;
use std::fs::File;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// The whole of a regular file, read no further than its size.
pub fn read(path: &Path) -> Result<Vec<u8>> {
    let (file, size) = open(path)?;
    let mut bytes = Vec::with_capacity(usize::try_from(size).unwrap_or(0));
    // `take` bounds the read should the file grow while it is read.
    file.take(size).read_to_end(&mut bytes).map_err(|e| Error::io(path, e))?;
    Ok(bytes)
}

/// A regular file opened for reading, with its size. Checked before opening (opening a FIFO
/// blocks until a writer appears) and again on the opened file (the path may have changed).
pub fn open(path: &Path) -> Result<(File, u64)> {
    check_regular(path, &std::fs::metadata(path).map_err(|e| Error::io(path, e))?)?;
    let file = File::open(path).map_err(|e| Error::io(path, e))?;
    let metadata = file.metadata().map_err(|e| Error::io(path, e))?;
    check_regular(path, &metadata)?;
    Ok((file, metadata.len()))
}

fn check_regular(path: &Path, metadata: &std::fs::Metadata) -> Result<()> {
    if metadata.is_file() {
        return Ok(());
    }
    let kind = if metadata.is_dir() { "a folder" } else { "not a regular file (a device, pipe or socket)" };
    Err(Error::InvalidArgument(format!("{} is {kind}: give a file", path.display())))
}

/// A file being written: bytes go to a temporary file beside `path`, which `commit` syncs and
/// renames over `path`. Dropped without `commit` (an error on the way), the temporary file is
/// removed and `path` is untouched.
pub struct AtomicFile {
    path: PathBuf,
    temporary: PathBuf,
    file: Option<File>,
}

impl AtomicFile {
    pub fn create(path: &Path) -> Result<AtomicFile> {
        let temporary = temporary_beside(path)?;
        let file = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&temporary)
            .map_err(|e| write_error(path, &e))?;
        Ok(AtomicFile { path: path.to_path_buf(), temporary, file: Some(file) })
    }

    pub fn file(&mut self) -> &mut File {
        self.file.as_mut().expect("the file is open until commit")
    }

    /// The error for a failure while writing this file.
    pub fn error(&self, e: &std::io::Error) -> Error {
        write_error(&self.path, e)
    }

    pub fn commit(mut self) -> Result<()> {
        let file = self.file.take().expect("the file is open until commit");
        file.sync_all().map_err(|e| write_error(&self.path, &e))?;
        drop(file);
        std::fs::rename(&self.temporary, &self.path).map_err(|e| write_error(&self.path, &e))?;
        // The rename is durable once the folder is synced; a folder that cannot be opened for
        // that (some file systems) still has the new file.
        if let Some(folder) = self.path.parent().map(folder_of).and_then(|f| File::open(f).ok()) {
            let _ = folder.sync_all();
        }
        Ok(())
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.file.take().is_some() {
            let _ = std::fs::remove_file(&self.temporary);
        }
    }
}

/// Writes `path` atomically with what `write` puts into the file.
pub fn write_with(path: &Path, write: impl FnOnce(&mut File) -> std::io::Result<()>) -> Result<()> {
    let mut out = AtomicFile::create(path)?;
    write(out.file()).map_err(|e| out.error(&e))?;
    out.commit()
}

/// Writes `bytes` to `path` atomically.
pub fn write(path: &Path, bytes: &[u8]) -> Result<()> {
    write_with(path, |file| file.write_all(bytes))
}

fn folder_of(parent: &Path) -> &Path {
    if parent.as_os_str().is_empty() {
        Path::new(".")
    } else {
        parent
    }
}

/// `.NAME.PID.N.tmp` in the target's folder: the same file system, so the rename is atomic, and
/// a name no other writer (another thread or process) uses.
fn temporary_beside(path: &Path) -> Result<PathBuf> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let name = path
        .file_name()
        .ok_or_else(|| Error::InvalidArgument(format!("{} names a folder, not a file to write", path.display())))?;
    if path.is_dir() {
        return Err(Error::InvalidArgument(format!("{} is a folder, not a file to write", path.display())));
    }
    let mut temporary = OsString::from(".");
    temporary.push(name);
    temporary.push(format!(".{}.{}.tmp", std::process::id(), COUNTER.fetch_add(1, Ordering::Relaxed)));
    Ok(folder_of(path.parent().unwrap_or(Path::new(""))).join(temporary))
}

/// "cannot write OUT: the disk is full; the file was left as it was".
fn write_error(path: &Path, e: &std::io::Error) -> Error {
    use std::io::ErrorKind::*;
    let reason = match e.kind() {
        StorageFull => "the disk is full".to_string(),
        FileTooLarge => "the file would be larger than this process may write (its file size limit)".to_string(),
        QuotaExceeded => "the disk quota is used up".to_string(),
        PermissionDenied => "no permission to write in that folder".to_string(),
        ReadOnlyFilesystem => "the folder is on a read-only file system".to_string(),
        NotFound => "its folder does not exist".to_string(),
        IsADirectory => "it is a folder".to_string(),
        _ => e.to_string(),
    };
    Error::Write { path: path.display().to_string(), reason }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An empty folder of this test's own, removed when dropped.
    struct Folder(PathBuf);

    impl Drop for Folder {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    fn folder(name: &str) -> Folder {
        let dir = std::env::temp_dir().join(format!("metahandles-files-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Folder(dir)
    }

    /// A folder holding one file, out.bin, that says "old".
    fn old_file(name: &str) -> (Folder, PathBuf) {
        let dir = folder(name);
        let path = dir.0.join("out.bin");
        write(&path, b"old").unwrap();
        (dir, path)
    }

    /// out.bin holds `contents` and is alone in its folder: no temporary file was left.
    fn assert_alone(dir: &Folder, contents: &[u8]) {
        assert_eq!(std::fs::read(dir.0.join("out.bin")).unwrap(), contents);
        assert_eq!(entries(&dir.0), vec!["out.bin"]);
    }

    fn entries(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> =
            std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        names.sort();
        names
    }

    #[test]
    fn writes_replace_the_old_file_and_leave_nothing_behind() {
        let (dir, path) = old_file("replace");
        write(&path, b"new contents").unwrap();
        assert_alone(&dir, b"new contents");
    }

    #[test]
    fn a_failed_write_keeps_the_old_file() {
        let (dir, path) = old_file("failed");
        let error = write_with(&path, |file| {
            file.write_all(b"half")?;
            Err(std::io::Error::from(std::io::ErrorKind::StorageFull))
        })
        .unwrap_err();
        assert_eq!(
            error.to_string(),
            format!("cannot write {}: the disk is full; the file was left as it was", path.display())
        );
        assert_alone(&dir, b"old");
    }

    #[test]
    fn unwritable_targets() {
        let scratch = folder("targets");
        let dir = &scratch.0;
        let missing = write(&dir.join("no/such/folder/out.bin"), b"x").unwrap_err();
        assert!(missing.to_string().ends_with("its folder does not exist; the file was left as it was"), "{missing}");
        assert!(write(dir, b"x").unwrap_err().to_string().contains("is a folder"));
    }

    #[test]
    fn only_regular_files_are_read() {
        let scratch = folder("regular");
        let dir = &scratch.0;
        let file = dir.join("a.obj");
        std::fs::write(&file, b"v 0 0 0\n").unwrap();
        assert_eq!(read(&file).unwrap(), b"v 0 0 0\n");
        let link = dir.join("zero.obj");
        std::os::unix::fs::symlink("/dev/zero", &link).unwrap();
        let error = read(&link).unwrap_err().to_string();
        assert!(error.contains("not a regular file"), "{error}");
        assert!(read(dir).unwrap_err().to_string().contains("is a folder"));
        // A FIFO is refused before it is opened (opening it would wait for a writer).
        let fifo = dir.join("pipe.obj");
        assert!(std::process::Command::new("mkfifo").arg(&fifo).status().unwrap().success());
        assert!(read(&fifo).unwrap_err().to_string().contains("not a regular file"));
    }
}
