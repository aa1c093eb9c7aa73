//! Real processes sharing one cache (issue 4, items 3 and 4): exactly one computes a missing key,
//! locks die with their holder, and SIGKILL at random moments never leaves a partial entry.
//!
//! The child processes are this test binary run again with `RC_HELPER` set: only the `helper`
//! test then does anything (in a normal run it returns at once).

mod common;

use std::fs::{self, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, Command};
use std::time::{Duration, Instant};

use common::{children, ok, payload, task};
use reynolds_cache::{Lookup, Store, TryLookup};

const IN_PROGRESS: i32 = 10;
const HIT: i32 = 11;
const MISS: i32 = 12;

/// Not a test: the child process the tests below spawn (this binary re-run with `RC_HELPER`).
#[test]
#[ignore = "the tests' child process; runs only when they spawn it"]
fn helper() {
    let Ok(mode) = std::env::var("RC_HELPER") else {
        return;
    };
    let dir = PathBuf::from(std::env::var("RC_DIR").unwrap_or_default());
    let n: i64 = std::env::var("RC_N")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0);
    let store = ok(Store::open(dir.join("cache")));
    let code = match mode.as_str() {
        "compute" => compute(&store, n, &dir),
        "try" => match ok(store.try_get_or_lock(&task(n))) {
            TryLookup::InProgress => IN_PROGRESS,
            TryLookup::Hit(_) => HIT,
            TryLookup::Miss(_) => MISS,
        },
        "hold" => {
            let Lookup::Miss(w) = ok(store.get_or_lock(&task(n))) else {
                std::process::exit(1)
            };
            ok(w.write("partial", b"half"));
            log(&dir, "holding");
            std::thread::sleep(Duration::from_secs(60));
            1
        }
        "churn" => churn(&store, n),
        "stop-at" => {
            let _ = reynolds_cache::COMMIT_STEP_HOOK.set(stop_at_step);
            let Lookup::Miss(w) = ok(store.get_or_lock(&task(n))) else {
                std::process::exit(1)
            };
            ok(w.write("data.bin", &payload(&task(n), 50_000)));
            ok(w.commit());
            1 // the hook never returns at the chosen step
        }
        _ => 2,
    };
    std::process::exit(code);
}

/// Commit hook of the "stop-at" helper: at step `RC_STEP`, say so and wait to be killed.
fn stop_at_step(step: &str) {
    if std::env::var("RC_STEP").is_ok_and(|s| s == step) {
        log(
            &PathBuf::from(std::env::var("RC_DIR").unwrap_or_default()),
            &format!("at {step}"),
        );
        std::thread::sleep(Duration::from_secs(60));
    }
}

/// Append one line to the shared log (O_APPEND: whole lines from concurrent processes).
fn log(dir: &Path, line: &str) {
    let f = OpenOptions::new()
        .create(true)
        .append(true)
        .open(dir.join("log"));
    let _ = ok(f).write_all(format!("{line}\n").as_bytes());
}

fn compute(store: &Store, n: i64, dir: &Path) -> i32 {
    let t = task(n);
    let slow = |w: reynolds_cache::Writer, what: &str| {
        log(dir, what);
        // Hold the key until the parent has seen the others arrive (no timing guesses).
        let deadline = Instant::now() + Duration::from_secs(20);
        while !dir.join("release").exists() && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(2));
        }
        ok(w.write("data.bin", &payload(&t, 100_000)));
        ok(w.commit());
    };
    let check = |e: reynolds_cache::Entry, what: &str| {
        assert_eq!(ok(e.read("data.bin")), payload(&t, 100_000));
        log(dir, what);
    };
    match ok(store.try_get_or_lock(&t)) {
        TryLookup::Miss(w) => slow(w, "compute"),
        TryLookup::Hit(e) => check(e, "hit"),
        TryLookup::InProgress => {
            log(dir, "wait");
            match ok(store.get_or_lock(&t)) {
                Lookup::Hit(e) => check(e, "hit-after-wait"),
                Lookup::Miss(w) => slow(w, "compute-after-wait"),
            }
        }
    }
    0
}

/// Write entries forever (until killed): several files of varied sizes, some through `create`.
fn churn(store: &Store, seed: i64) -> i32 {
    for i in 0.. {
        let t = task(seed * 1_000_000 + i);
        let Lookup::Miss(w) = ok(store.get_or_lock(&t)) else {
            continue;
        };
        for f in 0..3 {
            let len = 5_000 + ((i * 7919 + f * 104_729) % 50_000) as usize;
            ok(w.write(&format!("part{f}.bin"), &payload(&t, len)));
        }
        let mut file = ok(w.create("stream/tail.bin"));
        for _ in 0..20 {
            ok(file.write_all(&payload(&t, 1024)));
        }
        drop(file);
        ok(w.commit());
    }
    0
}

fn spawn(mode: &str, dir: &Path, n: i64) -> Child {
    spawn_with(mode, dir, n, "")
}

fn spawn_with(mode: &str, dir: &Path, n: i64, step: &str) -> Child {
    let exe = ok(std::env::current_exe());
    let child = Command::new(exe)
        .env("RC_STEP", step)
        .args([
            "helper",
            "--exact",
            "--ignored",
            "--nocapture",
            "--test-threads=1",
        ])
        .env("RC_HELPER", mode)
        .env("RC_DIR", dir)
        .env("RC_N", n.to_string())
        .stdout(std::process::Stdio::null())
        .spawn();
    ok(child)
}

fn log_lines(dir: &Path) -> Vec<String> {
    fs::read_to_string(dir.join("log"))
        .unwrap_or_default()
        .lines()
        .map(str::to_owned)
        .collect()
}

fn wait_for_line(dir: &Path, line: &str) {
    wait_for_count(dir, line, 1);
}

fn wait_for_count(dir: &Path, line: &str, n: usize) {
    let deadline = Instant::now() + Duration::from_secs(20);
    while count(&log_lines(dir), line) < n {
        assert!(
            Instant::now() < deadline,
            "children never logged {line:?} {n} times"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn count(lines: &[String], what: &str) -> usize {
    lines.iter().filter(|l| *l == what).count()
}

#[test]
fn processes_racing_for_a_missing_key_compute_it_once() {
    let dir = ok(tempfile::tempdir());
    // Four at once race for the lock.
    let kids: Vec<_> = (0..4).map(|_| spawn("compute", dir.path(), 1)).collect();
    // One wins the lock; the other three find the key in progress and wait.
    wait_for_count(dir.path(), "wait", 3);
    ok(fs::write(dir.path().join("release"), b""));
    for mut k in kids {
        assert!(ok(k.wait()).success());
    }
    let lines = log_lines(dir.path());
    // A process that found the key in progress logs "wait" and then what it did after waiting.
    assert_eq!(lines.len() - count(&lines, "wait"), 4, "{lines:?}");
    assert_eq!(count(&lines, "compute"), 1, "{lines:?}");
    assert_eq!(count(&lines, "hit-after-wait"), 3, "{lines:?}");
}

#[test]
fn a_process_waits_for_the_one_computing_then_reads() {
    let dir = ok(tempfile::tempdir());
    let mut first = spawn("compute", dir.path(), 2);
    wait_for_line(dir.path(), "compute");
    // Non-blocking callers are told it is in progress.
    let status = ok(spawn("try", dir.path(), 2).wait());
    assert_eq!(status.code(), Some(IN_PROGRESS));
    let waiters: Vec<_> = (0..2).map(|_| spawn("compute", dir.path(), 2)).collect();
    wait_for_count(dir.path(), "wait", 2);
    ok(fs::write(dir.path().join("release"), b""));
    assert!(ok(first.wait()).success());
    for mut w in waiters {
        assert!(ok(w.wait()).success());
    }
    let lines = log_lines(dir.path());
    assert_eq!(
        lines.iter().filter(|l| l.starts_with("compute")).count(),
        1,
        "{lines:?}"
    );
    assert_eq!(count(&lines, "wait"), 2, "{lines:?}");
    assert_eq!(count(&lines, "hit-after-wait"), 2, "{lines:?}");
    assert_eq!(ok(spawn("try", dir.path(), 2).wait()).code(), Some(HIT));
}

#[test]
fn lock_of_a_killed_process_needs_no_manual_unlock() {
    let dir = ok(tempfile::tempdir());
    let mut holder = spawn("hold", dir.path(), 3);
    wait_for_line(dir.path(), "holding");
    let store = ok(Store::open(dir.path().join("cache")));
    assert!(matches!(
        ok(store.try_get_or_lock(&task(3))),
        TryLookup::InProgress
    ));
    ok(holder.kill()); // SIGKILL
    ok(holder.wait());
    let TryLookup::Miss(w) = ok(store.try_get_or_lock(&task(3))) else {
        panic!("the dead holder's lock is still in force")
    };
    ok(w.write("data.bin", b"done"));
    ok(w.commit());
    assert!(
        children(&store.root().join("staging-v1")).is_empty(),
        "dead writer's staging kept"
    );
    assert!(ok(store.verify(false)).is_clean());
}

/// Tiny deterministic generator for kill times (reproducible failures).
fn next(seed: &mut u64) -> u64 {
    *seed ^= *seed << 13;
    *seed ^= *seed >> 7;
    *seed ^= *seed << 17;
    *seed
}

#[test]
fn sigkill_at_random_moments_leaves_only_complete_entries() {
    let dir = ok(tempfile::tempdir());
    let store = ok(Store::open(dir.path().join("cache")));
    let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
    let mut iterations = 0;
    for i in 0..24 {
        let mut child = spawn("churn", dir.path(), i);
        std::thread::sleep(Duration::from_millis(5 + next(&mut seed) % 120));
        ok(child.kill());
        ok(child.wait());
        iterations += 1;

        let report = ok(store.verify(false));
        assert!(report.is_clean(), "iteration {i}: {:?}", report.problems);
        for e in ok(store.ls()).entries {
            let got = ok(store.get(&e.key)).unwrap_or_else(|| panic!("listed but not found"));
            assert_eq!(
                got.manifest().files.len(),
                5,
                "params.json, 3 parts, stream/tail.bin"
            );
        }
    }
    let entries = ok(store.ls()).entries.len();
    assert!(
        entries > 0,
        "no child ever committed: the test did not exercise writes"
    );
    // Each staging folder left behind is a kill that landed inside a write.
    let landed = ok(store.verify(false)).stale_staging;
    assert!(landed > 0, "no kill ever landed inside a write");
    // gc cleans the dead writers' debris without touching entries.
    let all = ok(store.ls()).entries.iter().map(|e| e.key).collect();
    let gc = ok(store.gc(&all, false));
    assert!(gc.removed.is_empty());
    assert!(children(&store.root().join("staging-v1")).is_empty());
    assert_eq!(ok(store.ls()).entries.len(), entries);
    println!("{iterations} kills, {landed} inside a write, {entries} complete entries");
}

#[test]
fn sigkill_at_every_commit_step_leaves_nothing_or_a_complete_entry() {
    let dir = ok(tempfile::tempdir());
    let store = ok(Store::open(dir.path().join("cache")));
    for (n, step) in reynolds_cache::COMMIT_STEPS.iter().enumerate() {
        let n = 500 + n as i64;
        let mut child = spawn_with("stop-at", dir.path(), n, step);
        wait_for_line(dir.path(), &format!("at {step}"));
        ok(child.kill());
        ok(child.wait());
        let report = ok(store.verify(false));
        assert!(report.is_clean(), "killed at {step}: {:?}", report.problems);
        let published = ["renamed", "committed"].contains(step);
        let found = ok(store.get(&task(n).key()));
        assert_eq!(found.is_some(), published, "killed at {step}");
        if let Some(e) = found {
            assert_eq!(ok(e.read("data.bin")), payload(&task(n), 50_000));
        } else {
            // The key is free at once and the next writer completes it.
            let TryLookup::Miss(w) = ok(store.try_get_or_lock(&task(n))) else {
                panic!("{step}")
            };
            ok(w.write("data.bin", b"again"));
            ok(w.commit());
        }
    }
    assert!(ok(store.verify(false)).is_clean());
}
