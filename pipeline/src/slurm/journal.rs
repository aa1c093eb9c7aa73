//! A Slurm run's folder in the cache (`slurm/<run id>/`, on the shared file system the jobs see):
//! the journal of submissions, the points the jobs rebuild the graph from, the failure records
//! the jobs leave and the jobs' logs.
//!
//! The journal is append-only, one line per submission (`unix seconds, task key, job id`, tab
//! separated), each written whole and fsynced before the next task is submitted, so a head killed
//! at any moment leaves at most a torn last line (skipped when read). It is the record of what
//! was submitted; the cache alone says what is done.

use std::collections::HashMap;
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

use reynolds_cache::Key;
use serde::{Deserialize, Serialize};

use crate::study::Point;

/// The folder of one run id.
#[derive(Debug, Clone)]
pub struct RunDir {
    root: PathBuf,
}

/// A job's own account of why its task failed (what the head reports, and the input entry it
/// found corrupt, which the run quarantines and recomputes).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct FailureRecord {
    /// The task's error.
    pub error: String,
    /// The corrupt input, if that is why.
    pub corrupt: Option<Key>,
    /// A signal stopped the task (scancel, the time limit): it may succeed another time.
    #[serde(default)]
    pub interrupted: bool,
}

impl RunDir {
    /// `<cache>/slurm/<run id>/`, created.
    pub fn create(cache_root: &Path, run_id: &str) -> std::io::Result<RunDir> {
        let root = cache_root.join("slurm").join(run_id);
        std::fs::create_dir_all(root.join("logs"))?;
        std::fs::create_dir_all(root.join("failures"))?;
        Ok(RunDir { root })
    }

    /// The run folder a points file lies in (the job's view).
    pub fn of_points(points: &Path) -> Option<RunDir> {
        Some(RunDir {
            root: points.parent()?.to_owned(),
        })
    }

    /// The folder.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// The journal's path.
    pub fn journal(&self) -> PathBuf {
        self.root.join("journal.tsv")
    }

    /// A job's log (`%j`: Slurm puts the job id there).
    pub fn log(&self, kind: &str, key: &Key) -> PathBuf {
        let hex = key.to_hex();
        self.root
            .join("logs")
            .join(format!("{kind}-{}-%j.log", &hex[..16]))
    }

    /// The log of job `id` for that task.
    pub fn job_log(&self, kind: &str, key: &Key, id: &str) -> PathBuf {
        let pattern = self.log(kind, key).display().to_string();
        PathBuf::from(pattern.replace("%j", id))
    }

    fn failure_path(&self, key: &Key) -> PathBuf {
        self.root
            .join("failures")
            .join(format!("{}.json", key.to_hex()))
    }

    /// Write the points a graph is built from (named by their hash, written once, atomically);
    /// returns the file's path.
    pub fn write_points(&self, points: &[Point]) -> std::io::Result<PathBuf> {
        let json = serde_json::to_vec(points).map_err(std::io::Error::other)?;
        let hash = blake3::hash(&json).to_hex();
        let path = self.root.join(format!("points-{}.json", &hash[..16]));
        if !path.exists() {
            write_atomic(&path, &json)?;
        }
        Ok(path)
    }

    /// Record why the task `key` failed (by the job).
    pub fn write_failure(&self, key: &Key, record: &FailureRecord) -> std::io::Result<()> {
        let json = serde_json::to_vec(record).map_err(std::io::Error::other)?;
        write_atomic(&self.failure_path(key), &json)
    }

    /// The job's failure record of `key`, if it left one.
    pub fn failure(&self, key: &Key) -> Option<FailureRecord> {
        let bytes = std::fs::read(self.failure_path(key)).ok()?;
        serde_json::from_slice(&bytes).ok()
    }

    /// Forget an earlier attempt's failure record (before the task is submitted again).
    pub fn clear_failure(&self, key: &Key) {
        let _ = std::fs::remove_file(self.failure_path(key));
    }
}

/// Write `bytes` to `path` by a temporary file renamed over it, fsynced.
fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = path.with_extension(format!("tmp.{}", std::process::id()));
    let mut f = File::create(&tmp)?;
    f.write_all(bytes)?;
    f.sync_all()?;
    std::fs::rename(&tmp, path)
}

/// Read the points a job's graph is built from.
pub fn read_points(path: &Path) -> Result<Vec<Point>, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    serde_json::from_slice(&bytes).map_err(|e| format!("{}: {e}", path.display()))
}

/// The append-only submission journal.
#[derive(Debug)]
pub struct Journal {
    file: File,
    /// Job ids per task key, in submission order (read at open, extended by `record`).
    pub jobs: HashMap<Key, Vec<String>>,
}

impl Journal {
    /// Open (or start) the journal at `path`, reading what earlier heads recorded.
    pub fn open(path: &Path) -> std::io::Result<Journal> {
        let text = std::fs::read_to_string(path).unwrap_or_default();
        let mut jobs: HashMap<Key, Vec<String>> = HashMap::new();
        for (key, id) in text.lines().filter_map(parse_line) {
            jobs.entry(key).or_default().push(id);
        }
        let file = OpenOptions::new().create(true).append(true).open(path)?;
        Ok(Journal { file, jobs })
    }

    /// Record that `key` was submitted as job `id` (written and fsynced before returning).
    pub fn record(&mut self, key: &Key, id: &str) -> std::io::Result<()> {
        let now = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs());
        let line = format!("{now}\t{}\t{id}\n", key.to_hex());
        self.file.write_all(line.as_bytes())?;
        self.file.sync_data()?;
        self.jobs.entry(*key).or_default().push(id.to_owned());
        Ok(())
    }
}

/// One journal line; `None` for a torn or foreign line.
fn parse_line(line: &str) -> Option<(Key, String)> {
    let mut f = line.split('\t');
    let (_time, key, id) = (f.next()?, f.next()?, f.next()?);
    if f.next().is_some() || id.is_empty() || !id.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    Some((Key::from_hex(key).ok()?, id.to_owned()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(byte: u8) -> Key {
        Key::from_hex(&format!("{byte:02x}").repeat(32)).expect("64 hex digits")
    }

    #[test]
    fn journal_survives_a_torn_line_and_reopens() {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("journal.tsv");
        let mut j = Journal::open(&path).expect("open");
        j.record(&key(1), "17").expect("record");
        j.record(&key(2), "18").expect("record");
        j.record(&key(1), "19").expect("record");
        drop(j);
        // A head killed mid-write leaves part of a line.
        let mut f = OpenOptions::new().append(true).open(&path).expect("append");
        f.write_all(b"1765\tabcd").expect("torn line");
        drop(f);
        let j = Journal::open(&path).expect("reopen");
        assert_eq!(j.jobs[&key(1)], ["17", "19"]);
        assert_eq!(j.jobs[&key(2)], ["18"]);
        assert_eq!(j.jobs.len(), 2);
    }

    #[test]
    fn failure_records_round_trip() {
        let dir = tempfile::tempdir().expect("temp dir");
        let run = RunDir::create(dir.path(), "r1").expect("run dir");
        assert_eq!(run.failure(&key(3)), None);
        let rec = FailureRecord {
            error: "step 12: dt collapsed".into(),
            corrupt: Some(key(4)),
            interrupted: false,
        };
        run.write_failure(&key(3), &rec).expect("write");
        assert_eq!(run.failure(&key(3)), Some(rec));
        run.clear_failure(&key(3));
        assert_eq!(run.failure(&key(3)), None);
        let log = run.job_log("simulate", &key(3), "77");
        assert!(
            log.ends_with("logs/simulate-0303030303030303-77.log"),
            "{log:?}"
        );
    }
}
