// Index loops over 3x3 tensors read best as the formulas they implement.
#![allow(clippy::needless_range_loop)]

//! Matrix-corrected ("exact linear") velocity and acceleration gradients (Price 2012 JCP;
//! Phantom's `calculate_rmatrix_from_sums`): with R^ij = -sum_b m_b x_ab^i d_j W_ab(h_a),
//! (d_j v^i)_a = -[sum_b m_b v_ab^i d_k W_ab(h_a)] (R^-1)^kj, exact for linear fields. The
//! Cullen & Dehnen switch needs D(div v)/Dt = tr(grad a) - (d_i v^j)(d_j v^i) from these; only a
//! run with that switch pays for this extra neighbour pass.

use crate::domain::PeriodicBox;
use crate::kernel::Kernel;
use crate::neighbours::{NeighbourSearch, CHUNK};
use crate::particles::Particles;
use rayon::prelude::*;

/// Gradients of one particle: grad_v[i][j] = d_j v^i, grad_a likewise.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Gradients {
    /// Velocity gradient d_j v^i (of the predicted velocity).
    pub grad_v: [[f64; 3]; 3],
    /// Acceleration gradient d_j a^i (of the last force evaluation's acceleration).
    pub grad_a: [[f64; 3]; 3],
}

impl Gradients {
    /// Velocity divergence tr(grad v).
    pub fn divv(&self) -> f64 {
        self.grad_v[0][0] + self.grad_v[1][1] + self.grad_v[2][2]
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

/// Gradients of every particle at its current h, from `p.vp*` and `p.a*`.
pub(crate) fn compute<K: Kernel>(
    p: &Particles,
    domain: &PeriodicBox,
    ns: &NeighbourSearch,
    out: &mut Vec<Gradients>,
) {
    out.resize(p.len(), Gradients::default());
    out.par_chunks_mut(CHUNK)
        .enumerate()
        .for_each(|(ci, chunk)| {
            for (i, o) in chunk.iter_mut().enumerate() {
                let a = ci * CHUNK + i;
                *o = particle::<K>(p, domain, ns.neighbours(a), a);
            }
        });
}

fn particle<K: Kernel>(p: &Particles, domain: &PeriodicBox, nb: &[u32], a: usize) -> Gradients {
    let hinv = 1.0 / p.h[a];
    let h4 = hinv * hinv * hinv * hinv;
    let xa = [p.x[a], p.y[a], p.z[a]];
    let va = [p.vpx[a], p.vpy[a], p.vpz[a]];
    let aa = [p.ax[a], p.ay[a], p.az[a]];
    let (mut r, mut dv, mut da) = ([[0.0; 3]; 3], [[0.0; 3]; 3], [[0.0; 3]; 3]);
    for &b in nb {
        let b = b as usize;
        let d = [
            domain.sep(0, xa[0], p.x[b]),
            domain.sep(1, xa[1], p.y[b]),
            domain.sep(2, xa[2], p.z[b]),
        ];
        let rr = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        // d_j W_ab(h_a) = d^j / r C w'(q) / h^4; zero beyond the support.
        let f = p.m[b] * K::NORM_3D * K::dw_dq(rr * hinv) * h4 / rr.max(f64::MIN_POSITIVE);
        let vab = [va[0] - p.vpx[b], va[1] - p.vpy[b], va[2] - p.vpz[b]];
        let aab = [aa[0] - p.ax[b], aa[1] - p.ay[b], aa[2] - p.az[b]];
        for i in 0..3 {
            for k in 0..3 {
                let g = f * d[k];
                r[i][k] -= d[i] * g;
                dv[i][k] += vab[i] * g;
                da[i][k] += aab[i] * g;
            }
        }
    }
    // Fall back to the standard estimator, -(1/(Omega rho)) sum m v_ab^i d_j W, where the
    // neighbour geometry is degenerate.
    let rinv = invert(r).unwrap_or_else(|| {
        let s = 1.0 / (p.omega[a] * p.rho[a]);
        [[s, 0.0, 0.0], [0.0, s, 0.0], [0.0, 0.0, s]]
    });
    let mut g = Gradients::default();
    for i in 0..3 {
        for j in 0..3 {
            let (mut sv, mut sa) = (0.0, 0.0);
            for k in 0..3 {
                sv += dv[i][k] * rinv[k][j];
                sa += da[i][k] * rinv[k][j];
            }
            g.grad_v[i][j] = -sv;
            g.grad_a[i][j] = -sa;
        }
    }
    g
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
