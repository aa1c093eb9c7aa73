//! The cache on a hostile disk (robustness, item 2): a file system that fills up mid-study, and a
//! cache made read-only, each give a clear error and leave every cached entry intact; a study
//! edited between runs computes only what changed. Needs `mount` (root, or CAP_SYS_ADMIN):
//! skipped with a message where a tmpfs cannot be mounted.

// The skip message is printed by the mount helper, outside a test function.
#![allow(clippy::print_stdout)]

mod common;

use std::path::PathBuf;
use std::process::Command;
use std::sync::{Mutex, MutexGuard};

use common::{assert_clean, executed, ok_stdout, path_str, reynolds, run_in, tiny, tiny_summary};

/// One mount at a time (a forked `mount` holds copies of this process's descriptors).
static ONE_DISK: Mutex<()> = Mutex::new(());

/// A tmpfs of `size`, unmounted on drop.
struct Tmpfs {
    mnt: PathBuf,
    _dir: tempfile::TempDir,
    _one: MutexGuard<'static, ()>,
}

impl Tmpfs {
    fn mount(size: &str) -> Option<Tmpfs> {
        let one = ONE_DISK
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let dir = tempfile::tempdir().expect("temp dir");
        let mnt = dir.path().join("mnt");
        std::fs::create_dir(&mnt).expect("mount point");
        let out = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
            .arg(&mnt)
            .output();
        match out {
            Ok(o) if o.status.success() => Some(Tmpfs {
                mnt,
                _dir: dir,
                _one: one,
            }),
            other => {
                println!("skipped: cannot mount a tmpfs ({other:?})");
                None
            }
        }
    }

    fn remount(&self, options: &str) {
        let ok = Command::new("mount")
            .args(["-o", &format!("remount,{options}")])
            .arg(&self.mnt)
            .status()
            .is_ok_and(|s| s.success());
        assert!(ok, "remount {options}");
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.mnt).status();
    }
}

#[test]
fn a_full_disk_stops_the_run_clearly_and_a_bigger_one_finishes_it() {
    // The tiny study's cache takes about 10 MiB: 2 MiB fills up in its first simulations.
    let Some(disk) = Tmpfs::mount("2m") else {
        return;
    };
    let dir = tempfile::tempdir().expect("temp dir");
    let cache = disk.mnt.join("cache");
    let results = dir.path().join("results");
    let out = reynolds(&run_in(&cache, &results, &tiny()));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("no space left on the device") && err.contains("the cache is unchanged"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    // What was stored is complete and valid.
    assert_clean(&ok_stdout(&[
        "cache",
        "verify",
        "--cache",
        path_str(&cache),
    ]));
    disk.remount("size=64m");
    ok_stdout(&run_in(&cache, &results, &tiny()));
    let reference = dir.path().join("reference");
    ok_stdout(&run_in(&dir.path().join("ref-cache"), &reference, &tiny()));
    assert_eq!(tiny_summary(&results), tiny_summary(&reference));
    assert_clean(&ok_stdout(&[
        "cache",
        "verify",
        "--cache",
        path_str(&cache),
    ]));
}

#[test]
fn a_read_only_cache_serves_what_it_holds_and_refuses_the_rest_clearly() {
    let Some(disk) = Tmpfs::mount("64m") else {
        return;
    };
    let dir = tempfile::tempdir().expect("temp dir");
    let cache = disk.mnt.join("cache");
    let results = dir.path().join("results");
    ok_stdout(&run_in(&cache, &results, &tiny()));
    let want = tiny_summary(&results);
    disk.remount("ro");
    // Everything cached: the run only reads, and writes its results elsewhere.
    let again = ok_stdout(&run_in(&cache, &results, &tiny()));
    assert_eq!(executed(&again), 0, "{again}");
    assert_eq!(tiny_summary(&results), want);
    // A study with a new point needs to write: a clear error, nothing cached lost.
    let text = std::fs::read_to_string(tiny())
        .expect("tiny.yaml")
        .replace("mach: [0.3, 1.0]", "mach: [0.3, 0.6, 1.0]");
    let wider = dir.path().join("tiny.yaml");
    std::fs::write(&wider, text).expect("study");
    let out = reynolds(&run_in(&cache, &results, &wider));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("Read-only file system"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    disk.remount("rw");
    assert_clean(&ok_stdout(&[
        "cache",
        "verify",
        "--cache",
        path_str(&cache),
    ]));
}

#[test]
fn a_study_edited_between_runs_computes_only_what_changed() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (cache, results) = (dir.path().join("cache"), dir.path().join("results"));
    let study = dir.path().join("tiny.yaml");
    let text = std::fs::read_to_string(tiny()).expect("tiny.yaml");
    std::fs::write(&study, &text).expect("study");
    let first = executed(&ok_stdout(&run_in(&cache, &results, &study)));
    // A third Mach number: 4 new points of 12; the 8 old ones are served from the cache.
    std::fs::write(
        &study,
        text.replace("mach: [0.3, 1.0]", "mach: [0.3, 0.6, 1.0]"),
    )
    .expect("edited");
    let second = executed(&ok_stdout(&run_in(&cache, &results, &study)));
    assert!(
        second > 0 && 2 * second <= first + 1,
        "{first} then {second}"
    );
    let rows = std::fs::read_to_string(results.join("tiny/summary.csv")).expect("csv");
    assert_eq!(rows.lines().count(), 1 + 12, "{rows}");
    assert_clean(&ok_stdout(&[
        "cache",
        "verify",
        "--cache",
        path_str(&cache),
    ]));
}
