//! Writing an entry: files go into a private staging folder, everything is fsynced, the manifest is
//! written last, and one rename publishes the whole folder. A crash at any point leaves at most a
//! staging folder, which nobody reads and the next writer of the key (or gc) removes. The writer
//! is given the store's root and engine version rather than the store, and finds its way on disk
//! through [`crate::layout`] and [`crate::place`], so the store depends on it and not back.

use std::fs::{self, File};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::entry::Entry;
use crate::error::{io_err, Error, Result};
use crate::fsutil::{host_name, now_unix, sync_and_hash, sync_dir, validate_name, write_synced};
use crate::key::{Key, Task};
use crate::layout::{entry_dir, unique_suffix, STAGING};
use crate::lock::KeyLock;
use crate::manifest::{FileRecord, Manifest, MANIFEST, PARAMS};
use crate::place::{self, Probe};

/// Test hook, not API: called with the name of each step of a commit as it is reached, so the
/// crash tests can kill a process at every step boundary (random kills rarely hit the short ones).
#[doc(hidden)]
pub static COMMIT_STEP_HOOK: std::sync::OnceLock<fn(&str)> = std::sync::OnceLock::new();

fn step(name: &str) {
    if let Some(hook) = COMMIT_STEP_HOOK.get() {
        hook(name);
    }
}

/// Steps of a commit in order (the names [`COMMIT_STEP_HOOK`] is called with).
#[doc(hidden)]
pub const COMMIT_STEPS: [&str; 6] = [
    "collected",
    "synced",
    "manifest-written",
    "dirs-synced",
    "renamed",
    "committed",
];

/// The right and the means to compute one entry: holds the key's lock and a staging folder.
/// Dropping it without [`Writer::commit`] discards the staging folder and releases the key.
#[derive(Debug)]
pub struct Writer {
    root: PathBuf,
    engine_version: String,
    task: Task,
    key: Key,
    dir: PathBuf,
    started: Instant,
    cpu_seconds: Option<f64>,
    done: bool,
    // Declared last so it is released after the staging folder is cleaned up in `drop`.
    _lock: KeyLock,
}

impl Writer {
    pub(crate) fn new(
        root: PathBuf,
        engine_version: String,
        task: Task,
        key: Key,
        lock: KeyLock,
    ) -> Result<Writer> {
        let staging = root.join(STAGING);
        remove_stale_staging(&staging, &key);
        let dir = staging.join(format!("{}.{}", key.to_hex(), unique_suffix()));
        fs::create_dir_all(&dir).map_err(io_err("create", &dir))?;
        let started = Instant::now();
        Ok(Writer {
            root,
            engine_version,
            task,
            key,
            dir,
            started,
            cpu_seconds: None,
            done: false,
            _lock: lock,
        })
    }

    /// The key being computed.
    pub fn key(&self) -> Key {
        self.key
    }

    /// The task being computed.
    pub fn task(&self) -> &Task {
        &self.task
    }

    /// The staging folder (files may be written here directly through [`Writer::path`]).
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Where to write the file `name` (`/`-separated; parent folders are created), for code
    /// that writes files itself. The commit fsyncs and hashes whatever is there.
    pub fn path(&self, name: &str) -> Result<PathBuf> {
        validate_name(name).map_err(|reason| Error::InvalidName {
            name: name.to_owned(),
            reason,
        })?;
        let path = self.dir.join(name);
        if let Some(parent) = path.parent() {
            fs::create_dir_all(parent).map_err(io_err("create", parent))?;
        }
        Ok(path)
    }

    /// Create the file `name` for writing.
    pub fn create(&self, name: &str) -> Result<File> {
        let path = self.path(name)?;
        File::create(&path).map_err(io_err("create", &path))
    }

    /// Write the whole file `name`.
    pub fn write(&self, name: &str, bytes: &[u8]) -> Result<()> {
        let path = self.path(name)?;
        write_synced(&path, bytes)
    }

    /// Write the file `name` by streaming into it through a buffer, for a file too large to
    /// hold whole in memory beside what it is made from (a simulation's state). The commit
    /// fsyncs it; an error (a full disk) leaves the entry unpublished, as for [`Self::write`].
    pub fn write_with(
        &self,
        name: &str,
        fill: impl FnOnce(&mut BufWriter<File>) -> io::Result<()>,
    ) -> Result<()> {
        let path = self.path(name)?;
        let file = File::create(&path).map_err(io_err("create", &path))?;
        let mut out = BufWriter::with_capacity(1 << 20, file);
        fill(&mut out).map_err(io_err("write", &path))?;
        out.flush().map_err(io_err("write", &path))
    }

    /// Record the CPU seconds the computation took (wall time is measured by the writer).
    pub fn set_cpu_seconds(&mut self, seconds: f64) {
        self.cpu_seconds = Some(seconds);
    }

    /// Publish the entry: fsync and hash every file, write `params.json` and then the manifest,
    /// and rename the folder into place. On error nothing is published.
    pub fn commit(mut self) -> Result<Entry> {
        let mut names = Vec::new();
        let mut dirs = vec![self.dir.clone()];
        collect(&self.dir, "", &mut names, &mut dirs)?;
        step("collected");
        write_synced(
            &self.dir.join(PARAMS),
            self.task.params().to_pretty().as_bytes(),
        )?;
        names.push(PARAMS.to_owned());
        names.sort();
        let mut files = Vec::with_capacity(names.len());
        for name in names {
            let (size, blake3) = sync_and_hash(&self.dir.join(&name))?;
            files.push(FileRecord { name, size, blake3 });
        }
        step("synced");
        let manifest = Manifest {
            key: self.key,
            task: self.task.clone(),
            files,
            created_unix: now_unix(),
            wall_seconds: self.started.elapsed().as_secs_f64(),
            cpu_seconds: self.cpu_seconds,
            engine_version: self.engine_version.clone(),
            host: host_name(),
        };
        write_synced(&self.dir.join(MANIFEST), manifest.render().as_bytes())?;
        step("manifest-written");
        for d in dirs.iter().rev() {
            sync_dir(d)?;
        }
        step("dirs-synced");

        let target = entry_dir(&self.root, &self.key);
        let shard = target.parent().unwrap_or(&self.root);
        if !shard.is_dir() {
            fs::create_dir_all(shard).map_err(io_err("create", shard))?;
            if let Some(objects) = shard.parent() {
                sync_dir(objects)?;
            }
        }
        match place::probe(&self.root, &self.key)? {
            Probe::Missing => {}
            // Not reachable while everyone takes the lock, but a present good entry wins.
            Probe::Valid(existing) => return Ok(existing),
            Probe::Invalid(_) => {
                place::quarantine(&self.root, &self.key)?;
            }
        }
        fs::rename(&self.dir, &target).map_err(io_err("rename into place", &target))?;
        self.done = true;
        step("renamed");
        sync_dir(shard)?;
        step("committed");
        Ok(Entry::new(target, manifest))
    }
}

impl Drop for Writer {
    fn drop(&mut self) {
        if !self.done {
            // Best effort: a folder left behind is removed by the next writer of the key or gc.
            let _ = fs::remove_dir_all(&self.dir);
        }
    }
}

/// Walk the staging folder: regular files only, reserved names refused.
fn collect(
    dir: &Path,
    prefix: &str,
    names: &mut Vec<String>,
    dirs: &mut Vec<PathBuf>,
) -> Result<()> {
    for item in fs::read_dir(dir).map_err(io_err("list", dir))? {
        let item = item.map_err(io_err("list", dir))?;
        let path = item.path();
        let Some(base) = item.file_name().to_str().map(str::to_owned) else {
            let name = item.file_name().to_string_lossy().into_owned();
            return Err(Error::InvalidName {
                name,
                reason: "not UTF-8",
            });
        };
        let name = if prefix.is_empty() {
            base
        } else {
            format!("{prefix}/{base}")
        };
        validate_name(&name).map_err(|reason| Error::InvalidName {
            name: name.clone(),
            reason,
        })?;
        let kind = item.file_type().map_err(io_err("inspect", &path))?;
        if kind.is_dir() {
            dirs.push(path.clone());
            collect(&path, &name, names, dirs)?;
        } else if kind.is_file() {
            names.push(name);
        } else {
            return Err(Error::InvalidName {
                name,
                reason: "not a regular file or folder",
            });
        }
    }
    Ok(())
}

/// Remove staging folders of `key` left by writers that died: we hold the key's lock, so no live
/// writer owns them.
fn remove_stale_staging(staging: &Path, key: &Key) {
    let prefix = format!("{}.", key.to_hex());
    let Ok(items) = fs::read_dir(staging) else {
        return;
    };
    for item in items.flatten() {
        if item
            .file_name()
            .to_str()
            .is_some_and(|n| n.starts_with(&prefix))
        {
            let _ = fs::remove_dir_all(item.path());
        }
    }
}
