//! Run-time choice of the instruction set for the pair loops. The loops are written on fixed
//! lanes (see [`crate::lanes`]) and compiled twice: for the x86-64 baseline (SSE2, two f64 per
//! instruction) and with AVX2 enabled (four per instruction, three-operand forms). Neither
//! contracts a * b + c into a fused multiply-add (Rust never does), so both give the same bits,
//! and the faster one is taken wherever the CPU has it.

use std::sync::atomic::{AtomicBool, Ordering};

static BASELINE_ONLY: AtomicBool = AtomicBool::new(false);

/// Whether the pair loops take their AVX2 versions.
#[inline]
pub fn avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        !BASELINE_ONLY.load(Ordering::Relaxed) && std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Keep the pair loops on the baseline instruction set (`true`), or let them use AVX2 where the
/// CPU has it (`false`, the default). For tests and benchmarks of the two paths; results are the
/// same bits either way.
pub fn set_baseline_only(on: bool) {
    BASELINE_ONLY.store(on, Ordering::Relaxed);
}

/// Define `$name`, which runs `$body` (an `#[inline(always)]` function of the same signature and
/// one more const generic, `AVX2: bool`, true in the copy compiled with AVX2 enabled, so the body
/// may call AVX2 intrinsics there) compiled with AVX2 where [`avx2`] says so, else as compiled
/// for the baseline.
macro_rules! dispatch {
    (
        $(#[$meta:meta])*
        fn $name:ident < $($gen:ident : $bound:path),* ; $(const $cg:ident : $cty:ty),* >
        ( $($arg:ident : $ty:ty),* $(,)? ) => $body:ident
    ) => {
        $(#[$meta])*
        #[allow(clippy::too_many_arguments)]
        fn $name<$($gen: $bound,)* $(const $cg: $cty,)*>($($arg: $ty),*) {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2")]
                #[allow(clippy::too_many_arguments)]
                fn with_avx2<$($gen: $bound,)* $(const $cg: $cty,)*>($($arg: $ty),*) {
                    $body::<$($gen,)* $($cg,)* true>($($arg),*)
                }
                if $crate::simd::avx2() {
                    // SAFETY: the CPU supports AVX2, checked at run time just above.
                    #[allow(unsafe_code)]
                    unsafe {
                        return with_avx2::<$($gen,)* $($cg,)*>($($arg),*);
                    }
                }
            }
            $body::<$($gen,)* $($cg,)* false>($($arg),*)
        }
    };
}
pub(crate) use dispatch;
