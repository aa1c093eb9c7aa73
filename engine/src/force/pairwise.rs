//! The force with each pair evaluated once for both particles: slab by slab of the sorted
//! particles (`Slabs`), a particle's terms from its higher-index neighbours summed on lanes and
//! the neighbours' terms added to their outputs; the slabs of one phase never write one particle,
//! and the phases run in order, so every output receives its terms in one fixed order.

use super::{block, Acc, AvParams, Back, Block, ForceOut};
use crate::domain::PeriodicBox;
use crate::kernel::Kernel;
use crate::pairs::lanes::{self, LANES};
use crate::pairs::neighbours::{Slabs, UpperLists};
use crate::pairs::record::Record;
use crate::pairs::simd::{self, Isa};

/// The force outputs, written from several slabs at once: each slab of a phase writes only its
/// own and its successor's particles (and the first slab the last's), which no other slab of
/// the phase writes, so no element is written from two threads.
#[derive(Clone, Copy)]
pub(super) struct Shared {
    ptr: *mut ForceOut,
    len: usize,
}

// SAFETY: shared between the slabs of one phase, which write disjoint elements (above); the
// phases are separated by rayon's joins.
#[allow(unsafe_code)]
unsafe impl Send for Shared {}
#[allow(unsafe_code)]
unsafe impl Sync for Shared {}

impl Shared {
    pub(super) fn new(out: &mut [ForceOut]) -> Shared {
        Shared {
            ptr: out.as_mut_ptr(),
            len: out.len(),
        }
    }

    /// Element `i`. Only a slab that owns `i` in its phase may call this (checked by the
    /// caller, [`Owned::check`]).
    #[inline(always)]
    #[allow(clippy::mut_from_ref)]
    fn get(&self, i: usize) -> &mut ForceOut {
        assert!(i < self.len);
        // SAFETY: in bounds; no other thread holds element i during this phase (it belongs to
        // the calling slab), and the reference lives only for one update.
        #[allow(unsafe_code)]
        unsafe {
            &mut *self.ptr.add(i)
        }
    }
}

/// The particles a slab may write: its own and the next slab's (contiguous), and for the first
/// slab also the last's.
struct Owned {
    near: std::ops::Range<usize>,
    wrap: std::ops::Range<usize>,
}

impl Owned {
    fn of(slabs: &Slabs, s: usize) -> Owned {
        let n = slabs.ranges.len();
        let next = &slabs.ranges[(s + 1).min(n - 1)];
        Owned {
            near: slabs.ranges[s].start..next.end,
            wrap: if s == 0 {
                slabs.ranges[n - 1].clone()
            } else {
                0..0
            },
        }
    }

    /// Panic (never race) if a neighbour lies outside what the slab owns: the grid's geometry
    /// rules it out.
    #[inline(always)]
    fn check(&self, b: usize) {
        assert!(
            self.near.contains(&b) || self.wrap.contains(&b),
            "pair partner {b} outside its slab's reach"
        );
    }
}

simd::dispatch! {
    /// Slab `s`'s pairs, on the best path the CPU has.
    pub(super) fn slab_of<K: Kernel; const PHYSICAL: bool, const ENERGY: bool>(
        domain: &PeriodicBox,
        upper: &UpperLists,
        recs: &[Record],
        av: AvParams,
        slabs: &Slabs,
        s: usize,
        out: Shared,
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
    upper: &UpperLists,
    recs: &[Record],
    av: AvParams,
    slabs: &Slabs,
    s: usize,
    out: Shared,
) {
    let owned = Owned::of(slabs, s);
    let (mut blk, mut back) = (Block::default(), Back::default());
    for a in slabs.ranges[s].clone() {
        let later = upper.of(a);
        let fa = recs[a];
        let mut acc = Acc::default();
        let (full, rest) = later.as_chunks::<LANES>();
        let mut pad = [a as u32; LANES];
        pad[..rest.len()].copy_from_slice(rest);
        let blocks = full.iter().map(|idx| (idx, LANES));
        let last = (!rest.is_empty()).then_some((&pad, rest.len()));
        for (idx, count) in blocks.chain(last) {
            blk.gather::<I, PHYSICAL, true>(isa, recs, idx);
            // Padding lanes: the particle itself at zero mass adds zero, and is not scattered.
            blk.m[count..].fill(0.0);
            block::<K, PHYSICAL, ENERGY, true>(domain, &fa, &blk, av, &mut acc, &mut back);
            for (l, &b) in idx[..count].iter().enumerate() {
                let b = b as usize;
                owned.check(b);
                let o = out.get(b);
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
