//! The grad-h momentum equation with artificial viscosity in the signal-velocity form
//! (Monaghan 1997; Price 2012 JCP; Phantom's `force.F90`):
//!
//! dv_a/dt = - sum_b m_b [ (P_a + q^a_ab)/(Omega_a rho_a^2) grad_a W_ab(h_a)
//!                       + (P_b + q^b_ab)/(Omega_b rho_b^2) grad_a W_ab(h_b) ],
//! q^a_ab = -1/2 rho_a v_sig,a (v_ab . r_ab) for approaching pairs, v_sig,a = alpha_a cs_a - beta v_ab.r_ab.
//!
//! Each pair's contribution is computed identically from both sides with `sep(a, b) == -sep(b, a)`
//! exactly, so the forces are antisymmetric to the last bit and total momentum is conserved to
//! round-off in the summation only.

use crate::domain::PeriodicBox;
use crate::kernel::Kernel;
use crate::neighbours::{NeighbourSearch, CHUNK};
use crate::particles::Particles;
use rayon::prelude::*;

/// Per-particle inputs of the force loop, precomputed once per step.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct ForceIn {
    /// P / (Omega rho^2).
    pub pfac: f64,
    /// 1 / (Omega rho), multiplies -1/2 v_sig v.r to give q / (Omega rho^2).
    pub qfac: f64,
    /// Sound speed.
    pub cs: f64,
    /// Alpha as the force uses it (times the Balsara factor where that is on).
    pub alpha: f64,
}

/// Per-particle outputs of the force loop.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct ForceOut {
    pub a: [f64; 3],
    pub dudt: f64,
    /// Largest signal speed over neighbours, for the Courant condition.
    pub vsig: f64,
}

/// Viscosity parameters of the loop.
#[derive(Clone, Copy, Debug)]
pub(crate) struct AvParams {
    pub beta: f64,
    pub beta_scales_with_alpha: bool,
    /// Whether du/dt is wanted (adiabatic EOS).
    pub energy: bool,
}

/// C w'(q) / h^4, zero outside the support.
#[inline(always)]
fn grad<K: Kernel>(r: f64, hinv: f64) -> f64 {
    let h2 = hinv * hinv;
    K::NORM_3D * K::dw_dq(r * hinv) * h2 * h2
}

/// Evaluate accelerations for every particle into `out`.
pub(crate) fn evaluate<K: Kernel>(
    p: &Particles,
    domain: &PeriodicBox,
    ns: &NeighbourSearch,
    fin: &[ForceIn],
    av: AvParams,
    out: &mut Vec<ForceOut>,
) {
    out.resize(p.len(), ForceOut::default());
    out.par_chunks_mut(CHUNK)
        .enumerate()
        .for_each(|(ci, chunk)| {
            for (i, o) in chunk.iter_mut().enumerate() {
                let a = ci * CHUNK + i;
                *o = particle::<K>(p, domain, ns.neighbours(a), fin, av, a);
            }
        });
}

#[inline(always)]
fn particle<K: Kernel>(
    p: &Particles,
    domain: &PeriodicBox,
    nb: &[u32],
    fin: &[ForceIn],
    av: AvParams,
    a: usize,
) -> ForceOut {
    let (xa, ya, za) = (p.x[a], p.y[a], p.z[a]);
    let (vxa, vya, vza) = (p.vpx[a], p.vpy[a], p.vpz[a]);
    let hinva = 1.0 / p.h[a];
    let fa_in = fin[a];
    let alpha_a = fa_in.alpha;
    let (mut fx, mut fy, mut fz, mut dudt) = (0.0, 0.0, 0.0, 0.0);
    let mut vsig_max = fa_in.cs;
    // Branch-free over the list: pairs outside both supports have zero kernel gradients, and
    // receding pairs get no viscosity through min(v_ab . r_ab, 0).
    let beta_dt = av.beta.max(2.0);
    for &b in nb {
        let b = b as usize;
        let dx = domain.sep(0, xa, p.x[b]);
        let dy = domain.sep(1, ya, p.y[b]);
        let dz = domain.sep(2, za, p.z[b]);
        let r2 = dx * dx + dy * dy + dz * dz;
        let r = r2.sqrt();
        let rinv = 1.0 / r.max(f64::MIN_POSITIVE);
        let (ex, ey, ez) = (dx * rinv, dy * rinv, dz * rinv);
        let ga = grad::<K>(r, hinva);
        let gb = grad::<K>(r, 1.0 / p.h[b]);
        let projv = (vxa - p.vpx[b]) * ex + (vya - p.vpy[b]) * ey + (vza - p.vpz[b]) * ez;
        let approach = projv.min(0.0);
        let fb_in = fin[b];
        let alpha_b = fb_in.alpha;
        let (vsiga, vsigb) = if av.beta_scales_with_alpha {
            (
                alpha_a * (fa_in.cs - av.beta * approach),
                alpha_b * (fb_in.cs - av.beta * approach),
            )
        } else {
            (
                alpha_a * fa_in.cs - av.beta * approach,
                alpha_b * fb_in.cs - av.beta * approach,
            )
        };
        let termi = fa_in.pfac - 0.5 * vsiga * approach * fa_in.qfac;
        let termj = fb_in.pfac - 0.5 * vsigb * approach * fb_in.qfac;
        // The timestep's signal speed keeps beta >= 2 whatever the viscosity form, so the Courant
        // limit never relaxes as alpha decays; only pairs inside a support count.
        let inside = ga != 0.0 || gb != 0.0;
        let vs = if inside {
            fa_in.cs - beta_dt * approach
        } else {
            0.0
        };
        vsig_max = vsig_max.max(vs);
        let mb = p.m[b];
        let g = mb * (termi * ga + termj * gb);
        fx -= g * ex;
        fy -= g * ey;
        fz -= g * ez;
        if av.energy {
            dudt += mb * termi * ga * projv;
        }
    }
    ForceOut {
        a: [fx, fy, fz],
        dudt,
        vsig: vsig_max,
    }
}
