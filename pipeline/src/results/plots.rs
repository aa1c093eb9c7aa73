//! Plots of results/<study>/, each as PNG and SVG (docs/design.md Results): Reynolds number
//! against Mach number, and compensated velocity spectra. Text uses DejaVu Sans embedded in the
//! binary through plotters' ab_glyph backend, so no system font library is needed.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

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
    /// The series it belongs to (e.g. "nx 32, alpha_min 0.05").
    pub series: String,
    /// Achieved rms Mach number.
    pub mach: f64,
    /// Price 2012 Eq. 3 from the measured alpha, Mach and h.
    pub estimate: Option<f64>,
    /// Measured from the flow's energy budget and enstrophy.
    pub measured: Option<f64>,
}

/// One spectrum (k, E) to draw compensated, E k^(5/3).
#[derive(Debug, Clone)]
pub struct Spectrum {
    /// Legend text.
    pub label: String,
    /// Shell wavenumbers.
    pub k: Vec<f64>,
    /// E(k).
    pub e: Vec<f64>,
}

const SIZE: (u32, u32) = (900, 620);

/// Draw into `<stem>.png` and `<stem>.svg`, each written under a temporary name and renamed, so
/// no half-drawn file is ever left as final.
fn both(
    stem: &Path,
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
        let root = BitMapBackend::new(&png_tmp, SIZE).into_drawing_area();
        png(&root).map_err(|w| err(&png_tmp, w))?;
        root.present().map_err(|e| err(&png_tmp, e.to_string()))?;
    }
    {
        let root = SVGBackend::new(&svg_tmp, SIZE).into_drawing_area();
        svg(&root).map_err(|w| err(&svg_tmp, w))?;
        root.present().map_err(|e| err(&svg_tmp, e.to_string()))?;
    }
    for (from, ext) in [(png_tmp, "png"), (svg_tmp, "svg")] {
        let to = stem.with_extension(ext);
        std::fs::rename(&from, &to).map_err(|e| err(&to, e.to_string()))?;
    }
    Ok(())
}

/// A log axis range around the positive values, padded by a factor 1.5 each way.
fn log_range(values: impl Iterator<Item = f64>) -> Option<std::ops::Range<f64>> {
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for v in values.filter(|v| v.is_finite() && *v > 0.0) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    (hi > 0.0).then(|| lo / 1.5..hi * 1.5)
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

type LogLog = Cartesian2d<LogCoord<f64>, LogCoord<f64>>;

/// The frame both plots share: white background, title, log-log axes with short tick labels.
fn log_log_chart<'a, DB: DrawingBackend>(
    root: &'a DrawingArea<DB, Shift>,
    title: &str,
    (x, x_desc): (std::ops::Range<f64>, &str),
    (y, y_desc): (std::ops::Range<f64>, &str),
) -> Result<ChartContext<'a, DB, LogLog>, String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(75)
        .build_cartesian_2d(x.log_scale(), y.log_scale())
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .label_style(("sans-serif", 15))
        .draw()
        .map_err(e)?;
    Ok(chart)
}

fn colour(i: usize) -> RGBColor {
    const C: [RGBColor; 8] = [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(148, 103, 189),
        RGBColor(255, 127, 14),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(23, 190, 207),
    ];
    C[i % C.len()]
}

/// Re against rms Mach: filled circles measured, open circles the paper's estimate; one colour
/// per series. Returns false (and draws nothing) when no point has a Reynolds number.
pub fn re_vs_mach(stem: &Path, title: &str, points: &[RePoint]) -> Result<bool, PlotError> {
    let res = points
        .iter()
        .flat_map(|p| [p.estimate, p.measured])
        .flatten();
    let (Some(y), Some(x)) = (log_range(res), log_range(points.iter().map(|p| p.mach))) else {
        return Ok(false);
    };
    // Series in order of first appearance.
    let mut series: Vec<&str> = Vec::new();
    for p in points {
        if !series.contains(&p.series.as_str()) {
            series.push(&p.series);
        }
    }
    fn draw<DB: DrawingBackend>(
        root: &DrawingArea<DB, Shift>,
        title: &str,
        x: std::ops::Range<f64>,
        y: std::ops::Range<f64>,
        series: &[&str],
        points: &[RePoint],
    ) -> Result<(), String> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let mut chart = log_log_chart(root, title, (x, "rms Mach number"), (y, "Reynolds number"))?;
        for (i, s) in series.iter().enumerate() {
            let c = colour(i);
            let mine = || points.iter().filter(move |p| p.series == *s);
            chart
                .draw_series(
                    mine().filter_map(|p| Some(Circle::new((p.mach, p.measured?), 5, c.filled()))),
                )
                .map_err(e)?
                .label(format!("{s}: measured"))
                .legend(move |(x, y)| Circle::new((x, y), 5, c.filled()));
            chart
                .draw_series(
                    mine().filter_map(|p| {
                        Some(Circle::new((p.mach, p.estimate?), 5, c.stroke_width(2)))
                    }),
                )
                .map_err(e)?
                .label(format!("{s}: estimate (Eq. 3)"))
                .legend(move |(x, y)| Circle::new((x, y), 5, c.stroke_width(2)));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .label_font(("sans-serif", 13))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(e)
    }
    both(
        stem,
        |r| draw(r, title, x.clone(), y.clone(), &series, points),
        |r| draw(r, title, x.clone(), y.clone(), &series, points),
    )?;
    Ok(true)
}

/// Compensated spectra E(k) k^(5/3) against k, log-log: a Kolmogorov range is flat.
pub fn spectra(stem: &Path, title: &str, spectra: &[Spectrum]) -> Result<bool, PlotError> {
    let comp = |s: &Spectrum| -> Vec<(f64, f64)> {
        s.k.iter()
            .zip(&s.e)
            .map(|(&k, &e)| (k, e * k.powf(5.0 / 3.0)))
            .filter(|&(k, v)| k > 0.0 && v > 0.0 && v.is_finite())
            .collect()
    };
    let curves: Vec<(String, Vec<(f64, f64)>)> = spectra
        .iter()
        .map(|s| (s.label.clone(), comp(s)))
        .filter(|(_, c)| c.len() >= 2)
        .collect();
    let all = || curves.iter().flat_map(|(_, c)| c.iter().copied());
    let (Some(x), Some(y)) = (log_range(all().map(|p| p.0)), log_range(all().map(|p| p.1))) else {
        return Ok(false);
    };
    fn draw<DB: DrawingBackend>(
        root: &DrawingArea<DB, Shift>,
        title: &str,
        x: std::ops::Range<f64>,
        y: std::ops::Range<f64>,
        curves: &[(String, Vec<(f64, f64)>)],
    ) -> Result<(), String> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let mut chart = log_log_chart(
            root,
            title,
            (x, "k (radians per box length)"),
            (y, "E(k) k^(5/3)"),
        )?;
        for (i, (label, c)) in curves.iter().enumerate() {
            let col = colour(i);
            chart
                .draw_series(LineSeries::new(c.iter().copied(), col.stroke_width(2)))
                .map_err(e)?
                .label(label.as_str())
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], col.stroke_width(2)));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerLeft)
            .label_font(("sans-serif", 12))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(e)
    }
    both(
        stem,
        |r| draw(r, title, x.clone(), y.clone(), &curves),
        |r| draw(r, title, x.clone(), y.clone(), &curves),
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

    #[test]
    fn plots_are_written_as_png_and_svg_with_text() {
        let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
        let pts = [
            RePoint {
                series: "nx 16, alpha 1".into(),
                mach: 0.3,
                estimate: Some(150.0),
                measured: Some(120.0),
            },
            RePoint {
                series: "nx 16, alpha 1".into(),
                mach: 1.0,
                estimate: Some(500.0),
                measured: None,
            },
        ];
        let stem = dir.path().join("re-vs-mach");
        assert!(re_vs_mach(&stem, "Re vs Mach", &pts).unwrap_or_else(|e| panic!("{e}")));
        let png = std::fs::read(stem.with_extension("png")).unwrap_or_default();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        let svg = std::fs::read_to_string(stem.with_extension("svg")).unwrap_or_default();
        // The axis title is drawn as text: the font was found.
        assert!(
            svg.contains("rms Mach number"),
            "{}",
            &svg[..svg.len().min(400)]
        );
        let k: Vec<f64> = (1..20).map(f64::from).collect();
        let e: Vec<f64> = k.iter().map(|k| k.powf(-5.0 / 3.0)).collect();
        let stem = dir.path().join("spectra");
        let s = [Spectrum {
            label: "kolmogorov".into(),
            k,
            e,
        }];
        assert!(spectra(&stem, "spectra", &s).unwrap_or_else(|e| panic!("{e}")));
        assert!(stem.with_extension("png").exists() && stem.with_extension("svg").exists());
        // Nothing to draw is not an error, and writes nothing.
        let none = dir.path().join("none");
        assert!(!re_vs_mach(&none, "", &[]).unwrap_or_else(|e| panic!("{e}")));
        assert!(!none.with_extension("png").exists());
    }
}
