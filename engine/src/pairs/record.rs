//! The per-particle record of the pair loops and its gather into lanes. A loop over a
//! particle's neighbours reads each neighbour's inputs from one packed record (not a dozen
//! arrays) and transposes them into the structure-of-arrays blocks of [`super::lanes`], where the
//! arithmetic runs on packed lanes. The density and force loops share the records and this
//! gather, so neither depends on the other.

use super::lanes::{Lanes, LANES};
#[cfg(target_arch = "x86_64")]
use super::simd::Avx2;
use super::simd::Isa;

/// Per-particle inputs of the pair loops, packed once per step into one record so that gathering
/// a neighbour touches one or two cache lines instead of a line in each of a dozen arrays. The
/// density solve reads the first eight (and fills the rest; its own hinv is unused), the force
/// all of them. The twelve fields a force neighbour contributes come first, in three groups of
/// four that the AVX2 gather transposes in registers.
#[derive(Clone, Copy, Debug, Default)]
#[repr(C)]
pub(crate) struct Record {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    /// Predicted velocity.
    pub vx: f64,
    pub vy: f64,
    pub vz: f64,
    pub hinv: f64,
    pub m: f64,
    /// P / (Omega rho^2).
    pub pfac: f64,
    /// 1 / (Omega rho), multiplies -1/2 v_sig v.r to give q / (Omega rho^2).
    pub qfac: f64,
    /// alpha cs, the viscous signal speed at rest (alpha as the force uses it: times the
    /// Balsara factor where that is on).
    pub acs: f64,
    /// Beta as the signal speed uses it: beta, or alpha beta where beta scales with alpha.
    pub beta: f64,
    /// Sound speed.
    pub cs: f64,
    /// Density (for the explicit viscosity's dynamic coefficients).
    pub rho: f64,
}

impl Record {
    /// Fields 4g..4g + 4 (g < 3: x y z vx, vy vz hinv m, pfac qfac acs beta) as one array.
    #[inline(always)]
    pub(crate) fn group(&self, g: usize) -> &[f64; 4] {
        assert!(g < 3);
        // SAFETY: `repr(C)` with fourteen f64 fields and no padding, so fields 4g..4g + 4 are
        // four consecutive f64 inside the record, borrowed for as long as it is.
        #[allow(unsafe_code)]
        unsafe {
            &*(self as *const Record)
                .cast::<f64>()
                .add(4 * g)
                .cast::<[f64; 4]>()
        }
    }
}

/// The first `G` four-field groups ([`Record::group`]) of the records `idx`, transposed into
/// lanes: `dest[g][f][l]` = field f of group g of record `idx[l]`. On a path with AVX2 (`isa`
/// holds its proof), four records at a time by a 4 x 4 transpose in registers (the same values,
/// moved fewer times).
#[inline(always)]
pub(crate) fn gather_groups<I: Isa, const G: usize>(
    isa: I,
    recs: &[Record],
    idx: &[u32; LANES],
    dest: [[&mut Lanes; 4]; G],
) {
    #[cfg(target_arch = "x86_64")]
    if let Some(avx2) = isa.avx2() {
        gather_groups_avx2(avx2, recs, idx, dest);
        return;
    }
    let mut dest = dest;
    for (l, &b) in idx.iter().enumerate() {
        let rec = &recs[b as usize];
        for (g, d) in dest.iter_mut().enumerate() {
            for (f, &v) in rec.group(g).iter().enumerate() {
                d[f][l] = v;
            }
        }
    }
}

/// [`gather_groups`] with AVX2: one packed compare bounds the eight indices, then each half of
/// the block is a 4 x 4 transpose per group.
///
/// This and its helpers are not `#[target_feature]` functions but always inlined ones, whose
/// intrinsics the `Avx2` proof makes sound to call: inlined into a pair loop's AVX2 copy they
/// compile to its instructions whatever LLVM's inlining budget says (as target-feature
/// functions they were outlined from the force loop by unrelated changes, +15% its time).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn gather_groups_avx2<const G: usize>(
    avx2: Avx2,
    recs: &[Record],
    idx: &[u32; LANES],
    mut dest: [[&mut Lanes; 4]; G],
) {
    use std::arch::x86_64::*;
    // One bound test for the whole block (a packed unsigned max) in place of one per lane.
    let last = u32::try_from(recs.len()).map_or(u32::MAX, |n| n.wrapping_sub(1));
    // SAFETY: `avx2` proves the CPU has AVX2 (only detection makes one), all these intrinsics
    // need; `idx` is 8 readable u32.
    #[allow(unsafe_code)]
    let inside = unsafe {
        let lanes = _mm256_loadu_si256(idx.as_ptr().cast());
        let last = _mm256_set1_epi32(last as i32);
        let inside = _mm256_cmpeq_epi32(_mm256_max_epu32(lanes, last), last);
        _mm256_movemask_epi8(inside) == -1
    };
    assert!(
        !recs.is_empty() && inside,
        "neighbour indices {idx:?} beyond {} records",
        recs.len()
    );
    for half in 0..LANES / 4 {
        // SAFETY: every index is at most recs.len() - 1 (the packed compare above).
        #[allow(unsafe_code)]
        let rec: [&Record; 4] =
            std::array::from_fn(|l| unsafe { recs.get_unchecked(idx[4 * half + l] as usize) });
        for (g, d) in dest.iter_mut().enumerate() {
            let fields = transpose4(avx2, std::array::from_fn(|l| rec[l].group(g)));
            for (d, v) in d.iter_mut().zip(fields) {
                store_half(avx2, d, half, v);
            }
        }
    }
}

/// Four values from each of four rows, transposed into registers: `out[f]` holds `rows[l][f]` in
/// lane l (four loads, eight shuffles).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn transpose4(_: Avx2, rows: [&[f64; 4]; 4]) -> [std::arch::x86_64::__m256d; 4] {
    use std::arch::x86_64::*;
    // SAFETY: the `Avx2` proof: the CPU has AVX2; each row is four readable f64.
    #[allow(unsafe_code)]
    unsafe {
        let a: [__m256d; 4] = std::array::from_fn(|l| _mm256_loadu_pd(rows[l].as_ptr()));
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
}

/// Store `v` into lanes `4 half..4 half + 4` of an 8-lane array.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn store_half(_: Avx2, dest: &mut [f64; 8], half: usize, v: std::arch::x86_64::__m256d) {
    let quarter: &mut [f64; 4] = (&mut dest[4 * half..4 * half + 4]).try_into().unwrap();
    // SAFETY: the `Avx2` proof: the CPU has AVX2; four writable f64.
    #[allow(unsafe_code)]
    unsafe {
        std::arch::x86_64::_mm256_storeu_pd(quarter.as_mut_ptr(), v);
    };
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pairs::simd::{Avx2, Avx512, Baseline};

    fn gathered<I: Isa>(isa: I, recs: &[Record], idx: &[u32; LANES]) -> [[Lanes; 4]; 3] {
        let mut out = [[[0.0; LANES]; 4]; 3];
        let [a, b, c] = &mut out;
        let [a0, a1, a2, a3] = a;
        let [b0, b1, b2, b3] = b;
        let [c0, c1, c2, c3] = c;
        gather_groups::<I, 3>(
            isa,
            recs,
            idx,
            [[a0, a1, a2, a3], [b0, b1, b2, b3], [c0, c1, c2, c3]],
        );
        out
    }

    /// Every path the CPU has moves the same values: field f of group g of record idx[l] into
    /// lane l of `dest[g][f]`.
    #[test]
    fn every_path_gathers_the_same_lanes() {
        let recs: Vec<Record> = (0..20)
            .map(|i| {
                let v = |k: usize| f64::from(i) * 100.0 + k as f64;
                Record {
                    x: v(0),
                    y: v(1),
                    z: v(2),
                    vx: v(3),
                    vy: v(4),
                    vz: v(5),
                    hinv: v(6),
                    m: v(7),
                    pfac: v(8),
                    qfac: v(9),
                    acs: v(10),
                    beta: v(11),
                    cs: v(12),
                    rho: v(13),
                }
            })
            .collect();
        let idx = [19, 0, 7, 7, 3, 12, 1, 19];
        let base = gathered(Baseline, &recs, &idx);
        for (g, group) in base.iter().enumerate() {
            for (f, lanes) in group.iter().enumerate() {
                for (l, &v) in lanes.iter().enumerate() {
                    assert_eq!(v, f64::from(idx[l]) * 100.0 + (4 * g + f) as f64);
                }
            }
        }
        if let Some(isa) = Avx2::detect() {
            assert_eq!(gathered(isa, &recs, &idx), base);
        }
        if let Some(isa) = Avx512::detect() {
            assert_eq!(gathered(isa, &recs, &idx), base);
        }
    }
}
