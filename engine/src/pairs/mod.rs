//! The machinery of the pair loops, apart from the physics they sum: the packed per-particle
//! records and their gather into fixed-width lanes, the lanes themselves, the slabs' shared
//! writes of the loops that take each pair once, and the instruction-set paths the loops are
//! compiled for. The density solve and the force loop both use it, so neither
//! imports from the other, and the invariants that keep their results independent of the
//! machine (fixed lanes and sum orders, no fused multiply-add, every intrinsic behind a proof of
//! its CPU feature) live in one place.

pub(crate) mod lanes;
pub mod neighbours;
pub(crate) mod outputs;
pub(crate) mod record;
mod scan;
pub(crate) mod scatter;
pub mod simd;
mod stencil;
pub(crate) mod upper;
