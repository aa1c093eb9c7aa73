//! The neighbour test over a particle's candidate ranges: r_ab < R max(hs_a, hs_b), `SCAN`
//! candidates per packed block, accepted ones appended branch-free. The plain scan is written so
//! that the compiler packs it; on a path with AVX2 the scan is written with intrinsics (a
//! compressing store from a table, popcnt for the count), the same test per candidate in the same
//! order, so the same lists on every path.

#[cfg(target_arch = "x86_64")]
use super::simd::Avx2;
use super::simd::Isa;

/// Candidates per packed block of the list scan (one AVX2 register of f64).
pub(super) const SCAN: usize = 4;

/// For each 4-lane mask, the set lanes in order (the rest padded with 0) and then their number:
/// the compressing store of the AVX2 scan (AVX2 has no compress instruction; the scan counts
/// the accepted lanes with popcnt).
const COMPRESS: [[u32; SCAN + 1]; 1 << SCAN] = {
    let mut table = [[0u32; SCAN + 1]; 1 << SCAN];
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
        table[mask][SCAN] = k as u32;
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
    list: [(u32, u32, [f64; 3]); N],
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

    /// Add particles `b0..b1` with image `shift`.
    #[inline(always)]
    pub(super) fn push(&mut self, b0: u32, b1: u32, shift: [f64; 3]) {
        self.list[self.len] = (b0, b1, shift);
        self.len += 1;
        self.slots += (b1 - b0).div_ceil(SCAN as u32) as usize * SCAN;
    }
}

/// The arrays the scans read: x, y, z and the search smoothing lengths hs of the sorted
/// particles, each followed by `SCAN` entries that never pass the test (x infinite), so a scan's
/// last block may read past its range; and the kernel's support radius R.
pub(super) struct Candidates<'a> {
    pub(super) x: &'a [f64],
    pub(super) y: &'a [f64],
    pub(super) z: &'a [f64],
    pub(super) hs: &'a [f64],
    pub(super) radius: f64,
}

/// Pad `src` (one coordinate or hs of every particle) into `dest` with `SCAN` entries of `fill`.
/// The room is reserved exactly first: extending to `src` and then resizing by the padding
/// would double a new allocation (8 bytes a particle lost per array).
pub(super) fn pad(dest: &mut Vec<f64>, src: &[f64], fill: f64) {
    dest.clear();
    dest.reserve_exact(src.len() + SCAN);
    dest.extend_from_slice(src);
    dest.resize(src.len() + SCAN, fill);
}

impl Candidates<'_> {
    /// Append to `out` the neighbours of `a` among particles `b0..b1` (which exclude `a`), whose
    /// images are offset by `shift` (subtracted from x_a - x_b; exactly antisymmetric, see
    /// [`crate::domain::PeriodicBox::sep`]). Candidates are tested `SCAN` at a time on packed
    /// lanes, the last block masked (the arrays are padded so it may read past `b1`), and
    /// appended branch-free: every candidate is written, the end advances past neighbours.
    #[inline(always)]
    fn scan(&self, a: usize, b0: usize, b1: usize, shift: [f64; 3], out: &mut Vec<u32>) {
        let (xa, ya, za, ha) = (self.x[a], self.y[a], self.z[a], self.hs[a]);
        let radius = self.radius;
        let n = b1 - b0;
        let blocks = n.div_ceil(SCAN);
        let len = out.len();
        out.resize(len + blocks * SCAN, 0);
        let slots = &mut out[len..];
        let end = b0 + blocks * SCAN;
        let (xs, ys, zs, hs) = (
            self.x[b0..end].as_chunks::<SCAN>().0,
            self.y[b0..end].as_chunks::<SCAN>().0,
            self.z[b0..end].as_chunks::<SCAN>().0,
            self.hs[b0..end].as_chunks::<SCAN>().0,
        );
        let mut k = 0;
        for j in 0..blocks {
            let (x, y, z, h) = (&xs[j], &ys[j], &zs[j], &hs[j]);
            let mut inside = [0usize; SCAN];
            for (l, v) in inside.iter_mut().enumerate() {
                let i = j * SCAN + l;
                let dx = (xa - x[l]) - shift[0];
                let dy = (ya - y[l]) - shift[1];
                let dz = (za - z[l]) - shift[2];
                let r2 = dx * dx + dy * dy + dz * dz;
                let reach = radius * if ha > h[l] { ha } else { h[l] };
                *v = usize::from((r2 < reach * reach) & (i < n));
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
        let xa = _mm256_set1_pd(self.x[a]);
        let ya = _mm256_set1_pd(self.y[a]);
        let za = _mm256_set1_pd(self.z[a]);
        let ha = _mm256_set1_pd(self.hs[a]);
        let radius = _mm256_set1_pd(self.radius);
        let len = out.len();
        out.reserve(slots_needed);
        let dst = out.as_mut_ptr();
        let mut k = len;
        for &(b0, b1, shift) in ranges {
            let (b0, n) = (b0 as usize, (b1 - b0) as usize);
            let (sx, sy, sz) = (
                _mm256_set1_pd(shift[0]),
                _mm256_set1_pd(shift[1]),
                _mm256_set1_pd(shift[2]),
            );
            // One block of candidates b0 + o.., keeping the lanes of `live`.
            macro_rules! block {
                ($o:expr, $live:expr) => {{
                    let o = $o;
                    // SAFETY: the padded arrays hold SCAN entries past the last particle, so a
                    // block starting inside the range (b0 + o < b1 <= n_particles) is readable.
                    #[allow(unsafe_code)]
                    let (x, y, z, h) = unsafe {
                        (
                            _mm256_loadu_pd(self.x.as_ptr().add(b0 + o)),
                            _mm256_loadu_pd(self.y.as_ptr().add(b0 + o)),
                            _mm256_loadu_pd(self.z.as_ptr().add(b0 + o)),
                            _mm256_loadu_pd(self.hs.as_ptr().add(b0 + o)),
                        )
                    };
                    let dx = _mm256_sub_pd(_mm256_sub_pd(xa, x), sx);
                    let dy = _mm256_sub_pd(_mm256_sub_pd(ya, y), sy);
                    let dz = _mm256_sub_pd(_mm256_sub_pd(za, z), sz);
                    let r2 = _mm256_add_pd(
                        _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy)),
                        _mm256_mul_pd(dz, dz),
                    );
                    // max_pd(a, b) is a > b ? a : b, the scalar scan's select.
                    let reach = _mm256_mul_pd(radius, _mm256_max_pd(ha, h));
                    let hit = _mm256_cmp_pd::<_CMP_LT_OQ>(r2, _mm256_mul_pd(reach, reach));
                    let mask = _mm256_movemask_pd(hit) as usize & $live;
                    // Append the accepted lanes in order: one store of the compressed indices
                    // (slots beyond the new end are overwritten later or never become part of
                    // the list).
                    let pick = &COMPRESS[mask];
                    // SAFETY: the table row holds SCAN + 1 u32; k + SCAN <= len + slots_needed,
                    // which was reserved.
                    #[allow(unsafe_code)]
                    unsafe {
                        let lanes = _mm_loadu_si128(pick.as_ptr().cast());
                        let base = _mm_set1_epi32((b0 + o) as i32);
                        _mm_storeu_si128(dst.add(k).cast(), _mm_add_epi32(base, lanes));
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
