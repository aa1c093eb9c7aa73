//! The local executor: runs the tasks a study still needs on `--jobs` worker threads, each with
//! its own rayon pool of as many threads as the global one (so one large simulation still gets
//! every core, and the CPU seconds of a task are those of its job's pool),
//! keep-going by default, `--fail-fast` to stop dispatching at the first failure.
//!
//! What runs is decided backwards from the targets (every point's reynolds, time-average and
//! last simulation nodes): a cached node is not expanded, so a study whose results are cached runs nothing and
//! one interrupted mid-simulation restarts from its last cached segment.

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

use crate::graph::{Graph, Kind};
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

fn event(
    graph: &Graph,
    n: NodeIndex,
    what: &str,
    seconds: Option<f64>,
    error: Option<&str>,
) -> (u64, Vec<u8>) {
    let node = &graph.dag[n];
    let mut v = serde_json::json!({
        "event": what, "kind": node.kind.name(), "task": node.label, "key": node.key.to_hex(),
    });
    if let serde_json::Value::Object(m) = &mut v {
        if let Some(s) = seconds {
            m.insert("seconds".into(), s.into());
        }
        if let Some(e) = error {
            m.insert("error".into(), e.into());
        }
    }
    (unix_ns(), serde_json::to_vec(&v).unwrap_or_default())
}

/// The state of each node before running: cached, needed (to run) or not needed.
pub struct Needs {
    /// Per node: cached in the store.
    pub cached: Vec<bool>,
    /// Per node: must run.
    pub to_run: Vec<bool>,
}

/// Which nodes must run: walk back from the targets, stopping at cached nodes.
/// Which nodes must run to complete the study, or with `target` only the nodes of that kind.
pub fn needs(
    graph: &Graph,
    store: &Store,
    target: Option<Kind>,
) -> Result<Needs, reynolds_cache::Error> {
    use rayon::prelude::*;
    let n = graph.dag.node_count();
    // One listing of the store, then a checked lookup only for the nodes it holds (side by side):
    // a large study's plan would otherwise be mostly lookups of absent keys.
    let present = store.keys()?;
    let cached = (0..n)
        .into_par_iter()
        .map(|i| {
            let key = &graph.dag[NodeIndex::new(i)].key;
            Ok(present.contains(key) && store.get(key)?.is_some())
        })
        .collect::<Result<Vec<bool>, reynolds_cache::Error>>()?;
    let mut to_run = vec![false; n];
    let mut stack: Vec<NodeIndex> = graph
        .points
        .iter()
        // The whole simulation to time.end is asked for too (its diagnostics go to MCAP), even
        // where the analysis window ends earlier.
        .flat_map(|p| {
            let last = p.segments.last().copied();
            std::iter::once(p.reynolds)
                .chain(p.averages.iter().map(|a| a.1))
                .chain(last)
        })
        .collect();
    if let Some(kind) = target {
        stack = graph
            .dag
            .node_indices()
            .filter(|&i| graph.dag[i].kind == kind)
            .collect();
    }
    let mut seen = vec![false; n];
    while let Some(i) = stack.pop() {
        if std::mem::replace(&mut seen[i.index()], true) || cached[i.index()] {
            continue;
        }
        to_run[i.index()] = true;
        stack.extend(graph.dag.neighbors_directed(i, Direction::Incoming));
    }
    Ok(Needs { cached, to_run })
}

type Done = (NodeIndex, Result<bool, TaskError>, Duration, TaskProgress);

/// Run what `graph` still needs. Progress goes to stderr as plain lines.
pub fn run(graph: &Graph, store: &Store, opts: &Options) -> Result<Outcome, reynolds_cache::Error> {
    let Needs { cached, to_run } = needs(graph, store, opts.target)?;
    let mut out = Outcome {
        cached: cached.iter().filter(|c| **c).count(),
        ..Outcome::default()
    };
    out.not_needed = graph.dag.node_count() - out.cached - to_run.iter().filter(|r| **r).count();
    let total = to_run.iter().filter(|r| **r).count();
    for i in graph.dag.node_indices().filter(|i| cached[i.index()]) {
        out.events.push(event(graph, i, "cached", None, None));
    }
    let mut waiting: Vec<usize> = graph
        .dag
        .node_indices()
        .map(|i| {
            graph
                .dag
                .neighbors_directed(i, Direction::Incoming)
                .filter(|p| to_run[p.index()])
                .count()
        })
        .collect();
    // Simulations first (they are the long chains), then by index: a fixed, repeatable order.
    let priority = |i: NodeIndex| (graph.dag[i].kind == Kind::Simulate, Reverse(i.index()), i);
    let mut ready: BinaryHeap<_> = graph
        .dag
        .node_indices()
        .filter(|i| to_run[i.index()] && waiting[i.index()] == 0)
        .map(priority)
        .collect();
    eprintln!(
        "{total} tasks to run, {} cached, {} not needed; {} jobs",
        out.cached, out.not_needed, opts.jobs
    );
    let runner = Runner { store, graph };
    let progress = Progress::new(total);
    let (job_tx, job_rx) = mpsc::channel::<NodeIndex>();
    let job_rx = Mutex::new(job_rx);
    let (done_tx, done_rx) = mpsc::channel::<Done>();
    let mut hits = 0usize;
    std::thread::scope(|scope| {
        for _ in 0..opts.jobs.max(1) {
            let done_tx = done_tx.clone();
            let (job_rx, runner, progress) = (&job_rx, &runner, &progress);
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(rayon::current_num_threads())
                .build();
            scope.spawn(move || loop {
                // The lock is held only while taking a job, never while running one.
                let next = job_rx.lock().map(|rx| rx.recv());
                let Ok(Ok(n)) = next else { break };
                let t0 = Instant::now();
                let tp = progress.start(&runner.graph.dag[n].label);
                // A panic is a bug, but it must fail one task, not hang the run.
                let task = || run_node(runner, n, &tp);
                let r = std::panic::catch_unwind(AssertUnwindSafe(|| match &pool {
                    Ok(pool) => pool.install(task),
                    // Without a pool of its own the task still runs, on the global one, and
                    // records no CPU seconds (that pool's are shared).
                    Err(_) => task(),
                }))
                .unwrap_or_else(|p| {
                    let what = p
                        .downcast_ref::<&str>()
                        .map(|s| s.to_string())
                        .or_else(|| p.downcast_ref::<String>().cloned())
                        .unwrap_or_default();
                    Err(TaskError::Panic(what))
                });
                if done_tx.send((n, r, t0.elapsed(), tp)).is_err() {
                    break;
                }
            });
        }
        drop(done_tx);
        let mut running = 0usize;
        let mut stop = false;
        loop {
            stop |= crate::interrupt::requested();
            while !stop && running < opts.jobs.max(1) {
                let Some((_, _, n)) = ready.pop() else { break };
                if job_tx.send(n).is_err() {
                    break;
                }
                out.events.push(event(graph, n, "started", None, None));
                running += 1;
            }
            if running == 0 {
                break;
            }
            let Ok((n, result, took, tp)) = done_rx.recv() else {
                break;
            };
            running -= 1;
            let node = &graph.dag[n];
            let secs = Some(took.as_secs_f64());
            let status = match result {
                Ok(true) => {
                    out.executed += 1;
                    out.events.push(event(graph, n, "finished", secs, None));
                    "done"
                }
                Ok(false) => {
                    hits += 1;
                    out.events.push(event(graph, n, "cached", secs, None));
                    "cached"
                }
                Err(TaskError::Interrupted) => {
                    out.interrupted += 1;
                    out.events.push(event(graph, n, "interrupted", secs, None));
                    "interrupted"
                }
                Err(e) => {
                    out.events
                        .push(event(graph, n, "failed", secs, Some(&e.to_string())));
                    let log = write_log(&opts.logs, graph, n, &e);
                    out.failed.push(Failure {
                        label: node.label.clone(),
                        error: e.to_string(),
                        log,
                    });
                    stop |= opts.fail_fast;
                    "FAILED"
                }
            };
            progress.finish(tp, status, took, node.kind == Kind::Simulate);
            if status == "FAILED" || status == "interrupted" {
                continue;
            }
            for d in graph.dag.neighbors_directed(n, Direction::Outgoing) {
                let w = &mut waiting[d.index()];
                if to_run[d.index()] && *w > 0 {
                    *w -= 1;
                    if *w == 0 {
                        ready.push(priority(d));
                    }
                }
            }
        }
        drop(job_tx);
    });
    progress.close();
    out.cached += hits;
    out.skipped = total - out.executed - out.failed.len() - out.interrupted - hits;
    Ok(out)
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
