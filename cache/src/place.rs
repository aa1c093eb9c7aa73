//! An entry's place in the objects folder: what is there (nothing, a valid entry, or something
//! that must not be used) and moving what is there out of the way into the quarantine. Both the
//! lookups of the store and the commit of a writer need these, so they are functions of a root
//! and a key rather than of the store, and the writer does not reach back into the store.

use std::fs;
use std::io;
use std::path::{Path, PathBuf};

use crate::entry::Entry;
use crate::error::{io_err, Result};
use crate::fsutil::now_unix;
use crate::key::Key;
use crate::layout::{entry_dir, unique_suffix, QUARANTINE};
use crate::manifest::{Manifest, MANIFEST};

/// What is at an entry's place. (Short-lived and moved once, so the large variant is fine.)
#[allow(clippy::large_enum_variant)]
pub(crate) enum Probe {
    Missing,
    Valid(Entry),
    Invalid(String),
}

/// What is at the place of `key` under `root`: nothing, a valid entry (manifest checks out, files
/// have their recorded sizes) or something that must not be used.
pub(crate) fn probe(root: &Path, key: &Key) -> Result<Probe> {
    let dir = entry_dir(root, key);
    let mpath = dir.join(MANIFEST);
    let text = match fs::read(&mpath) {
        Ok(bytes) => bytes,
        Err(e) if e.kind() == io::ErrorKind::NotFound => {
            return match fs::symlink_metadata(&dir) {
                Ok(_) => Ok(Probe::Invalid(format!("{MANIFEST} is missing"))),
                Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(Probe::Missing),
                Err(e) => Err(io_err("inspect", &dir)(e)),
            };
        }
        Err(e) if e.kind() == io::ErrorKind::NotADirectory => {
            return Ok(Probe::Invalid("not a directory".into()))
        }
        Err(e) => return Err(io_err("read", &mpath)(e)),
    };
    let Ok(text) = String::from_utf8(text) else {
        return Ok(Probe::Invalid(format!("{MANIFEST} is not UTF-8")));
    };
    let manifest = match Manifest::parse(&text, key) {
        Ok(m) => m,
        Err(reason) => return Ok(Probe::Invalid(reason)),
    };
    for f in &manifest.files {
        let path = dir.join(&f.name);
        match fs::symlink_metadata(&path) {
            Ok(md) if md.is_file() && md.len() == f.size => {}
            Ok(md) => {
                let why = format!("{}: {} bytes, manifest says {}", f.name, md.len(), f.size);
                return Ok(Probe::Invalid(why));
            }
            Err(e) if e.kind() == io::ErrorKind::NotFound => {
                return Ok(Probe::Invalid(format!("{} is missing", f.name)))
            }
            Err(e) => return Err(io_err("inspect", &path)(e)),
        }
    }
    Ok(Probe::Valid(Entry::new(dir, manifest)))
}

/// Move the entry of `key` under `root` into `quarantine-v1/`, for a caller that holds the key's
/// lock. Returns where it went, `None` if there was none.
pub(crate) fn quarantine(root: &Path, key: &Key) -> Result<Option<PathBuf>> {
    let dir = entry_dir(root, key);
    let qdir = root.join(QUARANTINE);
    fs::create_dir_all(&qdir).map_err(io_err("create", &qdir))?;
    let to = qdir.join(format!(
        "{}.{}.{}",
        key.to_hex(),
        now_unix(),
        unique_suffix()
    ));
    match fs::rename(&dir, &to) {
        Ok(()) => Ok(Some(to)),
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(io_err("move to quarantine", &dir)(e)),
    }
}
