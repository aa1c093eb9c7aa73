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
/// PHANTOM's order: the same loops over n_x, n_y, n_z, each wavevector's four signs of
/// (n_y, n_z) taken as (+, +), (-, +), (+, -), (-, -) where ours are (+, +), (+, -), (-, +),
/// (-, -): the middle two of every group of four swap.
pub fn phantom_order(modes: &[Mode]) -> Vec<usize> {
    (0..modes.len())
        .map(|m| m - m % 4 + [0, 2, 1, 3][m % 4])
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::driving::{modes, DrivingConfig};
    use std::f64::consts::TAU;

    #[test]
    #[allow(clippy::approx_constant)] // 6.28 is PHANTOM's own rounded band edge
    fn phantom_order_maps_each_mode_to_phantoms_mode_with_the_same_wavevector() {
        // PHANTOM's list, written out as `forcing.f90` builds it (kmin 6.28, kmax 18.85).
        let mut theirs = Vec::new();
        for nx in 0..=20i32 {
            for ny in 0..=8i32 {
                for nz in 0..=8i32 {
                    let k = TAU * f64::from(nx * nx + ny * ny + nz * nz).sqrt();
                    if (6.28..=18.85).contains(&k) {
                        for (sy, sz) in [(1, 1), (-1, 1), (1, -1), (-1, -1)] {
                            theirs.push([nx, sy * ny, sz * nz]);
                        }
                    }
                }
            }
        }
        let ours = modes(&DrivingConfig::default(), [1.0; 3]);
        assert_eq!(ours.len(), theirs.len());
        let order = phantom_order(&ours);
        let mut seen = vec![false; ours.len()];
        for (m, &j) in order.iter().enumerate() {
            assert_eq!(ours[m].n, theirs[j], "mode {m}");
            assert!(
                !std::mem::replace(&mut seen[j], true),
                "PHANTOM's mode {j} twice"
            );
        }
    }
}
