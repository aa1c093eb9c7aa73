//! `reynolds run STUDY`: run every task of a study not yet cached (in calibration rounds where
//! points calibrate their driving), then assemble `results/<study>/`.

use std::path::{Path, PathBuf};

use clap::Args;
use reynolds_cache::{Key, Store};
use reynolds_engine::NeighbourLists;

use super::executor_args::{Backend, ExecutorArgs};
use super::session::{assemble, build, open_store, prepare, write_results, Prepared};
use super::CliError;
use crate::calibration;
use crate::executor::{Options, Outcome};
use crate::graph::Kind;
use crate::mcap_log::{McapError, McapFile, EVENTS_SCHEMA};
use crate::results::Written;

/// Arguments of `reynolds run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// The study file (YAML; format in studies/README.md).
    pub study: PathBuf,
    /// Change the study: PATH=VALUE, PATH a dotted path of the file's keys (base.resolution,
    /// grid.mach), VALUE YAML (32, [0.3, 1]); repeatable, applied in order (studies/README.md).
    #[arg(long = "set", value_name = "PATH=VALUE")]
    pub set: Vec<String>,
    /// Tasks run side by side [default: the number of cores]; each simulation's loops also
    /// use every core through rayon, so a lone large simulation is not slowed by this.
    #[arg(long, short)]
    pub jobs: Option<usize>,
    /// Cache directory [default: $REYNOLDS_CACHE, else ./.reynolds-cache].
    #[arg(long, value_name = "DIR")]
    pub cache: Option<PathBuf>,
    /// Results root: results go to `DIR/<study name>/`.
    #[arg(long, value_name = "DIR", default_value = "results")]
    pub results: PathBuf,
    /// Stop starting tasks after the first failure (default: keep going).
    #[arg(long, conflicts_with = "keep_going")]
    pub fail_fast: bool,
    /// Run every task whose inputs succeeded, whatever failed (the default).
    #[arg(long)]
    pub keep_going: bool,
    /// Run only what the tasks of this kind need: initial-conditions, simulate, snapshot,
    /// spectrum, time-average or reynolds.
    #[arg(long, value_name = "KIND")]
    pub target: Option<Kind>,
    /// Neighbour lists kept by each simulation from its density solve to its force (the
    /// default), or rebuilt in the force: about 140 bytes a particle less at the peak for about
    /// a fifth more time a step, and the same results (a run may change it and still resume
    /// from the cache).
    #[arg(long, value_name = "HOW", default_value = "kept")]
    pub lists: NeighbourLists,
    /// Where tasks run.
    #[command(flatten)]
    pub executor: ExecutorArgs,
}

/// Run the study, then write its results; exit 1 if a task failed, 130 on Ctrl-C.
pub fn run(args: &RunArgs) -> Result<(), CliError> {
    let jobs = args
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, std::num::NonZero::get));
    if jobs == 0 {
        return Err(CliError::Input("--jobs must be at least 1".into()));
    }
    let backend = args.executor.backend(&args.study)?;
    let store = open_store(args.cache.as_deref())?;
    let mut prepared = prepare(&args.study, &args.set, Some(&store))?;
    let out_dir = args.results.join(&prepared.loaded.study.name);
    let opts = Options {
        jobs,
        fail_fast: args.fail_fast,
        logs: out_dir.join("logs"),
        target: args.target,
        lists: args.lists,
    };
    crate::interrupt::install();
    let run = Run {
        backend: &backend,
        store: &store,
        opts: &opts,
    };
    let mut outcome = rounds(args, &run, &mut prepared)?;
    let written = results_repaired(&run, &prepared, &out_dir, &mut outcome)?;
    write_events(&out_dir.join("events.mcap"), &outcome.events)
        .map_err(|e| CliError::Failed(e.to_string()))?;
    let graph = &prepared.graph;
    println!(
        "executed {} tasks, {} cached, {} not needed, {} failed, {} skipped",
        outcome.executed,
        outcome.cached,
        outcome.not_needed,
        outcome.failed.len(),
        outcome.skipped
    );
    println!(
        "results: {} ({} of {} points)",
        written.dir.display(),
        written.rows,
        graph.points.len()
    );
    verdict(&outcome)
}

/// The executor's first round, then the calibration rounds: each runs the next trial of every
/// point whose last one missed its Mach number, until none waits (bounded by max_trials), a
/// task fails or Ctrl-C. `prepared` ends at the last round's points and graph.
fn rounds(args: &RunArgs, run: &Run<'_>, prepared: &mut Prepared) -> Result<Outcome, CliError> {
    let store = run.store;
    let mut outcome = run.execute(prepared)?;
    while args.target.is_none()
        && outcome.failed.is_empty()
        && !crate::interrupt::requested()
        && calibration::pending(&prepared.calibrated) > 0
    {
        let trials_before = calibration::trials(&prepared.calibrated);
        (prepared.calibrated, prepared.graph) = build(&args.study, &prepared.points, Some(store))?;
        let next = calibration::pending(&prepared.calibrated);
        // A round without failures finishes every waiting trial; if none was found in the
        // cache afterwards, another round would only repeat it.
        if next > 0 && calibration::trials(&prepared.calibrated) == trials_before {
            return Err(CliError::Failed(format!(
                "driving calibration: {next} trial(s) ran but left no result in the cache; \
                 check `reynolds cache verify`"
            )));
        }
        if next > 0 {
            eprintln!("driving calibration: {next} point(s) run again at a corrected energy");
        }
        // With none waiting this only finds the accepted trials cached.
        outcome.absorb(run.execute(prepared)?);
    }
    Ok(outcome)
}

/// What every round of a run executes with.
struct Run<'a> {
    backend: &'a Backend,
    store: &'a Store,
    opts: &'a Options,
}

impl Run<'_> {
    fn execute(&self, prepared: &Prepared) -> Result<Outcome, CliError> {
        self.backend.execute(prepared, self.store, self.opts)
    }
}

/// How many times a run moves corrupt entries to quarantine and recomputes them before it
/// gives up (each time finds at least one more; a cache that keeps corrupting is a disk fault).
const REPAIRS: usize = 3;

/// Move an entry found corrupt (its bytes differ from its manifest) to quarantine, so it is
/// treated as missing and recomputed.
fn quarantine(store: &Store, key: &Key) -> Result<(), CliError> {
    let to = store.quarantine(key)?;
    let to = to.map_or_else(
        || "already gone".to_owned(),
        |p| format!("moved to {}", p.display()),
    );
    eprintln!("cache entry {key} is corrupt: {to}; computing it again");
    Ok(())
}

/// Tasks that failed on a corrupt input: quarantine the input and run again (what failed only
/// for that is no longer counted as failed).
fn repair_inputs(
    run: &Run<'_>,
    prepared: &Prepared,
    outcome: &mut Outcome,
) -> Result<(), CliError> {
    for _ in 0..REPAIRS {
        let corrupt: Vec<Key> = outcome.failed.iter().filter_map(|f| f.corrupt).collect();
        if corrupt.is_empty() || crate::interrupt::requested() {
            break;
        }
        for key in &corrupt {
            quarantine(run.store, key)?;
        }
        outcome.failed.retain(|f| f.corrupt.is_none());
        outcome.absorb(run.execute(prepared)?);
    }
    Ok(())
}

/// Write the results; an entry found corrupt, by a task reading its input or by the results
/// reading it, is quarantined and recomputed, and the results written again.
fn results_repaired(
    run: &Run<'_>,
    prepared: &Prepared,
    out_dir: &Path,
    outcome: &mut Outcome,
) -> Result<Written, CliError> {
    let Prepared {
        loaded,
        calibrated,
        graph,
        ..
    } = prepared;
    for _ in 0..REPAIRS {
        repair_inputs(run, prepared, outcome)?;
        match assemble(
            graph,
            calibrated,
            run.store,
            out_dir,
            loaded,
            &outcome.failed,
        ) {
            Err(e) if e.corrupt_key().is_some() && !crate::interrupt::requested() => {
                if let Some(key) = e.corrupt_key() {
                    quarantine(run.store, &key)?;
                }
                outcome.absorb(run.execute(prepared)?);
            }
            written => return written.map_err(|e| CliError::Failed(e.to_string())),
        }
    }
    repair_inputs(run, prepared, outcome)?;
    write_results(
        graph,
        calibrated,
        run.store,
        out_dir,
        loaded,
        &outcome.failed,
    )
}

/// Exit status of a finished run: interrupted, failed (one clear line first, then each
/// failure with its log) or fine.
fn verdict(outcome: &Outcome) -> Result<(), CliError> {
    if crate::interrupt::requested() {
        return Err(CliError::Interrupted(format!(
            "interrupted: {} task(s) stopped, {} not started; everything completed is cached, \
             rerun the same command to continue",
            outcome.interrupted, outcome.skipped
        )));
    }
    if outcome.failed.is_empty() {
        return Ok(());
    }
    let mut msg = format!(
        "{} task(s) failed, {} skipped; rerun the same command to retry them",
        outcome.failed.len(),
        outcome.skipped
    );
    for f in &outcome.failed {
        let log = f.log.display();
        msg.push_str(&format!("\n  {}: {} (log: {log})", f.label, f.error));
    }
    Err(CliError::Failed(msg))
}

/// The executor's task events as `events.mcap` (channel `/events`).
fn write_events(path: &Path, events: &[(u64, Vec<u8>)]) -> Result<(), McapError> {
    let mut file = McapFile::create(path)?;
    let ch = file.channel("/events", "reynolds.TaskEvent", EVENTS_SCHEMA)?;
    file.write_all(events.iter().map(|(t, d)| (ch, *t, d.clone())).collect())?;
    file.finish()
}
