//! Fixed-width lanes for the pair loops. A particle's neighbours are taken `LANES` at a time into
//! small structure-of-arrays blocks, and every sum over them keeps one partial sum per lane,
//! combined at the end in a fixed tree. Each lane does the same IEEE operations whatever vector
//! instructions the compiler picks (Rust never contracts a * b + c into a fused multiply-add), so
//! the bits of every result are the same on any machine and any vector width, while the block
//! loops carry no dependency between lanes and compile to packed arithmetic.

/// Neighbours per block. Eight f64 fill one AVX-512 register, two AVX2 or four SSE2 ones.
pub(crate) const LANES: usize = 8;

/// One f64 per lane.
pub(crate) type Lanes = [f64; LANES];

/// The larger of `a` and `b` as a compare-and-select (one packed instruction on x86; the operands
/// here are never NaN).
#[inline(always)]
pub(crate) fn max2(a: f64, b: f64) -> f64 {
    if a > b {
        a
    } else {
        b
    }
}

/// The smaller of `a` and `b`, likewise.
#[inline(always)]
pub(crate) fn min2(a: f64, b: f64) -> f64 {
    if a < b {
        a
    } else {
        b
    }
}

/// A pair's distance r and its inverse at squared separation `r2`: the inverse as r (1 / r2),
/// whose division runs beside the square root where 1 / r waited for it (the pair loops'
/// longest dependency; within 1.5 ulp of 1 / r). Zero for r = 0 (a block's padding lanes, the
/// particle itself, whose terms vanish).
#[inline(always)]
pub(crate) fn distance(r2: f64) -> (f64, f64) {
    let r = r2.sqrt();
    (r, r * (1.0 / max2(r2, f64::MIN_POSITIVE)))
}

/// Sum of the lanes in a fixed tree order.
#[inline(always)]
pub(crate) fn sum(v: &Lanes) -> f64 {
    ((v[0] + v[1]) + (v[2] + v[3])) + ((v[4] + v[5]) + (v[6] + v[7]))
}

/// Largest lane.
#[inline(always)]
pub(crate) fn max(v: &Lanes) -> f64 {
    v.iter().copied().fold(f64::NEG_INFINITY, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sum_is_the_fixed_tree() {
        // 1e16 +- 1 rounds back to +-1e16 (ulp 2, ties to even): the tree pairs the ones with
        // the big values and loses both, giving 1; a left-to-right sum would give 2.
        let v = [1e16, 1.0, -1e16, 1.0, 1.0, 0.0, 0.0, 0.0];
        assert_eq!(sum(&v), 1.0);
        assert_eq!(v.iter().sum::<f64>(), 2.0);
        assert_eq!(max(&[-3.0, 2.0, 7.0, 1.0, 0.0, -1.0, 6.9, 7.0]), 7.0);
    }
}
