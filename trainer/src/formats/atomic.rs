//! Atomic file output: every file the trainer writes goes to a temporary file in the destination's
//! directory and is renamed over the destination only once it is complete and synced, so an error
//! or a crash never leaves a half-written output (the rename is atomic on POSIX file systems).
//!
//! A job that writes several files stages them all in a [`Transaction`] and commits them together:
//! either every new file appears or none does, and files that existed before are then left as
//! they were (see [`Transaction::commit`] for the exact guarantee).
//!
//! The temporary files of writes in progress are registered, so that a process that must stop
//! at once (a second SIGINT in `lbssd`) can remove them with [`remove_pending`] before exiting;
//! [`remove_pending`] first waits for a commit in progress to finish or roll back.

use std::fs::{self, File};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

static COUNTER: AtomicU64 = AtomicU64::new(0);

/// Temporary files (and [`ScratchDir`]s) created and not yet renamed or removed.
static PENDING: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// Held by [`Transaction::commit`] while it renames (and, on failure, restores) files, and by
/// [`remove_pending`], so a process exiting at once never stops half-way through a commit.
static COMMIT: Mutex<()> = Mutex::new(());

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

/// Removes every temporary file of a write still in progress (staged [`Transaction`] files
/// included) and every live [`ScratchDir`] (best effort); for a process about to exit without
/// unwinding. A [`Transaction::commit`] in progress on another thread is waited for first (its
/// renames take milliseconds), so its outputs are then either all in place or all rolled back.
pub fn remove_pending() {
    let _commit = COMMIT.lock().unwrap_or_else(|e| e.into_inner());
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

impl AtomicFile {
    /// Flushes and syncs the file and hands over its temporary path and destination (for
    /// [`Transaction::adopt`]); the temporary file stays registered.
    fn into_parts(mut self) -> std::io::Result<(PathBuf, PathBuf)> {
        let w = self.out.take().expect("writer present until commit");
        let synced = w
            .into_inner()
            .map_err(|e| e.into_error())
            .and_then(|file| file.sync_all());
        // On an error, `drop(self)` removes the temporary file.
        synced?;
        let tmp = std::mem::take(&mut self.tmp);
        let path = std::mem::take(&mut self.path);
        Ok((tmp, path))
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.tmp.as_os_str().is_empty() {
            return; // handed over by `into_parts`
        }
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
    let result = write_temporary(&tmp, body).and_then(|()| fs::rename(&tmp, path));
    if result.is_err() {
        // Best effort: the temporary may not exist if creating it was what failed.
        let _ = fs::remove_file(&tmp);
    }
    unregister(&tmp);
    result
}

/// Creates the temporary `tmp` (which must not exist), registers it for [`remove_pending`],
/// writes it with `body`, flushes and syncs it. On error the caller removes and unregisters it.
fn write_temporary(
    tmp: &Path,
    body: impl FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let file = File::options().write(true).create_new(true).open(tmp)?;
    register(tmp);
    let mut w = BufWriter::new(file);
    body(&mut w)?;
    w.flush()?;
    let file = w.into_inner().map_err(|e| e.into_error())?;
    file.sync_all()
}

/// [`write_atomic`] for a complete byte buffer.
///
/// # Errors
/// As [`write_atomic`].
pub fn write_bytes_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_atomic(path, |w| w.write_all(bytes))
}

/// Why [`Transaction::commit`] failed. Either way no new output is in place and every file that
/// existed before is back (except as [`CommitError::Io`] says).
#[derive(Debug, thiserror::Error)]
pub enum CommitError {
    /// [`crate::geometry::interrupt::request`] was called (SIGINT in `lbssd`) before the first rename:
    /// nothing was committed.
    #[error("interrupted before the outputs were put in place")]
    Interrupted,
    /// Renaming `path` into place (or setting aside the file it replaces) failed; the renames
    /// already done were undone. In the unlikely case that an undo failed too, the message names
    /// the file that keeps the previous contents.
    #[error("{}: {source}", path.display())]
    Io {
        /// The destination that could not be written.
        path: PathBuf,
        /// Why (with the rollback's own failures appended, if any).
        source: std::io::Error,
    },
}

impl From<CommitError> for std::io::Error {
    fn from(e: CommitError) -> Self {
        match e {
            CommitError::Interrupted => {
                std::io::Error::new(std::io::ErrorKind::Interrupted, CommitError::Interrupted)
            }
            CommitError::Io { path, source } => {
                std::io::Error::new(source.kind(), format!("{}: {source}", path.display()))
            }
        }
    }
}

/// One staged output: its complete, synced temporary file and its destination.
#[derive(Debug)]
struct StagedFile {
    tmp: PathBuf,
    dest: PathBuf,
}

/// How a destination that already existed was kept during a commit.
enum Previous {
    /// There was nothing at the destination (or a directory, which the rename then refuses).
    None,
    /// A hard link to the old file (the destination itself stays in place until the rename).
    Linked(PathBuf),
    /// The old file renamed aside (a file system without hard links).
    Moved(PathBuf),
}

/// A set of output files that appear together or not at all: each file is written in full to a
/// hidden temporary sibling of its destination ([`write`](Self::write)), and only
/// [`commit`](Self::commit) renames them all into place.
///
/// - Dropped without a commit (an error, an interruption, a panic), the transaction removes its
///   temporary files and the directories [`create_dir_all`](Self::create_dir_all) made (when
///   empty); nothing the user had is touched.
/// - A commit that fails part-way undoes the renames already done: new files are removed and
///   files that existed before are restored from a hard link (or a renamed-aside copy) taken just
///   before each rename.
/// - Staged files are registered like every other write in progress, so [`remove_pending`]
///   (a second Ctrl-C in `lbssd`) removes them too; it waits for a commit in progress.
///
/// ```
/// use lbssd_trainer::formats::atomic::Transaction;
/// let dir = std::env::temp_dir().join(format!("lbssd-doc-tx-{}", std::process::id()));
/// let mut tx = Transaction::new();
/// tx.create_dir_all(&dir).unwrap();
/// tx.write_bytes(&dir.join("a.txt"), b"a").unwrap();
/// tx.write_bytes(&dir.join("b.txt"), b"b").unwrap();
/// assert!(!dir.join("a.txt").exists()); // nothing is visible before the commit
/// tx.commit().unwrap();
/// assert_eq!(std::fs::read(dir.join("b.txt")).unwrap(), b"b");
/// # std::fs::remove_dir_all(&dir).unwrap();
/// ```
#[derive(Debug, Default)]
#[must_use = "staged outputs appear only when the transaction is committed"]
pub struct Transaction {
    files: Vec<StagedFile>,
    /// Directories this transaction created.
    created_dirs: Vec<PathBuf>,
}

impl Transaction {
    /// An empty transaction.
    pub fn new() -> Self {
        Self::default()
    }

    /// Creates `dir` and its missing parents now (staged files need their directory), and
    /// remembers which ones it created so a transaction dropped without a commit removes them
    /// again if they are still empty.
    ///
    /// # Errors
    /// The I/O error of creating them.
    pub fn create_dir_all(&mut self, dir: &Path) -> std::io::Result<()> {
        let mut missing = Vec::new();
        let mut d = Some(dir);
        while let Some(p) = d.filter(|p| !p.as_os_str().is_empty()) {
            if fs::symlink_metadata(p).is_ok() {
                break;
            }
            missing.push(p.to_path_buf());
            d = p.parent();
        }
        fs::create_dir_all(dir)?;
        self.created_dirs.extend(missing);
        Ok(())
    }

    /// Stages `path`: runs `body` on a buffered temporary file next to it, flushes and syncs it.
    /// The destination is not touched until [`commit`](Self::commit). On an error the temporary
    /// file is removed and the rest of the transaction stays as it was.
    ///
    /// # Errors
    /// `InvalidInput` if `path` is already staged in this transaction; the I/O error of
    /// creating, writing or syncing the temporary file, or the one `body` returned.
    pub fn write(
        &mut self,
        path: &Path,
        body: impl FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
    ) -> std::io::Result<()> {
        if self.files.iter().any(|f| f.dest == path) {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                format!("{} is staged twice", path.display()),
            ));
        }
        let tmp = temporary_path(path);
        let result = write_temporary(&tmp, body);
        match result {
            Ok(()) => {
                self.files.push(StagedFile {
                    tmp,
                    dest: path.to_path_buf(),
                });
                Ok(())
            }
            Err(e) => {
                let _ = fs::remove_file(&tmp);
                unregister(&tmp);
                Err(e)
            }
        }
    }

    /// [`write`](Self::write) for a complete byte buffer.
    ///
    /// # Errors
    /// As [`write`](Self::write).
    pub fn write_bytes(&mut self, path: &Path, bytes: &[u8]) -> std::io::Result<()> {
        self.write(path, |w| w.write_all(bytes))
    }

    /// Takes over a file written in pieces (a training log): it is flushed and synced now and
    /// renamed into place with the other files on commit.
    ///
    /// # Errors
    /// `InvalidInput` if its destination is already staged; the I/O error of flushing or
    /// syncing it (its temporary file is then removed).
    pub fn adopt(&mut self, file: AtomicFile) -> std::io::Result<()> {
        if self.files.iter().any(|f| f.dest == file.path) {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                format!("{} is staged twice", file.path.display()),
            ));
        }
        let (tmp, dest) = file.into_parts()?;
        self.files.push(StagedFile { tmp, dest });
        Ok(())
    }

    /// The destinations staged so far, in staging order.
    pub fn paths(&self) -> impl Iterator<Item = &Path> {
        self.files.iter().map(|f| f.dest.as_path())
    }

    /// Whether nothing is staged.
    pub fn is_empty(&self) -> bool {
        self.files.is_empty()
    }

    /// Renames every staged file into place, in staging order, and returns the destinations.
    ///
    /// Before replacing an existing file, the commit keeps it under a hard link (or, where the
    /// file system has none, renames it aside) named `.<name>.<pid>.<n>.old.tmp`; these are
    /// removed once every rename succeeded. If a rename fails, the ones already done are undone
    /// (the old files renamed back, new ones removed), the remaining temporary files are removed
    /// and the error names the destination. Nothing is renamed when
    /// [`crate::geometry::interrupt::request`] was called before the commit started. Each destination
    /// changes in one atomic rename, so a reader sees the old or the new file, never a mix; the
    /// set as a whole is all-or-nothing for this process's outcome, not for a reader watching
    /// the renames (they take microseconds). A power failure during the commit can leave
    /// `*.old.tmp` copies behind (the commit does not sync the directories).
    ///
    /// # Errors
    /// [`CommitError::Interrupted`]; [`CommitError::Io`].
    pub fn commit(mut self) -> Result<Vec<PathBuf>, CommitError> {
        let _commit = COMMIT.lock().unwrap_or_else(|e| e.into_inner());
        if crate::geometry::interrupt::requested() {
            return Err(CommitError::Interrupted); // `drop` removes the staged files
        }
        let files = std::mem::take(&mut self.files);
        let mut done: Vec<(usize, Previous)> = Vec::new();
        let mut failure = None;
        for (i, f) in files.iter().enumerate() {
            let previous = match set_aside(&f.dest) {
                Ok(p) => p,
                Err(e) => {
                    failure = Some((i, Previous::None, e));
                    break;
                }
            };
            if let Err(e) = fs::rename(&f.tmp, &f.dest) {
                failure = Some((i, previous, e));
                break;
            }
            done.push((i, previous));
        }
        let Some((failed, previous, error)) = failure else {
            for (_, p) in &done {
                if let Previous::Linked(b) | Previous::Moved(b) = p {
                    let _ = fs::remove_file(b);
                }
            }
            for f in &files {
                unregister(&f.tmp);
            }
            self.created_dirs.clear();
            return Ok(files.into_iter().map(|f| f.dest).collect());
        };
        // Roll back: the failed destination first (its rename did not happen), then the others
        // in reverse order.
        let mut kept = Vec::new();
        let mut restore = |dest: &Path, previous: Previous, renamed: bool| match previous {
            Previous::Linked(b) if !renamed => {
                let _ = fs::remove_file(&b);
            }
            Previous::Linked(b) | Previous::Moved(b) => {
                if fs::rename(&b, dest).is_err() {
                    kept.push(format!(
                        "{} keeps the previous {}",
                        b.display(),
                        dest.display()
                    ));
                }
            }
            Previous::None if renamed => {
                let _ = fs::remove_file(dest);
            }
            Previous::None => {}
        };
        restore(&files[failed].dest, previous, false);
        for (i, p) in done.into_iter().rev() {
            restore(&files[i].dest, p, true);
            unregister(&files[i].tmp);
        }
        // The temporary files not renamed are removed by `drop`.
        self.files = files
            .into_iter()
            .enumerate()
            .filter(|(i, _)| *i >= failed)
            .map(|(_, f)| f)
            .collect();
        let dest = self.files[0].dest.clone();
        let source = if kept.is_empty() {
            error
        } else {
            std::io::Error::new(
                error.kind(),
                format!("{error}; rollback incomplete: {}", kept.join(", ")),
            )
        };
        Err(CommitError::Io { path: dest, source })
    }
}

/// Keeps the file at `dest`, if any, before it is replaced: a hard link, or the file renamed
/// aside where hard links are not supported. A directory (or nothing) is left alone.
fn set_aside(dest: &Path) -> std::io::Result<Previous> {
    match fs::symlink_metadata(dest) {
        Ok(md) if !md.is_dir() => {
            let backup = sibling(dest, "old.tmp");
            if fs::hard_link(dest, &backup).is_ok() {
                Ok(Previous::Linked(backup))
            } else {
                fs::rename(dest, &backup)?;
                Ok(Previous::Moved(backup))
            }
        }
        _ => Ok(Previous::None),
    }
}

impl Drop for Transaction {
    fn drop(&mut self) {
        for f in &self.files {
            let _ = fs::remove_file(&f.tmp);
            unregister(&f.tmp);
        }
        // Deepest first, so a parent made by an earlier call goes after its children.
        self.created_dirs
            .sort_by_key(|d| std::cmp::Reverse(d.components().count()));
        for d in &self.created_dirs {
            let _ = fs::remove_dir(d); // only if empty
        }
    }
}

/// `.<name>.<pid>.<n>.tmp` in `path`'s directory: unique per process and call, hidden, and on the
/// same file system as `path` so the final rename cannot cross devices.
fn temporary_path(path: &Path) -> PathBuf {
    sibling(path, "tmp")
}

/// `.<name>.<pid>.<n>.<suffix>` next to `path` (see [`temporary_path`]).
fn sibling(path: &Path, suffix: &str) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let unique = format!(
        ".{name}.{}.{}.{suffix}",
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

    /// Names in `dir` (not recursive), sorted.
    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    fn fresh(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("lbssd-tx-{name}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn a_failed_commit_restores_what_was_there_and_adds_nothing() {
        let _guard = PENDING_TESTS.lock().unwrap_or_else(|e| e.into_inner());
        let dir = fresh("rollback");
        fs::write(dir.join("a.txt"), b"old a").unwrap();
        fs::write(dir.join("keep.txt"), b"untouched").unwrap();
        let mut tx = Transaction::new();
        tx.write_bytes(&dir.join("a.txt"), b"new a").unwrap();
        tx.write_bytes(&dir.join("b.txt"), b"new b").unwrap();
        tx.create_dir_all(&dir.join("sub/deeper")).unwrap();
        tx.write_bytes(&dir.join("sub/deeper/c.txt"), b"new c")
            .unwrap();
        // The last destination becomes a non-empty directory after staging: its rename fails.
        fs::create_dir_all(dir.join("d.txt/inside")).unwrap();
        tx.write_bytes(&dir.join("d.txt"), b"new d").unwrap();
        let pending = PENDING
            .lock()
            .unwrap()
            .iter()
            .filter(|p| p.starts_with(&dir))
            .count();
        assert_eq!(pending, 4);
        assert!(!dir.join("b.txt").exists(), "visible before the commit");
        let err = tx.commit().unwrap_err();
        assert!(
            matches!(&err, CommitError::Io { path, .. } if path.ends_with("d.txt")),
            "{err:?}"
        );
        assert_eq!(fs::read(dir.join("a.txt")).unwrap(), b"old a");
        assert_eq!(fs::read(dir.join("keep.txt")).unwrap(), b"untouched");
        // No new file, no temporary or backup file, and the directories it made are gone.
        assert_eq!(names(&dir), ["a.txt", "d.txt", "keep.txt"]);
        assert_eq!(names(&dir.join("d.txt")), ["inside"]);
        assert!(!PENDING.lock().unwrap().iter().any(|p| p.starts_with(&dir)));
        // The same set commits once the obstacle is gone, replacing the old file.
        fs::remove_dir_all(dir.join("d.txt")).unwrap();
        let mut tx = Transaction::new();
        for (name, text) in [("a.txt", "new a"), ("b.txt", "new b"), ("d.txt", "new d")] {
            tx.write_bytes(&dir.join(name), text.as_bytes()).unwrap();
        }
        let paths = tx.commit().unwrap();
        assert_eq!(paths.len(), 3);
        assert_eq!(fs::read(dir.join("a.txt")).unwrap(), b"new a");
        assert_eq!(names(&dir), ["a.txt", "b.txt", "d.txt", "keep.txt"]);
        fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn a_dropped_or_failing_transaction_leaves_nothing() {
        let _guard = PENDING_TESTS.lock().unwrap_or_else(|e| e.into_inner());
        let dir = fresh("drop");
        fs::write(dir.join("a.txt"), b"old").unwrap();
        let mut tx = Transaction::new();
        tx.create_dir_all(&dir.join("made")).unwrap();
        tx.write_bytes(&dir.join("made/x.bin"), b"x").unwrap();
        tx.write_bytes(&dir.join("a.txt"), b"new").unwrap();
        // A body that fails leaves the rest staged and its own temporary removed.
        let err = tx.write(&dir.join("c.txt"), |w| {
            w.write_all(b"partial")?;
            Err(std::io::Error::other("disk full"))
        });
        assert!(err.is_err());
        // A destination staged twice is refused.
        assert_eq!(
            tx.write_bytes(&dir.join("a.txt"), b"again")
                .unwrap_err()
                .kind(),
            std::io::ErrorKind::InvalidInput
        );
        // A log written in pieces joins the set.
        let mut log = AtomicFile::create(&dir.join("log.jsonl")).unwrap();
        log.writer().write_all(b"{}\n").unwrap();
        tx.adopt(log).unwrap();
        assert_eq!(tx.paths().count(), 3);
        drop(tx);
        assert_eq!(names(&dir), ["a.txt"]);
        assert_eq!(fs::read(dir.join("a.txt")).unwrap(), b"old");
        assert!(!PENDING.lock().unwrap().iter().any(|p| p.starts_with(&dir)));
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
