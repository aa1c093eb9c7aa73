//! The pair loops and the driving give the same bits on every instruction-set path the CPU has:
//! the baseline, AVX2 and AVX-512 (which for now runs the AVX2 copy of the loops). Each lane does
//! the same IEEE operations and Rust never fuses a multiply-add, so a task's results do not
//! depend on the vector width of the machine that computed them. Paths this CPU lacks are named
//! as skipped. Its own test binary: the ceiling on the paths is process-wide.

mod common;

use reynolds_engine::driving::DrivingKind;
use reynolds_engine::simd::{self, Level};
use reynolds_engine::{EngineConfig, Eos, KernelKind, Switch};

/// 20 steps of a 10^3 random box on `level` (the ceiling set there, and checked to be the path
/// taken), as checkpoint bytes.
fn run(config: EngineConfig, level: Level) -> Vec<u8> {
    simd::set_ceiling(level);
    assert_eq!(
        simd::level(),
        level,
        "the loops do not take the {level:?} path"
    );
    let mut sim = common::random_box(10, 0.5, config, 5);
    // Sound speed 1 for the adiabatic run (u = cs^2 / (gamma (gamma - 1))).
    sim.particles.u.fill(0.9);
    for _ in 0..20 {
        sim.step().unwrap();
    }
    simd::set_ceiling(Level::Avx512);
    sim.checkpoint()
}

/// The default ceiling lets the loops take the best path the CPU has, and `set_baseline_only`
/// (which the golden test uses) is the ceiling at the baseline.
fn check_the_ceiling(best: Level) {
    simd::set_baseline_only(true);
    assert_eq!(simd::level(), Level::Baseline);
    assert!(!simd::avx2());
    simd::set_baseline_only(false);
    assert_eq!(simd::level(), best);
    assert_eq!(simd::avx2(), best >= Level::Avx2);
    for level in Level::ALL {
        simd::set_ceiling(level);
        assert_eq!(simd::ceiling(), level);
        assert!(simd::level() <= level);
    }
    simd::set_ceiling(Level::Avx512);
}

/// One test, so that nothing else in this binary moves the ceiling while it runs.
#[test]
fn every_instruction_set_path_gives_the_same_bits() {
    let (paths, missing): (Vec<Level>, Vec<Level>) =
        Level::ALL.into_iter().partition(|l| l.supported());
    check_the_ceiling(*paths.last().unwrap());
    eprintln!("paths on this CPU: {paths:?}");
    if !missing.is_empty() {
        eprintln!("skipped: this CPU lacks the {missing:?} path(s)");
    }
    if paths.len() < 2 {
        // Every run would take the baseline path: nothing to compare on this CPU.
        return;
    }
    // Default run: cubic kernel, constant alpha, isothermal.
    let plain = EngineConfig::default();
    // Every other path of the loops: the matrix-corrected gradients of Cullen & Dehnen in the
    // density solve, explicit viscosity and du/dt in the force, another kernel, the driving's
    // mode sum.
    let mut other = EngineConfig {
        kernel: KernelKind::Quintic,
        ..EngineConfig::default()
    };
    other.viscosity.switch = Switch::CullenDehnen;
    other.viscosity.nu = 1e-3;
    other.viscosity.bulk = 1e-3;
    other.eos = Eos::Adiabatic { gamma: 5.0 / 3.0 };
    other.driving.kind = DrivingKind::OrnsteinUhlenbeck;
    for (name, config) in [
        ("default", plain),
        ("quintic, CD, explicit nu, adiabatic, driven", other),
    ] {
        let base = run(config, Level::Baseline);
        for &level in &paths[1..] {
            let fast = run(config, level);
            assert!(base == fast, "{name}: baseline and {level:?} states differ");
        }
    }
}
