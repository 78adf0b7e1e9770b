//! Atomic file output: every file the trainer writes goes to a temporary file in the destination's
//! directory and is renamed over the destination only once it is complete and synced, so an error
//! or a crash never leaves a half-written output (the rename is atomic on POSIX file systems).

//!
//! The temporary files of writes in progress are registered, so that a process that must stop
//! at once (a second SIGINT in `lbssd`) can remove them with [`remove_pending`] before exiting.

use std::fs::{self, File};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

static COUNTER: AtomicU64 = AtomicU64::new(0);

/// Temporary files (and [`ScratchDir`]s) created and not yet renamed or removed.
static PENDING: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn register(tmp: &Path) {
    if let Ok(mut p) = PENDING.lock() {
        p.push(tmp.to_path_buf());
    }
}

fn unregister(tmp: &Path) {
    if let Ok(mut p) = PENDING.lock() {
        p.retain(|x| x != tmp);
    }
}

/// Removes every temporary file of a write still in progress and every live [`ScratchDir`]
/// (best effort); for a process about to exit without unwinding.
pub fn remove_pending() {
    if let Ok(p) = PENDING.lock() {
        for tmp in p.iter() {
            if tmp.is_dir() {
                let _ = fs::remove_dir_all(tmp);
            } else {
                let _ = fs::remove_file(tmp);
            }
        }
    }
}

/// A scratch directory (e.g. files handed to a benchmark's Python peer) that is removed with its
/// contents when dropped — on success, on an error and on an interruption — and also by
/// [`remove_pending`] when the process exits without unwinding (a second Ctrl-C in `lbssd`).
#[derive(Debug)]
pub struct ScratchDir {
    path: PathBuf,
}

impl ScratchDir {
    /// Creates `path` (and its parents) and registers it for removal.
    ///
    /// # Errors
    /// The I/O error of creating it.
    pub fn create(path: &Path) -> std::io::Result<Self> {
        fs::create_dir_all(path)?;
        register(path);
        Ok(ScratchDir {
            path: path.to_path_buf(),
        })
    }

    /// The directory.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for ScratchDir {
    fn drop(&mut self) {
        let _ = fs::remove_dir_all(&self.path);
        unregister(&self.path);
    }
}

/// A file written in pieces over time (a log) that appears at its destination only when
/// [`commit`](Self::commit)ted; dropped uncommitted (an error, an interruption), its temporary
/// file is removed and the destination left as it was.
pub struct AtomicFile {
    path: PathBuf,
    tmp: PathBuf,
    out: Option<BufWriter<File>>,
}

impl AtomicFile {
    /// Creates the temporary file next to `path`.
    ///
    /// # Errors
    /// The I/O error of creating it.
    pub fn create(path: &Path) -> std::io::Result<Self> {
        let tmp = temporary_path(path);
        let file = File::options().write(true).create_new(true).open(&tmp)?;
        register(&tmp);
        Ok(Self {
            path: path.to_path_buf(),
            tmp,
            out: Some(BufWriter::new(file)),
        })
    }

    /// The buffered writer of the temporary file.
    pub fn writer(&mut self) -> &mut BufWriter<File> {
        // Only `commit` takes the writer, and it consumes `self`.
        self.out.as_mut().expect("writer present until commit")
    }

    /// Flushes, syncs and renames the file into place.
    ///
    /// # Errors
    /// The I/O error of flushing, syncing or renaming; the temporary file is then removed.
    pub fn commit(mut self) -> std::io::Result<()> {
        let result = (|| {
            let w = self.out.take().expect("writer present until commit");
            let file = w.into_inner().map_err(|e| e.into_error())?;
            file.sync_all()?;
            fs::rename(&self.tmp, &self.path)
        })();
        if result.is_ok() {
            unregister(&self.tmp);
        }
        result
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.out.is_some() || Path::new(&self.tmp).exists() {
            self.out = None;
            let _ = fs::remove_file(&self.tmp);
        }
        unregister(&self.tmp);
    }
}

/// Runs `body` on a buffered temporary file next to `path`, syncs it and renames it to `path`.
/// On any error the temporary file is removed and `path` is left as it was.
///
/// # Errors
/// The I/O error of creating, writing, syncing or renaming the temporary file, or the one `body`
/// returned.
pub fn write_atomic(
    path: &Path,
    body: impl FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let tmp = temporary_path(path);
    let result = (|| {
        let file = File::options().write(true).create_new(true).open(&tmp)?;
        register(&tmp);
        let mut w = BufWriter::new(file);
        body(&mut w)?;
        w.flush()?;
        let file = w.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        fs::rename(&tmp, path)
    })();
    if result.is_err() {
        // Best effort: the temporary may not exist if creating it was what failed.
        let _ = fs::remove_file(&tmp);
    }
    unregister(&tmp);
    result
}

/// [`write_atomic`] for a complete byte buffer.
///
/// # Errors
/// As [`write_atomic`].
pub fn write_bytes_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_atomic(path, |w| w.write_all(bytes))
}

/// `.<name>.<pid>.<n>.tmp` in `path`'s directory: unique per process and call, hidden, and on the
/// same file system as `path` so the final rename cannot cross devices.
fn temporary_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let unique = format!(
        ".{name}.{}.{}.tmp",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    );
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir.join(unique),
        _ => PathBuf::from(unique),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn failed_writes_leave_no_file_and_no_temporary() {
        let _guard = PENDING_TESTS.lock().unwrap_or_else(|e| e.into_inner());
        let dir = std::env::temp_dir().join(format!("lbssd-atomic-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let target = dir.join("out.bin");
        fs::write(&target, b"old").unwrap();
        let err = write_atomic(&target, |w| {
            w.write_all(b"partial")?;
            Err(std::io::Error::other("interrupted"))
        });
        assert!(err.is_err());
        assert_eq!(fs::read(&target).unwrap(), b"old");
        write_bytes_atomic(&target, b"new").unwrap();
        assert_eq!(fs::read(&target).unwrap(), b"new");
        let leftovers: Vec<_> = fs::read_dir(&dir)
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
            .collect();
        assert!(leftovers.is_empty());
        // A streamed file appears only on commit; dropped, it leaves nothing.
        let log = dir.join("log.jsonl");
        let mut f = AtomicFile::create(&log).unwrap();
        f.writer().write_all(b"{}\n").unwrap();
        drop(f);
        assert!(!log.exists());
        let mut f = AtomicFile::create(&log).unwrap();
        f.writer().write_all(b"{}\n").unwrap();
        assert!(!log.exists());
        f.commit().unwrap();
        assert_eq!(fs::read(&log).unwrap(), b"{}\n");
        assert!(PENDING.lock().unwrap().is_empty());
        let leftovers = fs::read_dir(&dir)
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
            .count();
        assert_eq!(leftovers, 0);
        // A destination in a missing directory is an error, not a panic.
        assert!(write_bytes_atomic(&dir.join("missing/x.bin"), b"x").is_err());
        fs::remove_dir_all(&dir).ok();
    }

    /// Serialises the tests that look at the process-wide `PENDING` list.
    static PENDING_TESTS: Mutex<()> = Mutex::new(());

    #[test]
    fn scratch_dirs_are_registered_while_alive_and_removed_on_drop() {
        let _guard = PENDING_TESTS.lock().unwrap_or_else(|e| e.into_inner());
        let base = std::env::temp_dir().join(format!("lbssd-scratch-{}", std::process::id()));
        let a = ScratchDir::create(&base.join("a")).unwrap();
        fs::write(a.path().join("x.bin"), b"123").unwrap();
        let path = a.path().to_path_buf();
        assert!(PENDING.lock().unwrap().contains(&path));
        drop(a);
        assert!(!path.exists());
        assert!(!PENDING.lock().unwrap().contains(&path));
        let _ = fs::remove_dir_all(&base);
    }
}
