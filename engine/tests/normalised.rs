//! What `EngineConfig::normalised` pins, the engine ignores: a configuration and its normalised
//! form run to the same checkpoint bytes. What it keeps, the engine reads: changing it changes
//! the bytes.

mod common;

use reynolds_engine::{DrivingKind, DrivingSchedule, EngineConfig, ForcingSpectrum, Switch};

/// 5 steps of an 8^3 box at Mach 0.5, where the viscosity works from the first step.
fn run(config: EngineConfig) -> Vec<u8> {
    let mut sim = common::random_box(8, 0.5, config, 3);
    for _ in 0..5 {
        sim.step().unwrap();
    }
    sim.checkpoint()
}

#[test]
fn constant_switch_runs_the_same_with_its_unread_settings_pinned() {
    let mut c = EngineConfig::default();
    c.viscosity.alpha = 0.8;
    c.viscosity.alpha_min = 0.3;
    c.viscosity.alpha_max = 2.7;
    c.viscosity.decay = 0.37;
    let n = c.normalised();
    assert_ne!(n, c, "the odd settings must be pinned");
    assert_eq!(n.viscosity.alpha, 0.8);
    assert!(
        run(c) == run(n),
        "normalising changed a constant-switch run"
    );
}

#[test]
fn undriven_run_is_the_same_with_its_driving_settings_pinned() {
    let mut c = EngineConfig::default();
    let d = &mut c.driving;
    assert_eq!(d.kind, DrivingKind::Off);
    d.energy = 3.0;
    d.decay = 0.2;
    d.kmin = 1.0;
    // Far above what the driving supports: it would be refused were the driving on.
    d.kmax = 200.0;
    d.update = 0.01;
    d.spectrum = ForcingSpectrum::Band;
    d.solenoidal_weight = 0.2;
    d.amplitude = 4.0;
    d.seed = 77;
    d.schedule = DrivingSchedule::OncePerStep;
    let n = c.normalised();
    assert_ne!(n, c, "the odd driving settings must be pinned");
    assert!(run(c) == run(n), "normalising changed an undriven run");
}

#[test]
fn settings_the_engine_reads_are_kept_and_change_the_run() {
    // The constant alpha.
    let mut a = EngineConfig::default();
    a.viscosity.alpha = 0.8;
    let mut b = a;
    b.viscosity.alpha = 0.9;
    assert_eq!(b.normalised().viscosity.alpha, 0.9);
    assert!(run(a.normalised()) != run(b.normalised()));
    // The floor of Morris & Monaghan.
    let mut a = EngineConfig::default();
    a.viscosity.switch = Switch::MorrisMonaghan;
    a.viscosity.alpha = 0.5;
    let mut b = a;
    b.viscosity.alpha_min = 0.2;
    assert_eq!(b.normalised(), b);
    assert!(run(a.normalised()) != run(b.normalised()));
}
