//! PHANTOM's forcing sequence, replayed on this engine: the comparison with the reference code
//! (docs/phantom-comparison.md) drives both codes with the same OU phases, so that what remains
//! between them is the hydrodynamics, not two random streams.
//!
//! A trace is one seed's OU phase sequence, the same for every switch (PHANTOM draws the same
//! random numbers whatever the viscosity; only the times of its updates differ, one per step),
//! and one run's schedule: the time of each of PHANTOM's derivative evaluations that used a new
//! entry of the sequence, and its index. Both are recorded by a few lines added to PHANTOM's
//! `forcing.f90` and converted by `reference/phantom/trace_to_bin.py`. The sequence is binary,
//! little-endian: the magic `RYNDOUP1`, the mode count and the entry count as u32, then the
//! entries' 6 phases per mode as f32 in PHANTOM's mode order (f32 keeps them to 6e-8 relative,
//! far below what the comparison resolves, at half the size in the repository). The schedule is
//! CSV `t,phase`. Parsing bytes is not IO: the caller reads the files.

use crate::driving::Mode;
use crate::error::Result;
use crate::integrator::Simulation;

const MAGIC: &[u8; 8] = b"RYNDOUP1";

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

/// A recorded forcing sequence: the phase entries in our mode order and when each is used.
#[derive(Clone, Debug)]
pub struct ForcingTrace {
    table: Vec<Vec<f64>>,
    times: Vec<f64>,
    index: Vec<usize>,
}

impl ForcingTrace {
    /// Parse a phase sequence and a run's schedule for these modes; the error says what does not
    /// fit.
    pub fn from_parts(
        sequence: &[u8],
        schedule: &str,
        modes: &[Mode],
    ) -> std::result::Result<Self, String> {
        let word = |i: usize| -> usize {
            u32::from_le_bytes([
                sequence[i],
                sequence[i + 1],
                sequence[i + 2],
                sequence[i + 3],
            ]) as usize
        };
        if sequence.len() < 16 || &sequence[..8] != MAGIC {
            return Err("not an OU phase sequence (magic RYNDOUP1)".into());
        }
        let (n, count) = (word(8), word(12));
        if n != modes.len() {
            return Err(format!("{n} modes in the sequence, {} driven", modes.len()));
        }
        let entry = 6 * n * 4;
        if sequence.len() != 16 + count * entry {
            return Err(format!(
                "{} bytes for {count} entries of {entry}",
                sequence.len()
            ));
        }
        let order = phantom_order(modes);
        let table = sequence[16..]
            .chunks_exact(entry)
            .map(|e| {
                let raw: Vec<f64> = e
                    .chunks_exact(4)
                    .map(|b| f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])))
                    .collect();
                let mut ours = vec![0.0; 6 * n];
                for (m, &j) in order.iter().enumerate() {
                    ours[6 * m..6 * m + 6].copy_from_slice(&raw[6 * j..6 * j + 6]);
                }
                ours
            })
            .collect();
        let (mut times, mut index) = (Vec::new(), Vec::new());
        for (i, line) in schedule.lines().enumerate().skip(1) {
            let bad = || format!("schedule line {}: {line:?}", i + 1);
            let (t, k) = line.split_once(',').ok_or_else(bad)?;
            let t: f64 = t.trim().parse().map_err(|_| bad())?;
            let k: usize = k.trim().parse().map_err(|_| bad())?;
            if k >= count || times.last().is_some_and(|&last| t < last) {
                return Err(bad());
            }
            times.push(t);
            index.push(k);
        }
        if times.is_empty() {
            return Err("empty schedule".into());
        }
        Ok(ForcingTrace {
            table,
            times,
            index,
        })
    }

    /// The phases of PHANTOM's last evaluation at or before `t` (the first before it).
    pub fn phases_at(&self, t: f64) -> &[f64] {
        let i = self.times.partition_point(|&tr| tr <= t + 1e-12);
        &self.table[self.index[i.saturating_sub(1)]]
    }

    /// Time of the schedule's last change.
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
