//! `reynolds plan STUDY` and `reynolds status STUDY`: a study's task graph, counted per kind as
//! cached or still to run, with `plan`'s estimate of what is left to simulate.

use std::path::PathBuf;

use clap::Args;
use petgraph::graph::NodeIndex;

use super::session::{existing_store, prepare, Prepared};
use super::CliError;
use crate::calibration;
use crate::estimate::{self, Cost};
use crate::graph::{Graph, Kind};
use crate::plan::{self, Needs};

/// Arguments of `reynolds plan`.
#[derive(Debug, Args)]
pub struct PlanArgs {
    /// The study file.
    pub study: PathBuf,
    /// Change the study: PATH=VALUE, PATH a dotted path of the file's keys (base.resolution,
    /// grid.mach), VALUE YAML (32, [0.3, 1]); repeatable, applied in order (studies/README.md).
    #[arg(long = "set", value_name = "PATH=VALUE")]
    pub set: Vec<String>,
    /// Cache directory [default: $REYNOLDS_CACHE, else ./.reynolds-cache].
    #[arg(long, value_name = "DIR")]
    pub cache: Option<PathBuf>,
    /// Skip the cost estimate (and its short benchmark).
    #[arg(long)]
    pub no_estimate: bool,
}

fn human_seconds(s: f64) -> String {
    match s {
        s if s < 120.0 => format!("{s:.1} s"),
        s if s < 7200.0 => format!("{:.1} min", s / 60.0),
        s => format!("{:.1} h", s / 3600.0),
    }
}

/// Print the plan (with `no_estimate`, the status).
pub fn run(args: &PlanArgs) -> Result<(), CliError> {
    // Planning must not create a cache where there is none: without one, nothing is cached.
    let store = existing_store(args.cache.as_deref())?;
    let Prepared {
        loaded,
        calibrated,
        graph,
        ..
    } = prepare(&args.study, &args.set, store.as_ref())?;
    let needs = match &store {
        Some(s) => Some(plan::needs(&graph, s, None)?),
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
    print_counts(&graph, needs.as_ref());
    if let Some(line) = calibration::describe(&calibrated) {
        println!("{line}; the tasks above are the current trials, a trial that misses adds one");
    }
    if !args.no_estimate {
        print_estimate(&estimate::estimate(&graph, store.as_ref(), needs.as_ref()));
    }
    Ok(())
}

/// Tasks per kind: total, cached, to run.
fn print_counts(graph: &Graph, needs: Option<&Needs>) {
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
            .map(NodeIndex::index)
            .collect();
        let (cached, run) = match needs {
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
}

fn print_estimate(cost: &Cost) {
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
}
