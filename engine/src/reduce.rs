//! Deterministic parallel reductions: partial sums over fixed-size blocks, combined in order, so
//! a sum has the same bits whatever the number of threads (rayon's own `sum` splits adaptively).

use rayon::prelude::*;

const BLOCK: usize = 4096;

/// Sum of `f(i)` for `i` in `0..n`, with a fixed summation tree.
pub fn sum<const K: usize, F>(n: usize, f: F) -> [f64; K]
where
    F: Fn(usize) -> [f64; K] + Sync,
{
    let partial: Vec<[f64; K]> = (0..n.div_ceil(BLOCK))
        .into_par_iter()
        .map(|b| {
            let mut acc = [0.0; K];
            for i in b * BLOCK..((b + 1) * BLOCK).min(n) {
                let v = f(i);
                for k in 0..K {
                    acc[k] += v[k];
                }
            }
            acc
        })
        .collect();
    let mut total = [0.0; K];
    for p in partial {
        for k in 0..K {
            total[k] += p[k];
        }
    }
    total
}
