//! The force with each pair evaluated once for both particles: slab by slab of the sorted
//! particles (`Slabs`), a particle's terms from its higher-index neighbours summed on lanes and
//! the neighbours' terms added to their outputs; the slabs of one phase never write one particle,
//! and the phases run in order (`Slabs::run`), so every output receives its terms in one fixed
//! order.

use super::{block, Acc, AvParams, Back, Block, ForceOut};
use crate::domain::PeriodicBox;
use crate::kernel::Kernel;
use crate::pairs::lanes;
use crate::pairs::neighbours::{NeighbourSearch, Slabs};
use crate::pairs::record::Record;
use crate::pairs::scatter::Scatter;
use crate::pairs::simd::{self, Isa};
use crate::pairs::upper::{self, UpperLists};

simd::dispatch! {
    /// Slab `s`'s pairs, on the best path the CPU has.
    pub(super) fn slab_of<K: Kernel; const PHYSICAL: bool, const ENERGY: bool>(
        domain: &PeriodicBox,
        ns: &NeighbourSearch,
        upper: &UpperLists,
        recs: &[Record],
        av: AvParams,
        slabs: &Slabs,
        s: usize,
        out: Scatter<'_, ForceOut>,
    ) => slab
}

/// Every pair (a, b) with a in slab `s` and b > a, once: a's terms summed on lanes, b's added to
/// its output as each block is done, in list order. Every output element thus receives its terms
/// in an order fixed by the slabs and phases, not by the threads.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn slab<K: Kernel, I: Isa, const PHYSICAL: bool, const ENERGY: bool>(
    isa: I,
    domain: &PeriodicBox,
    ns: &NeighbourSearch,
    upper: &UpperLists,
    recs: &[Record],
    av: AvParams,
    slabs: &Slabs,
    s: usize,
    out: Scatter<'_, ForceOut>,
) {
    let mut out = out.slab(slabs, s);
    let (mut blk, mut back) = (Block::default(), Back::default());
    let mut pieces = upper.pieces(ns, slabs.ranges[s].clone());
    while let Some(piece) = pieces.next_piece() {
        for a in piece.particles.clone() {
            let list = piece.of(a);
            let fa = recs[a];
            let mut acc = Acc::default();
            for (idx, count) in upper::blocks(a, list) {
                let idx = &idx;
                blk.gather::<I, PHYSICAL, true>(isa, recs, idx);
                // Padding lanes: the particle itself at zero mass adds zero, and is not scattered.
                blk.m[count..].fill(0.0);
                block::<K, PHYSICAL, ENERGY, true>(domain, &fa, &blk, av, &mut acc, &mut back);
                for (l, &b) in idx[..count].iter().enumerate() {
                    let o = out.get(b as usize);
                    o.a[0] += back.fx[l];
                    o.a[1] += back.fy[l];
                    o.a[2] += back.fz[l];
                    if ENERGY {
                        o.dudt += back.dudt[l];
                    }
                    o.vsig = lanes::max2(o.vsig, back.vsig[l]);
                }
            }
            let o = out.get(a);
            o.a[0] += lanes::sum(&acc.fx);
            o.a[1] += lanes::sum(&acc.fy);
            o.a[2] += lanes::sum(&acc.fz);
            if ENERGY {
                o.dudt += lanes::sum(&acc.dudt);
            }
            o.vsig = lanes::max2(o.vsig, lanes::max(&acc.vsig));
        }
    }
}
