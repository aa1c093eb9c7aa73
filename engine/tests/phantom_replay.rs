//! Fidelity against PHANTOM, the reference SPH code (docs/phantom-comparison.md): its driven
//! 32^3 box (at rest, isothermal, M4 kernel, hfact 1.2, beta 2), run here with the very forcing
//! sequence PHANTOM used (its OU phases at each of its derivative evaluations, recorded from a
//! PHANTOM run; reference/phantom/README.md says how), must give PHANTOM's flow. With the two
//! random streams out of the way, any difference is in the hydrodynamics: density and h,
//! pressure and viscous forces, the switch, the integrator, the bulk-motion removal.

use reynolds_engine::driving::{modes, DrivingConfig, DrivingKind};
use reynolds_engine::phantom_trace::{replay, ForcingTrace};
use reynolds_engine::{initial, EngineConfig, Lattice, PeriodicBox, Simulation, Switch};
use std::path::PathBuf;

fn reference(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../reference/phantom")
        .join(name)
}

/// PHANTOM's energy file as (t, rms Mach).
fn phantom_mach(name: &str) -> Vec<(f64, f64)> {
    let text = std::fs::read_to_string(reference(name)).expect("reference series");
    text.lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().expect("number")).collect();
            (v[0], v[2])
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

/// Largest |our Mach / PHANTOM's - 1| over our steps with 1 <= t <= 2.
fn replayed_deviation(switch: Switch, alpha: f64, name: &str) -> f64 {
    let mut c = EngineConfig::default();
    let v = &mut c.viscosity;
    (v.switch, v.alpha, v.alpha_max, v.beta) = (switch, alpha, 1.0, 2.0);
    v.alpha_min = if switch == Switch::Constant {
        alpha
    } else {
        0.0
    };
    c.driving = DrivingConfig {
        kind: DrivingKind::OrnsteinUhlenbeck,
        energy: 1.2e-4,
        // Longer than the run: only the trace sets the phases.
        update: 1e6,
        ..DrivingConfig::default()
    };
    let bytes = std::fs::read(reference(&format!("{name}-seed1-phases.bin"))).expect("trace");
    let trace = ForcingTrace::from_bytes(&bytes, &modes(&c.driving, [1.0; 3])).expect("trace");
    let ph = phantom_mach(&format!("{name}-seed1.csv"));
    let domain = PeriodicBox::cube(1.0);
    let p = initial::uniform_box(&domain, Lattice::Cubic, 32, 1.0, c.eta);
    let mut sim = Simulation::new(c, domain, p).expect("start");
    let mut worst: f64 = 0.0;
    replay(&mut sim, &trace, 2.0, |s| {
        if (1.0..=2.0).contains(&s.time) {
            let ours = s.diagnostics().mach_rms;
            worst = worst.max((ours / interpolate(&ph, s.time) - 1.0).abs());
        }
    })
    .expect("run");
    eprintln!("{name}, alpha {alpha}: largest deviation {worst:.5}");
    worst
}

// Tolerance 0.5%: the replayed runs agree to 0.15% (constant, Cullen & Dehnen) and 0.35%
// (Morris & Monaghan) at t = 1-2 (measured), while a viscosity 10% too weak (constant alpha 0.9
// against PHANTOM's 1) is 0.9-1.1% off there, and the two codes with their own random streams
// differ by 5-10% in single realisations.
const TOLERANCE: f64 = 5e-3;

#[test]
fn constant_alpha_replaying_phantoms_forcing_gives_phantoms_mach_number() {
    let dev = replayed_deviation(Switch::Constant, 1.0, "constant");
    assert!(dev < TOLERANCE, "largest deviation {dev:.4}");
}

#[test]
fn cullen_dehnen_replaying_phantoms_forcing_gives_phantoms_mach_number() {
    let dev = replayed_deviation(Switch::CullenDehnen, 0.0, "cullen-dehnen");
    assert!(dev < TOLERANCE, "largest deviation {dev:.4}");
}

#[test]
fn morris_monaghan_replaying_phantoms_forcing_gives_phantoms_mach_number() {
    let dev = replayed_deviation(Switch::MorrisMonaghan, 0.05, "morris-monaghan");
    assert!(dev < TOLERANCE, "largest deviation {dev:.4}");
}

#[test]
fn the_replay_comparison_can_tell_a_ten_percent_weaker_viscosity() {
    // Alpha 0.9 against PHANTOM's alpha = 1 run: must fall outside the tolerance.
    let dev = replayed_deviation(Switch::Constant, 0.9, "constant");
    assert!(dev > TOLERANCE, "largest deviation only {dev:.4}");
}
