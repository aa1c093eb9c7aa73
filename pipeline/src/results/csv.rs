//! The CSV files: summary.csv (one row per complete point, docs/design.md Results) and
//! `spectra/<point>-<field>.csv` (k, E, sigma).

use std::fmt::Write as _;

use reynolds_engine::analysis::AveragedSpectrum;

use super::accuracy::Accuracy;
use super::rows::PointResult;
use super::viscosity::{constant_alpha, Measured};

/// The columns of summary.csv, in order. Re_measured and slope are empty where they cannot be
/// measured, energy_error for an isothermal gas (whose budget needs the dissipation), both
/// conservation columns where a segment is gone from the cache, cpu_seconds where a task did
/// not record them. The viscosity columns come last, so the others keep their places: alpha is
/// empty under a switch, nu_decay to nu_measured are empty but for shear-wave points
/// (nu_baseline also without a baseline twin), nu_coefficient also at alpha 0
/// (`results/viscosity.rs`). After them the speed/accuracy columns (`results/accuracy.rs`):
/// the point's eta and Courant factor, a sound wave's measured speed, a Sod tube's plateau
/// density, and what `error` measures (`accuracy`: sound-speed, shear-viscosity, sod-plateau
/// or driving-range-spectrum; empty where nothing is measured).
pub const COLUMNS: &str = "point,nx,alpha_min,mach,switch,mach_rms,alpha_mean,h_mean,\
Re_estimate,Re_measured,slope,momentum_error,energy_error,cpu_seconds,wall_seconds,key,\
kernel,alpha,nu_set,nu_decay,nu_baseline,nu_measured,nu_coefficient,\
eta,courant,sound_speed,plateau_density,accuracy,error";

/// Shortest round-trip decimal, in exponent form outside [1e-4, 1e15) (plain `{}` would write
/// 1e-36 with 36 zeros).
pub fn num(v: f64) -> String {
    if v == 0.0 || (1e-4..1e15).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

fn opt(v: Option<f64>) -> String {
    v.map_or(String::new(), num)
}

/// summary.csv, with each row's viscosity (`viscosity::of_rows`) and accuracy
/// (`accuracy::of_rows`).
pub fn summary(
    rows: &[PointResult<'_>],
    viscosity: &[Option<Measured>],
    accuracy: &[Option<Accuracy>],
) -> String {
    let mut csv = format!("{COLUMNS}\n");
    for ((row, v), a) in rows.iter().zip(viscosity).zip(accuracy) {
        let (p, r) = (&row.tasks.point, &row.reynolds);
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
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
            opt(row.conservation.map(|c| c.momentum_error)),
            opt(row.conservation.and_then(|c| c.energy_error)),
            // Rounded to ms: more digits are noise.
            row.cpu_seconds
                .map_or(String::new(), |c| num((c * 1000.0).round() / 1000.0)),
            (row.wall_seconds * 1000.0).round() / 1000.0,
            row.key,
            p.engine.kernel,
            opt(constant_alpha(p)),
            num(p.engine.viscosity.nu),
            opt(v.map(|v| v.decay.nu)),
            opt(v.and_then(|v| v.baseline)),
            opt(v.map(|v| v.nu)),
            opt(v.and_then(|v| v.coefficient)),
            num(p.engine.eta),
            num(p.engine.timestep.courant),
            opt(row.sound),
            opt(row.plateau.map(|p| p.0)),
            a.map_or("", |a| a.measure.name()),
            opt(a.map(|a| a.error)),
        );
    }
    csv
}

/// One time-averaged spectrum: k, E, sigma.
pub fn spectrum(avg: &AveragedSpectrum) -> String {
    let mut text = String::from("k,E,sigma\n");
    for i in 0..avg.k.len() {
        let (k, e, sd) = (avg.k[i], avg.mean[i], avg.sigma[i]);
        let _ = writeln!(text, "{},{},{}", num(k), num(e), num(sd));
    }
    text
}
