//! The isothermal shock tube in the periodic unit cube (docs/physics.md 9.5): the gas at rest
//! with density 1 for x < L/2 and `ratio` beyond, so that two mirror-image Riemann problems,
//! at x = L/2 and at x = 0, run apart until their waves meet. Each has a uniform plateau between
//! its rarefaction's tail and its shock, whose exact density the SPH plateau is measured
//! against. On a lattice or a glass the particles keep their places and the masses carry the
//! density (a particle's volume, hence h, is the same on both sides), as the engine's own
//! lattice tube does.
//!
//! The exact solution is the isothermal one: rho_m solves
//! c ln(rho_m / rho_L) + c (rho_m - rho_R) / sqrt(rho_m rho_R) = 0, v_m = c ln(rho_L / rho_m),
//! the shock moves at s = rho_m v_m / (rho_m - rho_R), the rarefaction's tail at v_m - c.

use reynolds_engine::Particles;

/// The density ratio of a study's tube unless it sets one (rho_R / rho_L).
pub const DEFAULT_RATIO: f64 = 0.5;

/// Multiply the masses beyond x = side / 2 by `ratio` (the particles being at rest and uniform,
/// that is the density's jump).
pub fn set(p: &mut Particles, ratio: f64, side: f64) {
    for a in 0..p.len() {
        if p.x[a] >= 0.5 * side {
            p.m[a] *= ratio;
        }
        p.vx[a] = 0.0;
        p.vy[a] = 0.0;
        p.vz[a] = 0.0;
    }
}

/// The exact plateau of a tube with densities 1 and `ratio` and sound speed `cs`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Exact {
    /// Its density.
    pub rho: f64,
    /// Its velocity, away from the dense side.
    pub v: f64,
    /// The shock's speed.
    pub shock: f64,
    /// The rarefaction tail's speed (v - cs; negative: back into the dense side).
    pub tail: f64,
}

/// The exact solution by bisection on (rho_R, rho_L), where the left side of its equation
/// changes sign once; 200 halvings reach round-off.
pub fn exact(ratio: f64, cs: f64) -> Exact {
    let f = |r: f64| r.ln() + (r - ratio) / (r * ratio).sqrt();
    let (mut lo, mut hi) = (ratio, 1.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let rho = 0.5 * (lo + hi);
    let v = -cs * rho.ln();
    Exact {
        rho,
        v,
        shock: rho * v / (rho - ratio),
        tail: v - cs,
    }
}

/// The plateau an SPH state shows at time `t`: the mean density of the particles at least two
/// smoothing lengths clear of both its ends, in both tubes; `None` if no particle is.
pub fn plateau(x: &[f64], h: &[f64], rho: &[f64], e: &Exact, t: f64, side: f64) -> Option<f64> {
    let half = 0.5 * side;
    let (mut sum, mut n) = (0.0, 0usize);
    for a in 0..x.len() {
        // Distance travelled from the nearer interface along its own tube's direction: the
        // tube at side / 2 runs towards +x, its mirror at 0 towards -x.
        let d = if x[a] >= 0.5 * half && x[a] < 1.5 * half {
            x[a] - half
        } else if x[a] < 0.5 * half {
            -x[a]
        } else {
            side - x[a]
        };
        let margin = 2.0 * h[a];
        if d > e.tail * t + margin && d < e.shock * t - margin {
            sum += rho[a];
            n += 1;
        }
    }
    (n > 0).then(|| sum / n as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The exact solution reproduces the values docs/physics.md 9.5 checked independently.
    #[test]
    fn the_exact_plateau_is_the_isothermal_one() {
        for (ratio, rho, v, s) in [
            (0.125, 0.34578, 1.06195, 1.6632),
            (0.25, 0.49662, 0.69992, 1.40943),
        ] {
            let e = exact(ratio, 1.0);
            assert!((e.rho - rho).abs() < 5e-5, "{ratio}: {e:?}");
            assert!((e.v - v).abs() < 5e-5, "{ratio}: {e:?}");
            assert!((e.shock - s).abs() < 5e-4, "{ratio}: {e:?}");
        }
    }

    /// Particles are counted in both tubes' plateaus only: those 2h clear of the tail and the
    /// shock, on each side of each interface.
    #[test]
    fn the_plateau_is_read_clear_of_its_ends_in_both_tubes() {
        let e = exact(0.5, 1.0);
        let t = 0.2;
        // The plateau of the tube at 1/2 runs from 0.5 + tail t = 0.37 to 0.5 + s t = 0.74
        // (0.39 to 0.72 clear of 2h); its mirror's from 1 - s t = 0.76 through x = 0 to
        // tail t = 0.13 past it.
        let x = [0.35, 0.55, 0.70, 0.74, 0.95, 0.2, 0.02];
        let h = [0.01; 7];
        let rho = [9.0, 0.7, 0.8, 9.0, 0.6, 9.0, 0.7];
        let got = plateau(&x, &h, &rho, &e, t, 1.0).expect("a plateau");
        assert!((got - 0.7).abs() < 1e-12, "{got}");
        assert_eq!(plateau(&x[..1], &h[..1], &rho[..1], &e, t, 1.0), None);
    }
}
