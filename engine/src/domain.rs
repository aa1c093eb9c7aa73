//! The periodic box particles live in: wrapping of positions and the minimum-image convention.

use serde::{Deserialize, Serialize};

/// A periodic box [0, lx) x [0, ly) x [0, lz).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PeriodicBox {
    /// Side lengths.
    pub size: [f64; 3],
}

impl PeriodicBox {
    /// A cube of side `l`.
    pub fn cube(l: f64) -> Self {
        Self { size: [l; 3] }
    }

    /// Volume of the box.
    pub fn volume(&self) -> f64 {
        self.size[0] * self.size[1] * self.size[2]
    }

    /// Shortest side.
    pub fn min_side(&self) -> f64 {
        self.size[0].min(self.size[1]).min(self.size[2])
    }

    /// Map a coordinate along `axis` into [0, L).
    #[inline]
    pub fn wrap(&self, axis: usize, x: f64) -> f64 {
        let l = self.size[axis];
        if (0.0..l).contains(&x) {
            return x;
        }
        let w = x - l * (x / l).floor();
        // x slightly below 0 can round up to exactly L.
        if w >= l {
            0.0
        } else {
            w
        }
    }

    /// Minimum-image separation along `axis` of two wrapped coordinates. Exactly antisymmetric:
    /// `sep(a, b) == -sep(b, a)` in floating point, which pairwise momentum conservation relies on.
    ///
    /// Written as two selects of L or 0 (d - L, d + L or d, the same values as a three-way branch)
    /// so that the pair loops vectorise it as two compares and two masks.
    #[inline(always)]
    pub fn sep(&self, axis: usize, a: f64, b: f64) -> f64 {
        let l = self.size[axis];
        let d = a - b;
        let up = if d > 0.5 * l { l } else { 0.0 };
        let down = if d < -0.5 * l { l } else { 0.0 };
        (d - up) + down
    }
}
