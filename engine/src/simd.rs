//! Run-time choice of the instruction set for the pair loops. The loops are written on fixed
//! lanes (see [`crate::lanes`]) and compiled twice: for the x86-64 baseline (SSE2, two f64 per
//! instruction) and with AVX2 enabled (four per instruction, three-operand forms). Neither
//! contracts a * b + c into a fused multiply-add (Rust never does), so both give the same bits,
//! and the faster one is taken wherever the CPU has it.

use std::sync::atomic::{AtomicBool, Ordering};

static BASELINE_ONLY: AtomicBool = AtomicBool::new(false);

/// Whether the pair loops take their AVX2 versions (the CPU has AVX2, and popcnt, which the
/// neighbour scan also uses).
#[inline]
pub fn avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        // Every AVX2 CPU has popcnt; the neighbour scan counts its accepted lanes with it.
        !BASELINE_ONLY.load(Ordering::Relaxed)
            && std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("popcnt")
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

/// Four values from each of four rows, transposed into registers: `out[f]` holds `rows[l][f]` in
/// lane l (four loads, eight shuffles).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) fn transpose4(rows: [&[f64; 4]; 4]) -> [std::arch::x86_64::__m256d; 4] {
    use std::arch::x86_64::*;
    // SAFETY: each row is four readable f64.
    #[allow(unsafe_code)]
    let a: [__m256d; 4] = std::array::from_fn(|l| unsafe { _mm256_loadu_pd(rows[l].as_ptr()) });
    let t0 = _mm256_unpacklo_pd(a[0], a[1]);
    let t1 = _mm256_unpackhi_pd(a[0], a[1]);
    let t2 = _mm256_unpacklo_pd(a[2], a[3]);
    let t3 = _mm256_unpackhi_pd(a[2], a[3]);
    [
        _mm256_permute2f128_pd::<0x20>(t0, t2),
        _mm256_permute2f128_pd::<0x20>(t1, t3),
        _mm256_permute2f128_pd::<0x31>(t0, t2),
        _mm256_permute2f128_pd::<0x31>(t1, t3),
    ]
}

/// Store `v` into lanes `4 half..4 half + 4` of an 8-lane array.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) fn store_half(dest: &mut [f64; 8], half: usize, v: std::arch::x86_64::__m256d) {
    let quarter: &mut [f64; 4] = (&mut dest[4 * half..4 * half + 4]).try_into().unwrap();
    // SAFETY: four writable f64.
    #[allow(unsafe_code)]
    unsafe {
        std::arch::x86_64::_mm256_storeu_pd(quarter.as_mut_ptr(), v);
    };
}

/// Define `$name`, which runs `$body` (an `#[inline(always)]` function of the same signature and
/// one more const generic, `AVX2: bool`, true in the copy compiled with AVX2 (and popcnt)
/// enabled, so the body may call AVX2 intrinsics there) compiled with AVX2 where [`avx2`] says
/// so, else as compiled for the baseline.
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
                #[target_feature(enable = "avx2,popcnt")]
                #[allow(clippy::too_many_arguments)]
                fn with_avx2<$($gen: $bound,)* $(const $cg: $cty,)*>($($arg: $ty),*) {
                    $body::<$($gen,)* $($cg,)* true>($($arg),*)
                }
                if $crate::simd::avx2() {
                    // SAFETY: the CPU supports AVX2 and popcnt, checked at run time just above.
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
