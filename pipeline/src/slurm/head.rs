//! The head's loop: submit every ready task (or adopt the job an earlier head left queued or
//! running for it), query the queue once per round with back-off, and when a job leaves the
//! queue look in the cache: its entry there means done, its absence means failed (with the
//! job's own failure record and log) or, for a job that vanished without a word (killed, node
//! failure, time limit), submitted again while `--retries` allows.

// Its progress lines go to stderr, as the local executor's.
#![allow(clippy::print_stderr)]

use std::collections::HashMap;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use petgraph::graph::NodeIndex;
use reynolds_cache::{Key, Store};
use reynolds_engine::NeighbourLists;

use super::cluster::{by_id, shell_quote, Cluster, ClusterError, JobSpec, QueuedJob};
use super::journal::{Journal, RunDir};
use super::{SlurmOptions, POLL_MAX};
use crate::executor::{begin, event, Failure, Options, Outcome, Schedule};
use crate::graph::{Graph, Kind};
use crate::progress::{Progress, TaskProgress};
use crate::study::Point;

/// Why a Slurm run could not go on.
#[derive(Debug, thiserror::Error)]
pub enum HeadError {
    /// The cache failed.
    #[error(transparent)]
    Cache(#[from] reynolds_cache::Error),
    /// The run's folder or journal could not be written.
    #[error("the Slurm run folder {0}: {1}")]
    RunDir(PathBuf, std::io::Error),
    /// The queue could not be read at the start, so earlier jobs cannot be adopted.
    #[error(
        "{0}; not submitting anything, since jobs of an earlier run may still be queued \
         (is Slurm reachable from here?)"
    )]
    Queue(ClusterError),
}

/// Queries of the queue at the start before giving up.
const FIRST_QUERY_TRIES: u32 = 5;

/// A job the head waits for.
struct Live {
    node: NodeIndex,
    id: String,
    /// Submissions before this one (0: the first; an adopted job counts as the first).
    attempt: u32,
    since: Instant,
    progress: TaskProgress,
}

struct Head<'a, C: Cluster> {
    cluster: &'a C,
    graph: &'a Graph,
    store: &'a Store,
    opts: &'a Options,
    slurm: &'a SlurmOptions,
    run_dir: RunDir,
    points: PathBuf,
    cache_root: PathBuf,
    journal: Journal,
    schedule: Schedule<'a>,
    progress: Progress<'a>,
    /// Jobs an earlier head left queued or running, by task key.
    adoptable: HashMap<Key, String>,
    live: HashMap<Key, Live>,
    out: Outcome,
    hits: usize,
    /// No more submissions (Ctrl-C, `--fail-fast` after a failure).
    stop: bool,
}

/// Run what `graph` (built from `points`) still needs on the cluster.
pub fn run<C: Cluster>(
    cluster: &C,
    graph: &Graph,
    points: &[Point],
    store: &Store,
    opts: &Options,
    slurm: &SlurmOptions,
) -> Result<Outcome, HeadError> {
    let (out, to_run) = begin(graph, store, opts.target)?;
    let total = to_run.iter().filter(|r| **r).count();
    let cache_root = std::path::absolute(store.root()).unwrap_or_else(|_| store.root().to_owned());
    let run_dir = RunDir::create(&cache_root, &slurm.run_id)
        .map_err(|e| HeadError::RunDir(cache_root.join("slurm"), e))?;
    let io = |e| HeadError::RunDir(run_dir.root().to_owned(), e);
    let points = run_dir.write_points(points).map_err(io)?;
    let journal = Journal::open(&run_dir.journal()).map_err(io)?;
    let adoptable = first_queue(cluster, slurm)?;
    eprintln!(
        "{total} tasks to run, {} cached, {} not needed; Slurm jobs {} ({} queued or running \
         from an earlier run)",
        out.cached,
        out.not_needed,
        slurm.job_name(),
        adoptable.len()
    );
    let mut head = Head {
        cluster,
        graph,
        store,
        opts,
        slurm,
        run_dir,
        points,
        cache_root,
        journal,
        progress: Progress::new(graph, &to_run),
        schedule: Schedule::new(graph, to_run),
        adoptable,
        live: HashMap::new(),
        out,
        hits: 0,
        stop: false,
    };
    head.drive()?;
    head.progress.close();
    let mut out = head.out;
    out.cached += head.hits;
    out.skipped = total - out.executed - out.failed.len() - out.interrupted - head.hits;
    Ok(out)
}

/// The run's jobs still queued or running, by the task key of their comment; the query is
/// retried a few times, since adopting nothing would submit those tasks a second time.
fn first_queue<C: Cluster>(
    cluster: &C,
    slurm: &SlurmOptions,
) -> Result<HashMap<Key, String>, HeadError> {
    let mut tries = 0;
    loop {
        match cluster.queue(&slurm.job_name()) {
            Ok(q) => {
                let live = q.into_iter().filter(QueuedJob::is_live);
                return Ok(live
                    .filter_map(|j| Some((Key::from_hex(&j.comment).ok()?, j.id)))
                    .collect());
            }
            Err(e) if tries + 1 >= FIRST_QUERY_TRIES => return Err(HeadError::Queue(e)),
            Err(e) => {
                eprintln!("warning: {e}; asking again");
                tries += 1;
                sleep_interruptibly(slurm.poll.max(Duration::from_millis(1)) * 2);
            }
        }
    }
}

impl<C: Cluster> Head<'_, C> {
    /// Submit, wait, poll until nothing is left to wait for. The interval between queries is a
    /// quarter of the time since the queue last changed (between `--poll-interval` and
    /// [`POLL_MAX`]): a job is seen ending at most ~25% after it did, and a long wait costs the
    /// controller one query a minute.
    fn drive(&mut self) -> Result<(), HeadError> {
        let mut last_change = Instant::now();
        let mut failed_queries = 0u32;
        loop {
            if crate::interrupt::requested() {
                self.cancel_all();
                return Ok(());
            }
            while !self.stop {
                let Some(n) = self.schedule.pop() else { break };
                self.dispatch(n)?;
                // A new job may end soon: look again soon.
                last_change = Instant::now();
            }
            if self.live.is_empty() {
                return Ok(());
            }
            let interval = (last_change.elapsed() / 4).clamp(self.slurm.poll, POLL_MAX);
            sleep_interruptibly(interval);
            match self.cluster.queue(&self.slurm.job_name()) {
                Ok(queue) => {
                    failed_queries = 0;
                    if self.reap(&by_id(queue))? {
                        last_change = Instant::now();
                    }
                }
                // A failed query says nothing about the jobs: wait and ask again.
                Err(e) => {
                    failed_queries += 1;
                    if failed_queries == 1 || failed_queries.is_multiple_of(10) {
                        eprintln!("warning: {e} (query {failed_queries} in a row); retrying");
                    }
                }
            }
        }
    }

    /// A ready task: found cached, adopted from an earlier head, or submitted.
    fn dispatch(&mut self, n: NodeIndex) -> Result<(), HeadError> {
        let key = self.graph.dag[n].key;
        if self.store.get(&key)?.is_some() {
            self.hits += 1;
            self.out
                .events
                .push(event(self.graph, n, "cached", None, None));
            self.schedule.release(n);
            return Ok(());
        }
        if let Some(id) = self.adoptable.remove(&key) {
            eprintln!("adopted job {id}: {}", self.graph.dag[n].label);
            self.track(n, id, 0, None);
            return Ok(());
        }
        self.submit(n, 0, None)
    }

    /// Wait for job `id` of task `n` (its display carried over from an earlier attempt).
    fn track(&mut self, n: NodeIndex, id: String, attempt: u32, shown: Option<TaskProgress>) {
        let node = &self.graph.dag[n];
        self.out
            .events
            .push(event(self.graph, n, "started", None, None));
        let progress = shown.unwrap_or_else(|| {
            self.progress
                .start(n, &format!("{} (job {id})", node.label))
        });
        let live = Live {
            node: n,
            id,
            attempt,
            since: Instant::now(),
            progress,
        };
        self.live.insert(node.key, live);
    }

    /// The job of task `n`.
    fn job(&self, n: NodeIndex) -> JobSpec {
        let node = &self.graph.dag[n];
        let mut command = format!(
            "exec {} exec-task {} --cache {} --points {}",
            shell_quote(&self.slurm.exe.to_string_lossy()),
            node.key.to_hex(),
            shell_quote(&self.cache_root.to_string_lossy()),
            shell_quote(&self.points.to_string_lossy()),
        );
        if self.opts.lists != NeighbourLists::Kept {
            command += &format!(" --lists {}", self.opts.lists);
        }
        JobSpec {
            name: self.slurm.job_name(),
            comment: node.key.to_hex(),
            log: self.run_dir.log(node.kind.name(), &node.key),
            args: self.slurm.resources(node.kind),
            command,
        }
    }

    /// Submit task `n` and journal it; a refused submission fails the task.
    fn submit(
        &mut self,
        n: NodeIndex,
        attempt: u32,
        shown: Option<TaskProgress>,
    ) -> Result<(), HeadError> {
        let key = self.graph.dag[n].key;
        self.run_dir.clear_failure(&key);
        let job = self.job(n);
        match self.cluster.submit(&job) {
            Ok(id) => {
                self.journal
                    .record(&key, &id)
                    .map_err(|e| HeadError::RunDir(self.run_dir.journal(), e))?;
                self.track(n, id, attempt, shown);
            }
            Err(e) => {
                let progress =
                    shown.unwrap_or_else(|| self.progress.start(n, &self.graph.dag[n].label));
                self.fail(n, e.to_string(), job.log, None, progress, Duration::ZERO);
            }
        }
        Ok(())
    }

    /// Jobs no longer live in `queue`: done if their entry is cached, else retried or failed.
    /// Returns whether any ended.
    fn reap(&mut self, queue: &HashMap<String, QueuedJob>) -> Result<bool, HeadError> {
        let ended: Vec<Key> = self
            .live
            .iter()
            .filter(|(_, l)| queue.get(&l.id).is_none_or(|j| !j.is_live()))
            .map(|(k, _)| *k)
            .collect();
        for key in &ended {
            if let Some(live) = self.live.remove(key) {
                self.ended(key, live)?;
            }
        }
        Ok(!ended.is_empty())
    }

    fn ended(&mut self, key: &Key, live: Live) -> Result<(), HeadError> {
        let n = live.node;
        let took = live.since.elapsed();
        let is_sim = self.graph.dag[n].kind == Kind::Simulate;
        if self.store.get(key)?.is_some() {
            self.out.executed += 1;
            let secs = Some(took.as_secs_f64());
            self.out
                .events
                .push(event(self.graph, n, "finished", secs, None));
            self.progress.finish(live.progress, "done", took, is_sim);
            self.schedule.release(n);
            return Ok(());
        }
        let kind = self.graph.dag[n].kind.name();
        let log = self.run_dir.job_log(kind, key, &live.id);
        let record = self.run_dir.failure(key);
        // A task that reported its own error fails the same way again; a job that vanished
        // (killed, a node lost, its time limit) may not.
        let vanished = record.as_ref().is_none_or(|r| r.interrupted);
        if vanished && live.attempt < self.slurm.retries && !self.stop {
            let state = self.cluster.final_state(&live.id).unwrap_or_default();
            eprintln!(
                "job {} ({}) ended {state} without its cache entry; submitting it again ({}/{})",
                live.id,
                self.graph.dag[n].label,
                live.attempt + 1,
                self.slurm.retries
            );
            return self.submit(n, live.attempt + 1, Some(live.progress));
        }
        let (error, corrupt) = match record {
            Some(r) => (r.error, r.corrupt),
            None => {
                let state = self
                    .cluster
                    .final_state(&live.id)
                    .map_or_else(String::new, |s| format!(" ({s})"));
                let error = format!("job {}{state} ended without its cache entry", live.id);
                (error, None)
            }
        };
        self.fail(n, error, log, corrupt, live.progress, took);
        Ok(())
    }

    fn fail(
        &mut self,
        n: NodeIndex,
        error: String,
        log: PathBuf,
        corrupt: Option<Key>,
        progress: TaskProgress,
        took: Duration,
    ) {
        let secs = Some(took.as_secs_f64());
        self.out
            .events
            .push(event(self.graph, n, "failed", secs, Some(&error)));
        self.progress.finish(progress, "FAILED", took, true);
        self.out.failed.push(Failure {
            label: self.graph.dag[n].label.clone(),
            error,
            log,
            corrupt,
        });
        self.stop |= self.opts.fail_fast;
    }

    /// Ctrl-C or SIGTERM: cancel every job the head waits for (what finished is cached; the
    /// rest is counted interrupted).
    fn cancel_all(&mut self) {
        let ids: Vec<String> = self.live.values().map(|l| l.id.clone()).collect();
        if !ids.is_empty() {
            eprintln!("cancelling {} Slurm job(s)", ids.len());
            if let Err(e) = self.cluster.cancel(&ids) {
                eprintln!("warning: {e}; these jobs may still run: {}", ids.join(" "));
            }
        }
        for (_, live) in self.live.drain() {
            let took = live.since.elapsed();
            self.out.interrupted += 1;
            let secs = Some(took.as_secs_f64());
            self.out
                .events
                .push(event(self.graph, live.node, "interrupted", secs, None));
            self.progress
                .finish(live.progress, "interrupted", took, false);
        }
    }
}

/// Sleep for `d`, waking early for an interrupt.
fn sleep_interruptibly(d: Duration) {
    let end = Instant::now() + d;
    while !crate::interrupt::requested() {
        let now = Instant::now();
        if now >= end {
            return;
        }
        std::thread::sleep((end - now).min(Duration::from_millis(100)));
    }
}
