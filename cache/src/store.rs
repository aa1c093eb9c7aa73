//! The store: opening one at a root, lookups and the lock protocol around them. A miss hands the
//! caller a [`Writer`] holding the key's lock; where things live on disk is [`crate::layout`]'s,
//! what is at an entry's place is [`crate::place`]'s.

use std::fs;
use std::io;
use std::path::{Path, PathBuf};

use crate::entry::Entry;
use crate::error::{io_err, Error, Result};
use crate::key::{Key, Task};
use crate::layout::{self, LOCKS, OBJECTS, STAGING, TAG, TAG_FILE};
use crate::lock::KeyLock;
use crate::place::{self, Probe};
use crate::stale::stale_names;
use crate::writer::Writer;

/// A content-addressed store rooted at one directory, shared safely by any number of threads and
/// processes (including on other hosts, where the file system honours `flock`).
#[derive(Debug, Clone)]
pub struct Store {
    root: PathBuf,
    engine_version: String,
    verify_hits: bool,
}

/// Result of a blocking lookup.
#[derive(Debug)]
pub enum Lookup {
    /// The entry exists and is complete.
    Hit(Entry),
    /// It does not; the caller holds the key's lock and must compute it through the writer
    /// (dropping the writer without committing releases the key for another process).
    Miss(Writer),
}

/// Result of a non-blocking lookup.
#[derive(Debug)]
pub enum TryLookup {
    /// The entry exists and is complete.
    Hit(Entry),
    /// It does not and nobody is computing it; the caller now does (see [`Lookup::Miss`]).
    Miss(Writer),
    /// Another thread or process is computing it right now.
    InProgress,
}

/// Whether `root` is a folder holding an objects folder of this layout or an older one.
fn holds_a_cache(root: &Path) -> Result<bool> {
    use io::ErrorKind::{NotADirectory, NotFound};
    match fs::metadata(root) {
        Ok(md) if md.is_dir() => Ok(root.join(OBJECTS).is_dir() || !stale_names(root)?.is_empty()),
        Ok(_) => Ok(false),
        Err(e) if matches!(e.kind(), NotFound | NotADirectory) => Ok(false),
        Err(e) => Err(io_err("inspect", root)(e)),
    }
}

impl Store {
    /// Open (creating if needed) the store at `root`; [`Store::open_existing`] only looks.
    pub fn open(root: impl Into<PathBuf>) -> Result<Store> {
        let root = root.into();
        for sub in [OBJECTS, STAGING, LOCKS] {
            let dir = root.join(sub);
            fs::create_dir_all(&dir).map_err(io_err("create", &dir))?;
        }
        let tag = root.join(TAG_FILE);
        match fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tag)
        {
            Ok(mut f) => {
                io::Write::write_all(&mut f, TAG.as_bytes()).map_err(io_err("write", &tag))?;
            }
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => {}
            Err(e) => return Err(io_err("create", &tag)(e)),
        }
        Ok(Store {
            root,
            engine_version: String::new(),
            verify_hits: false,
        })
    }

    /// Open the store at `root` if a cache is there, of this layout or an older one, else `None`
    /// with nothing created: looking must not make a cache where there is none. A cache of
    /// older layouts only is opened too (gaining this layout's folders), so that it can be
    /// listed and collected; one of newer layouts only is none, as this version can use nothing
    /// in it. A root that cannot be inspected is an error, not "no cache".
    pub fn open_existing(root: impl Into<PathBuf>) -> Result<Option<Store>> {
        let root = root.into();
        if holds_a_cache(&root)? {
            Store::open(root).map(Some)
        } else {
            Ok(None)
        }
    }

    /// Record `version` as the engine version in the manifests this store writes.
    #[must_use]
    pub fn with_engine_version(mut self, version: impl Into<String>) -> Store {
        self.engine_version = version.into();
        self
    }

    /// Re-hash every file of an entry before returning it as a hit; a corrupt one is then
    /// quarantined and reported as missing. Off by default: a hit checks the manifest and the
    /// file sizes, and [`Entry::read`] checks the hash of what it reads.
    #[must_use]
    pub fn verify_hits(mut self, on: bool) -> Store {
        self.verify_hits = on;
        self
    }

    /// The store's root directory.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// Where the entry of `key` lives (whether or not it exists).
    pub fn entry_dir(&self, key: &Key) -> PathBuf {
        layout::entry_dir(&self.root, key)
    }

    pub(crate) fn lock_path(&self, key: &Key) -> PathBuf {
        layout::lock_path(&self.root, key)
    }

    /// The complete entry of `key`, if there is one that passes the checks.
    pub fn get(&self, key: &Key) -> Result<Option<Entry>> {
        match self.probe_hit(key)? {
            Probe::Valid(e) => Ok(Some(e)),
            _ => Ok(None),
        }
    }

    /// Look `task` up; if it is missing, wait for its lock and return a writer for it, unless
    /// another process completed it meanwhile (then it is a hit). Asking again for a key whose
    /// writer the same caller still holds waits forever: drop or commit the writer first.
    pub fn get_or_lock(&self, task: &Task) -> Result<Lookup> {
        let key = task.key();
        if let Probe::Valid(e) = self.probe_hit(&key)? {
            return Ok(Lookup::Hit(e));
        }
        let lock = KeyLock::wait(&self.lock_path(&key))?;
        match self.probe_hit(&key)? {
            Probe::Valid(e) => Ok(Lookup::Hit(e)),
            _ => Ok(Lookup::Miss(self.writer(task, key, lock)?)),
        }
    }

    /// Like [`Store::get_or_lock`] but never waits: tells the caller when `task` is in progress.
    pub fn try_get_or_lock(&self, task: &Task) -> Result<TryLookup> {
        let key = task.key();
        if let Probe::Valid(e) = self.probe_hit(&key)? {
            return Ok(TryLookup::Hit(e));
        }
        let Some(lock) = KeyLock::try_take(&self.lock_path(&key))? else {
            return Ok(TryLookup::InProgress);
        };
        match self.probe_hit(&key)? {
            Probe::Valid(e) => Ok(TryLookup::Hit(e)),
            _ => Ok(TryLookup::Miss(self.writer(task, key, lock)?)),
        }
    }

    /// Move the entry of `key` out of the way (into `quarantine-v1/`), so it is treated as missing
    /// and recomputed. Waits for the key's lock. Returns where it went, `None` if there was none.
    pub fn quarantine(&self, key: &Key) -> Result<Option<PathBuf>> {
        let lock = KeyLock::wait(&self.lock_path(key))?;
        let moved = self.quarantine_locked(key);
        drop(lock);
        moved
    }

    /// [`Store::quarantine`] for a caller that holds the key's lock.
    pub(crate) fn quarantine_locked(&self, key: &Key) -> Result<Option<PathBuf>> {
        place::quarantine(&self.root, key)
    }

    /// The writer for a missing `task` whose key's lock the caller now holds.
    fn writer(&self, task: &Task, key: Key, lock: KeyLock) -> Result<Writer> {
        Writer::new(
            self.root.clone(),
            self.engine_version.clone(),
            task.clone(),
            key,
            lock,
        )
    }

    /// Probe, and with `verify_hits` re-hash a valid entry, quarantining it if corrupt.
    fn probe_hit(&self, key: &Key) -> Result<Probe> {
        let p = self.probe(key)?;
        if let (true, Probe::Valid(e)) = (self.verify_hits, &p) {
            if let Err(Error::Corrupt { reason, .. }) = e.verify() {
                // Only the lock holder may move an entry; if someone holds it they replace it.
                if let Some(lock) = KeyLock::try_take(&self.lock_path(key))? {
                    self.quarantine_locked(key)?;
                    drop(lock);
                }
                return Ok(Probe::Invalid(reason));
            }
        }
        Ok(p)
    }

    /// What is at the place of `key` (see [`place::probe`]).
    pub(crate) fn probe(&self, key: &Key) -> Result<Probe> {
        place::probe(&self.root, key)
    }
}
