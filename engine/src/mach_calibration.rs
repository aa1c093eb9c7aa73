//! The driving energy for a target rms Mach number: a first guess, and the correction from
//! trial runs (the pipeline's per-point calibration and [`calibrate_mach`] share it).
//!
//! The achieved Mach number is not a power of the energy with one exponent: in a viscous box
//! still spinning up (Mach 0.1 at 16^3 by t = 10) M grows like E^0.6, in steady subsonic
//! turbulence like E^(1/3) (dissipation V^3 / L), and where the forcing changes more slowly than
//! an eddy turns over (Mach 3, T = 1 > L / V) the flow follows the force itself, M ~ E^0.27.
//! So the guess interpolates measured points, and a correction uses the exponent measured
//! between its own trials once it has two.

use crate::driving::DrivingKind;

/// (rms Mach number over t = 5-10, OU energy) of the default Re-vs-Mach study's points driven
/// at E = 2e-4 (M / 0.36)^3 (asked 0.1, 0.3 and 3; resolutions 16-32, both alphas): the
/// measured response the guess interpolates, log-linearly, extrapolating the end slopes.
const ANCHORS: [(f64, f64); 3] = [(0.037, 4.2867e-6), (0.26, 1.1574e-4), (1.7, 0.11574)];

/// The exponent p of M ~ E^p on the anchor segment that holds `mach` (or the end one).
fn segment(mach: f64) -> (usize, f64) {
    let i = ANCHORS[1..ANCHORS.len() - 1]
        .iter()
        .take_while(|a| mach > a.0)
        .count();
    let ((m0, e0), (m1, e1)) = (ANCHORS[i], ANCHORS[i + 1]);
    (i, (m1 / m0).ln() / (e1 / e0).ln())
}

/// First guess of the OU energy for a target rms Mach number (the anchors above).
pub fn energy_guess(target_mach: f64) -> f64 {
    let (i, p) = segment(target_mach);
    let (m0, e0) = ANCHORS[i];
    e0 * (target_mach / m0).powf(1.0 / p)
}

/// The exponent of M ~ E^p a first correction assumes: what the same point shows between its
/// own trials, measured on 8^3 boxes over t = 1.5-3 (0.40-0.45 at Mach 0.1 and 0.3 with either
/// alpha; 0.17-0.35 at Mach 3). Steeper than the guess's anchors between Mach 0.037 and 0.26
/// (0.59), which compare points at different stages of their spin-up.
pub fn first_slope(mach: f64) -> f64 {
    if mach < 1.0 {
        0.4
    } else {
        0.3
    }
}

/// Bounds of an exponent measured between two trials: below them the two Mach numbers differ
/// by less than their run-to-run scatter and the ratio says little (a measured 0.05 would ask
/// for a 10^9 times larger energy). One not positive says nothing: the first correction's is
/// used.
const SLOPE_RANGE: [f64; 2] = [0.15, 1.0];

/// Largest factor between two successive trial energies.
const MAX_STEP: f64 = 1e4;

/// Whether `mach` is within the relative `tolerance` of `target`.
pub fn within(mach: f64, target: f64, tolerance: f64) -> bool {
    (mach / target - 1.0).abs() <= tolerance
}

/// The next trial energy after `trials` ((energy, achieved Mach), in order; at least one):
/// E_last (M_target / M_last)^(1/p), p the exponent between the last two trials (bounded), or
/// [`first_slope`] after one trial.
pub fn next_energy(trials: &[(f64, f64)], target_mach: f64) -> f64 {
    let Some(&(energy, mach)) = trials.last() else {
        return energy_guess(target_mach);
    };
    if !(mach > 0.0 && mach.is_finite()) {
        // Nothing moved (or it blew up): the largest step in the direction that helps.
        return if mach > 0.0 {
            energy / MAX_STEP
        } else {
            energy * MAX_STEP
        };
    }
    let measured = match trials {
        [.., (e0, m0), (e1, m1)] if e0 != e1 && *m0 > 0.0 => {
            Some((m1 / m0).ln() / (e1 / e0).ln()).filter(|p| p.is_finite() && *p > 0.0)
        }
        _ => None,
    };
    let p = measured.map_or(first_slope(target_mach), |p| {
        p.clamp(SLOPE_RANGE[0], SLOPE_RANGE[1])
    });
    let step = (target_mach / mach)
        .powf(1.0 / p)
        .clamp(1.0 / MAX_STEP, MAX_STEP);
    energy * step
}

/// Outcome of [`calibrate_mach`]: the driving energy to use and what the trials measured.
#[derive(Clone, Debug, PartialEq)]
pub struct Calibration {
    /// Energy parameter expected to give the target rms Mach number.
    pub energy: f64,
    /// (energy, time-averaged rms Mach) of each calibration run.
    pub trials: Vec<(f64, f64)>,
}

/// Calibrate the driving energy for a target rms Mach number cheaply, on a smaller box: drive a
/// uniform box of `nx`^3 particles from rest to `t_end` with each trial energy, average the rms
/// Mach number over [t_from, t_end] (weighted by time), and correct with [`next_energy`]. Two
/// trials: the guess and its correction; the returned energy is the second correction. (The
/// pipeline calibrates each point on its own run instead: exact, at the run's cost.)
pub fn calibrate_mach(
    config: crate::EngineConfig,
    target_mach: f64,
    nx: usize,
    t_from: f64,
    t_end: f64,
) -> crate::Result<Calibration> {
    use crate::{initial, EngineConfig, Lattice, PeriodicBox, Simulation};
    let domain = PeriodicBox::cube(1.0);
    let mut trials = Vec::new();
    for _ in 0..2 {
        let mut c: EngineConfig = config;
        c.driving.kind = DrivingKind::OrnsteinUhlenbeck;
        c.driving.energy = next_energy(&trials, target_mach);
        let p = initial::uniform_box(&domain, Lattice::Cubic, nx, 1.0, c.eta);
        let mut sim = Simulation::new(c, domain, p)?;
        let (mut weighted, mut span) = (0.0, 0.0);
        while sim.time < t_end {
            let report = sim.step()?;
            if sim.time > t_from {
                weighted += sim.diagnostics().mach_rms * report.dt;
                span += report.dt;
            }
        }
        trials.push((c.driving.energy, weighted / span.max(f64::MIN_POSITIVE)));
    }
    Ok(Calibration {
        energy: next_energy(&trials, target_mach),
        trials,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_guess_passes_through_its_anchors_and_is_monotone() {
        for (m, e) in ANCHORS {
            // Rounding of the anchors' logarithms only.
            assert!(
                (energy_guess(m) / e - 1.0).abs() < 1e-12,
                "{m}: {}",
                energy_guess(m)
            );
        }
        let machs = [0.005, 0.01, 0.05, 0.1, 0.3, 1.0, 3.0, 10.0];
        let energies: Vec<f64> = machs.iter().map(|&m| energy_guess(m)).collect();
        assert!(energies.windows(2).all(|w| w[0] < w[1]), "{energies:?}");
        let slope = |m: f64| segment(m).1;
        assert!((slope(0.1) - 0.59).abs() < 0.01 && (slope(3.0) - 0.27).abs() < 0.01);
    }

    /// Trials of a response M = c E^p, as a run's window average would give.
    fn converge(c: f64, p: f64, target: f64) -> Vec<(f64, f64)> {
        let mut trials = Vec::new();
        for _ in 0..6 {
            let e = next_energy(&trials, target);
            trials.push((e, c * e.powf(p)));
            if within(trials.last().unwrap().1, target, 0.01) {
                break;
            }
        }
        trials
    }

    #[test]
    fn the_correction_converges_on_any_power_law_in_the_physical_range() {
        // Exponents from the force-following to the viscous regime, responses 3x off the
        // guess either way: within 1% by the fourth trial (secant on a power law is exact after
        // two trials once the exponent is measured; the bounds cost at most one more).
        for p in [0.2, 0.27, 1.0 / 3.0, 0.5, 0.7] {
            for target in [0.01, 0.1, 0.3, 3.0, 10.0] {
                for off in [1.0 / 3.0, 1.0, 3.0] {
                    let c = off * target / energy_guess(target).powf(p);
                    let trials = converge(c, p, target);
                    assert!(
                        trials.len() <= 4 && within(trials.last().unwrap().1, target, 0.01),
                        "p {p}, target {target}, off {off}: {trials:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn a_correction_is_bounded_when_the_trials_say_nothing() {
        // A response barely above its scatter: the step is the bounded exponent's, not 10^9.
        let t = [(1e-3, 0.2), (2e-3, 0.201)];
        let e = next_energy(&t, 0.3);
        let expected = 2e-3 * (0.3f64 / 0.201).powf(1.0 / SLOPE_RANGE[0]);
        assert!((e / expected - 1.0).abs() < 1e-12, "{e}");
        // None at all, or a dead box: the first correction's exponent, the largest step up.
        let t = [(1e-3, 0.2), (2e-3, 0.2)];
        let expected = 2e-3 * 1.5f64.powf(1.0 / first_slope(0.3));
        assert!((next_energy(&t, 0.3) / expected - 1.0).abs() < 1e-12);
        assert_eq!(next_energy(&[(1e-3, 0.0)], 0.3), 1e-3 * MAX_STEP);
        // A falling response (noise) falls back to the first correction's exponent.
        let t = [(1e-3, 0.25), (2e-3, 0.24)];
        let e = next_energy(&t, 0.3);
        let expected = 2e-3 * (0.3f64 / 0.24).powf(1.0 / first_slope(0.3));
        assert!((e / expected - 1.0).abs() < 1e-12, "{e}");
    }
}
