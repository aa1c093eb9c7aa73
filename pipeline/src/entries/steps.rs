//! `diagnostics.jsonl` (a simulate entry: one JSON line per step, the state at t = 0 first when
//! the segment starts from initial conditions) and `diagnostics.json` (a snapshot entry: the
//! state at the snapshot). The fields are docs/design.md's `/diagnostics` MCAP message: the
//! engine's `Diagnostics` plus the step's dt and number, less its internal momentum scale, so
//! this format is the pipeline's own rather than the engine type serialised.

use reynolds_cache::{Entry, Writer};
use reynolds_engine::Diagnostics;
use serde::{Deserialize, Serialize};

use super::{read_json, write_json, EntryError};

/// A simulate entry's per-step log.
pub const LOG_FILE: &str = "diagnostics.jsonl";
/// A snapshot entry's diagnostics.
pub const SNAPSHOT_FILE: &str = "diagnostics.json";

/// Per-step diagnostics as logged.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct StepLog {
    /// Simulated time after the step.
    pub t: f64,
    /// Timestep taken.
    pub dt: f64,
    /// Completed steps.
    pub step: u64,
    /// Kinetic energy.
    pub kinetic_energy: f64,
    /// Internal energy (isothermal: sum m cs^2 ln rho).
    pub internal_energy: f64,
    /// Mass-weighted rms Mach number.
    pub mach_rms: f64,
    /// Mean alpha.
    pub alpha_mean: f64,
    /// Largest alpha.
    pub alpha_max: f64,
    /// Total momentum.
    pub momentum: [f64; 3],
    /// Mean smoothing length.
    pub h_mean: f64,
    /// Work done by the driving since t = 0.
    pub driving_work: f64,
    /// A shear-wave run only: the wave's amplitude (`crate::shear_wave::amplitude`). Absent
    /// otherwise, so other runs' logs are as before.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shear_amplitude: Option<f64>,
    /// A sound-wave run only: the wave's phase (`crate::sound_wave::phase`). Absent otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sound_phase: Option<f64>,
}

impl StepLog {
    /// The logged fields of `d`, after a step of `dt` that completed step `step`.
    pub fn new(d: &Diagnostics, dt: f64, step: u64) -> Self {
        StepLog {
            t: d.time,
            dt,
            step,
            kinetic_energy: d.kinetic_energy,
            internal_energy: d.internal_energy,
            mach_rms: d.mach_rms,
            alpha_mean: d.alpha_mean,
            alpha_max: d.alpha_max,
            momentum: d.momentum,
            h_mean: d.h_mean,
            driving_work: d.driving_work,
            shear_amplitude: None,
            sound_phase: None,
        }
    }

    /// One line of the log, newline included.
    pub fn line(&self) -> String {
        let mut line = serde_json::to_string(self).unwrap_or_default();
        line.push('\n');
        line
    }

    /// Write a snapshot's diagnostics.
    pub fn write_snapshot(&self, w: &mut Writer) -> Result<(), EntryError> {
        write_json(w, SNAPSHOT_FILE, self)
    }

    /// Read a snapshot's diagnostics.
    pub fn read_snapshot(e: &Entry) -> Result<StepLog, EntryError> {
        read_json(e, SNAPSHOT_FILE)
    }

    /// Read a simulate entry's log, line by line.
    pub fn read_log(e: &Entry) -> Result<Vec<StepLog>, EntryError> {
        let bytes = e.read(LOG_FILE)?;
        let text = String::from_utf8_lossy(&bytes);
        let lines = text.lines().filter(|l| !l.trim().is_empty());
        lines
            .map(|l| {
                serde_json::from_str(l).map_err(|why| EntryError::malformed(LOG_FILE, e, &why))
            })
            .collect()
    }
}
