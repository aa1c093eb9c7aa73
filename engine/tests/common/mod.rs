//! Set-ups shared by the engine's physics tests.
#![allow(dead_code)]

use reynolds_engine::{initial, EngineConfig, Lattice, PeriodicBox, Simulation};

/// A unit cube at nx^3 with a random smooth velocity field of rms Mach `mach`.
pub(crate) fn random_box(nx: usize, mach: f64, config: EngineConfig, seed: u64) -> Simulation {
    let domain = PeriodicBox::cube(1.0);
    let mut p = initial::uniform_box(&domain, Lattice::Cubic, nx, 1.0, config.eta);
    initial::random_velocity(&mut p, &domain, mach, 1.0, seed, 2);
    p.alpha.fill(config.viscosity.alpha);
    Simulation::new(config, domain, p).expect("set-up must be valid")
}

/// No artificial viscosity at all (alpha = beta = 0): the pure, energy-conserving SPH equations.
pub(crate) fn inviscid() -> EngineConfig {
    let mut c = EngineConfig::default();
    c.viscosity.alpha = 0.0;
    c.viscosity.beta = 0.0;
    c
}

/// Exact isothermal Riemann solution: (rho_m, v_m, shock speed).
pub(crate) fn star_state(rho_l: f64, rho_r: f64, c: f64) -> (f64, f64, f64) {
    // f(rho_m) = c ln(rho_m/rho_l) + c (rho_m - rho_r)/sqrt(rho_m rho_r) rises with rho_m.
    let f = |rm: f64| c * (rm / rho_l).ln() + c * (rm - rho_r) / (rm * rho_r).sqrt();
    let (mut lo, mut hi) = (rho_r, rho_l);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let rm = 0.5 * (lo + hi);
    let vm = -c * (rm / rho_l).ln();
    (rm, vm, rm * vm / (rm - rho_r))
}

pub(crate) fn exact_density(xi: f64, t: f64, rho_l: f64, rho_r: f64, c: f64) -> f64 {
    let (rm, vm, s) = star_state(rho_l, rho_r, c);
    let w = xi / t;
    if w < -c {
        rho_l
    } else if w < vm - c {
        rho_l * (-(w + c) / c).exp()
    } else if w < s {
        rm
    } else {
        rho_r
    }
}

/// A periodic tube [0, 2) x w x w: left state rho_l on [0, 1), right state rho_r on [1, 2), on one
/// cubic lattice of n particles per unit length with masses in the ratio of the densities.
pub(crate) fn shock_tube(n: usize, rho_l: f64, rho_r: f64, config: EngineConfig) -> Simulation {
    let dl = 1.0 / n as f64;
    let w = 12.0 * dl;
    let domain = PeriodicBox { size: [2.0, w, w] };
    let pts = initial::cubic_points(&domain, [2 * n, 12, 12]);
    let mut p = initial::particles_at(&pts, &domain, 1.0, config.eta);
    let m = rho_l * dl * dl * dl;
    for a in 0..p.len() {
        let rho = if p.x[a] < 1.0 { rho_l } else { rho_r };
        p.m[a] = m * rho / rho_l;
        p.h[a] = config.eta * dl;
    }
    Simulation::new(config, domain, p).expect("valid tube")
}

/// Least-squares slope of `ys` against `xs`.
pub(crate) fn slope(xs: &[f64], ys: &[f64]) -> f64 {
    let n = xs.len() as f64;
    let (xm, ym) = (xs.iter().sum::<f64>() / n, ys.iter().sum::<f64>() / n);
    let cov: f64 = xs.iter().zip(ys).map(|(x, y)| (x - xm) * (y - ym)).sum();
    let var: f64 = xs.iter().map(|x| (x - xm) * (x - xm)).sum();
    cov / var
}

/// A periodic tube of equal-mass particles: the left state rho_l on [0, 1/2) and the right state
/// on [1/2, 5/4) are glasses of n and n / r^(1/3) particles per unit length (r = rho_l / rho_r, a
/// cube number), each relaxed in its own periodic block; cross-section w = 12 / n. Up to t = 0.2
/// (cs = 1) the waves of the mirrored interface at x = 0 stay clear of x in [1/4, 7/8].
pub(crate) fn shock_tube_glass(
    n: usize,
    rho_l: f64,
    rho_r: f64,
    config: EngineConfig,
) -> Simulation {
    use reynolds_engine::glass::{glass, GlassParams};
    let ratio = (rho_l / rho_r).cbrt().round() as usize;
    assert!(
        ((ratio.pow(3) as f64) - rho_l / rho_r).abs() < 1e-9
            && (3 * n / 4).is_multiple_of(ratio)
            && 12usize.is_multiple_of(ratio),
        "the density ratio must be a cube dividing the grid"
    );
    let dl = 1.0 / n as f64;
    let w = 12.0 * dl;
    // Relaxed to the density floor only, as the tube's measured figures were (docs/physics.md
    // 9.5): the quiet default relaxes 5-10 times longer, and the shock does not need it.
    let params = GlassParams {
        kernel: config.kernel,
        eta: config.eta,
        max_steps: 300,
        damping: 0.5,
        quiet: None,
        ..GlassParams::default()
    };
    let left_block = PeriodicBox { size: [0.5, w, w] };
    let right_block = PeriodicBox { size: [0.75, w, w] };
    let left = glass(&left_block, [n / 2, 12, 12], rho_l, &params).expect("left glass");
    let counts = [3 * n / 4 / ratio, 12 / ratio, 12 / ratio];
    let right = glass(
        &right_block,
        counts,
        rho_r,
        &GlassParams { seed: 2, ..params },
    )
    .expect("right glass");
    let domain = PeriodicBox { size: [1.25, w, w] };
    let (l, r) = (&left.particles, &right.particles);
    let mut p = reynolds_engine::Particles::zeros(l.len() + r.len());
    let mut a = 0;
    for (q, shift) in [(l, 0.0), (r, 0.5)] {
        for i in 0..q.len() {
            p.x[a] = q.x[i] + shift;
            p.y[a] = q.y[i];
            p.z[a] = q.z[i];
            p.m[a] = q.m[i];
            p.h[a] = q.h[i];
            p.rho[a] = q.rho[i];
            a += 1;
        }
    }
    p.omega.fill(1.0);
    Simulation::new(config, domain, p).expect("valid tube")
}
