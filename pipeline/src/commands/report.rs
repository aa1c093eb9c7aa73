//! `reynolds report STUDY`: rebuild `results/<study>/` from the cache only; runs nothing.

use std::path::PathBuf;

use clap::Args;

use super::session::{cache_dir, existing_store, prepare, write_results, Prepared};
use super::CliError;

/// Arguments of `reynolds report`.
#[derive(Debug, Args)]
pub struct ReportArgs {
    /// The study file.
    pub study: PathBuf,
    /// Change the study: PATH=VALUE, PATH a dotted path of the file's keys (base.resolution,
    /// grid.mach), VALUE YAML (32, [0.3, 1]); repeatable, applied in order (studies/README.md).
    #[arg(long = "set", value_name = "PATH=VALUE")]
    pub set: Vec<String>,
    /// Cache directory [default: $REYNOLDS_CACHE, else ./.reynolds-cache].
    #[arg(long, value_name = "DIR")]
    pub cache: Option<PathBuf>,
    /// Results root: results go to `DIR/<study name>/`.
    #[arg(long, value_name = "DIR", default_value = "results")]
    pub results: PathBuf,
}

/// Write `results/<study>/` from what the cache holds (exit 2 without a cache).
pub fn run(args: &ReportArgs) -> Result<(), CliError> {
    let Some(store) = existing_store(args.cache.as_deref())? else {
        return Err(CliError::Input(format!(
            "no cache at {}: run the study first, or give --cache DIR",
            cache_dir(args.cache.as_deref()).display()
        )));
    };
    let Prepared {
        loaded,
        calibrated,
        graph,
        ..
    } = prepare(&args.study, &args.set, Some(&store))?;
    let out_dir = args.results.join(&loaded.study.name);
    let written = write_results(&graph, &calibrated, &store, &out_dir, &loaded, &[])?;
    println!(
        "results: {} ({} of {} points complete)",
        written.dir.display(),
        written.rows,
        graph.points.len()
    );
    Ok(())
}
