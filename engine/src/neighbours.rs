//! Periodic neighbour search: a cell grid (cells half a search reach wide with a pruned 5^3
//! stencil where every axis has room, else a full reach wide with 3^3 cells), particles
//! re-ordered by cell for locality, and per-particle neighbour lists built once per step and
//! shared by the density and force loops.
//!
//! A pair (a, b) is listed for a when r_ab < R max(hs_a, hs_b), with hs the *search* smoothing
//! length (the predicted h plus a margin). That covers both the gather sum of the density loop
//! (r < R h_a) and the symmetric force sum (r < R max(h_a, h_b)) as long as no h grows past its hs;
//! the density solver asks for a rebuild when one does. Lists are stored in fixed-size chunks of
//! particles, so the work split, and hence every result, is independent of the thread count.

use crate::domain::PeriodicBox;
use crate::pairs::simd::{self, Isa};
use crate::particles::Particles;
use rayon::prelude::*;

/// Candidates per packed block of the list scan (one AVX2 register of f64).
const SCAN: usize = 4;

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

/// Particles per chunk: the unit of parallel work in every pair loop. Fixed, so that results do
/// not depend on the number of threads.
pub const CHUNK: usize = 128;

/// Cells per search reach on the fine grid: smaller cells prune the stencil closer to the sphere
/// at the cost of more rows to visit.
const FINE: usize = 2;

/// Neighbour lists of one chunk of particles in compressed-row form.
#[derive(Clone, Debug, Default)]
pub struct ChunkList {
    /// `offsets[i]..offsets[i + 1]` indexes `indices` for the chunk's i-th particle.
    pub offsets: Vec<u32>,
    /// Neighbour indices (self excluded).
    pub indices: Vec<u32>,
}

/// The cell grid and the neighbour lists of the current particle order.
#[derive(Clone, Debug, Default)]
pub struct NeighbourSearch {
    dims: [usize; 3],
    /// Cells per search reach along each axis: `FINE` (pruned stencil) when every axis has at
    /// least 2 FINE + 1 of them, else 1 (the plain 27-cell stencil, also for tiny boxes).
    span: usize,
    /// The reach the grid was built for (largest radius * hs).
    reach: f64,
    cell_start: Vec<u32>,
    cell: Vec<u32>,
    counts: Vec<u32>,
    order: Vec<u32>,
    scratch: Vec<f64>,
    /// Padded copies of x, y, z and hs for the scans.
    padded: [Vec<f64>; 4],
    /// Lists per chunk of `CHUNK` consecutive particles.
    pub chunks: Vec<ChunkList>,
}

/// Number of cells along each axis for cells at least `reach` wide.
fn grid_dims(domain: &PeriodicBox, reach: f64) -> [usize; 3] {
    let mut d = [1usize; 3];
    for (axis, n) in d.iter_mut().enumerate() {
        let k = (domain.size[axis] / reach).floor();
        *n = if k.is_finite() {
            (k as usize).clamp(1, 1024)
        } else {
            1
        };
    }
    d
}

#[inline]
fn cell_coord(x: f64, l: f64, n: usize) -> usize {
    ((x / l * n as f64) as usize).min(n - 1)
}

/// Distinct neighbouring cell coordinates along one axis (all of them when the grid has fewer
/// than three cells there, so no cell is visited twice).
#[inline]
fn stencil(c: usize, n: usize) -> ([usize; 3], usize) {
    match n {
        1 => ([0, 0, 0], 1),
        2 => ([0, 1, 0], 2),
        _ => ([(c + n - 1) % n, c, (c + 1) % n], 3),
    }
}

/// The contiguous particle ranges of one particle's pruned stencil, with their image shifts: at
/// most one per stencil cell, and none holds the particle itself (its own row is split around
/// it), so the scans need no self test.
struct Ranges {
    len: usize,
    /// Candidate slots the scans write: each range's length rounded up to whole blocks.
    slots: usize,
    list: [(u32, u32, [f64; 3]); MAX_RANGES],
}

/// Stencil cells on the fine grid, (2 FINE + 1)^3, and one more for the range split around the
/// particle itself.
const MAX_RANGES: usize = (2 * FINE + 1) * (2 * FINE + 1) * (2 * FINE + 1) + 1;

impl Default for Ranges {
    fn default() -> Self {
        Ranges {
            len: 0,
            slots: 0,
            list: [(0, 0, [0.0; 3]); MAX_RANGES],
        }
    }
}

impl Ranges {
    /// Add particles `b0..b1` with image `shift`.
    #[inline(always)]
    fn push(&mut self, b0: u32, b1: u32, shift: [f64; 3]) {
        self.list[self.len] = (b0, b1, shift);
        self.len += 1;
        self.slots += (b1 - b0).div_ceil(SCAN as u32) as usize * SCAN;
    }
}

/// Read-only view of the sorted particles for list building.
struct Grid<'a> {
    dims: [usize; 3],
    reach: f64,
    cell_start: &'a [u32],
    cell: &'a [u32],
    x: &'a [f64],
    y: &'a [f64],
    z: &'a [f64],
    hs: &'a [f64],
    /// x, y, z and hs followed by `SCAN` entries that never pass the test, so a scan's last
    /// block may read past its range.
    px: &'a [f64],
    py: &'a [f64],
    pz: &'a [f64],
    phs: &'a [f64],
    radius: f64,
    domain: &'a PeriodicBox,
}

impl Grid<'_> {
    /// Cell coordinates of particle `a`.
    #[inline]
    fn coords(&self, a: usize) -> [usize; 3] {
        let (c, d) = (self.cell[a] as usize, self.dims);
        [c % d[0], (c / d[0]) % d[1], c / (d[0] * d[1])]
    }

    /// Append to `out` the neighbours of `a` among particles `b0..b1` (which exclude `a`), whose
    /// images are offset by `shift` (subtracted from x_a - x_b; exactly antisymmetric, see
    /// [`PeriodicBox::sep`]). Candidates are tested `SCAN` at a time on packed lanes, the last
    /// block masked (the arrays are padded so it may read past `b1`), and appended branch-free:
    /// every candidate is written, the end advances past neighbours.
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
            self.px[b0..end].as_chunks::<SCAN>().0,
            self.py[b0..end].as_chunks::<SCAN>().0,
            self.pz[b0..end].as_chunks::<SCAN>().0,
            self.phs[b0..end].as_chunks::<SCAN>().0,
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
    fn scan_ranges<I: Isa>(&self, isa: I, a: usize, ranges: &Ranges, out: &mut Vec<u32>) {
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
    fn scan_avx2(&self, _: simd::Avx2, a: usize, ranges: &Ranges, out: &mut Vec<u32>) {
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
                            _mm256_loadu_pd(self.px.as_ptr().add(b0 + o)),
                            _mm256_loadu_pd(self.py.as_ptr().add(b0 + o)),
                            _mm256_loadu_pd(self.pz.as_ptr().add(b0 + o)),
                            _mm256_loadu_pd(self.phs.as_ptr().add(b0 + o)),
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

    /// Neighbours of `a` on the fine grid (cells at least reach/S wide, at least 2S+1 per axis):
    /// the (2S+1)^3 stencil is pruned to the cells a sphere of the grid's reach around `a` can
    /// touch, and each row's surviving cells, adjacent in memory after the sort, are scanned as one
    /// range.
    #[inline(always)]
    fn gather_fine<I: Isa, const S: usize, const W: usize>(
        &self,
        isa: I,
        a: usize,
        ranges: &mut Ranges,
        out: &mut Vec<u32>,
    ) {
        let dims = self.dims;
        let size = self.domain.size;
        let cc = self.coords(a);
        let pos = [self.x[a], self.y[a], self.z[a]];
        // Per axis and stencil offset -S..=S: the cell index, the image shift and the squared
        // distance from the particle to the nearest face of that cell.
        let mut idx = [[0usize; W]; 3];
        let mut shift = [[0.0f64; W]; 3];
        let mut gap2 = [[0.0f64; W]; 3];
        for axis in 0..3 {
            let n = dims[axis] as isize;
            let w = size[axis] / dims[axis] as f64;
            let rel = pos[axis] - cc[axis] as f64 * w;
            for (o, off) in (-(S as isize)..=S as isize).enumerate() {
                let k = cc[axis] as isize + off;
                let (kw, sh) = if k < 0 {
                    (k + n, -size[axis])
                } else if k >= n {
                    (k - n, size[axis])
                } else {
                    (k, 0.0)
                };
                idx[axis][o] = kw as usize;
                shift[axis][o] = sh;
                // Gap to the cell: its near face is |off| - 1 cells beyond the particle's own.
                let g = if off < 0 {
                    rel + (-off - 1) as f64 * w
                } else if off > 0 {
                    (off as f64) * w - rel
                } else {
                    0.0
                }
                .max(0.0);
                gap2[axis][o] = g * g;
            }
        }
        // x offsets below wl lie left of the wrap, those from wr on right of it.
        let wl = S.saturating_sub(cc[0]);
        let wr = S + dims[0] - cc[0];
        let r2 = self.reach * self.reach;
        ranges.len = 0;
        ranges.slots = 0;
        for oz in 0..W {
            for oy in 0..W {
                let gyz = gap2[1][oy] + gap2[2][oz];
                if gyz >= r2 {
                    continue;
                }
                let row = dims[0] * (idx[1][oy] + dims[1] * idx[2][oz]);
                // Surviving x offsets form one interval lo..hi around the centre (the gaps grow
                // away from it), counted without branches.
                let mut lo = S;
                let mut hi = S + 1;
                for d in 1..=S {
                    lo -= usize::from(gap2[0][S - d] + gyz < r2);
                    hi += usize::from(gap2[0][S + d] + gyz < r2);
                }
                let (sy, sz) = (shift[1][oy], shift[2][oz]);
                let cell = |o: usize| row + idx[0][o];
                // Cells of one image shift (left of the wrap, unwrapped, right of it) are
                // adjacent in memory: one range each. The unwrapped group holds the centre.
                if lo < wl {
                    let (b0, b1) = (self.cell_start[cell(lo)], self.cell_start[cell(wl - 1) + 1]);
                    ranges.push(b0, b1, [shift[0][lo], sy, sz]);
                }
                let (m0, m1) = (lo.max(wl), hi.min(wr));
                let (b0, b1) = (self.cell_start[cell(m0)], self.cell_start[cell(m1 - 1) + 1]);
                if oy == S && oz == S {
                    // The particle's own row: leave it out.
                    ranges.push(b0, a as u32, [0.0; 3]);
                    ranges.push(a as u32 + 1, b1, [0.0; 3]);
                } else {
                    ranges.push(b0, b1, [0.0, sy, sz]);
                }
                if hi > wr {
                    let (b0, b1) = (self.cell_start[cell(wr)], self.cell_start[cell(hi - 1) + 1]);
                    ranges.push(b0, b1, [shift[0][wr], sy, sz]);
                }
            }
        }
        self.scan_ranges(isa, a, ranges, out);
    }

    /// Append the neighbours of `a` to `out`. With `SHIFTED` (at least three cells per axis) the
    /// periodic image of each stencil cell is one shift for all its particles, so the inner loop
    /// has no branch; the pair test is written (xa - xb) - shift so that it is exactly
    /// antisymmetric, like [`PeriodicBox::sep`], and picks the same image for listed pairs.
    #[inline]
    fn gather<const SHIFTED: bool>(&self, a: usize, out: &mut Vec<u32>) {
        let dims = self.dims;
        let size = self.domain.size;
        let cc = self.coords(a);
        let (sx, nsx) = stencil(cc[0], dims[0]);
        let (sy, nsy) = stencil(cc[1], dims[1]);
        let (sz, nsz) = stencil(cc[2], dims[2]);
        let shift = |axis: usize, k: usize| -> f64 {
            // Stencil cell k sits left of the particle's cell across the wrap: its particles'
            // image is at x - L, so x_a - x_b gains +L, i.e. shift = -L (and the mirror case).
            if !SHIFTED || k + 1 == cc[axis] || k == cc[axis] || k == cc[axis] + 1 {
                0.0
            } else if k > cc[axis] {
                -size[axis]
            } else {
                size[axis]
            }
        };
        let (xa, ya, za, ha) = (self.x[a], self.y[a], self.z[a], self.hs[a]);
        let radius = self.radius;
        for &kz in &sz[..nsz] {
            let shz = shift(2, kz);
            for &ky in &sy[..nsy] {
                let shy = shift(1, ky);
                let row = dims[0] * (ky + dims[1] * kz);
                for &kx in &sx[..nsx] {
                    let shx = shift(0, kx);
                    let c2 = row + kx;
                    let (b0, b1) = (
                        self.cell_start[c2] as usize,
                        self.cell_start[c2 + 1] as usize,
                    );
                    // Branch-free append: write every candidate, advance only past neighbours.
                    let mut len = out.len();
                    out.resize(len + (b1 - b0), 0);
                    for b in b0..b1 {
                        let (dx, dy, dz) = if SHIFTED {
                            (
                                (xa - self.x[b]) - shx,
                                (ya - self.y[b]) - shy,
                                (za - self.z[b]) - shz,
                            )
                        } else {
                            (
                                self.domain.sep(0, xa, self.x[b]),
                                self.domain.sep(1, ya, self.y[b]),
                                self.domain.sep(2, za, self.z[b]),
                            )
                        };
                        let r2 = dx * dx + dy * dy + dz * dz;
                        let reach = radius * ha.max(self.hs[b]);
                        out[len] = b as u32;
                        len += usize::from((r2 < reach * reach) & (b != a));
                    }
                    out.truncate(len);
                }
            }
        }
    }
}

simd::dispatch! {
    /// The lists of particles `start..end`, with the AVX2 scan where the CPU has it (the same
    /// lists: both scans evaluate the same expression per candidate).
    fn lists_of<;>(
        grid: &Grid,
        fine: bool,
        shifted: bool,
        start: usize,
        end: usize,
        list: &mut ChunkList,
    ) => lists
}

/// `isa`: the path [`lists_of`] found, whose proof lets the scan use its instructions.
#[inline(always)]
fn lists<I: Isa>(
    isa: I,
    grid: &Grid,
    fine: bool,
    shifted: bool,
    start: usize,
    end: usize,
    list: &mut ChunkList,
) {
    list.offsets.clear();
    list.indices.clear();
    list.offsets.push(0);
    let mut ranges = Ranges::default();
    for a in start..end {
        if fine {
            grid.gather_fine::<I, FINE, { 2 * FINE + 1 }>(isa, a, &mut ranges, &mut list.indices);
        } else if shifted {
            grid.gather::<true>(a, &mut list.indices);
        } else {
            grid.gather::<false>(a, &mut list.indices);
        }
        list.offsets.push(list.indices.len() as u32);
    }
}

impl NeighbourSearch {
    /// Re-order `particles` by grid cell for a search reach `reach` (the largest R hs), and
    /// rebuild the grid. Stable: particles in one cell keep their relative order.
    pub fn sort(&mut self, domain: &PeriodicBox, particles: &mut Particles, reach: f64) {
        self.index(domain, particles, reach);
        let ncell = self.cell_start.len() - 1;
        // Counting sort by cell.
        self.order.clear();
        self.order.resize(particles.len(), 0);
        self.counts.clear();
        self.counts.extend_from_slice(&self.cell_start[..ncell]);
        for (i, &c) in self.cell.iter().enumerate() {
            let slot = &mut self.counts[c as usize];
            self.order[*slot as usize] = i as u32;
            *slot += 1;
        }
        particles.permute(&self.order, &mut self.scratch);
        let order = std::mem::take(&mut self.order);
        let cells: Vec<u32> = order.iter().map(|&o| self.cell[o as usize]).collect();
        self.cell = cells;
        self.order = order;
    }

    /// Assign cells and count particles per cell, without re-ordering.
    fn index(&mut self, domain: &PeriodicBox, particles: &Particles, reach: f64) {
        let fine = grid_dims(domain, reach / FINE as f64);
        let (dims, span) = if fine.iter().all(|&d| d > 2 * FINE) {
            (fine, FINE)
        } else {
            (grid_dims(domain, reach), 1)
        };
        self.dims = dims;
        self.span = span;
        self.reach = reach;
        let n = particles.len();
        self.cell.clear();
        self.cell.resize(n, 0);
        let [lx, ly, lz] = domain.size;
        self.cell
            .par_iter_mut()
            .enumerate()
            .with_min_len(4096)
            .for_each(|(i, c)| {
                let cx = cell_coord(particles.x[i], lx, dims[0]);
                let cy = cell_coord(particles.y[i], ly, dims[1]);
                let cz = cell_coord(particles.z[i], lz, dims[2]);
                *c = (cx + dims[0] * (cy + dims[1] * cz)) as u32;
            });
        let ncell = dims[0] * dims[1] * dims[2];
        self.cell_start.clear();
        self.cell_start.resize(ncell + 1, 0);
        for &c in &self.cell {
            self.cell_start[c as usize + 1] += 1;
        }
        for c in 0..ncell {
            self.cell_start[c + 1] += self.cell_start[c];
        }
    }

    /// Build the neighbour lists: b is a neighbour of a when r_ab < radius * max(hs_a, hs_b).
    /// Particles must be in the order of the last [`sort`](Self::sort), and `radius * hs` must not
    /// exceed the reach given to it.
    pub fn build(&mut self, domain: &PeriodicBox, particles: &Particles, hs: &[f64], radius: f64) {
        let n = particles.len();
        let nchunks = n.div_ceil(CHUNK);
        self.chunks.resize_with(nchunks, ChunkList::default);
        self.chunks.truncate(nchunks);
        for (pad, (src, fill)) in self.padded.iter_mut().zip([
            (&particles.x[..], f64::INFINITY),
            (&particles.y, 0.0),
            (&particles.z, 0.0),
            (hs, 0.0),
        ]) {
            pad.clear();
            pad.extend_from_slice(src);
            pad.resize(n + SCAN, fill);
        }
        let grid = Grid {
            dims: self.dims,
            reach: self.reach,
            cell_start: &self.cell_start,
            cell: &self.cell,
            x: &particles.x,
            y: &particles.y,
            z: &particles.z,
            hs,
            px: &self.padded[0],
            py: &self.padded[1],
            pz: &self.padded[2],
            phs: &self.padded[3],
            radius,
            domain,
        };
        let fine = self.span == FINE;
        let shifted = self.dims.iter().all(|&d| d >= 3);
        self.chunks
            .par_iter_mut()
            .enumerate()
            .for_each(|(ci, list)| {
                let start = ci * CHUNK;
                lists_of(&grid, fine, shifted, start, (start + CHUNK).min(n), list);
            });
    }

    /// Neighbours of particle `a` (self excluded).
    #[inline]
    pub fn neighbours(&self, a: usize) -> &[u32] {
        let list = &self.chunks[a / CHUNK];
        let i = a % CHUNK;
        &list.indices[list.offsets[i] as usize..list.offsets[i + 1] as usize]
    }

    /// Total number of listed pairs (each unordered pair counted twice).
    pub fn pair_count(&self) -> usize {
        self.chunks.iter().map(|c| c.indices.len()).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::collections::BTreeSet;

    fn brute(
        domain: &PeriodicBox,
        p: &Particles,
        hs: &[f64],
        radius: f64,
        a: usize,
    ) -> BTreeSet<u32> {
        (0..p.len())
            .filter(|&b| b != a)
            .filter(|&b| {
                let dx = domain.sep(0, p.x[a], p.x[b]);
                let dy = domain.sep(1, p.y[a], p.y[b]);
                let dz = domain.sep(2, p.z[a], p.z[b]);
                let reach = radius * hs[a].max(hs[b]);
                dx * dx + dy * dy + dz * dz < reach * reach
            })
            .map(|b| p.id[b])
            .collect()
    }

    /// Snap some coordinates onto faces, edges and corners of the box (0 and just below L).
    fn snap(v: f64, sel: u8, l: f64) -> f64 {
        match sel {
            0 => 0.0,
            1 => l * (1.0 - f64::EPSILON),
            2 => l * 0.5,
            _ => v * l,
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// The grid search finds exactly the brute-force pair set, on random periodic boxes with
        /// particles on faces and corners and smoothing lengths varying 4x.
        #[test]
        fn grid_search_equals_brute_force(
            pts in prop::collection::vec((0.0f64..1.0, 0.0f64..1.0, 0.0f64..1.0, 0u8..8, 0u8..8, 0u8..8, 1.0f64..4.0), 2..300),
            sides in (0.5f64..2.0, 0.5f64..2.0, 0.5f64..2.0),
            hscale in 0.02f64..0.06,
        ) {
            let domain = PeriodicBox { size: [sides.0, sides.1, sides.2] };
            let n = pts.len();
            let mut p = Particles::zeros(n);
            let mut hs = vec![0.0; n];
            for (i, &(x, y, z, sx, sy, sz, f)) in pts.iter().enumerate() {
                p.x[i] = domain.wrap(0, snap(x, sx, sides.0));
                p.y[i] = domain.wrap(1, snap(y, sy, sides.1));
                p.z[i] = domain.wrap(2, snap(z, sz, sides.2));
                p.h[i] = hscale * f;
            }
            let radius = 2.0;
            let hmax = p.h.iter().copied().fold(0.0, f64::max);
            // The minimum image needs support below half the box.
            prop_assume!(radius * hmax < 0.5 * domain.min_side());
            let mut ns = NeighbourSearch::default();
            ns.sort(&domain, &mut p, radius * hmax);
            hs.copy_from_slice(&p.h);
            ns.build(&domain, &p, &hs, radius);
            for a in 0..n {
                let got: BTreeSet<u32> = ns.neighbours(a).iter().map(|&b| p.id[b as usize]).collect();
                prop_assert_eq!(got.len(), ns.neighbours(a).len(), "duplicate neighbours");
                prop_assert_eq!(got, brute(&domain, &p, &hs, radius, a));
            }
            // The baseline scan gives the same lists, in the same order, as the AVX2 one.
            let mut baseline = ns.clone();
            crate::pairs::simd::set_baseline_only(true);
            baseline.build(&domain, &p, &hs, radius);
            crate::pairs::simd::set_baseline_only(false);
            for a in 0..n {
                prop_assert_eq!(baseline.neighbours(a), ns.neighbours(a));
            }
        }
    }
}
