//! The four things the Slurm executor asks of a cluster, behind a trait so the scheduling logic
//! is tested without one: submit a job, list the run's jobs, cancel jobs, and (where accounting
//! exists) the final state of a job that left the queue. [`Slurm`] does them with `sbatch`,
//! `squeue`, `scancel` and `sacct`.

use std::collections::HashMap;
use std::path::PathBuf;
use std::process::Command;

/// One job to submit.
#[derive(Debug, Clone, PartialEq)]
pub struct JobSpec {
    /// `--job-name`: `reynolds-<run id>`, the same for every job of a run.
    pub name: String,
    /// `--comment`: the task key (hex), how a restarted head recognises its jobs.
    pub comment: String,
    /// `--output`: the job's log (stdout and stderr), `%j` standing for the job id.
    pub log: PathBuf,
    /// Resources and the user's options, as sbatch arguments.
    pub args: Vec<String>,
    /// The command the job runs (one shell line, arguments quoted).
    pub command: String,
}

impl JobSpec {
    /// The whole `sbatch` argument list.
    pub fn sbatch_args(&self) -> Vec<String> {
        let mut a = vec![
            "--parsable".to_owned(),
            "--job-name".to_owned(),
            self.name.clone(),
            "--comment".to_owned(),
            self.comment.clone(),
            "--output".to_owned(),
            self.log.display().to_string(),
        ];
        a.extend(self.args.iter().cloned());
        a.push("--wrap".to_owned());
        a.push(self.command.clone());
        a
    }
}

/// A job the queue shows: its id, state (`PENDING`, `RUNNING`, ...) and comment.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct QueuedJob {
    /// The job id.
    pub id: String,
    /// Slurm's state name.
    pub state: String,
    /// The comment it was submitted with (the task key).
    pub comment: String,
}

impl QueuedJob {
    /// Still to run or running (a job shown in a final state has ended).
    pub fn is_live(&self) -> bool {
        !matches!(
            self.state.as_str(),
            "COMPLETED"
                | "FAILED"
                | "CANCELLED"
                | "TIMEOUT"
                | "NODE_FAIL"
                | "OUT_OF_MEMORY"
                | "BOOT_FAIL"
                | "DEADLINE"
                | "PREEMPTED"
        )
    }
}

/// A cluster command that failed.
#[derive(Debug, thiserror::Error)]
#[error("{command}: {why}")]
pub struct ClusterError {
    /// The command (e.g. `sbatch`).
    pub command: String,
    /// Its error or stderr.
    pub why: String,
}

/// What the executor needs of a batch system.
pub trait Cluster {
    /// Submit `job`; returns its id.
    fn submit(&self, job: &JobSpec) -> Result<String, ClusterError>;
    /// The jobs named `name` the queue shows now (one query for the whole run).
    fn queue(&self, name: &str) -> Result<Vec<QueuedJob>, ClusterError>;
    /// Cancel these jobs.
    fn cancel(&self, ids: &[String]) -> Result<(), ClusterError>;
    /// The final state of a job no longer queued, where the cluster keeps accounting.
    fn final_state(&self, id: &str) -> Option<String>;
}

/// The real cluster, through Slurm's commands on the `PATH`.
#[derive(Debug, Default)]
pub struct Slurm;

/// Jobs cancelled per `scancel` call.
const CANCEL_BATCH: usize = 100;

fn run(program: &str, args: &[String]) -> Result<String, ClusterError> {
    let err = |why: String| ClusterError {
        command: program.to_owned(),
        why,
    };
    let out = Command::new(program)
        .args(args)
        .output()
        .map_err(|e| err(e.to_string()))?;
    if !out.status.success() {
        let stderr = String::from_utf8_lossy(&out.stderr);
        return Err(err(format!("{} ({})", stderr.trim(), out.status)));
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

impl Cluster for Slurm {
    fn submit(&self, job: &JobSpec) -> Result<String, ClusterError> {
        let out = run("sbatch", &job.sbatch_args())?;
        parse_parsable(&out).ok_or_else(|| ClusterError {
            command: "sbatch".into(),
            why: format!("no job id in its output {out:?}"),
        })
    }

    fn queue(&self, name: &str) -> Result<Vec<QueuedJob>, ClusterError> {
        let args = ["--me", "--noheader", "--name", name, "--format", "%i|%T|%k"];
        let out = run("squeue", &args.map(str::to_owned))?;
        Ok(parse_queue(&out))
    }

    fn cancel(&self, ids: &[String]) -> Result<(), ClusterError> {
        for batch in ids.chunks(CANCEL_BATCH) {
            run("scancel", batch)?;
        }
        Ok(())
    }

    fn final_state(&self, id: &str) -> Option<String> {
        let args = ["--noheader", "-X", "-P", "-o", "State", "-j", id];
        let out = run("sacct", &args.map(str::to_owned)).ok()?;
        let state = out.lines().next()?.split_whitespace().next()?.to_owned();
        (!state.is_empty()).then_some(state)
    }
}

/// The job id of `sbatch --parsable`'s answer (`id` or `id;cluster`).
pub fn parse_parsable(out: &str) -> Option<String> {
    let id = out.trim().split(';').next()?.trim();
    (!id.is_empty() && id.bytes().all(|b| b.is_ascii_digit() || b == b'_')).then(|| id.to_owned())
}

/// `squeue --format %i|%T|%k` lines; lines that do not parse are skipped.
pub fn parse_queue(out: &str) -> Vec<QueuedJob> {
    out.lines()
        .filter_map(|line| {
            let mut f = line.trim().splitn(3, '|');
            let (id, state, comment) = (f.next()?, f.next()?, f.next()?);
            (!id.is_empty()).then(|| QueuedJob {
                id: id.to_owned(),
                state: state.to_owned(),
                comment: comment.to_owned(),
            })
        })
        .collect()
}

/// The queue by job id.
pub fn by_id(queue: Vec<QueuedJob>) -> HashMap<String, QueuedJob> {
    queue.into_iter().map(|j| (j.id.clone(), j)).collect()
}

/// `s` as one single-quoted shell word.
pub fn shell_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parsable_answers() {
        assert_eq!(parse_parsable("42\n").as_deref(), Some("42"));
        assert_eq!(parse_parsable("42;cluster\n").as_deref(), Some("42"));
        assert_eq!(parse_parsable("Submitted batch job 42"), None);
        assert_eq!(parse_parsable(""), None);
    }

    #[test]
    fn queue_lines() {
        let q = parse_queue("17|RUNNING|abc\n18|PENDING|de|f\ngarbage\n\n");
        assert_eq!(q.len(), 2);
        assert_eq!(q[0].id, "17");
        assert!(q[0].is_live());
        // A comment may hold the separator; only the first two split.
        assert_eq!(q[1].comment, "de|f");
        let done = QueuedJob {
            state: "COMPLETED".into(),
            ..q[0].clone()
        };
        assert!(!done.is_live());
    }

    #[test]
    fn quoting_survives_the_shell() {
        let word = "it's a /path with spaces";
        let out = Command::new("sh")
            .arg("-c")
            .arg(format!("printf %s {}", shell_quote(word)))
            .output()
            .expect("sh runs");
        assert_eq!(String::from_utf8_lossy(&out.stdout), word);
    }

    #[test]
    fn sbatch_line_ends_with_the_command() {
        let job = JobSpec {
            name: "reynolds-ab".into(),
            comment: "00ff".into(),
            log: "/c/l-%j.log".into(),
            args: vec!["--cpus-per-task".into(), "2".into()],
            command: "true".into(),
        };
        let a = job.sbatch_args();
        assert_eq!(a[0], "--parsable");
        assert!(a.windows(2).any(|w| w == ["--comment", "00ff"]));
        assert_eq!(&a[a.len() - 2..], ["--wrap", "true"]);
    }
}
