//! The local executor: runs the tasks a study still needs on `--jobs` worker threads, each with
//! its own rayon pool of as many threads as the global one (so one large simulation still gets
//! every core, and the CPU seconds of a task are those of its job's pool),
//! keep-going by default, `--fail-fast` to stop dispatching at the first failure.
//!
//! What runs is what [`crate::plan::needs`] says; ready tasks go out simulations first, then in
//! node order (a fixed, repeatable order).

// Its progress lines and the task count go to stderr.
#![allow(clippy::print_stderr)]

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::io::Write;
use std::panic::AssertUnwindSafe;
use std::path::{Path, PathBuf};
use std::sync::{mpsc, Mutex};
use std::time::{Duration, Instant};

use petgraph::graph::NodeIndex;
use petgraph::Direction;
use reynolds_cache::Store;
use reynolds_engine::NeighbourLists;

use crate::graph::{Graph, Kind};
use crate::plan::{needs, Needs};
use crate::progress::{Progress, TaskProgress};
use crate::tasks::{run_node, Runner, TaskError};

/// Options of a run.
#[derive(Debug, Clone)]
pub struct Options {
    /// Tasks run side by side.
    pub jobs: usize,
    /// Stop starting tasks after the first failure.
    pub fail_fast: bool,
    /// Where failed tasks leave their logs.
    pub logs: PathBuf,
    /// Run only what the tasks of this kind need (`--target`).
    pub target: Option<Kind>,
    /// Whether simulations keep their neighbour lists for the force or rebuild them
    /// (`--lists`: memory against time, the same results).
    pub lists: NeighbourLists,
}

/// A task that failed.
#[derive(Debug, Clone)]
pub struct Failure {
    /// What it was.
    pub label: String,
    /// Why it failed.
    pub error: String,
    /// Its log file.
    pub log: PathBuf,
    /// An input entry it found corrupt (moved to quarantine by `run`, so it is recomputed).
    pub corrupt: Option<reynolds_cache::Key>,
}

/// What a run did.
#[derive(Debug, Default)]
pub struct Outcome {
    /// Tasks computed by this run.
    pub executed: usize,
    /// Tasks found in the cache (before or while running, e.g. snapshots a segment wrote).
    pub cached: usize,
    /// Tasks not needed because what depends on them is cached.
    pub not_needed: usize,
    /// Tasks that failed.
    pub failed: Vec<Failure>,
    /// Tasks not run because an input failed (or after `--fail-fast`, or an interrupt).
    pub skipped: usize,
    /// Tasks stopped by Ctrl-C before they finished (nothing of them cached).
    pub interrupted: usize,
    /// What happened, for events.mcap: (unix time in ns, JSON event).
    pub events: Vec<(u64, Vec<u8>)>,
}

impl Outcome {
    /// Add a later run's counts and events to this one's.
    pub fn absorb(&mut self, later: Outcome) {
        self.executed += later.executed;
        self.cached += later.cached;
        self.not_needed += later.not_needed;
        self.failed.extend(later.failed);
        self.skipped += later.skipped;
        self.interrupted += later.interrupted;
        self.events.extend(later.events);
    }
}

fn unix_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

/// One message of events.mcap's `/events` channel (`mcap_log::EVENTS_SCHEMA`); fields in
/// alphabetical order, as the schema lists them.
#[derive(serde::Serialize)]
struct TaskEvent<'a> {
    #[serde(skip_serializing_if = "Option::is_none")]
    error: Option<&'a str>,
    event: &'a str,
    key: String,
    kind: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    seconds: Option<f64>,
    task: &'a str,
}

pub(crate) fn event(
    graph: &Graph,
    n: NodeIndex,
    event: &str,
    seconds: Option<f64>,
    error: Option<&str>,
) -> (u64, Vec<u8>) {
    let node = &graph.dag[n];
    let message = TaskEvent {
        error,
        event,
        key: node.key.to_hex(),
        kind: node.kind.name(),
        seconds,
        task: &node.label,
    };
    (unix_ns(), serde_json::to_vec(&message).unwrap_or_default())
}

type Done = (NodeIndex, Result<bool, TaskError>, Duration, TaskProgress);

/// The tasks still to run and the order they become ready in.
pub(crate) struct Schedule<'g> {
    graph: &'g Graph,
    to_run: Vec<bool>,
    /// Per node: inputs still to run.
    waiting: Vec<usize>,
    /// Ready nodes, simulations first (they are the long chains), then by index.
    ready: BinaryHeap<(bool, Reverse<usize>, NodeIndex)>,
}

impl<'g> Schedule<'g> {
    pub(crate) fn new(graph: &'g Graph, to_run: Vec<bool>) -> Self {
        let waiting: Vec<usize> = graph
            .dag
            .node_indices()
            .map(|i| {
                let inputs = graph.dag.neighbors_directed(i, Direction::Incoming);
                inputs.filter(|p| to_run[p.index()]).count()
            })
            .collect();
        let mut s = Schedule {
            graph,
            to_run,
            waiting,
            ready: BinaryHeap::new(),
        };
        for i in graph.dag.node_indices() {
            if s.to_run[i.index()] && s.waiting[i.index()] == 0 {
                s.push(i);
            }
        }
        s
    }

    fn push(&mut self, i: NodeIndex) {
        let simulate = self.graph.dag[i].kind == Kind::Simulate;
        self.ready.push((simulate, Reverse(i.index()), i));
    }

    pub(crate) fn pop(&mut self) -> Option<NodeIndex> {
        self.ready.pop().map(|r| r.2)
    }

    /// `n` finished: the tasks that waited only on it become ready.
    pub(crate) fn release(&mut self, n: NodeIndex) {
        for d in self.graph.dag.neighbors_directed(n, Direction::Outgoing) {
            let w = &mut self.waiting[d.index()];
            if self.to_run[d.index()] && *w > 0 {
                *w -= 1;
                if *w == 0 {
                    self.push(d);
                }
            }
        }
    }
}

/// What a run of `graph` starts from: the outcome so far (the cached and not-needed counts and
/// the cached tasks' events) and the nodes to run.
pub(crate) fn begin(
    graph: &Graph,
    store: &Store,
    target: Option<Kind>,
) -> Result<(Outcome, Vec<bool>), reynolds_cache::Error> {
    let Needs { cached, to_run } = needs(graph, store, target)?;
    let total = to_run.iter().filter(|r| **r).count();
    let mut out = Outcome {
        cached: cached.iter().filter(|c| **c).count(),
        ..Outcome::default()
    };
    out.not_needed = graph.dag.node_count() - out.cached - total;
    for i in graph.dag.node_indices().filter(|i| cached[i.index()]) {
        out.events.push(event(graph, i, "cached", None, None));
    }
    Ok((out, to_run))
}

/// Run what `graph` still needs. Progress goes to stderr as plain lines.
pub fn run(graph: &Graph, store: &Store, opts: &Options) -> Result<Outcome, reynolds_cache::Error> {
    let (mut out, to_run) = begin(graph, store, opts.target)?;
    let total = to_run.iter().filter(|r| **r).count();
    eprintln!(
        "{total} tasks to run, {} cached, {} not needed; {} jobs",
        out.cached, out.not_needed, opts.jobs
    );
    let progress = Progress::new(graph, &to_run);
    let mut schedule = Schedule::new(graph, to_run);
    let runner = Runner {
        store,
        graph,
        lists: opts.lists,
    };
    let jobs = opts.jobs.max(1);
    let (job_tx, job_rx) = mpsc::channel::<NodeIndex>();
    let job_rx = Mutex::new(job_rx);
    let (done_tx, done_rx) = mpsc::channel::<Done>();
    let mut hits = 0usize;
    std::thread::scope(|scope| {
        for _ in 0..jobs {
            let done_tx = done_tx.clone();
            let (job_rx, runner, progress) = (&job_rx, &runner, &progress);
            scope.spawn(move || work(job_rx, &done_tx, runner, progress));
        }
        drop(done_tx);
        let (mut running, mut stop) = (0usize, false);
        loop {
            stop |= crate::interrupt::requested();
            while !stop && running < jobs {
                let Some(n) = schedule.pop() else { break };
                if job_tx.send(n).is_err() {
                    break;
                }
                out.events.push(event(graph, n, "started", None, None));
                running += 1;
            }
            let Some((n, result, took, tp)) = (running > 0).then(|| done_rx.recv().ok()).flatten()
            else {
                break;
            };
            running -= 1;
            let status = record(&mut out, graph, opts, n, result, took);
            hits += usize::from(status == "cached");
            stop |= opts.fail_fast && status == "FAILED";
            progress.finish(tp, status, took, graph.dag[n].kind == Kind::Simulate);
            if status != "FAILED" && status != "interrupted" {
                schedule.release(n);
            }
        }
        drop(job_tx);
    });
    progress.close();
    out.cached += hits;
    out.skipped = total - out.executed - out.failed.len() - out.interrupted - hits;
    Ok(out)
}

/// A job: take tasks until the channel closes, each in this job's own rayon pool (so its
/// threads' CPU seconds are the task's), a panic failing the task rather than the run.
fn work(
    job_rx: &Mutex<mpsc::Receiver<NodeIndex>>,
    done_tx: &mpsc::Sender<Done>,
    runner: &Runner<'_>,
    progress: &Progress,
) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(rayon::current_num_threads())
        .build();
    loop {
        // The lock is held only while taking a job, never while running one.
        let next = job_rx.lock().map(|rx| rx.recv());
        let Ok(Ok(n)) = next else { break };
        let t0 = Instant::now();
        let tp = progress.start(n, &runner.graph.dag[n].label);
        let task = || run_node(runner, n, &tp);
        let r = std::panic::catch_unwind(AssertUnwindSafe(|| match &pool {
            Ok(pool) => pool.install(task),
            // Without a pool of its own the task still runs, on the global one, and records
            // no CPU seconds (that pool's are shared).
            Err(_) => task(),
        }))
        .unwrap_or_else(|p| Err(TaskError::panicked(p.as_ref())));
        if done_tx.send((n, r, t0.elapsed(), tp)).is_err() {
            break;
        }
    }
}

/// Count a finished task in `out` (with its event, and its log if it failed); returns the
/// status shown in the progress lines.
fn record(
    out: &mut Outcome,
    graph: &Graph,
    opts: &Options,
    n: NodeIndex,
    result: Result<bool, TaskError>,
    took: Duration,
) -> &'static str {
    let secs = Some(took.as_secs_f64());
    match result {
        Ok(true) => {
            out.executed += 1;
            out.events.push(event(graph, n, "finished", secs, None));
            "done"
        }
        Ok(false) => {
            out.events.push(event(graph, n, "cached", secs, None));
            "cached"
        }
        Err(TaskError::Interrupted) => {
            out.interrupted += 1;
            out.events.push(event(graph, n, "interrupted", secs, None));
            "interrupted"
        }
        Err(e) => {
            let error = e.to_string();
            out.events
                .push(event(graph, n, "failed", secs, Some(&error)));
            let log = write_log(&opts.logs, graph, n, &e);
            let label = graph.dag[n].label.clone();
            let corrupt = e.corrupt_key();
            out.failed.push(Failure {
                label,
                error,
                log,
                corrupt,
            });
            "FAILED"
        }
    }
}

/// Write a failed task's log; returns its path (best effort: a log that cannot be written is
/// reported on stderr and the failure still listed).
fn write_log(dir: &Path, graph: &Graph, n: NodeIndex, e: &TaskError) -> PathBuf {
    let node = &graph.dag[n];
    let path = dir.join(format!(
        "{}-{}.log",
        node.kind.name(),
        &node.key.to_hex()[..16]
    ));
    let text = format!(
        "task: {}\nkey: {}\ndescription: {}\nerror: {e}\n",
        node.label,
        node.key,
        graph
            .task(n)
            .map_or_else(|k| k.to_string(), |t| t.canonical_json())
    );
    let written = std::fs::create_dir_all(dir)
        .and_then(|()| std::fs::File::create(&path))
        .and_then(|mut f| f.write_all(text.as_bytes()));
    if let Err(err) = written {
        eprintln!("cannot write the log {}: {err}", path.display());
    }
    path
}
