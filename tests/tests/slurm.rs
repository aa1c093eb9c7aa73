//! The Slurm executor against a real cluster (`.ci/slurm/start` brings up a single-node one):
//! the tiny study through Slurm gives the local executor's summary; a head killed mid-study and
//! started again runs every task exactly once; a task failing in its job is reported with its
//! log. Without a reachable cluster the tests say so and pass, unless `REYNOLDS_REQUIRE_SLURM`
//! is set (CI sets it), where they fail.

mod common;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::{physics_columns, run_in, tiny};

/// Whether a cluster answers here; panics where one is required and none does.
// The skip is said on stderr, where cargo test shows it.
#[allow(clippy::print_stderr)]
fn cluster() -> bool {
    let up = Command::new("sinfo")
        .args(["--noheader", "--format", "%T"])
        .output()
        .is_ok_and(|o| {
            let states = String::from_utf8_lossy(&o.stdout);
            o.status.success()
                && states
                    .lines()
                    .any(|s| ["idle", "mixed", "allocated"].contains(&s.trim()))
        });
    if !up {
        assert!(
            std::env::var_os("REYNOLDS_REQUIRE_SLURM").is_none(),
            "REYNOLDS_REQUIRE_SLURM is set but no Slurm cluster answers `sinfo` (start one with \
             .ci/slurm/start)"
        );
        eprintln!(
            "SKIPPED: no Slurm cluster reachable (`sinfo` found no usable node); \
             run .ci/slurm/start"
        );
    }
    up
}

/// `run_in` on the Slurm executor, polling every half second (the tests' jobs take about one).
fn slurm_run<'a>(cache: &'a Path, results: &'a Path, study: &'a Path) -> Vec<&'a str> {
    let mut a = run_in(cache, results, study);
    a.extend(["--executor", "slurm", "--poll-interval", "0.5"]);
    a
}

/// The journal of the one Slurm run in `cache`: (task key, job id) per line.
fn journal(cache: &Path) -> Vec<(String, String)> {
    let runs: Vec<_> = std::fs::read_dir(cache.join("slurm"))
        .map(|d| d.filter_map(Result::ok).map(|e| e.path()).collect())
        .unwrap_or_default();
    assert!(runs.len() <= 1, "one run folder expected: {runs:?}");
    let Some(run) = runs.first() else {
        return Vec::new();
    };
    let text = std::fs::read_to_string(run.join("journal.tsv")).unwrap_or_default();
    text.lines()
        .filter_map(|l| {
            let f: Vec<&str> = l.split('\t').collect();
            (f.len() == 3).then(|| (f[1].to_owned(), f[2].to_owned()))
        })
        .collect()
}

/// How many jobs of the run in `cache` the queue shows (by the task keys of their comments).
fn queued(cache: &Path) -> usize {
    let keys: Vec<String> = journal(cache).into_iter().map(|(k, _)| k).collect();
    let out = Command::new("squeue")
        .args(["--me", "--noheader", "--format", "%k"])
        .output()
        .expect("squeue runs");
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter(|c| keys.iter().any(|k| k == c.trim()))
        .count()
}

fn summary(results: &Path, study: &str) -> Vec<String> {
    let csv =
        std::fs::read_to_string(results.join(study).join("summary.csv")).expect("summary.csv");
    physics_columns(&csv)
}

#[test]
fn tiny_study_through_slurm_gives_the_local_summary() {
    if !cluster() {
        return;
    }
    let dir = tempfile::tempdir().expect("temp dir");
    let (cache, results) = (dir.path().join("cache"), dir.path().join("results"));
    let out = common::ok_stdout(&slurm_run(&cache, &results, &tiny()));
    let executed = common::executed(&out);
    let (lcache, lresults) = (dir.path().join("lcache"), dir.path().join("lresults"));
    common::ok_stdout(&run_in(&lcache, &lresults, &tiny()));
    assert_eq!(summary(&results, "tiny"), summary(&lresults, "tiny"));
    // One job per executed task, none twice.
    let jobs = journal(&cache);
    assert_eq!(jobs.len(), executed, "{jobs:?}");
    // A second run finds everything cached and submits nothing.
    let again = common::ok_stdout(&slurm_run(&cache, &results, &tiny()));
    assert_eq!(common::executed(&again), 0, "{again}");
    assert_eq!(journal(&cache).len(), executed);
}

/// A one-point study of about 16 tasks, long enough to be caught mid-run.
const SMALL: &str = "name: small\nbase:\n  resolution: 8\n  mach: 0.3\n  time: { end: 1.0 }\n\
                     segments: 0.25\nanalysis:\n  spectra: { from: 0.5, to: 1.0, every: 0.25 }\n";

#[test]
fn head_killed_mid_study_and_restarted_runs_every_task_once() {
    if !cluster() {
        return;
    }
    let dir = tempfile::tempdir().expect("temp dir");
    let study = dir.path().join("small.yaml");
    std::fs::write(&study, SMALL).expect("study");
    let (cache, results) = (dir.path().join("cache"), dir.path().join("results"));
    let args = slurm_run(&cache, &results, &study);
    let mut head = Command::new(common::reynolds_bin())
        .args(&args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("head starts");
    // Kill it once a few tasks were submitted, while a job is queued or running.
    let t0 = Instant::now();
    while journal(&cache).len() < 3 {
        assert!(t0.elapsed() < Duration::from_secs(120), "no submissions");
        assert!(
            head.try_wait().expect("status").is_none(),
            "the head ended too early"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    head.kill().expect("SIGKILL");
    head.wait().expect("reaped");
    let submitted_before = journal(&cache).len();
    let left_running = queued(&cache);
    let second = common::reynolds(&args);
    let err = String::from_utf8_lossy(&second.stderr);
    assert!(second.status.success(), "{err}");
    // Jobs the killed head left in the queue were adopted (a job lives about a second, and the
    // restart takes a fraction of that, so one is almost always left).
    if left_running > 0 {
        assert!(
            err.contains("adopted job"),
            "{left_running} job(s) were queued: {err}"
        );
    }
    let jobs = journal(&cache);
    let mut keys: Vec<&String> = jobs.iter().map(|(k, _)| k).collect();
    keys.sort();
    keys.dedup();
    assert_eq!(
        keys.len(),
        jobs.len(),
        "a task was submitted twice: {jobs:?}"
    );
    assert!(
        jobs.len() > submitted_before,
        "the restarted head submitted the rest"
    );
    // As many jobs as a local run computes tasks, and the same results.
    let (lcache, lresults) = (dir.path().join("lcache"), dir.path().join("lresults"));
    let local = common::ok_stdout(&run_in(&lcache, &lresults, &study));
    assert_eq!(jobs.len(), common::executed(&local), "{err}");
    assert_eq!(summary(&results, "small"), summary(&lresults, "small"));
}

#[test]
fn a_task_failing_in_its_job_is_reported_with_its_log() {
    if !cluster() {
        return;
    }
    let dir = tempfile::tempdir().expect("temp dir");
    let study = dir.path().join("nf.yaml");
    // The timestep collapses (threshold half the initial step, the flow driven from rest).
    std::fs::write(
        &study,
        "name: nf\nbase:\n  resolution: 8\n  mach: 1.0\n  initial: { mach: 0 }\n  \
         driving: { kind: ornstein-uhlenbeck, energy: 0.1 }\n  time: { end: 0.5 }\n  \
         timestep: { collapse_fraction: 0.5 }\n\
         analysis:\n  spectra: { from: 0.25, to: 0.5, every: 0.25 }\n",
    )
    .expect("study");
    let (cache, results) = (dir.path().join("cache"), dir.path().join("results"));
    let out = common::reynolds(&slurm_run(&cache, &results, &study));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("error: 1 task(s) failed"), "{err}");
    assert!(err.contains("timestep collapsed"), "{err}");
    let log = err
        .split("(log: ")
        .nth(1)
        .and_then(|s| s.split(')').next())
        .unwrap_or_else(|| panic!("no log path in {err}"));
    let text = std::fs::read_to_string(log).unwrap_or_else(|e| panic!("log {log}: {e}"));
    assert!(text.contains("timestep collapsed"), "the job's log: {text}");
    // The dependants of the failed task were not submitted: only it and its input ran.
    let jobs = journal(&cache);
    assert_eq!(jobs.len(), 2, "{jobs:?}");
}

#[test]
fn sigterm_cancels_the_runs_jobs_and_a_rerun_finishes() {
    if !cluster() {
        return;
    }
    let dir = tempfile::tempdir().expect("temp dir");
    let study = dir.path().join("small.yaml");
    std::fs::write(&study, SMALL).expect("study");
    let (cache, results) = (dir.path().join("cache"), dir.path().join("results"));
    let args = slurm_run(&cache, &results, &study);
    let head = Command::new(common::reynolds_bin())
        .args(&args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("head starts");
    let t0 = Instant::now();
    while journal(&cache).len() < 2 {
        assert!(t0.elapsed() < Duration::from_secs(120), "no submissions");
        std::thread::sleep(Duration::from_millis(50));
    }
    let kill = Command::new("kill")
        .args(["-TERM", &head.id().to_string()])
        .status()
        .expect("kill runs");
    assert!(kill.success());
    let out = head.wait_with_output().expect("head ends");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{err}");
    // Cancelled jobs leave the queue within Slurm's clean-up (a few seconds here).
    let t1 = Instant::now();
    while queued(&cache) > 0 && t1.elapsed() < Duration::from_secs(30) {
        std::thread::sleep(Duration::from_millis(200));
    }
    assert_eq!(queued(&cache), 0, "the run's jobs were cancelled: {err}");
    assert!(
        err.contains("cancelling 1 Slurm job(s)") || err.contains("cancelling 2 Slurm job(s)"),
        "{err}"
    );
    // The same command finishes the study.
    let again = common::reynolds(&args);
    assert!(
        again.status.success(),
        "{}",
        String::from_utf8_lossy(&again.stderr)
    );
    assert!(results.join("small/summary.csv").is_file());
}

#[test]
fn slurm_options_are_checked_before_anything_runs() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (cache, results, study) = (dir.path().join("cache"), dir.path().join("results"), tiny());
    let mut local = run_in(&cache, &results, &study);
    local.extend(["--partition", "compute"]);
    common::fails_with(
        &local,
        2,
        &["--partition is an option of the Slurm executor"],
    );
    for (flag, value, needle) in [
        ("--time-limit", "2h", "not a Slurm time"),
        (
            "--time-limit",
            "simulation=1:00",
            "unknown task kind 'simulation'",
        ),
        ("--cpus-per-simulation", "0", "at least 1"),
        ("--poll-interval", "0", "between 0.1 and 600"),
    ] {
        let mut a = run_in(&cache, &results, &study);
        a.extend(["--executor", "slurm", flag, value]);
        common::fails_with(&a, 2, &[needle]);
    }
    assert!(!cache.exists(), "nothing was created");
}
