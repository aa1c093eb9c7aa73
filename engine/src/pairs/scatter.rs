//! Writes from the slabs of one phase into one per-particle array: the pair loops that evaluate
//! each pair once (the force, the density's first iteration) add a pair's terms to both
//! particles, and the slabs of a phase ([`Slabs::phases`], [`Slabs::run`]) run on several threads at once. A slab
//! writes only its own and the next slab's particles (the first slab also the last's), which no
//! other slab of its phase writes; [`SlabWriter`] holds that range and checks every index
//! against it, so a neighbour outside it panics rather than races.

use super::neighbours::Slabs;
use std::marker::PhantomData;
use std::ops::Range;

/// A per-particle array shared by the slabs of one phase (see [`Scatter::slab`]).
pub(crate) struct Scatter<'a, T> {
    ptr: *mut T,
    len: usize,
    _array: PhantomData<&'a mut [T]>,
}

impl<T> Clone for Scatter<'_, T> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<T> Copy for Scatter<'_, T> {}

// SAFETY: every access goes through a `SlabWriter`, which touches only the elements its slab
// owns; the slabs that run at once own disjoint elements: those of one phase (tested in
// `force`), and the third phase's beside the second-phase slabs that share none of its
// elements (`Slabs::run`, tested in `neighbours`); whatever runs after is separated by rayon's
// joins.
#[allow(unsafe_code)]
unsafe impl<T: Send> Send for Scatter<'_, T> {}
#[allow(unsafe_code)]
unsafe impl<T: Send> Sync for Scatter<'_, T> {}

impl<'a, T> Scatter<'a, T> {
    /// Share `out` between the slabs; it stays borrowed for as long as this lives.
    pub(crate) fn new(out: &'a mut [T]) -> Scatter<'a, T> {
        Scatter {
            ptr: out.as_mut_ptr(),
            len: out.len(),
            _array: PhantomData,
        }
    }

    /// The writer of slab `s` of `slabs`. Only one writer at a time for each slab index, and only
    /// for slabs that write no particle in common ([`Slabs::run`] keeps both).
    pub(crate) fn slab(self, slabs: &Slabs, s: usize) -> SlabWriter<'a, T> {
        let n = slabs.ranges.len();
        let next = &slabs.ranges[(s + 1).min(n - 1)];
        SlabWriter {
            out: self,
            near: slabs.ranges[s].start..next.end,
            wrap: if s == 0 {
                slabs.ranges[n - 1].clone()
            } else {
                0..0
            },
        }
    }
}

/// One slab's access to a [`Scatter`] array: its own and the next slab's particles (contiguous),
/// and for the first slab also the last's.
pub(crate) struct SlabWriter<'a, T> {
    out: Scatter<'a, T>,
    near: Range<usize>,
    wrap: Range<usize>,
}

impl<T> SlabWriter<'_, T> {
    /// Element `i`, which must belong to the slab (a panic otherwise: the grid's geometry rules
    /// it out for a pair partner).
    #[inline(always)]
    pub(crate) fn get(&mut self, i: usize) -> &mut T {
        assert!(
            (self.near.contains(&i) || self.wrap.contains(&i)) && i < self.out.len,
            "pair partner {i} outside its slab's reach"
        );
        // SAFETY: in bounds; the element belongs to this slab, which no other slab of the
        // running phase writes, and the borrow of `self` keeps this the only reference.
        #[allow(unsafe_code)]
        unsafe {
            &mut *self.out.ptr.add(i)
        }
    }
}
