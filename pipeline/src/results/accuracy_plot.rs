//! speed-accuracy.png: error against CPU seconds, a panel per measure (`results/accuracy.rs`),
//! every point a marker (a colour per kernel and eta, a shape per Courant factor), the Pareto
//! front joined and its points labelled with their resolution.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::accuracy::{self, Accuracy, Measure};
use super::plots::{both, colour, curve, legend, log_log_chart, log_range, marker, Key, PlotError};
use super::rows::PointResult;
use reynolds_engine::KernelKind;

/// One marker: (CPU s, error, kernel-and-eta index, Courant index, on the front, nx).
type Mark = (f64, f64, usize, usize, bool, usize);

/// Draw `<stem>.png` and `.svg`; false (nothing drawn) without a measured accuracy.
pub(super) fn draw(
    stem: &Path,
    study: &str,
    rows: &[PointResult<'_>],
    acc: &[Option<Accuracy>],
) -> Result<bool, PlotError> {
    let measures = accuracy::measures(acc);
    let settings = settings(rows);
    let mut courants: Vec<f64> = rows
        .iter()
        .map(|r| r.tasks.point.engine.timestep.courant)
        .collect();
    courants.sort_by(f64::total_cmp);
    courants.dedup();
    let panels: Vec<(Measure, Vec<Mark>)> = measures
        .iter()
        .map(|&m| (m, marks(rows, acc, m, &courants, &settings)))
        .filter(|(_, marks)| !marks.is_empty())
        .collect();
    let x = log_range(panels.iter().flat_map(|(_, m)| m.iter().map(|p| p.0)), 1.3);
    let Some(x) = x else {
        return Ok(false);
    };
    let mut entries: Vec<(Key, String)> = settings
        .iter()
        .enumerate()
        .filter(|(k, _)| panels.iter().any(|(_, m)| m.iter().any(|p| p.2 == *k)))
        .map(|(k, (kernel, eta))| (Key::Shape(colour(k), 0), format!("{kernel}, eta {eta}")))
        .collect();
    for (i, c) in courants.iter().enumerate() {
        entries.push((Key::Shape(RGBColor(90, 90, 90), i), format!("Courant {c}")));
    }
    entries.push((Key::Line(RGBColor(0, 0, 0), 0), "Pareto front".to_owned()));
    let title = format!("{study}: error against cost");
    let key_w = 220;
    let size = (470 * panels.len() as u32 + key_w, 520);
    both(
        stem,
        size,
        |r| plot(r, &title, &x, &panels, &entries, key_w),
        |r| plot(r, &title, &x, &panels, &entries, key_w),
    )?;
    Ok(true)
}

/// The markers of `measure`'s points.
fn marks(
    rows: &[PointResult<'_>],
    acc: &[Option<Accuracy>],
    measure: Measure,
    courants: &[f64],
    settings: &[(KernelKind, f64)],
) -> Vec<Mark> {
    let front = accuracy::front(rows, acc, measure);
    (0..rows.len())
        .filter_map(|i| {
            let a = acc[i].filter(|a| a.measure == measure && a.reference != Some(i))?;
            let cpu = rows[i].cpu_seconds?;
            let p = &rows[i].tasks.point;
            let kernel = settings
                .iter()
                .position(|&(k, eta)| k == p.engine.kernel && eta == p.engine.eta)?;
            let courant = courants
                .iter()
                .position(|&c| c == p.engine.timestep.courant)
                .unwrap_or(0);
            (a.error > 0.0 && a.error.is_finite()).then_some((
                cpu,
                a.error,
                kernel,
                courant,
                front.contains(&i),
                p.base.resolution,
            ))
        })
        .collect()
}

/// The (kernel, eta) pairs of the rows, in kernel order then eta: a colour each.
fn settings(rows: &[PointResult<'_>]) -> Vec<(KernelKind, f64)> {
    let mut s: Vec<(KernelKind, f64)> = rows
        .iter()
        .map(|r| (r.tasks.point.engine.kernel, r.tasks.point.engine.eta))
        .collect();
    let order = |k: KernelKind| KernelKind::ALL.iter().position(|&a| a == k);
    s.sort_by(|a, b| order(a.0).cmp(&order(b.0)).then(a.1.total_cmp(&b.1)));
    s.dedup();
    s
}

fn plot<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    x: &std::ops::Range<f64>,
    panels: &[(Measure, Vec<Mark>)],
    entries: &[(Key, String)],
    key_w: u32,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let body = root.titled(title, ("sans-serif", 22)).map_err(e)?;
    let (plots, key) = body.split_horizontally(body.dim_in_pixel().0 as i32 - key_w as i32);
    let areas = plots.split_evenly((1, panels.len()));
    for (area, (measure, marks)) in areas.iter().zip(panels) {
        let y = log_range(marks.iter().map(|m| m.1), 1.5).unwrap_or(1e-3..1.0);
        let mut chart = log_log_chart(
            area,
            measure.title(),
            (x.clone(), "CPU seconds"),
            (y, "relative error"),
        )?;
        let mut line: Vec<(f64, f64)> = marks.iter().filter(|m| m.4).map(|m| (m.0, m.1)).collect();
        line.sort_by(|a, b| a.0.total_cmp(&b.0));
        curve(&mut chart, &line, RGBColor(0, 0, 0).stroke_width(1), 0)?;
        for &(cpu, err, kernel, courant, on_front, nx) in marks {
            let at = chart.backend_coord(&(cpu, err));
            marker(root, at, courant, colour(kernel)).map_err(e)?;
            if on_front {
                let style = ("sans-serif", 12).into_font().color(&BLACK);
                root.draw(&Text::new(format!("{nx}³"), (at.0 + 7, at.1 - 14), style))
                    .map_err(e)?;
            }
        }
    }
    legend(&key, entries, 60)
}
