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
use crate::pairs::lanes::{self, Lanes, LANES};
use crate::pairs::neighbours::{NeighbourSearch, CHUNK};
use crate::pairs::record::{gather_groups, Record};
use crate::pairs::simd::{self, Isa};
use rayon::prelude::*;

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
    /// Beta of the viscosity (the timestep's signal speed uses at least 2).
    pub beta: f64,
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

/// One block of neighbours of a particle: their inputs transposed to structure-of-arrays, so the
/// pair arithmetic runs on packed lanes.
#[derive(Clone, Copy, Default)]
struct Block {
    x: Lanes,
    y: Lanes,
    z: Lanes,
    vx: Lanes,
    vy: Lanes,
    vz: Lanes,
    hinv: Lanes,
    m: Lanes,
    pfac: Lanes,
    qfac: Lanes,
    acs: Lanes,
    beta: Lanes,
    rho: Lanes,
}

impl Block {
    /// Copy the inputs of neighbours `idx` (plain loads and stores; all arithmetic, the minimum
    /// image included, is left to the packed pair loop). The density only for `PHYSICAL`.
    #[inline(always)]
    fn gather<I: Isa, const PHYSICAL: bool>(
        &mut self,
        isa: I,
        recs: &[Record],
        idx: &[u32; LANES],
    ) {
        gather_groups::<I, 3>(
            isa,
            recs,
            idx,
            [
                [&mut self.x, &mut self.y, &mut self.z, &mut self.vx],
                [&mut self.vy, &mut self.vz, &mut self.hinv, &mut self.m],
                [
                    &mut self.pfac,
                    &mut self.qfac,
                    &mut self.acs,
                    &mut self.beta,
                ],
            ],
        );
        if PHYSICAL {
            for (l, &b) in idx.iter().enumerate() {
                self.rho[l] = recs[b as usize].rho;
            }
        }
    }
}

/// Per-lane partial sums of one particle.
#[derive(Clone, Copy, Default)]
struct Acc {
    fx: Lanes,
    fy: Lanes,
    fz: Lanes,
    dudt: Lanes,
    vsig: Lanes,
}

/// Evaluate accelerations for every particle into `out`.
pub(crate) fn evaluate<K: Kernel>(
    domain: &PeriodicBox,
    ns: &NeighbourSearch,
    recs: &[Record],
    av: AvParams,
    out: &mut Vec<ForceOut>,
) {
    match (av.nu > 0.0 || av.bulk > 0.0, av.energy) {
        (true, true) => evaluate_with::<K, true, true>(domain, ns, recs, av, out),
        (true, false) => evaluate_with::<K, true, false>(domain, ns, recs, av, out),
        (false, true) => evaluate_with::<K, false, true>(domain, ns, recs, av, out),
        (false, false) => evaluate_with::<K, false, false>(domain, ns, recs, av, out),
    }
}

/// `PHYSICAL`: add the explicit Navier-Stokes viscosity; `ENERGY`: sum du/dt (adiabatic EOS).
fn evaluate_with<K: Kernel, const PHYSICAL: bool, const ENERGY: bool>(
    domain: &PeriodicBox,
    ns: &NeighbourSearch,
    recs: &[Record],
    av: AvParams,
    out: &mut Vec<ForceOut>,
) {
    out.resize(recs.len(), ForceOut::default());
    out.par_chunks_mut(CHUNK)
        .enumerate()
        .for_each(|(ci, chunk)| {
            chunk_of::<K, PHYSICAL, ENERGY>(domain, ns, recs, av, ci * CHUNK, chunk);
        });
}

simd::dispatch! {
    /// The particles `start..start + out.len()`, on the best path the CPU has.
    fn chunk_of<K: Kernel; const PHYSICAL: bool, const ENERGY: bool>(
        domain: &PeriodicBox,
        ns: &NeighbourSearch,
        recs: &[Record],
        av: AvParams,
        start: usize,
        out: &mut [ForceOut],
    ) => chunk
}

#[inline(always)]
fn chunk<K: Kernel, I: Isa, const PHYSICAL: bool, const ENERGY: bool>(
    isa: I,
    domain: &PeriodicBox,
    ns: &NeighbourSearch,
    recs: &[Record],
    av: AvParams,
    start: usize,
    out: &mut [ForceOut],
) {
    for (i, o) in out.iter_mut().enumerate() {
        let a = start + i;
        *o = particle::<K, I, PHYSICAL, ENERGY>(isa, domain, ns.neighbours(a), recs, av, a);
    }
}

#[inline(always)]
fn particle<K: Kernel, I: Isa, const PHYSICAL: bool, const ENERGY: bool>(
    isa: I,
    domain: &PeriodicBox,
    nb: &[u32],
    recs: &[Record],
    av: AvParams,
    a: usize,
) -> ForceOut {
    let fa = recs[a];
    let mut acc = Acc {
        vsig: [fa.cs; LANES],
        ..Acc::default()
    };
    let mut blk = Block::default();
    let (full, rest) = nb.as_chunks::<LANES>();
    for idx in full {
        blk.gather::<I, PHYSICAL>(isa, recs, idx);
        block::<K, PHYSICAL, ENERGY>(domain, &fa, &blk, av, &mut acc);
    }
    if !rest.is_empty() {
        // The last block is padded with the particle itself at zero mass: r = 0, where every
        // kernel gradient vanishes, so the padding adds exactly zero.
        let mut idx = [a as u32; LANES];
        idx[..rest.len()].copy_from_slice(rest);
        blk.gather::<I, PHYSICAL>(isa, recs, &idx);
        blk.m[rest.len()..].fill(0.0);
        block::<K, PHYSICAL, ENERGY>(domain, &fa, &blk, av, &mut acc);
    }
    ForceOut {
        a: [
            lanes::sum(&acc.fx),
            lanes::sum(&acc.fy),
            lanes::sum(&acc.fz),
        ],
        dudt: if ENERGY { lanes::sum(&acc.dudt) } else { 0.0 },
        vsig: lanes::max(&acc.vsig),
    }
}

/// The pair terms of one block, lane by lane. Branch-free: pairs outside both supports have zero
/// kernel gradients, and receding pairs get no viscosity through min(v_ab . r_ab, 0).
#[inline(always)]
fn block<K: Kernel, const PHYSICAL: bool, const ENERGY: bool>(
    domain: &PeriodicBox,
    fa: &Record,
    b: &Block,
    av: AvParams,
    acc: &mut Acc,
) {
    // The timestep's signal speed keeps beta >= 2 whatever the viscosity form, so the Courant
    // limit never relaxes as alpha decays; only pairs inside a support count.
    let beta_dt = av.beta.max(2.0);
    for l in 0..LANES {
        let dx = domain.sep(0, fa.x, b.x[l]);
        let dy = domain.sep(1, fa.y, b.y[l]);
        let dz = domain.sep(2, fa.z, b.z[l]);
        let r2 = dx * dx + dy * dy + dz * dz;
        let r = r2.sqrt();
        let rinv = 1.0 / lanes::max2(r, f64::MIN_POSITIVE);
        let (ex, ey, ez) = (dx * rinv, dy * rinv, dz * rinv);
        let ga = grad::<K>(r, fa.hinv);
        let gb = grad::<K>(r, b.hinv[l]);
        let (vx, vy, vz) = (fa.vx - b.vx[l], fa.vy - b.vy[l], fa.vz - b.vz[l]);
        let projv = vx * ex + vy * ey + vz * ez;
        let approach = lanes::min2(projv, 0.0);
        let vsiga = fa.acs - fa.beta * approach;
        let vsigb = b.acs[l] - b.beta[l] * approach;
        let termi = fa.pfac - 0.5 * vsiga * approach * fa.qfac;
        let termj = b.pfac[l] - 0.5 * vsigb * approach * b.qfac[l];
        let inside = ga != 0.0 || gb != 0.0;
        let vs = if inside {
            fa.cs - beta_dt * approach
        } else {
            0.0
        };
        acc.vsig[l] = lanes::max2(acc.vsig[l], vs);
        let mb = b.m[l];
        let g = mb * (termi * ga + termj * gb);
        acc.fx[l] -= g * ex;
        acc.fy[l] -= g * ey;
        acc.fz[l] -= g * ez;
        if ENERGY {
            acc.dudt[l] += mb * termi * ga * projv;
        }
        if PHYSICAL {
            // Explicit Navier-Stokes viscosity by direct second derivatives (Espanol & Revenga
            // 2003; docs/physics.md 5): with F = -(1/r) dW/dr >= 0 averaged over both h,
            // a_a -= sum m_b F/(rho_a rho_b) [(2 eta - zeta~) v_ab + 5 zeta~ (v_ab.r) r],
            // eta = rho nu, zeta~ = zeta_dyn + eta/3 the grad-div coefficient. Antisymmetric in
            // the pair, so momentum stays conserved; the kinetic energy it removes is split
            // evenly into du/dt.
            let rho_bar = 0.5 * (fa.rho + b.rho[l]);
            let (eta, zeta) = (rho_bar * av.nu, rho_bar * av.bulk);
            let zt = zeta + eta / 3.0;
            let fbar = -0.5 * rinv * (ga * fa.qfac / b.rho[l] + gb * b.qfac[l] / fa.rho);
            let c1 = 2.0 * eta - zt;
            let c2 = 5.0 * zt * projv;
            let (gx, gy, gz) = (c1 * vx + c2 * ex, c1 * vy + c2 * ey, c1 * vz + c2 * ez);
            let w = mb * fbar;
            acc.fx[l] -= w * gx;
            acc.fy[l] -= w * gy;
            acc.fz[l] -= w * gz;
            if ENERGY {
                acc.dudt[l] += 0.5 * w * (gx * vx + gy * vy + gz * vz);
            }
        }
    }
}
