//! The density solve's first iteration with each pair evaluated once for both particles, where
//! the grid has slabs and no matrix-corrected gradients are wanted (scattering their 24 sums
//! would hold 192 more bytes a particle): the kernel sums of every particle at its predicted h,
//! slab by slab in the force's three phases, on the lists of neighbours of higher index (built
//! here with half the scan, and kept for the force). One square root, one division and one
//! gather per pair instead of two, and no full lists. The sums take 48 bytes a particle, one
//! record each: added up in the particles' own six output arrays instead, they saved those
//! bytes but cost the solve 18% (six scattered writes a pair where one record takes them).
//!
//! The predicted h is first-order accurate, so most particles settle on this first Newton-Raphson
//! step; the few that do not (and any whose h outgrew its lists) are solved again from the same
//! start by the gather of `mod.rs`, on a full list built for each of them alone. A particle's
//! sums receive its terms in an order fixed by the slabs and phases, so the result is the same on
//! any thread count, and equals the gather's to rounding.

use super::{
    finish, newton, settled, solve_one, Gathered, Inputs, Outputs, Params, RawSums, Solved,
};
use crate::domain::PeriodicBox;
use crate::kernel::Kernel;
use crate::pairs::lanes::{self, Lanes, LANES};
use crate::pairs::neighbours::{ChunkList, NeighbourSearch, Slabs, CHUNK};
use crate::pairs::record::{gather_groups, Record};
use crate::pairs::scatter::Scatter;
use crate::pairs::simd::{self, Isa};
use crate::pairs::upper::UpperLists;
use rayon::prelude::*;

/// Solve every particle as [`super::solve`] does without gradients, on the slabs of `ns`: the
/// upper lists into `upper`, each particle's first-iteration sums into `sums` (scratch), then
/// each particle settled from them or by its own gather. The records' hinv must be the
/// predicted h's.
#[allow(clippy::too_many_arguments)]
pub(super) fn solve<K: Kernel>(
    inputs: &Inputs<'_>,
    recs: &[Record],
    domain: &PeriodicBox,
    ns: &NeighbourSearch,
    slabs: &Slabs,
    par: Params,
    out: Outputs<'_>,
    upper: &mut UpperLists,
    sums: &mut [RawSums],
) -> Solved {
    let n = inputs.h.len();
    upper.fill(ns, |slots| {
        slots
            .enumerate()
            .for_each_init(ChunkList::default, |scratch, (ci, mut slot)| {
                let start = ci * CHUNK;
                ns.upper_lists(start, (start + CHUNK).min(n), scratch);
                slot.store(scratch);
            });
    });
    sums.fill(RawSums::default());
    let shared = Scatter::new(sums);
    for phase in slabs.phases() {
        phase.par_iter().for_each(|&s| {
            slab_of::<K>(domain, upper, recs, slabs, s, shared);
        });
    }
    settle::<K>(inputs, recs, domain, ns, par, out, sums)
}

/// Each particle settled from its first-iteration sums, or else solved by its own gather, a
/// chunk at a time (in chunk order, so the unsettled come out in index order).
fn settle<K: Kernel>(
    inputs: &Inputs<'_>,
    recs: &[Record],
    domain: &PeriodicBox,
    ns: &NeighbourSearch,
    par: Params,
    out: Outputs<'_>,
    sums: &[RawSums],
) -> Solved {
    let solved: Vec<Solved> = out
        .par_chunks()
        .enumerate()
        .map_init(
            || (Gathered::default(), ChunkList::default()),
            |(nbs, list), (ci, mut out)| {
                let mut solved = Solved::default();
                let start = ci * CHUNK;
                let hs = ns.hs();
                for i in 0..out.h.len() {
                    let a = start + i;
                    let (ma, h0) = (inputs.m[a], inputs.h[a]);
                    let d = first_step::<K>(&sums[a], ma, h0, hs[a], par).unwrap_or_else(|| {
                        ns.lists(a, a + 1, list);
                        gather_solve::<K>(recs, domain, list.of(0), a, ma, h0, hs[a], par, nbs)
                    });
                    solved.count(a, &d);
                    if d.status == super::Status::Converged {
                        out.set(i, &d);
                    }
                }
                solved
            },
        )
        .collect();
    solved.into_iter().fold(Solved::default(), Solved::then)
}

/// The particle settled on the first Newton-Raphson step from its sums at `h` (as the gather's
/// first iteration would settle it), or `None`.
#[inline(always)]
fn first_step<K: Kernel>(
    raw: &RawSums,
    ma: f64,
    h: f64,
    hs: f64,
    par: Params,
) -> Option<super::DensityOut> {
    if par.max_iterations == 0 || h > hs {
        return None;
    }
    let s = raw.normalised::<K>(ma, 1.0 / h);
    let eta3 = par.eta * par.eta * par.eta;
    let rho_of_h = |h: f64| ma * eta3 / (h * h * h);
    let (omega, hnew) = newton(&s, h, rho_of_h(h));
    (settled(h, hnew, omega, par.tolerance) && hnew <= hs)
        .then(|| finish(&s, hnew, rho_of_h(hnew), omega, 1, None))
}

simd::dispatch! {
    /// Particle `a`'s solve by the gather over `nb` (its full list), from `h0`, on the best path
    /// the CPU has.
    fn gather_solve<K: Kernel;>(
        recs: &[Record],
        domain: &PeriodicBox,
        nb: &[u32],
        a: usize,
        ma: f64,
        h0: f64,
        hs: f64,
        par: Params,
        nbs: &mut Gathered,
    ) -> super::DensityOut => gathered
}

#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn gathered<K: Kernel, I: Isa>(
    isa: I,
    recs: &[Record],
    domain: &PeriodicBox,
    nb: &[u32],
    a: usize,
    ma: f64,
    h0: f64,
    hs: f64,
    par: Params,
    nbs: &mut Gathered,
) -> super::DensityOut {
    nbs.gather(isa, recs, domain, nb, a, None);
    solve_one::<K, true>(ma, nbs, h0, hs, par, None)
}

/// One block of neighbours of higher index: positions, predicted velocities, 1 / h and masses.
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
}

/// Per-lane sums: a particle's own, or what one block adds to its neighbours.
#[derive(Clone, Copy, Default)]
struct LaneSums {
    rho: Lanes,
    gradh: Lanes,
    div: Lanes,
    curl: [Lanes; 3],
}

simd::dispatch! {
    /// Slab `s`'s pairs, on the best path the CPU has.
    fn slab_of<K: Kernel;>(
        domain: &PeriodicBox,
        upper: &UpperLists,
        recs: &[Record],
        slabs: &Slabs,
        s: usize,
        sums: Scatter<'_, RawSums>,
    ) => slab
}

/// Every pair (a, b) with a in slab `s` and b > a, once: a's terms at h_a summed on lanes, b's at
/// h_b added to its sums as each block is done, in list order.
#[inline(always)]
fn slab<K: Kernel, I: Isa>(
    isa: I,
    domain: &PeriodicBox,
    upper: &UpperLists,
    recs: &[Record],
    slabs: &Slabs,
    s: usize,
    sums: Scatter<'_, RawSums>,
) {
    let mut sums = sums.slab(slabs, s);
    let (mut blk, mut back) = (Block::default(), LaneSums::default());
    for a in slabs.ranges[s].clone() {
        let fa = recs[a];
        let mut acc = LaneSums::default();
        for (idx, count) in upper.blocks_of(a) {
            let idx = &idx;
            gather_groups::<I, 2>(
                isa,
                recs,
                idx,
                [
                    [&mut blk.x, &mut blk.y, &mut blk.z, &mut blk.vx],
                    [&mut blk.vy, &mut blk.vz, &mut blk.hinv, &mut blk.m],
                ],
            );
            // Padding lanes: the particle itself at zero mass adds zero, and is not scattered.
            blk.m[count..].fill(0.0);
            block::<K>(domain, &fa, &blk, &mut acc, &mut back);
            for (l, &b) in idx[..count].iter().enumerate() {
                let t = sums.get(b as usize);
                t.rho += back.rho[l];
                t.gradh += back.gradh[l];
                t.div += back.div[l];
                for (c, v) in t.curl.iter_mut().zip(&back.curl) {
                    *c += v[l];
                }
            }
        }
        let t = sums.get(a);
        t.rho += lanes::sum(&acc.rho);
        t.gradh += lanes::sum(&acc.gradh);
        t.div += lanes::sum(&acc.div);
        for (c, v) in t.curl.iter_mut().zip(&acc.curl) {
            *c += lanes::sum(v);
        }
    }
}

/// The terms of one block's pairs, lane by lane: a's (at its 1 / h) into `acc`, the neighbours'
/// (at theirs) into `back`. Each side's terms are those of its own gather: the separation and
/// the velocity difference both change sign from b's side, so v_ab . r_ab and r_ab x v_ab do not.
#[inline(always)]
fn block<K: Kernel>(
    domain: &PeriodicBox,
    fa: &Record,
    b: &Block,
    acc: &mut LaneSums,
    back: &mut LaneSums,
) {
    for l in 0..LANES {
        let dx = domain.sep(0, fa.x, b.x[l]);
        let dy = domain.sep(1, fa.y, b.y[l]);
        let dz = domain.sep(2, fa.z, b.z[l]);
        let r = (dx * dx + dy * dy + dz * dz).sqrt();
        let rinv = 1.0 / lanes::max2(r, f64::MIN_POSITIVE);
        let (vx, vy, vz) = (fa.vx - b.vx[l], fa.vy - b.vy[l], fa.vz - b.vz[l]);
        let proj = vx * dx + vy * dy + vz * dz;
        let cross = [vz * dy - vy * dz, vx * dz - vz * dx, vy * dx - vx * dy];
        // As the gather's sums: no support test, the kernels vanish beyond it.
        let (qa, qb) = (r * fa.hinv, r * b.hinv[l]);
        let (wa, dwa) = (K::w(qa), K::dw_dq(qa));
        let (wb, dwb) = (K::w(qb), K::dw_dq(qb));
        let (mb, ma) = (b.m[l], fa.m);
        acc.rho[l] += mb * wa;
        acc.gradh[l] -= mb * (3.0 * wa + qa * dwa);
        let ga = mb * dwa * rinv;
        acc.div[l] += ga * proj;
        back.rho[l] = ma * wb;
        back.gradh[l] = -(ma * (3.0 * wb + qb * dwb));
        let gb = ma * dwb * rinv;
        back.div[l] = gb * proj;
        for ((acc, back), c) in acc.curl.iter_mut().zip(&mut back.curl).zip(cross) {
            acc[l] += ga * c;
            back[l] = gb * c;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::{gathered, Status};
    use super::*;
    use crate::kernel::CubicSpline;
    use crate::particles::Particles;

    const PAR: Params = Params {
        eta: 1.2,
        tolerance: 1e-4,
        max_iterations: 30,
    };

    /// `p` sorted and prepared for lists at h (1.02), with the records the solve reads.
    fn prepared(p: &mut Particles) -> (NeighbourSearch, Vec<Record>) {
        let domain = PeriodicBox::cube(1.0);
        let hmax = p.h.iter().copied().fold(0.0, f64::max);
        let mut ns = NeighbourSearch::default();
        ns.sort(&domain, p, 2.0 * hmax * 1.02);
        let hs: Vec<f64> = p.h.iter().map(|h| h * 1.02).collect();
        ns.prepare(&domain, p, hs, 2.0);
        let recs = (0..p.len())
            .map(|a| Record {
                x: p.x[a],
                y: p.y[a],
                z: p.z[a],
                vx: p.vpx[a],
                vy: p.vpy[a],
                vz: p.vpz[a],
                hinv: 1.0 / p.h[a],
                m: p.m[a],
                ..Record::default()
            })
            .collect();
        (ns, recs)
    }

    /// Everything one solve gives: per particle h, rho, Omega, div v and curl v (NaN where it
    /// did not settle), the solve's counts and the upper lists.
    struct Run {
        rows: Vec<[f64; 7]>,
        solved: Solved,
        upper: UpperLists,
    }

    fn run(pairwise: bool, p: &Particles, ns: &NeighbourSearch, recs: &[Record]) -> Run {
        let domain = PeriodicBox::cube(1.0);
        let n = p.len();
        let inputs = Inputs {
            h: &p.h,
            m: &p.m,
            a: [&p.ax, &p.ay, &p.az],
        };
        let mut o: [Vec<f64>; 7] = std::array::from_fn(|_| vec![f64::NAN; n]);
        let [h, rho, omega, divv, cx, cy, cz] = &mut o;
        let out = Outputs {
            h,
            rho,
            omega,
            divv,
            curl: [cx, cy, cz],
        };
        let mut upper = UpperLists::default();
        let solved = if pairwise {
            let slabs = ns.slabs().expect("the box is big enough for slabs");
            let mut sums = vec![RawSums::default(); p.len()];
            solve::<CubicSpline>(
                &inputs, recs, &domain, ns, &slabs, PAR, out, &mut upper, &mut sums,
            )
        } else {
            gathered::<CubicSpline>(&inputs, recs, &domain, ns, PAR, out, &mut upper, None)
        };
        let rows = (0..n).map(|i| std::array::from_fn(|k| o[k][i])).collect();
        Run {
            rows,
            solved,
            upper,
        }
    }

    /// A 16^3 lattice jittered by up to a quarter spacing, with random velocities, its h solved
    /// and then nudged as a step's prediction would leave them: 90% within 1e-7 (they settle on
    /// the first step), 10% by up to 15% either way (they iterate, and those that shrank
    /// outgrow their lists).
    fn predicted_box() -> Particles {
        let nx = 16;
        let n = nx * nx * nx;
        let mut next = crate::test_rng::uniform(0x2545_f491_4f6c_dd1d);
        let mut p = Particles::zeros(n);
        let dx = 1.0 / nx as f64;
        for i in 0..n {
            let site = [i % nx, (i / nx) % nx, i / (nx * nx)];
            let mut jitter = || (0.5 + 0.5 * (next() - 0.5)) * dx;
            p.x[i] = site[0] as f64 * dx + jitter();
            p.y[i] = site[1] as f64 * dx + jitter();
            p.z[i] = site[2] as f64 * dx + jitter();
            p.vpx[i] = next() - 0.5;
            p.vpy[i] = next() - 0.5;
            p.vpz[i] = next() - 0.5;
            p.m[i] = (1.0 + 0.2 * next()) / n as f64;
            p.h[i] = 1.2 / (n as f64).cbrt();
        }
        // Solved h, with generous lists (the solve's own retry is not under test here).
        let mut wide = p.clone();
        wide.h.iter_mut().for_each(|h| *h *= 1.3);
        let (ns, recs) = prepared(&mut wide);
        let solved = run(false, &wide, &ns, &recs);
        assert!(solved.solved.unsettled.is_empty(), "{:?}", solved.solved);
        for (i, r) in solved.rows.iter().enumerate() {
            wide.h[i] = r[0];
        }
        for h in &mut wide.h {
            let u = next();
            *h *= if u < 0.9 {
                1.0 + 1e-7 * (u - 0.45)
            } else {
                0.85 + 3.0 * (u - 0.9)
            };
        }
        wide
    }

    /// Each pair taken once in the first iteration gives every particle the gather's h, rho,
    /// Omega, div v and curl v to rounding, the same iterations and the same particles
    /// unsettled, and the same upper lists for the force.
    #[test]
    fn pairs_once_equal_the_gather_to_rounding() {
        let mut p = predicted_box();
        let (ns, recs) = prepared(&mut p);
        let (pair, gath) = (run(true, &p, &ns, &recs), run(false, &p, &ns, &recs));
        for a in 0..p.len() {
            assert_eq!(pair.upper.of(a), gath.upper.of(a), "particle {a}");
        }
        // The box takes every branch: most settle on the first step, some iterate, some
        // outgrow their lists.
        let (n, g) = (p.len(), &gath.solved);
        assert!(
            g.max_iterations >= 3 && g.iterations < 3 * n as u64 / 2,
            "{g:?}"
        );
        assert!(
            !g.unsettled.is_empty() && g.unsettled.len() < n / 10,
            "{g:?}"
        );
        let index = |s: &Solved| s.unsettled.iter().map(|u| u.index).collect::<Vec<_>>();
        assert_eq!(index(&pair.solved), index(g));
        let searches = |s: &Solved| {
            s.unsettled
                .iter()
                .all(|u| matches!(u.status, Status::NeedsSearch(_)))
        };
        assert!(searches(&pair.solved) && searches(g));
        assert_eq!(pair.solved.iterations, g.iterations);
        assert_eq!(pair.solved.max_iterations, g.max_iterations);
        for k in 0..7 {
            let settled = gath.rows.iter().filter(|r| !r[k].is_nan());
            let rms = (settled.map(|r| r[k] * r[k]).sum::<f64>() / n as f64).sqrt();
            assert!(rms > 0.0, "quantity {k}");
            for (a, (x, y)) in pair.rows.iter().zip(&gath.rows).enumerate() {
                // ~70 terms a particle summed in another order: 1e-12 of the rms is far above
                // their rounding and far below any missing or doubled pair's term.
                let close = (x[k].is_nan() && y[k].is_nan()) || (x[k] - y[k]).abs() <= 1e-12 * rms;
                assert!(close, "particle {a}, quantity {k}: {} vs {}", x[k], y[k]);
            }
        }
    }
}
