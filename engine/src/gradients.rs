// Index loops over 3x3 tensors read best as the formulas they implement.
#![allow(clippy::needless_range_loop)]

//! Matrix-corrected ("exact linear") velocity and acceleration gradients (Price 2012 JCP;
//! Phantom's `calculate_rmatrix_from_sums`): with R^ij = -sum_b m_b x_ab^i d_j W_ab(h_a),
//! (d_j v^i)_a = -[sum_b m_b v_ab^i d_k W_ab(h_a)] (R^-1)^kj, exact for linear fields. The
//! Cullen & Dehnen switch needs D(div v)/Dt = tr(grad a) - (d_i v^j)(d_j v^i) from these; only a
//! run with that switch pays for them, summed in the density solve's first iteration at the
//! predicted h (with each pair once where the grid has slabs, `density/pairwise.rs`), and its
//! div v and curl v then come from grad v.

use crate::domain::PeriodicBox;
use crate::kernel::Kernel;
use crate::pairs::lanes::{self, Lanes, LANES};
use crate::pairs::neighbours::{ChunkList, NeighbourSearch, CHUNK};
use crate::particles::Particles;
use rayon::prelude::*;
use zerocopy::{FromBytes, Immutable, IntoBytes, KnownLayout};

/// Gradients of one particle: `grad_v[i][j]` = d_j v^i, `grad_a` likewise.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Gradients {
    /// Velocity gradient d_j v^i (of the predicted velocity in a step's density solve; of the
    /// velocity in [`crate::Simulation::gradients`]).
    pub grad_v: [[f64; 3]; 3],
    /// Acceleration gradient d_j a^i (of the last force evaluation's acceleration).
    pub grad_a: [[f64; 3]; 3],
}

impl Gradients {
    /// Velocity divergence tr(grad v).
    pub fn divv(&self) -> f64 {
        self.grad_v[0][0] + self.grad_v[1][1] + self.grad_v[2][2]
    }

    /// Velocity curl (d_y v^z - d_z v^y, d_z v^x - d_x v^z, d_x v^y - d_y v^x).
    pub fn curl(&self) -> [f64; 3] {
        let g = &self.grad_v;
        [g[2][1] - g[1][2], g[0][2] - g[2][0], g[1][0] - g[0][1]]
    }

    /// D(div v)/Dt = tr(grad a) - (d_i v^j)(d_j v^i).
    pub fn ddivv_dt(&self) -> f64 {
        let tr_a = self.grad_a[0][0] + self.grad_a[1][1] + self.grad_a[2][2];
        let mut vv = 0.0;
        for i in 0..3 {
            for j in 0..3 {
                vv += self.grad_v[i][j] * self.grad_v[j][i];
            }
        }
        tr_a - vv
    }
}

/// Inverse of a 3x3 matrix, or None when it is numerically singular relative to its scale.
fn invert(m: [[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let c = |i: usize, j: usize| {
        let (i1, i2) = ((i + 1) % 3, (i + 2) % 3);
        let (j1, j2) = ((j + 1) % 3, (j + 2) % 3);
        m[i1][j1] * m[i2][j2] - m[i1][j2] * m[i2][j1]
    };
    let det = m[0][0] * c(0, 0) + m[0][1] * c(0, 1) + m[0][2] * c(0, 2);
    let scale: f64 = m.iter().flatten().map(|x| x.abs()).fold(0.0, f64::max);
    // NaN fails this comparison too, and falls back.
    let regular = det.abs() > 1e-10 * scale * scale * scale;
    if !regular {
        return None;
    }
    let mut inv = [[0.0; 3]; 3];
    for (i, row) in inv.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = c(j, i) / det;
        }
    }
    Some(inv)
}

/// Gradients of every particle at its current h, from its velocity `p.v*` and acceleration `p.a*`.
pub(crate) fn compute<K: Kernel>(
    p: &Particles,
    domain: &PeriodicBox,
    ns: &NeighbourSearch,
    out: &mut Vec<Gradients>,
) {
    out.resize(p.len(), Gradients::default());
    out.par_chunks_mut(CHUNK)
        .enumerate()
        .for_each_init(ChunkList::default, |list, (ci, chunk)| {
            let start = ci * CHUNK;
            ns.lists(start, start + chunk.len(), list);
            for (i, o) in chunk.iter_mut().enumerate() {
                let a = start + i;
                let fallback = 1.0 / (p.omega[a] * p.rho[a]);
                *o = particle::<K>(p, domain, list.of(i), a, p.h[a], fallback);
            }
        });
}

/// [`GradientSums`] kept per lane, for blocks of neighbours (the density solve's, and those of
/// the analysis gradients, [`compute`]): each lane sums its own pairs (packed arithmetic, no
/// dependency between lanes), and [`sum`](Self::sum) combines the lanes in the fixed tree of
/// [`lanes::sum`], so the bits depend on neither the machine nor the thread count. (Taking the
/// 24 sums three per pass over the blocks, to keep the accumulators in registers, measured
/// slower.)
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct GradientLanes {
    r: [Lanes; 6],
    dv: [[Lanes; 3]; 3],
    da: [[Lanes; 3]; 3],
}

impl GradientLanes {
    /// Add one block of pairs: weights `f`, separations `d`, velocity and acceleration
    /// differences `vab`, `aab` (lanes of zero weight add nothing).
    #[inline(always)]
    pub(crate) fn add(&mut self, f: &Lanes, d: [&Lanes; 3], vab: [&Lanes; 3], aab: [&Lanes; 3]) {
        for l in 0..LANES {
            let g = [f[l] * d[0][l], f[l] * d[1][l], f[l] * d[2][l]];
            self.r[0][l] -= d[0][l] * g[0];
            self.r[1][l] -= d[0][l] * g[1];
            self.r[2][l] -= d[0][l] * g[2];
            self.r[3][l] -= d[1][l] * g[1];
            self.r[4][l] -= d[1][l] * g[2];
            self.r[5][l] -= d[2][l] * g[2];
            for i in 0..3 {
                for k in 0..3 {
                    self.dv[i][k][l] += vab[i][l] * g[k];
                    self.da[i][k][l] += aab[i][l] * g[k];
                }
            }
        }
    }

    /// The lanes combined.
    pub(crate) fn sum(&self) -> GradientSums {
        let mut s = GradientSums::default();
        for (t, v) in s.r.iter_mut().zip(&self.r) {
            *t = lanes::sum(v);
        }
        for i in 0..3 {
            for k in 0..3 {
                s.dv[i][k] = lanes::sum(&self.dv[i][k]);
                s.da[i][k] = lanes::sum(&self.da[i][k]);
            }
        }
        s
    }
}

/// The neighbour sums of the matrix-corrected gradients, each pair weighted by
/// f = m_b w'(q) / r (the kernel's C / h^4 left out: it cancels in (sum v_ab d W) R^-1). Only
/// f64s, so a view of the loops' shared output buffer ([`crate::pairs::outputs`]) may hold them.
#[derive(Clone, Copy, Debug, Default, FromBytes, IntoBytes, Immutable, KnownLayout)]
#[repr(C)]
pub(crate) struct GradientSums {
    /// R's upper triangle (xx, xy, xz, yy, yz, zz): R is symmetric.
    r: [f64; 6],
    dv: [[f64; 3]; 3],
    da: [[f64; 3]; 3],
}

impl GradientSums {
    /// Add one pair's terms, as [`GradientLanes::add`] adds them on a lane: weight `f`,
    /// separation `d`, velocity and acceleration differences `vab`, `aab`. The other side of a
    /// pair adds the same terms with its own weight: d, v_ab and a_ab all change sign, and
    /// their products do not (negation is exact, so the bits do not either).
    #[inline(always)]
    pub(crate) fn add_pair(&mut self, f: f64, d: [f64; 3], vab: [f64; 3], aab: [f64; 3]) {
        let g = [f * d[0], f * d[1], f * d[2]];
        // The 24 terms as one product of two 24-vectors, added to the sums laid out flat
        // (R's triangle, grad v's rows, grad a's rows), so that the compiler packs the adds:
        // one scattered particle's sums take a few wide stores instead of 24. R's terms are
        // subtracted as -d^i g^j added, the same bits.
        let (l, r) = (
            [
                -d[0], -d[0], -d[0], -d[1], -d[1], -d[2], vab[0], vab[0], vab[0], vab[1], vab[1],
                vab[1], vab[2], vab[2], vab[2], aab[0], aab[0], aab[0], aab[1], aab[1], aab[1],
                aab[2], aab[2], aab[2],
            ],
            [
                g[0], g[1], g[2], g[1], g[2], g[2], g[0], g[1], g[2], g[0], g[1], g[2], g[0], g[1],
                g[2], g[0], g[1], g[2], g[0], g[1], g[2], g[0], g[1], g[2],
            ],
        );
        let flat: &mut [f64; 24] = zerocopy::transmute_mut!(self);
        for k in 0..24 {
            flat[k] += l[k] * r[k];
        }
    }

    /// Add `other`'s sums, term by term.
    #[inline(always)]
    pub(crate) fn add(&mut self, other: &GradientSums) {
        for (s, o) in self.r.iter_mut().zip(&other.r) {
            *s += o;
        }
        for i in 0..3 {
            for k in 0..3 {
                self.dv[i][k] += other.dv[i][k];
                self.da[i][k] += other.da[i][k];
            }
        }
    }

    /// The gradients; `fallback` = C / (h^4 Omega rho) scales the standard estimator used where
    /// the neighbour geometry is degenerate.
    pub(crate) fn finish(&self, fallback: f64) -> Gradients {
        let rs = &self.r;
        let r = [
            [rs[0], rs[1], rs[2]],
            [rs[1], rs[3], rs[4]],
            [rs[2], rs[4], rs[5]],
        ];
        let s = fallback;
        let rinv = invert(r).unwrap_or([[s, 0.0, 0.0], [0.0, s, 0.0], [0.0, 0.0, s]]);
        let mut g = Gradients::default();
        for i in 0..3 {
            for j in 0..3 {
                let (mut sv, mut sa) = (0.0, 0.0);
                for k in 0..3 {
                    sv += self.dv[i][k] * rinv[k][j];
                    sa += self.da[i][k] * rinv[k][j];
                }
                g.grad_v[i][j] = -sv;
                g.grad_a[i][j] = -sa;
            }
        }
        g
    }
}

/// Gradients of particle `a` at smoothing length `h`; `fallback` = 1 / (Omega rho) scales the
/// standard estimator used where the neighbour geometry is degenerate.
fn particle<K: Kernel>(
    p: &Particles,
    domain: &PeriodicBox,
    nb: &[u32],
    a: usize,
    h: f64,
    fallback: f64,
) -> Gradients {
    let hinv = 1.0 / h;
    let xa = [p.x[a], p.y[a], p.z[a]];
    let va = [p.vx[a], p.vy[a], p.vz[a]];
    let aa = [p.ax[a], p.ay[a], p.az[a]];
    // Eight pairs a block on the lanes of the density solve's own sums (`GradientLanes`);
    // the last block's spare lanes have zero weight and add nothing.
    let mut sums = GradientLanes::default();
    for block in nb.chunks(LANES) {
        let mut f = [0.0; LANES];
        let (mut d, mut vab, mut aab) = ([[0.0; LANES]; 3], [[0.0; LANES]; 3], [[0.0; LANES]; 3]);
        for (l, &b) in block.iter().enumerate() {
            let b = b as usize;
            let xb = [p.x[b], p.y[b], p.z[b]];
            let vb = [p.vx[b], p.vy[b], p.vz[b]];
            let ab = [p.ax[b], p.ay[b], p.az[b]];
            for k in 0..3 {
                d[k][l] = domain.sep(k, xa[k], xb[k]);
                vab[k][l] = va[k] - vb[k];
                aab[k][l] = aa[k] - ab[k];
            }
            let rr = (d[0][l] * d[0][l] + d[1][l] * d[1][l] + d[2][l] * d[2][l]).sqrt();
            // d_j W_ab(h_a) = d^j / r C w'(q) / h^4; zero beyond the support.
            f[l] = p.m[b] * K::dw_dq(rr * hinv) / rr.max(f64::MIN_POSITIVE);
        }
        sums.add(&f, d.each_ref(), vab.each_ref(), aab.each_ref());
    }
    let sums = sums.sum();
    sums.finish(fallback * K::NORM_3D * hinv * hinv * hinv * hinv)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_of_a_symmetric_matrix() {
        let m = [[2.0, 0.5, 0.1], [0.5, 3.0, 0.2], [0.1, 0.2, 1.5]];
        let inv = invert(m).unwrap();
        for i in 0..3 {
            for j in 0..3 {
                let e: f64 = (0..3).map(|k| m[i][k] * inv[k][j]).sum();
                assert!((e - if i == j { 1.0 } else { 0.0 }).abs() < 1e-14);
            }
        }
        assert!(invert([[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 0.0, 1.0]]).is_none());
    }
}
