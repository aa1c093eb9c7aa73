//! A driven box at a target Mach number (issue 6, docs/physics.md 9.8 at CI size): the energy
//! calibrated for Mach 0.3 gives that Mach number at twice the resolution, the Morris & Monaghan
//! alpha stays low, and constant alpha = 1 holds less kinetic energy under the same driving.

use reynolds_engine::mach_calibration::calibrate_mach;
use reynolds_engine::{
    initial, DrivingKind, EngineConfig, Lattice, PeriodicBox, Simulation, Switch,
};

fn morris_monaghan() -> EngineConfig {
    let mut c = EngineConfig::default();
    c.viscosity.switch = Switch::MorrisMonaghan;
    c.viscosity.alpha_min = 0.05;
    c.viscosity.alpha = 0.05;
    c
}

/// Time averages over [3, 6] of rms Mach, mean alpha and kinetic energy at nx = 24.
fn drive(mut config: EngineConfig, energy: f64) -> (f64, f64, f64, f64) {
    config.driving.kind = DrivingKind::OrnsteinUhlenbeck;
    config.driving.energy = energy;
    let domain = PeriodicBox::cube(1.0);
    let p = initial::uniform_box(&domain, Lattice::Cubic, 24, 1.0, config.eta);
    let mut sim = Simulation::new(config, domain, p).unwrap();
    let (mut mach, mut alpha, mut ke, mut span, mut alpha_max) = (0.0, 0.0, 0.0, 0.0, 0.0f64);
    while sim.time < 6.0 {
        let dt = sim.step().unwrap().dt;
        if sim.time > 3.0 {
            let d = sim.diagnostics();
            mach += d.mach_rms * dt;
            alpha += d.alpha_mean * dt;
            ke += d.kinetic_energy * dt;
            span += dt;
            alpha_max = alpha_max.max(d.alpha_mean);
        }
    }
    (mach / span, alpha / span, ke / span, alpha_max)
}

#[test]
fn calibrated_driving_reaches_the_target_mach_number() {
    let config = morris_monaghan();
    // Calibrated on a 12^3 box (cheap); the energy carries over to 24^3 within 15% because the
    // steady dissipation rate is set mostly by the driving scale. Measured: trials (1.96e-4 ->
    // Mach 0.283, 2.26e-4 -> 0.298), energy 2.31e-4, Mach 0.342 at 24^3 (+14%: less viscosity
    // at the higher resolution lets the flow run faster; why the pipeline calibrates each point
    // on its own run), mean alpha 0.109 (Price 2012: ~0.1).
    let cal = calibrate_mach(config, 0.3, 12, 3.0, 5.0).unwrap();
    let (mach, alpha, ke, alpha_peak) = drive(config, cal.energy);
    let msg = format!("calibration {cal:?}: Mach {mach}, <alpha> {alpha} (peak {alpha_peak})");
    eprintln!("{msg}");
    assert!((mach / 0.3 - 1.0).abs() < 0.15, "{msg}");
    assert!((0.05..=0.3).contains(&alpha) && alpha_peak <= 0.3, "{msg}");
    let (_, _, ke_constant, _) = drive(EngineConfig::default(), cal.energy);
    assert!(
        ke_constant < ke,
        "constant alpha = 1 kinetic energy {ke_constant} vs {ke}; {msg}"
    );
}
