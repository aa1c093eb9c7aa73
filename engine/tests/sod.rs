//! Isothermal shock tube against the exact Riemann solution (docs/physics.md 9.5): cs = 1,
//! constant alpha = 1, beta = 2, at t = 0.2.
//!
//! The tube of docs/physics.md 9.5 (rho_R = 0.125, equal masses, 256 particles per unit length
//! on the left) runs on glasses. On a cubic lattice it cannot pass: the rarefaction stretches the
//! lattice 2.9x along x only, its planes then sit further apart than the kernel reaches and the
//! SPH density of such planes floors (a lattice stretched 1/0.35 reads rho = 0.448 instead of
//! 0.333, for every kernel), so the plateau came out at 0.49 instead of 0.346. A glass has no
//! planes. The lattice tube is still tested where it works, at rho_R = 0.5 (half-mass particles,
//! stretch 1.4x).

mod common;

use common::{exact_density, star_state};
use reynolds_engine::{EngineConfig, Simulation};

#[test]
fn star_state_matches_physics_md() {
    let (rm, vm, s) = star_state(1.0, 0.125, 1.0);
    assert!(
        (rm - 0.34578).abs() < 5e-5 && (vm - 1.06195).abs() < 5e-5 && (s - 1.6632).abs() < 5e-4
    );
    let (rm, vm, s) = star_state(1.0, 0.25, 1.0);
    assert!(
        (rm - 0.49662).abs() < 5e-5 && (vm - 0.69992).abs() < 5e-5 && (s - 1.40943).abs() < 5e-4
    );
}

/// What a run to t = 0.2 gives: the L1 density error over the window (normalised by rho_L), the
/// mean density of the plateau (3 h clear of the rarefaction tail and of the shock) and the
/// position of the sharp shock with the mass the tube holds within 0.05 of the exact one.
struct Tube {
    l1: f64,
    plateau: f64,
    shock: f64,
}

/// Run the tube with its interface at `x0`, compared over `window` (offsets from `x0`). The tube
/// is periodic, so a mirrored problem runs from x = 0 whose waves must stay outside the window.
fn run(mut sim: Simulation, n: usize, state: (f64, f64), x0: f64, window: [f64; 2]) -> Tube {
    let ((rho_l, rho_r), t_end) = (state, 0.2);
    let w = sim.domain.size[1];
    while sim.time < t_end {
        sim.dt = sim.dt.min(t_end - sim.time);
        sim.step().unwrap();
    }
    let p = &sim.particles;
    let dl = 1.0 / n as f64;
    let (_, vm, s) = star_state(rho_l, rho_r, 1.0);
    let (rm, _, _) = star_state(rho_l, rho_r, 1.0);
    let (mut l1, mut plateau, mut nplateau, mut mass) = (0.0, 0.0, 0, 0.0);
    let near = [s * t_end - 0.05, s * t_end + 0.05];
    for a in 0..p.len() {
        let xi = p.x[a] - x0;
        if !(window[0]..window[1]).contains(&xi) {
            continue;
        }
        let exact = exact_density(xi, sim.time, rho_l, rho_r, 1.0);
        // Each particle stands for the length m / (rho w^2) of the tube.
        l1 += (p.rho[a] - exact).abs() * p.m[a] / p.rho[a] / (w * w);
        let (lo, hi) = (
            (vm - 1.0) * t_end + 3.0 * 1.2 * dl,
            s * t_end - 3.0 * 1.2 * dl,
        );
        if (lo..hi).contains(&xi) {
            plateau += p.rho[a];
            nplateau += 1;
        }
        if (near[0]..near[1]).contains(&xi) {
            mass += p.m[a] / (w * w);
        }
    }
    // rho_m (x_s - a) + rho_R (b - x_s) = the mass per unit area between a and b.
    let shock = (mass - rho_r * near[1] + rm * near[0]) / (rm - rho_r);
    Tube {
        l1: l1 / rho_l,
        plateau: plateau / f64::from(nplateau),
        shock,
    }
}

#[test]
fn isothermal_shock_tube_matches_the_exact_solution() {
    let (rho_l, rho_r, n) = (1.0, 0.5, 128);
    // Cross-section 12 dl: the kernel support (~2.6 dl) stays well below half of it.
    let sim = common::shock_tube(n, rho_l, rho_r, EngineConfig::default());
    let Tube { l1, plateau, .. } = run(sim, n, (rho_l, rho_r), 1.0, [-0.5, 0.5]);
    let (rm, _, _) = star_state(rho_l, rho_r, 1.0);
    // The shock is smeared over ~3 h and the rarefaction's corners over ~2 h; measured 0.0069 at
    // this resolution.
    assert!(l1 < 0.01, "L1 density error {l1}");
    // Measured 0.6%: the cubic lattice sum's own 8e-4 and the post-shock ringing.
    assert!(
        (plateau / rm - 1.0).abs() < 0.01,
        "plateau {plateau} vs {rm}"
    );
}

#[test]
fn isothermal_shock_tube_on_glass_matches_the_exact_solution_at_rho_r_0125() {
    // The tube of docs/physics.md 9.5: equal masses, right spacing 2x, both states glasses (no
    // planes for the rarefaction to pull apart).
    let (rho_l, rho_r, n) = (1.0, 0.125, 256);
    let sim = common::shock_tube_glass(n, rho_l, rho_r, EngineConfig::default());
    let Tube { l1, plateau, shock } = run(sim, n, (rho_l, rho_r), 0.5, [-0.25, 0.375]);
    let (rm, _, s) = star_state(rho_l, rho_r, 1.0);
    // The targets of docs/physics.md 9.5. Measured: L1 0.0049; plateau 0.63% low (1.05% at
    // n = 128: it is the resolution's, smeared corners and the kernel's density bias in the
    // stretched glass).
    assert!(l1 < 0.01, "L1 density error {l1}");
    assert!(
        (plateau / rm - 1.0).abs() < 0.01,
        "plateau {plateau} vs {rm}"
    );
    // Within 2 h of the exact shock, h the plateau's: 1.2 dl (rho_L / rho_m)^(1/3). Measured
    // 0.7 h behind.
    let h = 1.2 / n as f64 * (rho_l / rm).cbrt();
    assert!(
        (shock - s * 0.2).abs() < 2.0 * h,
        "shock at {shock}, exact {}",
        s * 0.2
    );
}
