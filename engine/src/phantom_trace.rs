//! PHANTOM's forcing sequence, replayed on this engine: the comparison with the reference code
//! (docs/phantom-comparison.md) drives both codes with the same OU phases, so that what remains
//! between them is the hydrodynamics, not two random streams.
//!
//! A trace holds, for each of PHANTOM's derivative evaluations, its time and the 6 OU phases per
//! mode it used (recorded by a few lines added to PHANTOM's `forcing.f90`, converted by
//! `reference/phantom/trace_to_bin.py`). Binary, little-endian: the magic `RYNDPHT1`, the mode
//! count as u32, then records of the time as f64 and the phases as f32 in PHANTOM's mode order.
//! f32 keeps the phases to 6e-8 relative, far below what the comparison resolves, at half the
//! size in the repository. Parsing bytes is not IO: the caller reads the file.

use crate::driving::Mode;
use crate::error::Result;
use crate::integrator::Simulation;

const MAGIC: &[u8; 8] = b"RYNDPHT1";

/// For each of `modes` (in [`crate::driving::modes`] order), the index of the same mode in
/// PHANTOM's order: the same loops over n_x, n_y, n_z, but the four signs of (n_y, n_z) taken as
/// (+, +), (-, +), (+, -), (-, -) where ours are (+, +), (+, -), (-, +), (-, -). Modes with the same
/// wavevector (n_y or n_z zero) are matched in order; either way the force is the same.
pub fn phantom_order(modes: &[Mode]) -> Vec<usize> {
    let mut theirs = modes.to_vec();
    for group in theirs.chunks_mut(4) {
        if group.len() == 4 {
            group.swap(1, 2);
        }
    }
    let mut used = vec![false; theirs.len()];
    modes
        .iter()
        .map(|m| {
            let j = (0..theirs.len())
                .find(|&j| !used[j] && theirs[j].n == m.n)
                .unwrap_or(0);
            used[j] = true;
            j
        })
        .collect()
}

/// A recorded forcing sequence, phases in our mode order.
#[derive(Clone, Debug)]
pub struct ForcingTrace {
    times: Vec<f64>,
    phases: Vec<Vec<f64>>,
}

impl ForcingTrace {
    /// Parse a trace for these modes; the error says what does not fit.
    pub fn from_bytes(bytes: &[u8], modes: &[Mode]) -> std::result::Result<Self, String> {
        if bytes.len() < 12 || &bytes[..8] != MAGIC {
            return Err("not a forcing trace (magic RYNDPHT1)".into());
        }
        let n = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize;
        if n != modes.len() {
            return Err(format!("{n} modes in the trace, {} driven", modes.len()));
        }
        let record = 8 + 6 * n * 4;
        let body = &bytes[12..];
        if body.is_empty() || !body.len().is_multiple_of(record) {
            return Err(format!("{} bytes of records of {record}", body.len()));
        }
        let order = phantom_order(modes);
        let mut times = Vec::new();
        let mut phases = Vec::new();
        for r in body.chunks_exact(record) {
            let mut t = [0u8; 8];
            t.copy_from_slice(&r[..8]);
            times.push(f64::from_le_bytes(t));
            let raw: Vec<f64> = r[8..]
                .chunks_exact(4)
                .map(|b| f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])))
                .collect();
            let mut ours = vec![0.0; 6 * n];
            for (m, &j) in order.iter().enumerate() {
                ours[6 * m..6 * m + 6].copy_from_slice(&raw[6 * j..6 * j + 6]);
            }
            phases.push(ours);
        }
        if times.windows(2).any(|w| w[1] < w[0]) {
            return Err("record times decrease".into());
        }
        Ok(ForcingTrace { times, phases })
    }

    /// The phases of PHANTOM's last evaluation at or before `t` (the first record before it).
    pub fn phases_at(&self, t: f64) -> &[f64] {
        let i = self.times.partition_point(|&tr| tr <= t + 1e-12);
        &self.phases[i.saturating_sub(1)]
    }

    /// Time of the last record.
    pub fn end(&self) -> f64 {
        self.times.last().copied().unwrap_or(0.0)
    }
}

/// Run `sim` (driven, with an update interval longer than the run, so that its own schedule
/// never advances the phases) to `t_end`, every evaluation taking the trace's phases at its
/// time; `observe` sees the state at t = 0 and after every step.
pub fn replay(
    sim: &mut Simulation,
    trace: &ForcingTrace,
    t_end: f64,
    mut observe: impl FnMut(&Simulation),
) -> Result<()> {
    if sim.set_driving_phases(trace.phases_at(sim.time)) {
        sim.reevaluate_driving();
    }
    observe(sim);
    while sim.time < t_end {
        sim.set_driving_phases(trace.phases_at(sim.time + sim.dt));
        sim.step()?;
        observe(sim);
    }
    Ok(())
}
