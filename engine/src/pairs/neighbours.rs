//! Periodic neighbour search: a cell grid (cells at least a search reach wide, a pruned 3^3
//! stencil where every axis has three of them), particles re-ordered by cell for locality, and
//! neighbour lists built one chunk at a time where a pair loop needs them. This file owns the
//! grid, the sort and the lists; a particle's candidates come from `stencil.rs` and are tested
//! by `scan.rs`.
//!
//! A pair (a, b) is listed for a when r_ab < R max(hs_a, hs_b), with hs the *search* smoothing
//! length (the predicted h plus a margin). That covers both the gather sum of the density loop
//! (r < R h_a) and the symmetric force sum (r < R max(h_a, h_b)) as long as no h grows past its hs;
//! the density solver asks for a rebuild when one does. The test itself runs in single
//! precision with margins (`scan.rs`): a list may also hold pairs a few parts in 10^5 of a reach
//! beyond it, to which every kernel gives zero.
//!
//! No step keeps every particle's full list: a pair loop builds a chunk's lists into scratch,
//! and what is kept is only each particle's neighbours of higher index
//! (`UpperLists`, in `upper.rs`), all the pairwise loops read (each pair once). Lists are built
//! in fixed-size chunks of particles, so the work split, and hence every result, is
//! independent of the thread count.

use super::outputs::SharedOutputs;
use super::scan::{self, Candidates};
use super::stencil::{self, Grid};
use crate::domain::PeriodicBox;
use crate::particles::Particles;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU32, Ordering};
use zerocopy::{FromBytes, IntoBytes};

/// Particles per block of the counting sort, at the least: each block counts its particles per
/// cell and places them in parallel with the others. The split depends on the particle count
/// only, never on the thread count (and the order it makes is the serial stable sort's whatever
/// the split).
const SORT_BLOCK: usize = 32768;

/// Blocks of the counting sort, at the most: its counts take 4 bytes per cell and block, so
/// blocks growing with n would make them grow as n^2 (130 GB at 512^3); 16 blocks keep them to a
/// few bytes per particle and still feed 16 threads.
const SORT_BLOCKS_MAX: usize = 16;

/// The counting sort's blocks for `n` particles: (how many, particles in each but the last).
fn sort_blocks(n: usize) -> (usize, usize) {
    let blocks = n.div_ceil(SORT_BLOCK).clamp(1, SORT_BLOCKS_MAX);
    (blocks, n.div_ceil(blocks).max(1))
}

/// Particles per chunk: the unit of parallel work in every pair loop. Fixed, so that results do
/// not depend on the number of threads.
pub const CHUNK: usize = 128;

/// Neighbour lists of one chunk of particles in compressed-row form.
#[derive(Clone, Debug, Default)]
pub struct ChunkList {
    /// `offsets[i]..offsets[i + 1]` indexes `indices` for the chunk's i-th particle.
    pub offsets: Vec<u32>,
    /// Neighbour indices (self excluded).
    pub indices: Vec<u32>,
}

impl ChunkList {
    /// No particles yet.
    #[inline]
    pub fn clear(&mut self) {
        self.offsets.clear();
        self.offsets.push(0);
        self.indices.clear();
    }

    /// The neighbours of the chunk's `i`-th particle.
    #[inline]
    pub fn of(&self, i: usize) -> &[u32] {
        &self.indices[self.offsets[i] as usize..self.offsets[i + 1] as usize]
    }

    /// Append the next particle (index `a`) with those of `neighbours` above it, in their order.
    /// The stencil's rows come lowest plane first, so away from the box's faces (where a
    /// wrapped row comes early) a list is already its lower neighbours and then its upper ones:
    /// then the upper ones are a tail, found by two packed counts and copied whole; else they
    /// are picked branch-free, as the list scan appends.
    #[inline]
    pub fn push_upper(&mut self, a: usize, neighbours: &[u32]) {
        let a = a as u32;
        let count_above = |nb: &[u32]| nb.iter().map(|&b| u32::from(b > a)).sum::<u32>() as usize;
        let above = count_above(neighbours);
        let tail = &neighbours[neighbours.len() - above..];
        if count_above(tail) == above {
            self.indices.extend_from_slice(tail);
        } else {
            let len = self.indices.len();
            self.indices.resize(len + neighbours.len(), 0);
            let slots = &mut self.indices[len..];
            let mut k = 0;
            for &b in neighbours {
                slots[k] = b;
                k += usize::from(b > a);
            }
            self.indices.truncate(len + k);
        }
        self.offsets.push(self.indices.len() as u32);
    }
}

/// The cell grid and the neighbour lists of the current particle order.
#[derive(Clone, Debug, Default)]
pub struct NeighbourSearch {
    dims: [usize; 3],
    /// The reach the grid was built for (largest radius * hs).
    reach: f64,
    cell_start: Vec<u32>,
    cell: Vec<u32>,
    /// Padded single-precision copies of x, y, z and the reaches for the scans, of the last
    /// [`prepare`](Self::prepare).
    padded: [Vec<f32>; 4],
    /// The search smoothing lengths of the last [`prepare`](Self::prepare).
    hs: Vec<f64>,
    /// The box and the scans' absolute margin of the last [`prepare`](Self::prepare).
    domain: Option<PeriodicBox>,
    slack: f64,
}

/// Slabs of the sorted particles (see [`NeighbourSearch::slabs`]): particle ranges in index
/// order, at least four.
#[derive(Clone, Debug, PartialEq)]
pub struct Slabs {
    /// Each slab's particles, first to last.
    pub ranges: Vec<std::ops::Range<usize>>,
}

impl Slabs {
    /// The slabs in three phases: within one, no two slabs write the same particle when each
    /// writes its own and the next slab's, and the first also the last's (across the wrap).
    /// Alternate slabs share a phase; of the two that would meet the first slab at the last one
    /// (the last, or the one before it, whichever has the first's parity), one goes alone to the
    /// third phase. The phases run in order, so every particle receives its sums in one order.
    pub fn phases(&self) -> [Vec<usize>; 3] {
        let n = self.ranges.len();
        let alone = if n % 2 == 1 { n - 1 } else { n - 2 };
        let mut phases = [Vec::new(), Vec::new(), Vec::new()];
        for s in 0..n {
            phases[if s == alone { 2 } else { s % 2 }].push(s);
        }
        phases
    }

    /// The slabs whose particles slab `s` writes: its own, the next, and for the first the last.
    fn writes(&self, s: usize) -> [usize; 3] {
        let n = self.ranges.len();
        [s, (s + 1).min(n - 1), if s == 0 { n - 1 } else { s }]
    }

    /// Whether slabs `s` and `t` write some particle both.
    fn clash(&self, s: usize, t: usize) -> bool {
        self.writes(s).iter().any(|x| self.writes(t).contains(x))
    }

    /// The second phase split into the slabs that share a particle with a slab of the third
    /// (which must run before it) and those that do not (which may run beside it).
    fn second_split(&self, phases: &[Vec<usize>; 3]) -> (Vec<usize>, Vec<usize>) {
        phases[1]
            .iter()
            .partition(|&&s| phases[2].iter().any(|&t| self.clash(s, t)))
    }

    /// Run `slab` on every slab, each particle receiving its slabs' writes in the order of the
    /// [`phases`](Self::phases): the first phase's slabs side by side, then the second's, and
    /// beside those the third phase's lone slab, after the second-phase slabs it shares
    /// particles with. Run as a phase of its own, the lone slab had one thread working while the
    /// others waited (one slab in 4k + 1, two or three planes of the grid's 52 at 64^3).
    pub fn run(&self, slab: impl Fn(usize) + Sync) {
        let phases = self.phases();
        phases[0].par_iter().for_each(|&s| slab(s));
        let (before, beside) = self.second_split(&phases);
        rayon::join(
            || beside.par_iter().for_each(|&s| slab(s)),
            || {
                before.par_iter().for_each(|&s| slab(s));
                phases[2].par_iter().for_each(|&s| slab(s));
            },
        );
    }
}

/// How many slabs to cut from `most` (the grid's planes): four, or from five on the
/// largest count of the form 4k + 1, whose phases ([`Slabs::phases`]) are 2k, 2k and one slab,
/// so that two threads share the first two evenly (the lone slab of the third runs on one). A
/// function of the grid alone, never of the thread count, so the sums' order is fixed.
fn slab_count(most: usize) -> Option<usize> {
    match most {
        0..4 => None,
        4 => Some(4),
        _ => Some(most - (most - 1) % 4),
    }
}

/// Number of cells along each axis for cells at least `reach` wide.
fn grid_dims(domain: &PeriodicBox, reach: f64) -> [usize; 3] {
    let mut d = [1usize; 3];
    for (axis, n) in d.iter_mut().enumerate() {
        let k = (domain.size[axis] / reach).floor();
        *n = if k.is_finite() {
            (k as usize).clamp(1, 1024)
        } else {
            1
        };
    }
    d
}

#[inline]
fn cell_coord(x: f64, l: f64, n: usize) -> usize {
    ((x / l * n as f64) as usize).min(n - 1)
}

impl NeighbourSearch {
    /// Re-order `particles` by grid cell for a search reach `reach` (the largest R hs), and
    /// rebuild the grid. Stable: particles in one cell keep their relative order. The sort's
    /// scratch is allocated for it (the integrator lends it buffers instead, `sort_in`).
    pub fn sort(&mut self, domain: &PeriodicBox, particles: &mut Particles, reach: f64) {
        let (mut words, mut floats) = (SharedOutputs::default(), Vec::new());
        self.sort_in(domain, particles, reach, &mut words, &mut floats);
    }

    /// [`sort`](Self::sort) with its scratch in buffers of phases not live during it: the counts
    /// per cell and sort block and the particles' new slots as u32 views of `words` (the counts'
    /// room then takes the re-ordered ids and cells), and the permutation's target array in
    /// `floats` (what either held is lost). Nothing is allocated once the buffers are large
    /// enough: a copy of the ids and cells made each sort was 8 bytes a particle more at the
    /// peak.
    pub(crate) fn sort_in(
        &mut self,
        domain: &PeriodicBox,
        particles: &mut Particles,
        reach: f64,
        words: &mut SharedOutputs,
        floats: &mut Vec<f64>,
    ) {
        self.index(domain, particles, reach);
        let n = particles.len();
        let ncell = self.cell_start.len() - 1;
        let (blocks, block_len) = sort_blocks(n);
        let room = (ncell * blocks).max(2 * n);
        let (head, slots) = words.view::<AtomicU32>(room + n).split_at_mut(room);
        let counts = &mut head[..ncell * blocks];
        self.count(counts, blocks, block_len);
        // Stable counting sort by cell, block-parallel: block k's particles of cell c go after
        // those of every earlier block, as in one serial pass.
        let (cell, counts, shared) = (&self.cell, &*counts, &*slots);
        cell.par_chunks(block_len)
            .enumerate()
            .for_each(|(k, block)| {
                for (j, &c) in block.iter().enumerate() {
                    let next = &counts[c as usize * blocks + k];
                    let slot = next.load(Ordering::Relaxed);
                    shared[slot as usize].store((k * block_len + j) as u32, Ordering::Relaxed);
                    next.store(slot + 1, Ordering::Relaxed);
                }
            });
        let order = <[u32]>::mut_from_bytes(slots.as_mut_bytes()).expect("u32s as AtomicU32s");
        // The counts are spent: their room takes the new ids and cells.
        let head = <[u32]>::mut_from_bytes(head.as_mut_bytes()).expect("u32s as AtomicU32s");
        let (ids, cells) = head.split_at_mut(n);
        particles.permute(order, floats, ids);
        let cell = &self.cell;
        (cells[..n].par_iter_mut())
            .zip(order.par_iter())
            .with_min_len(4096)
            .for_each(|(to, &o)| *to = cell[o as usize]);
        self.cell.copy_from_slice(&cells[..n]);
    }

    /// Assign cells and size the grid (`cell_start` zeroed for [`count`](Self::count)), without
    /// re-ordering.
    fn index(&mut self, domain: &PeriodicBox, particles: &Particles, reach: f64) {
        let dims = grid_dims(domain, reach);
        self.dims = dims;
        self.reach = reach;
        let n = particles.len();
        self.cell.clear();
        self.cell.resize(n, 0);
        let [lx, ly, lz] = domain.size;
        self.cell
            .par_iter_mut()
            .enumerate()
            .with_min_len(4096)
            .for_each(|(i, c)| {
                let cx = cell_coord(particles.x[i], lx, dims[0]);
                let cy = cell_coord(particles.y[i], ly, dims[1]);
                let cz = cell_coord(particles.z[i], lz, dims[2]);
                *c = (cx + dims[0] * (cy + dims[1] * cz)) as u32;
            });
        let ncell = dims[0] * dims[1] * dims[2];
        self.cell_start.clear();
        self.cell_start.resize(ncell + 1, 0);
    }

    /// Count the particles per cell and sort block (`counts`, cell-major: block k only touches
    /// entries c B + k), total them per cell into `cell_start`, and turn each block's count into
    /// the slot of its first particle in the cell: after the cell's start and the earlier
    /// blocks' particles of it.
    fn count(&mut self, counts: &mut [AtomicU32], blocks: usize, block_len: usize) {
        counts
            .par_iter()
            .with_min_len(4096)
            .for_each(|v| v.store(0, Ordering::Relaxed));
        let (cell, shared) = (&self.cell, &*counts);
        cell.par_chunks(block_len)
            .enumerate()
            .for_each(|(k, block)| {
                for &c in block {
                    let slot = &shared[c as usize * blocks + k];
                    slot.store(slot.load(Ordering::Relaxed) + 1, Ordering::Relaxed);
                }
            });
        self.cell_start[1..]
            .par_iter_mut()
            .zip(counts.par_chunks_mut(blocks))
            .with_min_len(1024)
            .for_each(|(total, k)| *total = k.iter_mut().map(|v| *v.get_mut()).sum());
        for c in 0..self.cell_start.len() - 1 {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        counts
            .par_chunks_mut(blocks)
            .zip(self.cell_start.par_iter())
            .with_min_len(1024)
            .for_each(|(k, &start)| {
                let mut next = start;
                for v in k {
                    let count = *v.get_mut();
                    *v.get_mut() = next;
                    next += count;
                }
            });
    }

    /// Make ready for lists of `particles` (in the order of the last [`sort`](Self::sort)) at
    /// search lengths `hs` (one per particle, kept here: see [`take_hs`](Self::take_hs)): b is
    /// listed for a whenever r_ab < radius * max(hs_a, hs_b) (and at most the scans' margins
    /// beyond it, see `scan::margins`), and `radius * hs` must not exceed the reach given to
    /// the sort. The lists themselves are built chunk by chunk, by
    /// [`lists`](Self::lists), where a loop needs them.
    pub fn prepare(
        &mut self,
        domain: &PeriodicBox,
        particles: &Particles,
        hs: Vec<f64>,
        radius: f64,
    ) {
        let sources = [
            (&particles.x[..], f32::INFINITY),
            (&particles.y, 0.0),
            (&particles.z, 0.0),
        ];
        let margins = scan::margins(domain.size.iter().copied().fold(0.0, f64::max));
        let (pads, reach) = self.padded.split_at_mut(3);
        rayon::join(
            || {
                pads.par_iter_mut()
                    .zip(sources)
                    .for_each(|(pad, (src, fill))| scan::pad(pad, src, fill));
            },
            || scan::reaches(&mut reach[0], &hs, radius, margins),
        );
        self.hs = hs;
        self.domain = Some(*domain);
        self.slack = margins.0;
    }

    /// The search lengths' array, emptied and with room for `n` particles, for the next
    /// [`prepare`](Self::prepare) to fill (one array kept, not a new one each step).
    pub fn take_hs(&mut self, n: usize) -> Vec<f64> {
        let mut hs = std::mem::take(&mut self.hs);
        hs.clear();
        hs.reserve_exact(n);
        hs
    }

    /// Heap bytes of the grid, the scans' copies and the search lengths.
    pub(crate) fn heap_bytes(&self) -> usize {
        use crate::memory::held;
        let padded: usize = self.padded.iter().map(held).sum();
        held(&self.cell_start) + held(&self.cell) + padded + held(&self.hs)
    }

    /// Particles the last [`prepare`](Self::prepare) was for (0 before the first).
    pub fn len(&self) -> usize {
        self.hs().len()
    }

    /// Whether no particles are prepared.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The search smoothing lengths of the last [`prepare`](Self::prepare).
    pub fn hs(&self) -> &[f64] {
        &self.hs
    }

    fn grid(&self) -> Grid<'_> {
        Grid {
            dims: self.dims,
            reach: self.reach,
            cell_start: &self.cell_start,
            cell: &self.cell,
            domain: self
                .domain
                .as_ref()
                .expect("neighbour search used before prepare"),
            pruned: self.dims.iter().all(|&d| d >= 3),
            cand: Candidates {
                x: &self.padded[0],
                y: &self.padded[1],
                z: &self.padded[2],
                reach: &self.padded[3],
                slack: self.slack,
            },
        }
    }

    /// The lists of particles `start..end` into `out`, on the best path the CPU has.
    pub fn lists(&self, start: usize, end: usize, out: &mut ChunkList) {
        let (offsets, indices) = (&mut out.offsets, &mut out.indices);
        stencil::lists_of::<false>(&self.grid(), start, end, offsets, indices);
    }

    /// The neighbours of higher index of particles `start..end` into `out`: what
    /// [`ChunkList::push_upper`] keeps of their full lists, in the same order, for half the
    /// scan (the candidates below each particle are never tested).
    pub fn upper_lists(&self, start: usize, end: usize, out: &mut ChunkList) {
        let (offsets, indices) = (&mut out.offsets, &mut out.indices);
        stencil::lists_of::<true>(&self.grid(), start, end, offsets, indices);
    }

    /// The sorted particles in slabs of whole z-planes of cells, for pair loops that evaluate each
    /// pair once and add to both particles: a slab is at least a search reach thick (a plane of
    /// cells or more; `slab_count` says how many), so a particle's neighbours of higher index lie
    /// in its own slab or the next, or, across the periodic wrap, the last slab for a particle of
    /// the first. [`Slabs::phases`] groups them so that no two slabs of one phase write the same
    /// particle. `None` for a grid with room for fewer than four such slabs (a small box), where
    /// the loops gather instead.
    pub fn slabs(&self) -> Option<Slabs> {
        let [dx, dy, dz] = self.dims;
        let n = slab_count(dz)?;
        if self.cell_start.len() != dx * dy * dz + 1 {
            return None;
        }
        // Slab s starts at plane floor(s dz / n): every slab at least dz / n >= 1 planes
        // thick, no two differing by more than one plane.
        let start = |s: usize| self.cell_start[s * dz / n * dx * dy] as usize;
        let ranges = (0..n).map(|s| start(s)..start(s + 1)).collect();
        Some(Slabs { ranges })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pairs::simd::{self, Level};
    use proptest::prelude::*;
    use std::collections::BTreeSet;

    /// Every particle's full list, chunk by chunk.
    fn all_lists(ns: &NeighbourSearch) -> Vec<ChunkList> {
        (0..ns.len().div_ceil(CHUNK))
            .map(|ci| {
                let mut list = ChunkList::default();
                ns.lists(ci * CHUNK, ((ci + 1) * CHUNK).min(ns.len()), &mut list);
                list
            })
            .collect()
    }

    /// The ids of the particles b != a with r_ab < `widen` R max(hs_a, hs_b) + `slack`, by
    /// brute force in double precision.
    fn brute(
        domain: &PeriodicBox,
        p: &Particles,
        hs: &[f64],
        radius: f64,
        (slack, widen): (f64, f64),
        a: usize,
    ) -> BTreeSet<u32> {
        (0..p.len())
            .filter(|&b| b != a)
            .filter(|&b| {
                let dx = domain.sep(0, p.x[a], p.x[b]);
                let dy = domain.sep(1, p.y[a], p.y[b]);
                let dz = domain.sep(2, p.z[a], p.z[b]);
                let reach = widen * radius * hs[a].max(hs[b]) + slack;
                dx * dx + dy * dy + dz * dz < reach * reach
            })
            .map(|b| p.id[b])
            .collect()
    }

    /// The single-precision test's margins hold where rounding is largest: pairs a part in 10^9
    /// inside the reach, one particle a hair below the box's far face and the other across the
    /// wrap, along axes, face and space diagonals, are listed on every path, on the pruned stencil
    /// (side 3.7 and hs 0.1: 18 cells a side) and the plain one (side 0.5: two cells, the minimum
    /// image per pair); a part in 10^3 beyond the reach (25 times the margins and more) they are
    /// not.
    #[test]
    fn pairs_at_the_reach_are_listed_despite_single_precision() {
        let (radius, hs) = (2.0, 0.1);
        let reach = radius * hs;
        let dirs: [[f64; 3]; 5] = [
            [1.0, 0.0, 0.0],
            [0.0, -1.0, 0.0],
            [0.0, 0.6, 0.8],
            [-0.577, 0.577, 0.577],
            [0.267, -0.535, 0.802],
        ];
        for side in [3.7, 0.5] {
            let domain = PeriodicBox::cube(side);
            for (scale, listed) in [(1.0 - 1e-9, true), (1.0 + 1e-3, false)] {
                for level in Level::ALL.into_iter().filter(|l| l.supported()) {
                    simd::set_ceiling(level);
                    for d in dirs {
                        let norm = d.iter().map(|v| v * v).sum::<f64>().sqrt();
                        let mut p = Particles::zeros(2);
                        let a = [side * (1.0 - 1e-9), side * (1.0 - 3e-9), side * 0.999_999];
                        let b: [f64; 3] = std::array::from_fn(|axis| {
                            domain.wrap(axis, a[axis] + reach * scale * d[axis] / norm)
                        });
                        (p.x[0], p.y[0], p.z[0]) = (a[0], a[1], a[2]);
                        (p.x[1], p.y[1], p.z[1]) = (b[0], b[1], b[2]);
                        p.h.fill(hs);
                        let mut ns = NeighbourSearch::default();
                        ns.sort(&domain, &mut p, reach);
                        ns.prepare(&domain, &p, vec![hs; 2], radius);
                        let lists = all_lists(&ns);
                        for i in 0..2 {
                            assert_eq!(
                                lists[0].of(i) == [1 - i as u32],
                                listed,
                                "side {side}, scale {scale}, direction {d:?}, {level:?}"
                            );
                        }
                    }
                }
                simd::set_ceiling(Level::Avx512);
            }
        }
    }

    /// Snap some coordinates onto faces, edges and corners of the box (0 and just below L).
    fn snap(v: f64, sel: u8, l: f64) -> f64 {
        match sel {
            0 => 0.0,
            1 => l * (1.0 - f64::EPSILON),
            2 => l * 0.5,
            _ => v * l,
        }
    }

    /// A particle's upper list is its neighbours above it in list order, whether the list is
    /// already lower-then-upper (the tail copied whole) or not (a wrapped row first, or upper
    /// neighbours between lower ones), and empty lists stay empty.
    #[test]
    fn upper_lists_keep_the_neighbours_above_in_list_order() {
        let lists: [(usize, Vec<u32>); 5] = [
            (10, vec![1, 5, 9, 11, 40]),
            (10, vec![50, 1, 5, 11, 12]),
            (10, vec![1, 12, 2, 13]),
            (10, vec![1, 2]),
            (10, vec![]),
        ];
        let mut up = ChunkList::default();
        up.clear();
        for (a, nb) in &lists {
            up.push_upper(*a, nb);
        }
        for (i, (a, nb)) in lists.iter().enumerate() {
            let above: Vec<u32> = nb.iter().copied().filter(|&b| b as usize > *a).collect();
            assert_eq!(up.of(i), &above[..], "list {i}");
        }
    }

    /// The sort's blocks cover every particle, at most 16 of them (its counts stay a few bytes
    /// per particle at any n), and depend on n alone.
    #[test]
    fn sort_blocks_cover_the_particles_and_are_bounded() {
        for n in [
            0,
            1,
            SORT_BLOCK,
            SORT_BLOCK + 1,
            40 * SORT_BLOCK + 7,
            512usize.pow(3),
        ] {
            let (blocks, len) = sort_blocks(n);
            assert!(
                (1..=SORT_BLOCKS_MAX).contains(&blocks),
                "n {n}: {blocks} blocks"
            );
            assert!(
                blocks * len >= n && (blocks - 1) * len < n.max(1),
                "n {n}: {blocks} x {len}"
            );
        }
    }

    /// `Slabs::run` on four threads, for every slab count: no two slabs that write one particle
    /// ever run at once (each slab holds its particles for a while, so an overlap would be
    /// seen), and every particle receives its slabs' writes in the order of the phases, the
    /// order the sums' bits depend on.
    #[test]
    fn slabs_run_in_phase_order_for_every_particle_and_never_clash() {
        use std::sync::atomic::AtomicBool;
        use std::sync::Mutex;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(4)
            .build()
            .unwrap();
        for n in 4..30 {
            let slabs = Slabs {
                ranges: (0..n).map(|s| s..s + 1).collect(),
            };
            // Slab s writes its own particles, the next slab's, and the first also the last's.
            let writes = |s: usize| {
                let mut w = vec![s, (s + 1).min(n - 1), if s == 0 { n - 1 } else { s }];
                w.sort_unstable();
                w.dedup();
                w
            };
            let mut expected = vec![Vec::new(); n];
            for phase in slabs.phases() {
                for s in phase {
                    for x in writes(s) {
                        expected[x].push(s);
                    }
                }
            }
            let busy: Vec<AtomicU32> = (0..n).map(|_| AtomicU32::new(0)).collect();
            let clash = AtomicBool::new(false);
            let log: Vec<Mutex<Vec<usize>>> = (0..n).map(|_| Mutex::new(Vec::new())).collect();
            pool.install(|| {
                slabs.run(|s| {
                    for x in writes(s) {
                        if busy[x].fetch_add(1, Ordering::SeqCst) != 0 {
                            clash.store(true, Ordering::SeqCst);
                        }
                        log[x].lock().unwrap().push(s);
                    }
                    std::thread::sleep(std::time::Duration::from_micros(300));
                    for x in writes(s) {
                        busy[x].fetch_sub(1, Ordering::SeqCst);
                    }
                });
            });
            assert!(
                !clash.load(Ordering::SeqCst),
                "n {n}: two slabs writing one particle ran at once"
            );
            for (x, want) in expected.iter().enumerate() {
                assert_eq!(
                    &*log[x].lock().unwrap(),
                    want,
                    "n {n}: particles of slab {x}"
                );
            }
        }
    }

    /// Four slabs, or from five the largest 4k + 1 that fits (two even phases and a lone slab);
    /// none below four.
    #[test]
    fn slab_counts_are_four_or_one_more_than_a_multiple_of_four() {
        assert_eq!(slab_count(3), None);
        assert_eq!(slab_count(4), Some(4));
        for most in 5..200 {
            let n = slab_count(most).unwrap();
            assert!(n <= most && n + 4 > most && n % 4 == 1, "{most} -> {n}");
        }
    }

    /// The block-parallel counting sort is the serial stable sort: over several sort blocks
    /// (and on 1 and 3 threads), particles end up in cell order, each cell's in their old order
    /// (ids were the old indices), with `cell_start` bounding each cell's run.
    #[test]
    fn parallel_sort_is_the_stable_sort_by_cell() {
        let domain = PeriodicBox {
            size: [1.0, 0.8, 1.3],
        };
        let n = 3 * SORT_BLOCK + 1234;
        let mut next = crate::test_rng::uniform(0x2545_f491_4f6c_dd1d);
        let mut p = Particles::zeros(n);
        for i in 0..n {
            p.x[i] = next() * domain.size[0];
            p.y[i] = next() * domain.size[1];
            p.z[i] = next() * domain.size[2];
            p.h[i] = i as f64;
        }
        let mut sorted = Vec::new();
        for threads in [1, 3] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let (mut q, mut ns) = (p.clone(), NeighbourSearch::default());
            pool.install(|| ns.sort(&domain, &mut q, 0.05));
            for c in 0..ns.cell_start.len() - 1 {
                let run = ns.cell_start[c] as usize..ns.cell_start[c + 1] as usize;
                assert!(ns.cell[run.clone()].iter().all(|&k| k as usize == c));
                assert!(
                    q.id[run].windows(2).all(|w| w[0] < w[1]),
                    "unstable in cell {c}"
                );
            }
            assert_eq!(*ns.cell_start.last().unwrap() as usize, n);
            // Every array moved with its particle.
            assert!((0..n).all(|i| q.h[i] == f64::from(q.id[i])));
            sorted.push(q);
        }
        assert!(
            sorted[0] == sorted[1],
            "the sort depends on the thread count"
        );
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// The grid search finds exactly the brute-force pair set, on random periodic boxes with
        /// particles on faces and corners and smoothing lengths varying 4x.
        #[test]
        fn grid_search_equals_brute_force(
            pts in prop::collection::vec((0.0f64..1.0, 0.0f64..1.0, 0.0f64..1.0, 0u8..8, 0u8..8, 0u8..8, 1.0f64..4.0), 2..300),
            sides in (0.5f64..2.0, 0.5f64..2.0, 0.5f64..2.0),
            hscale in 0.02f64..0.06,
        ) {
            let domain = PeriodicBox { size: [sides.0, sides.1, sides.2] };
            let n = pts.len();
            let mut p = Particles::zeros(n);
            let mut hs = vec![0.0; n];
            for (i, &(x, y, z, sx, sy, sz, f)) in pts.iter().enumerate() {
                p.x[i] = domain.wrap(0, snap(x, sx, sides.0));
                p.y[i] = domain.wrap(1, snap(y, sy, sides.1));
                p.z[i] = domain.wrap(2, snap(z, sz, sides.2));
                p.h[i] = hscale * f;
            }
            let radius = 2.0;
            let hmax = p.h.iter().copied().fold(0.0, f64::max);
            // The minimum image needs support below half the box.
            prop_assume!(radius * hmax < 0.5 * domain.min_side());
            let mut ns = NeighbourSearch::default();
            ns.sort(&domain, &mut p, radius * hmax);
            hs.copy_from_slice(&p.h);
            ns.prepare(&domain, &p, hs.clone(), radius);
            let lists = all_lists(&ns);
            let of = |a: usize| lists[a / CHUNK].of(a % CHUNK);
            // Every pair within the reach is listed, and none beyond the scans' margins (twice
            // them: the margins bound the single-precision test's error, not the distance to
            // the exact reach of a pair it lets through).
            let side = domain.size.iter().copied().fold(0.0, f64::max);
            let (slack, widen) = super::scan::margins(side);
            let outer = (2.0 * slack, 1.0 + 2.0 * (widen - 1.0));
            for a in 0..n {
                let got: BTreeSet<u32> = of(a).iter().map(|&b| p.id[b as usize]).collect();
                prop_assert_eq!(got.len(), of(a).len(), "duplicate neighbours");
                let exact = brute(&domain, &p, &hs, radius, (0.0, 1.0), a);
                prop_assert!(got.is_superset(&exact), "missing {:?}", exact.difference(&got));
                let bound = brute(&domain, &p, &hs, radius, outer, a);
                prop_assert!(bound.is_superset(&got), "beyond: {:?}", got.difference(&bound));
            }
            // Every path the CPU has gives the same lists, in the same order (the build above
            // took the best), and the same upper lists: the full lists' neighbours above each
            // particle, in their order.
            for level in Level::ALL.into_iter().filter(|l| l.supported()) {
                let mut other = ns.clone();
                simd::set_ceiling(level);
                other.prepare(&domain, &p, hs.clone(), radius);
                let others = all_lists(&other);
                let mut upper = ChunkList::default();
                let uppers: Vec<ChunkList> = (0..n.div_ceil(CHUNK))
                    .map(|ci| {
                        other.upper_lists(ci * CHUNK, ((ci + 1) * CHUNK).min(n), &mut upper);
                        upper.clone()
                    })
                    .collect();
                simd::set_ceiling(Level::Avx512);
                for a in 0..n {
                    prop_assert_eq!(others[a / CHUNK].of(a % CHUNK), of(a), "{:?}", level);
                    let above: Vec<u32> = of(a).iter().copied().filter(|&b| b as usize > a).collect();
                    prop_assert_eq!(uppers[a / CHUNK].of(a % CHUNK), &above[..], "{:?}", level);
                }
            }
        }
    }
}
