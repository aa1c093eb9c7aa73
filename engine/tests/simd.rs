//! The pair loops give the same bits on the baseline instruction set and with AVX2: each lane
//! does the same IEEE operations and Rust never fuses a multiply-add, so a task's results do not
//! depend on the vector width of the machine that computed them. (On a CPU without AVX2 the test
//! says it is skipped.) Its own test binary: the switch is process-wide.

mod common;

use reynolds_engine::{simd, EngineConfig, Eos, KernelKind, Switch};

fn run(config: EngineConfig, baseline: bool) -> Vec<u8> {
    simd::set_baseline_only(baseline);
    let mut sim = common::random_box(10, 0.5, config, 5);
    // Sound speed 1 for the adiabatic run (u = cs^2 / (gamma (gamma - 1))).
    sim.particles.u.fill(0.9);
    for _ in 0..20 {
        sim.step().unwrap();
    }
    simd::set_baseline_only(false);
    sim.checkpoint()
}

#[test]
fn baseline_and_avx2_pair_loops_give_the_same_bits() {
    simd::set_baseline_only(false);
    if !simd::avx2() {
        // Both runs would take the baseline path: nothing to compare on this CPU.
        eprintln!("skipped: this CPU has no AVX2 (and popcnt), so there is no second path");
        return;
    }
    // Default run: cubic kernel, constant alpha, isothermal.
    let plain = EngineConfig::default();
    // Every other path of the loops: the matrix-corrected gradients of Cullen & Dehnen in the
    // density solve, explicit viscosity and du/dt in the force, another kernel.
    let mut other = EngineConfig {
        kernel: KernelKind::Quintic,
        ..EngineConfig::default()
    };
    other.viscosity.switch = Switch::CullenDehnen;
    other.viscosity.nu = 1e-3;
    other.viscosity.bulk = 1e-3;
    other.eos = Eos::Adiabatic { gamma: 5.0 / 3.0 };
    for (name, config) in [
        ("default", plain),
        ("quintic, CD, explicit nu, adiabatic", other),
    ] {
        let base = run(config, true);
        let fast = run(config, false);
        assert!(base == fast, "{name}: baseline and AVX2 states differ");
    }
}
