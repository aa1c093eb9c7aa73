//! The sound-wave measurement of the sound speed (docs/physics.md 9.3): a travelling wave
//! delta rho / rho = A sin(k x), v_x = A cs sin(k x), k = 2 pi / L, moves at cs, so the rotation
//! rate of its complex Fourier amplitude measures the speed SPH carries it at (its dispersion
//! and lattice errors). The simulation logs the wave's phase every step; the fit of the
//! unwrapped phase against t gives the speed.

use reynolds_engine::{Particles, PeriodicBox};
use std::f64::consts::TAU;

use crate::entries::steps::StepLog;

/// The amplitude of a study's sound wave unless it sets one (delta rho / rho): linear (the
/// steepening time 1 / (k A cs) is 160 crossing times) yet far above the round-off a lattice
/// amplifies over one period.
pub const DEFAULT_AMPLITUDE: f64 = 1e-3;

/// Displace the particles by xi = (A / k) cos(k x) along x (so delta rho / rho = A sin(k x))
/// and set v = (A cs sin(k x), 0, 0): the wave travelling towards +x.
pub fn set(p: &mut Particles, amplitude: f64, cs: f64, side: f64) {
    let k = TAU / side;
    let domain = PeriodicBox::cube(side);
    for a in 0..p.len() {
        let x0 = p.x[a];
        let (s, c) = (k * x0).sin_cos();
        p.x[a] = domain.wrap(0, x0 + amplitude / k * c);
        p.vx[a] = amplitude * cs * s;
        p.vy[a] = 0.0;
        p.vz[a] = 0.0;
    }
}

/// The wave's phase: the argument of sum m v_x exp(-i k x), in (-pi, pi]. A wave travelling at
/// c turns it at -k c.
pub fn phase(p: &Particles, side: f64) -> f64 {
    let k = TAU / side;
    let (mut re, mut im) = (0.0, 0.0);
    for a in 0..p.len() {
        let (s, c) = (k * p.x[a]).sin_cos();
        re += p.m[a] * p.vx[a] * c;
        im -= p.m[a] * p.vx[a] * s;
    }
    im.atan2(re)
}

/// The speed a run's log says the wave travelled at: the least-squares slope of the unwrapped
/// phase against t, over -k, in a box of side `side`. `None` without at least three logged
/// phases, or if one is not finite.
pub fn speed(log: &[StepLog], side: f64) -> Option<f64> {
    let raw: Vec<(f64, f64)> = log
        .iter()
        .map(|s| s.sound_phase.map(|p| (s.t, p)))
        .collect::<Option<_>>()?;
    if raw.len() < 3 || raw.iter().any(|&(_, p)| !p.is_finite()) {
        return None;
    }
    // Unwrap: a step turns the phase by k c dt, far below pi under the Courant condition.
    let mut pts = Vec::with_capacity(raw.len());
    let mut last = raw[0].1;
    for &(t, p) in &raw {
        let mut p = p;
        while p > last + 0.5 * TAU {
            p -= TAU;
        }
        while p < last - 0.5 * TAU {
            p += TAU;
        }
        pts.push((t, p));
        last = p;
    }
    let n = pts.len() as f64;
    let (mt, mp) = pts
        .iter()
        .fold((0.0, 0.0), |(t, q), &(ti, pi)| (t + ti / n, q + pi / n));
    let (mut stt, mut stp) = (0.0, 0.0);
    for &(t, p) in &pts {
        stt += (t - mt) * (t - mt);
        stp += (t - mt) * (p - mp);
    }
    Some(-(stp / stt) / (TAU / side))
}

#[cfg(test)]
mod tests {
    use super::*;
    use reynolds_engine::{initial, Lattice};

    /// The phase of a set wave is -pi/2 (v = A sin(k x)) and a wave moved by c t turns it by
    /// -k c t: the estimator and the sign convention `speed` relies on.
    #[test]
    fn the_phase_turns_as_the_wave_travels() {
        let domain = PeriodicBox::cube(1.0);
        let mut p = initial::uniform_box(&domain, Lattice::Cubic, 16, 1.0, 1.2);
        set(&mut p, 1e-3, 1.0, 1.0);
        assert!(
            (phase(&p, 1.0) + 0.25 * TAU).abs() < 1e-9,
            "{}",
            phase(&p, 1.0)
        );
        // Shift the velocity pattern by 0.1 in x on the undisplaced lattice (whose sums of
        // sin and cos are exact): the phase turns by -k 0.1.
        let mut p = initial::uniform_box(&domain, Lattice::Cubic, 16, 1.0, 1.2);
        for a in 0..p.len() {
            p.vx[a] = 1e-3 * (TAU * (p.x[a] - 0.1)).sin();
        }
        let want = -0.25 * TAU - TAU * 0.1;
        assert!((phase(&p, 1.0) - want).abs() < 1e-9);
    }

    /// A log of a phase turning at -k c through the branch cut gives c back.
    #[test]
    fn the_fit_unwraps_and_recovers_the_speed() {
        let c = 1.023;
        let log: Vec<StepLog> = (0..200)
            .map(|i| {
                let t = f64::from(i) * 0.01;
                let p = (-0.25 * TAU - TAU * c * t).rem_euclid(TAU) - 0.5 * TAU;
                StepLog {
                    sound_phase: Some(p),
                    t,
                    ..StepLog::default()
                }
            })
            .collect();
        let got = speed(&log, 1.0).expect("a speed");
        assert!((got / c - 1.0).abs() < 1e-9, "{got}");
        assert_eq!(speed(&log[..2], 1.0), None);
    }
}
