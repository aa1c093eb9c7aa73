//! The force by gathering: each particle sums its pair terms over all its neighbours, so every
//! pair is evaluated from both sides (with identical formulas, so the forces stay antisymmetric).
//! For boxes too small for the slabs of the pairwise loop.

use super::{block, Acc, AvParams, Back, Block, ForceOut};
use crate::domain::PeriodicBox;
use crate::kernel::Kernel;
use crate::pairs::lanes::{self, LANES};
use crate::pairs::neighbours::{ChunkList, NeighbourSearch, CHUNK};
use crate::pairs::record::Record;
use crate::pairs::simd::{self, Isa};
use rayon::prelude::*;

/// Every particle gathering over all its neighbours (each pair evaluated from both sides).
pub(super) fn gathered<K: Kernel, const PHYSICAL: bool, const ENERGY: bool>(
    domain: &PeriodicBox,
    ns: &NeighbourSearch,
    recs: &[Record],
    av: AvParams,
    out: &mut [ForceOut],
) {
    out.par_chunks_mut(CHUNK)
        .enumerate()
        .for_each_init(ChunkList::default, |list, (ci, chunk)| {
            let start = ci * CHUNK;
            ns.lists(start, start + chunk.len(), list);
            chunk_of::<K, PHYSICAL, ENERGY>(domain, list, recs, av, start, chunk);
        });
}

simd::dispatch! {
    /// The particles `start..start + out.len()` with their lists `list`, on the best path the
    /// CPU has.
    fn chunk_of<K: Kernel; const PHYSICAL: bool, const ENERGY: bool>(
        domain: &PeriodicBox,
        list: &ChunkList,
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
    list: &ChunkList,
    recs: &[Record],
    av: AvParams,
    start: usize,
    out: &mut [ForceOut],
) {
    for (i, o) in out.iter_mut().enumerate() {
        let a = start + i;
        *o = particle::<K, I, PHYSICAL, ENERGY>(isa, domain, list.of(i), recs, av, a);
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
    let (mut blk, mut back) = (Block::default(), Back::default());
    let (full, rest) = nb.as_chunks::<LANES>();
    for idx in full {
        blk.gather::<I, PHYSICAL, false>(isa, recs, idx);
        block::<K, PHYSICAL, ENERGY, false>(domain, &fa, &blk, av, &mut acc, &mut back);
    }
    if !rest.is_empty() {
        // The last block is padded with the particle itself at zero mass: r = 0, where every
        // kernel gradient vanishes, so the padding adds exactly zero.
        let mut idx = [a as u32; LANES];
        idx[..rest.len()].copy_from_slice(rest);
        blk.gather::<I, PHYSICAL, false>(isa, recs, &idx);
        blk.m[rest.len()..].fill(0.0);
        block::<K, PHYSICAL, ENERGY, false>(domain, &fa, &blk, av, &mut acc, &mut back);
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
