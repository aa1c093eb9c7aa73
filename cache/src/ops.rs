//! Operations on the whole store: `ls`, `verify`, `gc` and `explain`.
//!
//! None of them races with writers: anything that moves or deletes an entry first takes the key's
//! lock without waiting and leaves the entry alone when the lock is held (it is being written or
//! replaced). Entries disappear by a rename out of the objects folder before they are deleted, so a
//! reader never sees an entry with files missing.

use std::collections::{BTreeSet, HashSet};
use std::fmt;
use std::fs;
use std::io;
use std::path::{Path, PathBuf};
use std::time::Duration;

use crate::canon::Canon;
use crate::error::{io_err, Error, Result};
use crate::fsutil::{read_dir_tolerant, remove_any};
use crate::key::{Key, Task, KEY_CONTEXT};
use crate::layout::{unique_suffix, LOCKS, OBJECTS, QUARANTINE, STAGING};
use crate::lock::KeyLock;
use crate::manifest::MANIFEST;
use crate::place::Probe;
use crate::stale::{remove_stale_layouts, stale_layouts, StaleLayout};
use crate::store::Store;

/// One entry as listed by [`Store::ls`].
#[derive(Debug, Clone)]
pub struct EntryInfo {
    /// Its key.
    pub key: Key,
    /// Task kind.
    pub kind: String,
    /// Total size of its files in bytes.
    pub size: u64,
    /// Commit time, seconds since the Unix epoch.
    pub created_unix: u64,
    /// The task's canonical parameters.
    pub params: Canon,
    /// The task's model version.
    pub model_version: String,
}

impl EntryInfo {
    /// Age at `now_unix` (zero if the entry claims to be from the future).
    pub fn age(&self, now_unix: u64) -> Duration {
        Duration::from_secs(now_unix.saturating_sub(self.created_unix))
    }
}

/// Something in the store that is not a valid entry.
#[derive(Debug, Clone)]
pub struct Problem {
    /// The entry folder (or stray item).
    pub path: PathBuf,
    /// What is wrong with it.
    pub reason: String,
    /// Where it was moved, if [`Store::verify`] was asked to quarantine.
    pub quarantined: Option<PathBuf>,
}

/// The result of [`Store::ls`].
#[derive(Debug, Clone, Default)]
pub struct Listing {
    /// Valid entries, sorted by key.
    pub entries: Vec<EntryInfo>,
    /// Items that are not valid entries (run verify).
    pub broken: Vec<Problem>,
    /// Objects folders of older layouts: never read, removed by gc.
    pub stale: Vec<StaleLayout>,
}

/// The result of [`Store::verify`].
#[derive(Debug, Clone, Default)]
pub struct VerifyReport {
    /// Entries whose files were all re-hashed and matched.
    pub ok: usize,
    /// Bytes re-hashed.
    pub bytes: u64,
    /// Entries (or stray items) that did not check out.
    pub problems: Vec<Problem>,
    /// Staging folders left by writers that died (harmless; gc removes them).
    pub stale_staging: usize,
}

impl VerifyReport {
    /// True when every entry checked out.
    pub fn is_clean(&self) -> bool {
        self.problems.is_empty()
    }
}

/// The result of [`Store::gc`].
#[derive(Debug, Clone, Default)]
pub struct GcReport {
    /// Entries removed (or that would be, in a dry run).
    pub removed: Vec<Key>,
    /// Their total size in bytes (stale layouts not included: see `stale`).
    pub freed_bytes: u64,
    /// Entries not removed because their key is locked (being written or replaced).
    pub busy: Vec<Key>,
    /// Stray items, trash and stale staging folders removed (or that would be).
    pub debris: Vec<PathBuf>,
    /// Objects folders of older layouts removed (or that would be), with what they held.
    pub stale: Vec<StaleLayout>,
}

/// The description behind a key, from [`Store::explain`]; `Display` prints it for people.
#[derive(Debug, Clone)]
pub struct Explanation {
    /// The key.
    pub key: Key,
    /// The description stored with it.
    pub task: Task,
}

impl fmt::Display for Explanation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "key:           {}", self.key)?;
        writeln!(f, "kind:          {}", self.task.kind())?;
        writeln!(f, "model version: {}", self.task.model_version())?;
        writeln!(
            f,
            "inputs:{}",
            if self.task.inputs().is_empty() {
                " none"
            } else {
                ""
            }
        )?;
        for (name, key) in self.task.inputs() {
            writeln!(f, "  {name} = {key}")?;
        }
        write!(f, "params: {}", self.task.params().to_pretty())?;
        writeln!(
            f,
            "canonical description (blake3 derive-key \"{KEY_CONTEXT}\" over these bytes):"
        )?;
        writeln!(f, "{}", self.task.canonical_json())
    }
}

enum Item {
    Entry(Key, PathBuf),
    Stray(PathBuf, String),
}

/// Every file under `dir`, as `/`-separated relative names.
fn files_under(dir: &Path, prefix: &str, out: &mut BTreeSet<String>) -> Result<()> {
    for item in read_dir_tolerant(dir)? {
        let name = item.file_name().to_string_lossy().into_owned();
        let name = if prefix.is_empty() {
            name
        } else {
            format!("{prefix}/{name}")
        };
        if item.file_type().is_ok_and(|t| t.is_dir()) {
            files_under(&item.path(), &name, out)?;
        } else {
            out.insert(name);
        }
    }
    Ok(())
}

impl Store {
    fn items(&self) -> Result<Vec<Item>> {
        let mut out = Vec::new();
        for shard in read_dir_tolerant(&self.root().join(OBJECTS))? {
            let sname = shard.file_name().to_string_lossy().into_owned();
            let is_shard = sname.len() == 2 && sname.bytes().all(|b| b.is_ascii_hexdigit());
            if !is_shard || !shard.file_type().is_ok_and(|t| t.is_dir()) {
                out.push(Item::Stray(shard.path(), "not a shard folder".into()));
                continue;
            }
            for item in read_dir_tolerant(&shard.path())? {
                let name = item.file_name().to_string_lossy().into_owned();
                match Key::from_hex(&name) {
                    Ok(k) if k.to_hex() == name && name.starts_with(&sname) => {
                        out.push(Item::Entry(k, item.path()));
                    }
                    _ => out.push(Item::Stray(item.path(), "not named by a key".into())),
                }
            }
        }
        Ok(out)
    }

    /// Keys with an entry folder, unchecked: one directory listing, so a caller with many keys
    /// probes (with [`Store::get`]) only those present. A key committed after the listing is
    /// missed, which costs a lookup later, never a wrong hit.
    pub fn keys(&self) -> Result<std::collections::HashSet<Key>> {
        Ok(self
            .items()?
            .into_iter()
            .filter_map(|item| match item {
                Item::Entry(key, _) => Some(key),
                Item::Stray(..) => None,
            })
            .collect())
    }

    /// All entries with their kind, size, age and parameters, plus anything broken and the
    /// objects folders of older layouts.
    pub fn ls(&self) -> Result<Listing> {
        let mut listing = Listing {
            stale: stale_layouts(self.root())?,
            ..Listing::default()
        };
        for item in self.items()? {
            match item {
                Item::Stray(path, reason) => listing.broken.push(Problem {
                    path,
                    reason,
                    quarantined: None,
                }),
                Item::Entry(key, path) => match self.probe(&key)? {
                    Probe::Missing => {}
                    Probe::Invalid(reason) => listing.broken.push(Problem {
                        path,
                        reason,
                        quarantined: None,
                    }),
                    Probe::Valid(e) => {
                        let m = e.manifest();
                        listing.entries.push(EntryInfo {
                            key,
                            kind: m.task.kind().to_owned(),
                            size: m.size(),
                            created_unix: m.created_unix,
                            params: m.task.params().clone(),
                            model_version: m.task.model_version().to_owned(),
                        });
                    }
                },
            }
        }
        listing.entries.sort_by_key(|e| e.key);
        Ok(listing)
    }

    /// Re-hash every file of every entry and report what does not match its manifest (and files
    /// no manifest lists). With `quarantine`, bad entries are moved to `quarantine-v1/`, so they
    /// are treated as missing and recomputed; entries whose key is locked are left in place.
    /// Older layouts are not checked: nothing reads them (`ls` lists them, `gc` removes them).
    pub fn verify(&self, quarantine: bool) -> Result<VerifyReport> {
        let mut report = VerifyReport::default();
        for item in self.items()? {
            let (key, path) = match item {
                Item::Stray(path, reason) => {
                    report.problems.push(Problem {
                        path,
                        reason,
                        quarantined: None,
                    });
                    continue;
                }
                Item::Entry(key, path) => (key, path),
            };
            let reason = match self.check(&key, &path)? {
                None => continue,
                Some(Ok(bytes)) => {
                    report.ok += 1;
                    report.bytes += bytes;
                    continue;
                }
                Some(Err(reason)) => reason,
            };
            let mut quarantined = None;
            if quarantine {
                if let Some(lock) = KeyLock::try_take(&self.lock_path(&key))? {
                    // Check again under the lock: a writer may have replaced it meanwhile.
                    if matches!(self.check(&key, &path)?, Some(Err(_))) {
                        quarantined = self.quarantine_locked(&key)?;
                    }
                    drop(lock);
                }
            }
            report.problems.push(Problem {
                path,
                reason,
                quarantined,
            });
        }
        for item in read_dir_tolerant(&self.root().join(STAGING))? {
            let name = item.file_name().to_string_lossy().into_owned();
            if self.staging_is_stale(&name)? {
                report.stale_staging += 1;
            }
        }
        Ok(report)
    }

    /// Full check of one entry: `None` if it vanished, else the bytes it holds or why it is bad.
    fn check(&self, key: &Key, path: &Path) -> Result<Option<Result<u64, String>>> {
        let e = match self.probe(key)? {
            Probe::Missing => return Ok(None),
            Probe::Invalid(reason) => return Ok(Some(Err(reason))),
            Probe::Valid(e) => e,
        };
        match e.verify() {
            Err(Error::Corrupt { reason, .. }) => return Ok(Some(Err(reason))),
            Err(other) => return Err(other),
            Ok(()) => {}
        }
        let mut found = BTreeSet::new();
        files_under(path, "", &mut found)?;
        found.remove(MANIFEST);
        for f in &e.manifest().files {
            found.remove(&f.name);
        }
        Ok(Some(match found.first() {
            Some(extra) => Err(format!("{extra} is not in the manifest")),
            None => Ok(e.manifest().size()),
        }))
    }

    /// Is this staging item left by a dead writer (or by an interrupted gc)? Never true for a
    /// folder whose writer is alive: that writer holds the key's lock.
    fn staging_is_stale(&self, name: &str) -> Result<bool> {
        if name.starts_with("trash.") {
            return Ok(true);
        }
        let Some(key) = name.split('.').next().and_then(|h| Key::from_hex(h).ok()) else {
            return Ok(true);
        };
        Ok(KeyLock::try_take(&self.lock_path(&key))?.is_some())
    }

    /// Remove every entry not reachable from `keep` (the given keys and, transitively, the inputs
    /// recorded in their manifests), skipping entries whose key is locked. Also removes the
    /// objects folders of older layouts, stray items, staging folders of dead writers, the
    /// quarantine and unused lock files. With `dry_run` it only reports what it would remove.
    pub fn gc(&self, keep: &HashSet<Key>, dry_run: bool) -> Result<GcReport> {
        let mut reach: HashSet<Key> = HashSet::new();
        let mut todo: Vec<Key> = keep.iter().copied().collect();
        while let Some(k) = todo.pop() {
            if reach.insert(k) {
                if let Probe::Valid(e) = self.probe(&k)? {
                    todo.extend(e.task().inputs().values().copied());
                }
            }
        }
        let mut report = GcReport {
            stale: remove_stale_layouts(self.root(), dry_run)?,
            ..GcReport::default()
        };
        let staging = self.root().join(STAGING);
        for item in self.items()? {
            match item {
                Item::Stray(path, _) => {
                    if !dry_run {
                        remove_any(&path)?;
                    }
                    report.debris.push(path);
                }
                Item::Entry(key, _) if reach.contains(&key) => {}
                Item::Entry(key, path) => {
                    let Some(lock) = KeyLock::try_take(&self.lock_path(&key))? else {
                        report.busy.push(key);
                        continue;
                    };
                    let size = match self.probe(&key)? {
                        Probe::Valid(e) => e.manifest().size(),
                        _ => 0,
                    };
                    if !dry_run {
                        // Rename first: the entry vanishes whole, then is deleted at leisure.
                        let trash = staging.join(format!("trash.{key}.{}", unique_suffix()));
                        match fs::rename(&path, &trash) {
                            Ok(()) => remove_any(&trash)?,
                            Err(e) if e.kind() == io::ErrorKind::NotFound => continue,
                            Err(e) => return Err(io_err("move to trash", &path)(e)),
                        }
                        lock.remove_file();
                    }
                    report.removed.push(key);
                    report.freed_bytes += size;
                }
            }
        }
        for item in read_dir_tolerant(&staging)? {
            let name = item.file_name().to_string_lossy().into_owned();
            if self.staging_is_stale(&name)? {
                if !dry_run {
                    remove_any(&item.path())?;
                }
                report.debris.push(item.path());
            }
        }
        // Quarantined entries are kept only for a look by hand until the next gc.
        for item in read_dir_tolerant(&self.root().join(QUARANTINE))? {
            if !dry_run {
                remove_any(&item.path())?;
            }
            report.debris.push(item.path());
        }
        if !dry_run {
            self.remove_unused_locks()?;
        }
        report.removed.sort();
        Ok(report)
    }

    fn remove_unused_locks(&self) -> Result<()> {
        for shard in read_dir_tolerant(&self.root().join(LOCKS))? {
            for item in read_dir_tolerant(&shard.path())? {
                let name = item.file_name().to_string_lossy().into_owned();
                let Ok(key) = Key::from_hex(&name) else {
                    continue;
                };
                if let Some(lock) = KeyLock::try_take(&item.path())? {
                    if matches!(self.probe(&key)?, Probe::Missing) {
                        lock.remove_file();
                    }
                }
            }
        }
        Ok(())
    }

    /// The key an unambiguous prefix (at least 4 hex characters) or a full key names.
    pub fn resolve(&self, prefix: &str) -> Result<Key> {
        let p = prefix.to_ascii_lowercase();
        if p.len() == 64 {
            return Key::from_hex(&p);
        }
        if p.len() < 4 || p.len() > 64 || !p.bytes().all(|b| b.is_ascii_hexdigit()) {
            return Err(Error::InvalidKey(prefix.to_owned()));
        }
        let shard = self.root().join(OBJECTS).join(&p[..2]);
        let found: Vec<Key> = read_dir_tolerant(&shard)?
            .iter()
            .filter_map(|i| {
                i.file_name()
                    .to_str()
                    .filter(|n| n.starts_with(&p))
                    .map(str::to_owned)
            })
            .filter_map(|n| Key::from_hex(&n).ok())
            .collect();
        match found.as_slice() {
            [] => Err(Error::NotFound(prefix.to_owned())),
            [k] => Ok(*k),
            many => Err(Error::Ambiguous {
                prefix: prefix.to_owned(),
                count: many.len(),
            }),
        }
    }

    /// The canonical description behind a key (or unambiguous key prefix).
    pub fn explain(&self, key_or_prefix: &str) -> Result<Explanation> {
        let key = self.resolve(key_or_prefix)?;
        match self.probe(&key)? {
            Probe::Valid(e) => Ok(Explanation {
                key,
                task: e.task().clone(),
            }),
            Probe::Missing => Err(Error::NotFound(key.to_hex())),
            Probe::Invalid(reason) => Err(Error::Corrupt {
                key: key.to_hex(),
                reason,
            }),
        }
    }
}
