//! 3D complex FFT on an n^3 grid (x fastest) with rustfft: 1D plans built once, transforms along
//! each axis run in parallel over planes or pencils. Each 1D transform is computed the same way
//! whatever the thread count, so results are deterministic.

use rayon::prelude::*;
use rustfft::num_complex::Complex64;
use rustfft::{Fft, FftPlanner};
use std::sync::Arc;

/// Forward and inverse 3D transforms of one grid size, unnormalised:
/// forward F(n) = sum_x f(x) e^{-2 pi i n.x / N}, inverse with e^{+...} (divide by N^3 yourself).
pub struct Fft3 {
    n: usize,
    forward: Arc<dyn Fft<f64>>,
    inverse: Arc<dyn Fft<f64>>,
}

impl std::fmt::Debug for Fft3 {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Fft3").field("n", &self.n).finish()
    }
}

impl Fft3 {
    /// Plans for an `n`^3 grid (any n >= 1; rustfft handles non-powers of two).
    pub fn new(n: usize) -> Self {
        assert!(n >= 1, "FFT size must be at least 1");
        let mut planner = FftPlanner::new();
        Self {
            n,
            forward: planner.plan_fft_forward(n),
            inverse: planner.plan_fft_inverse(n),
        }
    }

    /// Cells per side.
    pub fn n(&self) -> usize {
        self.n
    }

    /// In-place forward transform of `data` (length n^3, index (k n + j) n + i).
    pub fn forward(&self, data: &mut [Complex64]) {
        self.transform(data, &self.forward);
    }

    /// In-place inverse transform, unnormalised.
    pub fn inverse(&self, data: &mut [Complex64]) {
        self.transform(data, &self.inverse);
    }

    fn transform(&self, data: &mut [Complex64], plan: &Arc<dyn Fft<f64>>) {
        let n = self.n;
        let nn = n * n;
        assert_eq!(data.len(), nn * n, "FFT buffer must hold n^3 values");
        let scratch_len = plan.get_inplace_scratch_len();
        let zero = Complex64::new(0.0, 0.0);

        // x and y inside each z-plane: rows along x are contiguous; for y, transpose the plane
        // into a local buffer so its columns become rows, transform, transpose back.
        data.par_chunks_mut(nn).for_each_init(
            || (vec![zero; scratch_len], vec![zero; nn]),
            |(scratch, tmp), plane| {
                plan.process_with_scratch(plane, scratch);
                transpose(plane, tmp, n);
                plan.process_with_scratch(tmp, scratch);
                transpose(tmp, plane, n);
            },
        );

        // z: the rows (k, j) for one j form a slab across all planes; hand each task its slab's
        // rows, so it can gather them into pencils along z, transform, and scatter back in place.
        let mut slabs: Vec<Vec<&mut [Complex64]>> = (0..n).map(|_| Vec::with_capacity(n)).collect();
        for (r, row) in data.chunks_mut(n).enumerate() {
            slabs[r % n].push(row);
        }
        slabs.into_par_iter().for_each_init(
            || (vec![zero; scratch_len], vec![zero; nn]),
            |(scratch, pencils), mut rows| {
                for (k, row) in rows.iter().enumerate() {
                    for (i, &v) in row.iter().enumerate() {
                        pencils[i * n + k] = v;
                    }
                }
                plan.process_with_scratch(pencils, scratch);
                for (k, row) in rows.iter_mut().enumerate() {
                    for (i, v) in row.iter_mut().enumerate() {
                        *v = pencils[i * n + k];
                    }
                }
            },
        );
    }
}

/// `dst[i][j] = src[j][i]` for n x n row-major matrices, in cache-sized tiles.
fn transpose(src: &[Complex64], dst: &mut [Complex64], n: usize) {
    const T: usize = 16;
    for jb in (0..n).step_by(T) {
        for ib in (0..n).step_by(T) {
            for j in jb..(jb + T).min(n) {
                for i in ib..(ib + T).min(n) {
                    dst[i * n + j] = src[j * n + i];
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Direct O(N^6) DFT for a tiny grid.
    fn dft(data: &[Complex64], n: usize, sign: f64) -> Vec<Complex64> {
        let mut out = vec![Complex64::new(0.0, 0.0); data.len()];
        let tau = 2.0 * std::f64::consts::PI / n as f64;
        for (o, slot) in out.iter_mut().enumerate() {
            let (a, b, c) = (o % n, (o / n) % n, o / (n * n));
            for (idx, &v) in data.iter().enumerate() {
                let (i, j, k) = (idx % n, (idx / n) % n, idx / (n * n));
                let ph = sign * tau * ((a * i + b * j + c * k) % n) as f64;
                *slot += v * Complex64::new(ph.cos(), ph.sin());
            }
        }
        out
    }

    fn pseudo_random(len: usize) -> Vec<Complex64> {
        let mut s = 0x9e3779b97f4a7c15u64;
        let mut next = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        (0..len).map(|_| Complex64::new(next(), next())).collect()
    }

    // Both sides sum N^3 = 343..1000 terms of order 1, so round-off is ~1e-13 absolute.
    #[test]
    fn matches_direct_dft_for_odd_and_even_sizes() {
        for n in [5, 7, 10] {
            let data = pseudo_random(n * n * n);
            let mut fast = data.clone();
            let fft = Fft3::new(n);
            fft.forward(&mut fast);
            let slow = dft(&data, n, -1.0);
            for (a, b) in fast.iter().zip(&slow) {
                assert!((a - b).norm() < 1e-11, "n = {n}: {a} vs {b}");
            }
        }
    }

    #[test]
    fn inverse_undoes_forward() {
        let n = 12;
        let data = pseudo_random(n * n * n);
        let mut v = data.clone();
        let fft = Fft3::new(n);
        fft.forward(&mut v);
        fft.inverse(&mut v);
        let scale = 1.0 / (n * n * n) as f64;
        for (a, b) in v.iter().zip(&data) {
            assert!((a * scale - b).norm() < 1e-14);
        }
    }

    #[test]
    fn same_bits_on_one_thread_and_many() {
        let n = 20;
        let data = pseudo_random(n * n * n);
        let fft = Fft3::new(n);
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let mut v = data.clone();
            pool.install(|| fft.forward(&mut v));
            v
        };
        assert_eq!(run(1), run(3));
    }
}
