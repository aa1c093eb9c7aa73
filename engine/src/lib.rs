//! reynolds-engine: grad-h SPH hydrodynamics in a periodic box, for studies of driven turbulence
//! (Price 2012). It knows nothing of studies, caches or files: it advances particles, reports
//! diagnostics and encodes checkpoints as bytes.
//!
//! Entry point: [`Simulation::new`] then [`Simulation::step`]. Physics reference:
//! `docs/physics.md` (kernels, grad-h density, momentum equation, viscosity, driving, analysis).

#![warn(missing_docs)]

pub mod analysis;
pub mod checkpoint;
pub mod config;
pub(crate) mod density;
pub mod diagnostics;
pub mod domain;
pub mod driving;
pub mod eos;
pub mod error;
pub(crate) mod force;
pub mod glass;
pub mod gradients;
pub mod initial;
pub mod integrator;
pub mod kernel;
pub mod mach_calibration;
pub mod memory;
pub(crate) mod pairs;
pub mod particles;
pub mod phantom_trace;
pub mod reduce;
#[cfg(test)]
mod test_rng;
pub mod timing;
pub mod viscosity;

pub use pairs::{neighbours, simd};

pub use config::{EngineConfig, Eos, Switch};
pub use diagnostics::Diagnostics;
pub use domain::PeriodicBox;
pub use driving::{DrivingConfig, DrivingKind, DrivingSchedule, ForcingSpectrum};
pub use error::{EngineError, Result, UnknownName};
pub use initial::Lattice;
pub use integrator::{Simulation, StepReport};
pub use kernel::KernelKind;
pub use memory::MemoryUse;
pub use pairs::upper::NeighbourLists;
pub use particles::Particles;
pub use timing::StepTimings;

/// Version of the engine's physics. Bump whenever a change alters results, so cached results
/// computed by an older engine are never reused, and pin the new results in [`MODEL_DIGESTS`].
// 2: Cullen & Dehnen runs take div v and curl v from the matrix-corrected grad v; curl sign fixed.
// 3: pair sums kept per lane (blocks of 8 neighbours) and combined in a fixed tree.
// 4: search margin 2% (was 5%): fewer listed pairs outside the support, so the lanes sum in
//    another order (the same physics to rounding).
// 5: the force takes each pair once for both particles (slabs in three phases) where the grid
//    has four slabs or more, and the Cullen & Dehnen gradient sums run on lanes: sums in another
//    order (the same physics to rounding). The golden viscous run moved from 8^3 to 16^3 to
//    cover the pairwise force.
// 6: without the Cullen & Dehnen switch, the density's first iteration takes each pair once
//    (slabs in the force's three phases) where the grid has four slabs or more: sums in another
//    order (the same physics to rounding). The golden run gained a 16^3 constant-alpha box, which
//    takes that path.
// 7: with the Cullen & Dehnen switch too, the density's first iteration takes each pair once
//    where the grid has four slabs or more, the gradient sums with it: sums in another order
//    (the same physics to rounding). Runs without that switch are bit for bit as in 6.
// 8: a particle settled by a Newton-Raphson step takes Omega carried to the accepted h (by
//    dOmega/dh, from one more kernel sum) instead of the last iterate's: a first-order change,
//    the bias the tolerance left in every force.
// 9: h predicted to second order (div v extrapolated to mid-step from its last two evaluations):
//    most particles settle on the first Newton-Raphson step, at another h within the tolerance.
// 10: the neighbour lists come from a single-precision test widened by margins that cover its
//    rounding: every pair within the reach as before, and some a few parts in 10^5 of a
//    reach beyond it, which add zero terms but move the lane sums' order (the same physics to
//    rounding).
// 11: checkpoint format 5, without curl v (only runs that read it, with the Balsara limiter or
//    the Cullen & Dehnen switch, sum and hold it): the same physics bit for bit (the golden run
//    of 10 with its checkpoints written without curl v gives 11's digest), other checkpoint
//    bytes, which 10's cached segments could not be resumed from.
// 12: the neighbour grid's cells a search reach wide with a pruned 3^3 stencil (they were half
//    a reach wide with a pruned 5^3 one): particles sorted by the larger cells, so every sum
//    takes its terms in another order (the same pairs, the same physics to rounding); and a
//    pair's 1 / r as r (1 / r^2) (`pairs::lanes::distance`), within 1.5 ulp of it.
pub const MODEL_VERSION: u32 = 12;

/// blake3 of the checkpoint bytes of the golden run (`engine/tests/golden.rs`) for each model
/// version, oldest first: the test fails when results change. A change of results must add a row
/// with a bumped [`MODEL_VERSION`] (versions before 4 were never pinned).
pub const MODEL_DIGESTS: &[(u32, &str)] = &[
    (
        4,
        "b73caa95da00239f3cdf18f8de9e6afe42e4868b18b0e1ad3af6aafdaa2b8f00",
    ),
    (
        5,
        "aa026d90ac3f6257165c598640bca850dc834b67943517284fed8012fc8740a4",
    ),
    (
        6,
        "634bc332d3067896b4a5fc5a7ee480f0f594d916ba43c03e3dff85d6198a54c2",
    ),
    (
        7,
        "821c9cdf0c7c8b85e5dac3cbf7e1815889dae0431fd5da63e2c0134d95bf4da9",
    ),
    (
        8,
        "280a63888c24ccc22369d5db4f8c710c4076df30302e629374a9391d1af5146e",
    ),
    (
        9,
        "2e4d230197a67a4dd11cf9a95f14a8b37594d956fd8902bd6e555ee301ef467e",
    ),
    (
        10,
        "1e52067d124a16eab7c711e7bebffef4f5ddfe13e3f9edbd524ebea151338ed7",
    ),
    (
        11,
        "fe8d5789142df575c126045109715dc672ff5afa61143423d5142d40ec12729f",
    ),
    (
        12,
        "8e04d52c5bfb1393516d0758f64e5354b20a151cb1d9545f0092cb1246f20675",
    ),
];
