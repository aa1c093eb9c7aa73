//! results/<study>/ assembled from cache entries only (so `run` and a later `report` agree):
//! the points' results are read once ([`rows`]), then each format has one writer: [`csv`]
//! (summary.csv, spectra/*.csv), [`markdown`] (report.md), [`plots`] (PNG and SVG) and
//! [`mcap`] (points/<point>/simulation.mcap). Files are written to a temporary name and
//! renamed, so a reader never sees half a table.

use std::path::{Path, PathBuf};

use reynolds_cache::Store;

use crate::entries::EntryError;
use crate::executor::Failure;
use crate::graph::Graph;
use crate::mcap_log::McapError;
use crate::study::{Field, Report, Study};
use plots::{RePoint, Spectrum};
use rows::PointResult;

pub mod conservation;
pub mod csv;
pub mod markdown;
pub mod mcap;
pub mod plots;
pub mod rows;
pub mod slices;

/// Why results could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ResultsError {
    /// A file or folder could not be written.
    #[error("cannot write {}: {source}", path.display())]
    Io {
        /// The path.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The cache failed.
    #[error(transparent)]
    Cache(#[from] reynolds_cache::Error),
    /// An MCAP file could not be written.
    #[error(transparent)]
    Mcap(#[from] McapError),
    /// An entry's file could not be read.
    #[error(transparent)]
    File(#[from] EntryError),
    /// An entry did not hold what its kind promises.
    #[error("cache entry {key}: {why}")]
    Entry {
        /// The entry.
        key: String,
        /// What is wrong.
        why: String,
    },
}

pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ResultsError> {
    let io = |source| ResultsError::Io {
        path: path.to_owned(),
        source,
    };
    let tmp = path.with_extension(format!("tmp.{}", std::process::id()));
    std::fs::write(&tmp, bytes).map_err(io)?;
    std::fs::rename(&tmp, path).map_err(io)
}

impl ResultsError {
    /// The entry found corrupt while reading results, if that is why they failed.
    pub fn corrupt_key(&self) -> Option<reynolds_cache::Key> {
        match self {
            ResultsError::Cache(e) => crate::entries::corrupt_key(e),
            ResultsError::File(e) => e.corrupt_key(),
            _ => None,
        }
    }
}

/// What was written.
#[derive(Debug, Default)]
pub struct Written {
    /// Rows of summary.csv.
    pub rows: usize,
    /// Points without a complete result (not in the table).
    pub incomplete: usize,
    /// The folder.
    pub dir: PathBuf,
    /// Plots that could not be drawn (a view of the tables: reported, not fatal).
    pub warnings: Vec<String>,
}

/// Write results/<study>/ for the points of `graph` whose results are cached; report.md also
/// lists the tasks of this run that `failed`, with their diagnosis and log.
pub fn write(
    graph: &Graph,
    store: &Store,
    dir: &Path,
    study: &Study,
    failed: &[Failure],
) -> Result<Written, ResultsError> {
    let spectra = study.report.contains(&Report::Spectra);
    let (rows, incomplete) = rows::collect(graph, store, spectra)?;
    mkdir(dir)?;
    for row in &rows {
        let p = &row.tasks.point;
        mcap::simulation(graph, store, row.tasks, &dir.join("points").join(&p.id))?;
    }
    if spectra {
        let spectra_dir = dir.join("spectra");
        mkdir(&spectra_dir)?;
        for row in &rows {
            for (field, avg) in &row.averages {
                let name = format!("{}-{}.csv", row.tasks.point.id, field.name());
                write_atomic(&spectra_dir.join(name), csv::spectrum(avg).as_bytes())?;
            }
        }
    }
    if study.report.contains(&Report::Summary) {
        write_atomic(&dir.join("summary.csv"), csv::summary(&rows).as_bytes())?;
    }
    let (mut figures, mut warnings) = figures(study, dir, &rows);
    if study.report.contains(&Report::Slices) {
        let mut all = Vec::new();
        for row in &rows {
            let label = row.tasks.point.id.clone();
            all.extend(slices::of_point(graph, store, row.tasks, label)?);
        }
        match slices::draw(&dir.join("slices"), &all) {
            Ok(true) => figures.push((
                "slices".to_owned(),
                "Midplane slices (z = L/2) at each point's last snapshot: |v|, density and \
                 |curl v|^2, interpolated to the spectra's grid (Price 2012 Fig. 1); six points \
                 per file (slices-2.png, ... for more)."
                    .to_owned(),
            )),
            Ok(false) => {}
            Err(e) => warnings.push(format!("cannot draw slices.png: {e}")),
        }
    }
    let md = markdown::report(study, graph.points.len(), &rows, &figures, failed, dir);
    write_atomic(&dir.join("report.md"), md.as_bytes())?;
    Ok(Written {
        rows: rows.len(),
        incomplete,
        dir: dir.to_owned(),
        warnings,
    })
}

fn mkdir(d: &Path) -> Result<(), ResultsError> {
    std::fs::create_dir_all(d).map_err(|source| ResultsError::Io {
        path: d.to_owned(),
        source,
    })
}

/// The plots the study asks for, as (file stem, caption) of those drawn, and why any could not
/// be drawn.
fn figures(
    study: &Study,
    dir: &Path,
    rows: &[PointResult<'_>],
) -> (Vec<(String, String)>, Vec<String>) {
    let (mut figures, mut warnings) = (Vec::new(), Vec::new());
    let mut plot = |name: &str, caption: &str, drawn: Result<bool, plots::PlotError>| match drawn {
        Ok(true) => figures.push((name.to_owned(), caption.to_owned())),
        Ok(false) => {}
        Err(e) => warnings.push(e.to_string()),
    };
    if study.report.contains(&Report::ReVsMach) {
        let title = format!("{}: Reynolds number against Mach number", study.name);
        let points: Vec<RePoint> = rows.iter().map(re_point).collect();
        let drawn = plots::re_vs_mach(&dir.join("re-vs-mach"), &title, &points);
        plot(
            "re-vs-mach",
            "Reynolds number against rms Mach number: filled, measured from the flow \
             (energy budget and enstrophy); open, Price (2012) Eq. 3 from the measured alpha, \
             Mach number and h.",
            drawn,
        );
    }
    if study.report.contains(&Report::Spectra) {
        let title = format!("{}: compensated velocity spectra", study.name);
        let velocity: Vec<Spectrum> = rows
            .iter()
            .flat_map(|row| {
                let velocity = row.averages.iter().filter(|a| a.0 == Field::Velocity);
                velocity.map(|(_, avg)| Spectrum {
                    label: row.tasks.point.id.clone(),
                    k: avg.k.clone(),
                    e: avg.mean.clone(),
                })
            })
            .collect();
        let drawn = plots::spectra(&dir.join("spectra"), &title, &velocity);
        plot(
            "spectra",
            "Time-averaged velocity power spectra times k^(5/3): a Kolmogorov inertial range \
             is flat.",
            drawn,
        );
    }
    (figures, warnings)
}

fn re_point(row: &PointResult<'_>) -> RePoint {
    let (p, r) = (&row.tasks.point, &row.reynolds);
    RePoint {
        series: format!(
            "{} alpha_min {}, nx {}",
            p.switch.name(),
            p.alpha_min,
            p.base.resolution
        ),
        mach: r.mach_rms,
        estimate: r.re_estimate,
        measured: r.re_measured,
    }
}
