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
//!
//! Two loops sum it: `pairwise.rs` evaluates each pair once for both particles, slab by slab
//! (where the grid has the slabs), `gather.rs` has each particle sum over all its neighbours
//! (small boxes). Both take the pair terms of [`block`] from this file.

mod gather;
mod pairwise;

use crate::domain::PeriodicBox;
use crate::kernel::Kernel;
use crate::pairs::lanes::{self, Lanes, LANES};
use crate::pairs::neighbours::NeighbourSearch;
use crate::pairs::record::{gather_groups, Record};
use crate::pairs::scatter::Scatter;
use crate::pairs::simd::Isa;
use crate::pairs::upper::UpperLists;
use gather::gathered;
use rayon::prelude::*;
use zerocopy::{FromBytes, Immutable, IntoBytes, KnownLayout};

/// Per-particle outputs of the force loop. Only f64s, so a view of the loops' shared output
/// buffer ([`crate::pairs::outputs`]) may hold them.
#[derive(Clone, Copy, Debug, Default, FromBytes, IntoBytes, Immutable, KnownLayout)]
#[repr(C)]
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
    /// Sound speeds (only where each pair is evaluated once: the neighbour's signal speed).
    cs: Lanes,
}

impl Block {
    /// Copy the inputs of neighbours `idx` (plain loads and stores; all arithmetic, the minimum
    /// image included, is left to the packed pair loop). The density only for `PHYSICAL`.
    #[inline(always)]
    fn gather<I: Isa, const PHYSICAL: bool, const PAIRWISE: bool>(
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
        if PAIRWISE {
            for (l, &b) in idx.iter().enumerate() {
                self.cs[l] = recs[b as usize].cs;
            }
        }
    }
}

/// What one block's pairs add to the neighbours, per lane, where each pair is evaluated once
/// for both particles: the same terms as the neighbour's own evaluation would take (every
/// operand is the pair's, with separations and velocity differences negated exactly).
#[derive(Clone, Copy, Default)]
struct Back {
    fx: Lanes,
    fy: Lanes,
    fz: Lanes,
    dudt: Lanes,
    vsig: Lanes,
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

/// Evaluate accelerations for every particle into `out`, on the neighbours of higher index in
/// `upper` where the grid has slabs, else on full lists built here from `ns`.
pub(crate) fn evaluate<K: Kernel>(
    domain: &PeriodicBox,
    ns: &NeighbourSearch,
    upper: &UpperLists,
    recs: &[Record],
    av: AvParams,
    out: &mut [ForceOut],
) {
    let lists = (ns, upper);
    match (av.nu > 0.0 || av.bulk > 0.0, av.energy) {
        (true, true) => evaluate_with::<K, true, true>(domain, lists, recs, av, out),
        (true, false) => evaluate_with::<K, true, false>(domain, lists, recs, av, out),
        (false, true) => evaluate_with::<K, false, true>(domain, lists, recs, av, out),
        (false, false) => evaluate_with::<K, false, false>(domain, lists, recs, av, out),
    }
}

/// `PHYSICAL`: add the explicit Navier-Stokes viscosity; `ENERGY`: sum du/dt (adiabatic EOS).
/// Each pair once for both particles, slab by slab in three phases
/// ([`crate::pairs::neighbours::Slabs`]), where the grid has the slabs; else each particle
/// gathers over all its neighbours.
fn evaluate_with<K: Kernel, const PHYSICAL: bool, const ENERGY: bool>(
    domain: &PeriodicBox,
    (ns, upper): (&NeighbourSearch, &UpperLists),
    recs: &[Record],
    av: AvParams,
    out: &mut [ForceOut],
) {
    debug_assert_eq!(out.len(), recs.len());
    let Some(slabs) = ns.slabs() else {
        gathered::<K, PHYSICAL, ENERGY>(domain, ns, recs, av, out);
        return;
    };
    out.par_iter_mut()
        .zip(recs.par_iter())
        .with_min_len(4096)
        .for_each(|(o, r)| {
            *o = ForceOut {
                vsig: r.cs,
                ..ForceOut::default()
            }
        });
    let shared = Scatter::new(out);
    slabs.run(|s| {
        pairwise::slab_of::<K, PHYSICAL, ENERGY>(domain, ns, upper, recs, av, &slabs, s, shared);
    });
}

/// The pair terms of one block, lane by lane, into the particle's sums `acc` (and with
/// `PAIRWISE`, the neighbours' terms into `back`). Branch-free: pairs outside both supports have
/// zero kernel gradients, and receding pairs get no viscosity through min(v_ab . r_ab, 0).
#[inline(always)]
fn block<K: Kernel, const PHYSICAL: bool, const ENERGY: bool, const PAIRWISE: bool>(
    domain: &PeriodicBox,
    fa: &Record,
    b: &Block,
    av: AvParams,
    acc: &mut Acc,
    back: &mut Back,
) {
    // The timestep's signal speed keeps beta >= 2 whatever the viscosity form, so the Courant
    // limit never relaxes as alpha decays; only pairs inside a support count.
    let beta_dt = av.beta.max(2.0);
    for l in 0..LANES {
        let dx = domain.sep(0, fa.x, b.x[l]);
        let dy = domain.sep(1, fa.y, b.y[l]);
        let dz = domain.sep(2, fa.z, b.z[l]);
        let (r, rinv) = lanes::distance(dx * dx + dy * dy + dz * dz);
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
        let terms = termi * ga + termj * gb;
        let g = mb * terms;
        acc.fx[l] -= g * ex;
        acc.fy[l] -= g * ey;
        acc.fz[l] -= g * ez;
        if ENERGY {
            acc.dudt[l] += mb * termi * ga * projv;
        }
        if PAIRWISE {
            // b's own evaluation: the same terms with a and b swapped, e -> -e, v -> -v.
            let gback = fa.m * terms;
            back.fx[l] = gback * ex;
            back.fy[l] = gback * ey;
            back.fz[l] = gback * ez;
            if ENERGY {
                back.dudt[l] = fa.m * termj * gb * projv;
            }
            back.vsig[l] = if inside {
                b.cs[l] - beta_dt * approach
            } else {
                0.0
            };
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
            let heat = gx * vx + gy * vy + gz * vz;
            if ENERGY {
                acc.dudt[l] += 0.5 * w * heat;
            }
            if PAIRWISE {
                let wback = fa.m * fbar;
                back.fx[l] += wback * gx;
                back.fy[l] += wback * gy;
                back.fz[l] += wback * gz;
                if ENERGY {
                    back.dudt[l] += 0.5 * wback * heat;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::CubicSpline;
    use crate::pairs::neighbours::Slabs;
    use crate::particles::Particles;

    /// A random periodic box of `n` particles with random force inputs, sorted and listed.
    fn random_box(n: usize, seed: u64) -> (PeriodicBox, NeighbourSearch, UpperLists, Vec<Record>) {
        let domain = PeriodicBox::cube(1.0);
        let mut next = crate::test_rng::uniform(seed);
        let mut p = Particles::zeros(n);
        let h0 = 1.2 / (n as f64).cbrt();
        for i in 0..n {
            p.x[i] = next();
            p.y[i] = next();
            p.z[i] = next();
            p.h[i] = h0 * (0.8 + 0.4 * next());
        }
        let hs: Vec<f64> = p.h.iter().map(|h| h * 1.02).collect();
        let hmax = hs.iter().copied().fold(0.0, f64::max);
        let mut ns = NeighbourSearch::default();
        ns.sort(&domain, &mut p, 2.0 * hmax);
        // The sort moved the particles: their search lengths are their own h again.
        let hs: Vec<f64> = p.h.iter().map(|h| h * 1.02).collect();
        ns.prepare(&domain, &p, hs, 2.0);
        let mut upper = UpperLists::default();
        upper.fill_from(&ns);
        let recs = (0..n)
            .map(|a| Record {
                x: p.x[a],
                y: p.y[a],
                z: p.z[a],
                vx: next() - 0.5,
                vy: next() - 0.5,
                vz: next() - 0.5,
                hinv: 1.0 / p.h[a],
                m: (1.0 + next()) / n as f64,
                pfac: 1.0 + next(),
                qfac: 1.0 + next(),
                acs: 1.0 + next(),
                beta: 2.0,
                cs: 1.0 + next(),
                rho: 1.0 + next(),
            })
            .collect();
        (domain, ns, upper, recs)
    }

    /// Each pair evaluated once for both particles gives every particle the forces, du/dt and
    /// signal speed of its own gather over all neighbours, to rounding (the two sum the same
    /// terms in another order), with explicit viscosity and energy on.
    #[test]
    fn pairs_once_equal_the_gather_to_rounding() {
        let (domain, ns, upper, recs) = random_box(3000, 0x9e37_79b9_7f4a_7c15);
        assert!(ns.slabs().is_some(), "the box is big enough for slabs");
        let av = AvParams {
            beta: 2.0,
            energy: true,
            nu: 1e-3,
            bulk: 5e-4,
        };
        let mut pairwise = vec![ForceOut::default(); recs.len()];
        let lists = (&ns, &upper);
        evaluate_with::<CubicSpline, true, true>(&domain, lists, &recs, av, &mut pairwise);
        let mut gather = vec![ForceOut::default(); recs.len()];
        gathered::<CubicSpline, true, true>(&domain, &ns, &recs, av, &mut gather);
        let scale = |f: fn(&ForceOut) -> f64| {
            (gather.iter().map(|o| f(o) * f(o)).sum::<f64>() / gather.len() as f64).sqrt()
        };
        let (sa, su) = (scale(|o| o.a[0]), scale(|o| o.dudt));
        assert!(sa > 0.0 && su > 0.0);
        for (p, g) in pairwise.iter().zip(&gather) {
            // ~70 terms a particle, each within a few times the rms: rounding stays below
            // 1e-13 of it; 1e-11 leaves room and still catches a single missing pair.
            for k in 0..3 {
                assert!((p.a[k] - g.a[k]).abs() <= 1e-11 * sa, "{p:?} vs {g:?}");
            }
            assert!((p.dudt - g.dudt).abs() <= 1e-11 * su, "{p:?} vs {g:?}");
            // The signal speed is a max of the same values: exact.
            assert_eq!(p.vsig, g.vsig);
        }
    }

    /// The phases never put two slabs that write one particle together: slab s writes s and
    /// s + 1, the first also the last.
    #[test]
    fn no_phase_holds_two_slabs_writing_one_particle() {
        for n in 4..40 {
            let slabs = Slabs {
                ranges: (0..n).map(|s| s..s + 1).collect(),
            };
            let writes = |s: usize| {
                let mut w = vec![s, (s + 1).min(n - 1)];
                if s == 0 {
                    w.push(n - 1);
                }
                w
            };
            let phases = slabs.phases();
            let mut all: Vec<usize> = phases.iter().flatten().copied().collect();
            all.sort_unstable();
            assert_eq!(all, (0..n).collect::<Vec<_>>(), "n {n}: every slab once");
            for phase in &phases {
                for (i, &s) in phase.iter().enumerate() {
                    for &t in &phase[i + 1..] {
                        let clash = writes(s).iter().any(|x| writes(t).contains(x));
                        assert!(!clash, "n {n}: slabs {s} and {t} share a phase");
                    }
                }
            }
        }
    }
}
