//! The shear-wave measurement of a viscosity (docs/physics.md 9.2): a wave v_y = A sin(k x),
//! k = 2 pi / L, decays as exp(-nu k^2 t) under a kinematic shear viscosity nu, so the decay
//! rate of its amplitude measures nu. The simulation logs the amplitude every step (the
//! mass-weighted projection of v_y onto sin(k x)); the fit of ln A against t gives the rate.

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
    /// Fitted decay rate of the amplitude (1 / time).
    pub rate: f64,
    /// rate / k^2: the kinematic viscosity the decay implies.
    pub nu: f64,
    /// Mean h over the steps (h of nu = c alpha cs h).
    pub h_mean: f64,
    /// The amplitude at the end over that at the start.
    pub remaining: f64,
}

/// Least-squares slope of ln A against t over every logged step of a box of side `side`.
/// `None` without at least three steps with an amplitude, or if one is not positive (a wave
/// that changed sign was not decaying as a shear wave).
pub fn decay(log: &[StepLog], side: f64) -> Option<Decay> {
    let pts: Vec<(f64, f64)> = log
        .iter()
        .map(|s| s.shear_amplitude.map(|a| (s.t, a)))
        .collect::<Option<_>>()?;
    if pts.len() < 3 || pts.iter().any(|&(_, a)| !(a.is_finite() && a > 0.0)) {
        return None;
    }
    let n = pts.len() as f64;
    let (mt, ml) = pts.iter().fold((0.0, 0.0), |(t, l), &(ti, ai)| {
        (t + ti / n, l + ai.ln() / n)
    });
    let (mut stt, mut stl) = (0.0, 0.0);
    for &(t, a) in &pts {
        stt += (t - mt) * (t - mt);
        stl += (t - mt) * (a.ln() - ml);
    }
    let rate = -stl / stt;
    let k = TAU / side;
    Some(Decay {
        rate,
        nu: rate / (k * k),
        h_mean: log.iter().map(|s| s.h_mean).sum::<f64>() / n,
        remaining: pts[pts.len() - 1].1 / pts[0].1,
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

    /// A log of an exact exponential decay gives its rate and nu = rate / k^2.
    #[test]
    fn the_fit_recovers_an_exponential_decay() {
        let nu = 2e-3;
        let rate = nu * TAU * TAU;
        let log: Vec<StepLog> = (0..50)
            .map(|i| {
                let t = f64::from(i) * 0.03;
                StepLog {
                    shear_amplitude: Some(0.01 * (-rate * t).exp()),
                    h_mean: 0.075,
                    t,
                    ..StepLog::default()
                }
            })
            .collect();
        let d = decay(&log, 1.0).expect("a decay");
        assert!((d.nu / nu - 1.0).abs() < 1e-9, "{d:?}");
        assert!((d.h_mean - 0.075).abs() < 1e-12);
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
