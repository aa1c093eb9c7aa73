//! Per-key kernel locks (`flock` through std's `File::lock`): the kernel drops them when the holder
//! exits, however it exits, so a crash never leaves a lock that needs a manual unlock.
//!
//! Lock files may be deleted (by gc, while it holds the lock). A process that opened the file just
//! before it was deleted would then lock an orphaned inode, so after locking we check that the path
//! still names the inode we hold, and start over if not.

use std::fs::{self, File, OpenOptions, TryLockError};
use std::path::{Path, PathBuf};

use crate::error::{io_err, Result};

/// A held lock; released on drop (or by the kernel when the process dies).
#[derive(Debug)]
pub(crate) struct KeyLock {
    file: File,
    path: PathBuf,
}

impl KeyLock {
    /// Take the lock at `path`, waiting while another holds it.
    pub(crate) fn wait(path: &Path) -> Result<KeyLock> {
        loop {
            let file = open(path)?;
            file.lock().map_err(io_err("lock", path))?;
            if still_linked(&file, path) {
                return Ok(KeyLock {
                    file,
                    path: path.to_owned(),
                });
            }
        }
    }

    /// Take the lock at `path` if nobody holds it; `None` if somebody does.
    pub(crate) fn try_take(path: &Path) -> Result<Option<KeyLock>> {
        loop {
            let file = open(path)?;
            match file.try_lock() {
                Ok(()) => {}
                Err(TryLockError::WouldBlock) => return Ok(None),
                Err(TryLockError::Error(e)) => return Err(io_err("lock", path)(e)),
            }
            if still_linked(&file, path) {
                return Ok(Some(KeyLock {
                    file,
                    path: path.to_owned(),
                }));
            }
        }
    }

    /// Delete the lock file while still holding the lock (see the module note).
    pub(crate) fn remove_file(self) {
        let _ = fs::remove_file(&self.path);
        drop(self.file);
    }
}

fn open(path: &Path) -> Result<File> {
    if let Some(dir) = path.parent() {
        fs::create_dir_all(dir).map_err(io_err("create", dir))?;
    }
    OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(path)
        .map_err(io_err("open lock file", path))
}

#[cfg(unix)]
fn still_linked(file: &File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (file.metadata(), fs::metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

#[cfg(not(unix))]
fn still_linked(_file: &File, path: &Path) -> bool {
    path.exists()
}
