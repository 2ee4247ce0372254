//! Files in and out, the one way every part of metahandles touches them.
//!
//! - Inputs must be regular files (a FIFO would block the reader, a device such as `/dev/zero`
//!   would be read until memory runs out), and a read never goes past the size the file had
//!   when it was opened.
//! - Outputs are written to a temporary file in the target's folder, synced, then renamed over
//!   the target: a failed or interrupted write leaves the old file exactly as it was, and the
//!   error says why in plain words. A symbolic link is followed (its target is written, the
//!   link stays); a device, pipe or socket is refused, never replaced by a file.
//! - Temporary files do not outlive their writer: a failed write removes its own, the CLI
//!   removes the live ones on SIGINT and SIGTERM (`remove_temporaries`), and writing an output
//!   removes the ones a killed process left beside it.

use crate::{Error, Result};
use std::ffi::OsString;
use std::fs::File;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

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
    /// Starts writing `path` (through a symbolic link to its target).
    pub fn create(path: &Path) -> Result<AtomicFile> {
        let target = output_target(path)?;
        remove_stale_temporaries(&target);
        let temporary = temporary_beside(&target)?;
        // Registered before it exists, so a signal arriving in between still removes it.
        live_temporaries().push(temporary.clone());
        let file = match std::fs::OpenOptions::new().write(true).create_new(true).open(&temporary) {
            Ok(file) => file,
            Err(e) => {
                forget_temporary(&temporary);
                return Err(write_error(path, &e));
            }
        };
        Ok(AtomicFile { path: target, temporary, file: Some(file) })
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
        let renamed = file.sync_all().and_then(|()| {
            drop(file);
            std::fs::rename(&self.temporary, &self.path)
        });
        if let Err(e) = renamed {
            let _ = std::fs::remove_file(&self.temporary);
            forget_temporary(&self.temporary);
            return Err(write_error(&self.path, &e));
        }
        forget_temporary(&self.temporary);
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
            forget_temporary(&self.temporary);
        }
    }
}

/// The temporary files being written now, for `remove_temporaries`.
fn live_temporaries() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    static LIVE: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());
    // A panic while holding the lock leaves the list usable.
    LIVE.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

fn forget_temporary(temporary: &Path) {
    live_temporaries().retain(|t| t != temporary);
}

/// Removes every temporary file being written (their targets stay as they were), for a process
/// about to end on a signal: the list stays locked, so no write can start a new one after.
pub fn remove_temporaries() {
    let mut live = live_temporaries();
    for temporary in live.drain(..) {
        let _ = std::fs::remove_file(temporary);
    }
    std::mem::forget(live);
}

/// Where writing `path` puts the file: `path`, or the file a symbolic link at `path` points to
/// (followed link by link, so a dangling link's target is created). A folder, device, pipe or
/// socket is refused: renaming a file over it would replace the node (as root, `/dev/null`).
fn output_target(path: &Path) -> Result<PathBuf> {
    // Linux gives up after 40 links (ELOOP); so does this.
    let mut target = path.to_path_buf();
    for _ in 0..40 {
        let metadata = match std::fs::symlink_metadata(&target) {
            Ok(metadata) => metadata,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(target),
            Err(e) => return Err(write_error(path, &e)),
        };
        let kind = metadata.file_type();
        if kind.is_file() {
            return Ok(target);
        }
        if kind.is_dir() {
            return Err(Error::InvalidArgument(format!("{} is a folder, not a file to write", path.display())));
        }
        if !kind.is_symlink() {
            return Err(Error::InvalidArgument(format!(
                "{} is not a regular file (a device, pipe or socket): give a file to write; nothing was written",
                path.display()
            )));
        }
        let link = std::fs::read_link(&target).map_err(|e| write_error(path, &e))?;
        target = match target.parent() {
            Some(folder) if link.is_relative() => folder.join(link),
            _ => link,
        };
    }
    Err(Error::InvalidArgument(format!("{} is a loop of symbolic links, not a file to write", path.display())))
}

/// Removes the temporary files (`.NAME.PID.N.tmp`) in `path`'s folder whose process no longer
/// runs: a writer killed outright (SIGKILL, a crash) cannot remove its own. Once per folder and
/// process, so writing many files into one folder does not list it again for each.
fn remove_stale_temporaries(path: &Path) {
    static SCANNED: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());
    let folder = folder_of(path.parent().unwrap_or(Path::new(""))).to_path_buf();
    {
        let mut scanned = SCANNED.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        if scanned.contains(&folder) {
            return;
        }
        scanned.push(folder.clone());
    }
    let Ok(entries) = std::fs::read_dir(&folder) else { return };
    for entry in entries.flatten() {
        let name = entry.file_name();
        if name.to_str().and_then(temporary_pid).is_some_and(|pid| !process_runs(pid)) {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// The writer's process id in a temporary file's name `.NAME.PID.N.tmp`.
fn temporary_pid(name: &str) -> Option<&str> {
    let rest = name.strip_prefix('.')?.strip_suffix(".tmp")?;
    let (rest, counter) = rest.rsplit_once('.')?;
    let (name, pid) = rest.rsplit_once('.')?;
    let numeric = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    (!name.is_empty() && numeric(pid) && numeric(counter)).then_some(pid)
}

/// Whether process `pid` (decimal) runs on this machine, by its /proc entry; where /proc is
/// missing every process counts as running, so nothing is removed.
fn process_runs(pid: &str) -> bool {
    let proc = Path::new("/proc");
    !proc.join("self").exists() || proc.join(pid).exists()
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
    fn a_symbolic_link_is_written_through() {
        let (dir, path) = old_file("link");
        let link = dir.0.join("link.bin");
        std::os::unix::fs::symlink("out.bin", &link).unwrap();
        write(&link, b"through").unwrap();
        assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
        assert_eq!(std::fs::read(&path).unwrap(), b"through");
        // A dangling link's target is created.
        let dangling = dir.0.join("dangling.bin");
        std::os::unix::fs::symlink("new.bin", &dangling).unwrap();
        write(&dangling, b"new").unwrap();
        assert!(std::fs::symlink_metadata(&dangling).unwrap().file_type().is_symlink());
        assert_eq!(std::fs::read(dir.0.join("new.bin")).unwrap(), b"new");
        assert_eq!(entries(&dir.0), vec!["dangling.bin", "link.bin", "new.bin", "out.bin"]);
        let looped = dir.0.join("loop.bin");
        std::os::unix::fs::symlink("loop.bin", &looped).unwrap();
        assert!(write(&looped, b"x").unwrap_err().to_string().contains("loop of symbolic links"));
    }

    #[test]
    fn devices_and_pipes_are_refused_not_replaced() {
        use std::os::unix::fs::FileTypeExt;
        let scratch = folder("special-out");
        let dir = &scratch.0;
        let fifo = dir.join("pipe.bin");
        assert!(std::process::Command::new("mkfifo").arg(&fifo).status().unwrap().success());
        let null = dir.join("null.bin");
        std::os::unix::fs::symlink("/dev/null", &null).unwrap();
        for path in [&fifo, &null, &PathBuf::from("/dev/null")] {
            let error = write(path, b"x").unwrap_err().to_string();
            assert!(error.contains("is not a regular file (a device, pipe or socket)"), "{error}");
        }
        assert!(std::fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo());
        assert!(std::fs::symlink_metadata(&null).unwrap().file_type().is_symlink());
        assert!(std::fs::metadata("/dev/null").unwrap().file_type().is_char_device());
        assert_eq!(entries(dir), vec!["null.bin", "pipe.bin"]);
    }

    #[test]
    fn a_failed_rename_removes_its_temporary_file() {
        let scratch = folder("rename");
        let path = scratch.0.join("out.bin");
        let mut out = AtomicFile::create(&path).unwrap();
        out.file().write_all(b"new").unwrap();
        // A folder with a file in it appears where the output goes: the rename cannot replace it.
        std::fs::create_dir(&path).unwrap();
        std::fs::write(path.join("inside"), b"").unwrap();
        assert!(out.commit().is_err());
        assert_eq!(entries(&scratch.0), vec!["out.bin"]);
        assert!(path.is_dir());
    }

    #[test]
    fn temporary_files_of_dead_processes_are_removed() {
        // Written by hand: a write lists its folder once per process, so the first write into
        // the folder must come after the leftovers.
        let dir = folder("stale");
        let path = dir.0.join("out.bin");
        std::fs::write(&path, b"old").unwrap();
        // No process has this id (Linux's largest is 4194304); this process runs.
        let dead = ".out.bin.999999999.0.tmp";
        let live = format!(".out.bin.{}.777.tmp", std::process::id());
        let other = ".notes.txt.999999999.tmp";
        for name in [dead, live.as_str(), other] {
            std::fs::write(dir.0.join(name), b"half").unwrap();
        }
        write(&path, b"new").unwrap();
        let mut expected = vec![live, other.to_string(), "out.bin".to_string()];
        expected.sort();
        assert_eq!(entries(&dir.0), expected);
        assert_eq!(temporary_pid(".a.b.obj.12.3.tmp"), Some("12"));
        assert_eq!(temporary_pid(".12.3.tmp"), None);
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
