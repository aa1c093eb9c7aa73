//! `results/<study>/` assembled from cache entries only (so `run` and a later `report` agree):
//! the points' results are read once ([`rows`]), then each format has one writer: [`csv`]
//! (summary.csv, spectra/*.csv), [`markdown`] (report.md), [`plots`] (PNG and SVG) and
//! [`mcap`] (`points/<point>/simulation.mcap`). Files are written to a temporary name and
//! renamed, so a reader never sees half a table.

use std::path::{Path, PathBuf};

use reynolds_cache::Store;

use crate::entries::EntryError;
use crate::executor::Failure;
use crate::graph::Graph;
use crate::mcap_log::McapError;
use crate::study::{Field, Point, Report, Study, Switch};
use plots::{RePoint, Spectrum};
use rows::PointResult;

pub mod accuracy;
mod accuracy_plot;
pub mod conservation;
pub mod csv;
pub mod markdown;
pub mod mcap;
pub mod plots;
pub mod rows;
pub mod slices;
pub mod viscosity;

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

/// Write `results/<study>/` for the points of `graph` whose results are cached; report.md also
/// lists the tasks of this run that `failed`, with their diagnosis and log.
pub fn write(
    graph: &Graph,
    store: &Store,
    dir: &Path,
    study: &Study,
    failed: &[Failure],
) -> Result<Written, ResultsError> {
    let spectra = study.report.contains(&Report::Spectra);
    // The driven points' accuracy compares their spectra (`accuracy.rs`).
    let driven = graph.points.iter().any(|p| accuracy::driven(&p.point));
    let (rows, incomplete) = rows::collect(graph, store, spectra || driven)?;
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
    let viscosity = viscosity::of_rows(graph, &rows);
    let accuracy = accuracy::of_rows(&rows, &viscosity);
    if study.report.contains(&Report::Summary) {
        let summary = csv::summary(&rows, &viscosity, &accuracy);
        write_atomic(&dir.join("summary.csv"), summary.as_bytes())?;
    }
    let (mut figures, mut warnings) = figures(study, dir, &rows);
    match accuracy_plot::draw(&dir.join("speed-accuracy"), &study.name, &rows, &accuracy) {
        Ok(true) => figures.push((
            "speed-accuracy".to_owned(),
            "Error against CPU seconds, a panel per measure: every point (a colour per \
             kernel and eta, a marker per Courant factor), the Pareto front joined."
                .to_owned(),
        )),
        Ok(false) => {}
        Err(e) => warnings.push(e.to_string()),
    }
    if study.report.contains(&Report::Slices) {
        let mut all = Vec::new();
        let machs = distinct(&rows, |p| p.base.mach).len();
        for row in &rows {
            let p = &row.tasks.point;
            let nx = p.base.resolution;
            let label = format!(
                "{}, {nx}³{}{}",
                viscosity_name(p),
                mach_name(p, machs),
                other_axes(study, p)
            );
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
    // The sections of what the points measured: the viscosities, the speed/accuracy trade.
    let measured = viscosity::section(&rows, &viscosity) + &accuracy::section(&rows, &accuracy);
    let md = markdown::report(
        study,
        graph.points.len(),
        &rows,
        &measured,
        &figures,
        failed,
        dir,
    );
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
        let drawn = plots::re_vs_mach(&dir.join("re-vs-mach"), &title, &re_points(study, rows));
        plot(
            "re-vs-mach",
            "Reynolds number against the rms Mach number achieved, per viscosity and \
             resolution: left, Price (2012) Eq. 3 from the measured mean alpha, Mach number \
             and h; right, measured from the flow (dissipation from the energy budget over the \
             enstrophy). The dashed line is Re proportional to M.",
            drawn,
        );
    }
    if study.report.contains(&Report::Spectra) {
        let title = format!("{}: compensated velocity spectra", study.name);
        let drawn = plots::spectra(&dir.join("spectra"), &title, &spectra(study, rows));
        plot(
            "spectra",
            "Time-averaged velocity power spectra times k^(5/3), up to the Nyquist wavenumber \
             of each grid, with 1-sigma bands over the snapshots: a Kolmogorov inertial range \
             is flat (dashed line).",
            drawn,
        );
    }
    (figures, warnings)
}

/// Whether a point's alpha is constant: the constant switch, or a switch whose floor is its
/// ceiling.
fn constant_alpha(p: &Point) -> bool {
    viscosity::constant_alpha(p).is_some()
}

/// A point's viscosity for readers: "Morris & Monaghan, alpha_min 0.05", "constant alpha = 1"
/// (a switch whose floor is its ceiling is a constant alpha), with Balsara and explicit
/// viscosity where on.
fn viscosity_name(p: &Point) -> String {
    let v = &p.engine.viscosity;
    let mut name = match p.switch {
        _ if constant_alpha(p) => format!("constant alpha = {}", v.alpha_max),
        Switch::CullenDehnen => format!("Cullen & Dehnen, alpha_min {}", v.alpha_min),
        _ => format!("Morris & Monaghan, alpha_min {}", v.alpha_min),
    };
    if v.balsara {
        name.push_str(", Balsara");
    }
    if v.nu > 0.0 {
        name.push_str(&format!(", nu {}", v.nu));
    }
    name
}

/// ", Mach 0.3" where the study's points ask for `machs` > 1 Mach numbers; nothing where all ask
/// for one (then it names an aim, which the achieved Mach number of the summary may be far from).
fn mach_name(p: &Point, machs: usize) -> String {
    if machs > 1 {
        format!(", Mach {}", p.base.mach)
    } else {
        String::new()
    }
}

/// The values of the grid axes a plot's series do not already say (resolution, Mach number,
/// the viscosity's name), e.g. ", seed 2": points differing only there are different series.
fn other_axes(study: &Study, p: &Point) -> String {
    let base = serde_json::to_value(&p.base).unwrap_or_default();
    let mut out = String::new();
    for axis in study.grid.keys() {
        let said = match axis.as_str() {
            "resolution" | "mach" | "viscosity.switch" | "viscosity.alpha_min" => true,
            "viscosity.balsara" | "viscosity.nu" => true,
            // A constant alpha's name gives it; a switch's starting alpha it does not.
            "viscosity.alpha" | "viscosity.alpha_max" => constant_alpha(p),
            _ => false,
        };
        if said {
            continue;
        }
        let value = axis.split('.').try_fold(&base, |v, k| v.get(k));
        match value {
            Some(serde_json::Value::String(s)) => out.push_str(&format!(", {axis} {s}")),
            Some(v) => out.push_str(&format!(", {axis} {v}")),
            None => {}
        }
    }
    out
}

/// The distinct values of `key` over `rows`, in order of first appearance.
fn distinct<T: PartialEq>(rows: &[PointResult<'_>], key: impl Fn(&Point) -> T) -> Vec<T> {
    let mut seen = Vec::new();
    for row in rows {
        let k = key(&row.tasks.point);
        if !seen.contains(&k) {
            seen.push(k);
        }
    }
    seen
}

/// The Re-vs-Mach points: a series per viscosity (a hue) and resolution and other axes (a
/// shade, darker for more particles).
fn re_points(study: &Study, rows: &[PointResult<'_>]) -> Vec<RePoint> {
    let names = distinct(rows, viscosity_name);
    let mut shades = distinct(rows, |p| (p.base.resolution, other_axes(study, p)));
    shades.sort();
    rows.iter()
        .map(|row| {
            let (p, r) = (&row.tasks.point, &row.reynolds);
            let name = viscosity_name(p);
            let nx = p.base.resolution;
            let other = other_axes(study, p);
            let shade = (nx, other.clone());
            RePoint {
                series: format!("{name}, {nx}³{other}"),
                family: names.iter().position(|n| *n == name).unwrap_or(0),
                shade: shades.iter().position(|s| *s == shade).unwrap_or(0),
                shades: shades.len(),
                mach: r.mach_rms,
                estimate: r.re_estimate,
                measured: r.re_measured,
            }
        })
        .collect()
}

/// The velocity spectra in panels: one per resolution, split by viscosity where a resolution
/// has more than [`plots::PANEL_SERIES`] spectra (and in chunks of that many beyond); a colour
/// per Mach number (per viscosity with one Mach number) and a line style per viscosity, the
/// same in every panel.
fn spectra(study: &Study, rows: &[PointResult<'_>]) -> Vec<Spectrum> {
    let names = distinct(rows, viscosity_name);
    let mut machs = distinct(rows, |p| p.base.mach);
    machs.sort_by(f64::total_cmp);
    let mut sizes = distinct(rows, |p| p.base.resolution);
    sizes.sort_unstable();
    let mut out = Vec::new();
    for nx in sizes {
        let mut mine: Vec<(usize, f64, Spectrum)> = Vec::new();
        for row in rows.iter().filter(|r| r.tasks.point.base.resolution == nx) {
            let p = &row.tasks.point;
            let name = viscosity_name(p);
            let family = names.iter().position(|n| *n == name).unwrap_or(0);
            for (_, avg) in row.averages.iter().filter(|a| a.0 == Field::Velocity) {
                let spectrum = Spectrum {
                    panel: format!("{nx}³ particles"),
                    label: format!(
                        "{name}{}{}",
                        mach_name(p, machs.len()),
                        other_axes(study, p)
                    ),
                    // A colour per Mach number, or per viscosity where all ask for one (the
                    // paper's Fig. 2: a colour per switch).
                    colour: if machs.len() > 1 {
                        machs.iter().position(|&m| m == p.base.mach).unwrap_or(0)
                    } else {
                        family
                    },
                    dash: family,
                    k: avg.k.clone(),
                    e: avg.mean.clone(),
                    sigma: avg.sigma.clone(),
                    // Shells are 2 pi n in a unit box; the grid resolves n <= cells / 2.
                    k_max: std::f64::consts::PI * p.grid as f64,
                };
                mine.push((family, p.base.mach, spectrum));
            }
        }
        mine.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
        let split = mine.len() > plots::PANEL_SERIES;
        for (family, name) in names.iter().enumerate() {
            let group: Vec<Spectrum> = mine
                .iter()
                .filter(|m| !split || m.0 == family)
                .map(|m| m.2.clone())
                .collect();
            let chunks = group.len().div_ceil(plots::PANEL_SERIES);
            for (c, chunk) in group.chunks(plots::PANEL_SERIES).enumerate() {
                for mut s in chunk.iter().cloned() {
                    if split {
                        s.panel = format!("{nx}³ particles, {name}");
                        s.label = s.label.replacen(&format!("{name}, "), "", 1);
                    }
                    if chunks > 1 {
                        s.panel = format!("{} ({} of {chunks})", s.panel, c + 1);
                    }
                    out.push(s);
                }
            }
            if !split {
                break;
            }
        }
    }
    distinct_looks(&mut out);
    out
}

/// Where two spectra of a panel would look alike (the same Mach number and viscosity: other
/// axes differ, e.g. the forcing seed), the panel's spectra take a colour each by position.
fn distinct_looks(spectra: &mut [Spectrum]) {
    let panels: Vec<String> = spectra.iter().map(|s| s.panel.clone()).collect();
    for panel in &panels {
        let mine = || spectra.iter().filter(|s| s.panel == *panel);
        let looks: Vec<(usize, usize)> = mine().map(|s| (s.colour, s.dash)).collect();
        let clash = looks
            .iter()
            .enumerate()
            .any(|(i, l)| looks[..i].contains(l));
        if clash {
            let in_panel = spectra.iter_mut().filter(|s| s.panel == *panel);
            for (i, s) in in_panel.enumerate() {
                s.colour = i;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::tests::{points, ANALYSIS};

    /// Spectra of one panel that would share colour and line style (a seed axis) get a colour
    /// each; panels without a clash keep the colour of their Mach number.
    #[test]
    fn spectra_in_a_panel_never_look_alike() {
        let spectrum = |panel: &str, colour| Spectrum {
            panel: panel.into(),
            label: String::new(),
            colour,
            dash: 0,
            k: vec![],
            e: vec![],
            sigma: vec![],
            k_max: 1.0,
        };
        let mut s = [
            spectrum("a", 2),
            spectrum("a", 2),
            spectrum("b", 2),
            spectrum("b", 3),
        ];
        distinct_looks(&mut s);
        let colours: Vec<usize> = s.iter().map(|s| s.colour).collect();
        assert_eq!(colours, [0, 1, 2, 3]);
    }

    /// Plots name a viscosity as a reader would: a switch whose floor is its ceiling is a
    /// constant alpha, not "morris-monaghan alpha_min 1".
    #[test]
    fn viscosities_are_named_for_readers() {
        let text = format!(
            "name: a\nbase: {{ viscosity: {{ switch: morris-monaghan }} }}\n\
             grid:\n  viscosity.alpha_min: [0.05, 1.0]\n{ANALYSIS}"
        );
        let names: Vec<String> = points(&text).iter().map(viscosity_name).collect();
        assert_eq!(
            names,
            ["Morris & Monaghan, alpha_min 0.05", "constant alpha = 1"]
        );
        let text = format!(
            "name: a\nbase: {{ viscosity: {{ switch: constant, alpha: 0.5, balsara: true }} }}\n\
             {ANALYSIS}"
        );
        assert_eq!(
            viscosity_name(&points(&text)[0]),
            "constant alpha = 0.5, Balsara"
        );
        let text = format!(
            "name: a\nbase: {{ viscosity: {{ switch: cullen-dehnen, alpha_min: 0.02 }} }}\n\
             {ANALYSIS}"
        );
        assert_eq!(
            viscosity_name(&points(&text)[0]),
            "Cullen & Dehnen, alpha_min 0.02"
        );
    }
}
