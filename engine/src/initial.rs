//! Initial conditions: uniform lattices (cubic, close-packed) and a random smooth velocity field.

use crate::domain::PeriodicBox;
use crate::particles::Particles;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Arrangement of particles at t = 0.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Lattice {
    /// Simple cubic, nx^3 particles (default; the paper's set-up).
    #[default]
    Cubic,
    /// Face-centred cubic (cubic close packing), 4 nc^3 particles with nc = round(nx / 4^(1/3))
    /// cells per side, so the count is the nearest such number to nx^3.
    ClosePacked,
}

/// Cell-centred cubic lattice with `counts` points along each axis of `domain`.
pub fn cubic_points(domain: &PeriodicBox, counts: [usize; 3]) -> Vec<[f64; 3]> {
    let d = [
        domain.size[0] / counts[0] as f64,
        domain.size[1] / counts[1] as f64,
        domain.size[2] / counts[2] as f64,
    ];
    let mut pts = Vec::with_capacity(counts.iter().product());
    for k in 0..counts[2] {
        for j in 0..counts[1] {
            for i in 0..counts[0] {
                pts.push([
                    (i as f64 + 0.5) * d[0],
                    (j as f64 + 0.5) * d[1],
                    (k as f64 + 0.5) * d[2],
                ]);
            }
        }
    }
    pts
}

/// Face-centred cubic lattice of `nc` cells per side in a cube.
pub fn close_packed_points(side: f64, nc: usize) -> Vec<[f64; 3]> {
    let a = side / nc as f64;
    let basis = [
        [0.0, 0.0, 0.0],
        [0.5, 0.5, 0.0],
        [0.5, 0.0, 0.5],
        [0.0, 0.5, 0.5],
    ];
    let mut pts = Vec::with_capacity(4 * nc * nc * nc);
    for k in 0..nc {
        for j in 0..nc {
            for i in 0..nc {
                for b in &basis {
                    pts.push([
                        (i as f64 + b[0] + 0.25) * a,
                        (j as f64 + b[1] + 0.25) * a,
                        (k as f64 + b[2] + 0.25) * a,
                    ]);
                }
            }
        }
    }
    pts
}

/// Equal-mass particles at `points`, at rest, with total mass `rho0 * volume` and h from
/// h = eta (m / rho0)^(1/3).
pub fn particles_at(points: &[[f64; 3]], domain: &PeriodicBox, rho0: f64, eta: f64) -> Particles {
    let n = points.len();
    let m = rho0 * domain.volume() / n as f64;
    let h = eta * (m / rho0).cbrt();
    let mut p = Particles::zeros(n);
    for (i, pt) in points.iter().enumerate() {
        p.x[i] = pt[0];
        p.y[i] = pt[1];
        p.z[i] = pt[2];
    }
    p.m.fill(m);
    p.h.fill(h);
    p.rho.fill(rho0);
    p.omega.fill(1.0);
    p.wrap_positions(domain);
    p
}

/// Reject resolutions too small for a periodic SPH box: below 4 particles per side the kernel
/// support (2.4 spacings for the cubic at eta 1.2) exceeds half the box.
pub fn check_resolution(nx: usize) -> crate::Result<()> {
    if nx < 4 {
        return Err(crate::EngineError::Config {
            field: "resolution",
            value: nx.to_string(),
            reason: "must be at least 4 particles per side",
        });
    }
    Ok(())
}

/// A uniform box of density `rho0` with about `nx^3` particles on `lattice`.
pub fn uniform_box(
    domain: &PeriodicBox,
    lattice: Lattice,
    nx: usize,
    rho0: f64,
    eta: f64,
) -> Particles {
    let pts = match lattice {
        Lattice::Cubic => {
            // Keep the spacing equal along every axis of a non-cubic box.
            let d = domain.size[0] / nx as f64;
            let counts = domain.size.map(|l| ((l / d).round() as usize).max(1));
            cubic_points(domain, counts)
        }
        Lattice::ClosePacked => {
            let nc = ((nx as f64 / 4f64.cbrt()).round() as usize).max(1);
            close_packed_points(domain.size[0], nc)
        }
    };
    particles_at(&pts, domain, rho0, eta)
}

/// Give the particles a random smooth velocity field: a sum of Fourier modes with integer
/// wavevectors 1 <= |n| <= `kmax` (in units of 2 pi / L), amplitudes falling as 1/|n|, with the
/// mass-weighted mean removed and the rms speed set to `mach * cs`. Reproducible from `seed`.
pub fn random_velocity(
    p: &mut Particles,
    domain: &PeriodicBox,
    mach: f64,
    cs: f64,
    seed: u64,
    kmax: i32,
) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut modes = Vec::new();
    for nz in -kmax..=kmax {
        for ny in -kmax..=kmax {
            for nx in -kmax..=kmax {
                let k2 = nx * nx + ny * ny + nz * nz;
                if k2 == 0 || k2 > kmax * kmax {
                    continue;
                }
                let amp = 1.0 / f64::from(k2).sqrt();
                let mut c = [[0.0; 2]; 3];
                for comp in &mut c {
                    comp[0] = amp * rng.gen_range(-1.0..1.0);
                    comp[1] = amp * rng.gen_range(-1.0..1.0);
                }
                modes.push(([nx, ny, nz], c));
            }
        }
    }
    let tau = std::f64::consts::TAU;
    let n = p.len();
    let vel: Vec<[f64; 3]> = (0..n)
        .into_par_iter()
        .map(|a| {
            let pos = [p.x[a], p.y[a], p.z[a]];
            let mut v = [0.0; 3];
            for (kv, c) in &modes {
                let phase: f64 = (0..3)
                    .map(|d| tau * f64::from(kv[d]) * pos[d] / domain.size[d])
                    .sum();
                let (s, co) = phase.sin_cos();
                for d in 0..3 {
                    v[d] += c[d][0] * co - c[d][1] * s;
                }
            }
            v
        })
        .collect();
    let mass: f64 = p.m.iter().sum();
    let mut mean = [0.0; 3];
    for (a, v) in vel.iter().enumerate() {
        for d in 0..3 {
            mean[d] += p.m[a] * v[d] / mass;
        }
    }
    let mut v2 = 0.0;
    for (a, v) in vel.iter().enumerate() {
        for d in 0..3 {
            v2 += p.m[a] * (v[d] - mean[d]).powi(2) / mass;
        }
    }
    let scale = if v2 > 0.0 { mach * cs / v2.sqrt() } else { 0.0 };
    for (a, v) in vel.iter().enumerate() {
        p.vx[a] = (v[0] - mean[0]) * scale;
        p.vy[a] = (v[1] - mean[1]) * scale;
        p.vz[a] = (v[2] - mean[2]) * scale;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resolutions_below_four_are_rejected() {
        assert!(check_resolution(3).is_err());
        assert!(check_resolution(4).is_ok());
    }
}
