//! The head against a cluster simulated in-process: jobs "run" (the real task, into a real
//! cache) between two queue queries; some vanish without running, some queries fail, and a job
//! of an earlier head waits in the queue to be adopted.

use std::cell::{Cell, RefCell};
use std::collections::HashMap;
use std::time::Duration;

use reynolds_cache::{Key, Store};
use reynolds_engine::NeighbourLists;

use super::cluster::{Cluster, ClusterError, JobSpec, QueuedJob};
use super::head;
use super::SlurmOptions;
use crate::executor::Options;
use crate::graph::{self, Graph, Kind};
use crate::progress::Progress;
use crate::study::tests::{points, ANALYSIS};
use crate::tasks::{run_node, Runner};

struct Fake<'a> {
    graph: &'a Graph,
    store: &'a Store,
    /// Queued jobs: (id, task key, the neighbour lists of its command).
    queued: RefCell<Vec<(String, Key, NeighbourLists)>>,
    /// Keys submitted, in order.
    submitted: RefCell<Vec<Key>>,
    /// The jobs' commands, in order.
    commands: RefCell<Vec<String>>,
    next_id: Cell<u32>,
    /// Jobs still to vanish without running.
    vanish: Cell<usize>,
    /// Queries still to fail.
    failing_queries: Cell<usize>,
    /// Queries answered (jobs start running after the first: the head's adoption query).
    answered: Cell<usize>,
}

impl<'a> Fake<'a> {
    fn new(graph: &'a Graph, store: &'a Store) -> Self {
        Fake {
            graph,
            store,
            queued: RefCell::default(),
            submitted: RefCell::default(),
            commands: RefCell::default(),
            next_id: Cell::new(100),
            vanish: Cell::new(0),
            failing_queries: Cell::new(0),
            answered: Cell::new(0),
        }
    }

    /// Run every queued job (or let it vanish).
    fn run_queued(&self) {
        for (_, key, lists) in self.queued.take() {
            if self.vanish.get() > 0 {
                self.vanish.set(self.vanish.get() - 1);
                continue;
            }
            let n = self
                .graph
                .dag
                .node_indices()
                .find(|&n| self.graph.dag[n].key == key)
                .expect("a job of the graph");
            let runner = Runner {
                store: self.store,
                graph: self.graph,
                lists,
            };
            let progress = Progress::new(self.graph, &vec![false; self.graph.dag.node_count()]);
            let tp = progress.start(n, "job");
            run_node(&runner, n, &tp).expect("the task runs");
        }
    }
}

impl Cluster for Fake<'_> {
    fn submit(&self, job: &JobSpec) -> Result<String, ClusterError> {
        let key = Key::from_hex(&job.comment).expect("the comment is the key");
        let id = self.next_id.get();
        self.next_id.set(id + 1);
        self.submitted.borrow_mut().push(key);
        self.commands.borrow_mut().push(job.command.clone());
        // As `exec-task` would read its `--lists`.
        let lists = match job.command.split_once(" --lists ") {
            Some((_, how)) => how.parse().expect("a policy the engine knows"),
            None => NeighbourLists::Kept,
        };
        self.queued.borrow_mut().push((id.to_string(), key, lists));
        Ok(id.to_string())
    }

    /// The queue as it is, then (after the first query) every queued job runs before the next.
    fn queue(&self, _name: &str) -> Result<Vec<QueuedJob>, ClusterError> {
        if self.failing_queries.get() > 0 {
            self.failing_queries.set(self.failing_queries.get() - 1);
            return Err(ClusterError {
                command: "squeue".into(),
                why: "slurm_load_jobs error: Socket timed out".into(),
            });
        }
        let now = self.queued.borrow().clone();
        self.answered.set(self.answered.get() + 1);
        if self.answered.get() > 1 {
            self.run_queued();
        }
        Ok(now
            .into_iter()
            .map(|(id, key, _)| QueuedJob {
                id,
                state: "PENDING".into(),
                comment: key.to_hex(),
            })
            .collect())
    }

    fn cancel(&self, _ids: &[String]) -> Result<(), ClusterError> {
        Ok(())
    }

    fn final_state(&self, _id: &str) -> Option<String> {
        None
    }
}

fn slurm(retries: u32) -> SlurmOptions {
    SlurmOptions {
        partition: None,
        account: None,
        time_limit: None,
        time_limits: HashMap::new(),
        sbatch_args: Vec::new(),
        retries,
        cpus_per_simulation: None,
        poll: Duration::from_millis(1),
        run_id: "test".into(),
        exe: "/bin/reynolds".into(),
    }
}

/// Two points; only their initial conditions are run (cheap, real tasks).
fn setup() -> (
    tempfile::TempDir,
    Store,
    Vec<crate::study::Point>,
    Graph,
    Options,
) {
    let dir = tempfile::tempdir().expect("temp dir");
    let store = Store::open(dir.path().join("cache")).expect("store");
    let points = points(&format!(
        "name: a\ngrid:\n  resolution: [8, 12]\n{ANALYSIS}"
    ));
    let graph = graph::build(&points).expect("graph");
    let opts = Options {
        jobs: 1,
        fail_fast: false,
        logs: dir.path().join("logs"),
        target: Some(Kind::InitialConditions),
        lists: NeighbourLists::Kept,
    };
    (dir, store, points, graph, opts)
}

#[test]
fn every_task_is_submitted_once_and_done_by_its_cache_entry() {
    let (_dir, store, points, graph, opts) = setup();
    let fake = Fake::new(&graph, &store);
    let out = head::run(&fake, &graph, &points, &store, &opts, &slurm(0)).expect("runs");
    assert_eq!(out.executed, 2);
    assert!(out.failed.is_empty());
    assert_eq!(fake.submitted.borrow().len(), 2);
    // Everything cached: nothing is submitted again.
    let out = head::run(&fake, &graph, &points, &store, &opts, &slurm(0)).expect("runs");
    assert_eq!((out.executed, out.cached), (0, 2));
    assert_eq!(fake.submitted.borrow().len(), 2);
}

/// The run's `--lists` reaches every job's `exec-task` (and the default adds nothing).
#[test]
fn the_jobs_get_the_runs_neighbour_lists() {
    let (_dir, store, points, graph, mut opts) = setup();
    let fake = Fake::new(&graph, &store);
    head::run(&fake, &graph, &points, &store, &opts, &slurm(0)).expect("runs");
    let commands = fake.commands.take();
    assert!(
        commands.iter().all(|c| !c.contains("--lists")),
        "{commands:?}"
    );
    let (_dir, store, points, graph, _) = setup();
    let fake = Fake::new(&graph, &store);
    opts.lists = NeighbourLists::Rebuilt;
    let out = head::run(&fake, &graph, &points, &store, &opts, &slurm(0)).expect("runs");
    assert_eq!(out.executed, 2);
    let commands = fake.commands.take();
    assert_eq!(commands.len(), 2);
    assert!(
        commands.iter().all(|c| c.ends_with(" --lists rebuilt")),
        "{commands:?}"
    );
}

#[test]
fn failed_queries_are_waited_out() {
    let (_dir, store, points, graph, opts) = setup();
    let fake = Fake::new(&graph, &store);
    // The first queries fail: the head's first (adoption) query is retried, later ones are
    // waited out; the jobs still complete.
    fake.failing_queries.set(3);
    let out = head::run(&fake, &graph, &points, &store, &opts, &slurm(0)).expect("runs");
    assert_eq!(out.executed, 2);
    assert_eq!(fake.submitted.borrow().len(), 2);
}

#[test]
fn a_vanished_job_is_retried_only_as_asked() {
    let (_dir, store, points, graph, opts) = setup();
    let fake = Fake::new(&graph, &store);
    fake.vanish.set(1);
    let out = head::run(&fake, &graph, &points, &store, &opts, &slurm(0)).expect("runs");
    assert_eq!(out.executed, 1);
    assert_eq!(out.failed.len(), 1);
    assert!(
        out.failed[0]
            .error
            .contains("ended without its cache entry"),
        "{}",
        out.failed[0].error
    );
    assert!(out.failed[0]
        .log
        .to_string_lossy()
        .contains("slurm/test/logs/initial-conditions-"));
    // The same again with one retry: the task is submitted a second time and completes.
    fake.vanish.set(1);
    let out = head::run(&fake, &graph, &points, &store, &opts, &slurm(1)).expect("runs");
    assert_eq!((out.executed, out.failed.len()), (1, 0));
    assert_eq!(fake.submitted.borrow().len(), 2 + 2);
}

#[test]
fn a_job_of_an_earlier_head_is_adopted_not_submitted_again() {
    let (_dir, store, points, graph, opts) = setup();
    let fake = Fake::new(&graph, &store);
    let first = graph
        .dag
        .node_indices()
        .find(|&n| graph.dag[n].kind == Kind::InitialConditions)
        .expect("an initial-conditions task");
    fake.queued
        .borrow_mut()
        .push(("7".into(), graph.dag[first].key, NeighbourLists::Kept));
    let out = head::run(&fake, &graph, &points, &store, &opts, &slurm(0)).expect("runs");
    assert_eq!(out.executed, 2);
    let submitted = fake.submitted.borrow();
    assert_eq!(submitted.len(), 1, "only the other task was submitted");
    assert_ne!(submitted[0], graph.dag[first].key);
}

/// A job rebuilds the head's graph from the points file: every key must come back the same
/// (f64 values bit for bit, every engine setting), for driven, calibrated and constant points.
#[test]
fn points_written_for_the_jobs_rebuild_the_same_keys() {
    let text = format!(
        "name: a\nbase:\n  driving: {{ kind: ornstein-uhlenbeck }}\n  time: {{ end: 0.3 }}\n\
         grid:\n  mach: [0.1, 0.3, 3.0]\n  viscosity.switch: [morris-monaghan, cullen-dehnen]\n\
         \x20 viscosity.alpha_min: [0.05, 0.1]\n{ANALYSIS}"
    );
    let before = points(&text);
    let dir = tempfile::tempdir().expect("temp dir");
    let run = super::journal::RunDir::create(dir.path(), "r").expect("run dir");
    let file = run.write_points(&before).expect("written");
    let after = super::journal::read_points(&file).expect("read back");
    let keys = |g: &Graph| g.dag.node_weights().map(|n| n.key).collect::<Vec<_>>();
    let (g0, g1) = (
        graph::build(&before).expect("graph"),
        graph::build(&after).expect("graph"),
    );
    assert_eq!(keys(&g0), keys(&g1));
    assert!(g0.dag.node_count() > 20);
    // Written once per content: the same points give the same file.
    assert_eq!(run.write_points(&after).expect("again"), file);
}
