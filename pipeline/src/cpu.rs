//! CPU seconds of a task: each executor job runs its tasks on its own rayon pool, so the CPU time
//! of that pool's threads over a task is the task's, however its parallel loops were scheduled.

/// CPU seconds the calling thread has used (None where the platform has no thread clock).
fn thread_seconds() -> Option<f64> {
    #[cfg(unix)]
    {
        use nix::time::{clock_gettime, ClockId};
        clock_gettime(ClockId::CLOCK_THREAD_CPUTIME_ID)
            .ok()
            .map(|t| t.tv_sec() as f64 + t.tv_nsec() as f64 * 1e-9)
    }
    #[cfg(not(unix))]
    {
        None
    }
}

/// CPU seconds used so far by every thread of the rayon pool the caller runs in (the global pool
/// outside any).
pub fn pool_seconds() -> Option<f64> {
    rayon::broadcast(|_| thread_seconds()).into_iter().sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fixed amount of arithmetic.
    fn work() -> u64 {
        let mut x = 1u64;
        for i in 0..20_000_000u64 {
            x = std::hint::black_box(x.wrapping_mul(6364136223846793005).wrapping_add(i));
        }
        x
    }

    /// The pool meter is the sum of its threads' clocks: each of 4 threads times its own share
    /// of work with its own clock, and the meter over the whole broadcast reads their sum.
    /// Comparing within one run, not against a separate single-thread run, keeps the test
    /// independent of the host's speed (a shared VM's varies by tens of percent between runs).
    /// Bounds: the meter also counts the broadcast's own bookkeeping and the threads' wake-up
    /// (well under a millisecond against ~0.2 s of work), so it reads the sum to within 10%
    /// above (below it only by rounding); counting the caller's thread alone would read a
    /// quarter of it.
    #[test]
    fn pool_seconds_count_every_thread() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(4)
            .build()
            .unwrap();
        let (meter, shares) = pool.install(|| {
            let c0 = pool_seconds().unwrap();
            let shares: Vec<f64> = rayon::broadcast(|_| {
                let t0 = thread_seconds().unwrap();
                work();
                thread_seconds().unwrap() - t0
            });
            (pool_seconds().unwrap() - c0, shares)
        });
        let sum: f64 = shares.iter().sum();
        assert!(shares.iter().all(|&s| s > 0.0), "{shares:?}");
        assert!(
            (0.999 * sum..1.1 * sum).contains(&meter),
            "pool meter {meter} s, threads' own clocks {shares:?}"
        );
    }
}
