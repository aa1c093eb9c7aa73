//! Small file-system helpers: durable writes, hashing, directory fsync, host name, tolerant
//! listing and removal.

use std::fs::{self, File};
use std::io::{self, Write};
use std::path::Path;

use crate::error::{io_err, Result};

/// Write `bytes` to a new file at `path` and fsync it.
pub(crate) fn write_synced(path: &Path, bytes: &[u8]) -> Result<()> {
    let mut f = File::create(path).map_err(io_err("create", path))?;
    f.write_all(bytes).map_err(io_err("write", path))?;
    f.sync_all().map_err(io_err("fsync", path))
}

/// fsync a file (its data reach the disk even if the writer never did) and return (size, blake3).
pub(crate) fn sync_and_hash(path: &Path) -> Result<(u64, String)> {
    let f = File::open(path).map_err(io_err("open", path))?;
    f.sync_all().map_err(io_err("fsync", path))?;
    hash_open(f, path)
}

/// Size and blake3 of a file.
pub(crate) fn hash_file(path: &Path) -> Result<(u64, String)> {
    let f = File::open(path).map_err(io_err("open", path))?;
    hash_open(f, path)
}

fn hash_open(f: File, path: &Path) -> Result<(u64, String)> {
    let mut h = blake3::Hasher::new();
    h.update_reader(f).map_err(io_err("read", path))?;
    Ok((h.count(), h.finalize().to_hex().to_string()))
}

/// fsync a directory, so renames and creations inside it are durable.
pub(crate) fn sync_dir(path: &Path) -> Result<()> {
    // Opening a directory read-only and calling fsync is the POSIX way; elsewhere it is a no-op.
    #[cfg(unix)]
    {
        let d = File::open(path).map_err(io_err("open", path))?;
        d.sync_all().map_err(io_err("fsync", path))?;
    }
    #[cfg(not(unix))]
    let _ = path;
    Ok(())
}

/// Seconds since the Unix epoch (0 if the clock is before it).
pub(crate) fn now_unix() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0)
}

/// The machine's host name, for the manifest (no libc call needed on Linux).
pub(crate) fn host_name() -> String {
    ["/proc/sys/kernel/hostname", "/etc/hostname"]
        .iter()
        .find_map(|p| fs::read_to_string(p).ok())
        .map(|s| s.trim().to_owned())
        .filter(|s| !s.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "unknown".to_owned())
}

/// Check a file name given for an entry: relative, `/`-separated, no `.`/`..`, not reserved.
pub(crate) fn validate_name(name: &str) -> Result<(), &'static str> {
    if name.is_empty() {
        return Err("empty");
    }
    if name.contains('\\') || name.contains('\0') {
        return Err("backslash or NUL");
    }
    for part in name.split('/') {
        if part.is_empty() || part == "." || part == ".." {
            return Err("must be a relative path without empty, '.' or '..' parts");
        }
        if part.len() > 200 {
            return Err("a path component is longer than 200 bytes");
        }
    }
    if name == crate::manifest::MANIFEST || name == crate::manifest::PARAMS {
        return Err("reserved for the cache itself");
    }
    Ok(())
}

/// The items of `dir`; none if it does not exist.
pub(crate) fn read_dir_tolerant(dir: &Path) -> Result<Vec<fs::DirEntry>> {
    match fs::read_dir(dir) {
        Ok(items) => Ok(items.flatten().collect()),
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(Vec::new()),
        Err(e) => Err(io_err("list", dir)(e)),
    }
}

/// Remove a file or a whole folder; one that is already gone is fine.
pub(crate) fn remove_any(path: &Path) -> Result<()> {
    let r = match fs::symlink_metadata(path) {
        Ok(md) if md.is_dir() => fs::remove_dir_all(path),
        Ok(_) => fs::remove_file(path),
        Err(e) => Err(e),
    };
    match r {
        Err(e) if e.kind() != io::ErrorKind::NotFound => Err(io_err("remove", path)(e)),
        _ => Ok(()),
    }
}
