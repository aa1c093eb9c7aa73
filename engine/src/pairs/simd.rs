//! The instruction sets of the pair loops, as types. The loops are written on fixed lanes (see
//! `pairs/lanes.rs`) and compiled once per path: for the x86-64 baseline (SSE2, two f64 per
//! instruction) and with AVX2 enabled (four per instruction, three-operand forms, and the AVX2
//! intrinsics of the neighbour scan and the record gather). Neither contracts a * b + c into a
//! fused multiply-add (Rust never does), so both give the same bits, and the faster one is taken
//! wherever the CPU has it.
//!
//! A path is a zero-sized token that proves the CPU has its instructions: `Baseline` always
//! exists; `Avx2` and `Avx512` have a private field and no public constructor, so outside
//! this module the only way to get one is `Avx2::detect` or `Avx512::detect`, which check
//! the CPU at run time (and honour [`set_ceiling`]). Every `#[target_feature]` function of the
//! engine takes an `Avx2` argument, so calling one (an `unsafe` call from code not compiled with
//! the feature) needs a value that only detection makes: an AVX2 path cannot be reached without
//! the check, and the `unsafe` at each call site rests on the token alone. The loops are generic
//! over `Isa`, which the three tokens implement, and take the token as an argument;
//! `dispatch!` detects the best token once per call (a chunk of particles) and runs the loop's
//! copy monomorphised (and compiled) for it. The only ways around this are a struct literal in
//! this file, which only detection writes, or `unsafe` code conjuring a token (`mem::zeroed`,
//! `transmute`), which the crate's `unsafe_code` lint flags and review would have to accept; no
//! compile-fail test is kept for it.
//!
//! AVX-512 (`avx512f`, with AVX2 and popcnt, which its token carries) is detected, but has no
//! body of its own yet: an `Avx512` token runs the AVX2 copy of a loop, so its results are the
//! AVX2 (and baseline) ones by construction. The same bodies compiled with `avx512f` enabled as
//! a third copy should give the same bits too (still no contraction), but that copy is left until
//! it can be run against the others: the machine this was written on has no AVX-512.

use std::sync::atomic::{AtomicU8, Ordering};

/// An instruction-set path of the pair loops, slowest first.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Level {
    /// The x86-64 baseline (SSE2), or the plain build on other targets: always available.
    Baseline,
    /// AVX2 and popcnt.
    Avx2,
    /// AVX-512 Foundation, with AVX2 and popcnt (for now it runs the AVX2 copy of the loops).
    Avx512,
}

impl Level {
    /// Every path, slowest first.
    pub const ALL: [Level; 3] = [Level::Baseline, Level::Avx2, Level::Avx512];

    /// Whether this CPU has the instructions of the path (whatever the ceiling).
    pub fn supported(self) -> bool {
        match self {
            Level::Baseline => true,
            Level::Avx2 => cpu_has_avx2(),
            Level::Avx512 => cpu_has_avx512(),
        }
    }
}

/// The highest path the loops may take, as a `Level` discriminant.
static CEILING: AtomicU8 = AtomicU8::new(Level::Avx512 as u8);

/// Let the pair loops take at most `level` (the best the CPU has at or below it). For tests and
/// benchmarks of the paths; results are the same bits on every path. The default is the highest,
/// [`Level::Avx512`]. Process-wide.
pub fn set_ceiling(level: Level) {
    CEILING.store(level as u8, Ordering::Relaxed);
}

/// The highest path the loops may take (see [`set_ceiling`]).
pub fn ceiling() -> Level {
    match CEILING.load(Ordering::Relaxed) {
        0 => Level::Baseline,
        1 => Level::Avx2,
        _ => Level::Avx512,
    }
}

/// Keep the pair loops on the baseline instruction set (`true`), or let them take the best the
/// CPU has (`false`, the default): [`set_ceiling`] at [`Level::Baseline`] or at the highest.
pub fn set_baseline_only(on: bool) {
    set_ceiling(if on { Level::Baseline } else { Level::Avx512 });
}

/// The path the pair loops take now: the best the CPU has, up to the ceiling.
pub fn level() -> Level {
    Best::detect().level()
}

/// Whether the pair loops take their AVX2 code now (on the AVX2 path, or the AVX-512 one, which
/// runs it): the CPU has AVX2 and popcnt, and the ceiling allows it.
#[inline]
pub fn avx2() -> bool {
    Avx2::detect().is_some()
}

/// Whether the CPU has AVX2 and popcnt (the neighbour scan counts its accepted lanes with
/// popcnt; every AVX2 CPU has it).
#[inline]
fn cpu_has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("popcnt")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Whether the CPU has AVX-512 Foundation, and AVX2 and popcnt (which the AVX-512 token
/// carries: its path runs the AVX2 code).
#[inline]
fn cpu_has_avx512() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx512f") && cpu_has_avx2()
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// A path of the pair loops: the generic parameter of every loop compiled once per instruction
/// set, whose value the loop carries as the proof of what it may execute.
pub(crate) trait Isa: Copy + Send + Sync {
    /// The path this token stands for.
    const LEVEL: Level;

    /// The proof that the CPU has AVX2 and popcnt, where this path may use them.
    fn avx2(self) -> Option<Avx2>;
}

/// The baseline path: no instructions beyond the target's own, so anyone may make one.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Baseline;

/// Proof that the CPU has AVX2 and popcnt: made only by [`Avx2::detect`] (the private field
/// keeps every other module from writing `Avx2 { .. }`; no `Default`, no other constructor).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Avx2 {
    _private: (),
}

/// Proof that the CPU has AVX-512 Foundation, and AVX2 and popcnt: made only by
/// [`Avx512::detect`].
#[derive(Clone, Copy, Debug)]
pub(crate) struct Avx512 {
    avx2: Avx2,
}

impl Avx2 {
    /// The proof, where the CPU has AVX2 and popcnt and the ceiling allows the AVX2 path.
    #[inline]
    pub(crate) fn detect() -> Option<Avx2> {
        Avx2::detect_under(ceiling())
    }

    #[inline]
    fn detect_under(ceiling: Level) -> Option<Avx2> {
        (ceiling >= Level::Avx2 && cpu_has_avx2()).then_some(Avx2 { _private: () })
    }
}

impl Avx512 {
    /// The proof, where the CPU has AVX-512 Foundation (and AVX2 and popcnt) and the ceiling
    /// allows the AVX-512 path.
    #[inline]
    pub(crate) fn detect() -> Option<Avx512> {
        Avx512::detect_under(ceiling())
    }

    #[inline]
    fn detect_under(ceiling: Level) -> Option<Avx512> {
        (ceiling >= Level::Avx512 && cpu_has_avx512()).then_some(Avx512 {
            avx2: Avx2 { _private: () },
        })
    }
}

/// An AVX-512 CPU has AVX2 and popcnt (checked by [`Avx512::detect`]).
impl From<Avx512> for Avx2 {
    #[inline(always)]
    fn from(isa: Avx512) -> Avx2 {
        isa.avx2
    }
}

impl Isa for Baseline {
    const LEVEL: Level = Level::Baseline;

    #[inline(always)]
    fn avx2(self) -> Option<Avx2> {
        None
    }
}

impl Isa for Avx2 {
    const LEVEL: Level = Level::Avx2;

    #[inline(always)]
    fn avx2(self) -> Option<Avx2> {
        Some(self)
    }
}

impl Isa for Avx512 {
    const LEVEL: Level = Level::Avx512;

    #[inline(always)]
    fn avx2(self) -> Option<Avx2> {
        Some(self.avx2)
    }
}

/// The token of the best path, detected (up to the ceiling): what [`dispatch!`] matches on.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Best {
    Baseline(Baseline),
    Avx2(Avx2),
    Avx512(Avx512),
}

impl Best {
    /// Detect the best path the CPU has, up to the ceiling.
    #[inline]
    pub(crate) fn detect() -> Best {
        if let Some(isa) = Avx512::detect() {
            Best::Avx512(isa)
        } else if let Some(isa) = Avx2::detect() {
            Best::Avx2(isa)
        } else {
            Best::Baseline(Baseline)
        }
    }

    /// The path of the token.
    fn level(self) -> Level {
        match self {
            Best::Baseline(_) => Baseline::LEVEL,
            Best::Avx2(_) => Avx2::LEVEL,
            Best::Avx512(_) => Avx512::LEVEL,
        }
    }
}

/// Define `$name`, which runs `$body` (an `#[inline(always)]` function of the same signature with
/// one more type parameter, `I: Isa`, after the listed ones, and a first argument `isa: I`) for
/// the best path [`Best::detect`] finds: the copy of the body compiled with AVX2 and popcnt
/// enabled, given the AVX2 token (which the body passes to the intrinsics paths), or the copy
/// compiled for the baseline.
macro_rules! dispatch {
    (
        $(#[$meta:meta])*
        $vis:vis fn $name:ident < $($gen:ident : $bound:path),* ; $(const $cg:ident : $cty:ty),* >
        ( $($arg:ident : $ty:ty),* $(,)? ) $(-> $ret:ty)? => $body:ident
    ) => {
        $(#[$meta])*
        #[allow(clippy::too_many_arguments)]
        $vis fn $name<$($gen: $bound,)* $(const $cg: $cty,)*>($($arg: $ty),*) $(-> $ret)? {
            use $crate::pairs::simd::{Baseline, Best};
            #[cfg(target_arch = "x86_64")]
            use $crate::pairs::simd::Avx2;
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2,popcnt")]
            #[allow(clippy::too_many_arguments)]
            fn with_avx2<$($gen: $bound,)* $(const $cg: $cty,)*>(
                isa: Avx2,
                $($arg: $ty),*
            ) $(-> $ret)? {
                $body::<$($gen,)* Avx2, $($cg,)*>(isa, $($arg),*)
            }
            match Best::detect() {
                Best::Baseline(isa) => $body::<$($gen,)* Baseline, $($cg,)*>(isa, $($arg),*),
                #[cfg(target_arch = "x86_64")]
                Best::Avx2(isa) => {
                    // SAFETY: `isa` proves that the CPU has AVX2 and popcnt (only detection
                    // makes an `Avx2`).
                    #[allow(unsafe_code)]
                    unsafe {
                        with_avx2::<$($gen,)* $($cg,)*>(isa, $($arg),*)
                    }
                }
                // No AVX-512 body yet: the AVX2 copy, on the AVX2 proof that `isa` carries.
                #[cfg(target_arch = "x86_64")]
                Best::Avx512(isa) => {
                    // SAFETY: as above; an `Avx512` is made only where the CPU also has AVX2
                    // and popcnt.
                    #[allow(unsafe_code)]
                    unsafe {
                        with_avx2::<$($gen,)* $($cg,)*>(Avx2::from(isa), $($arg),*)
                    }
                }
                #[cfg(not(target_arch = "x86_64"))]
                Best::Avx2(_) | Best::Avx512(_) => {
                    unreachable!("no AVX2 or AVX-512 token off x86-64")
                }
            }
        }
    };
}
pub(crate) use dispatch;

#[cfg(test)]
mod tests {
    use super::*;

    /// Detection under each ceiling finds the paths the CPU has at or below it (without
    /// touching the process-wide ceiling, which other unit tests set while this one runs).
    #[test]
    fn detection_honours_the_cpu_and_the_ceiling() {
        assert!(Level::Baseline.supported());
        // The AVX-512 token carries the AVX2 one.
        assert!(!Level::Avx512.supported() || Level::Avx2.supported());
        for ceiling in Level::ALL {
            let avx2 = Avx2::detect_under(ceiling);
            assert_eq!(
                avx2.is_some(),
                ceiling >= Level::Avx2 && Level::Avx2.supported()
            );
            let avx512 = Avx512::detect_under(ceiling);
            assert_eq!(
                avx512.is_some(),
                ceiling >= Level::Avx512 && Level::Avx512.supported()
            );
            assert_eq!(avx2.and_then(Isa::avx2).is_some(), avx2.is_some());
            assert!(avx512.and_then(Isa::avx2).is_some() == avx512.is_some());
            assert!(Baseline.avx2().is_none());
        }
        assert!(Level::ALL.contains(&level()) && level().supported());
    }
}
