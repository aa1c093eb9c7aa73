//! Fidelity against PHANTOM, the reference SPH code (docs/phantom-comparison.md): its driven
//! 32^3 box (at rest, isothermal, M4 kernel, hfact 1.2, beta 2), run here with the very forcing
//! sequence PHANTOM used (its OU phases at each of its derivative evaluations, recorded from
//! PHANTOM runs with forcing seed 2; reference/phantom/README.md says how), must give PHANTOM's
//! flow: its rms Mach number step by step while the flows are still alike, its averages over
//! t = 4-8 after. With the two random streams out of the way, any difference is in the
//! hydrodynamics: density and h, pressure and viscous forces, the switch, the integrator, the
//! bulk-motion removal.

// The replay helper prints what each switch reached, outside a test function.
#![allow(clippy::print_stderr)]

use reynolds_engine::driving::{modes, DrivingConfig, DrivingKind};
use reynolds_engine::phantom_trace::{replay, ForcingTrace};
use reynolds_engine::{initial, EngineConfig, Lattice, PeriodicBox, Simulation, Switch};
use std::path::PathBuf;

fn reference(name: &str) -> String {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../reference/phantom")
        .join(name);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Rows of a reference CSV (header skipped) as numbers, the first `columns` of each.
fn rows(text: &str, columns: usize) -> Vec<Vec<f64>> {
    text.lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .take(columns)
                .map(|x| x.trim().parse().expect("a number"))
                .collect()
        })
        .collect()
}

fn interpolate(series: &[(f64, f64)], t: f64) -> f64 {
    let i = series
        .partition_point(|&(ts, _)| ts <= t)
        .clamp(1, series.len() - 1);
    let ((t0, m0), (t1, m1)) = (series[i - 1], series[i]);
    m0 + (m1 - m0) * (t - t0) / (t1 - t0)
}

/// What a replay measured against PHANTOM's run of the same switch.
struct Replayed {
    /// Largest |our Mach / PHANTOM's - 1| over our steps with 1 <= t <= 3 (or `t_end`).
    early: f64,
    /// Our rms Mach number and mean alpha averaged over t = 4, 4.25, ..., 8 (the first state at
    /// or after each time, as the pipeline's snapshots), when run that far.
    late: Option<(f64, f64)>,
}

/// Replay PHANTOM's seed-2 forcing of `name` with our `switch`, `alpha` being the constant alpha
/// or a switch's starting value (PHANTOM starts alpha at 0: Cullen & Dehnen's floor; its Morris &
/// Monaghan relaxes from there to its 0.05 floor, where our engine has to start it: a difference
/// of the first 0.4 in time only), to `t_end`.
fn replayed(switch: Switch, alpha: f64, name: &str, t_end: f64) -> Replayed {
    let mut c = EngineConfig::default();
    let v = &mut c.viscosity;
    (v.switch, v.alpha, v.alpha_max, v.beta) = (switch, alpha, 1.0, 2.0);
    v.alpha_min = match switch {
        Switch::Constant => alpha,
        Switch::MorrisMonaghan => 0.05,
        Switch::CullenDehnen => 0.0,
    };
    c.driving = DrivingConfig {
        kind: DrivingKind::OrnsteinUhlenbeck,
        energy: 1.2e-4,
        // Longer than the run: only the trace sets the phases.
        update: 1e6,
        ..DrivingConfig::default()
    };
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../reference/phantom");
    let sequence = std::fs::read(dir.join("seed2-ou-phases.bin")).expect("phase sequence");
    let schedule = reference(&format!("{name}-seed2-schedule.csv"));
    let trace = ForcingTrace::from_parts(&sequence, &schedule, &modes(&c.driving, [1.0; 3]))
        .expect("trace");
    let phantom: Vec<(f64, f64)> = rows(&reference(&format!("{name}-seed2.csv")), 3)
        .iter()
        .map(|r| (r[0], r[2]))
        .collect();
    let domain = PeriodicBox::cube(1.0);
    let p = initial::uniform_box(&domain, Lattice::Cubic, 32, 1.0, c.eta);
    let mut sim = Simulation::new(c, domain, p).expect("start");
    let (mut early, mut next, mut sums, mut count) = (0.0f64, 4.0, (0.0, 0.0), 0);
    replay(&mut sim, &trace, t_end, |s| {
        let d = s.diagnostics();
        if (1.0..=3.0).contains(&s.time) {
            early = early.max((d.mach_rms / interpolate(&phantom, s.time) - 1.0).abs());
        }
        if s.time >= next - 1e-9 && next <= 8.0 + 1e-9 {
            (sums.0, sums.1, count) = (sums.0 + d.mach_rms, sums.1 + d.alpha_mean, count + 1);
            next += 0.25;
        }
    })
    .expect("run");
    let late = (count == 17).then(|| (sums.0 / 17.0, sums.1 / 17.0));
    eprintln!("{name}, alpha {alpha}: early deviation {early:.5}, t = 4-8 {late:?}");
    Replayed { early, late }
}

/// PHANTOM's seed-2 averages over t = 4-8 of `switch` from its dumps: (rms Mach, mean alpha).
fn phantom_late(switch: &str) -> (f64, f64) {
    let text = reference("ensemble-t4-8.csv");
    let line = text
        .lines()
        .find(|l| l.starts_with(&format!("{switch},2,")))
        .unwrap_or_else(|| panic!("no seed-2 row for {switch}"));
    let v: Vec<f64> = line
        .split(',')
        .skip(2)
        .map(|x| x.parse().expect("number"))
        .collect();
    (v[0], v[1])
}

// Early: 0.5%. The replayed runs follow PHANTOM's rms Mach number to 0.14% (constant), 0.08%
// (Cullen & Dehnen) and 0.10% (Morris & Monaghan) at t = 1-3 (measured), while a viscosity 10%
// too weak (constant alpha 0.9 against PHANTOM's 1) is 1.2% off by t = 2, and the two codes
// with their own random streams differ by 5-10% in single realisations.
const EARLY: f64 = 5e-3;
// Late: 1% in the rms Mach number and 5% in mean alpha averaged over t = 4-8: the flows stay
// alike (Mach 0.1%, 0.1% and 0.23% apart; mean alpha 1.4% for Cullen & Dehnen, 0.06% for Morris
// & Monaghan; measured), while single seeds of either code scatter by 15%.
const LATE_MACH: f64 = 1e-2;
const LATE_ALPHA: f64 = 5e-2;

fn check(switch: Switch, alpha: f64, name: &str) {
    let r = replayed(switch, alpha, name, 8.0);
    assert!(
        r.early < EARLY,
        "{name}: deviation {:.4} at t = 1-3",
        r.early
    );
    let (mach, alpha_mean) = r.late.expect("run to t = 8");
    let (ph_mach, ph_alpha) = phantom_late(name);
    assert!(
        (mach / ph_mach - 1.0).abs() < LATE_MACH,
        "{name}: rms Mach over t = 4-8 {mach:.4} against PHANTOM's {ph_mach:.4}"
    );
    assert!(
        (alpha_mean / ph_alpha - 1.0).abs() < LATE_ALPHA,
        "{name}: mean alpha over t = 4-8 {alpha_mean:.4} against PHANTOM's {ph_alpha:.4}"
    );
}

#[test]
fn constant_alpha_replaying_phantoms_forcing_gives_phantoms_flow() {
    check(Switch::Constant, 1.0, "constant");
}

#[test]
fn cullen_dehnen_replaying_phantoms_forcing_gives_phantoms_flow() {
    check(Switch::CullenDehnen, 0.0, "cullen-dehnen");
}

#[test]
fn morris_monaghan_replaying_phantoms_forcing_gives_phantoms_flow() {
    check(Switch::MorrisMonaghan, 0.05, "morris-monaghan");
}

#[test]
fn the_replay_comparison_can_tell_a_ten_percent_weaker_viscosity() {
    // Alpha 0.9 against PHANTOM's alpha = 1 run: outside the early tolerance by t = 2.
    let r = replayed(Switch::Constant, 0.9, "constant", 2.0);
    assert!(r.early > EARLY, "deviation only {:.4}", r.early);
}
