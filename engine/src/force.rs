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
    /// Density (for the explicit viscosity's dynamic coefficients).
    pub rho: f64,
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
    /// Explicit kinematic shear and bulk viscosity (both 0 = the term is skipped).
    pub nu: f64,
    /// Explicit kinematic bulk viscosity.
    pub bulk: f64,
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
    let physical = av.nu > 0.0 || av.bulk > 0.0;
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
        let (vx, vy, vz) = (vxa - p.vpx[b], vya - p.vpy[b], vza - p.vpz[b]);
        let projv = vx * ex + vy * ey + vz * ez;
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
        if physical {
            // Explicit Navier-Stokes viscosity by direct second derivatives (Espanol & Revenga
            // 2003; physics.md 5 option B): with F = -(1/r) dW/dr >= 0 averaged over both h,
            // a_a -= sum m_b F/(rho_a rho_b) [(2 eta - zeta~) v_ab + 5 zeta~ (v_ab.r) r],
            // eta = rho nu, zeta~ = zeta_dyn + eta/3 the grad-div coefficient. Antisymmetric in
            // the pair, so momentum stays conserved; the kinetic energy it removes is split
            // evenly into du/dt.
            let rho_bar = 0.5 * (fa_in.rho + fb_in.rho);
            let (eta, zeta) = (rho_bar * av.nu, rho_bar * av.bulk);
            let zt = zeta + eta / 3.0;
            let fbar = -0.5 * rinv * (ga * fa_in.qfac / fb_in.rho + gb * fb_in.qfac / fa_in.rho);
            let c1 = 2.0 * eta - zt;
            let c2 = 5.0 * zt * projv;
            let (gx, gy, gz) = (c1 * vx + c2 * ex, c1 * vy + c2 * ey, c1 * vz + c2 * ez);
            let w = mb * fbar;
            fx -= w * gx;
            fy -= w * gy;
            fz -= w * gz;
            if av.energy {
                dudt += 0.5 * w * (gx * vx + gy * vy + gz * vz);
            }
        }
    }
    ForceOut {
        a: [fx, fy, fz],
        dudt,
        vsig: vsig_max,
    }
}
