//! The engine's memory budget per particle, part by part (`Simulation::memory`): a run holds the
//! arrays its physics needs and no more, and the scratch of phases never live together shares
//! one buffer. A new per-particle array, or scratch held between steps, fails here.

use reynolds_engine::{
    initial, EngineConfig, Eos, Lattice, MemoryUse, NeighbourLists, PeriodicBox, Simulation, Switch,
};

/// Bytes per particle of each part after a few steps of a 24^3 random box (the grid has slabs,
/// so the density and force take each pair once, the path of every study run).
fn per_particle(config: EngineConfig, lists: NeighbourLists) -> (MemoryUse, f64, usize) {
    let domain = PeriodicBox::cube(1.0);
    let mut p = initial::uniform_box(&domain, Lattice::Cubic, 24, 1.0, config.eta);
    initial::random_velocity(&mut p, &domain, 0.3, 1.0, 3, 2);
    // Sound speed 1 where u is evolved (u = cs^2 / (gamma (gamma - 1)) at gamma 5/3).
    p.u.fill(0.9);
    let mut sim = Simulation::new_with(config, domain, p, lists).unwrap();
    for _ in 0..3 {
        sim.step().unwrap();
    }
    let n = sim.particles.len();
    (sim.memory(), sim.pair_count() as f64 / n as f64, n)
}

/// An isothermal run with a constant alpha holds 16 arrays of f64 and the ids: no predicted u
/// and no du/dt, no predicted velocity (only the records hold it), no curl v (nothing reads
/// it), no alpha (one number); the sort's counts and slots live in the outputs' buffer (40
/// bytes a particle: the force's five outputs, more than the density's four sums) without
/// growing it, and its permutation target in the solved h's array; the kept lists hold their
/// pairs, the offsets and at most one page of rounding a room of 512 particles.
#[test]
fn an_isothermal_run_holds_only_what_it_needs() {
    let (m, neighbours, n) = per_particle(EngineConfig::default(), NeighbourLists::Kept);
    assert_eq!(m.particles, n * (4 + 16 * 8), "particle arrays");
    assert_eq!(m.records, n * 112, "records");
    assert_eq!(
        m.outputs,
        n * 40,
        "outputs: the sort's scratch or the density's sums grew the buffer"
    );
    assert_eq!(m.solve, n * 8, "solve: the solved h only");
    assert_eq!(m.driving, 0, "no driving, no driving array");
    // The grid (a cell index a particle, ~0.5 cells a particle), the scans' f32 x, y, z and
    // reach, the search lengths: 4 + 2 + 16 + 8, and the f32 copies' padding.
    let search = m.search as f64 / n as f64;
    assert!(search <= 32.0, "search holds {search:.1} bytes a particle");
    // Each unordered pair once (pair_count counts both sides), 4 bytes each, the offsets, and
    // one page of 4096 bytes a room of 512 particles at the most.
    let lists = m.lists as f64 / n as f64;
    let bound = 4.0 * neighbours / 2.0 + 4.0 + 4096.0 / 512.0;
    assert!(
        lists <= bound,
        "lists {lists:.1} bytes a particle, bound {bound:.1}"
    );
    assert!(
        lists >= 4.0 * neighbours / 2.0,
        "lists {lists:.1} hold fewer than their pairs"
    );
}

/// An adiabatic run adds the predicted u and du/dt; the Balsara limiter curl v (three arrays, and
/// the density's sums with it, 56 bytes); the Cullen & Dehnen switch alpha per particle, curl v,
/// its gradient sums in the outputs (27 sums, 216 bytes) and D(div v)/Dt beside the solved h; the
/// Morris & Monaghan switch alpha alone.
#[test]
fn the_energy_equation_and_the_switch_add_their_arrays() {
    let adiabatic = EngineConfig {
        eos: Eos::Adiabatic { gamma: 5.0 / 3.0 },
        ..EngineConfig::default()
    };
    let (m, _, n) = per_particle(adiabatic, NeighbourLists::Kept);
    assert_eq!(
        m.particles,
        n * (4 + 18 * 8),
        "adiabatic: the predicted u and du/dt"
    );
    let mut balsara = EngineConfig::default();
    balsara.viscosity.balsara = true;
    let (m, _, n) = per_particle(balsara, NeighbourLists::Kept);
    assert_eq!(m.particles, n * (4 + 19 * 8), "Balsara: curl v");
    assert_eq!(m.outputs, n * 56, "Balsara: the density's sums with curl v");
    let mut cd = EngineConfig::default();
    cd.viscosity.switch = Switch::CullenDehnen;
    let (m, _, n) = per_particle(cd, NeighbourLists::Kept);
    assert_eq!(
        m.particles,
        n * (4 + 20 * 8),
        "Cullen & Dehnen: alpha and curl v"
    );
    assert_eq!(m.outputs, n * 216, "Cullen & Dehnen: the gradient sums");
    assert_eq!(m.solve, n * 16, "Cullen & Dehnen: D(div v)/Dt");
    let mut mm = EngineConfig::default();
    mm.viscosity.switch = Switch::MorrisMonaghan;
    let (m, _, n) = per_particle(mm, NeighbourLists::Kept);
    assert_eq!(m.particles, n * (4 + 17 * 8), "Morris & Monaghan: alpha");
    assert_eq!(m.outputs, n * 40, "Morris & Monaghan: no curl v");
}

/// With the lists rebuilt in the force nothing holds them between the loops (the slabs' scratch
/// is a chunk's lists, freed with the slab), every other part is as with the lists kept, and the
/// lists the loops read have the same pairs.
#[test]
fn rebuilt_lists_hold_nothing_between_the_loops() {
    let (kept, pairs, n) = per_particle(EngineConfig::default(), NeighbourLists::Kept);
    let (rebuilt, rebuilt_pairs, _) =
        per_particle(EngineConfig::default(), NeighbourLists::Rebuilt);
    assert!(kept.lists > 0, "the kept lists were measured");
    assert_eq!(rebuilt.lists, 0, "lists held with the lists rebuilt");
    assert_eq!(
        MemoryUse { lists: 0, ..kept },
        rebuilt,
        "the other parts differ"
    );
    assert_eq!(
        pairs, rebuilt_pairs,
        "the rebuilt lists' pairs, {n} particles"
    );
}
