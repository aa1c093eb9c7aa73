//! Wall-clock time per phase of the step, for the benchmark's time split.

use std::time::{Duration, Instant};

/// Time spent per phase, summed over `steps` steps.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepTimings {
    /// Sorting particles into cells and preparing the search (the lists themselves are built
    /// inside the density solve, a chunk at a time).
    pub neighbours: Duration,
    /// Neighbour lists, smoothing-length iterations and density sums.
    pub density: Duration,
    /// Force evaluation.
    pub force: Duration,
    /// Kicks, drift, timestep and checks.
    pub other: Duration,
    /// Steps timed.
    pub steps: u64,
}

impl StepTimings {
    /// Total over phases.
    pub fn total(&self) -> Duration {
        self.neighbours + self.density + self.force + self.other
    }
}

/// Splits elapsed time into laps.
pub(crate) struct Stopwatch(Instant);

impl Stopwatch {
    pub(crate) fn start() -> Self {
        Stopwatch(Instant::now())
    }

    /// Time since the last lap (or the start).
    pub(crate) fn lap(&mut self) -> Duration {
        let now = Instant::now();
        let d = now - self.0;
        self.0 = now;
        d
    }
}
