//! `reynolds run STUDY` and `reynolds plan STUDY`: load and expand a study, build its task graph,
//! then either print what would run (plan) or run it and assemble results/<study>/ (run).

use std::path::{Path, PathBuf};

use clap::Args;
use reynolds_cache::Store;

use super::cache::cache_dir;
use super::CliError;
use crate::calibration::{self, Calibrated, CalibrationError};
use crate::executor::{self, Options};
use crate::graph::{self, Graph, Kind};
use crate::results;
use crate::study::{self, Loaded, Point};

/// Arguments of `reynolds run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// The study file (YAML; format in studies/README.md).
    pub study: PathBuf,
    /// Tasks run side by side [default: the number of cores]; each simulation's loops also
    /// use every core through rayon, so a lone large simulation is not slowed by this.
    #[arg(long, short)]
    pub jobs: Option<usize>,
    /// Cache directory [default: $REYNOLDS_CACHE, else ./.reynolds-cache].
    #[arg(long, value_name = "DIR")]
    pub cache: Option<PathBuf>,
    /// Results root: results go to DIR/<study name>/.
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
    #[arg(long, value_name = "KIND", value_parser = parse_kind)]
    pub target: Option<Kind>,
    /// Where tasks run: local (this machine). slurm is designed, not implemented yet.
    #[arg(long, default_value = "local", value_parser = ["local", "slurm"])]
    pub executor: String,
}

fn parse_kind(s: &str) -> Result<Kind, String> {
    Kind::from_name(s).ok_or_else(|| {
        let names: Vec<&str> = Kind::ALL.iter().map(|k| k.name()).collect();
        format!(
            "unknown task kind '{s}' (expected one of {})",
            names.join(", ")
        )
    })
}

/// Arguments of `reynolds plan`.
#[derive(Debug, Args)]
pub struct PlanArgs {
    /// The study file.
    pub study: PathBuf,
    /// Cache directory [default: $REYNOLDS_CACHE, else ./.reynolds-cache].
    #[arg(long, value_name = "DIR")]
    pub cache: Option<PathBuf>,
    /// Skip the cost estimate (and its short benchmark).
    #[arg(long)]
    pub no_estimate: bool,
}

/// Arguments of `reynolds report`.
#[derive(Debug, Args)]
pub struct ReportArgs {
    /// The study file.
    pub study: PathBuf,
    /// Cache directory [default: $REYNOLDS_CACHE, else ./.reynolds-cache].
    #[arg(long, value_name = "DIR")]
    pub cache: Option<PathBuf>,
    /// Results root: results go to DIR/<study name>/.
    #[arg(long, value_name = "DIR", default_value = "results")]
    pub results: PathBuf,
}

pub fn report(args: &ReportArgs) -> Result<(), CliError> {
    let dir = cache_dir(args.cache.as_deref());
    if !dir.join("objects-v1").is_dir() {
        return Err(CliError::Input(format!(
            "no cache at {}: run the study first, or give --cache DIR",
            dir.display()
        )));
    }
    let store = open_store(Some(&dir))?;
    let Prepared {
        loaded,
        calibrated,
        graph,
        ..
    } = prepare(&args.study, Some(&store))?;
    let out_dir = args.results.join(&loaded.study.name);
    let written = write_results(&graph, &calibrated, &store, &out_dir, &loaded)?;
    println!(
        "results: {} ({} of {} points complete)",
        written.dir.display(),
        written.rows,
        graph.points.len()
    );
    Ok(())
}

fn human_seconds(s: f64) -> String {
    match s {
        s if s < 120.0 => format!("{s:.1} s"),
        s if s < 7200.0 => format!("{:.1} min", s / 60.0),
        s => format!("{:.1} h", s / 3600.0),
    }
}

/// A study loaded and expanded, its points at the energy of their current calibration trial,
/// and their task graph.
pub struct Prepared {
    /// The study file.
    pub loaded: Loaded,
    /// Its points as the file gives them (calibrating ones at their first guess).
    pub points: Vec<Point>,
    /// Its points at their current trial.
    pub calibrated: Vec<Calibrated>,
    /// The graph of those.
    pub graph: Graph,
}

/// Load, expand and build, replaying calibrations from `store`: every study error is bad
/// input (exit 2).
pub fn prepare(path: &Path, store: Option<&Store>) -> Result<Prepared, CliError> {
    let loaded = study::load(path).map_err(|e| CliError::Input(e.to_string()))?;
    let points = study::expand(&loaded).map_err(|e| CliError::Input(e.to_string()))?;
    if points.is_empty() {
        return Err(CliError::Input(format!(
            "{}: every point is excluded; nothing to run",
            path.display()
        )));
    }
    let (calibrated, graph) = build(path, &points, store)?;
    Ok(Prepared {
        loaded,
        points,
        calibrated,
        graph,
    })
}

/// The points at their current calibration trial and their graph.
fn build(
    path: &Path,
    points: &[Point],
    store: Option<&Store>,
) -> Result<(Vec<Calibrated>, Graph), CliError> {
    let located = |e: &dyn std::fmt::Display| CliError::Input(format!("{}: {e}", path.display()));
    let calibrated = calibration::resolve(points, store).map_err(|e| match e {
        CalibrationError::Key(k) => located(&k),
        CalibrationError::Cache(c) => CliError::Cache(c),
        e @ CalibrationError::Entry { .. } => CliError::Failed(e.to_string()),
    })?;
    let graph = graph::build(&calibration::points(&calibrated)).map_err(|e| located(&e))?;
    Ok((calibrated, graph))
}

fn open_store(dir: Option<&Path>) -> Result<Store, CliError> {
    Ok(Store::open(cache_dir(dir))?.with_engine_version(env!("CARGO_PKG_VERSION")))
}

pub fn plan(args: &PlanArgs) -> Result<(), CliError> {
    let dir = cache_dir(args.cache.as_deref());
    // Planning must not create a cache where there is none: without one, nothing is cached.
    let store = if dir.join("objects-v1").is_dir() {
        Some(open_store(Some(&dir))?)
    } else {
        None
    };
    let Prepared {
        loaded,
        calibrated,
        graph,
        ..
    } = prepare(&args.study, store.as_ref())?;
    let needs = match &store {
        Some(s) => Some(executor::needs(&graph, s, None)?),
        None => None,
    };
    if !loaded.study.description.is_empty() {
        println!("{}", loaded.study.description.trim());
    }
    println!(
        "study {}: {} points, {} tasks",
        loaded.study.name,
        graph.points.len(),
        graph.dag.node_count()
    );
    println!(
        "{:<20} {:>8} {:>8} {:>8}",
        "kind", "total", "cached", "to run"
    );
    let (mut all_cached, mut all_run) = (0, 0);
    for kind in Kind::ALL {
        let nodes: Vec<usize> = graph
            .dag
            .node_indices()
            .filter(|&i| graph.dag[i].kind == kind)
            .map(|i| i.index())
            .collect();
        let (cached, run) = match &needs {
            Some(n) => (
                nodes.iter().filter(|&&i| n.cached[i]).count(),
                nodes.iter().filter(|&&i| n.to_run[i]).count(),
            ),
            None => (0, nodes.len()),
        };
        all_cached += cached;
        all_run += run;
        println!(
            "{:<20} {:>8} {cached:>8} {run:>8}",
            kind.name(),
            nodes.len()
        );
    }
    println!(
        "{:<20} {:>8} {all_cached:>8} {all_run:>8}",
        "all",
        graph.dag.node_count()
    );
    if let Some(line) = calibration::describe(&calibrated) {
        println!("{line}; the tasks above are the current trials, a trial that misses adds one");
    }
    if args.no_estimate {
        return Ok(());
    }
    let cost = crate::estimate::estimate(&graph, store.as_ref(), needs.as_ref());
    let source = if cost.samples > 0 {
        format!(
            "{} cached segments, calibration {:.2}",
            cost.samples, cost.calibration
        )
    } else {
        "a benchmark just now; no cached timings yet".to_owned()
    };
    // The executor keeps every core busy with --jobs = cores, so wall time is about CPU time
    // over the cores.
    let cores = rayon::current_num_threads();
    println!(
        "estimated cost: {:.3e} particle-steps, {} of CPU, about {} on {cores} cores \
         ({:.3e} particle-steps/s per core and {:.2} ms per step; {source})",
        cost.particle_steps,
        human_seconds(cost.cpu_seconds),
        human_seconds(cost.cpu_seconds / cores as f64),
        1.0 / cost.speed.per_particle_step,
        cost.speed.per_step * 1e3
    );
    Ok(())
}

pub fn run(args: &RunArgs) -> Result<(), CliError> {
    let jobs = args
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if jobs == 0 {
        return Err(CliError::Input("--jobs must be at least 1".into()));
    }
    if args.executor != "local" {
        return Err(CliError::Input(format!(
            "--executor {}: not implemented yet; use --executor local",
            args.executor
        )));
    }
    let store = open_store(args.cache.as_deref())?;
    let Prepared {
        loaded,
        points,
        mut calibrated,
        mut graph,
    } = prepare(&args.study, Some(&store))?;
    let out_dir = args.results.join(&loaded.study.name);
    let opts = Options {
        jobs,
        fail_fast: args.fail_fast,
        logs: out_dir.join("logs"),
        target: args.target,
    };
    crate::interrupt::install();
    let mut outcome = executor::run(&graph, &store, &opts)?;
    // Calibration rounds: each runs the next trial of every point whose last one missed its
    // Mach number, until none waits (bounded by max_trials), a task fails or Ctrl-C.
    while args.target.is_none()
        && outcome.failed.is_empty()
        && !crate::interrupt::requested()
        && calibration::pending(&calibrated) > 0
    {
        let trials_before = calibration::trials(&calibrated);
        (calibrated, graph) = build(&args.study, &points, Some(&store))?;
        let next = calibration::pending(&calibrated);
        // A round without failures finishes every waiting trial; if none was found in the
        // cache afterwards, another round would only repeat it.
        if next > 0 && calibration::trials(&calibrated) == trials_before {
            return Err(CliError::Failed(format!(
                "driving calibration: {next} trial(s) ran but left no result in the cache; \
                 check `reynolds cache verify`"
            )));
        }
        if next > 0 {
            eprintln!("driving calibration: {next} point(s) run again at a corrected energy");
        }
        // With none waiting this only finds the accepted trials cached.
        outcome.absorb(executor::run(&graph, &store, &opts)?);
    }
    write_events(&out_dir.join("events.mcap"), &outcome.events)
        .map_err(|e| CliError::Failed(e.to_string()))?;
    let written = write_results(&graph, &calibrated, &store, &out_dir, &loaded)?;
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
    // One clear line first, then each failure with its log.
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

/// results/<study>/ from the cache, with calibration.csv where points calibrate.
fn write_results(
    graph: &Graph,
    calibrated: &[Calibrated],
    store: &Store,
    out_dir: &Path,
    loaded: &Loaded,
) -> Result<results::Written, CliError> {
    let failed = |e: results::ResultsError| CliError::Failed(e.to_string());
    let written = results::write(graph, store, out_dir, &loaded.study).map_err(failed)?;
    calibration::write(calibrated, out_dir).map_err(failed)?;
    if let Some(line) = calibration::describe(calibrated) {
        println!("{line}");
    }
    Ok(written)
}

fn write_events(path: &Path, events: &[(u64, Vec<u8>)]) -> Result<(), crate::mcap_log::McapError> {
    use crate::mcap_log::{McapFile, EVENTS_SCHEMA};
    let mut file = McapFile::create(path)?;
    let ch = file.channel("/events", "reynolds.TaskEvent", EVENTS_SCHEMA)?;
    file.write_all(events.iter().map(|(t, d)| (ch, *t, d.clone())).collect())?;
    file.finish()
}
