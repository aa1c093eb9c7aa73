//! SPH-to-grid kernel interpolation onto a periodic N^3 grid (docs/physics.md 8.1):
//!
//!   A_g = sum_b (m_b/rho_b) A_b W(|x_g - x_b|, max(h_b, dx/2)),   rho_g = sum_b m_b W(...)
//!
//! The flooring of h at half a cell keeps particles smaller than a cell from falling between grid
//! points (as splash's `interpolate3D` does). The work is split by grid plane: each z-plane is
//! summed serially over the particles that can reach it, in a fixed order, so the grid has the same
//! bits whatever the thread count, with no atomics and no per-thread grids to merge.

use super::{check_finite, check_positive, AnalysisError, Result};
use crate::kernel::{Kernel, KernelKind};
use crate::particles::Particles;
use rayon::prelude::*;

/// A cubic periodic grid of `n`^3 cells over [0, side)^3; cell (i, j, k) is centred at
/// ((i + 1/2) dx, (j + 1/2) dx, (k + 1/2) dx) and stored at index (k n + j) n + i (x fastest).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridSpec {
    /// Cells per side.
    pub n: usize,
    /// Box side L.
    pub side: f64,
}

impl GridSpec {
    /// A grid of `n` cells per side over a box of side `side`.
    pub fn new(n: usize, side: f64) -> Result<Self> {
        if n == 0 || n > 4096 {
            return Err(AnalysisError::Parameter(format!(
                "grid size {n} is out of range 1..=4096"
            )));
        }
        if !(side.is_finite() && side > 0.0) {
            return Err(AnalysisError::Parameter(format!(
                "box side {side} must be finite and positive"
            )));
        }
        Ok(Self { n, side })
    }

    /// Cell width dx = L / n.
    pub fn cell(&self) -> f64 {
        self.side / self.n as f64
    }

    /// Number of cells, n^3.
    pub fn len(&self) -> usize {
        self.n * self.n * self.n
    }

    /// Whether the grid has no cells (never true for a grid made by [`GridSpec::new`]).
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Storage index of cell (i, j, k).
    #[inline]
    pub fn index(&self, i: usize, j: usize, k: usize) -> usize {
        (k * self.n + j) * self.n + i
    }

    /// Coordinate of the centre of cell `i` along any axis.
    #[inline]
    pub fn centre(&self, i: usize) -> f64 {
        (i as f64 + 0.5) * self.cell()
    }

    /// Fundamental wavenumber dk = 2 pi / L, the width of a spectral shell.
    pub fn dk(&self) -> f64 {
        2.0 * std::f64::consts::PI / self.side
    }
}

/// Particle data the interpolation needs, as borrowed slices of equal length.
#[derive(Clone, Copy, Debug)]
pub struct SphParticles<'a> {
    /// Positions (any real values: they are wrapped into the box).
    pub x: &'a [f64],
    /// Positions.
    pub y: &'a [f64],
    /// Positions.
    pub z: &'a [f64],
    /// Masses.
    pub m: &'a [f64],
    /// Smoothing lengths (Price/Phantom convention: support radius = kernel radius x h).
    pub h: &'a [f64],
    /// SPH densities, for the volume weights m/rho.
    pub rho: &'a [f64],
}

impl<'a> SphParticles<'a> {
    /// Borrow the engine's particle state.
    pub fn from_particles(p: &'a Particles) -> Self {
        Self {
            x: &p.x,
            y: &p.y,
            z: &p.z,
            m: &p.m,
            h: &p.h,
            rho: &p.rho,
        }
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// Whether there are no particles.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    fn validate(&self) -> Result<()> {
        let n = self.len();
        check_finite("x", self.x, n)?;
        check_finite("y", self.y, n)?;
        check_finite("z", self.z, n)?;
        check_positive("m", self.m, n)?;
        check_positive("h", self.h, n)?;
        check_positive("rho", self.rho, n)
    }
}

/// Interpolated grids: the requested fields, the density and the normalisation sum.
#[derive(Clone, Debug, PartialEq)]
pub struct GridFields {
    /// The grid they live on.
    pub grid: GridSpec,
    /// One grid per requested field, non-normalised: sum_b (m_b/rho_b) A_b W.
    pub fields: Vec<Vec<f64>>,
    /// rho_g = sum_b m_b W.
    pub density: Vec<f64>,
    /// Normalisation sum_b (m_b/rho_b) W (about 1 where particles sample space well).
    pub norm: Vec<f64>,
}

impl GridFields {
    /// Field `f` divided by the normalisation (Shepard interpolation); zero where no particle
    /// reaches a cell.
    pub fn normalised(&self, f: usize) -> Vec<f64> {
        self.fields[f]
            .iter()
            .zip(&self.norm)
            .map(|(&a, &s)| if s > 0.0 { a / s } else { 0.0 })
            .collect()
    }

    /// Mass on the grid, sum_g rho_g dx^3 (deterministic sum).
    pub fn total_mass(&self) -> f64 {
        let dv = self.grid.cell().powi(3);
        let [s] = crate::reduce::sum(self.density.len(), |i| [self.density[i]]);
        s * dv
    }
}

/// Interpolate `fields` (each one value per particle) onto `grid` with the kernel `kernel`.
pub fn interpolate(
    kernel: KernelKind,
    p: &SphParticles<'_>,
    fields: &[&[f64]],
    grid: GridSpec,
) -> Result<GridFields> {
    crate::with_kernel!(kernel, K => interpolate_with::<K>(p, fields, grid))
}

/// [`interpolate`] for a kernel type chosen at compile time.
pub fn interpolate_with<K: Kernel>(
    p: &SphParticles<'_>,
    fields: &[&[f64]],
    grid: GridSpec,
) -> Result<GridFields> {
    p.validate()?;
    for f in fields {
        check_finite("field", f, p.len())?;
    }
    let n = grid.n;
    let nn = n * n;
    let dx = grid.cell();
    let side = grid.side;
    let nf = fields.len();
    let wrap = |c: f64| {
        let w = c.rem_euclid(side);
        if w >= side {
            0.0
        } else {
            w
        }
    };
    let (x, y, z): (Vec<f64>, Vec<f64>, Vec<f64>) = (
        p.x.iter().map(|&c| wrap(c)).collect(),
        p.y.iter().map(|&c| wrap(c)).collect(),
        p.z.iter().map(|&c| wrap(c)).collect(),
    );
    let h: Vec<f64> = p.h.iter().map(|&h| h.max(0.5 * dx)).collect();
    let hmax = h.iter().copied().fold(0.0, f64::max);

    // Counting sort of the particles by z-cell, so a plane visits only nearby z-bins.
    let zbin: Vec<usize> = z.iter().map(|&c| ((c / dx) as usize).min(n - 1)).collect();
    let mut start = vec![0usize; n + 1];
    for &b in &zbin {
        start[b + 1] += 1;
    }
    for b in 0..n {
        start[b + 1] += start[b];
    }
    let mut fill = start.clone();
    let mut order = vec![0u32; zbin.len()];
    for (a, &b) in zbin.iter().enumerate() {
        order[fill[b]] = a as u32;
        fill[b] += 1;
    }
    let reach = (K::RADIUS * hmax / dx).ceil() as usize + 1;
    let all_bins = 2 * reach + 1 >= n;

    let mut out = GridFields {
        grid,
        fields: vec![vec![0.0; n * nn]; nf],
        density: vec![0.0; n * nn],
        norm: vec![0.0; n * nn],
    };
    // Each task owns plane k of every output grid: [density, norm, field 0, ...].
    let mut planes: Vec<Vec<&mut [f64]>> = (0..n).map(|_| Vec::with_capacity(nf + 2)).collect();
    let grids = [&mut out.density, &mut out.norm]
        .into_iter()
        .chain(out.fields.iter_mut());
    for g in grids {
        for (k, plane) in g.chunks_mut(nn).enumerate() {
            planes[k].push(plane);
        }
    }
    planes
        .into_par_iter()
        .enumerate()
        .for_each(|(k, mut parts)| {
            let mut scratch = Scratch {
                w: vec![0.0; n],
                vals: vec![0.0; nf],
            };
            let zg = grid.centre(k);
            let bins: Vec<usize> = if all_bins {
                (0..n).collect()
            } else {
                (0..=2 * reach).map(|o| (k + n + o - reach) % n).collect()
            };
            for b in bins {
                for &a in &order[start[b]..start[b + 1]] {
                    let a = a as usize;
                    let r = K::RADIUS * h[a];
                    let dz0 = min_image(zg - z[a], side);
                    // Supports wider than half the box reach a plane through several images.
                    let images = (r / side).ceil() as i64;
                    for s in -images..=images {
                        let dz = dz0 + s as f64 * side;
                        if dz.abs() < r {
                            for (v, f) in scratch.vals.iter_mut().zip(fields) {
                                *v = f[a];
                            }
                            let at = Deposit {
                                x: x[a],
                                y: y[a],
                                dz,
                                h: h[a],
                                m: p.m[a],
                                vol: p.m[a] / p.rho[a],
                            };
                            deposit_plane::<K>(&mut parts, &mut scratch, &at, n, dx);
                        }
                    }
                }
            }
        });
    Ok(out)
}

/// One particle image as seen from a grid plane at vertical offset `dz`.
struct Deposit {
    x: f64,
    y: f64,
    dz: f64,
    h: f64,
    m: f64,
    vol: f64,
}

/// Per-task work space of [`deposit_plane`].
struct Scratch {
    /// Kernel weights along one row segment.
    w: Vec<f64>,
    /// The particle's field values.
    vals: Vec<f64>,
}

/// Add one particle image to a plane whose `parts` are [density, norm, field 0, ...], each
/// n x n. Each row's cells are cut to the chord of the support circle and split where they wrap,
/// so the inner loops run over contiguous slices (and vectorise).
#[inline]
fn deposit_plane<K: Kernel>(
    parts: &mut [&mut [f64]],
    scratch: &mut Scratch,
    d: &Deposit,
    n: usize,
    dx: f64,
) {
    let r = K::RADIUS * d.h;
    let inv_h = 1.0 / d.h;
    let wnorm = K::NORM_3D * inv_h * inv_h * inv_h;
    let rxy2 = r * r - d.dz * d.dz;
    let lo = |c: f64, w: f64| ((c - w) / dx - 0.5).ceil() as i64;
    let hi = |c: f64, w: f64| ((c + w) / dx - 0.5).floor() as i64;
    let ni = n as i64;
    let rxy = rxy2.sqrt();
    for j in lo(d.y, rxy)..=hi(d.y, rxy) {
        let dy = (j as f64 + 0.5) * dx - d.y;
        let chord2 = rxy2 - dy * dy;
        if chord2 <= 0.0 {
            continue;
        }
        let chord = chord2.sqrt();
        let dyz2 = dy * dy + d.dz * d.dz;
        let row = j.rem_euclid(ni) as usize * n;
        let (mut i, i1) = (lo(d.x, chord), hi(d.x, chord));
        while i <= i1 {
            let ii = i.rem_euclid(ni) as usize;
            let len = ((i1 - i + 1) as usize).min(n - ii);
            let x0 = (i as f64 + 0.5) * dx - d.x;
            let w = &mut scratch.w[..len];
            for (t, w) in w.iter_mut().enumerate() {
                let ddx = x0 + t as f64 * dx;
                // q < RADIUS up to round-off at the chord's ends, where w vanishes anyway.
                let q = (ddx * ddx + dyz2).sqrt() * inv_h;
                *w = wnorm * K::w(q);
            }
            let cells = row + ii..row + ii + len;
            let (dens, rest) = parts.split_at_mut(1);
            for (g, &w) in dens[0][cells.clone()].iter_mut().zip(w.iter()) {
                *g += d.m * w;
            }
            for (part, &v) in rest
                .iter_mut()
                .zip(std::iter::once(&1.0).chain(&scratch.vals))
            {
                let c = d.vol * v;
                for (g, &w) in part[cells.clone()].iter_mut().zip(w.iter()) {
                    *g += c * w;
                }
            }
            i += len as i64;
        }
    }
}

#[inline]
fn min_image(d: f64, side: f64) -> f64 {
    d - side * (d / side).round()
}

/// SPH density at each particle from its own h, rho_a = sum_b m_b W(r_ab, h_a) (self included),
/// for data that carries h but no density. Uses a periodic cell list; deterministic.
pub fn particle_density(
    kernel: KernelKind,
    x: &[f64],
    y: &[f64],
    z: &[f64],
    m: &[f64],
    h: &[f64],
    side: f64,
) -> Result<Vec<f64>> {
    let n = x.len();
    check_finite("x", x, n)?;
    check_finite("y", y, n)?;
    check_finite("z", z, n)?;
    check_positive("m", m, n)?;
    check_positive("h", h, n)?;
    if !(side.is_finite() && side > 0.0) {
        return Err(AnalysisError::Parameter(format!(
            "box side {side} must be finite and positive"
        )));
    }
    Ok(crate::with_kernel!(kernel, K => density_with::<K>([x, y, z], m, h, side)))
}

fn density_with<K: Kernel>(pos: [&[f64]; 3], m: &[f64], h: &[f64], side: f64) -> Vec<f64> {
    let n = m.len();
    let hmax = h.iter().copied().fold(0.0, f64::max);
    let r_max = K::RADIUS * hmax;
    // Cells at least one support wide; with fewer than 3 per side, use one cell and all images.
    let mut nc = ((side / r_max).floor() as usize).clamp(1, 128);
    if nc < 3 {
        nc = 1;
    }
    let wrapped: Vec<[f64; 3]> = (0..n).map(|a| pos.map(|c| c[a].rem_euclid(side))).collect();
    let cell_of = |p: &[f64; 3]| p.map(|c| ((c / side * nc as f64) as usize).min(nc - 1));
    let mut heads = vec![Vec::<u32>::new(); nc * nc * nc];
    for (a, p) in wrapped.iter().enumerate() {
        let c = cell_of(p);
        heads[(c[2] * nc + c[1]) * nc + c[0]].push(a as u32);
    }
    let offsets: Vec<i64> = if nc == 1 { vec![0] } else { vec![-1, 0, 1] };
    (0..n)
        .into_par_iter()
        .map(|a| {
            let pa = wrapped[a];
            let ca = cell_of(&pa);
            let ra = K::RADIUS * h[a];
            let inv_h = 1.0 / h[a];
            let images = if nc == 1 {
                (ra / side).ceil() as i64
            } else {
                0
            };
            let mut rho = 0.0;
            for &oz in &offsets {
                for &oy in &offsets {
                    for &ox in &offsets {
                        let wrap =
                            |d: usize, o: i64| (ca[d] as i64 + o).rem_euclid(nc as i64) as usize;
                        let cell = (wrap(2, oz) * nc + wrap(1, oy)) * nc + wrap(0, ox);
                        for &b in &heads[cell] {
                            let pb = wrapped[b as usize];
                            let d0 = [0, 1, 2].map(|d| min_image(pa[d] - pb[d], side));
                            for sz in -images..=images {
                                for sy in -images..=images {
                                    for sx in -images..=images {
                                        let dx = d0[0] + sx as f64 * side;
                                        let dy = d0[1] + sy as f64 * side;
                                        let dz = d0[2] + sz as f64 * side;
                                        let q = (dx * dx + dy * dy + dz * dz).sqrt() * inv_h;
                                        if q < K::RADIUS {
                                            rho += m[b as usize] * K::w(q);
                                        }
                                    }
                                }
                            }
                        }
                    }
                }
            }
            rho * K::NORM_3D * inv_h * inv_h * inv_h
        })
        .collect()
}
