//! `reynolds exec-task KEY --cache DIR --points FILE` (hidden): what a Slurm job runs. Rebuilds
//! the head's graph from the points file it wrote, computes the one task `KEY` into the cache
//! (shared with the head) on as many threads as the job was given, and on failure leaves a
//! failure record beside the points for the head to report. Exit 0 when the entry is in the
//! cache (computed here or found there), else 1 (130 when a signal stopped it).

use std::panic::AssertUnwindSafe;
use std::path::PathBuf;

use clap::Args;
use reynolds_cache::Key;
use reynolds_engine::NeighbourLists;

use super::session::open_store;
use super::CliError;
use crate::graph;
use crate::progress::Progress;
use crate::slurm::journal::{read_points, FailureRecord, RunDir};
use crate::tasks::{run_node, Runner, TaskError};

/// Arguments of `reynolds exec-task`.
#[derive(Debug, Args)]
pub struct ExecTaskArgs {
    /// The task's key (64 hex digits).
    pub key: String,
    /// The cache (the head's).
    #[arg(long, value_name = "DIR")]
    pub cache: PathBuf,
    /// The points the head built its graph from (`slurm/<run id>/points-*.json` in the cache).
    #[arg(long, value_name = "FILE")]
    pub points: PathBuf,
    /// How the simulation keeps its neighbour lists (the head's `--lists`).
    #[arg(long, value_name = "HOW", default_value = "kept")]
    pub lists: NeighbourLists,
}

/// Threads for the task: what Slurm gave the job, else every core.
fn threads() -> usize {
    ["SLURM_CPUS_PER_TASK", "SLURM_CPUS_ON_NODE"]
        .iter()
        .find_map(|v| std::env::var(v).ok()?.trim().parse::<usize>().ok())
        .filter(|&n| n > 0)
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, std::num::NonZero::get))
}

/// Compute the task, recording why it failed if it did.
pub fn run(args: &ExecTaskArgs) -> Result<(), CliError> {
    let key = Key::from_hex(&args.key).map_err(|e| CliError::Input(format!("KEY: {e}")))?;
    let run_dir = RunDir::of_points(&args.points)
        .ok_or_else(|| CliError::Input(format!("--points {}: no folder", args.points.display())))?;
    let result = compute(&key, args);
    if let Err(e) = &result {
        let record = FailureRecord {
            error: e.to_string(),
            corrupt: e.corrupt_key(),
            interrupted: matches!(e, TaskError::Interrupted),
        };
        if let Err(io) = run_dir.write_failure(&key, &record) {
            eprintln!(
                "cannot write the failure record in {}: {io}",
                run_dir.root().display()
            );
        }
    }
    match result {
        Ok(computed) => {
            let what = if computed {
                "computed"
            } else {
                "already cached"
            };
            println!("task {key}: {what}");
            Ok(())
        }
        Err(TaskError::Interrupted) => Err(CliError::Interrupted(
            "interrupted by a signal (scancel or the time limit); nothing of the task is cached"
                .into(),
        )),
        Err(e) => Err(CliError::Failed(e.to_string())),
    }
}

fn compute(key: &Key, args: &ExecTaskArgs) -> Result<bool, TaskError> {
    let bug = |why: String| TaskError::Input {
        what: format!("task {key}"),
        why,
    };
    let store = open_store(Some(&args.cache)).map_err(|e| bug(e.to_string()))?;
    let points = read_points(&args.points).map_err(bug)?;
    let graph = graph::build(&points)?;
    let n = graph
        .dag
        .node_indices()
        .find(|&n| graph.dag[n].key == *key)
        .ok_or_else(|| bug(format!("not in the graph of {}", args.points.display())))?;
    crate::interrupt::install();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads())
        .build()
        .map_err(|e| bug(format!("no thread pool: {e}")))?;
    let label = &graph.dag[n].label;
    eprintln!(
        "task {label} ({key}) on {} threads",
        pool.current_num_threads()
    );
    let mut only = vec![false; graph.dag.node_count()];
    only[n.index()] = true;
    let progress = Progress::new(&graph, &only);
    let tp = progress.start(n, label);
    let runner = Runner {
        store: &store,
        graph: &graph,
        lists: args.lists,
    };
    let r = std::panic::catch_unwind(AssertUnwindSafe(|| {
        pool.install(|| run_node(&runner, n, &tp))
    }))
    .unwrap_or_else(|p| Err(TaskError::panicked(p.as_ref())));
    progress.close();
    r
}
