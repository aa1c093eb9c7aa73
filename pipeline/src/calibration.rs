//! Calibration of each driven point's energy to its Mach number, by running the point itself.
//!
//! The rms Mach number a driving energy gives over a point's analysis window depends on the
//! point's resolution, viscosity and its own forcing realisation (seeds scatter 15% over a
//! window of a few decay times), so no run but the point's own predicts it within 10%. A point
//! therefore runs as a sequence of trials, each a complete, plain OU-driven run at one energy:
//! the first at the guess, each next one corrected from what the previous achieved
//! (`reynolds_engine::mach_calibration`), until one is within the tolerance. The accepted trial
//! is the point's result; the others stay in the cache as any task does.
//!
//! There is no calibration state to keep: trials are deterministic, so the sequence is replayed
//! from the cache (each trial's Reynolds entry holds its achieved Mach number) up to the first
//! trial not yet run. An interrupted calibration resumes where it stopped, and the same study
//! gives the same energies on any machine.

use std::fmt::Write as _;
use std::path::Path;

use rayon::prelude::*;
use reynolds_cache::{Key, KeyError, Store};
use reynolds_engine::mach_calibration::{next_energy, within};

use crate::entries::reynolds::ReynoldsOut;
use crate::entries::EntryError;
use crate::graph;
use crate::study::Point;

/// Why a calibration could not be replayed.
#[derive(Debug, thiserror::Error)]
pub enum CalibrationError {
    /// A trial's key could not be formed (a non-finite parameter).
    #[error(transparent)]
    Key(#[from] KeyError),
    /// The cache failed.
    #[error(transparent)]
    Cache(#[from] reynolds_cache::Error),
    /// A trial's reynolds entry could not be read.
    #[error(transparent)]
    Entry(#[from] EntryError),
}

/// One finished trial.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trial {
    /// Its driving energy.
    pub energy: f64,
    /// The rms Mach number it achieved over the analysis window.
    pub mach: f64,
    /// Its Reynolds task (kept by `cache gc`: the replay reads it).
    pub reynolds: Key,
}

/// Where a point's calibration stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// Not calibrated: an explicit energy, no driving, or a single trial asked for.
    Fixed,
    /// The next trial has not run yet.
    Pending,
    /// A trial is within the tolerance: it is the point's result.
    Accepted,
    /// Every trial allowed ran without reaching the tolerance: the closest one is the result.
    Exhausted,
}

impl Status {
    fn name(self) -> &'static str {
        match self {
            Status::Fixed => "fixed",
            Status::Pending => "pending",
            Status::Accepted => "accepted",
            Status::Exhausted => "exhausted",
        }
    }
}

/// A point with the energy of its current trial.
#[derive(Debug, Clone)]
pub struct Calibrated {
    /// The point to run (or whose results to report).
    pub point: Point,
    /// Finished trials, in order.
    pub trials: Vec<Trial>,
    /// Where it stands.
    pub status: Status,
}

/// The Reynolds task of `point` (the one entry that holds its window's Mach number).
fn reynolds_key(point: &Point) -> Result<Key, KeyError> {
    let g = graph::build(std::slice::from_ref(point))?;
    Ok(g.dag[g.points[0].reynolds].key)
}

fn achieved_mach(store: &Store, key: &Key) -> Result<Option<f64>, CalibrationError> {
    let Some(entry) = store.get(key)? else {
        return Ok(None);
    };
    Ok(Some(ReynoldsOut::read(&entry)?.mach_rms))
}

/// Replay one point's trials from the cache (none without one).
fn replay(point: &Point, store: Option<&Store>) -> Result<Calibrated, CalibrationError> {
    let Some(cal) = point.calibration else {
        return Ok(Calibrated {
            point: point.clone(),
            trials: Vec::new(),
            status: Status::Fixed,
        });
    };
    let target = point.base.mach;
    let mut trials: Vec<Trial> = Vec::new();
    let mut energy = point.engine.driving.energy;
    loop {
        let trial = point.with_driving_energy(energy);
        let key = reynolds_key(&trial)?;
        let Some(mach) = store.map(|s| achieved_mach(s, &key)).transpose()?.flatten() else {
            return Ok(Calibrated {
                point: trial,
                trials,
                status: Status::Pending,
            });
        };
        trials.push(Trial {
            energy,
            mach,
            reynolds: key,
        });
        if within(mach, target, cal.tolerance) {
            return Ok(Calibrated {
                point: trial,
                trials,
                status: Status::Accepted,
            });
        }
        if trials.len() >= cal.max_trials as usize {
            let miss = |t: &Trial| (t.mach / target).ln().abs();
            let best = trials
                .iter()
                .min_by(|a, b| miss(a).total_cmp(&miss(b)))
                .map_or(energy, |t| t.energy);
            return Ok(Calibrated {
                point: point.with_driving_energy(best),
                trials,
                status: Status::Exhausted,
            });
        }
        let history: Vec<(f64, f64)> = trials.iter().map(|t| (t.energy, t.mach)).collect();
        energy = next_energy(&history, target);
    }
}

/// Every point at the energy of its current trial, replayed from `store`.
pub fn resolve(
    points: &[Point],
    store: Option<&Store>,
) -> Result<Vec<Calibrated>, CalibrationError> {
    points.par_iter().map(|p| replay(p, store)).collect()
}

/// The points to build the graph of.
pub fn points(calibrated: &[Calibrated]) -> Vec<Point> {
    calibrated.iter().map(|c| c.point.clone()).collect()
}

/// How many points still wait for a trial.
pub fn pending(calibrated: &[Calibrated]) -> usize {
    calibrated
        .iter()
        .filter(|c| c.status == Status::Pending)
        .count()
}

/// How many trials have run, over every point.
pub fn trials(calibrated: &[Calibrated]) -> usize {
    calibrated.iter().map(|c| c.trials.len()).sum()
}

/// calibration.csv: one row per trial of every calibrated point, with the energy the point
/// runs at and its status (empty when no point calibrates).
pub fn table(calibrated: &[Calibrated]) -> String {
    let mut csv = String::from("point,mach,trial,energy,mach_rms,status\n");
    for c in calibrated.iter().filter(|c| c.status != Status::Fixed) {
        for (i, t) in c.trials.iter().enumerate() {
            let chosen = t.energy == c.point.engine.driving.energy;
            let status = if chosen { c.status.name() } else { "rejected" };
            let _ = writeln!(
                csv,
                "{},{},{},{:e},{},{status}",
                c.point.id,
                c.point.base.mach,
                i + 1,
                t.energy,
                t.mach
            );
        }
        if c.status == Status::Pending {
            let _ = writeln!(
                csv,
                "{},{},{},{:e},,pending",
                c.point.id,
                c.point.base.mach,
                c.trials.len() + 1,
                c.point.engine.driving.energy
            );
        }
    }
    csv
}

/// A line for people: how far the calibration is.
pub fn describe(calibrated: &[Calibrated]) -> Option<String> {
    let count = |s: Status| calibrated.iter().filter(|c| c.status == s).count();
    let calibrating = calibrated.len() - count(Status::Fixed);
    if calibrating == 0 {
        return None;
    }
    let trials = trials(calibrated);
    Some(format!(
        "driving calibration: {calibrating} points, {} accepted, {} exhausted (closest trial \
         used), {} waiting for a trial; {trials} trials run",
        count(Status::Accepted),
        count(Status::Exhausted),
        count(Status::Pending)
    ))
}

/// Write calibration.csv into `dir` when any point calibrates.
pub fn write(calibrated: &[Calibrated], dir: &Path) -> Result<(), crate::results::ResultsError> {
    if calibrated.iter().all(|c| c.status == Status::Fixed) {
        return Ok(());
    }
    crate::results::write_atomic(&dir.join("calibration.csv"), table(calibrated).as_bytes())
}
