//! The golden run: three small runs that between them take most of the engine's paths, hashed
//! with blake3 and pinned beside the model version in `MODEL_DIGESTS`. Any change of results,
//! however small, fails here, so it cannot slip past `MODEL_VERSION` into cached results.
//! The digest is the same in debug and release, on any thread count and on either instruction
//! set (no fast-math, fixed reduction orders): the profiles and thread counts (1, 2 and 5) were
//! compared by hand when it was pinned, the instruction sets are compared here, in this binary of
//! its own since their switch is process-wide. About 0.2 s in release and 3-5 s in debug.

use reynolds_engine::{
    initial, simd, DrivingKind, DrivingSchedule, EngineConfig, Eos, ForcingSpectrum, KernelKind,
    Lattice, NeighbourLists, Particles, PeriodicBox, Simulation, Switch, MODEL_DIGESTS,
    MODEL_VERSION,
};

/// A unit box of nx^3 particles on a cubic lattice with a seeded random velocity field of rms
/// Mach `mach` (cs = 1), the smoothing lengths' first guess scaled by `h_guess`.
fn start(config: EngineConfig, nx: usize, mach: f64, seed: u64, h_guess: f64) -> Start {
    let domain = PeriodicBox::cube(1.0);
    let mut p = initial::uniform_box(&domain, Lattice::Cubic, nx, 1.0, config.eta);
    initial::random_velocity(&mut p, &domain, mach, 1.0, seed, 2);
    // Sound speed 1 for gamma 5/3: cs^2 = gamma (gamma - 1) u.
    p.u.fill(0.9);
    p.h.iter_mut().for_each(|h| *h *= h_guess);
    Start(config, domain, p)
}

/// A run's configuration, box and initial particles.
struct Start(EngineConfig, PeriodicBox, Particles);

/// The checkpoint after `n` steps from `start`, with the neighbour lists `lists`.
fn steps(start: Start, n: usize, lists: NeighbourLists) -> Vec<u8> {
    let Start(config, domain, p) = start;
    let mut sim =
        Simulation::new_with(config, domain, p, lists).expect("the golden set-up is valid");
    for _ in 0..n {
        sim.step().expect("the golden run steps");
    }
    sim.checkpoint()
}

/// Cubic kernel, isothermal, constant alpha: 16^3 at Mach 0.5, 10 steps (enough slabs for the
/// density's first iteration and the force to take each pair once, as in the studies' boxes).
fn plain(lists: NeighbourLists) -> Vec<u8> {
    steps(start(EngineConfig::default(), 16, 0.5, 3, 1.0), 10, lists)
}

/// Cubic kernel, isothermal, Morris & Monaghan, OU driving per interval: 8^3 at Mach 1, 20 steps
/// (too few slabs: every pair loop gathers).
fn driven(lists: NeighbourLists) -> Vec<u8> {
    let mut c = EngineConfig::default();
    c.viscosity.switch = Switch::MorrisMonaghan;
    c.driving.kind = DrivingKind::OrnsteinUhlenbeck;
    c.driving.seed = 2012;
    // Stronger than the default, so the forcing moves the particles within 20 steps.
    c.driving.energy = 0.5;
    steps(start(c, 8, 1.0, 7, 1.0), 20, lists)
}

/// Wendland C4, adiabatic, Cullen & Dehnen with Balsara and beta scaled by alpha, explicit shear
/// and bulk viscosity, once-per-step driving with a parabola and a mixed projection: 16^3 at
/// Mach 2, 10 steps (enough slabs for the force to take each pair once; the 8^3 run gathers).
/// The smoothing lengths start at 0.8 of the lattice's, so the density solve at t = 0 rebuilds
/// its lists for particles whose h outgrew them.
fn viscous(lists: NeighbourLists) -> Vec<u8> {
    let kernel = KernelKind::WendlandC4;
    let mut c = EngineConfig {
        kernel,
        eta: kernel.default_eta(),
        eos: Eos::Adiabatic { gamma: 5.0 / 3.0 },
        ..EngineConfig::default()
    };
    let v = &mut c.viscosity;
    v.switch = Switch::CullenDehnen;
    (v.alpha, v.alpha_min) = (0.0, 0.0);
    v.balsara = true;
    v.beta_scales_with_alpha = true;
    (v.nu, v.bulk) = (2e-3, 1e-3);
    let d = &mut c.driving;
    d.kind = DrivingKind::OrnsteinUhlenbeck;
    d.schedule = DrivingSchedule::OncePerStep;
    d.spectrum = ForcingSpectrum::Parabola;
    d.solenoidal_weight = 0.5;
    d.energy = 0.5;
    d.seed = 4;
    steps(start(c, 16, 2.0, 11, 0.8), 10, lists)
}

/// blake3 of the runs' checkpoints, in hex, with the neighbour lists `lists`.
fn golden_digest(lists: NeighbourLists) -> String {
    let mut hasher = blake3::Hasher::new();
    hasher.update(&plain(lists));
    hasher.update(&driven(lists));
    hasher.update(&viscous(lists));
    hasher.finalize().to_hex().to_string()
}

#[test]
fn the_digest_table_ends_at_this_model_version_with_distinct_rows() {
    let last = MODEL_DIGESTS.last().expect("at least one pinned digest");
    assert_eq!(
        last.0, MODEL_VERSION,
        "the last row of MODEL_DIGESTS must be the current MODEL_VERSION"
    );
    for pair in MODEL_DIGESTS.windows(2) {
        assert!(pair[0].0 < pair[1].0, "versions must increase: {pair:?}");
    }
    for (i, (v, d)) in MODEL_DIGESTS.iter().enumerate() {
        let hex = d.len() == 64
            && d.bytes()
                .all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b));
        assert!(
            hex,
            "version {v}: {d} is not a blake3 digest in lower-case hex"
        );
        assert!(
            MODEL_DIGESTS[..i].iter().all(|(_, e)| e != d),
            "version {v} repeats an earlier digest: a bumped version must change results"
        );
    }
}

/// Both instruction sets, and both ways of getting the neighbour lists (kept from the density
/// solve for the force, or rebuilt in the force), in one test: the instruction-set switch is
/// process-wide, and tests run side by side.
#[test]
fn the_golden_run_gives_the_pinned_digest_on_both_instruction_sets_and_lists() {
    let (version, pinned) = *MODEL_DIGESTS.last().expect("at least one pinned digest");
    simd::set_baseline_only(false);
    let digest = golden_digest(NeighbourLists::Kept);
    assert!(
        digest == pinned,
        "results changed: the golden run's digest is {digest}, model version {version} pins \
         {pinned}. If the change is intended, bump MODEL_VERSION (engine/src/lib.rs, saying why) \
         and add the row ({}, \"{digest}\") to MODEL_DIGESTS; if not, find what changed the bits.",
        version + 1
    );
    if simd::avx2() {
        simd::set_baseline_only(true);
        let baseline = golden_digest(NeighbourLists::Kept);
        let rebuilt = golden_digest(NeighbourLists::Rebuilt);
        simd::set_baseline_only(false);
        assert_eq!(
            baseline, digest,
            "the baseline pair loops give other bits than the AVX2 ones"
        );
        assert_eq!(
            rebuilt, digest,
            "the baseline pair loops give other bits with the lists rebuilt"
        );
    } else {
        eprintln!("this CPU has no AVX2 (and popcnt): the baseline path was the only one run");
    }
    assert_eq!(
        golden_digest(NeighbourLists::Rebuilt),
        digest,
        "the lists rebuilt in the force give other bits than the lists kept for it"
    );
}
