//! The density solve's first iteration with each pair evaluated once for both particles, where
//! the grid has slabs: the kernel sums of every particle at its predicted h, slab by slab in the
//! force's three phases, on the lists of neighbours of higher index (built here with half the
//! scan, and kept for the force, or built a chunk at a time in each slab under
//! `NeighbourLists::Rebuilt`). One square root, one division and one gather per pair instead
//! of two, and no full lists. The sums take 56 bytes a particle, one record each (32 without
//! curl v, where nothing reads it: `KernelSums`, which also saved 7-9% of a step at 48^3-64^3):
//! added up in the particles' own output arrays instead, they saved those bytes but cost the
//! solve 18% (six scattered writes a pair where one record takes them; measured before the
//! seventh sum, d^2W/dh^2 for Omega at the accepted h, joined them).
//!
//! With the Cullen & Dehnen switch the matrix-corrected gradient sums ride along (24 more terms a
//! pair and side, the neighbour's added in one packed pass over its record): 216 bytes a particle
//! of sums in place of 56, for a density solve 1.3-1.4x faster than the gather over full lists
//! (measured at 64^3 on 2 cores, lattice and driven box: the scan's half and the second gather
//! saved outweigh the scattered gradient terms).
//!
//! The predicted h is second-order accurate (the integrator's `predict_h`), so nearly every
//! particle settles on this first Newton-Raphson step; the few that do not (and any whose h
//! outgrew its lists) are solved again from the same start by the gather of `mod.rs`, on a full
//! list built for each of them alone. A particle's sums receive its terms in an order fixed by
//! the slabs and phases, so the result is the same on any thread count, and equals the gather's
//! to rounding.

use super::{
    accelerations, curvature, finish, newton, omega_at, settled, solve_one, Gathered, Inputs,
    LaneSums, Outputs, Params, RawSums, Solved,
};
use crate::domain::PeriodicBox;
use crate::gradients::{GradientLanes, GradientSums, Gradients};
use crate::kernel::Kernel;
use crate::pairs::lanes::{self, Lanes, LANES};
use crate::pairs::neighbours::{ChunkList, NeighbourSearch, Slabs, CHUNK};
use crate::pairs::record::{gather_groups, Record};
use crate::pairs::scatter::Scatter;
use crate::pairs::simd::{self, Isa};
use crate::pairs::upper::{self, UpperLists, ROOM_PARTICLES};
use rayon::iter::Either;
use rayon::prelude::*;
use zerocopy::{FromBytes, IntoBytes, KnownLayout};

/// What the first iteration sums for each particle: its kernel sums ([`RawSums`], or
/// [`KernelSums`] where nothing reads curl v) and, with the Cullen & Dehnen switch, its
/// matrix-corrected gradient sums ([`WithGradients`]).
pub(super) trait PairSums:
    Copy + Default + Send + Sync + FromBytes + IntoBytes + KnownLayout
{
    /// Whether the gradient sums are taken (then div v and curl v come from them, and the
    /// kernel sums go without theirs).
    const GRAD: bool;
    /// Whether the kernel sums take curl v (without the gradients).
    const CURL: bool;
    /// The kernel sums (div v and curl v zero where the gradients give them).
    fn raw(&self) -> RawSums;
    /// Add terms to the kernel sums: rho, grad-h and its h derivative, and (without gradients)
    /// div v and curl v.
    fn add_raw(&mut self, terms: &RawSums);
    /// The gradient sums, where they are taken (none by default).
    #[inline(always)]
    fn grad(&self) -> Option<&GradientSums> {
        None
    }
    #[inline(always)]
    fn grad_mut(&mut self) -> Option<&mut GradientSums> {
        None
    }
}

impl PairSums for RawSums {
    const GRAD: bool = false;
    const CURL: bool = true;
    #[inline(always)]
    fn raw(&self) -> RawSums {
        *self
    }
    #[inline(always)]
    fn add_raw(&mut self, t: &RawSums) {
        self.rho += t.rho;
        self.gradh += t.gradh;
        self.dgradh += t.dgradh;
        self.div += t.div;
        for (c, v) in self.curl.iter_mut().zip(t.curl) {
            *c += v;
        }
    }
}

/// A particle's kernel sums without curl v, for a run that does not read it (neither the Balsara
/// limiter nor the Cullen & Dehnen switch): 32 bytes a particle in place of 56, and 12 fewer
/// floating-point operations and three fewer scattered adds a pair.
#[derive(Clone, Copy, Debug, Default, FromBytes, IntoBytes, KnownLayout)]
#[repr(C)]
pub(super) struct KernelSums {
    rho: f64,
    gradh: f64,
    dgradh: f64,
    div: f64,
}

impl PairSums for KernelSums {
    const GRAD: bool = false;
    const CURL: bool = false;
    #[inline(always)]
    fn raw(&self) -> RawSums {
        RawSums {
            rho: self.rho,
            gradh: self.gradh,
            dgradh: self.dgradh,
            div: self.div,
            ..RawSums::default()
        }
    }
    #[inline(always)]
    fn add_raw(&mut self, t: &RawSums) {
        self.rho += t.rho;
        self.gradh += t.gradh;
        self.dgradh += t.dgradh;
        self.div += t.div;
    }
}

/// A particle's kernel sums without div v and curl v, and its gradient sums (216 bytes: the
/// price of taking the gradients with each pair once, against a gather over full lists).
#[derive(Clone, Copy, Debug, Default, FromBytes, IntoBytes, KnownLayout)]
#[repr(C)]
pub(super) struct WithGradients {
    rho: f64,
    gradh: f64,
    dgradh: f64,
    grad: GradientSums,
}

impl PairSums for WithGradients {
    const GRAD: bool = true;
    const CURL: bool = false;
    #[inline(always)]
    fn raw(&self) -> RawSums {
        RawSums {
            rho: self.rho,
            gradh: self.gradh,
            dgradh: self.dgradh,
            ..RawSums::default()
        }
    }
    #[inline(always)]
    fn add_raw(&mut self, t: &RawSums) {
        self.rho += t.rho;
        self.gradh += t.gradh;
        self.dgradh += t.dgradh;
    }
    #[inline(always)]
    fn grad(&self) -> Option<&GradientSums> {
        Some(&self.grad)
    }
    #[inline(always)]
    fn grad_mut(&mut self) -> Option<&mut GradientSums> {
        Some(&mut self.grad)
    }
}

/// Solve every particle as [`super::solve`] does, on the slabs of `ns`: the upper lists into
/// `upper`, each particle's first-iteration sums into `sums` (scratch), then each particle
/// settled from them or by its own gather. With [`WithGradients`] sums, also the gradients at
/// the predicted h, D(div v)/Dt into `rates`. The records' hinv must be the predicted h's.
#[allow(clippy::too_many_arguments)]
pub(super) fn solve<K: Kernel, T: PairSums>(
    inputs: &Inputs<'_>,
    recs: &[Record],
    domain: &PeriodicBox,
    ns: &NeighbourSearch,
    slabs: &Slabs,
    par: Params,
    out: Outputs<'_>,
    upper: &mut UpperLists,
    sums: &mut [T],
    rates: Option<&mut [f64]>,
) -> Solved {
    let n = inputs.h.len();
    if upper.kept() {
        upper.fill(ns, |slots| {
            slots
                .enumerate()
                .for_each_init(ChunkList::default, |scratch, (g, mut slot)| {
                    let start = g * ROOM_PARTICLES;
                    ns.upper_lists(start, (start + ROOM_PARTICLES).min(n), scratch);
                    slot.store(scratch);
                });
        });
    }
    sums.fill(T::default());
    let shared = Scatter::new(sums);
    let upper = &*upper;
    slabs.run(|s| slab_of::<K, T>(domain, ns, upper, recs, inputs.a, slabs, s, shared));
    settle::<K, T>(inputs, recs, domain, ns, par, out, sums, rates)
}

/// Each particle settled from its first-iteration sums, or else solved by its own gather, a
/// chunk at a time (in chunk order, so the unsettled come out in index order); with gradient
/// sums, D(div v)/Dt into `rates`.
#[allow(clippy::too_many_arguments)]
fn settle<K: Kernel, T: PairSums>(
    inputs: &Inputs<'_>,
    recs: &[Record],
    domain: &PeriodicBox,
    ns: &NeighbourSearch,
    par: Params,
    out: Outputs<'_>,
    sums: &[T],
    rates: Option<&mut [f64]>,
) -> Solved {
    // Each chunk's rates where they are wanted, else none.
    let rates = match rates {
        Some(rates) => Either::Left(rates.par_chunks_mut(CHUNK).map(Some)),
        None => {
            let chunks = inputs.h.len().div_ceil(CHUNK);
            Either::Right((0..chunks).into_par_iter().map(|_| None))
        }
    };
    let solved: Vec<Solved> = out
        .par_chunks(CHUNK)
        .zip(rates)
        .enumerate()
        .map_init(
            || (Gathered::default(), ChunkList::default()),
            |(nbs, list), (ci, (mut out, mut rates))| {
                let mut solved = Solved::default();
                let start = ci * CHUNK;
                let hs = ns.hs();
                for i in 0..out.h.len() {
                    let a = start + i;
                    let (ma, h0) = (inputs.m[a], inputs.h[a]);
                    let (first, grad) = first_step::<K, T>(&sums[a], ma, h0, hs[a], par);
                    if let (Some(g), Some(rates)) = (&grad, rates.as_deref_mut()) {
                        rates[i] = g.ddivv_dt();
                    }
                    let d = first.unwrap_or_else(|| {
                        ns.lists(a, a + 1, list);
                        let nb = list.of(0);
                        let mut d = gather_solve::<K>(recs, domain, nb, a, ma, h0, hs[a], par, nbs);
                        if let (Some(g), super::Status::Converged) = (&grad, d.status) {
                            d.divv = g.divv();
                            d.curl = g.curl();
                        }
                        d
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
/// first iteration would settle it), or `None`; with gradient sums, also the gradients at `h`
/// (as the gather takes them in its first iteration: `None` where it takes none).
#[inline(always)]
fn first_step<K: Kernel, T: PairSums>(
    sums: &T,
    ma: f64,
    h: f64,
    hs: f64,
    par: Params,
) -> (Option<super::DensityOut>, Option<Gradients>) {
    if par.max_iterations == 0 || h > hs {
        return (None, None);
    }
    let hinv = 1.0 / h;
    let s = sums.raw().normalised::<K>(ma, hinv);
    let eta3 = par.eta * par.eta * par.eta;
    let rho_of_h = |h: f64| ma * eta3 / (h * h * h);
    let rho_h = rho_of_h(h);
    let (omega, hnew) = newton(&s, h, rho_h);
    // The standard estimator's 1 / (Omega rho) where R is degenerate, as the gather's.
    let grad = sums.grad().map(|g| {
        let scale = K::NORM_3D * hinv * hinv * hinv * hinv / (omega * rho_h);
        g.finish(scale)
    });
    let done = (settled(h, hnew, omega, par.tolerance) && hnew <= hs).then(|| {
        let omega = omega_at(&s, h, rho_h, omega, hnew);
        finish(&s, hnew, rho_of_h(hnew), omega, 1, grad.as_ref())
    });
    (done, grad)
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

/// What the gradient sums take from one block's pairs besides the accelerations: separations,
/// velocity differences and both sides' weights m w'(q) / r (a's at h_a, the neighbours' at
/// theirs).
#[derive(Clone, Copy, Default)]
struct PairLanes {
    d: [Lanes; 3],
    v: [Lanes; 3],
    fa: Lanes,
    fb: Lanes,
}

simd::dispatch! {
    /// Slab `s`'s pairs, on the best path the CPU has.
    fn slab_of<K: Kernel, T: PairSums;>(
        domain: &PeriodicBox,
        ns: &NeighbourSearch,
        upper: &UpperLists,
        recs: &[Record],
        acc: [&[f64]; 3],
        slabs: &Slabs,
        s: usize,
        sums: Scatter<'_, T>,
    ) => slab
}

/// Every pair (a, b) with a in slab `s` and b > a, once: a's terms at h_a summed on lanes, b's at
/// h_b added to its sums as each block is done, in list order. With gradient sums, their terms
/// too (`acc`: the accelerations).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn slab<K: Kernel, T: PairSums, I: Isa>(
    isa: I,
    domain: &PeriodicBox,
    ns: &NeighbourSearch,
    upper: &UpperLists,
    recs: &[Record],
    acc: [&[f64]; 3],
    slabs: &Slabs,
    s: usize,
    sums: Scatter<'_, T>,
) {
    let mut sums = sums.slab(slabs, s);
    let (mut blk, mut back) = (Block::default(), LaneSums::default());
    let mut pair = PairLanes::default();
    let mut pieces = upper.pieces(ns, slabs.ranges[s].clone());
    while let Some(piece) = pieces.next_piece() {
        for a in piece.particles.clone() {
            let list = piece.of(a);
            let fa = recs[a];
            let mut own = LaneSums::default();
            let mut grad = GradientLanes::default();
            for (idx, count) in upper::blocks(a, list) {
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
                block::<K, T>(domain, &fa, &blk, &mut own, &mut back, &mut pair);
                let aab = if T::GRAD {
                    let aab = accelerations(acc, a, idx);
                    let PairLanes { d, v, fa, .. } = &pair;
                    grad.add(fa, d.each_ref(), v.each_ref(), aab.each_ref());
                    aab
                } else {
                    [[0.0; LANES]; 3]
                };
                for (l, &b) in idx[..count].iter().enumerate() {
                    let t = sums.get(b as usize);
                    t.add_raw(&back.lane(l));
                    if let Some(g) = t.grad_mut() {
                        let lane = |x: &[Lanes; 3]| [x[0][l], x[1][l], x[2][l]];
                        g.add_pair(pair.fb[l], lane(&pair.d), lane(&pair.v), lane(&aab));
                    }
                }
            }
            let t = sums.get(a);
            t.add_raw(&own.sum());
            if let Some(g) = t.grad_mut() {
                g.add(&grad.sum());
            }
        }
    }
}

/// The terms of one block's pairs, lane by lane: a's (at its 1 / h) into `acc`, the neighbours'
/// (at theirs) into `back`. Each side's terms are those of its own gather: the separation and
/// the velocity difference both change sign from b's side, so v_ab . r_ab and r_ab x v_ab do not.
/// With gradient sums (`T`), the div v and curl v sums are left out (the gradients give them)
/// and the pairs' geometry and weights go into `pair` for the gradient sums.
#[inline(always)]
fn block<K: Kernel, T: PairSums>(
    domain: &PeriodicBox,
    fa: &Record,
    b: &Block,
    acc: &mut LaneSums,
    back: &mut LaneSums,
    pair: &mut PairLanes,
) {
    for l in 0..LANES {
        let dx = domain.sep(0, fa.x, b.x[l]);
        let dy = domain.sep(1, fa.y, b.y[l]);
        let dz = domain.sep(2, fa.z, b.z[l]);
        let (r, rinv) = lanes::distance(dx * dx + dy * dy + dz * dz);
        let (vx, vy, vz) = (fa.vx - b.vx[l], fa.vy - b.vy[l], fa.vz - b.vz[l]);
        // As the gather's sums: no support test, the kernels vanish beyond it.
        let (qa, qb) = (r * fa.hinv, r * b.hinv[l]);
        let (wa, dwa) = (K::w(qa), K::dw_dq(qa));
        let (wb, dwb) = (K::w(qb), K::dw_dq(qb));
        let (mb, ma) = (b.m[l], fa.m);
        acc.rho[l] += mb * wa;
        acc.gradh[l] -= mb * (3.0 * wa + qa * dwa);
        acc.dgradh[l] += mb * curvature::<K>(qa, wa, dwa);
        let ga = mb * dwa * rinv;
        back.rho[l] = ma * wb;
        back.gradh[l] = -(ma * (3.0 * wb + qb * dwb));
        back.dgradh[l] = ma * curvature::<K>(qb, wb, dwb);
        let gb = ma * dwb * rinv;
        if T::GRAD {
            pair.d[0][l] = dx;
            pair.d[1][l] = dy;
            pair.d[2][l] = dz;
            pair.v[0][l] = vx;
            pair.v[1][l] = vy;
            pair.v[2][l] = vz;
            pair.fa[l] = ga;
            pair.fb[l] = gb;
        } else {
            let proj = vx * dx + vy * dy + vz * dz;
            acc.div[l] += ga * proj;
            back.div[l] = gb * proj;
            if T::CURL {
                let cross = [vz * dy - vy * dz, vx * dz - vz * dx, vy * dx - vx * dy];
                for ((acc, back), c) in acc.curl.iter_mut().zip(&mut back.curl).zip(cross) {
                    acc[l] += ga * c;
                    back[l] = gb * c;
                }
            }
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
                vx: p.vx[a],
                vy: p.vy[a],
                vz: p.vz[a],
                hinv: 1.0 / p.h[a],
                m: p.m[a],
                ..Record::default()
            })
            .collect();
        (ns, recs)
    }

    /// Everything one solve gives: per particle h, rho, Omega, div v and curl v (NaN where it
    /// did not settle) and, with gradients, D(div v)/Dt; the solve's counts and the upper lists.
    struct Run {
        rows: Vec<[f64; 8]>,
        solved: Solved,
        upper: UpperLists,
    }

    fn run(pairwise: bool, p: &Particles, ns: &NeighbourSearch, recs: &[Record]) -> Run {
        run_with(pairwise, false, PAR, p, ns, recs)
    }

    /// [`run`], with the Cullen & Dehnen gradients where `grad`, at `par`.
    fn run_with(
        pairwise: bool,
        grad: bool,
        par: Params,
        p: &Particles,
        ns: &NeighbourSearch,
        recs: &[Record],
    ) -> Run {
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
            curl: Some([cx, cy, cz]),
        };
        let mut upper = UpperLists::default();
        let mut rates = vec![f64::NAN; n];
        let solved = match (pairwise, grad) {
            (true, false) => {
                let slabs = ns.slabs().expect("the box is big enough for slabs");
                let mut sums = vec![RawSums::default(); n];
                let up = &mut upper;
                solve::<CubicSpline, _>(
                    &inputs, recs, &domain, ns, &slabs, par, out, up, &mut sums, None,
                )
            }
            (true, true) => {
                let slabs = ns.slabs().expect("the box is big enough for slabs");
                let mut sums = vec![WithGradients::default(); n];
                let (up, r) = (&mut upper, Some(&mut rates[..]));
                solve::<CubicSpline, _>(
                    &inputs, recs, &domain, ns, &slabs, par, out, up, &mut sums, r,
                )
            }
            (false, grad) => {
                let r = grad.then_some(&mut rates);
                gathered::<CubicSpline>(&inputs, recs, &domain, ns, par, out, &mut upper, r)
            }
        };
        let rows = (0..n)
            .map(|i| std::array::from_fn(|k| if k < 7 { o[k][i] } else { rates[i] }))
            .collect();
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
        let mut p = solved_box();
        let mut next = crate::test_rng::uniform(0x2545_f491_4f6c_dd1e);
        for h in &mut p.h {
            let u = next();
            *h *= if u < 0.9 {
                1.0 + 1e-7 * (u - 0.45)
            } else {
                0.85 + 3.0 * (u - 0.9)
            };
        }
        p
    }

    /// The 16^3 jittered lattice of [`predicted_box`] with its h solved.
    fn solved_box() -> Particles {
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
            p.vx[i] = next() - 0.5;
            p.vy[i] = next() - 0.5;
            p.vz[i] = next() - 0.5;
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
        wide
    }

    /// Each pair taken once in the first iteration gives every particle the gather's h, rho,
    /// Omega, div v and curl v to rounding, the same iterations and the same particles
    /// unsettled, and the same upper lists for the force.
    #[test]
    fn pairs_once_equal_the_gather_to_rounding() {
        pairs_once_equal_the_gather(false);
    }

    /// With the Cullen & Dehnen gradients too: div v, curl v (from grad v) and D(div v)/Dt
    /// (from grad a and grad v) equal the gather's to rounding.
    #[test]
    fn pairs_once_with_gradients_equal_the_gather_to_rounding() {
        pairs_once_equal_the_gather(true);
    }

    fn pairs_once_equal_the_gather(grad: bool) {
        let mut p = predicted_box();
        if grad {
            // Accelerations for the gradient sums: a smooth field plus noise.
            let mut next = crate::test_rng::uniform(0x9e37_79b9_7f4a_7c15);
            for a in 0..p.len() {
                p.ax[a] = (6.0 * p.y[a]).sin() + 0.3 * (next() - 0.5);
                p.ay[a] = (6.0 * p.z[a]).cos() + 0.3 * (next() - 0.5);
                p.az[a] = p.x[a] * p.y[a] + 0.3 * (next() - 0.5);
            }
        }
        let (ns, recs) = prepared(&mut p);
        let pair = run_with(true, grad, PAR, &p, &ns, &recs);
        let gath = run_with(false, grad, PAR, &p, &ns, &recs);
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
        // D(div v)/Dt only with the gradients (NaN in both runs otherwise).
        for k in 0..if grad { 8 } else { 7 } {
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

    /// Where nothing reads curl v, the first iteration sums without it: h, rho, Omega and div v
    /// come out bit for bit as with it (the sums are separate accumulators), and the curl arrays
    /// are neither needed nor written.
    #[test]
    fn pairs_without_curl_give_the_same_bits_for_the_rest() {
        let p = predicted_box();
        let mut q = p.clone();
        let (ns, recs) = prepared(&mut q);
        let with = run(true, &q, &ns, &recs);
        let n = q.len();
        let mut o: [Vec<f64>; 4] = std::array::from_fn(|_| vec![f64::NAN; n]);
        let [h, rho, omega, divv] = &mut o;
        let out = Outputs {
            h,
            rho,
            omega,
            divv,
            curl: None,
        };
        let inputs = Inputs {
            h: &q.h,
            m: &q.m,
            a: [&q.ax, &q.ay, &q.az],
        };
        let slabs = ns.slabs().expect("the box is big enough for slabs");
        let (mut sums, mut upper) = (vec![KernelSums::default(); n], UpperLists::default());
        let domain = PeriodicBox::cube(1.0);
        let solved = solve::<CubicSpline, _>(
            &inputs, &recs, &domain, &ns, &slabs, PAR, out, &mut upper, &mut sums, None,
        );
        assert_eq!(solved.iterations, with.solved.iterations);
        let mut settled = 0;
        for (a, row) in with.rows.iter().enumerate() {
            for (k, without) in o.iter().enumerate() {
                assert_eq!(
                    without[a].to_bits(),
                    row[k].to_bits(),
                    "particle {a}, quantity {k}"
                );
            }
            settled += usize::from(!row[0].is_nan());
        }
        assert!(settled > n / 2, "{settled} of {n} settled");
    }

    /// A particle settled on its first Newton-Raphson step takes the step's h, not the one its
    /// sums were taken at: its Omega, carried over to that h by dOmega/dh, must be the converged
    /// solve's to second order in the step, on both the pairwise and the gather path.
    #[test]
    fn omega_is_the_accepted_h_s() {
        let mut p = solved_box();
        let tight = Params {
            tolerance: 1e-13,
            ..PAR
        };
        let (ns, recs) = prepared(&mut p);
        let converged = run_with(false, false, tight, &p, &ns, &recs);
        assert!(converged.solved.unsettled.is_empty());
        // Every h off its root by 3e-5 relative either way: within the tolerance (1e-4), so
        // each settles on the first step, 3e-5 from where its sums were taken.
        let mut next = crate::test_rng::uniform(0x5851_f42d_4c95_7f2d);
        for (h, row) in p.h.iter_mut().zip(&converged.rows) {
            *h = row[0] * (1.0 + 3e-5 * (2.0 * next() - 1.0));
        }
        let (ns, recs) = prepared(&mut p);
        for pairwise in [true, false] {
            let run = run_with(pairwise, false, PAR, &p, &ns, &recs);
            assert_eq!(
                run.solved.iterations,
                p.len() as u64,
                "all on the first step"
            );
            let err = |k: usize| {
                run.rows
                    .iter()
                    .zip(&converged.rows)
                    .map(|(r, c)| (r[k] - c[k]).abs() / c[k])
                    .fold(0.0, f64::max)
            };
            // h is the Newton step's, off the root by the step squared (2e-9 measured).
            // Omega at the h its sums were taken at is off by 3e-5 dln Omega/dln h (1.8e-5
            // here, measured); carried over to the accepted h, by 4e-9: 1e-7 is 25x above the
            // one and 180x below the other.
            assert!(err(0) < 1e-8, "h: {:e} (pairwise: {pairwise})", err(0));
            assert!(err(2) < 1e-7, "Omega: {:e} (pairwise: {pairwise})", err(2));
        }
    }
}
