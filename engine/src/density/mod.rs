//! Grad-h density (Springel & Hernquist 2002; Price 2012 JCP): rho_a = sum_b m_b W(r_ab, h_a) with
//! h_a = eta (m_a / rho_a)^(1/3), solved per particle by Newton-Raphson (step clamped to
//! [0.8 h, 1.2 h], Phantom's `dens.F90`) with a bisection fallback. The same loop gives Omega, the
//! velocity divergence and the curl (from the predicted velocity), which the switches need.
//!
//! With the Cullen & Dehnen switch the matrix-corrected gradients are summed in the same loop as
//! a particle's first iteration (sharing its separations and kernel derivatives), at the predicted
//! h: like Phantom's, which takes them at the last iterate's h, any h near the converged one gives
//! a consistent estimate, exact for linear fields. div v and curl v then come from them.
//!
//! Each particle's solve reads only positions and its own h, so particles are independent and the
//! result does not depend on the thread count.

use crate::domain::PeriodicBox;
use crate::gradients::{GradientLanes, GradientSums, Gradients};
use crate::kernel::Kernel;
use crate::pairs::lanes::{self, Lanes, LANES};
use crate::pairs::neighbours::{ChunkList, NeighbourSearch};
use crate::pairs::outputs::SharedOutputs;
use crate::pairs::record::{gather_groups, Record};
use crate::pairs::simd::{self, Isa};
use crate::pairs::upper::{Slot, UpperLists, ROOM_PARTICLES};
use rayon::iter::Either;
use rayon::prelude::*;
use zerocopy::{FromBytes, IntoBytes, KnownLayout};

mod pairwise;

/// Result of one particle's solve.
#[derive(Clone, Copy, Debug, Default)]
struct DensityOut {
    pub h: f64,
    pub rho: f64,
    pub omega: f64,
    pub divv: f64,
    pub curl: [f64; 3],
    /// Iterations used (NR + bisection).
    pub iterations: u32,
    pub status: Status,
}

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) enum Status {
    #[default]
    Converged,
    /// h wants to exceed the search smoothing length: rebuild lists with this hs.
    NeedsSearch(f64),
    /// Neither Newton-Raphson nor bisection converged; residual at the last h.
    Failed { residual: f64 },
}

/// Solver parameters.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Params {
    pub eta: f64,
    pub tolerance: f64,
    pub max_iterations: u32,
}

/// Kernel sums of particle `a` at smoothing length `h`.
struct Sums {
    rho: f64,
    /// sum m dW/dh.
    gradh: f64,
    /// sum m d^2W/dh^2, for Omega at the accepted h.
    dgradh: f64,
    div: f64,
    curl: [f64; 3],
}

/// One block of a particle's neighbours: separations, distances, predicted velocities relative
/// to it, masses (zero in padding lanes).
#[derive(Clone, Copy, Default)]
pub(crate) struct Block {
    dx: Lanes,
    dy: Lanes,
    dz: Lanes,
    r: Lanes,
    /// 1 / r (coincident particles contribute nothing: w'(0) = 0).
    rinv: Lanes,
    vx: Lanes,
    vy: Lanes,
    vz: Lanes,
    m: Lanes,
}

impl Block {
    /// Load neighbours `idx` of `a` from their records, then separations and distances on
    /// packed lanes.
    #[inline(always)]
    fn fill<I: Isa>(
        &mut self,
        isa: I,
        recs: &[Record],
        domain: &PeriodicBox,
        a: usize,
        idx: &[u32; LANES],
    ) {
        // The record's hinv lands in `r`, overwritten below.
        gather_groups::<I, 2>(
            isa,
            recs,
            idx,
            [
                [&mut self.dx, &mut self.dy, &mut self.dz, &mut self.vx],
                [&mut self.vy, &mut self.vz, &mut self.r, &mut self.m],
            ],
        );
        let sa = &recs[a];
        for l in 0..LANES {
            let dx = domain.sep(0, sa.x, self.dx[l]);
            let dy = domain.sep(1, sa.y, self.dy[l]);
            let dz = domain.sep(2, sa.z, self.dz[l]);
            let (r, rinv) = lanes::distance(dx * dx + dy * dy + dz * dz);
            self.dx[l] = dx;
            self.dy[l] = dy;
            self.dz[l] = dz;
            self.r[l] = r;
            self.rinv[l] = rinv;
            self.vx[l] = sa.vx - self.vx[l];
            self.vy[l] = sa.vy - self.vy[l];
            self.vz[l] = sa.vz - self.vz[l];
        }
    }
}

/// The accelerations of neighbours `idx` relative to `a`'s, for the gradient sums, per axis.
#[inline(always)]
fn accelerations(acc: [&[f64]; 3], a: usize, idx: &[u32; LANES]) -> [Lanes; 3] {
    let mut d = [[0.0; LANES]; 3];
    for (l, &b) in idx.iter().enumerate() {
        let b = b as usize;
        for (d, acc) in d.iter_mut().zip(acc) {
            d[l] = acc[a] - acc[b];
        }
    }
    d
}

/// The neighbours of one particle, gathered once per solve: every Newton-Raphson or bisection
/// iteration then re-reads them from cache, with the square roots already taken.
#[derive(Default)]
pub(crate) struct Gathered {
    blocks: Vec<Block>,
    /// Their accelerations relative to the particle's, block by block (only where the gradients
    /// are summed: kept apart so the other solves gather smaller blocks).
    accelerations: Vec<[Lanes; 3]>,
    /// The particle they are the neighbours of (its own acceleration, for the gradient sums).
    a: usize,
}

impl Gathered {
    #[inline(always)]
    fn gather<I: Isa>(
        &mut self,
        isa: I,
        recs: &[Record],
        domain: &PeriodicBox,
        nb: &[u32],
        a: usize,
        accelerations: Option<[&[f64]; 3]>,
    ) {
        let (full, rest) = nb.as_chunks::<LANES>();
        self.blocks
            .resize(full.len() + usize::from(!rest.is_empty()), Block::default());
        self.a = a;
        self.accelerations.clear();
        for (blk, idx) in self.blocks.iter_mut().zip(full) {
            blk.fill(isa, recs, domain, a, idx);
            if let Some(acc) = accelerations {
                self.accelerations.push(self::accelerations(acc, a, idx));
            }
        }
        if !rest.is_empty() {
            // Padding lanes hold the particle itself at zero mass, so they add exactly zero.
            let mut idx = [a as u32; LANES];
            idx[..rest.len()].copy_from_slice(rest);
            let blk = &mut self.blocks[full.len()];
            blk.fill(isa, recs, domain, a, &idx);
            if let Some(acc) = accelerations {
                self.accelerations.push(self::accelerations(acc, a, &idx));
            }
            blk.m[rest.len()..].fill(0.0);
        }
    }

    /// The matrix-corrected gradient sums at `hinv`, on the blocks' lanes (the accelerations
    /// must have been gathered, [`gather`](Self::gather) with `accelerations`).
    #[inline(always)]
    fn gradient_sums<K: Kernel>(&self, hinv: f64) -> GradientSums {
        let mut g = GradientLanes::default();
        for (blk, aab) in self.blocks.iter().zip(&self.accelerations) {
            let mut f = [0.0; LANES];
            for (l, f) in f.iter_mut().enumerate() {
                *f = blk.m[l] * K::dw_dq(blk.r[l] * hinv) * blk.rinv[l];
            }
            g.add(
                &f,
                [&blk.dx, &blk.dy, &blk.dz],
                [&blk.vx, &blk.vy, &blk.vz],
                [&aab[0], &aab[1], &aab[2]],
            );
        }
        g.sum()
    }
}

/// `VEL`: also sum div v and curl v (not needed when the gradients give them).
#[inline(always)]
fn sums<K: Kernel, const VEL: bool>(nbs: &Gathered, ma: f64, h: f64) -> Sums {
    let hinv = 1.0 / h;
    let mut s = LaneSums::default();
    for blk in &nbs.blocks {
        for l in 0..LANES {
            // No support test: the kernels are zero beyond their support, and a branch-free
            // loop is faster than skipping the few listed pairs outside it.
            let q = blk.r[l] * hinv;
            let w = K::w(q);
            let dw = K::dw_dq(q);
            let mb = blk.m[l];
            s.rho[l] += mb * w;
            s.gradh[l] -= mb * (3.0 * w + q * dw);
            s.dgradh[l] += mb * curvature::<K>(q, w, dw);
            if VEL {
                // v_ab . r_ab / r * w'(q), and r_ab x v_ab / r * w'(q) (d_j v^i = -1/(Omega
                // rho) sum m v_ab^i d_j W, so curl_x = d_y v^z - d_z v^y takes v^z dy - v^y dz).
                let f = mb * dw * blk.rinv[l];
                let (dx, dy, dz) = (blk.dx[l], blk.dy[l], blk.dz[l]);
                let (vx, vy, vz) = (blk.vx[l], blk.vy[l], blk.vz[l]);
                s.div[l] += f * (vx * dx + vy * dy + vz * dz);
                s.curl[0][l] += f * (vz * dy - vy * dz);
                s.curl[1][l] += f * (vx * dz - vz * dx);
                s.curl[2][l] += f * (vy * dx - vx * dy);
            }
        }
    }
    let raw = s.sum();
    raw.normalised::<K>(ma, hinv)
}

/// h^5 d^2/dh^2 [w(r / h) / h^3] at q = r / h, from w(q) and w'(q): 12 w + 8 q w' + q^2 w''.
#[inline(always)]
fn curvature<K: Kernel>(q: f64, w: f64, dw: f64) -> f64 {
    12.0 * w + q * (8.0 * dw + q * K::d2w_dq2(q))
}

/// A particle's kernel sums over its neighbours before the normalisation and the self term:
/// sum m_b w(q), -sum m_b (3 w + q w'), sum m_b (12 w + 8 q w' + q^2 w'') (from which the
/// accepted h's Omega), and the w'/r-weighted div v and curl v sums. Only f64s,
/// so a view of the loops' shared output buffer ([`crate::pairs::outputs`]) may hold them.
#[derive(Clone, Copy, Debug, Default, FromBytes, IntoBytes, KnownLayout)]
#[repr(C)]
pub(crate) struct RawSums {
    rho: f64,
    gradh: f64,
    dgradh: f64,
    div: f64,
    curl: [f64; 3],
}

impl RawSums {
    /// The sums of a particle of mass `ma` at 1 / h = `hinv`, with its own term.
    #[inline(always)]
    fn normalised<K: Kernel>(&self, ma: f64, hinv: f64) -> Sums {
        let w0 = K::w(0.0);
        let c = K::NORM_3D;
        let h3 = hinv * hinv * hinv;
        let ch4 = c * h3 * hinv;
        Sums {
            rho: c * (self.rho + ma * w0) * h3,
            gradh: c * (self.gradh - 3.0 * ma * w0) * h3 * hinv,
            dgradh: c * (self.dgradh + 12.0 * ma * w0) * h3 * hinv * hinv,
            div: self.div * ch4,
            curl: [self.curl[0] * ch4, self.curl[1] * ch4, self.curl[2] * ch4],
        }
    }
}

/// Per-lane sums: a particle's own (the gather's, or the pairwise loop's), or what one block of
/// the pairwise loop adds to its neighbours.
#[derive(Clone, Copy, Default)]
struct LaneSums {
    rho: Lanes,
    gradh: Lanes,
    dgradh: Lanes,
    div: Lanes,
    curl: [Lanes; 3],
}

impl LaneSums {
    /// Lane `l`'s terms (what one block adds to its `l`-th neighbour).
    #[inline(always)]
    fn lane(&self, l: usize) -> RawSums {
        RawSums {
            rho: self.rho[l],
            gradh: self.gradh[l],
            dgradh: self.dgradh[l],
            div: self.div[l],
            curl: self.curl.each_ref().map(|c| c[l]),
        }
    }

    /// The lanes summed (a particle's own sums).
    #[inline(always)]
    fn sum(&self) -> RawSums {
        RawSums {
            rho: lanes::sum(&self.rho),
            gradh: lanes::sum(&self.gradh),
            dgradh: lanes::sum(&self.dgradh),
            div: lanes::sum(&self.div),
            curl: self.curl.each_ref().map(lanes::sum),
        }
    }
}

/// One Newton-Raphson step on rho_sum(h) = m (eta / h)^3 from the sums `s` at `h`, where the
/// constraint's density is `rho_h`: Omega there and the next h, clamped to [0.8 h, 1.2 h].
#[inline(always)]
fn newton(s: &Sums, h: f64, rho_h: f64) -> (f64, f64) {
    let dhdrho = -h / (3.0 * rho_h);
    let omega = 1.0 - dhdrho * s.gradh;
    let hnew = (h - (rho_h - s.rho) * dhdrho / omega).clamp(0.8 * h, 1.2 * h);
    (omega, hnew)
}

/// Omega at `hnew` to first order, from the sums `s` and Omega at `h` (where the constraint's
/// density is `rho_h`): Omega = 1 + h^4 sum m dW/dh / (3 m eta^3), so
/// dOmega/dh = (4 sum m dW/dh + h sum m d^2W/dh^2) / (3 rho_h). The accepted h is the Newton
/// step's, not the one the sums were taken at; Omega taken as it is would be off by the step's
/// relative size (up to the tolerance) times dln Omega/dln h, with the sign of the predictor's
/// error: a systematic error in every force, which an inviscid box shows as an energy drift.
#[inline(always)]
fn omega_at(s: &Sums, h: f64, rho_h: f64, omega: f64, hnew: f64) -> f64 {
    omega + (hnew - h) * (4.0 * s.gradh + h * s.dgradh) / (3.0 * rho_h)
}

/// Whether the step from `h` to `hnew` (with `omega`) settles the solve at the tolerance.
#[inline(always)]
fn settled(h: f64, hnew: f64, omega: f64, tolerance: f64) -> bool {
    omega > 0.0 && ((hnew - h) / h).abs() < tolerance
}

/// The accepted state. Like Phantom, rho is the density of the constraint at the accepted h,
/// rho = m (eta / h)^3, so h and rho are exactly consistent (what the grad-h equations, and energy
/// conservation, assume); after a Newton step from a sum within the tolerance it equals the SPH sum
/// to second order in the tolerance.
/// With `grad`, div v and curl v are taken from the gradients instead of the sums.
fn finish(
    s: &Sums,
    h: f64,
    rho: f64,
    omega: f64,
    iterations: u32,
    grad: Option<&Gradients>,
) -> DensityOut {
    let f = -1.0 / (omega * rho);
    let (divv, curl) = match grad {
        Some(g) => (g.divv(), g.curl()),
        None => (f * s.div, [f * s.curl[0], f * s.curl[1], f * s.curl[2]]),
    };
    DensityOut {
        h,
        rho,
        omega,
        divv,
        curl,
        iterations,
        status: Status::Converged,
    }
}

/// Solve particle `a` of mass `ma` (its neighbours gathered in `nbs`) starting from `h0`, with
/// neighbour lists valid up to `hs`. With `rate`, the gradients are summed at `h0`: div v and
/// curl v come from them, and D(div v)/Dt is written to `rate`.
#[inline(always)]
fn solve_one<K: Kernel, const VEL: bool>(
    ma: f64,
    nbs: &Gathered,
    h0: f64,
    hs: f64,
    par: Params,
    mut rate: Option<&mut f64>,
) -> DensityOut {
    let mut grad: Option<Gradients> = None;
    let eta3 = par.eta * par.eta * par.eta;
    let rho_of_h = |h: f64| ma * eta3 / (h * h * h);
    let mut h = h0;
    let mut it = 0;
    while it < par.max_iterations {
        it += 1;
        if h > hs {
            return needs_search(h);
        }
        let s = sums::<K, VEL>(nbs, ma, h);
        let rho_h = rho_of_h(h);
        let (omega, hnew) = newton(&s, h, rho_h);
        if it == 1 {
            if let Some(rate) = rate.take() {
                // The standard estimator's 1 / (Omega rho) where R is degenerate.
                let hinv = 1.0 / h;
                let scale = K::NORM_3D * hinv * hinv * hinv * hinv / (omega * rho_h);
                let g = nbs.gradient_sums::<K>(hinv).finish(scale);
                *rate = g.ddivv_dt();
                grad = Some(g);
            }
        }
        if settled(h, hnew, omega, par.tolerance) {
            if hnew > hs {
                return needs_search(hnew);
            }
            let omega = omega_at(&s, h, rho_h, omega, hnew);
            return finish(&s, hnew, rho_of_h(hnew), omega, it, grad.as_ref());
        }
        if omega <= 0.0 || !hnew.is_finite() {
            break;
        }
        h = hnew;
    }
    let mut out = bisect::<K, VEL>(nbs, ma, h0, hs, par, it);
    if let Some(g) = grad.filter(|_| out.status == Status::Converged) {
        out.divv = g.divv();
        out.curl = g.curl();
    }
    out
}

fn needs_search(h: f64) -> DensityOut {
    DensityOut {
        status: Status::NeedsSearch(h * 1.1),
        h,
        ..Default::default()
    }
}

/// Bisection on f(h) = rho_sum(h) - rho(h) over [h0/2, 2 h0]; f rises through its root.
fn bisect<K: Kernel, const VEL: bool>(
    nbs: &Gathered,
    ma: f64,
    h0: f64,
    hs: f64,
    par: Params,
    mut it: u32,
) -> DensityOut {
    let eta3 = par.eta * par.eta * par.eta;
    let resid = |h: f64| {
        let s = sums::<K, VEL>(nbs, ma, h);
        let rho_h = ma * eta3 / (h * h * h);
        ((s.rho - rho_h) / rho_h, s)
    };
    let (mut lo, mut hi) = (0.5 * h0, 2.0 * h0);
    if hi > hs {
        return needs_search(hi);
    }
    let (flo, _) = resid(lo);
    let (fhi, _) = resid(hi);
    it += 2;
    if !(flo < 0.0 && fhi > 0.0) {
        let residual = if flo >= 0.0 { flo } else { fhi };
        return failed(h0, it, residual);
    }
    let max_bisect = 60;
    for _ in 0..max_bisect {
        let mid = 0.5 * (lo + hi);
        let (f, s) = resid(mid);
        it += 1;
        if f < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
        if (hi - lo) / mid < par.tolerance {
            let rho_h = ma * eta3 / (mid * mid * mid);
            let omega = 1.0 + mid / (3.0 * rho_h) * s.gradh;
            if omega > 0.0 {
                return finish(&s, mid, rho_h, omega, it, None);
            }
            return failed(mid, it, f);
        }
    }
    failed(0.5 * (lo + hi), it, f64::NAN)
}

fn failed(h: f64, iterations: u32, residual: f64) -> DensityOut {
    DensityOut {
        h,
        iterations,
        status: Status::Failed { residual },
        ..Default::default()
    }
}

/// What the solve reads besides the pair records: each particle's starting (predicted) h and its
/// mass, and the accelerations (Cullen & Dehnen's gradients take their differences).
pub(crate) struct Inputs<'a> {
    pub h: &'a [f64],
    pub m: &'a [f64],
    pub a: [&'a [f64]; 3],
}

/// Where the solve writes a settled particle's result: the solved h apart from the particles'
/// (their predicted h starts the next pass, should the lists need a rebuild: the same start as
/// the first pass), rho, Omega, div v and curl v straight into the particles' own arrays, which
/// the solve does not read. No per-particle result array: that was 80 bytes a particle. No curl
/// v where nothing reads it (`curl` None): the first iteration's pairs then do not sum it.
pub(crate) struct Outputs<'a> {
    pub h: &'a mut [f64],
    pub rho: &'a mut [f64],
    pub omega: &'a mut [f64],
    pub divv: &'a mut [f64],
    pub curl: Option<[&'a mut [f64]; 3]>,
}

impl<'a> Outputs<'a> {
    /// The outputs of each group of `size` particles, in order.
    fn par_chunks(self, size: usize) -> impl IndexedParallelIterator<Item = Outputs<'a>> {
        let Outputs {
            h,
            rho,
            omega,
            divv,
            curl,
        } = self;
        let curl = match curl {
            Some([cx, cy, cz]) => Either::Left(
                (
                    cx.par_chunks_mut(size),
                    cy.par_chunks_mut(size),
                    cz.par_chunks_mut(size),
                )
                    .into_par_iter()
                    .map(|(cx, cy, cz)| Some([cx, cy, cz])),
            ),
            None => Either::Right((0..h.len().div_ceil(size)).into_par_iter().map(|_| None)),
        };
        (
            h.par_chunks_mut(size),
            rho.par_chunks_mut(size),
            omega.par_chunks_mut(size),
            divv.par_chunks_mut(size),
            curl,
        )
            .into_par_iter()
            .map(|(h, rho, omega, divv, curl)| Outputs {
                h,
                rho,
                omega,
                divv,
                curl,
            })
    }

    #[inline(always)]
    fn set(&mut self, i: usize, d: &DensityOut) {
        self.h[i] = d.h;
        self.rho[i] = d.rho;
        self.omega[i] = d.omega;
        self.divv[i] = d.divv;
        if let Some(curl) = &mut self.curl {
            for (c, &v) in curl.iter_mut().zip(&d.curl) {
                c[i] = v;
            }
        }
    }
}

/// A particle the solve did not settle (nothing of it was written).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Unsettled {
    /// Its index in the sorted particles.
    pub index: usize,
    /// The last h it tried.
    pub h: f64,
    pub iterations: u32,
    pub status: Status,
}

/// What one solve did: its iterations (integers, so their sum is exact in any order) and the
/// particles it did not settle, in index order.
#[derive(Clone, Debug, Default)]
pub(crate) struct Solved {
    /// The most iterations (Newton-Raphson and bisection) of any particle.
    pub max_iterations: u32,
    /// Iterations summed over the particles.
    pub iterations: u64,
    pub unsettled: Vec<Unsettled>,
}

impl Solved {
    #[inline(always)]
    fn count(&mut self, index: usize, d: &DensityOut) {
        self.max_iterations = self.max_iterations.max(d.iterations);
        self.iterations += u64::from(d.iterations);
        if d.status != Status::Converged {
            self.unsettled.push(Unsettled {
                index,
                h: d.h,
                iterations: d.iterations,
                status: d.status,
            });
        }
    }

    /// `later`'s particles follow this one's.
    fn then(mut self, later: Solved) -> Solved {
        self.max_iterations = self.max_iterations.max(later.max_iterations);
        self.iterations += later.iterations;
        self.unsettled.extend(later.unsettled);
        self
    }
}

/// Solve every particle, starting from `inputs.h`, into `out`, on the lists of `ns` (built here a
/// chunk at a time), keeping each particle's neighbours of higher index in `upper` for the force;
/// with `rates`, also the matrix-corrected gradients at each predicted h, which then give div v
/// and curl v, and D(div v)/Dt into `rates`. Where the grid has slabs, the first iteration takes
/// each pair once ([`pairwise`], its sums, with or without the gradients', in a view of `sums`);
/// the records' hinv must then be the predicted h's.
#[allow(clippy::too_many_arguments)]
pub(crate) fn solve<K: Kernel>(
    inputs: &Inputs<'_>,
    recs: &[Record],
    domain: &PeriodicBox,
    ns: &NeighbourSearch,
    par: Params,
    out: Outputs<'_>,
    upper: &mut UpperLists,
    rates: Option<&mut Vec<f64>>,
    sums: &mut SharedOutputs,
) -> Solved {
    let n = inputs.h.len();
    if let Some(slabs) = ns.slabs() {
        return match rates {
            None if out.curl.is_some() => {
                let sums = sums.view::<RawSums>(n);
                pairwise::solve::<K, _>(
                    inputs, recs, domain, ns, &slabs, par, out, upper, sums, None,
                )
            }
            None => {
                let sums = sums.view::<pairwise::KernelSums>(n);
                pairwise::solve::<K, _>(
                    inputs, recs, domain, ns, &slabs, par, out, upper, sums, None,
                )
            }
            Some(rates) => {
                rates.resize(n, 0.0);
                let sums = sums.view::<pairwise::WithGradients>(n);
                let rates = Some(&mut rates[..]);
                pairwise::solve::<K, _>(
                    inputs, recs, domain, ns, &slabs, par, out, upper, sums, rates,
                )
            }
        };
    }
    gathered::<K>(inputs, recs, domain, ns, par, out, upper, rates)
}

/// [`solve`] with each particle gathering over its full list at every iteration.
#[allow(clippy::too_many_arguments)]
fn gathered<K: Kernel>(
    inputs: &Inputs<'_>,
    recs: &[Record],
    domain: &PeriodicBox,
    ns: &NeighbourSearch,
    par: Params,
    out: Outputs<'_>,
    upper: &mut UpperLists,
    mut rates: Option<&mut Vec<f64>>,
) -> Solved {
    let scratch = || (Gathered::default(), <[ChunkList; 2]>::default());
    if let Some(rates) = rates.as_deref_mut() {
        rates.resize(inputs.h.len(), 0.0);
    }
    // Per group of the lists' rooms, in order: the unsettled particles come out in index order.
    let solved: Vec<Solved> = upper.fill(ns, |slots| {
        let chunks = out.par_chunks(ROOM_PARTICLES).zip(slots).enumerate();
        match rates {
            None => chunks
                .map_init(scratch, |(nbs, scratch), (g, (out, up))| {
                    let mut s = Solved::default();
                    let start = g * ROOM_PARTICLES;
                    let lists = Lists { ns, scratch, up };
                    chunk_of::<K, true>(
                        inputs, recs, domain, lists, par, start, out, None, nbs, &mut s,
                    );
                    s
                })
                .collect(),
            Some(rates) => chunks
                .zip(rates.par_chunks_mut(ROOM_PARTICLES))
                .map_init(scratch, |(nbs, scratch), ((g, (out, up)), rates)| {
                    let mut s = Solved::default();
                    let start = g * ROOM_PARTICLES;
                    let lists = Lists { ns, scratch, up };
                    chunk_of::<K, false>(
                        inputs,
                        recs,
                        domain,
                        lists,
                        par,
                        start,
                        out,
                        Some(rates),
                        nbs,
                        &mut s,
                    );
                    s
                })
                .collect(),
        }
    });
    solved.into_iter().fold(Solved::default(), Solved::then)
}

/// One group's lists (a room of the kept lists): the search that builds them, the scratch the
/// full and the upper lists go into, and the group's slot of the upper lists the solve keeps.
struct Lists<'a> {
    ns: &'a NeighbourSearch,
    scratch: &'a mut [ChunkList; 2],
    up: Slot<'a>,
}

simd::dispatch! {
    /// Solve particles `start..start + out.h.len()` (with `rates`, their D(div v)/Dt too), on the
    /// best path the CPU has, counting them into `solved`.
    fn chunk_of<K: Kernel; const VEL: bool>(
        inputs: &Inputs<'_>,
        recs: &[Record],
        domain: &PeriodicBox,
        lists: Lists<'_>,
        par: Params,
        start: usize,
        out: Outputs<'_>,
        rates: Option<&mut [f64]>,
        nbs: &mut Gathered,
        solved: &mut Solved,
    ) => chunk
}

#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn chunk<K: Kernel, I: Isa, const VEL: bool>(
    isa: I,
    inputs: &Inputs<'_>,
    recs: &[Record],
    domain: &PeriodicBox,
    lists: Lists<'_>,
    par: Params,
    start: usize,
    mut out: Outputs<'_>,
    mut rates: Option<&mut [f64]>,
    nbs: &mut Gathered,
    solved: &mut Solved,
) {
    let Lists {
        ns,
        scratch,
        mut up,
    } = lists;
    let [list, upper] = scratch;
    let count = out.h.len();
    // Out of line, on its own dispatch: inlined into this loop the stencil scan loses its
    // registers (2.2x its instructions with the C&D switch, measured by callgrind).
    ns.lists(start, start + count, list);
    upper.clear();
    let hs = ns.hs();
    for i in 0..count {
        let a = start + i;
        let nb = list.of(i);
        upper.push_upper(a, nb);
        // The accelerations only where the gradients are summed (`VEL` off).
        nbs.gather(isa, recs, domain, nb, a, (!VEL).then_some(inputs.a));
        let rate = rates.as_deref_mut().map(|r| &mut r[i]);
        let d = solve_one::<K, VEL>(inputs.m[a], nbs, inputs.h[a], hs[a], par, rate);
        solved.count(a, &d);
        if d.status == Status::Converged {
            out.set(i, &d);
        }
    }
    up.store(upper);
}
