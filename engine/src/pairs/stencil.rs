//! A particle's candidate neighbours from the cell grid (cells at least a search reach wide):
//! where every axis has at least three cells, the 3^3 stencil pruned to the cells the particle's
//! search sphere can touch, each row's surviving cells one contiguous range after the sort,
//! handed to the scan; on a grid with fewer cells along some axis (small boxes), the distinct
//! cells of the 3^3 stencil tested one candidate at a time with the minimum image per pair. One
//! chunk's lists are built here, on the best instruction-set path the CPU has.
//!
//! Cells half a reach wide, with a pruned 5^3 stencil, hug the sphere closer (fewer candidates),
//! but in twice the ranges, shorter ones, and the pruning of 25 rows a particle cost more than
//! the candidates it saved: with the single-precision scan the density solve took 12-24% longer
//! at 48^3-64^3 than on cells a reach wide (measured on 2 cores; the driven Cullen & Dehnen box,
//! whose solve is the gradient sums', within noise).

use super::scan::{Candidates, Ranges};
use super::simd::{self, Isa};
use crate::domain::PeriodicBox;

/// Stencil cells per axis: the particle's own and one on either side.
const W: usize = 3;

/// At most one range per stencil cell, and one more for the row split around the particle
/// itself.
const MAX_RANGES: usize = W * W * W + 1;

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

/// Read-only view of the sorted particles for list building.
pub(super) struct Grid<'a> {
    pub(super) dims: [usize; 3],
    pub(super) reach: f64,
    pub(super) cell_start: &'a [u32],
    pub(super) cell: &'a [u32],
    pub(super) domain: &'a PeriodicBox,
    /// Whether every axis has at least three cells (then each stencil cell is distinct, with one
    /// image shift for all its particles), which takes the pruned stencil.
    pub(super) pruned: bool,
    /// The padded copies of x, y, z and hs the scans (and the plain stencil's loop) read, and the
    /// support radius.
    pub(super) cand: Candidates<'a>,
}

impl Grid<'_> {
    /// Cell coordinates of particle `a`.
    #[inline]
    fn coords(&self, a: usize) -> [usize; 3] {
        let (c, d) = (self.cell[a] as usize, self.dims);
        [c % d[0], (c / d[0]) % d[1], c / (d[0] * d[1])]
    }

    /// Neighbours of `a` on a grid of at least three cells per axis: the 3^3 stencil is pruned
    /// to the cells a sphere of the grid's reach around `a` can touch, and each row's surviving
    /// cells, adjacent in memory after the sort, are scanned as one range.
    ///
    /// With `UPPER`, only the neighbours of higher index: every range clipped to start above `a`
    /// (the same neighbours in the same order as the full list's filtered).
    #[inline(always)]
    fn gather_pruned<I: Isa, const UPPER: bool>(
        &self,
        isa: I,
        a: usize,
        ranges: &mut Ranges<MAX_RANGES>,
        out: &mut Vec<u32>,
    ) {
        // Stencil offsets -S..=S along each axis.
        const S: usize = W / 2;
        let dims = self.dims;
        let size = self.domain.size;
        let cc = self.coords(a);
        let c = &self.cand;
        // The single-precision position, within the slack of the double one.
        let pos = [c.x[a], c.y[a], c.z[a]].map(f64::from);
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
        // A cell is pruned only where even the widest reach cannot touch it.
        let r2 = (self.reach + c.slack) * (self.reach + c.slack);
        // Particles above `a` only, for `UPPER`: a range's start raised past it (an empty range
        // where the whole range lies below).
        let above = a as u32 + 1;
        ranges.clear();
        let mut push = |b0: u32, b1: u32, shift: [f64; 3]| {
            if UPPER {
                ranges.push(b0.max(above).min(b1), b1, shift);
            } else {
                ranges.push(b0, b1, shift);
            }
        };
        // Rows (cells of one y and z) are numbered in the sort's order: every particle of a row
        // numbered below the particle's own lies below it.
        let own_row = cc[1] + dims[1] * cc[2];
        for oz in 0..W {
            for oy in 0..W {
                let gyz = gap2[1][oy] + gap2[2][oz];
                if gyz >= r2 || (UPPER && idx[1][oy] + dims[1] * idx[2][oz] < own_row) {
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
                    push(b0, b1, [shift[0][lo], sy, sz]);
                }
                let (m0, m1) = (lo.max(wl), hi.min(wr));
                let (b0, b1) = (self.cell_start[cell(m0)], self.cell_start[cell(m1 - 1) + 1]);
                if oy == S && oz == S {
                    // The particle's own row: leave it out.
                    push(b0, a as u32, [0.0; 3]);
                    push(a as u32 + 1, b1, [0.0; 3]);
                } else {
                    push(b0, b1, [0.0, sy, sz]);
                }
                if hi > wr {
                    let (b0, b1) = (self.cell_start[cell(wr)], self.cell_start[cell(hi - 1) + 1]);
                    push(b0, b1, [shift[0][wr], sy, sz]);
                }
            }
        }
        self.cand.scan_ranges(isa, a, ranges, out);
    }

    /// Append the neighbours of `a` to `out` on a grid with fewer than three cells along some
    /// axis, where a stencil cell may hold particles of more than one image: the minimum image
    /// is taken per pair, in double precision from the single-precision copies (as close to the
    /// exact separation as the scans' margins allow). With `UPPER`, only the neighbours of
    /// higher index.
    #[inline]
    fn gather<const UPPER: bool>(&self, a: usize, out: &mut Vec<u32>) {
        let dims = self.dims;
        let cc = self.coords(a);
        let (sx, nsx) = stencil(cc[0], dims[0]);
        let (sy, nsy) = stencil(cc[1], dims[1]);
        let (sz, nsz) = stencil(cc[2], dims[2]);
        let c = &self.cand;
        let (xa, ya, za, ra) = (c.x[a], c.y[a], c.z[a], c.reach[a]);
        let d = |axis, u: f32, v: f32| self.domain.sep(axis, f64::from(u), f64::from(v));
        for &kz in &sz[..nsz] {
            for &ky in &sy[..nsy] {
                let row = dims[0] * (ky + dims[1] * kz);
                for &kx in &sx[..nsx] {
                    let c2 = row + kx;
                    let (b0, b1) = (
                        self.cell_start[c2] as usize,
                        self.cell_start[c2 + 1] as usize,
                    );
                    // Branch-free append: write every candidate, advance only past neighbours.
                    let mut len = out.len();
                    out.resize(len + (b1 - b0), 0);
                    for b in b0..b1 {
                        let (dx, dy, dz) = (d(0, xa, c.x[b]), d(1, ya, c.y[b]), d(2, za, c.z[b]));
                        let reach = f64::from(ra.max(c.reach[b]));
                        let near = dx * dx + dy * dy + dz * dz < reach * reach;
                        out[len] = b as u32;
                        let listed = if UPPER { b > a } else { b != a };
                        len += usize::from(near & listed);
                    }
                    out.truncate(len);
                }
            }
        }
    }
}

simd::dispatch! {
    /// The lists of particles `start..end` in compressed-row form (`offsets` from 0, `indices`),
    /// with the AVX2 scan where the CPU has it (the same lists: both scans evaluate the same
    /// expression per candidate). With `UPPER`, each particle's neighbours of higher index only.
    pub(super) fn lists_of<; const UPPER: bool>(
        grid: &Grid,
        start: usize,
        end: usize,
        offsets: &mut Vec<u32>,
        indices: &mut Vec<u32>,
    ) => lists
}

/// `isa`: the path [`lists_of`] found, whose proof lets the scan use its instructions.
#[inline(always)]
pub(super) fn lists<I: Isa, const UPPER: bool>(
    isa: I,
    grid: &Grid,
    start: usize,
    end: usize,
    offsets: &mut Vec<u32>,
    indices: &mut Vec<u32>,
) {
    offsets.clear();
    indices.clear();
    offsets.push(0);
    let mut ranges = Ranges::<MAX_RANGES>::default();
    for a in start..end {
        if grid.pruned {
            grid.gather_pruned::<I, UPPER>(isa, a, &mut ranges, indices);
        } else {
            grid.gather::<UPPER>(a, indices);
        }
        offsets.push(indices.len() as u32);
    }
}
