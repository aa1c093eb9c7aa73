//! Price (2012) Fig. 1 for a study's points: slices through the midplane z = L/2 of |v|, the
//! density and the enstrophy density |curl v|^2 at each point's last analysed snapshot, on the
//! grid of its spectra (the SPH interpolation the spectra use; curl by central differences on
//! that grid). `slices.png`: one row per field, one column per point (six per file; more
//! points continue in `slices-2.png`, ...), viridis (perceptually uniform) with a colour bar in
//! code units (box side L = 1, sound speed c_s = 1, mean density 1).

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use reynolds_cache::Store;
use reynolds_engine::analysis::{interpolate, GridSpec};

use super::ResultsError;
use crate::graph::{Graph, PointTasks};

/// One point's three midplane slices, each `n x n` (x fastest).
#[derive(Debug, Clone)]
pub struct Slices {
    /// Column title.
    pub label: String,
    /// Time of the snapshot.
    pub t: f64,
    /// Cells per side.
    pub n: usize,
    /// |v|, density, |curl v|^2.
    pub fields: [Vec<f64>; 3],
}

/// Row titles with units.
const FIELDS: [&str; 3] = ["|v| [c_s]", "density [mean]", "|curl v|^2 [(c_s/L)^2]"];

/// Points per file.
const COLUMNS: usize = 6;

/// The slices of `pt` at its last snapshot (`None` if it has none or it is not cached).
pub fn of_point(
    graph: &Graph,
    store: &Store,
    pt: &PointTasks,
    label: String,
) -> Result<Option<Slices>, ResultsError> {
    let Some((t, snap, particles)) = super::rows::last_snapshot(graph, store, pt)? else {
        return Ok(None);
    };
    let n = pt.point.grid;
    let grid = GridSpec::new(n, 1.0).map_err(|e| bad(graph, snap, &e))?;
    let kernel = pt.point.engine.kernel;
    let g = interpolate(kernel, &particles.sph(), &particles.velocities(), grid)
        .map_err(|e| bad(graph, snap, &e))?;
    let v = [g.normalised(0), g.normalised(1), g.normalised(2)];
    Ok(Some(Slices {
        label,
        t,
        n,
        fields: midplane(n, &v, &g.density),
    }))
}

fn bad(graph: &Graph, n: petgraph::graph::NodeIndex, e: &dyn std::fmt::Display) -> ResultsError {
    ResultsError::Entry {
        key: graph.dag[n].key.to_hex(),
        why: format!("its particles cannot be put on a grid: {e}"),
    }
}

/// |v|, density and |curl v|^2 in the plane k = n / 2 of the grids `v` (three components) and
/// `rho`, derivatives by second-order central differences (periodic).
pub fn midplane(n: usize, v: &[Vec<f64>; 3], rho: &[f64]) -> [Vec<f64>; 3] {
    let at = |i: usize, j: usize, k: usize| ((k % n) * n + (j % n)) * n + (i % n);
    let inv2dx = n as f64 / 2.0;
    // d(component c)/d(axis) at (i, j, k).
    let d = |c: usize, axis: usize, i: usize, j: usize, k: usize| {
        let (p, m) = match axis {
            0 => (at(i + 1, j, k), at(i + n - 1, j, k)),
            1 => (at(i, j + 1, k), at(i, j + n - 1, k)),
            _ => (at(i, j, k + 1), at(i, j, k + n - 1)),
        };
        (v[c][p] - v[c][m]) * inv2dx
    };
    let k = n / 2;
    let mut out = [vec![0.0; n * n], vec![0.0; n * n], vec![0.0; n * n]];
    for j in 0..n {
        for i in 0..n {
            let c = at(i, j, k);
            let s = j * n + i;
            out[0][s] = (v[0][c].powi(2) + v[1][c].powi(2) + v[2][c].powi(2)).sqrt();
            out[1][s] = rho[c];
            let wx = d(2, 1, i, j, k) - d(1, 2, i, j, k);
            let wy = d(0, 2, i, j, k) - d(2, 0, i, j, k);
            let wz = d(1, 0, i, j, k) - d(0, 1, i, j, k);
            out[2][s] = wx * wx + wy * wy + wz * wz;
        }
    }
    out
}

/// Panel size in pixels (the slice, its axes and its colour bar).
const PANEL: (u32, u32) = (370, 300);

/// Height of the band above each column naming its point.
const HEADER: u32 = 46;

/// Draw `slices` into `<stem>.png` (and `<stem>-2.png`, ... past six points). Returns whether
/// anything was drawn.
pub fn draw(stem: &Path, slices: &[Slices]) -> Result<bool, String> {
    super::plots::register_font();
    let base = stem
        .file_name()
        .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
    for (c, chunk) in slices.chunks(COLUMNS).enumerate() {
        let name = match c {
            0 => stem.with_extension("png"),
            c => stem.with_file_name(format!("{base}-{}.png", c + 1)),
        };
        let tmp = name.with_extension(format!("tmp{}.png", std::process::id()));
        let size = (PANEL.0 * chunk.len() as u32 + 20, 3 * PANEL.1 + HEADER + 20);
        {
            let root = BitMapBackend::new(&tmp, size).into_drawing_area();
            page(&root, chunk)?;
            root.present().map_err(|e| e.to_string())?;
        }
        std::fs::rename(&tmp, &name).map_err(|e| format!("{}: {e}", name.display()))?;
    }
    Ok(!slices.is_empty())
}

/// A point's name in at most two lines of about 40 characters, broken after a comma.
fn header_lines(label: &str) -> Vec<String> {
    let mut lines: Vec<String> = vec![String::new()];
    for part in label.split(", ") {
        let n = lines.len();
        let last = &mut lines[n - 1];
        if !last.is_empty() && last.chars().count() + part.chars().count() > 40 && n < 2 {
            last.push(',');
            lines.push(part.to_owned());
        } else {
            if !last.is_empty() {
                last.push_str(", ");
            }
            last.push_str(part);
        }
    }
    lines
}

fn page<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    slices: &[Slices],
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let root = root.margin(10, 10, 10, 10);
    let (header, body) = root.split_vertically(HEADER);
    let heads = header.split_evenly((1, slices.len()));
    for (head, s) in heads.iter().zip(slices) {
        let (w, _) = head.dim_in_pixel();
        let mut lines = header_lines(&s.label);
        lines.push(format!("t = {}", s.t));
        for (l, text) in lines.iter().enumerate() {
            let style = TextStyle::from(("sans-serif", 13).into_font()).pos(
                plotters::style::text_anchor::Pos::new(
                    plotters::style::text_anchor::HPos::Center,
                    plotters::style::text_anchor::VPos::Top,
                ),
            );
            head.draw_text(text, &style, (w as i32 / 2, 14 * l as i32))
                .map_err(e)?;
        }
    }
    let panels = body.split_evenly((3, slices.len()));
    for (row, field) in FIELDS.iter().enumerate() {
        for (col, s) in slices.iter().enumerate() {
            panel(
                &panels[row * slices.len() + col],
                field,
                s.n,
                &s.fields[row],
            )?;
        }
    }
    Ok(())
}

/// One slice with its colour bar.
fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    n: usize,
    values: &[f64],
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let (lo, hi) = values
        .iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let (lo, hi) = if lo < hi {
        (lo, hi)
    } else {
        (lo - 0.5, lo + 0.5)
    };
    let (width, _) = area.dim_in_pixel();
    let (map, bar) = area.split_horizontally(width.saturating_sub(88));
    let mut chart = ChartBuilder::on(&map)
        .caption(title, ("sans-serif", 14))
        .margin(4)
        .x_label_area_size(30)
        .y_label_area_size(38)
        .build_cartesian_2d(0.0..1.0, 0.0..1.0)
        .map_err(e)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("x [L]")
        .y_desc("y [L]")
        .x_labels(3)
        .y_labels(3)
        .x_label_formatter(&super::plots::tick)
        .y_label_formatter(&super::plots::tick)
        .label_style(("sans-serif", 11))
        .draw()
        .map_err(e)?;
    let dx = 1.0 / n as f64;
    let colour = |v: f64| ViridisRGB.get_color_normalized(v, lo, hi);
    chart
        .draw_series((0..n * n).map(|s| {
            let (i, j) = ((s % n) as f64, (s / n) as f64);
            Rectangle::new(
                [(i * dx, j * dx), ((i + 1.0) * dx, (j + 1.0) * dx)],
                colour(values[s]).filled(),
            )
        }))
        .map_err(e)?;
    colour_bar(&bar, lo, hi)
}

/// The colour bar of a panel: viridis from `lo` to `hi`, labelled.
fn colour_bar<DB: DrawingBackend>(
    bar: &DrawingArea<DB, Shift>,
    lo: f64,
    hi: f64,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let mut scale = ChartBuilder::on(bar)
        .margin_top(24)
        .margin_bottom(34)
        .margin_left(6)
        .margin_right(46)
        .build_cartesian_2d(0.0..1.0, lo..hi)
        .map_err(e)?;
    let steps = 64;
    let dv = (hi - lo) / f64::from(steps);
    scale
        .draw_series((0..steps).map(|s| {
            let v0 = lo + dv * f64::from(s);
            Rectangle::new(
                [(0.0, v0), (1.0, v0 + dv)],
                ViridisRGB
                    .get_color_normalized(v0 + 0.5 * dv, lo, hi)
                    .filled(),
            )
        }))
        .map_err(e)?;
    // Labels to the right of the bar, at five values.
    let style = ("sans-serif", 11).into_font().color(&BLACK);
    for i in 0..5 {
        let v = lo + (hi - lo) * f64::from(i) / 4.0;
        let (x, y) = scale.backend_coord(&(1.0, v));
        let label = super::plots::tick(&v);
        bar.draw_text(
            &label,
            &style,
            (
                x - bar.get_base_pixel().0 + 4,
                y - bar.get_base_pixel().1 - 6,
            ),
        )
        .map_err(e)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Column titles break after a comma, at about 40 characters, into two lines at most.
    #[test]
    fn headers_break_after_commas() {
        let short = header_lines("constant alpha = 1, 32³");
        assert_eq!(short, ["constant alpha = 1, 32³"]);
        let long = header_lines("Morris & Monaghan, alpha_min 0.05, 64³, seed 2, eos isothermal");
        assert_eq!(long.len(), 2, "{long:?}");
        assert_eq!(long[0], "Morris & Monaghan, alpha_min 0.05, 64³,");
        assert!(long[1].starts_with("seed 2"), "{long:?}");
    }

    /// A shear flow v_y = sin(2 pi x) has |curl v|^2 = (2 pi cos(2 pi x))^2: central
    /// differences get it to (sin(k dx) / (k dx))^2, 0.4% at 32 cells.
    #[test]
    fn midplane_enstrophy_of_a_shear_wave() {
        let n = 32;
        let tau = std::f64::consts::TAU;
        let x = |i: usize| (i as f64 + 0.5) / n as f64;
        let mut vy = vec![0.0; n * n * n];
        for (idx, v) in vy.iter_mut().enumerate() {
            *v = (tau * x(idx % n)).sin();
        }
        let v = [vec![0.0; n * n * n], vy, vec![0.0; n * n * n]];
        let rho = vec![1.0; n * n * n];
        let [speed, density, enstrophy] = midplane(n, &v, &rho);
        let kdx = tau / n as f64;
        let factor = (kdx.sin() / kdx).powi(2);
        for j in 0..n {
            for i in 0..n {
                let s = j * n + i;
                let exact = (tau * (tau * x(i)).cos()).powi(2) * factor;
                assert!(
                    (enstrophy[s] - exact).abs() < 1e-9,
                    "({i}, {j}): {}",
                    enstrophy[s]
                );
                assert!((speed[s] - (tau * x(i)).sin().abs()).abs() < 1e-12);
                assert_eq!(density[s], 1.0);
            }
        }
    }
}
