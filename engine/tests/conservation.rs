//! Conservation: momentum to round-off with viscosity on, and energy without secular drift when
//! the equations have no dissipation (docs/physics.md 9.1).

mod common;

use reynolds_engine::EngineConfig;

#[test]
fn momentum_is_conserved_to_round_off_over_200_steps() {
    let mut sim = common::random_box(12, 0.3, EngineConfig::default(), 3);
    let d0 = sim.diagnostics();
    for _ in 0..200 {
        sim.step().unwrap();
        let d = sim.diagnostics();
        for k in 0..3 {
            // Pair forces are antisymmetric to the last bit, so only the summation order of
            // ~1e3 particles' accelerations (relative error ~1e-16 each) is left: 1e-13 is
            // what Phantom's Sedov test achieves (7e-15) with margin.
            let err = (d.momentum[k] - d0.momentum[k]).abs() / d0.momentum_scale;
            assert!(
                err < 1e-13,
                "step {}: momentum[{k}] error {err:e}",
                sim.step
            );
        }
    }
}

#[test]
fn energy_has_no_secular_drift_without_viscosity() {
    // Courant 0.1: the leapfrog's bounded O(dt^2) energy oscillation is ~2e-3 E_kin at the
    // default 0.3 for this Mach 0.1 field (measured; it scales as dt^2), so a smaller step is what
    // lets a secular drift of the bound's size stand out.
    let mut config = common::inviscid();
    config.timestep.courant = 0.1;
    let mut sim = common::random_box(16, 0.1, config, 5);
    let d0 = sim.diagnostics();
    let (mut ts, mut es) = (Vec::new(), Vec::new());
    while sim.time < 10.0 {
        sim.step().unwrap();
        let d = sim.diagnostics();
        let de = (d.total_energy() - d0.total_energy()) / d0.kinetic_energy;
        // Leapfrog keeps the energy error bounded and O(dt^2); 1e-3 of the kinetic energy is the
        // issue's bound (the h tolerance 1e-4 adds a small non-Hamiltonian part).
        assert!(de.abs() < 1e-3, "t = {}: dE/E_kin = {de:e}", sim.time);
        ts.push(sim.time);
        es.push(de);
    }
    // Secular drift: the least-squares slope over 10 sound-crossing times must stay at half the
    // bound (measured: 2.4-2.9e-4 over seeds 1-8, from the lattice-scale noise the unstable cubic
    // lattice develops; it was 2.3-2.5e-4 with Omega at the h the sums were taken at, and 2.8e-4
    // with h converged to 1e-8).
    let drift = common::slope(&ts, &es) * 10.0;
    assert!(
        drift.abs() < 5e-4,
        "secular drift {drift:e} of E_kin over 10 crossing times"
    );
}
