//! Faults during a sweep (robustness, item 2): `studies/tiny.yaml` killed with SIGKILL at
//! pseudo-random moments, some rounds on one thread or one job, then rerun, ends with the summary
//! of an uninterrupted run and a clean cache; two runs of the same study at once both finish with
//! complete results, every task computed once between them.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

use common::{
    assert_clean, executed, ok_stdout, path_str, reynolds_bin, run_in, tiny, tiny_summary,
};

/// The summary an uninterrupted run of the tiny study writes (physics columns).
fn reference(dir: &Path) -> Vec<String> {
    let (cache, results) = (dir.join("ref-cache"), dir.join("ref-results"));
    ok_stdout(&run_in(&cache, &results, &tiny()));
    tiny_summary(&results)
}

/// Delays in ms from a fixed linear congruential sequence: pseudo-random, the same every run.
fn delays(rounds: usize) -> Vec<u64> {
    let mut x: u64 = 2012;
    (0..rounds)
        .map(|_| {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            // 50 ms to 1.5 s: from inside the first tasks to well into the simulations (the
            // whole study takes a few seconds here).
            50 + (x >> 33) % 1450
        })
        .collect()
}

#[test]
fn sigkill_at_random_moments_then_a_rerun_gives_the_uninterrupted_summary() {
    let dir = tempfile::tempdir().expect("temp dir");
    let want = reference(dir.path());
    let (cache, results) = (dir.path().join("cache"), dir.path().join("results"));
    let study = tiny();
    for (round, ms) in delays(10).into_iter().enumerate() {
        let mut cmd = Command::new(reynolds_bin());
        cmd.args(run_in(&cache, &results, &study))
            .stdout(Stdio::null())
            .stderr(Stdio::null());
        // Every third round on one thread, every fourth with one job: another interleaving.
        if round % 3 == 1 {
            cmd.env("RAYON_NUM_THREADS", "1");
        }
        if round % 4 == 2 {
            cmd.args(["--jobs", "1"]);
        }
        let mut child = cmd.spawn().expect("reynolds runs");
        std::thread::sleep(Duration::from_millis(ms));
        // SIGKILL: no handler runs, whatever the process was doing.
        let _ = child.kill();
        let _ = child.wait();
    }
    let rerun = ok_stdout(&run_in(&cache, &results, &study));
    assert_eq!(tiny_summary(&results), want, "after 10 kills: {rerun}");
    let verify = ok_stdout(&["cache", "verify", "--cache", path_str(&cache)]);
    assert_clean(&verify);
    // The kills left nothing to redo: a further run computes nothing.
    let again = ok_stdout(&run_in(&cache, &results, &study));
    assert_eq!(executed(&again), 0, "{again}");
}

#[test]
fn two_runs_of_one_study_at_once_both_finish_and_share_the_work() {
    let dir = tempfile::tempdir().expect("temp dir");
    let want = reference(dir.path());
    let (cache, results) = (dir.path().join("cache"), dir.path().join("results"));
    let study = tiny();
    let alone = {
        let (c, r) = (
            dir.path().join("alone-cache"),
            dir.path().join("alone-results"),
        );
        executed(&ok_stdout(&run_in(&c, &r, &study)))
    };
    let spawn = || {
        Command::new(reynolds_bin())
            .args(run_in(&cache, &results, &study))
            .output()
    };
    let (a, b) = std::thread::scope(|s| {
        let a = s.spawn(spawn);
        let b = s.spawn(spawn);
        (a.join(), b.join())
    });
    let mut total = 0;
    for out in [a, b] {
        let out = out.expect("thread").expect("reynolds runs");
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{stdout}\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        total += executed(&stdout);
    }
    // The cache's per-key locks: each task computed by one of the two, never both.
    assert_eq!(total, alone, "tasks computed between the two runs");
    assert_eq!(tiny_summary(&results), want);
    let events = std::fs::read(results.join("tiny/events.mcap")).expect("events.mcap");
    assert_eq!(&events[..8], b"\x89MCAP0\r\n", "a complete MCAP file");
    assert_clean(&ok_stdout(&[
        "cache",
        "verify",
        "--cache",
        path_str(&cache),
    ]));
}

/// A simulation that goes numerically wrong (here its timestep collapses: driven from rest, the
/// flow speeds up and the threshold is set at half the initial step) fails its task with the
/// step, the particle and the quantity named; the other point completes, the run exits 1, and
/// report.md lists the failure with that diagnosis and its log.
#[test]
fn a_numerical_fault_fails_its_point_with_a_diagnosis_and_the_sweep_continues() {
    let dir = tempfile::tempdir().expect("temp dir");
    let study = dir.path().join("nf.yaml");
    std::fs::write(
        &study,
        "name: nf\nbase:\n  resolution: 8\n  mach: 1.0\n  initial: { mach: 0 }\n  \
         driving: { kind: ornstein-uhlenbeck, energy: 0.1 }\n  time: { end: 0.5 }\n\
         grid:\n  timestep.collapse_fraction: [0.5, 0.000001]\n\
         analysis:\n  spectra: { from: 0.25, to: 0.5, every: 0.25 }\n",
    )
    .expect("study");
    let (cache, results) = (dir.path().join("cache"), dir.path().join("results"));
    common::fails_with(
        &run_in(&cache, &results, &study),
        1,
        &[
            "error: 1 task(s) failed",
            "timestep collapsed",
            "limited by the courant condition of particle",
            "(log: ",
        ],
    );
    let csv = std::fs::read_to_string(results.join("nf/summary.csv")).expect("summary.csv");
    assert_eq!(csv.lines().count(), 2, "the other point completed: {csv}");
    assert!(csv.contains("collapse_fraction1e-6"), "{csv}");
    let md = std::fs::read_to_string(results.join("nf/report.md")).expect("report.md");
    let row = md
        .lines()
        .find(|l| l.starts_with("| simulate timestep.collapse_fraction0.5"))
        .unwrap_or_else(|| panic!("no failure row in {md}"));
    assert!(row.contains("step ") && row.contains("particle "), "{row}");
    assert!(row.contains("`logs/simulate-"), "{row}");
}

/// The entry folder holding the first `name` found under the cache's objects.
fn entry_with(cache: &Path, name: &str) -> PathBuf {
    let mut stack = vec![cache.join("objects-v2")];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d)
            .expect("cache folder")
            .filter_map(Result::ok)
        {
            let p = e.path();
            if p.join(name).is_file() {
                return p;
            }
            if p.is_dir() {
                stack.push(p);
            }
        }
    }
    panic!("no {name} in the cache");
}

/// Flip one byte of `file` in the entry folder `entry`.
fn flip(entry: &Path, file: &str) {
    let p = entry.join(file);
    let mut bytes = std::fs::read(&p).expect("entry file");
    bytes[5] ^= 1;
    std::fs::write(&p, bytes).expect("corrupted");
}

/// Entries whose bytes no longer match their manifests (a disk fault, a stray edit) are never
/// used: a run that needs one moves it to quarantine and computes it again, whether the
/// results read it (a reynolds.json, a spectrum.json) or a task reads it as its input (the
/// snapshot.bin that spectrum is recomputed from), and ends with the same summary.
#[test]
fn corrupt_entries_are_quarantined_and_recomputed_by_the_next_run() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (cache, results) = (dir.path().join("cache"), dir.path().join("results"));
    let study = tiny();
    ok_stdout(&run_in(&cache, &results, &study));
    let want = tiny_summary(&results);
    flip(&entry_with(&cache, "reynolds.json"), "reynolds.json");
    let spectrum = entry_with(&cache, "spectrum.json");
    flip(&spectrum, "spectrum.json");
    // The snapshot that spectrum reads, named by its manifest's task inputs.
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(spectrum.join("manifest.json")).expect("manifest"))
            .expect("manifest JSON");
    let snap = manifest["task"]["inputs"]["snapshot"]
        .as_str()
        .expect("input key");
    flip(
        &cache.join("objects-v2").join(&snap[..2]).join(snap),
        "snapshot.bin",
    );
    let out = common::reynolds(&run_in(&cache, &results, &study));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    let repaired = err.matches("is corrupt").count();
    assert_eq!(
        repaired, 3,
        "each corrupt entry found and quarantined: {err}"
    );
    assert_eq!(tiny_summary(&results), want);
    let again = ok_stdout(&run_in(&cache, &results, &study));
    assert_eq!(executed(&again), 0, "repaired for good: {again}");
}
