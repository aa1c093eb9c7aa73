//! The neighbour test over a particle's candidate ranges, `SCAN` candidates per packed block,
//! accepted ones appended branch-free. The test runs in single precision on copies of the
//! positions and of each particle's reach R hs, widened by margins that cover every rounding
//! ([`margins`]), so a list holds every pair with r_ab < R max(hs_a, hs_b) and at most pairs a
//! few parts in 10^5 of a reach beyond it at 64^3, to which the kernels give nothing. Single
//! precision puts twice the candidates in a register and halves the bytes the scan reads: the
//! scan was a quarter of the density solve. The plain scan is written so that the compiler
//! packs it; on a path with AVX2 the scan is written with intrinsics (a compressing permute from
//! a table, popcnt for the count), the same test per candidate in the same order, so the same
//! lists on every path.

#[cfg(target_arch = "x86_64")]
use super::simd::Avx2;
use super::simd::Isa;

/// Candidates per packed block of the list scan (one AVX2 register of f32).
pub(super) const SCAN: usize = 8;

/// For each 8-lane mask, the set lanes in order (the rest padded with 0): the permutation of the
/// AVX2 scan's compressing store (AVX2 has no compress instruction; the scan counts the accepted
/// lanes with popcnt).
const COMPRESS: [[u32; SCAN]; 1 << SCAN] = {
    let mut table = [[0u32; SCAN]; 1 << SCAN];
    let mut mask = 0;
    while mask < 1 << SCAN {
        let (mut k, mut l) = (0, 0);
        while l < SCAN {
            if mask & (1 << l) != 0 {
                table[mask][k] = l as u32;
                k += 1;
            }
            l += 1;
        }
        mask += 1;
    }
    table
};

/// The contiguous particle ranges of one particle's candidates, with their image shifts, at most
/// `N`: the stencil makes at most one per cell, and none holds the particle itself (its own row
/// is split around it), so the scans need no self test.
pub(super) struct Ranges<const N: usize> {
    len: usize,
    /// Candidate slots the scans write: each range's length rounded up to whole blocks.
    slots: usize,
    list: [(u32, u32, [f32; 3]); N],
}

impl<const N: usize> Default for Ranges<N> {
    fn default() -> Self {
        Ranges {
            len: 0,
            slots: 0,
            list: [(0, 0, [0.0; 3]); N],
        }
    }
}

impl<const N: usize> Ranges<N> {
    /// Start a particle's ranges.
    #[inline(always)]
    pub(super) fn clear(&mut self) {
        self.len = 0;
        self.slots = 0;
    }

    /// Add particles `b0..b1` with image `shift` (a box side or zero per axis, rounded to single
    /// precision: the margin covers it).
    #[inline(always)]
    pub(super) fn push(&mut self, b0: u32, b1: u32, shift: [f64; 3]) {
        self.list[self.len] = (b0, b1, shift.map(|s| s as f32));
        self.len += 1;
        self.slots += (b1 - b0).div_ceil(SCAN as u32) as usize * SCAN;
    }
}

/// The arrays the scans read, in single precision: x, y, z of the sorted particles (rounded to
/// nearest) and their reaches, each followed by `SCAN` entries that never pass the test (x
/// infinite, reach zero), so a scan's last block may read past its range.
pub(super) struct Candidates<'a> {
    pub(super) x: &'a [f32],
    pub(super) y: &'a [f32],
    pub(super) z: &'a [f32],
    /// R hs widened by the margins ([`reaches`]), rounded up.
    pub(super) reach: &'a [f32],
    /// The absolute margin ([`margins`]), which the stencil's pruning adds to its reach too.
    pub(super) slack: f64,
}

/// Single-precision copy of `src` (one coordinate of every particle) into `dest`, padded with
/// `SCAN` entries of `fill`. The room is reserved exactly: extending and then resizing by the
/// padding would double a new allocation.
pub(super) fn pad(dest: &mut Vec<f32>, src: &[f64], fill: f32) {
    dest.clear();
    dest.reserve_exact(src.len() + SCAN);
    dest.extend(src.iter().map(|&v| v as f32));
    dest.resize(src.len() + SCAN, fill);
}

/// The margins of the single-precision test in a box whose largest side is `side`: an absolute
/// slack and a relative widening, each reach being (R hs + slack) widen. With u = 2^-24, each
/// coordinate and shift is within u side of its double and a separation's two subtractions add
/// at most u side each for a pair inside the reach, so a separation is within 5u side of the
/// exact one and r within sqrt(3) 5u side < 16u side = slack; the squares, the sums and the
/// reach's square then move the comparison by at most 4u relative, which widen^2 - 1 = 2^-17 =
/// 128u covers. So a pair with r < R max(hs_a, hs_b) exactly passes the test, and one that
/// passes lies within R hs (1 + 2^-18) + 2 slack: 5e-5 of a reach beyond it at 64^3 (L = 1),
/// 8e-4 at 1024^3.
pub(super) fn margins(side: f64) -> (f64, f64) {
    let u = f64::from(f32::EPSILON) / 2.0;
    (16.0 * u * side, 1.0 + 2f64.powi(-18))
}

/// The single-precision reaches of the particles at search lengths `hs` into `dest`, padded
/// with `SCAN` zeros: R hs widened by the box's [`margins`] `(slack, widen)`, rounded up.
pub(super) fn reaches(dest: &mut Vec<f32>, hs: &[f64], radius: f64, (slack, widen): (f64, f64)) {
    dest.clear();
    dest.reserve_exact(hs.len() + SCAN);
    dest.extend(hs.iter().map(|&h| {
        let reach = (radius * h + slack) * widen;
        let r = reach as f32;
        if f64::from(r) < reach {
            r.next_up()
        } else {
            r
        }
    }));
    dest.resize(hs.len() + SCAN, 0.0);
}

impl Candidates<'_> {
    /// Append to `out` the neighbours of `a` among particles `b0..b1` (which exclude `a`), whose
    /// images are offset by `shift` (subtracted from x_a - x_b, as [`pair_test`] does).
    /// Candidates are tested `SCAN` at a time on packed lanes, the last block masked (the arrays
    /// are padded so it may read past `b1`), and appended branch-free: every candidate is
    /// written, the end advances past neighbours.
    #[inline(always)]
    fn scan(&self, a: usize, b0: usize, b1: usize, shift: [f32; 3], out: &mut Vec<u32>) {
        let (xa, ya, za, ra) = (self.x[a], self.y[a], self.z[a], self.reach[a]);
        let n = b1 - b0;
        let blocks = n.div_ceil(SCAN);
        let len = out.len();
        out.resize(len + blocks * SCAN, 0);
        let slots = &mut out[len..];
        let end = b0 + blocks * SCAN;
        let (xs, ys, zs, rs) = (
            self.x[b0..end].as_chunks::<SCAN>().0,
            self.y[b0..end].as_chunks::<SCAN>().0,
            self.z[b0..end].as_chunks::<SCAN>().0,
            self.reach[b0..end].as_chunks::<SCAN>().0,
        );
        let mut k = 0;
        for j in 0..blocks {
            let (x, y, z, r) = (&xs[j], &ys[j], &zs[j], &rs[j]);
            let mut inside = [0usize; SCAN];
            for (l, v) in inside.iter_mut().enumerate() {
                let i = j * SCAN + l;
                *v =
                    usize::from(pair_test(xa, ya, za, ra, x[l], y[l], z[l], r[l], shift) & (i < n));
            }
            for (l, &v) in inside.iter().enumerate() {
                slots[k] = (b0 + j * SCAN + l) as u32;
                k += v;
            }
        }
        out.truncate(len + k);
    }

    /// Scan every range of `ranges` for neighbours of `a`: with [`scan`](Self::scan), or with
    /// [`scan_avx2`](Self::scan_avx2) on a path with AVX2 (`isa` holds its proof).
    #[inline(always)]
    pub(super) fn scan_ranges<I: Isa, const N: usize>(
        &self,
        isa: I,
        a: usize,
        ranges: &Ranges<N>,
        out: &mut Vec<u32>,
    ) {
        #[cfg(target_arch = "x86_64")]
        if let Some(avx2) = isa.avx2() {
            // SAFETY: `avx2` proves that the CPU has AVX2 and popcnt (only detection makes an
            // `Avx2`).
            #[allow(unsafe_code)]
            unsafe {
                self.scan_avx2(avx2, a, ranges, out);
            };
            return;
        }
        for r in &ranges.list[..ranges.len] {
            self.scan(a, r.0 as usize, r.1 as usize, r.2, out);
        }
    }

    /// [`scan`](Self::scan) over all of a particle's ranges, written with AVX2 intrinsics (the
    /// compiler's own vectorisation of the masked, compacting loop spills and stays two lanes
    /// wide). The same operations in the same order per candidate, so the same lists. Full
    /// blocks take no mask; a range's last, partial block drops the lanes past its end.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,popcnt")]
    fn scan_avx2<const N: usize>(&self, _: Avx2, a: usize, ranges: &Ranges<N>, out: &mut Vec<u32>) {
        use std::arch::x86_64::*;
        // Every block stores SCAN slots, accepted or not.
        let slots_needed = ranges.slots;
        let ranges = &ranges.list[..ranges.len];
        let xa = _mm256_set1_ps(self.x[a]);
        let ya = _mm256_set1_ps(self.y[a]);
        let za = _mm256_set1_ps(self.z[a]);
        let ra = _mm256_set1_ps(self.reach[a]);
        let len = out.len();
        out.reserve(slots_needed);
        let dst = out.as_mut_ptr();
        let mut k = len;
        for &(b0, b1, shift) in ranges {
            let (b0, n) = (b0 as usize, (b1 - b0) as usize);
            let (sx, sy, sz) = (
                _mm256_set1_ps(shift[0]),
                _mm256_set1_ps(shift[1]),
                _mm256_set1_ps(shift[2]),
            );
            // One block of candidates b0 + o.., keeping the lanes of `live`.
            macro_rules! block {
                ($o:expr, $live:expr) => {{
                    let o = $o;
                    // SAFETY: the padded arrays hold SCAN entries past the last particle, so a
                    // block starting inside the range (b0 + o < b1 <= n_particles) is readable.
                    #[allow(unsafe_code)]
                    let (x, y, z, r) = unsafe {
                        (
                            _mm256_loadu_ps(self.x.as_ptr().add(b0 + o)),
                            _mm256_loadu_ps(self.y.as_ptr().add(b0 + o)),
                            _mm256_loadu_ps(self.z.as_ptr().add(b0 + o)),
                            _mm256_loadu_ps(self.reach.as_ptr().add(b0 + o)),
                        )
                    };
                    let dx = _mm256_sub_ps(_mm256_sub_ps(xa, x), sx);
                    let dy = _mm256_sub_ps(_mm256_sub_ps(ya, y), sy);
                    let dz = _mm256_sub_ps(_mm256_sub_ps(za, z), sz);
                    let r2 = _mm256_add_ps(
                        _mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)),
                        _mm256_mul_ps(dz, dz),
                    );
                    // max_ps(a, b) is a > b ? a : b, the plain test's select.
                    let reach = _mm256_max_ps(ra, r);
                    let hit = _mm256_cmp_ps::<_CMP_LT_OQ>(r2, _mm256_mul_ps(reach, reach));
                    let mask = _mm256_movemask_ps(hit) as usize & $live;
                    // Append the accepted lanes in order: one store of the compressed indices
                    // (slots beyond the new end are overwritten later or never become part of
                    // the list).
                    let pick = &COMPRESS[mask];
                    // SAFETY: the table row holds SCAN u32; k + SCAN <= len + slots_needed,
                    // which was reserved.
                    #[allow(unsafe_code)]
                    unsafe {
                        let lanes = _mm256_loadu_si256(pick.as_ptr().cast());
                        let base = _mm256_set1_epi32((b0 + o) as i32);
                        _mm256_storeu_si256(dst.add(k).cast(), _mm256_add_epi32(base, lanes));
                    }
                    k += mask.count_ones() as usize;
                }};
            }
            let full = n / SCAN * SCAN;
            for o in (0..full).step_by(SCAN) {
                block!(o, (1 << SCAN) - 1);
            }
            if full < n {
                block!(full, (1 << (n - full)) - 1);
            }
        }
        // SAFETY: the first k entries were written (k <= len + slots_needed <= capacity).
        #[allow(unsafe_code)]
        unsafe {
            out.set_len(k);
        };
    }
}

/// The neighbour test of one pair in single precision, as every scan makes it: the separation
/// (x_a - x_b) - shift per axis, exactly antisymmetric like [`crate::domain::PeriodicBox::sep`],
/// its square summed x, y, z, against the larger reach squared (`a > b ? a : b`, the packed max's
/// select).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn pair_test(
    xa: f32,
    ya: f32,
    za: f32,
    ra: f32,
    xb: f32,
    yb: f32,
    zb: f32,
    rb: f32,
    shift: [f32; 3],
) -> bool {
    let dx = (xa - xb) - shift[0];
    let dy = (ya - yb) - shift[1];
    let dz = (za - zb) - shift[2];
    let r2 = dx * dx + dy * dy + dz * dz;
    let reach = if ra > rb { ra } else { rb };
    r2 < reach * reach
}
