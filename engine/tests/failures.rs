//! Failure is explicit: NaN, a smoothing length that does not converge and a collapsing timestep
//! each stop the run with a typed error naming the step, the particle and the quantity.

mod common;

use reynolds_engine::{initial, EngineConfig, EngineError, Lattice, PeriodicBox, Simulation};

#[test]
fn nan_velocity_stops_the_run_naming_particle_and_quantity() {
    let mut sim = common::random_box(8, 0.1, EngineConfig::default(), 2);
    sim.step().unwrap();
    let a = sim.particles.index_of(42).unwrap();
    sim.particles.vy[a] = f64::NAN;
    match sim.step() {
        Err(EngineError::NonFinite {
            step,
            particle,
            quantity,
            ..
        }) => {
            assert_eq!(step, 1);
            assert_eq!(particle, 42);
            assert_eq!(quantity, "vy");
        }
        other => panic!("expected NonFinite, got {other:?}"),
    }
}

#[test]
fn unconverged_smoothing_length_is_an_error() {
    let config = EngineConfig {
        density: reynolds_engine::config::DensitySolver {
            tolerance: 1e-4,
            max_iterations: 3,
        },
        ..EngineConfig::default()
    };
    let domain = PeriodicBox::cube(1.0);
    let mut p = initial::uniform_box(&domain, Lattice::Cubic, 8, 1.0, config.eta);
    // A guess 5x too small: three clamped Newton steps (x1.2 each) cannot reach the root and the
    // bisection bracket [h/2, 2h] does not contain it.
    let a = p.index_of(7).unwrap();
    p.h[a] *= 0.2;
    match Simulation::new(config, domain, p) {
        Err(EngineError::SmoothingLength { step, particle, .. }) => {
            assert_eq!(step, 0);
            assert_eq!(particle, 7);
        }
        other => panic!("expected SmoothingLength, got {:?}", other.map(|_| ())),
    }
}

#[test]
fn collapsing_timestep_is_an_error() {
    let mut sim = common::random_box(8, 0.1, EngineConfig::default(), 4);
    sim.step().unwrap();
    let a = sim.particles.index_of(5).unwrap();
    // A particle at 1e8 cs: its signal speed sets dt ~ 0.3 h / 1e8, far below 1e-6 dt_initial.
    sim.particles.vx[a] = 1e8;
    match sim.step() {
        Err(EngineError::TimestepCollapse {
            step,
            dt,
            dt_initial,
            ..
        }) => {
            assert_eq!(step, 2);
            assert!(dt < 1e-6 * dt_initial);
        }
        other => panic!("expected TimestepCollapse, got {:?}", other.map(|_| ())),
    }
}
