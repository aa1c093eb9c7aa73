//! How well a point's simulation kept what it must: momentum always (pair forces are
//! antisymmetric, so only summation round-off moves it), and the energy budget where it closes
//! (adiabatic gas: kinetic + internal energy changes only by the driving's work). Read from the
//! per-step logs of the point's segments, the first of which holds the t = 0 state.

use reynolds_cache::Store;
use reynolds_engine::Eos;

use super::ResultsError;
use crate::entries::steps::StepLog;
use crate::graph::{Graph, PointTasks};

/// The largest departures over the run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Conservation {
    /// max_t |P(t) - P(0)| / max_t (M v_rms): momentum gained, in units of the flow's momentum
    /// scale (the box of side 1 and density 1 holds mass 1).
    pub momentum_error: f64,
    /// Adiabatic only: max_t |E(t) - E(0) - W(t)| / E(0), E kinetic plus internal energy, W the
    /// driving's work.
    pub energy_error: Option<f64>,
}

/// The point's step log, its segments' logs in order; `None` if a segment is not cached.
pub fn point_log(
    graph: &Graph,
    store: &Store,
    pt: &PointTasks,
) -> Result<Option<Vec<StepLog>>, ResultsError> {
    let mut log = Vec::new();
    for &seg in &pt.segments {
        let Some(entry) = store.get(&graph.dag[seg].key)? else {
            return Ok(None);
        };
        log.extend(StepLog::read_log(&entry)?);
    }
    Ok(Some(log))
}

/// The conservation figures of a point with step log `log`.
pub fn of_point(pt: &PointTasks, log: &[StepLog]) -> Option<Conservation> {
    let adiabatic = matches!(pt.point.engine.eos, Eos::Adiabatic { .. });
    measure(log, adiabatic)
}

/// The figures of one run's log (`None` for an empty log).
pub fn measure(log: &[StepLog], adiabatic: bool) -> Option<Conservation> {
    let first = log.first()?;
    let mass = 1.0;
    let energy = |s: &StepLog| s.kinetic_energy + s.internal_energy - s.driving_work;
    let (e0, p0) = (energy(first), first.momentum);
    let (mut dp, mut scale, mut de) = (0.0f64, 0.0f64, 0.0f64);
    for s in log {
        let d: f64 = (0..3).map(|i| (s.momentum[i] - p0[i]).powi(2)).sum();
        dp = dp.max(d.sqrt());
        // M v_rms = sqrt(2 M E_kin).
        scale = scale.max((2.0 * mass * s.kinetic_energy).sqrt());
        de = de.max((energy(s) - e0).abs());
    }
    Some(Conservation {
        momentum_error: if scale > 0.0 { dp / scale } else { dp },
        energy_error: adiabatic.then(|| de / e0.abs().max(f64::MIN_POSITIVE)),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn step(ke: f64, ie: f64, w: f64, p: [f64; 3]) -> StepLog {
        StepLog {
            kinetic_energy: ke,
            internal_energy: ie,
            momentum: p,
            driving_work: w,
            ..StepLog::default()
        }
    }

    #[test]
    fn departures_are_measured_against_the_start() {
        let log = [
            step(0.5, 1.5, 0.0, [0.0, 0.0, 0.0]),
            // Kinetic energy 2: M v_rms = 2; momentum moved by (3, 4) x 1e-15.
            step(2.0, 0.5, 0.5, [3e-15, 4e-15, 0.0]),
            step(1.0, 1.0, 0.1, [1e-15, 0.0, 0.0]),
        ];
        let c = measure(&log, true).expect("a log");
        // |(3, 4)| x 1e-15 over 2, to the rounding of a square root.
        assert!((c.momentum_error / 2.5e-15 - 1.0).abs() < 1e-12, "{c:?}");
        // E - W: 2.0, 2.0, 1.9: the largest departure 0.1 of 2.
        let e = c.energy_error.expect("adiabatic");
        assert!((e - 0.05).abs() < 1e-12, "{e}");
        assert_eq!(measure(&log, false).expect("a log").energy_error, None);
        assert_eq!(measure(&[], true), None);
    }
}
