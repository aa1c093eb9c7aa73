//! Plots of `results/<study>/`, each as PNG and SVG (docs/design.md Results): Reynolds number
//! against Mach number, and compensated velocity spectra. Text uses DejaVu Sans embedded in the
//! binary through plotters' ab_glyph backend, so no system font library is needed.

use std::path::Path;

use plotters::coord::combinators::{BindKeyPoints, WithKeyPoints};
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// DejaVu Sans (Bitstream Vera licence, shipped beside it in assets/).
const FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// A failed plot (reported, not fatal: the tables are the results, plots a view of them).
#[derive(Debug, thiserror::Error)]
#[error("cannot draw {path}: {why}")]
pub struct PlotError {
    path: String,
    why: String,
}

pub(super) fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // Only fails for bytes that are not a font: these are, checked by the tests.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// One point of the Re-vs-Mach plot.
#[derive(Debug, Clone)]
pub struct RePoint {
    /// The series it belongs to, as its legend says it (e.g. "Morris & Monaghan, alpha_min
    /// 0.05, 32³").
    pub series: String,
    /// Its colour: a hue per `family` (the viscosity), a shade per `shade` of `shades` (the
    /// resolution, darker for more particles).
    pub family: usize,
    /// See `family`.
    pub shade: usize,
    /// See `family`.
    pub shades: usize,
    /// Achieved rms Mach number.
    pub mach: f64,
    /// Price 2012 Eq. 3 from the measured alpha, Mach and h.
    pub estimate: Option<f64>,
    /// Measured from the flow's energy budget and enstrophy.
    pub measured: Option<f64>,
}

/// One time-averaged spectrum (k, E, sigma) to draw compensated, k^(5/3) E(k), with its 1-sigma
/// band, in its panel.
#[derive(Debug, Clone)]
pub struct Spectrum {
    /// Title of its panel (e.g. "32³ particles"); panels come in order of first appearance.
    pub panel: String,
    /// Legend text.
    pub label: String,
    /// Index of its colour (the same index is the same colour in every panel).
    pub colour: usize,
    /// Solid (0), dashed (1) or dotted (2 and above) line: the viscosity.
    pub dash: usize,
    /// Shell wavenumbers.
    pub k: Vec<f64>,
    /// E(k).
    pub e: Vec<f64>,
    /// Its standard deviation over the snapshots.
    pub sigma: Vec<f64>,
    /// The largest shell drawn: the grid's Nyquist wavenumber (beyond it the shells are the
    /// grid's corners, not resolved modes).
    pub k_max: f64,
}

/// Most series in a spectra panel (more is a tangle; the caller splits panels to keep within).
pub const PANEL_SERIES: usize = 8;

/// Draw into `<stem>.png` and `<stem>.svg`, each written under a temporary name and renamed, so
/// no half-drawn file is ever left as final.
pub(super) fn both(
    stem: &Path,
    size: (u32, u32),
    png: impl FnOnce(&DrawingArea<BitMapBackend, Shift>) -> Result<(), String>,
    svg: impl FnOnce(&DrawingArea<SVGBackend, Shift>) -> Result<(), String>,
) -> Result<(), PlotError> {
    register_font();
    let err = |path: &Path, why: String| PlotError {
        path: path.display().to_string(),
        why,
    };
    let tmp = |ext: &str| stem.with_extension(format!("tmp{}.{ext}", std::process::id()));
    let (png_tmp, svg_tmp) = (tmp("png"), tmp("svg"));
    {
        let root = BitMapBackend::new(&png_tmp, size).into_drawing_area();
        png(&root).map_err(|w| err(&png_tmp, w))?;
        root.present().map_err(|e| err(&png_tmp, e.to_string()))?;
    }
    {
        let root = SVGBackend::new(&svg_tmp, size).into_drawing_area();
        svg(&root).map_err(|w| err(&svg_tmp, w))?;
        root.present().map_err(|e| err(&svg_tmp, e.to_string()))?;
    }
    for (from, ext) in [(png_tmp, "png"), (svg_tmp, "svg")] {
        let to = stem.with_extension(ext);
        std::fs::rename(&from, &to).map_err(|e| err(&to, e.to_string()))?;
    }
    Ok(())
}

/// A log axis range around the positive values, padded by a factor `pad` each way, and at least
/// a factor 4 wide (so that it holds two labelled ticks).
pub(super) fn log_range(
    values: impl Iterator<Item = f64>,
    pad: f64,
) -> Option<std::ops::Range<f64>> {
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for v in values.filter(|v| v.is_finite() && *v > 0.0) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    (hi > 0.0).then(|| {
        let (lo, hi) = (lo / pad, hi * pad);
        let centre = (lo * hi).sqrt();
        if hi / lo < 4.0 {
            centre / 2.0..centre * 2.0
        } else {
            lo..hi
        }
    })
}

/// A tick label with at most three significant digits (0.3, 20, 1e-6), not the float's
/// full round-trip text.
pub(super) fn tick(v: &f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if (1e-3..1e5).contains(&a) {
        let digits = (2 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{v:.digits$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_owned()
        } else {
            s
        }
    } else {
        format!("{v:.0e}")
    }
}

/// Labelled ticks of a log axis over `r`: 1, 2 and 5 times the powers of ten (only the powers
/// over more than four decades, 1, 2, 3 and 5 within about one), so that the labels of a decade
/// (10, 20, ..., 90, 100) cannot run into each other ("90100"); and unlabelled grid lines at
/// every integer multiple of the powers of ten.
fn log_ticks(r: &std::ops::Range<f64>) -> (Vec<f64>, Vec<f64>) {
    let decades = (r.end / r.start).log10();
    let labelled: &[f64] = match decades {
        d if d < 1.2 => &[1.0, 2.0, 3.0, 5.0],
        d if d <= 4.0 => &[1.0, 2.0, 5.0],
        _ => &[1.0],
    };
    let (mut bold, mut light) = (Vec::new(), Vec::new());
    let mut power = 10f64.powf(r.start.log10().floor());
    while power <= r.end && bold.len() + light.len() < 1000 {
        for m in 1..10 {
            let v = f64::from(m) * power;
            if r.contains(&v) {
                light.push(v);
                if labelled.contains(&f64::from(m)) {
                    bold.push(v);
                }
            }
        }
        power *= 10.0;
    }
    (bold, light)
}

type LogAxis = WithKeyPoints<LogCoord<f64>>;
type LogLog = Cartesian2d<LogAxis, LogAxis>;

/// A log axis over `r` with the ticks of [`log_ticks`].
fn log_axis(r: std::ops::Range<f64>) -> LogAxis {
    let (bold, light) = log_ticks(&r);
    r.log_scale().with_key_points(bold).with_light_points(light)
}

/// A log-log panel with a caption, short tick labels and labelled axes.
pub(super) fn log_log_chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    caption: &str,
    (x, x_desc): (std::ops::Range<f64>, &str),
    (y, y_desc): (std::ops::Range<f64>, &str),
) -> Result<ChartContext<'a, DB, LogLog>, String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 17))
        .margin(10)
        .margin_right(18)
        .x_label_area_size(48)
        .y_label_area_size(78)
        .build_cartesian_2d(log_axis(x), log_axis(y))
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 15))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(215, 215, 215))
        .draw()
        .map_err(e)?;
    Ok(chart)
}

/// Eight colours told apart also by most colour-blind readers (Okabe & Ito 2008; the sky blue
/// after black, so that the first six differ most).
pub(super) fn colour(i: usize) -> RGBColor {
    const C: [RGBColor; 8] = [
        RGBColor(0, 114, 178),
        RGBColor(213, 94, 0),
        RGBColor(0, 158, 115),
        RGBColor(204, 121, 167),
        RGBColor(230, 159, 0),
        RGBColor(0, 0, 0),
        RGBColor(86, 180, 233),
        RGBColor(150, 130, 20),
    ];
    C[i % C.len()]
}

/// Shade `shade` of `shades` of hue `family`: light to dark.
fn shaded(family: usize, shade: usize, shades: usize) -> RGBColor {
    type Rgb = (f64, f64, f64);
    const RAMPS: [(Rgb, Rgb); 4] = [
        ((120.0, 180.0, 225.0), (8.0, 48.0, 120.0)),
        ((250.0, 150.0, 110.0), (140.0, 10.0, 20.0)),
        ((130.0, 205.0, 130.0), (0.0, 80.0, 35.0)),
        ((185.0, 165.0, 220.0), (70.0, 20.0, 130.0)),
    ];
    let ((r0, g0, b0), (r1, g1, b1)) = RAMPS[family % RAMPS.len()];
    let t = if shades <= 1 {
        0.7
    } else {
        shade.min(shades - 1) as f64 / (shades - 1) as f64
    };
    let mix = |a: f64, b: f64| (a + (b - a) * t).round() as u8;
    RGBColor(mix(r0, r1), mix(g0, g1), mix(b0, b1))
}

/// The colour of guide lines (power laws).
pub(super) const GUIDE: RGBColor = RGBColor(90, 90, 90);

/// The legend's entries for the bands and the power law of the spectra.
const BAND: &str = "1 sigma over the snapshots";
const LAW: &str = "E ∝ k^(-5/3) (flat here)";

/// Pixels of a legend for these texts (14 px DejaVu Sans is about 6.5 px a character in these
/// labels), the key and margins included.
fn legend_width<'a>(texts: impl Iterator<Item = &'a str>) -> u32 {
    let chars = texts.map(|t| t.chars().count()).max().unwrap_or(0);
    (chars as u32 * 7 + 60).clamp(220, 640)
}

/// How a legend entry is drawn.
pub(super) enum Key {
    /// A line (solid, dashed, dotted) in a colour.
    Line(RGBColor, usize),
    /// A line with filled circles.
    Marked(RGBColor),
    /// A translucent band.
    Band(RGBColor),
    /// A marker alone: its shape (`marker`) in a colour.
    Shape(RGBColor, usize),
}

/// Marker `shape` (0 a circle, 1 a triangle, 2 a square, 3 and above a cross) of `size` pixels
/// at `at`, filled in `c`.
pub(super) fn marker<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    at: (i32, i32),
    shape: usize,
    c: RGBColor,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let (x, y) = at;
    match shape {
        0 => area.draw(&Circle::new(at, 5, c.filled())),
        1 => area.draw(&Polygon::new(
            vec![(x, y - 6), (x - 6, y + 5), (x + 6, y + 5)],
            c.filled(),
        )),
        2 => area.draw(&Rectangle::new(
            [(x - 5, y - 5), (x + 5, y + 5)],
            c.filled(),
        )),
        _ => {
            area.draw(&PathElement::new(
                [(x - 5, y - 5), (x + 5, y + 5)],
                c.stroke_width(2),
            ))?;
            area.draw(&PathElement::new(
                [(x - 5, y + 5), (x + 5, y - 5)],
                c.stroke_width(2),
            ))
        }
    }
}

/// A legend drawn in its own area beside the data, never over it: one entry a line, text
/// after its key.
pub(super) fn legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[(Key, String)],
    top: i32,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let font = ("sans-serif", 14).into_font();
    for (i, (key, text)) in entries.iter().enumerate() {
        let y = top + 21 * i as i32;
        let (x0, x1) = (8, 38);
        match key {
            Key::Line(c, dash) => line_key(area, (x0, x1, y), *c, *dash).map_err(e)?,
            Key::Marked(c) => {
                area.draw(&PathElement::new([(x0, y), (x1, y)], c.stroke_width(2)))
                    .map_err(e)?;
                area.draw(&Circle::new(((x0 + x1) / 2, y), 4, c.filled()))
                    .map_err(e)?;
            }
            Key::Shape(c, shape) => marker(area, ((x0 + x1) / 2, y), *shape, *c).map_err(e)?,
            Key::Band(c) => area
                .draw(&Rectangle::new(
                    [(x0, y - 5), (x1, y + 5)],
                    c.mix(0.25).filled(),
                ))
                .map_err(e)?,
        }
        let x = x1 + 8;
        let style = font.color(&BLACK).pos(Pos::new(HPos::Left, VPos::Center));
        area.draw(&Text::new(text.as_str(), (x, y), style))
            .map_err(e)?;
    }
    Ok(())
}

/// A legend's line sample.
fn line_key<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    (x0, x1, y): (i32, i32, i32),
    c: RGBColor,
    dash: usize,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let (size, gap) = dash_pattern(dash);
    if gap == 0 {
        area.draw(&PathElement::new([(x0, y), (x1, y)], c.stroke_width(2)))
    } else {
        area.draw(&DashedPathElement::new(
            [(x0, y), (x1, y)],
            size,
            gap,
            c.stroke_width(2),
        ))
    }
}

/// Dash length and gap in pixels of line style `dash` (gap 0: solid).
fn dash_pattern(dash: usize) -> (i32, i32) {
    match dash {
        0 => (1, 0),
        1 => (9, 5),
        _ => (2, 4),
    }
}

/// A curve in a chart in line style `dash`.
pub(super) fn curve<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, LogLog>,
    points: &[(f64, f64)],
    style: ShapeStyle,
    dash: usize,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let (size, gap) = dash_pattern(dash);
    if gap == 0 {
        chart.draw_series(LineSeries::new(points.iter().copied(), style))
    } else {
        chart.draw_series(DashedLineSeries::new(
            points.iter().copied(),
            size,
            gap,
            style,
        ))
    }
    .map_err(e)?;
    Ok(())
}

/// Series in order of first appearance.
fn in_order<T>(items: &[T], name: impl Fn(&T) -> &str) -> Vec<&T> {
    let mut firsts: Vec<&T> = Vec::new();
    for item in items {
        if !firsts.iter().any(|f| name(f) == name(item)) {
            firsts.push(item);
        }
    }
    firsts
}

/// Re against achieved rms Mach number, two panels with the same axes: the estimate from alpha
/// (Price 2012 Eq. 3) and Re measured from the flow, a line per viscosity and resolution (a hue
/// per viscosity, darker for more particles), and a Re ∝ M guide. Returns false (and draws
/// nothing) when no point has a Reynolds number.
pub fn re_vs_mach(stem: &Path, title: &str, points: &[RePoint]) -> Result<bool, PlotError> {
    let res = points
        .iter()
        .flat_map(|p| [p.estimate, p.measured])
        .flatten();
    let x = log_range(points.iter().map(|p| p.mach), 1.3);
    let (Some(y), Some(x)) = (log_range(res, 1.5), x) else {
        return Ok(false);
    };
    let mut series = in_order(points, |p| &p.series);
    // The legend by viscosity, then resolution.
    series.sort_by_key(|s| (s.family, s.shade));
    let key_w = legend_width(series.iter().map(|s| s.series.as_str()));
    fn draw<DB: DrawingBackend>(
        root: &DrawingArea<DB, Shift>,
        title: &str,
        (x, y): (std::ops::Range<f64>, std::ops::Range<f64>),
        (series, key_w): (&[&RePoint], u32),
        points: &[RePoint],
    ) -> Result<(), String> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(e)?;
        let body = root.titled(title, ("sans-serif", 22)).map_err(e)?;
        let (plots, key) = body.split_horizontally(body.dim_in_pixel().0 as i32 - key_w as i32);
        let panels = plots.split_evenly((1, 2));
        type Pick = fn(&RePoint) -> Option<f64>;
        let which: [(&str, Pick); 2] = [
            ("estimated from alpha (Price 2012, Eq. 3)", |p| p.estimate),
            ("measured (dissipation over enstrophy)", |p| p.measured),
        ];
        for (area, (caption, value)) in panels.iter().zip(which) {
            let mut chart = log_log_chart(
                area,
                caption,
                (x.clone(), "rms Mach number achieved (dimensionless)"),
                (y.clone(), "Reynolds number (dimensionless)"),
            )?;
            let mut ratios = Vec::new();
            for s in series {
                let c = shaded(s.family, s.shade, s.shades);
                let mut line: Vec<(f64, f64)> = points
                    .iter()
                    .filter(|p| p.series == s.series)
                    .filter_map(|p| Some((p.mach, value(p)?)))
                    .collect();
                line.sort_by(|a, b| a.0.total_cmp(&b.0));
                ratios.extend(line.iter().map(|(m, re)| (re / m).ln()));
                curve(&mut chart, &line, c.stroke_width(2), 0)?;
                chart
                    .draw_series(line.iter().map(|&p| Circle::new(p, 4, c.filled())))
                    .map_err(e)?;
            }
            if ratios.is_empty() {
                let style = ("sans-serif", 16).into_font().color(&BLACK);
                let (w, h) = area.dim_in_pixel();
                area.draw(&Text::new(
                    "not measured",
                    (w as i32 / 2 - 40, h as i32 / 2),
                    style,
                ))
                .map_err(e)?;
                continue;
            }
            // Re ∝ M through the geometric mean of the panel's Re / M.
            let c = (ratios.iter().sum::<f64>() / ratios.len() as f64).exp();
            let guide = [(x.start, c * x.start), (x.end, c * x.end)];
            curve(&mut chart, &guide, GUIDE.stroke_width(1), 1)?;
        }
        let mut entries: Vec<(Key, String)> = series
            .iter()
            .map(|s| {
                (
                    Key::Marked(shaded(s.family, s.shade, s.shades)),
                    s.series.clone(),
                )
            })
            .collect();
        entries.push((Key::Line(GUIDE, 1), "Re ∝ M".to_owned()));
        legend(&key, &entries, 60)
    }
    both(
        stem,
        (1070 + key_w, 600),
        |r| draw(r, title, (x.clone(), y.clone()), (&series, key_w), points),
        |r| draw(r, title, (x.clone(), y.clone()), (&series, key_w), points),
    )?;
    Ok(true)
}

/// A shell of a compensated spectrum: k, k^(5/3) E, and the band's lower and upper edges.
type Shell = (f64, f64, f64, f64);

/// A spectrum with its compensated shells.
type Curve<'a> = (&'a Spectrum, Vec<Shell>);

/// The compensated points of a spectrum up to its `k_max`, with their band (mean -/+ sigma,
/// the lower edge floored at a tenth of the mean so that log axes can show it).
fn compensated(s: &Spectrum) -> Vec<Shell> {
    s.k.iter()
        .zip(&s.e)
        .zip(s.sigma.iter().chain(std::iter::repeat(&0.0)))
        .filter(|((&k, _), _)| k > 0.0 && k <= s.k_max * (1.0 + 1e-9))
        .map(|((&k, &e), &sd)| {
            let f = k.powf(5.0 / 3.0);
            (k, e * f, (e - sd).max(e / 10.0) * f, (e + sd) * f)
        })
        .filter(|&(_, v, lo, hi)| v > 0.0 && v.is_finite() && lo.is_finite() && hi.is_finite())
        .collect()
}

/// Compensated spectra k^(5/3) E(k) against k, log-log, one panel per `panel` with the same
/// axes: a line per spectrum with its 1-sigma band, up to its Nyquist shell, and the flat
/// k^-5/3 guide of a Kolmogorov inertial range. Returns false when there is nothing to draw.
pub fn spectra(stem: &Path, title: &str, spectra: &[Spectrum]) -> Result<bool, PlotError> {
    let curves: Vec<Curve<'_>> = spectra
        .iter()
        .map(|s| (s, compensated(s)))
        .filter(|(_, c)| c.len() >= 2)
        .collect();
    let all = || curves.iter().flat_map(|(_, c)| c.iter().copied());
    let x = log_range(all().map(|p| p.0), 1.15);
    let y = log_range(all().flat_map(|p| [p.1, p.3]), 1.5);
    let (Some(x), Some(y)) = (x, y) else {
        return Ok(false);
    };
    let panels: Vec<&str> = in_order(&curves, |c| &c.0.panel)
        .iter()
        .map(|c| c.0.panel.as_str())
        .collect();
    let cols = panels.len().min(2);
    let rows = panels.len().div_ceil(2);
    let key_w = legend_width(curves.iter().map(|c| c.0.label.as_str()).chain([BAND, LAW]));
    let size = ((630 + key_w) * cols as u32, 50 + 420 * rows as u32);
    fn draw<DB: DrawingBackend>(
        root: &DrawingArea<DB, Shift>,
        title: &str,
        (x, y): (std::ops::Range<f64>, std::ops::Range<f64>),
        (panels, rows, cols, key_w): (&[&str], usize, usize, u32),
        curves: &[Curve<'_>],
    ) -> Result<(), String> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(e)?;
        let body = root.titled(title, ("sans-serif", 22)).map_err(e)?;
        for (cell, panel) in body.split_evenly((rows, cols)).iter().zip(panels) {
            let (plot, key) = cell.split_horizontally(cell.dim_in_pixel().0 as i32 - key_w as i32);
            let mut chart = log_log_chart(
                &plot,
                panel,
                (x.clone(), "k (radians per unit length; box side 1)"),
                (y.clone(), "k^(5/3) E(k)   (cs^2 L^(-2/3))"),
            )?;
            let mine: Vec<_> = curves.iter().filter(|c| c.0.panel == *panel).collect();
            for (s, c) in &mine {
                let col = colour(s.colour);
                let mut band: Vec<(f64, f64)> = c.iter().map(|p| (p.0, p.3)).collect();
                band.extend(c.iter().rev().map(|p| (p.0, p.2)));
                chart
                    .draw_series(std::iter::once(Polygon::new(band, col.mix(0.18).filled())))
                    .map_err(e)?;
            }
            let mut top = 0.0f64;
            for (s, c) in &mine {
                let line: Vec<(f64, f64)> = c.iter().map(|p| (p.0, p.1)).collect();
                top = line.iter().fold(top, |t, p| t.max(p.1));
                curve(&mut chart, &line, colour(s.colour).stroke_width(2), s.dash)?;
            }
            // The k^-5/3 law is flat here; drawn at the panel's highest value.
            let guide = [(x.start, top), (x.end, top)];
            curve(&mut chart, &guide, GUIDE.stroke_width(1), 1)?;
            let mut entries: Vec<(Key, String)> = mine
                .iter()
                .map(|(s, _)| (Key::Line(colour(s.colour), s.dash), s.label.clone()))
                .collect();
            entries.push((Key::Band(RGBColor(120, 120, 120)), BAND.to_owned()));
            entries.push((Key::Line(GUIDE, 1), LAW.to_owned()));
            legend(&key, &entries, 40)?;
        }
        Ok(())
    }
    both(
        stem,
        size,
        |r| {
            draw(
                r,
                title,
                (x.clone(), y.clone()),
                (&panels, rows, cols, key_w),
                &curves,
            )
        },
        |r| {
            draw(
                r,
                title,
                (x.clone(), y.clone()),
                (&panels, rows, cols, key_w),
                &curves,
            )
        },
    )?;
    Ok(true)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(tick(&0.30000000000000004), "0.3");
        assert_eq!(tick(&20.0), "20");
        assert_eq!(tick(&9.999999e-6), "1e-5");
        assert_eq!(tick(&0.125), "0.125");
    }

    /// Labels only at 1, 2 and 5 times powers of ten over a few decades (never 90 beside 100),
    /// grid lines at every integer multiple.
    #[test]
    fn log_ticks_label_few_values() {
        let (bold, light) = log_ticks(&(4.0..150.0));
        assert_eq!(bold, [5.0, 10.0, 20.0, 50.0, 100.0]);
        assert_eq!(light.len(), 6 + 9 + 1);
        let (bold, _) = log_ticks(&(0.07..0.45));
        assert_eq!(bold.len(), 3, "{bold:?}: within a decade, 0.1 0.2 0.3");
        let (bold, _) = log_ticks(&(1e-13..1.0));
        assert_eq!(bold.len(), 14, "only the powers of ten over 13 decades");
    }

    /// Shells beyond the grid's Nyquist wavenumber are not drawn, and the band's lower edge stays
    /// positive where sigma exceeds the mean.
    #[test]
    fn spectra_stop_at_nyquist_and_bands_stay_on_the_log_axis() {
        let k: Vec<f64> = (1..=12)
            .map(|n| std::f64::consts::TAU * f64::from(n))
            .collect();
        let s = Spectrum {
            panel: "8³".into(),
            label: "x".into(),
            colour: 0,
            dash: 0,
            e: k.iter().map(|k| k.powf(-5.0 / 3.0)).collect(),
            sigma: k.iter().map(|k| 2.0 * k.powf(-5.0 / 3.0)).collect(),
            k,
            k_max: std::f64::consts::PI * 8.0,
        };
        let c = compensated(&s);
        assert_eq!(c.len(), 4, "shells 1 to 4 of an 8-cell grid");
        for (_, v, lo, hi) in c {
            assert!(
                (v - 1.0).abs() < 1e-12 && (lo - 0.1).abs() < 1e-12 && (hi - 3.0).abs() < 1e-12
            );
        }
    }

    #[test]
    fn plots_are_written_as_png_and_svg_with_text() {
        let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
        let point = |mach, estimate, measured| RePoint {
            series: "constant alpha = 1, 16³".into(),
            family: 0,
            shade: 0,
            shades: 1,
            mach,
            estimate,
            measured,
        };
        let pts = [
            point(0.3, Some(150.0), Some(120.0)),
            point(1.0, Some(500.0), None),
        ];
        let stem = dir.path().join("re-vs-mach");
        assert!(re_vs_mach(&stem, "Re vs Mach", &pts).unwrap_or_else(|e| panic!("{e}")));
        let png = std::fs::read(stem.with_extension("png")).unwrap_or_default();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        let svg = std::fs::read_to_string(stem.with_extension("svg")).unwrap_or_default();
        // The axis title and the legend are drawn as text: the font was found.
        for text in [
            "rms Mach number achieved",
            "constant alpha = 1, 16³",
            "Re ∝ M",
        ] {
            assert!(svg.contains(text), "{text}: {}", &svg[..svg.len().min(400)]);
        }
        let k: Vec<f64> = (1..20)
            .map(|n| std::f64::consts::TAU * f64::from(n))
            .collect();
        let e: Vec<f64> = k.iter().map(|k| k.powf(-5.0 / 3.0)).collect();
        let stem = dir.path().join("spectra");
        let spectrum = |panel: &str, label: &str| Spectrum {
            panel: panel.into(),
            label: label.into(),
            colour: 1,
            dash: 1,
            k: k.clone(),
            e: e.clone(),
            sigma: vec![0.0; k.len()],
            k_max: std::f64::consts::PI * 16.0,
        };
        let s = [
            spectrum("16³ particles", "Mach 0.3"),
            spectrum("32³ particles", "Mach 1"),
        ];
        assert!(spectra(&stem, "spectra", &s).unwrap_or_else(|e| panic!("{e}")));
        assert!(stem.with_extension("png").exists());
        let svg = std::fs::read_to_string(stem.with_extension("svg")).unwrap_or_default();
        for text in [
            "16³ particles",
            "32³ particles",
            "Mach 0.3",
            "1 sigma over the snapshots",
        ] {
            assert!(svg.contains(text), "{text}");
        }
        // Nothing to draw is not an error, and writes nothing.
        let none = dir.path().join("none");
        assert!(!re_vs_mach(&none, "", &[]).unwrap_or_else(|e| panic!("{e}")));
        assert!(!none.with_extension("png").exists());
    }
}
