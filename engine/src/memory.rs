//! Where a simulation's memory goes: the heap bytes of each of its per-particle parts (the
//! particle state, the pair records, the kept lists, the loops' outputs, the neighbour search,
//! the density solve's and the driving's arrays), so that a benchmark can set them beside the
//! process's resident peak.

use serde::Serialize;

/// Heap bytes a [`crate::Simulation`] holds now, by part. Arrays count at their capacity; the
/// kept lists count the pages their lists reach, as the rest of their rooms is never touched
/// (`pairs/upper.rs`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct MemoryUse {
    /// The particles' arrays ([`crate::Particles`]).
    pub particles: usize,
    /// The pair loops' per-particle records (positions, velocities, force factors).
    pub records: usize,
    /// The kept neighbour lists (each particle's neighbours of higher index).
    pub lists: usize,
    /// The buffer of the sort's scratch, the density's first-iteration sums and then the force's
    /// outputs.
    pub outputs: usize,
    /// The neighbour search: grid, the scans' single-precision copies and the search lengths
    /// (the sort's scratch is borrowed, in `outputs` and `solve`).
    pub search: usize,
    /// The density solve's own arrays (the solved h; D(div v)/Dt with the Cullen & Dehnen switch).
    pub solve: usize,
    /// The driving's per-particle accelerations.
    pub driving: usize,
}

impl MemoryUse {
    /// Every part, named as in the fields, in their order.
    pub fn parts(&self) -> [(&'static str, usize); 7] {
        [
            ("particles", self.particles),
            ("records", self.records),
            ("lists", self.lists),
            ("outputs", self.outputs),
            ("search", self.search),
            ("solve", self.solve),
            ("driving", self.driving),
        ]
    }

    /// The parts' sum.
    pub fn total(&self) -> usize {
        self.parts().iter().map(|(_, b)| b).sum()
    }
}

/// Heap bytes of a vector's allocation.
pub(crate) fn held<T>(v: &Vec<T>) -> usize {
    v.capacity() * size_of::<T>()
}
