//! The shear-wave measurement of a viscosity (docs/physics.md 9.2): a wave v_y = A sin(k x),
//! k = 2 pi / L, decays as exp(-nu k^2 t) under a kinematic shear viscosity nu, so the decay
//! rate of its amplitude measures nu. The simulation logs the amplitude every step (the
//! mass-weighted projection of v_y onto sin(k x)).
//!
//! An SPH arrangement at rest is not a fluid to shear: a lattice or a glass resists it like a
//! soft solid, so the wave also oscillates (a transverse elastic wave; the quiet cubic glass at
//! eta 1.2 turns it over in t ~ 1.4), or grows where the lattice is unstable to sliding. So the
//! fit is of the damped oscillator A' = -gamma A - w2 D, D' = A, D(0) = 0, integrated once:
//! A(t) - A(0) = -gamma int_0^t A - w2 int_0^t int_0^s A, linear least squares in gamma (the
//! viscous rate, nu = gamma / k^2) and w2 (the arrangement's rigidity: w^2, negative where it
//! is unstable). Without rigidity this is the exponential decay.
use reynolds_engine::{KernelKind, Particles};
use std::f64::consts::TAU;

use crate::entries::steps::StepLog;

/// The amplitude of a study's shear wave unless it sets one (in units of the sound speed): small
/// enough that the signal velocity's beta term, ~ beta |v_ab| ~ beta A k h, stays a few per cent
/// of alpha cs at alpha 0.25.
pub const DEFAULT_AMPLITUDE: f64 = 0.01;

/// Set v = (0, amplitude sin(2 pi x / side), 0).
pub fn set(p: &mut Particles, amplitude: f64, side: f64) {
    for a in 0..p.len() {
        p.vx[a] = 0.0;
        p.vy[a] = amplitude * (TAU * p.x[a] / side).sin();
        p.vz[a] = 0.0;
    }
}

/// The wave's amplitude: sum m v_y sin(k x) / sum m sin^2(k x), exact for a pure wave on any
/// particle arrangement.
pub fn amplitude(p: &Particles, side: f64) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for a in 0..p.len() {
        let w = (TAU * p.x[a] / side).sin();
        num += p.m[a] * p.vy[a] * w;
        den += p.m[a] * w * w;
    }
    num / den
}

/// What a run's log says about its viscosity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decay {
    /// Fitted viscous rate gamma of the amplitude (1 / time).
    pub rate: f64,
    /// rate / k^2: the kinematic viscosity the decay implies.
    pub nu: f64,
    /// Fitted rigidity w^2 of the arrangement (1 / time^2; negative: the wave grows).
    pub rigidity: f64,
    /// Mean h over the steps (h of nu = c alpha cs h).
    pub h_mean: f64,
    /// The amplitude at the end over that at the start.
    pub remaining: f64,
}

/// The damped-oscillator fit (module doc) over every logged step of a box of side `side`.
/// `None` without at least three steps with an amplitude, with one that is not finite, or with
/// a first amplitude of 0.
pub fn decay(log: &[StepLog], side: f64) -> Option<Decay> {
    let pts: Vec<(f64, f64)> = log
        .iter()
        .map(|s| s.shear_amplitude.map(|a| (s.t, a)))
        .collect::<Option<_>>()?;
    if pts.len() < 3 || pts.iter().any(|&(t, a)| !(a.is_finite() && t.is_finite())) {
        return None;
    }
    let a0 = pts[0].1;
    if a0 == 0.0 {
        return None;
    }
    // Trapezoid integrals I1 = int A, I2 = int I1 from the first logged time; the fit of
    // y = A - A0 = -gamma I1 - w2 I2 by the 2 x 2 normal equations.
    let (mut i1, mut i2) = (0.0, 0.0);
    let (mut s11, mut s12, mut s22, mut s1y, mut s2y) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for w in pts.windows(2) {
        let ((t0, a), (t1, b)) = (w[0], w[1]);
        let dt = t1 - t0;
        let i1_next = i1 + 0.5 * (a + b) * dt;
        i2 += 0.5 * (i1 + i1_next) * dt;
        i1 = i1_next;
        let y = b - a0;
        s11 += i1 * i1;
        s12 += i1 * i2;
        s22 += i2 * i2;
        s1y += i1 * y;
        s2y += i2 * y;
    }
    let det = s11 * s22 - s12 * s12;
    if !(det.is_finite() && det.abs() > 0.0) {
        return None;
    }
    let rate = -(s1y * s22 - s2y * s12) / det;
    let rigidity = -(s2y * s11 - s1y * s12) / det;
    let k = TAU / side;
    let n = pts.len() as f64;
    Some(Decay {
        rate,
        nu: rate / (k * k),
        rigidity,
        h_mean: log.iter().map(|s| s.h_mean).sum::<f64>() / n,
        remaining: pts[pts.len() - 1].1 / a0,
    })
}

/// The kernel's av_factor = int q^4 w' dq / int q^3 w' dq (docs/physics.md 3.3, PHANTOM's
/// values).
pub fn av_factor(kernel: KernelKind) -> f64 {
    match kernel {
        KernelKind::Cubic => 124.0 / 105.0,
        KernelKind::Quintic => 2771.0 / 1890.0,
        KernelKind::WendlandC4 => 35.0 / 36.0,
    }
}

/// The approaching-pairs prediction of nu_shear / (alpha cs h) for the signal-velocity
/// viscosity (docs/physics.md 3.3): half of the all-pairs limit 0.1 av_factor, since in a shear
/// flow only half of the pair directions approach.
pub fn predicted_coefficient(kernel: KernelKind) -> f64 {
    0.05 * av_factor(kernel)
}

/// The coefficient Price (2012) Eq. 3 assumes: nu = alpha v_sig h / 10.
pub const PAPER_COEFFICIENT: f64 = 0.1;

#[cfg(test)]
mod tests {
    use super::*;
    use reynolds_engine::kernel::{CubicSpline, Kernel, QuinticSpline, WendlandC4};

    fn integral<K: Kernel>(power: i32) -> f64 {
        // Midpoint rule over the support, 10^5 cells: far inside the 1e-6 asserted.
        let n = 100_000;
        let dq = K::RADIUS / f64::from(n);
        (0..n)
            .map(|i| {
                let q = (f64::from(i) + 0.5) * dq;
                q.powi(power) * K::dw_dq(q) * dq
            })
            .sum()
    }

    /// The av_factor constants are the engine's kernels' (not a transcription slip).
    #[test]
    fn av_factors_follow_from_the_kernels() {
        let got = [
            integral::<CubicSpline>(4) / integral::<CubicSpline>(3),
            integral::<QuinticSpline>(4) / integral::<QuinticSpline>(3),
            integral::<WendlandC4>(4) / integral::<WendlandC4>(3),
        ];
        for (k, g) in KernelKind::ALL.into_iter().zip(got) {
            assert!((g / av_factor(k) - 1.0).abs() < 1e-6, "{k}: {g}");
        }
    }

    /// A log of the damped oscillator's exact solution A0 e^(-g t / 2) (cos w't - g / (2 w')
    /// sin w't) (A(0) = A0, A'(0) = -g A0) as a run of `dt` steps logs it.
    fn oscillator(g: f64, w2: f64, dt: f64, steps: i32) -> Vec<StepLog> {
        (0..steps)
            .map(|i| {
                let t = f64::from(i) * dt;
                let d = w2 - 0.25 * g * g;
                let (c, s) = if d > 0.0 {
                    let w = d.sqrt();
                    ((w * t).cos(), (w * t).sin() / w)
                } else if d < 0.0 {
                    let w = (-d).sqrt();
                    ((w * t).cosh(), (w * t).sinh() / w)
                } else {
                    (1.0, t)
                };
                StepLog {
                    shear_amplitude: Some(0.01 * (-0.5 * g * t).exp() * (c - 0.5 * g * s)),
                    h_mean: 0.075,
                    t,
                    ..StepLog::default()
                }
            })
            .collect()
    }

    /// The fit recovers the viscous rate whether the arrangement is rigid (the amplitude
    /// changes sign), unstable (it grows) or a fluid (a pure exponential decay), to the
    /// trapezoid rule's O(dt^2) (dt = 0.01: 1e-4 relative is far above it).
    #[test]
    fn the_fit_recovers_the_viscous_rate_with_or_without_rigidity() {
        let nu = 2e-3;
        let g = nu * TAU * TAU;
        for w2 in [0.0, 1.2, 0.09, -0.5] {
            let log = oscillator(g, w2, 0.01, 150);
            let d = decay(&log, 1.0).expect("a decay");
            assert!((d.nu / nu - 1.0).abs() < 1e-4, "w2 {w2}: {d:?}");
            assert!((d.rigidity - w2).abs() < 1e-3, "w2 {w2}: {d:?}");
            assert!((d.h_mean - 0.075).abs() < 1e-12);
        }
        // A wave that crosses zero (w2 1.2, to t = 1.5) is still measured.
        let crossing = oscillator(g, 1.2, 0.01, 150);
        assert!(crossing.last().unwrap().shear_amplitude.unwrap() < 0.0);
        // Without amplitudes (not a shear wave) there is nothing to fit.
        let plain: Vec<StepLog> = (0..5)
            .map(|i| StepLog {
                t: f64::from(i),
                ..StepLog::default()
            })
            .collect();
        assert_eq!(decay(&plain, 1.0), None);
    }
}
