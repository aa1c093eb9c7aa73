//! A complete entry, as found by a lookup or made by a commit.

use std::fs;
use std::path::{Path, PathBuf};

use crate::error::{io_err, Error, Result};
use crate::fsutil::hash_file;
use crate::key::{Key, Task};
use crate::manifest::{FileRecord, Manifest};

/// A complete cache entry: a folder of files and the manifest that vouches for them.
#[derive(Debug, Clone)]
pub struct Entry {
    dir: PathBuf,
    manifest: Manifest,
}

impl Entry {
    pub(crate) fn new(dir: PathBuf, manifest: Manifest) -> Entry {
        Entry { dir, manifest }
    }

    /// The entry's key.
    pub fn key(&self) -> Key {
        self.manifest.key
    }

    /// The description it was computed from.
    pub fn task(&self) -> &Task {
        &self.manifest.task
    }

    /// Its manifest (files, timings, engine version, host).
    pub fn manifest(&self) -> &Manifest {
        &self.manifest
    }

    /// The folder holding its files (read-only by convention: never write into it).
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    fn record(&self, name: &str) -> Result<&FileRecord> {
        self.manifest
            .files
            .iter()
            .find(|f| f.name == name)
            .ok_or_else(|| Error::NotFound(format!("file {name:?} in entry {}", self.manifest.key)))
    }

    /// Path of one of its files, for readers that open files themselves (no hash check: use
    /// [`Entry::read`] or [`Entry::verify`] for that).
    pub fn path(&self, name: &str) -> Result<PathBuf> {
        self.record(name).map(|f| self.dir.join(&f.name))
    }

    /// The contents of one of its files, checked against the manifest's size and blake3.
    pub fn read(&self, name: &str) -> Result<Vec<u8>> {
        let rec = self.record(name)?;
        let path = self.dir.join(&rec.name);
        let bytes = fs::read(&path).map_err(io_err("read", &path))?;
        let hash = blake3::hash(&bytes).to_hex();
        if bytes.len() as u64 != rec.size || hash.as_str() != rec.blake3 {
            return Err(self.corrupt(format!("{name} does not match its manifest")));
        }
        Ok(bytes)
    }

    /// Re-hash every file; `Err(Error::Corrupt)` names the first that differs.
    pub fn verify(&self) -> Result<()> {
        for rec in &self.manifest.files {
            let path = self.dir.join(&rec.name);
            let (size, hash) = match hash_file(&path) {
                Ok(x) => x,
                Err(Error::Io { source, .. }) if source.kind() == std::io::ErrorKind::NotFound => {
                    return Err(self.corrupt(format!("{} is missing", rec.name)))
                }
                Err(e) => return Err(e),
            };
            if size != rec.size {
                let why = format!("{}: {size} bytes, manifest says {}", rec.name, rec.size);
                return Err(self.corrupt(why));
            }
            if hash != rec.blake3 {
                return Err(self.corrupt(format!("{}: blake3 differs from the manifest", rec.name)));
            }
        }
        Ok(())
    }

    fn corrupt(&self, reason: String) -> Error {
        Error::Corrupt {
            key: self.manifest.key.to_hex(),
            reason,
        }
    }
}
