//! SPH smoothing kernels: W(r, h) = C_d / h^d * w(q), q = r/h (Price/Phantom convention, so the
//! support radius is `RADIUS * h`). Kernels are zero-sized types behind one small trait so the pair
//! loops are monomorphised and inlined; the study chooses one through [`KernelKind`] (one spelling
//! of its names for serde, `FromStr` and `Display`) and the integrator dispatches once per step.

use crate::error::{parse_name, UnknownName};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// A compactly supported, radially symmetric smoothing kernel.
pub trait Kernel: Copy + Default + Send + Sync + 'static {
    /// Name used in configuration and output.
    const NAME: &'static str;
    /// Support radius in units of h.
    const RADIUS: f64;
    /// 3D normalisation C_3 such that the integral of C_3 w(q) / h^3 over all space is 1.
    const NORM_3D: f64;
    /// Dimensionless shape w(q), zero for q >= RADIUS.
    fn w(q: f64) -> f64;
    /// dw/dq, zero for q >= RADIUS.
    fn dw_dq(q: f64) -> f64;
    /// d^2w/dq^2, zero for q >= RADIUS (the density solve's dOmega/dh takes it).
    fn d2w_dq2(q: f64) -> f64;
    /// Normalisation in `dim` dimensions, where the kernel has one.
    fn norm(dim: u32) -> Option<f64>;
}

/// Positive part max(x, 0), written as the compare-and-select that is one packed instruction on
/// x86 (`f64::max` must also order NaN, which costs a blend). A NaN argument gives 0; the
/// integrator's finiteness check catches NaN state before it reaches a kernel.
#[inline(always)]
fn pos(x: f64) -> f64 {
    if x > 0.0 {
        x
    } else {
        0.0
    }
}

/// M4 cubic spline (Monaghan & Lattanzio 1985), support 2h. The default.
#[derive(Clone, Copy, Debug, Default)]
pub struct CubicSpline;

impl Kernel for CubicSpline {
    const NAME: &'static str = "cubic";
    const RADIUS: f64 = 2.0;
    const NORM_3D: f64 = 1.0 / std::f64::consts::PI;

    // Written with positive parts, w = (2-q)+^3 / 4 - (1-q)+^3, so the pair loops run without
    // unpredictable branches; equal to the piecewise form 1 - 3q^2/2 + 3q^3/4 (q < 1), (2-q)^3/4.
    #[inline(always)]
    fn w(q: f64) -> f64 {
        let t2 = pos(2.0 - q);
        let t1 = pos(1.0 - q);
        0.25 * t2 * t2 * t2 - t1 * t1 * t1
    }

    #[inline(always)]
    fn dw_dq(q: f64) -> f64 {
        let t2 = pos(2.0 - q);
        let t1 = pos(1.0 - q);
        3.0 * t1 * t1 - 0.75 * t2 * t2
    }

    #[inline(always)]
    fn d2w_dq2(q: f64) -> f64 {
        let t2 = pos(2.0 - q);
        let t1 = pos(1.0 - q);
        1.5 * t2 - 6.0 * t1
    }

    fn norm(dim: u32) -> Option<f64> {
        use std::f64::consts::PI;
        match dim {
            1 => Some(2.0 / 3.0),
            2 => Some(10.0 / (7.0 * PI)),
            3 => Some(1.0 / PI),
            _ => None,
        }
    }
}

/// M6 quintic spline, support 3h.
#[derive(Clone, Copy, Debug, Default)]
pub struct QuinticSpline;

#[inline(always)]
fn pow4(x: f64) -> f64 {
    let x2 = x * x;
    x2 * x2
}

#[inline(always)]
fn pow5(x: f64) -> f64 {
    pow4(x) * x
}

impl Kernel for QuinticSpline {
    const NAME: &'static str = "quintic";
    const RADIUS: f64 = 3.0;
    const NORM_3D: f64 = 1.0 / (120.0 * std::f64::consts::PI);

    // Positive-part form (3-q)+^5 - 6 (2-q)+^5 + 15 (1-q)+^5: branch-free in the pair loops.
    #[inline(always)]
    fn w(q: f64) -> f64 {
        let (t3, t2, t1) = (pos(3.0 - q), pos(2.0 - q), pos(1.0 - q));
        pow5(t3) - 6.0 * pow5(t2) + 15.0 * pow5(t1)
    }

    #[inline(always)]
    fn dw_dq(q: f64) -> f64 {
        let (t3, t2, t1) = (pos(3.0 - q), pos(2.0 - q), pos(1.0 - q));
        -5.0 * pow4(t3) + 30.0 * pow4(t2) - 75.0 * pow4(t1)
    }

    #[inline(always)]
    fn d2w_dq2(q: f64) -> f64 {
        let (t3, t2, t1) = (pos(3.0 - q), pos(2.0 - q), pos(1.0 - q));
        let cube = |t: f64| t * t * t;
        20.0 * cube(t3) - 120.0 * cube(t2) + 300.0 * cube(t1)
    }

    fn norm(dim: u32) -> Option<f64> {
        use std::f64::consts::PI;
        match dim {
            1 => Some(1.0 / 120.0),
            2 => Some(7.0 / (478.0 * PI)),
            3 => Some(1.0 / (120.0 * PI)),
            _ => None,
        }
    }
}

/// Wendland C4 (Wendland 1995; Dehnen & Aly 2012) in its 2D/3D form, support 2h.
/// It has no 1D normalisation: the 1D Wendland C4 is a different polynomial.
#[derive(Clone, Copy, Debug, Default)]
pub struct WendlandC4;

impl Kernel for WendlandC4 {
    const NAME: &'static str = "wendland-c4";
    const RADIUS: f64 = 2.0;
    const NORM_3D: f64 = 495.0 / (256.0 * std::f64::consts::PI);

    #[inline(always)]
    fn w(q: f64) -> f64 {
        let t = pos(1.0 - 0.5 * q);
        let t2 = t * t;
        t2 * t2 * t2 * (35.0 / 12.0 * q * q + 3.0 * q + 1.0)
    }

    #[inline(always)]
    fn dw_dq(q: f64) -> f64 {
        // d/dq [(1-q/2)^6 (35q^2/12 + 3q + 1)] simplifies to -(7/3) q (1-q/2)^5 (5q + 2).
        let t = pos(1.0 - 0.5 * q);
        -7.0 / 3.0 * q * pow5(t) * (5.0 * q + 2.0)
    }

    #[inline(always)]
    fn d2w_dq2(q: f64) -> f64 {
        // The derivative of the above: -(7/3) (1-q/2)^4 (2 + 4q - 35q^2/2).
        let t = pos(1.0 - 0.5 * q);
        -7.0 / 3.0 * pow4(t) * (2.0 + 4.0 * q - 17.5 * q * q)
    }

    fn norm(dim: u32) -> Option<f64> {
        use std::f64::consts::PI;
        match dim {
            2 => Some(9.0 / (4.0 * PI)),
            3 => Some(495.0 / (256.0 * PI)),
            _ => None,
        }
    }
}

/// The kernel a study selects; the integrator monomorphises the step over it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum KernelKind {
    /// M4 cubic spline, support 2h (default).
    #[default]
    Cubic,
    /// M6 quintic spline, support 3h.
    Quintic,
    /// Wendland C4, support 2h.
    WendlandC4,
}

impl KernelKind {
    /// Every kernel, in declaration order.
    pub const ALL: [Self; 3] = [
        KernelKind::Cubic,
        KernelKind::Quintic,
        KernelKind::WendlandC4,
    ];

    /// Support radius in units of h.
    pub fn radius(self) -> f64 {
        match self {
            KernelKind::Cubic => CubicSpline::RADIUS,
            KernelKind::Quintic => QuinticSpline::RADIUS,
            KernelKind::WendlandC4 => WendlandC4::RADIUS,
        }
    }

    /// Phantom's default eta for this kernel: chosen so the kernel's standard deviation matches the
    /// cubic spline at eta = 1.2 (Phantom `hfact_default`).
    pub fn default_eta(self) -> f64 {
        match self {
            KernelKind::Cubic => 1.2,
            KernelKind::Quintic => 1.0,
            KernelKind::WendlandC4 => 1.5,
        }
    }

    /// Mean neighbour number (4 pi / 3) (R eta)^3 of a uniform distribution.
    pub fn neighbours(self, eta: f64) -> f64 {
        4.0 / 3.0 * std::f64::consts::PI * (self.radius() * eta).powi(3)
    }

    /// Name as written in configuration (serde's spelling; also `Display` and `FromStr`).
    pub fn name(self) -> &'static str {
        match self {
            KernelKind::Cubic => CubicSpline::NAME,
            KernelKind::Quintic => QuinticSpline::NAME,
            KernelKind::WendlandC4 => WendlandC4::NAME,
        }
    }
}

impl fmt::Display for KernelKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.pad(self.name())
    }
}

impl FromStr for KernelKind {
    type Err = UnknownName;

    /// The kernel of that [`name`](KernelKind::name), exactly.
    fn from_str(s: &str) -> Result<Self, UnknownName> {
        parse_name(s, "kernel", &KernelKind::ALL, KernelKind::name)
    }
}

/// Call `$body` with the type alias `$k` bound to the kernel type selected by `$kind`.
#[macro_export]
macro_rules! with_kernel {
    ($kind:expr, $k:ident => $body:expr) => {
        match $kind {
            $crate::kernel::KernelKind::Cubic => {
                type $k = $crate::kernel::CubicSpline;
                $body
            }
            $crate::kernel::KernelKind::Quintic => {
                type $k = $crate::kernel::QuinticSpline;
                $body
            }
            $crate::kernel::KernelKind::WendlandC4 => {
                type $k = $crate::kernel::WendlandC4;
                $body
            }
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Integral of C_d w(q) over d-dimensional space with h = 1, by composite Simpson in q
    /// (w is piecewise polynomial, so Simpson on each polynomial piece is exact up to round-off
    /// when the pieces' breakpoints are nodes).
    fn integral<K: Kernel>(dim: u32) -> f64 {
        let c = K::norm(dim).unwrap();
        let n = 3000; // even, multiple of RADIUS so breakpoints at integers are nodes
        let dq = K::RADIUS / f64::from(n);
        let shell = |q: f64| -> f64 {
            let area = match dim {
                1 => 2.0,
                2 => 2.0 * std::f64::consts::PI * q,
                3 => 4.0 * std::f64::consts::PI * q * q,
                _ => unreachable!(),
            };
            area * K::w(q)
        };
        let mut s = shell(0.0) + shell(K::RADIUS);
        for i in 1..n {
            let q = f64::from(i) * dq;
            s += if i % 2 == 1 { 4.0 } else { 2.0 } * shell(q);
        }
        c * s * dq / 3.0
    }

    // Simpson's rule is exact for cubics; the integrands here are piecewise polynomials of degree
    // up to 10, so the error is O(dq^4 w'''') ~ 1e-14, far inside the 1e-10 the issue asks for.
    #[test]
    fn kernels_are_normalised_to_1e10() {
        for dim in 1..=3 {
            assert!(
                (integral::<CubicSpline>(dim) - 1.0).abs() < 1e-10,
                "cubic {dim}D"
            );
            assert!(
                (integral::<QuinticSpline>(dim) - 1.0).abs() < 1e-10,
                "quintic {dim}D"
            );
        }
        for dim in 2..=3 {
            assert!(
                (integral::<WendlandC4>(dim) - 1.0).abs() < 1e-10,
                "C4 {dim}D"
            );
        }
        assert!(WendlandC4::norm(1).is_none());
    }

    fn check_derivative<K: Kernel>() {
        // Central differences with step 1e-6 have error ~ 1e-12 * w''' and ~1e-10 round-off.
        // The grid's points miss the splines' knots (integers) by 1e-4, more than the step.
        let eps = 1e-6;
        for i in 1..600 {
            let q = f64::from(i) * K::RADIUS / 600.0 + 1e-4;
            let fd = (K::w(q + eps) - K::w(q - eps)) / (2.0 * eps);
            let scale = K::w(0.0).abs();
            assert!(
                (fd - K::dw_dq(q)).abs() < 1e-7 * scale,
                "{} at q = {q}",
                K::NAME
            );
            let fd2 = (K::dw_dq(q + eps) - K::dw_dq(q - eps)) / (2.0 * eps);
            assert!(
                (fd2 - K::d2w_dq2(q)).abs() < 1e-7 * scale,
                "{} w'' at q = {q}",
                K::NAME
            );
        }
        assert_eq!(K::d2w_dq2(K::RADIUS), 0.0, "{}", K::NAME);
    }

    #[test]
    fn derivatives_match_finite_differences() {
        check_derivative::<CubicSpline>();
        check_derivative::<QuinticSpline>();
        check_derivative::<WendlandC4>();
    }

    #[test]
    fn branch_free_forms_equal_the_piecewise_definitions() {
        for i in 0..=3000 {
            let q = f64::from(i) * 0.001;
            let cubic = if q < 1.0 {
                1.0 - 1.5 * q * q + 0.75 * q * q * q
            } else if q < 2.0 {
                0.25 * (2.0 - q).powi(3)
            } else {
                0.0
            };
            let quintic = if q < 1.0 {
                (3.0 - q).powi(5) - 6.0 * (2.0 - q).powi(5) + 15.0 * (1.0 - q).powi(5)
            } else if q < 2.0 {
                (3.0 - q).powi(5) - 6.0 * (2.0 - q).powi(5)
            } else if q < 3.0 {
                (3.0 - q).powi(5)
            } else {
                0.0
            };
            // Round-off of the differing operation order only.
            assert!((CubicSpline::w(q) - cubic).abs() < 1e-14, "cubic q = {q}");
            assert!(
                (QuinticSpline::w(q) - quintic).abs() < 1e-12,
                "quintic q = {q}"
            );
        }
    }

    #[test]
    fn kernels_vanish_at_and_beyond_support() {
        fn check<K: Kernel>() {
            for q in [K::RADIUS, K::RADIUS + 1e-12, K::RADIUS * 2.0] {
                assert_eq!(K::w(q), 0.0);
                assert_eq!(K::dw_dq(q), 0.0);
            }
            // Continuous at the support edge: just inside, w is tiny.
            assert!(K::w(K::RADIUS - 1e-4) < 1e-10 * K::w(0.0));
        }
        check::<CubicSpline>();
        check::<QuinticSpline>();
        check::<WendlandC4>();
    }

    #[test]
    fn parse_display_and_serde_spell_every_kernel_alike() {
        for k in KernelKind::ALL {
            assert_eq!(k.name().parse::<KernelKind>(), Ok(k));
            assert_eq!(k.to_string(), k.name());
            let quoted = format!("\"{}\"", k.name());
            assert_eq!(serde_json::to_string(&k).unwrap(), quoted);
            assert_eq!(serde_json::from_str::<KernelKind>(&quoted).unwrap(), k);
        }
        let err = "Cubic".parse::<KernelKind>().unwrap_err();
        assert_eq!(
            err.to_string(),
            "unknown kernel 'Cubic' (expected cubic, quintic or wendland-c4)"
        );
        // What clap's value_parser needs of a FromStr error.
        fn boxable<E: std::error::Error + Send + Sync + 'static>(_: &E) {}
        boxable(&err);
    }

    #[test]
    fn neighbour_numbers_match_physics_table() {
        // docs/physics.md 1: 57.9 for the cubic at eta 1.2, 113 for quintic (1.0) and C4 (1.5).
        assert!((KernelKind::Cubic.neighbours(1.2) - 57.9).abs() < 0.05);
        assert!((KernelKind::Quintic.neighbours(1.0) - 113.1).abs() < 0.1);
        assert!((KernelKind::WendlandC4.neighbours(1.5) - 113.1).abs() < 0.1);
    }
}
