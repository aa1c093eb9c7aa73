//! Each particle's neighbours of higher index, the half of the lists the pairwise loops read
//! (each pair once), kept from the density solve that builds them to the force that reads them.
//!
//! They live in one allocation, a room of one size for each group of `ROOM_PARTICLES`
//! particles (four chunks), in order; one task builds a group's lists. One vector per chunk,
//! re-allocated as its lists grew, left freed blocks of earlier steps in the allocator's arenas
//! among the live ones: ~100 bytes a particle resident that no list used (`bench --nx 64`: 790
//! bytes a particle at its peak, 694 in one allocation). The room is half as large again as the
//! longest group's lists when the rooms are laid, in whole pages, each room starting on a page
//! boundary, and it is allocated zeroed, so that pages of it no list reaches are never touched
//! and cost no memory: the resident part is what the lists hold and about half a page a room.
//! Where transparent huge pages are on for every allocation
//! (`/sys/kernel/mm/transparent_hugepage/enabled` = always, not the usual madvise), the kernel
//! may back the rooms with 2 MiB pages and make all of them resident.
//! Rooms of one size keep a group's lists in place however they move between groups from step
//! to step (a group's lists vary with where it lies in the grid, and its particles change with
//! every sort). A group whose lists outgrow the room spills into a vector of its own for that
//! fill, and the rooms are laid again, larger, after it (old and new rooms are live together
//! while the lists move: rare, as the room is generous).
//!
//! Under [`NeighbourLists::Rebuilt`] nothing is kept: each slab's loop builds its particles'
//! lists a chunk at a time into scratch of its own, in the density solve and again in the force
//! (the same lists: a particle's list depends on the search alone). That trades the ~140 bytes a
//! particle of the rooms for a second scan of the candidates a step.

use super::lanes::LANES;
use super::neighbours::{ChunkList, NeighbourSearch, CHUNK};
use crate::error::{parse_name, UnknownName};
use rayon::prelude::*;
use std::fmt;
use std::ops::Range;
use std::str::FromStr;

/// Where the pairwise loops find each particle's neighbours of higher index: kept from the
/// density solve for the force (the default, the faster), or built again in the force, so that
/// no step holds them all (about 140 bytes a particle less at the peak, for about a fifth more
/// time a step). Results are the same bits either way.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum NeighbourLists {
    /// Kept from the density solve to the force.
    #[default]
    Kept,
    /// Built a chunk at a time where a loop reads them, and dropped.
    Rebuilt,
}

impl NeighbourLists {
    /// Both, in declaration order.
    pub const ALL: [Self; 2] = [NeighbourLists::Kept, NeighbourLists::Rebuilt];

    /// Name as written on the command line (also `Display` and `FromStr`).
    pub fn name(self) -> &'static str {
        match self {
            NeighbourLists::Kept => "kept",
            NeighbourLists::Rebuilt => "rebuilt",
        }
    }
}

impl fmt::Display for NeighbourLists {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for NeighbourLists {
    type Err = UnknownName;

    /// The policy of that [`name`](NeighbourLists::name), exactly.
    fn from_str(s: &str) -> Result<Self, UnknownName> {
        parse_name(
            s,
            "neighbour lists",
            &NeighbourLists::ALL,
            NeighbourLists::name,
        )
    }
}

/// Particles whose lists share a room: four chunks, so that the part page of rounding a room
/// leaves resident is spread over 512 particles, with still hundreds of rooms to fill in
/// parallel in a study's box. Rooms of one chunk started mid-page left about a page a chunk
/// (`bench --nx 64`: lists 172 bytes a particle), page-aligned 162, and rooms of four chunks 145
/// (the pairs themselves take 138).
pub(crate) const ROOM_PARTICLES: usize = 4 * CHUNK;

/// Offsets a room keeps: one a particle and the end.
const OFFSETS: usize = ROOM_PARTICLES + 1;

/// Indices in a page of memory (4 KiB, the granule of residence).
const PAGE_WORDS: usize = 4096 / size_of::<u32>();

/// The room every group gets when the longest group's lists hold `longest` neighbours: half as
/// much again, so that lists seldom spill (a lattice's first step lengthens some by a third),
/// in whole pages, so that each group's lists start on a page boundary.
fn room_for(longest: usize) -> usize {
    (longest + longest / 2 + LANES).next_multiple_of(PAGE_WORDS)
}

/// Zeroed rooms for `groups` groups of `room` indices each, in one allocation: the allocation
/// and the offset of its first page boundary, where the first room starts.
fn rooms(groups: usize, room: usize) -> (Vec<u32>, usize) {
    let indices = vec![0u32; groups * room + PAGE_WORDS];
    let misalign = indices.as_ptr() as usize % (PAGE_WORDS * size_of::<u32>());
    let base = (PAGE_WORDS - misalign / size_of::<u32>()) % PAGE_WORDS;
    (indices, base)
}

/// Neighbours of higher index, group by group, in list order (see the module doc). They live
/// from a density solve to the force after it, within one step, so a clone (of a simulation
/// between steps) starts empty, with the same [`NeighbourLists`]: copying the rooms would touch,
/// and make resident, every page of them.
#[derive(Debug, Default)]
pub(crate) struct UpperLists {
    /// Whether the slab loops read these lists or build their own.
    policy: NeighbourLists,
    /// Every group's lists, group g's from `base + g room`.
    indices: Vec<u32>,
    /// Where the first room starts in `indices` (its first page boundary).
    base: usize,
    /// The room of each group.
    room: usize,
    /// Each group's `OFFSETS` offsets from the start of its room (a short last group repeats its
    /// end), so group g's particle i lists `offsets[g OFFSETS + i]..offsets[g OFFSETS + i + 1]`.
    offsets: Vec<u32>,
    /// Lists of the last fill that outgrew their group's room (empty for the others).
    spills: Vec<Vec<u32>>,
}

impl Clone for UpperLists {
    fn clone(&self) -> Self {
        UpperLists {
            policy: self.policy,
            ..UpperLists::default()
        }
    }
}

/// One group's place in the lists, for the fill: its room, its offsets, its spill.
pub(crate) struct Slot<'a> {
    room: &'a mut [u32],
    offsets: &'a mut [u32],
    spill: &'a mut Vec<u32>,
}

impl Slot<'_> {
    /// Keep the group's lists `list` (its particles' upper lists in order).
    pub(crate) fn store(&mut self, list: &ChunkList) {
        let count = list.offsets.len();
        self.offsets[..count].copy_from_slice(&list.offsets);
        let end = list.offsets[count - 1];
        self.offsets[count..].fill(end);
        if list.indices.len() <= self.room.len() {
            self.room[..list.indices.len()].copy_from_slice(&list.indices);
        } else {
            self.spill.clear();
            self.spill.extend_from_slice(&list.indices);
        }
    }
}

impl UpperLists {
    /// Keep the lists or have the loops build them again (dropping what is kept).
    pub(crate) fn set_policy(&mut self, policy: NeighbourLists) {
        *self = UpperLists {
            policy,
            ..UpperLists::default()
        };
    }

    /// Whether the slab loops read kept lists (which the density solve must then fill).
    pub(crate) fn kept(&self) -> bool {
        self.policy == NeighbourLists::Kept
    }

    /// The upper lists of particles `range`, for a slab's loop, in pieces ([`Pieces`]): the kept
    /// lists whole, or a chunk at a time built from `ns` (the search the kept ones would have
    /// come from).
    pub(crate) fn pieces<'a>(&'a self, ns: &'a NeighbourSearch, range: Range<usize>) -> Pieces<'a> {
        Pieces {
            upper: self,
            ns,
            built: ChunkList::default(),
            range,
        }
    }

    /// Fill the lists for the particles of `ns`: `build` gets a slot per group of
    /// [`ROOM_PARTICLES`] (in order, to zip with other work in groups of that size) and must
    /// store every group's lists in its slot. Returns what `build` returns.
    pub(crate) fn fill<R>(
        &mut self,
        ns: &NeighbourSearch,
        build: impl FnOnce(rayon::vec::IntoIter<Slot<'_>>) -> R,
    ) -> R {
        if self.spills.len() != ns.len().div_ceil(ROOM_PARTICLES) {
            self.lay_out(ns);
        }
        let rooms = &mut self.indices[self.base..];
        let slots: Vec<Slot<'_>> = (rooms.chunks_mut(self.room.max(1)))
            .zip(self.offsets.chunks_mut(OFFSETS))
            .zip(&mut self.spills)
            .map(|((room, offsets), spill)| Slot {
                room,
                offsets,
                spill,
            })
            .collect();
        let r = build(slots.into_par_iter());
        self.take_spills();
        r
    }

    /// Rooms for the lists `ns` gives now, their size from the longest group's (each group's
    /// counted by building it once).
    fn lay_out(&mut self, ns: &NeighbourSearch) {
        let n = ns.len();
        let groups = n.div_ceil(ROOM_PARTICLES);
        let longest = (0..groups)
            .into_par_iter()
            .map_init(ChunkList::default, |list, c| {
                let start = c * ROOM_PARTICLES;
                ns.upper_lists(start, (start + ROOM_PARTICLES).min(n), list);
                list.indices.len()
            })
            .max()
            .unwrap_or(0);
        self.room = room_for(longest);
        // Zeroed afresh (not resized), so that pages no list reaches are never touched.
        (self.indices, self.base) = rooms(groups, self.room);
        self.offsets = vec![0; groups * OFFSETS];
        self.spills = vec![Vec::new(); groups];
    }

    /// Lay the rooms again, larger, if lists spilled: every group's lists move to a new
    /// allocation, the spilled ones' from their spill.
    fn take_spills(&mut self) {
        let Some(longest) = self.spills.iter().map(Vec::len).max().filter(|&l| l > 0) else {
            return;
        };
        let room = room_for(longest);
        let (mut indices, base) = rooms(self.spills.len(), room);
        let (old, old_room) = (&self.indices[self.base..], self.room);
        indices[base..]
            .par_chunks_mut(room)
            .zip(self.offsets.par_chunks(OFFSETS))
            .zip(&mut self.spills)
            .enumerate()
            .for_each(|(g, ((to, offsets), spill))| {
                let from = if spill.is_empty() {
                    &old[g * old_room..g * old_room + offsets[ROOM_PARTICLES] as usize]
                } else {
                    &spill[..]
                };
                to[..from.len()].copy_from_slice(from);
                *spill = Vec::new();
            });
        self.indices = indices;
        self.base = base;
        self.room = room;
    }

    /// Neighbours of particle `a` with an index above `a`.
    #[inline]
    pub(crate) fn of(&self, a: usize) -> &[u32] {
        let (g, i) = (a / ROOM_PARTICLES, a % ROOM_PARTICLES);
        let base = self.base + g * self.room;
        let o = &self.offsets[g * OFFSETS + i..g * OFFSETS + i + 2];
        &self.indices[base + o[0] as usize..base + o[1] as usize]
    }

    /// Fill from the full lists of `ns` (the density solve does this as it goes; this is for
    /// tests of the loops that read them).
    #[cfg(test)]
    pub(crate) fn fill_from(&mut self, ns: &NeighbourSearch) {
        let n = ns.len();
        self.fill(ns, |slots| {
            slots.enumerate().for_each(|(g, mut slot)| {
                let (start, end) = (g * ROOM_PARTICLES, ((g + 1) * ROOM_PARTICLES).min(n));
                let (mut list, mut upper) = (ChunkList::default(), ChunkList::default());
                ns.lists(start, end, &mut list);
                upper.clear();
                for a in start..end {
                    upper.push_upper(a, list.of(a - start));
                }
                slot.store(&upper);
            });
        });
    }

    /// Heap bytes the lists occupy: the offsets, the spills, and of each group's room the pages
    /// its lists reach (the rest of a zeroed room is never touched; see the module doc).
    pub(crate) fn resident_bytes(&self) -> usize {
        const PAGE: usize = PAGE_WORDS * size_of::<u32>();
        let reached: usize = (self.offsets.chunks(OFFSETS))
            .enumerate()
            .map(|(g, o)| {
                let start = self.indices[self.base + g * self.room..].as_ptr() as usize;
                let len = o[ROOM_PARTICLES] as usize * size_of::<u32>();
                if len == 0 {
                    0
                } else {
                    ((start + len).div_ceil(PAGE) - start / PAGE) * PAGE
                }
            })
            .sum();
        let spills: usize = self.spills.iter().map(crate::memory::held).sum();
        reached.min(crate::memory::held(&self.indices))
            + crate::memory::held(&self.offsets)
            + crate::memory::held(&self.spills)
            + spills
    }

    /// Total number of listed pairs, each unordered pair once: of the kept lists, else of the
    /// lists `ns` gives (built to count them).
    pub(crate) fn pair_count(&self, ns: &NeighbourSearch) -> usize {
        if !self.kept() {
            let n = ns.len();
            return (0..n.div_ceil(CHUNK))
                .into_par_iter()
                .map_init(ChunkList::default, |list, c| {
                    ns.upper_lists(c * CHUNK, ((c + 1) * CHUNK).min(n), list);
                    list.indices.len()
                })
                .sum();
        }
        self.offsets
            .chunks(OFFSETS)
            .map(|o| o[ROOM_PARTICLES] as usize)
            .sum()
    }
}

/// A slab loop's particles still to read, and the scratch rebuilt lists go into. A cursor, not an
/// iterator taking a closure: the loops' instruction-set paths must reach their bodies, and a
/// closure does not inherit a function's target features.
pub(crate) struct Pieces<'a> {
    upper: &'a UpperLists,
    ns: &'a NeighbourSearch,
    built: ChunkList,
    range: Range<usize>,
}

impl Pieces<'_> {
    /// The next particles and their lists: all that are left with the lists kept, else the
    /// next chunk's, built here.
    #[inline(always)]
    pub(crate) fn next_piece(&mut self) -> Option<Piece<'_>> {
        if self.range.is_empty() {
            return None;
        }
        let kept = self.upper.kept().then_some(self.upper);
        let start = self.range.start;
        let end = if kept.is_some() {
            self.range.end
        } else {
            self.range.end.min(start + CHUNK)
        };
        if kept.is_none() {
            self.ns.upper_lists(start, end, &mut self.built);
        }
        self.range.start = end;
        Some(Piece {
            kept,
            built: &self.built,
            particles: start..end,
        })
    }
}

/// Some of a slab loop's particles and their upper lists ([`Pieces::next_piece`]).
pub(crate) struct Piece<'a> {
    kept: Option<&'a UpperLists>,
    built: &'a ChunkList,
    /// The particles.
    pub(crate) particles: Range<usize>,
}

impl Piece<'_> {
    /// The neighbours of `a` (one of the piece's particles) above it.
    #[inline(always)]
    pub(crate) fn of(&self, a: usize) -> &[u32] {
        match self.kept {
            Some(upper) => upper.of(a),
            None => self.built.of(a - self.particles.start),
        }
    }
}

/// The neighbours `list` of `a` above it in blocks of `LANES`, each with its count of real
/// lanes: the last block padded with `a` itself (the pair loops give padding lanes zero mass).
#[inline(always)]
pub(crate) fn blocks(a: usize, list: &[u32]) -> impl Iterator<Item = ([u32; LANES], usize)> + '_ {
    let (full, rest) = list.as_chunks::<LANES>();
    let mut pad = [a as u32; LANES];
    pad[..rest.len()].copy_from_slice(rest);
    let last = (!rest.is_empty()).then_some((pad, rest.len()));
    full.iter().map(|&idx| (idx, LANES)).chain(last)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domain::PeriodicBox;
    use crate::particles::Particles;

    /// A jittered lattice of `nx^3` particles, sorted and prepared, with search lengths
    /// `hs(i)`.
    fn search(nx: usize, hs: impl Fn(usize) -> f64) -> (NeighbourSearch, Particles) {
        let n = nx * nx * nx;
        let domain = PeriodicBox::cube(1.0);
        let mut p = Particles::zeros(n);
        let mut s = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let dx = 1.0 / nx as f64;
        for i in 0..n {
            let (ix, iy, iz) = (i % nx, (i / nx) % nx, i / (nx * nx));
            p.x[i] = (ix as f64 + 0.5 + 0.3 * (next() - 0.5)) * dx;
            p.y[i] = (iy as f64 + 0.5 + 0.3 * (next() - 0.5)) * dx;
            p.z[i] = (iz as f64 + 0.5 + 0.3 * (next() - 0.5)) * dx;
        }
        let hs: Vec<f64> = (0..n).map(|i| hs(i) * dx).collect();
        let hmax = hs.iter().copied().fold(0.0, f64::max);
        let mut ns = NeighbourSearch::default();
        ns.sort(&domain, &mut p, 2.0 * hmax);
        let hs: Vec<f64> = (0..n).map(|i| hs[p.id[i] as usize]).collect();
        ns.prepare(&domain, &p, hs, 2.0);
        (ns, p)
    }

    /// Every particle's upper list, as the search builds it.
    fn expected(ns: &NeighbourSearch) -> Vec<Vec<u32>> {
        let n = ns.len();
        let mut list = ChunkList::default();
        let mut all = Vec::new();
        for c in 0..n.div_ceil(CHUNK) {
            let (start, end) = (c * CHUNK, ((c + 1) * CHUNK).min(n));
            ns.upper_lists(start, end, &mut list);
            all.extend((0..end - start).map(|i| list.of(i).to_vec()));
        }
        all
    }

    fn assert_holds(upper: &UpperLists, ns: &NeighbourSearch) {
        let want = expected(ns);
        for (a, w) in want.iter().enumerate() {
            assert_eq!(upper.of(a), &w[..], "particle {a}");
        }
        let pairs: usize = want.iter().map(Vec::len).sum();
        assert_eq!(upper.pair_count(ns), pairs);
    }

    /// Lists that grow past the room (some particles' reach widened to 5/3 of the rest, their
    /// lists ~4.6x as long) spill and the rooms are laid again, larger: every particle's upper
    /// list reads as the search built it, the spilled groups' and the others' alike. Shorter
    /// lists fit the room they have. 13^3 particles make a short last group.
    #[test]
    fn lists_read_back_after_spills_and_relayouts() {
        let nx = 13;
        let mut upper = UpperLists::default();
        let (ns, _) = search(nx, |_| 1.2);
        upper.fill_from(&ns);
        assert_holds(&upper, &ns);
        let room = upper.room;
        let (ns, _) = search(nx, |i| if i % 700 < 200 { 2.0 } else { 1.2 });
        upper.fill_from(&ns);
        assert_holds(&upper, &ns);
        assert!(upper.room > room, "room {} after {room}", upper.room);
        assert!(upper.spills.iter().all(Vec::is_empty));
        let room = upper.room;
        let (ns, _) = search(nx, |_| 1.1);
        upper.fill_from(&ns);
        assert_holds(&upper, &ns);
        assert_eq!(upper.room, room);
    }
}
