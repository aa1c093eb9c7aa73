//! The Slurm executor: the DAG stays in this process (the head), which submits each task as a
//! batch job once its inputs are cached, polls the queue once per round for the whole run, and
//! lets the cache, never Slurm's state, decide what is done. Jobs run the hidden subcommand
//! `reynolds exec-task KEY --cache DIR --points FILE` on a cache on a shared file system.
//!
//! - [`cluster`]: what is asked of Slurm (`sbatch`, `squeue`, `scancel`, `sacct`), behind a
//!   trait so the scheduling is tested without a cluster.
//! - [`journal`]: the run's folder in the cache (`slurm/<run id>/`): the journal of submissions,
//!   the points the jobs rebuild the graph from, failure records and job logs.
//! - [`head`]: the loop: submit, poll with back-off, adopt the jobs of an earlier head, retry or
//!   fail vanished jobs, cancel on Ctrl-C or SIGTERM.

pub mod cluster;
pub mod head;
pub mod journal;

#[cfg(test)]
mod tests;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

use crate::graph::Kind;

/// How the run uses the cluster.
#[derive(Debug, Clone)]
pub struct SlurmOptions {
    /// `--partition`.
    pub partition: Option<String>,
    /// `--account`.
    pub account: Option<String>,
    /// `--time` for every kind without a limit of its own.
    pub time_limit: Option<String>,
    /// `--time` per task kind.
    pub time_limits: HashMap<Kind, String>,
    /// Further sbatch arguments, as given.
    pub sbatch_args: Vec<String>,
    /// Submissions again of a task whose job vanished without its entry.
    pub retries: u32,
    /// `--cpus-per-task` of simulations and snapshots (else a whole node, `--exclusive`).
    pub cpus_per_simulation: Option<usize>,
    /// The shortest interval between queue queries (they back off to [`POLL_MAX`]).
    pub poll: Duration,
    /// The run id: jobs are named `reynolds-<run id>`.
    pub run_id: String,
    /// The `reynolds` binary the jobs run (on the shared file system).
    pub exe: PathBuf,
}

/// The longest interval between queue queries.
pub const POLL_MAX: Duration = Duration::from_secs(60);

/// The default first interval between queue queries.
pub const POLL_MIN: Duration = Duration::from_secs(2);

impl SlurmOptions {
    /// The job name of every job of this run.
    pub fn job_name(&self) -> String {
        format!("reynolds-{}", self.run_id)
    }

    /// The sbatch arguments of a task of `kind`: its resources, then the user's.
    pub fn resources(&self, kind: Kind) -> Vec<String> {
        let mut a: Vec<String> = match (kind, self.cpus_per_simulation) {
            (Kind::Simulate | Kind::Snapshot, None) => vec!["--exclusive".into()],
            (Kind::Simulate | Kind::Snapshot, Some(c)) => {
                vec!["--cpus-per-task".into(), c.to_string()]
            }
            // The FFT of a spectrum uses two threads well; the rest is serial.
            (Kind::Spectrum, _) => vec!["--cpus-per-task".into(), "2".into()],
            _ => vec!["--cpus-per-task".into(), "1".into()],
        };
        let time = self.time_limits.get(&kind).or(self.time_limit.as_ref());
        let named = [
            ("--partition", self.partition.as_ref()),
            ("--account", self.account.as_ref()),
            ("--time", time),
        ];
        for (flag, value) in named {
            if let Some(v) = value {
                a.push(flag.into());
                a.push(v.clone());
            }
        }
        a.extend(self.sbatch_args.iter().cloned());
        a
    }
}

/// The run id of a study file: the same for the same study (so a restarted head finds its jobs),
/// different for different files sharing a cache.
pub fn run_id(study: &Path) -> String {
    let path = std::fs::canonicalize(study).unwrap_or_else(|_| study.to_owned());
    let hash = blake3::hash(path.to_string_lossy().as_bytes()).to_hex();
    hash[..12].to_owned()
}

/// A Slurm time limit as sbatch takes it: minutes, `MM:SS`, `HH:MM:SS`, `D-HH`, `D-HH:MM`,
/// `D-HH:MM:SS`, or `UNLIMITED`/`INFINITE`.
pub fn check_time(text: &str) -> Result<(), String> {
    if matches!(text, "UNLIMITED" | "INFINITE" | "unlimited" | "infinite") {
        return Ok(());
    }
    let (days, rest) = match text.split_once('-') {
        Some((d, r)) => (Some(d), r),
        None => (None, text),
    };
    let parts: Vec<&str> = rest.split(':').collect();
    let numeric = |s: &str| !s.is_empty() && s.len() <= 6 && s.bytes().all(|b| b.is_ascii_digit());
    let ok = days.is_none_or(numeric) && parts.iter().all(|p| numeric(p)) && parts.len() <= 3;
    if ok {
        Ok(())
    } else {
        Err(format!(
            "`{text}` is not a Slurm time (minutes, MM:SS, HH:MM:SS or D-HH:MM:SS)"
        ))
    }
}

/// `--time-limit` values: `TIME` for every kind, `KIND=TIME` for one.
pub fn time_limits(values: &[String]) -> Result<(Option<String>, HashMap<Kind, String>), String> {
    let mut all = None;
    let mut per_kind = HashMap::new();
    for v in values {
        match v.split_once('=') {
            Some((kind, time)) => {
                let kind: Kind = kind.parse()?;
                check_time(time)?;
                per_kind.insert(kind, time.to_owned());
            }
            None => {
                check_time(v)?;
                all = Some(v.clone());
            }
        }
    }
    Ok((all, per_kind))
}

#[cfg(test)]
mod option_tests {
    use super::*;

    fn options() -> SlurmOptions {
        SlurmOptions {
            partition: Some("compute".into()),
            account: None,
            time_limit: Some("1:00:00".into()),
            time_limits: HashMap::from([(Kind::Spectrum, "10:00".into())]),
            sbatch_args: vec!["--qos=short".into()],
            retries: 0,
            cpus_per_simulation: None,
            poll: POLL_MIN,
            run_id: "abc".into(),
            exe: "/bin/reynolds".into(),
        }
    }

    #[test]
    fn resources_per_kind() {
        let o = options();
        let sim = o.resources(Kind::Simulate);
        assert_eq!(
            sim,
            [
                "--exclusive",
                "--partition",
                "compute",
                "--time",
                "1:00:00",
                "--qos=short"
            ]
        );
        let spec = o.resources(Kind::Spectrum);
        assert!(
            spec.windows(2).any(|w| w == ["--time", "10:00"]),
            "{spec:?}"
        );
        assert!(spec.windows(2).any(|w| w == ["--cpus-per-task", "2"]));
        let with_cpus = SlurmOptions {
            cpus_per_simulation: Some(16),
            ..o
        };
        assert!(with_cpus
            .resources(Kind::Snapshot)
            .windows(2)
            .any(|w| w == ["--cpus-per-task", "16"]));
        assert_eq!(with_cpus.job_name(), "reynolds-abc");
    }

    #[test]
    fn time_limits_parse_and_refuse() {
        for good in [
            "30",
            "10:00",
            "2:00:00",
            "1-12",
            "1-12:30",
            "1-12:30:00",
            "UNLIMITED",
        ] {
            assert!(check_time(good).is_ok(), "{good}");
        }
        for bad in ["", "1h", "1:2:3:4", "-5", "1-", "a:00", "10:"] {
            assert!(check_time(bad).is_err(), "{bad}");
        }
        let (all, per) = time_limits(&["4:00:00".into(), "reynolds=5".into()]).expect("valid");
        assert_eq!(all.as_deref(), Some("4:00:00"));
        assert_eq!(per[&Kind::Reynolds], "5");
        let err = time_limits(&["simulation=1:00".into()]).expect_err("unknown kind");
        assert!(err.contains("unknown task kind 'simulation'"), "{err}");
    }

    #[test]
    fn run_ids_differ_by_file() {
        let a = run_id(Path::new("studies/tiny.yaml"));
        assert_eq!(a, run_id(Path::new("studies/tiny.yaml")));
        assert_ne!(a, run_id(Path::new("studies/re-vs-mach.yaml")));
        assert_eq!(a.len(), 12);
    }
}
