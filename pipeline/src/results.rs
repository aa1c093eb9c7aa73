//! results/<study>/ assembled from cache entries only (so `run` and a later `report` agree):
//! summary.csv, one row per complete point (docs/design.md Results), spectra/*.csv, the
//! plots (PNG and SVG) and report.md, which shows them with the table.
//! Files are written to a temporary name and renamed, so a reader never sees half a table.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use reynolds_cache::Store;

use crate::graph::{Graph, PointTasks};
use crate::mcap_log::{self, McapError, McapFile, DIAGNOSTICS_SCHEMA, SPECTRUM_SCHEMA};
use crate::plots::{self, RePoint, Spectrum};
use crate::study::{Report, Study};
use crate::tasks::{AverageOut, ReynoldsOut, SpectrumOut, StepLog};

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
    /// An entry did not hold what its kind promises.
    #[error("cache entry {key}: {why}")]
    Entry {
        /// The entry.
        key: String,
        /// What is wrong.
        why: String,
    },
}

/// The columns of summary.csv, in order. Re_measured and slope are empty where they cannot be
/// measured, cpu_seconds where a task did not record them.
pub const COLUMNS: &str = "point,nx,alpha_min,mach,switch,mach_rms,alpha_mean,h_mean,\
Re_estimate,Re_measured,slope,cpu_seconds,wall_seconds,key";

pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ResultsError> {
    let io = |source| ResultsError::Io {
        path: path.to_owned(),
        source,
    };
    let tmp = path.with_extension(format!("tmp.{}", std::process::id()));
    std::fs::write(&tmp, bytes).map_err(io)?;
    std::fs::rename(&tmp, path).map_err(io)
}

/// Shortest round-trip decimal, in exponent form outside [1e-4, 1e15) (plain `{}` would write
/// 1e-36 with 36 zeros).
fn num(v: f64) -> String {
    if v == 0.0 || (1e-4..1e15).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

fn opt(v: Option<f64>) -> String {
    v.map_or(String::new(), num)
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
}

/// Write results/<study>/ for the points of `graph` whose results are cached.
pub fn write(
    graph: &Graph,
    store: &Store,
    dir: &Path,
    study: &Study,
) -> Result<Written, ResultsError> {
    let report = &study.report[..];
    let mut re_points = Vec::new();
    let mut velocity_spectra = Vec::new();
    let mut table = String::new();
    let mkdir = |d: &Path| {
        std::fs::create_dir_all(d).map_err(|source| ResultsError::Io {
            path: d.to_owned(),
            source,
        })
    };
    mkdir(dir)?;
    let spectra_dir = dir.join("spectra");
    if report.contains(&Report::Spectra) {
        mkdir(&spectra_dir)?;
    }
    let mut csv = format!("{COLUMNS}\n");
    let mut out = Written {
        dir: dir.to_owned(),
        ..Written::default()
    };
    for pt in &graph.points {
        let key = graph.dag[pt.reynolds].key;
        let Some(entry) = store.get(&key)? else {
            out.incomplete += 1;
            continue;
        };
        let bad = |why: String| ResultsError::Entry {
            key: key.to_hex(),
            why,
        };
        let r: ReynoldsOut = serde_json::from_slice(&entry.read("reynolds.json")?)
            .map_err(|e| bad(e.to_string()))?;
        // CPU seconds only where every member task recorded them (a store shared with an older
        // build may hold entries without).
        let (mut wall, mut cpu) = (0.0, Some(0.0));
        for &m in &pt.members {
            if let Some(e) = store.get(&graph.dag[m].key)? {
                wall += e.manifest().wall_seconds;
                cpu = cpu.zip(e.manifest().cpu_seconds).map(|(a, b)| a + b);
            }
        }
        let p = &pt.point;
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            p.id,
            p.base.resolution,
            p.alpha_min,
            p.base.mach,
            p.switch.name(),
            num(r.mach_rms),
            num(r.alpha_mean),
            num(r.h_mean),
            opt(r.re_estimate),
            opt(r.re_measured),
            opt(r.slope),
            // Rounded to ms: more digits are noise.
            cpu.map_or(String::new(), |c| num((c * 1000.0).round() / 1000.0)),
            (wall * 1000.0).round() / 1000.0,
            key
        );
        out.rows += 1;
        re_points.push(RePoint {
            series: format!(
                "{} alpha_min {}, nx {}",
                p.switch.name(),
                p.alpha_min,
                p.base.resolution
            ),
            mach: r.mach_rms,
            estimate: r.re_estimate,
            measured: r.re_measured,
        });
        let cell = |v: Option<f64>| v.map_or("-".to_owned(), |v| format!("{v:.3}"));
        let _ = writeln!(
            table,
            "| {} | {} | {} | {} | {} | {:.3} | {:.3} | {} | {} | {} | {:.1} |",
            p.id,
            p.base.resolution,
            p.alpha_min,
            p.base.mach,
            p.switch.name(),
            r.mach_rms,
            r.alpha_mean,
            cell(r.re_estimate),
            cell(r.re_measured),
            cell(r.slope),
            wall
        );
        simulation_mcap(graph, store, pt, &dir.join("points").join(&p.id))?;
        if report.contains(&Report::Spectra) {
            for &(field, a) in &pt.averages {
                let akey = graph.dag[a].key;
                let Some(e) = store.get(&akey)? else { continue };
                let avg: AverageOut =
                    serde_json::from_slice(&e.read("average.json")?).map_err(|err| {
                        ResultsError::Entry {
                            key: akey.to_hex(),
                            why: err.to_string(),
                        }
                    })?;
                if field == crate::study::Field::Velocity {
                    velocity_spectra.push(Spectrum {
                        label: p.id.clone(),
                        k: avg.k.clone(),
                        e: avg.mean.clone(),
                    });
                }
                let mut text = String::from("k,E,sigma\n");
                for i in 0..avg.k.len() {
                    let (k, e, sd) = (avg.k[i], avg.mean[i], avg.sigma[i]);
                    let _ = writeln!(text, "{},{},{}", num(k), num(e), num(sd));
                }
                let name = format!("{}-{}.csv", p.id, field.name());
                write_atomic(&spectra_dir.join(name), text.as_bytes())?;
            }
        }
    }
    if report.contains(&Report::Summary) {
        write_atomic(&dir.join("summary.csv"), csv.as_bytes())?;
    }
    // Plots are a view of the tables: one that cannot be drawn is reported, not fatal.
    let mut figures = Vec::new();
    let mut plot = |name: &str, caption: &str, drawn: Result<bool, plots::PlotError>| match drawn {
        Ok(true) => figures.push((name.to_owned(), caption.to_owned())),
        Ok(false) => {}
        Err(e) => eprintln!("warning: {e}"),
    };
    if report.contains(&Report::ReVsMach) {
        let title = format!("{}: Reynolds number against Mach number", study.name);
        let drawn = plots::re_vs_mach(&dir.join("re-vs-mach"), &title, &re_points);
        plot(
            "re-vs-mach",
            "Reynolds number against rms Mach number: filled, measured from the flow \
             (energy budget and enstrophy); open, Price (2012) Eq. 3 from the measured alpha, \
             Mach number and h.",
            drawn,
        );
    }
    if report.contains(&Report::Spectra) {
        let title = format!("{}: compensated velocity spectra", study.name);
        let drawn = plots::spectra(&dir.join("spectra"), &title, &velocity_spectra);
        plot(
            "spectra",
            "Time-averaged velocity power spectra times k^(5/3): a Kolmogorov inertial range \
             is flat.",
            drawn,
        );
    }
    write_atomic(
        &dir.join("report.md"),
        report_md(study, graph, &out, &figures, &table).as_bytes(),
    )?;
    Ok(out)
}

/// report.md: what the study is, its figures and its table, and where the rest lies.
fn report_md(
    study: &Study,
    graph: &Graph,
    out: &Written,
    figures: &[(String, String)],
    table: &str,
) -> String {
    let mut md = format!("# {}\n\n", study.name);
    if !study.description.trim().is_empty() {
        let _ = writeln!(md, "{}\n", study.description.trim());
    }
    let _ = writeln!(
        md,
        "{} of {} points complete{}.\n",
        out.rows,
        graph.points.len(),
        if out.incomplete > 0 {
            " (rerun the study to finish the others)"
        } else {
            ""
        }
    );
    for (name, caption) in figures {
        let _ = writeln!(
            md,
            "![{name}]({name}.png)\n\n{caption} ([SVG]({name}.svg))\n"
        );
    }
    if study.report.contains(&Report::Summary) && out.rows > 0 {
        md.push_str("## Points\n\n");
        md.push_str(
            "| point | nx | alpha_min | Mach (asked) | switch | Mach (achieved) | mean alpha \
             | Re estimate | Re measured | slope | wall s |\n",
        );
        md.push_str("|---|---|---|---|---|---|---|---|---|---|---|\n");
        md.push_str(table);
        md.push('\n');
    }
    md.push_str(
        "Files: `summary.csv` (every column, with the task keys), `spectra/*.csv` (k, E, sigma), \
         `points/<point>/simulation.mcap` (diagnostics every step, spectra; Foxglove or the \
         Python `mcap` package), `events.mcap` (task events).\n",
    );
    md
}

fn parse<T: for<'a> serde::Deserialize<'a>>(
    bytes: &[u8],
    key: reynolds_cache::Key,
) -> Result<T, ResultsError> {
    serde_json::from_slice(bytes).map_err(|e| ResultsError::Entry {
        key: key.to_hex(),
        why: e.to_string(),
    })
}

/// `<dir>/simulation.mcap` of one point from its cached segments and spectra.
fn simulation_mcap(
    graph: &Graph,
    store: &Store,
    pt: &PointTasks,
    dir: &Path,
) -> Result<(), ResultsError> {
    let missing = |key: reynolds_cache::Key| ResultsError::Entry {
        key: key.to_hex(),
        why: "not in the cache".into(),
    };
    let mut file = McapFile::create(&dir.join("simulation.mcap"))?;
    let diag = file.channel("/diagnostics", "reynolds.Diagnostics", DIAGNOSTICS_SCHEMA)?;
    let spec = file.channel("/spectrum", "reynolds.Spectrum", SPECTRUM_SCHEMA)?;
    let mut messages = Vec::new();
    let mut e0 = None;
    for &seg in &pt.segments {
        let key = graph.dag[seg].key;
        let entry = store.get(&key)?.ok_or_else(|| missing(key))?;
        let text = entry.read("diagnostics.jsonl")?;
        for line in text.split(|&b| b == b'\n').filter(|l| !l.is_empty()) {
            let d: StepLog = parse(line, key)?;
            let total = d.kinetic_energy + d.internal_energy;
            let e0 = *e0.get_or_insert(total);
            let mut v = serde_json::to_value(&d).unwrap_or_default();
            if let serde_json::Value::Object(m) = &mut v {
                // The budget: what the driving put in and the box no longer holds was dissipated.
                m.insert("energy_injected".into(), d.driving_work.into());
                m.insert(
                    "energy_dissipated".into(),
                    (e0 + d.driving_work - total).into(),
                );
            }
            let data = serde_json::to_vec(&v).unwrap_or_default();
            messages.push((diag, mcap_log::sim_time_ns(d.t), data));
        }
    }
    for &(snap, field, sp) in &pt.spectra {
        let (skey, key) = (graph.dag[snap].key, graph.dag[sp].key);
        let snap_entry = store.get(&skey)?.ok_or_else(|| missing(skey))?;
        let d: StepLog = parse(&snap_entry.read("diagnostics.json")?, skey)?;
        let entry = store.get(&key)?.ok_or_else(|| missing(key))?;
        let s: SpectrumOut = parse(&entry.read("spectrum.json")?, key)?;
        let msg = serde_json::json!({
            "t": d.t, "field": field.name(), "k": s.k, "E": s.e, "modes": s.modes,
        });
        let data = serde_json::to_vec(&msg).unwrap_or_default();
        messages.push((spec, mcap_log::sim_time_ns(d.t), data));
    }
    file.write_all(messages)?;
    file.finish()?;
    Ok(())
}
