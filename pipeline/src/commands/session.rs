//! What `run`, `plan`, `status`, `report` and `cache gc` share: where the cache is, opening it,
//! and a study loaded, expanded, calibrated from the cache and built into its task graph.

use std::path::{Path, PathBuf};

use reynolds_cache::Store;

use super::CliError;
use crate::calibration::{self, Calibrated, CalibrationError};
use crate::executor::Failure;
use crate::graph::{self, Graph};
use crate::results;
use crate::study::{self, Loaded, Point};

/// The cache directory when neither `--cache` nor `REYNOLDS_CACHE` names one.
pub const DEFAULT_CACHE_DIR: &str = ".reynolds-cache";

/// `--cache`, else `$REYNOLDS_CACHE` (if not empty), else `./.reynolds-cache`.
pub fn cache_dir(arg: Option<&Path>) -> PathBuf {
    if let Some(dir) = arg {
        return dir.to_owned();
    }
    match std::env::var_os("REYNOLDS_CACHE") {
        Some(dir) if !dir.is_empty() => PathBuf::from(dir),
        _ => PathBuf::from(DEFAULT_CACHE_DIR),
    }
}

/// Open (or create) the cache at `dir` (resolved by [`cache_dir`]).
pub fn open_store(dir: Option<&Path>) -> Result<Store, CliError> {
    Ok(Store::open(cache_dir(dir))?.with_engine_version(env!("CARGO_PKG_VERSION")))
}

/// The cache at `dir` if there is one (of this layout or an older one, which `cache ls` lists
/// and `cache gc` removes); looking must not create a cache where there is none.
pub fn existing_store(dir: Option<&Path>) -> Result<Option<Store>, CliError> {
    let store = Store::open_existing(cache_dir(dir))?;
    Ok(store.map(|s| s.with_engine_version(env!("CARGO_PKG_VERSION"))))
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

/// Load, apply the `--set` overrides `sets`, expand and build, replaying calibrations from
/// `store`: every study error is bad input (exit 2).
pub fn prepare(path: &Path, sets: &[String], store: Option<&Store>) -> Result<Prepared, CliError> {
    let loaded = study::load_with(path, sets).map_err(|e| CliError::Input(e.to_string()))?;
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
pub fn build(
    path: &Path,
    points: &[Point],
    store: Option<&Store>,
) -> Result<(Vec<Calibrated>, Graph), CliError> {
    let located = |e: &dyn std::fmt::Display| CliError::Input(format!("{}: {e}", path.display()));
    let calibrated = calibration::resolve(points, store).map_err(|e| match e {
        CalibrationError::Key(k) => located(&k),
        CalibrationError::Cache(c) => CliError::Cache(c),
        e @ CalibrationError::Entry(_) => CliError::Failed(e.to_string()),
    })?;
    let graph = graph::build(&calibration::points(&calibrated)).map_err(|e| located(&e))?;
    Ok((calibrated, graph))
}

/// `results/<study>/` from the cache, with calibration.csv where points calibrate.
pub fn write_results(
    graph: &Graph,
    calibrated: &[Calibrated],
    store: &Store,
    out_dir: &Path,
    loaded: &Loaded,
    failures: &[Failure],
) -> Result<results::Written, CliError> {
    assemble(graph, calibrated, store, out_dir, loaded, failures)
        .map_err(|e| CliError::Failed(e.to_string()))
}

/// [`write_results`] with the results' own error (which may name a corrupt entry).
pub fn assemble(
    graph: &Graph,
    calibrated: &[Calibrated],
    store: &Store,
    out_dir: &Path,
    loaded: &Loaded,
    failures: &[Failure],
) -> Result<results::Written, results::ResultsError> {
    let written = results::write(graph, store, out_dir, &loaded.study, failures)?;
    for w in &written.warnings {
        eprintln!("warning: {w}");
    }
    calibration::write(calibrated, out_dir)?;
    if let Some(line) = calibration::describe(calibrated) {
        println!("{line}");
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flag_wins_over_environment() {
        assert_eq!(cache_dir(Some(Path::new("x"))), PathBuf::from("x"));
    }
}
