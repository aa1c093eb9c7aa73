//! The speed/accuracy trade (studies/speed-accuracy.yaml): each point's error, against an exact
//! answer where its problem has one and against the study's best-resolved point otherwise, and
//! the Pareto front of error against CPU seconds that report.md tabulates and plots.
//!
//! - A sound wave: the measured speed against the sound speed (`crate::sound_wave`).
//! - A shear wave at alpha 0 with an explicit viscosity: the measured nu against the one set
//!   (`results/viscosity.rs`, its baseline twin subtracted where the study has one).
//! - A Sod tube: the plateau's mean density at the last snapshot against the exact one
//!   (`crate::sod_tube`).
//! - A driven box: the rms relative difference of the time-averaged velocity spectrum over the
//!   driving's shells (kmin <= k <= kmax) from the reference point's: among the driven points
//!   of the same problem (every setting but the resolution, kernel, eta and timestep alike),
//!   the one with the most particles, then the smallest Courant factor, then the quintic kernel
//!   over Wendland C4 over the cubic, then the smallest eta. A problem with one point has none.

use std::fmt::Write as _;

use reynolds_engine::analysis::AveragedSpectrum;
use reynolds_engine::config::Timestep;
use reynolds_engine::{DrivingKind, KernelKind};

use super::rows::PointResult;
use super::viscosity::{constant_alpha, Measured};
use crate::initial::sound_speed;
use crate::study::{Field, Point};

/// What a point's error measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Measure {
    /// The sound wave's speed against cs.
    SoundSpeed,
    /// The shear wave's nu against the explicit nu set.
    ShearViscosity,
    /// The Sod tube's plateau density against the exact one.
    SodPlateau,
    /// The driving-range spectrum against the reference point's.
    Spectrum,
}

impl Measure {
    /// summary.csv's `accuracy` value.
    pub fn name(self) -> &'static str {
        match self {
            Measure::SoundSpeed => "sound-speed",
            Measure::ShearViscosity => "shear-viscosity",
            Measure::SodPlateau => "sod-plateau",
            Measure::Spectrum => "driving-range-spectrum",
        }
    }

    /// What report.md and the plot call it, with what it is compared with.
    pub fn title(self) -> &'static str {
        match self {
            Measure::SoundSpeed => "sound speed (exact: cs)",
            Measure::ShearViscosity => "shear viscosity (exact: the nu set)",
            Measure::SodPlateau => "Sod plateau density (exact: the isothermal solution)",
            Measure::Spectrum => "driving-range spectrum (against the reference point)",
        }
    }
}

/// One point's accuracy.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Accuracy {
    /// What it measures.
    pub measure: Measure,
    /// Relative error (dimensionless).
    pub error: f64,
    /// The driven points' reference (its row), whose own error is 0 and which is not on the
    /// front.
    pub reference: Option<usize>,
}

/// Per row (in order), its accuracy where its problem has a measure.
pub fn of_rows(rows: &[PointResult<'_>], viscosity: &[Option<Measured>]) -> Vec<Option<Accuracy>> {
    let references = references(rows);
    rows.iter()
        .enumerate()
        .map(|(i, row)| {
            let p = &row.tasks.point;
            if let Some(c) = row.sound {
                let cs = sound_speed(&p.engine.eos);
                return Some(exact(Measure::SoundSpeed, c / cs));
            }
            if let Some((measured, exact_rho)) = row.plateau {
                return Some(exact(Measure::SodPlateau, measured / exact_rho));
            }
            let nu = p.engine.viscosity.nu;
            if let Some(m) = viscosity[i].filter(|_| nu > 0.0 && constant_alpha(p) == Some(0.0)) {
                return Some(exact(Measure::ShearViscosity, m.nu / nu));
            }
            let r = references[i]?;
            let error = spectrum_error(p, velocity(row)?, velocity(&rows[r])?)?;
            Some(Accuracy {
                measure: Measure::Spectrum,
                error,
                reference: Some(r),
            })
        })
        .collect()
}

fn exact(measure: Measure, ratio: f64) -> Accuracy {
    Accuracy {
        measure,
        error: (ratio - 1.0).abs(),
        reference: None,
    }
}

fn velocity<'a>(row: &'a PointResult<'_>) -> Option<&'a AveragedSpectrum> {
    row.averages
        .iter()
        .find(|(f, _)| *f == Field::Velocity)
        .map(|(_, a)| a)
}

/// Whether the point is driven (its accuracy is its spectrum's).
pub fn driven(p: &Point) -> bool {
    p.engine.driving.kind == DrivingKind::OrnsteinUhlenbeck
}

/// The kernels in the order a reference prefers them: the quintic (the most accurate of the
/// three on a lattice, docs/physics.md 9.3), Wendland C4, the cubic.
fn rank(k: KernelKind) -> u8 {
    match k {
        KernelKind::Quintic => 0,
        KernelKind::WendlandC4 => 1,
        KernelKind::Cubic => 2,
    }
}

/// Per row, the row of its reference point if it is a driven point with a spectrum and its
/// problem has other such points to compare.
fn references(rows: &[PointResult<'_>]) -> Vec<Option<usize>> {
    let candidate = |j: usize| driven(&rows[j].tasks.point) && velocity(&rows[j]).is_some();
    let problems: Vec<Option<String>> = (0..rows.len())
        .map(|j| candidate(j).then(|| problem(&rows[j].tasks.point)))
        .collect();
    // The best candidate of each problem, and how many it has, in one pass.
    let mut best: std::collections::HashMap<&str, (usize, usize)> =
        std::collections::HashMap::new();
    for (j, key) in problems.iter().enumerate() {
        let Some(key) = key else { continue };
        let entry = best.entry(key.as_str()).or_insert((j, 0));
        entry.1 += 1;
        if preferred(&rows[j].tasks.point, &rows[entry.0].tasks.point) {
            entry.0 = j;
        }
    }
    problems
        .iter()
        .map(|key| {
            let &(r, count) = best.get(key.as_deref()?)?;
            (count > 1).then_some(r)
        })
        .collect()
}

/// What a driven point simulates, less the numerical settings the trade varies (resolution,
/// kernel, eta, timestep): points of one problem differ only in how well they resolve it, so
/// the best-resolved one is their reference (a point of another viscosity is not).
fn problem(p: &Point) -> String {
    let mut b = p.base.clone();
    b.resolution = 0;
    b.kernel = KernelKind::default();
    b.eta = None;
    b.timestep = Timestep::default();
    serde_json::to_string(&b).unwrap_or_default()
}

/// Whether `p` makes a better reference than `q` (ties keep the earlier point, `q`).
fn preferred(p: &Point, q: &Point) -> bool {
    let order = q
        .base
        .resolution
        .cmp(&p.base.resolution)
        .then(
            p.engine
                .timestep
                .courant
                .total_cmp(&q.engine.timestep.courant),
        )
        .then(rank(p.engine.kernel).cmp(&rank(q.engine.kernel)))
        .then(p.engine.eta.total_cmp(&q.engine.eta));
    order == std::cmp::Ordering::Less
}

/// Whether shell `k` lies in the point's driving range, kmin <= k <= kmax (to round-off).
fn in_driving_range(p: &Point, k: f64) -> bool {
    let d = &p.engine.driving;
    k >= d.kmin * (1.0 - 1e-9) && k <= d.kmax * (1.0 + 1e-9)
}

/// rms of E / E_ref - 1 over the shells of the driving range both spectra have.
fn spectrum_error(p: &Point, e: &AveragedSpectrum, reference: &AveragedSpectrum) -> Option<f64> {
    let mut sum = 0.0;
    let mut n = 0usize;
    for (i, &k) in
        e.k.iter()
            .enumerate()
            .filter(|&(_, &k)| in_driving_range(p, k))
    {
        let j = reference
            .k
            .iter()
            .position(|&kr| (kr - k).abs() <= 1e-9 * k)?;
        if reference.mean[j] > 0.0 {
            sum += (e.mean[i] / reference.mean[j] - 1.0).powi(2);
            n += 1;
        }
    }
    (n > 0).then(|| (sum / n as f64).sqrt())
}

/// The scatter of a reference spectrum's driving range: the rms over its shells of
/// sigma / (E sqrt(N)), the standard error of the time average were the N snapshots
/// independent (they are not). Points driven by the same forcing from the same start differ
/// from the reference by less than this when only their timestep differs.
pub fn reference_floor(p: &Point, reference: &AveragedSpectrum) -> Option<f64> {
    let n = reference.count.max(1) as f64;
    let rel: Vec<f64> = (0..reference.k.len())
        .filter(|&i| in_driving_range(p, reference.k[i]))
        .filter(|&i| reference.mean[i] > 0.0)
        .map(|i| (reference.sigma[i] / (reference.mean[i] * n.sqrt())).powi(2))
        .collect();
    (!rel.is_empty()).then(|| (rel.iter().sum::<f64>() / rel.len() as f64).sqrt())
}

/// The rows of `measure` on the Pareto front of error against CPU seconds: cheapest first,
/// each with a smaller error than every cheaper one. Reference points and rows without CPU
/// seconds are not candidates.
pub fn front(rows: &[PointResult<'_>], acc: &[Option<Accuracy>], measure: Measure) -> Vec<usize> {
    let mut candidates: Vec<(usize, f64, f64)> = candidates(rows, acc, measure);
    candidates.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.2.total_cmp(&b.2)));
    let mut best = f64::INFINITY;
    let mut out = Vec::new();
    for (i, _, error) in candidates {
        if error < best {
            best = error;
            out.push(i);
        }
    }
    out
}

/// (row, CPU seconds, error) of the rows of `measure` that can be on the front.
fn candidates(
    rows: &[PointResult<'_>],
    acc: &[Option<Accuracy>],
    measure: Measure,
) -> Vec<(usize, f64, f64)> {
    (0..rows.len())
        .filter_map(|i| {
            let a = acc[i].filter(|a| a.measure == measure && a.reference != Some(i))?;
            let cpu = rows[i].cpu_seconds?;
            a.error.is_finite().then_some((i, cpu, a.error))
        })
        .collect()
}

/// Accuracy levels the report names the cheapest setting for.
pub const LEVELS: [f64; 5] = [0.1, 0.03, 0.01, 0.003, 0.001];

/// The cheapest row of `measure` whose error is at most `level`.
pub fn cheapest(
    rows: &[PointResult<'_>],
    acc: &[Option<Accuracy>],
    measure: Measure,
    level: f64,
) -> Option<usize> {
    candidates(rows, acc, measure)
        .into_iter()
        .filter(|&(_, _, e)| e <= level)
        .min_by(|a, b| a.1.total_cmp(&b.1).then(a.2.total_cmp(&b.2)))
        .map(|(i, _, _)| i)
}

/// A point's setting as the trade names it: `nx 24, quintic, eta 1, Courant 0.3`.
pub fn setting(p: &Point) -> String {
    format!(
        "nx {}, {}, eta {}, Courant {}",
        p.base.resolution, p.engine.kernel, p.engine.eta, p.engine.timestep.courant
    )
}

/// The measures the rows have, in order.
pub fn measures(acc: &[Option<Accuracy>]) -> Vec<Measure> {
    let mut m: Vec<Measure> = acc.iter().flatten().map(|a| a.measure).collect();
    m.sort();
    m.dedup();
    m
}

/// report.md's section on the trade (empty without measured accuracy): per measure, the cheapest
/// setting for each accuracy level and the Pareto front.
pub fn section(rows: &[PointResult<'_>], acc: &[Option<Accuracy>]) -> String {
    let measures = measures(acc);
    if measures.is_empty() {
        return String::new();
    }
    let mut md = String::from(
        "## Speed and accuracy\n\n\
         Error: relative, |measured / exact - 1|, or for the spectrum the rms of E / E_ref - 1 \
         over the driving's shells. Cost: the CPU seconds the cache recorded for the point's \
         tasks (initial conditions, simulation, snapshots, spectra).\n\n",
    );
    for m in measures {
        let _ = writeln!(md, "### {}\n", m.title());
        if m == Measure::Spectrum {
            md.push_str(&reference_line(rows, acc));
        }
        for level in LEVELS {
            let pct = format!("{}%", level * 100.0);
            match cheapest(rows, acc, m, level) {
                Some(i) => {
                    let r = &rows[i];
                    let _ = writeln!(
                        md,
                        "- {pct}: {}, {:.1} CPU s (error {:.2}%)",
                        setting(&r.tasks.point),
                        r.cpu_seconds.unwrap_or(f64::NAN),
                        acc[i].map_or(f64::NAN, |a| a.error * 100.0)
                    );
                }
                None => {
                    let _ = writeln!(md, "- {pct}: no setting of the study reaches it");
                }
            }
        }
        md.push_str("\nPareto front (cheapest first; each more accurate than all cheaper):\n\n");
        md.push_str("| setting | point | error | CPU s |\n|---|---|---|---|\n");
        for i in front(rows, acc, m) {
            let r = &rows[i];
            let _ = writeln!(
                md,
                "| {} | {} | {:.3}% | {:.1} |",
                setting(&r.tasks.point),
                r.tasks.point.id,
                acc[i].map_or(f64::NAN, |a| a.error * 100.0),
                r.cpu_seconds.unwrap_or(f64::NAN)
            );
        }
        md.push('\n');
    }
    md
}

/// Which point the spectra are compared with, and its statistical floor.
fn reference_line(rows: &[PointResult<'_>], acc: &[Option<Accuracy>]) -> String {
    let mut refs: Vec<usize> = acc.iter().flatten().filter_map(|a| a.reference).collect();
    refs.sort_unstable();
    refs.dedup();
    let mut md = String::new();
    for r in refs {
        let p = &rows[r].tasks.point;
        let floor = velocity(&rows[r]).and_then(|s| reference_floor(p, s));
        let _ = writeln!(
            md,
            "Reference: {} ({}). Its spectrum's scatter over the snapshots is {} of E in \
             the driving range (sigma / (E sqrt N)); the points share its forcing and its \
             start, so their differences from it are mostly the resolution's, not that \
             scatter. The reference is itself not converged where the next-best resolution \
             differs from it by much: the errors are then lower bounds.\n",
            p.id,
            setting(p),
            floor.map_or("?".to_owned(), |f| format!("{:.2}%", f * 100.0))
        );
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spectrum(mean: &[f64]) -> AveragedSpectrum {
        AveragedSpectrum {
            k: (1..=mean.len())
                .map(|n| std::f64::consts::TAU * n as f64)
                .collect(),
            mean: mean.to_vec(),
            sigma: vec![0.0; mean.len()],
            modes: vec![1; mean.len()],
            count: 4,
        }
    }

    /// The spectrum's error counts only the driving range (k from 2 pi to 6 pi here) and is
    /// the rms of the relative differences there.
    #[test]
    fn the_spectrum_error_is_the_rms_over_the_driving_range() {
        let points = crate::study::tests::points(
            "name: t\nbase: { resolution: 8, driving: { kind: ornstein-uhlenbeck, energy: 1e-3 } }\n\
             analysis: { spectra: { from: 1, to: 1, every: 1 } }\n",
        );
        let point = &points[0];
        let reference = spectrum(&[1.0, 1.0, 1.0, 1.0, 1.0]);
        // +3%, -4%, 0 in the range; a factor 10 outside it does not count.
        let e = spectrum(&[1.03, 0.96, 1.0, 10.0, 10.0]);
        let got = spectrum_error(point, &e, &reference).expect("an error");
        let want = ((0.03f64.powi(2) + 0.04f64.powi(2)) / 3.0).sqrt();
        assert!((got - want).abs() < 1e-12, "{got} against {want}");
    }
}
