//! report.md: what the study is, its figures and its table of points, and where the rest lies.

use std::fmt::Write as _;
use std::path::Path;

use super::rows::PointResult;
use crate::executor::Failure;
use crate::study::{Report, Study};

/// The report of `study`, `rows` of its `points` complete, with the `measured` sections (the
/// viscosities, the speed/accuracy trade: markdown, possibly empty), `figures` (file stem,
/// caption) and the tasks that `failed` in this run.
pub fn report(
    study: &Study,
    points: usize,
    rows: &[PointResult<'_>],
    measured: &str,
    figures: &[(String, String)],
    failed: &[Failure],
    dir: &Path,
) -> String {
    let mut md = format!("# {}\n\n", study.name);
    if !study.description.trim().is_empty() {
        let _ = writeln!(md, "{}\n", study.description.trim());
    }
    let rest = if rows.len() < points {
        " (rerun the study to finish the others)"
    } else {
        ""
    };
    let _ = writeln!(md, "{} of {points} points complete{rest}.\n", rows.len());
    for (name, caption) in figures {
        let svg = if dir.join(format!("{name}.svg")).is_file() {
            format!(" ([SVG]({name}.svg))")
        } else {
            String::new()
        };
        let _ = writeln!(md, "![{name}]({name}.png)\n\n{caption}{svg}\n");
    }
    md.push_str(measured);
    if study.report.contains(&Report::Summary) && !rows.is_empty() {
        md.push_str("## Points\n\n");
        md.push_str(
            "| point | nx | alpha_min | Mach (asked) | switch | Mach (achieved) | mean alpha \
             | Re estimate | Re measured | slope | momentum error | energy error | wall s |\n",
        );
        md.push_str("|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
        for row in rows {
            md.push_str(&table_row(row));
        }
        md.push('\n');
    }
    if !failed.is_empty() {
        md.push_str(&failures(failed, dir));
    }
    md.push_str(
        "Files: `summary.csv` (every column, with the task keys), `spectra/*.csv` (k, E, sigma), \
         `points/<point>/simulation.mcap` (diagnostics every step, spectra; Foxglove or the \
         Python `mcap` package), `events.mcap` (task events).\n",
    );
    md
}

fn table_row(row: &PointResult<'_>) -> String {
    let (p, r) = (&row.tasks.point, &row.reynolds);
    let cell = |v: Option<f64>| v.map_or("-".to_owned(), |v| format!("{v:.3}"));
    let small = |v: Option<f64>| v.map_or("-".to_owned(), |v| format!("{v:.1e}"));
    let c = row.conservation;
    format!(
        "| {} | {} | {} | {} | {} | {:.3} | {:.3} | {} | {} | {} | {} | {} | {:.1} |\n",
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
        small(c.map(|c| c.momentum_error)),
        small(c.and_then(|c| c.energy_error)),
        row.wall_seconds
    )
}

/// The failed tasks: what failed, the engine's or the task's diagnosis, the log (relative to
/// the report).
fn failures(failed: &[Failure], dir: &Path) -> String {
    let mut md = String::from(
        "## Failed\n\nThese tasks failed in this run; their points are not in the table (rerun the \
         same command to retry them).\n\n| task | diagnosis | log |\n|---|---|---|\n",
    );
    for f in failed {
        let cell = |s: &str| s.replace('|', "\\|").replace('\n', " ");
        let _ = writeln!(
            md,
            "| {} | {} | `{}` |",
            cell(&f.label),
            cell(&f.error),
            f.log.strip_prefix(dir).unwrap_or(&f.log).display()
        );
    }
    md.push('\n');
    md
}
