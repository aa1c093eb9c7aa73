//! One allocation for the per-particle outputs of pair loops that are never live together: the
//! density's first-iteration sums (written and read within the density solve) and the force's
//! outputs (written by the force, read by the timestep after it). Apart, they took 48 + 40
//! bytes a particle; shared, the larger of the two. Each loop takes a typed view of it, through
//! zerocopy's checked casts (records of f64 only, so any bits are a valid record).

use zerocopy::{FromBytes, Immutable, IntoBytes, KnownLayout};

/// Words enough for the largest output record of every particle (see the module doc).
#[derive(Clone, Debug, Default)]
pub(crate) struct SharedOutputs {
    words: Vec<f64>,
}

impl SharedOutputs {
    /// The buffer as `n` records of `T`, grown where it is short; what a view of another type
    /// wrote is still in it (each loop writes every record before it reads one).
    pub(crate) fn view<T: FromBytes + IntoBytes + KnownLayout>(&mut self, n: usize) -> &mut [T] {
        let words = (n * size_of::<T>()).div_ceil(size_of::<f64>());
        if self.words.len() < words {
            // Exactly: a growing vector's doubling would leave half of it spare.
            self.words.reserve_exact(words - self.words.len());
            self.words.resize(words, 0.0);
        }
        <[T]>::mut_from_prefix_with_elems(self.words.as_mut_bytes(), n)
            .expect("f64 words hold any record of f64s")
            .0
    }

    /// Heap bytes of the buffer.
    pub(crate) fn heap_bytes(&self) -> usize {
        crate::memory::held(&self.words)
    }

    /// The first `n` records of `T` as the last view of `T` left them; empty where the buffer
    /// is shorter (no view of `n` records yet).
    pub(crate) fn read<T: FromBytes + Immutable + KnownLayout>(&self, n: usize) -> &[T] {
        <[T]>::ref_from_prefix_with_elems(self.words.as_bytes(), n).map_or(&[], |(v, _)| v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(FromBytes, IntoBytes, Immutable, KnownLayout, Clone, Copy, Debug, PartialEq)]
    #[repr(C)]
    struct Six([f64; 6]);

    #[derive(FromBytes, IntoBytes, Immutable, KnownLayout, Clone, Copy, Debug, PartialEq)]
    #[repr(C)]
    struct Five([f64; 5]);

    /// Views of two record sizes share the buffer: it grows to the larger, each view has its
    /// `n` records, what one wrote reads back through a view of its own type, and a buffer
    /// too short for `n` records reads as none.
    #[test]
    fn views_share_one_buffer_of_the_larger_size() {
        let mut out = SharedOutputs::default();
        assert!(out.read::<Five>(3).is_empty());
        out.view::<Five>(3).fill(Five([1.0; 5]));
        assert_eq!(out.words.len(), 15);
        assert_eq!(out.read::<Five>(3), &[Five([1.0; 5]); 3]);
        let six = out.view::<Six>(3);
        assert_eq!(six.len(), 3);
        six.fill(Six([2.0; 6]));
        assert_eq!(out.words.len(), 18);
        let five = out.view::<Five>(3);
        assert_eq!(five.len(), 3);
        five.fill(Five([3.0; 5]));
        assert_eq!(out.read::<Five>(3), &[Five([3.0; 5]); 3]);
        assert_eq!(out.words.len(), 18);
    }
}
