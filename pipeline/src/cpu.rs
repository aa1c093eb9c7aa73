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

    /// The same work on each of a pool's 4 threads costs about 4 times the CPU of one run: the
    /// meter counts every thread, not only the caller's. Bounds: descheduled time is not CPU time,
    /// so 4 threads on fewer cores still cost ~4 units; a shared physical core (hyperthreads) can
    /// make each unit up to ~2x dearer. Counting one thread only would read at most ~2 units.
    #[test]
    fn pool_seconds_count_every_thread() {
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let unit = one.install(|| {
            let c0 = pool_seconds().unwrap();
            work();
            pool_seconds().unwrap() - c0
        });
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(4)
            .build()
            .unwrap();
        let four = pool.install(|| {
            let c0 = pool_seconds().unwrap();
            rayon::broadcast(|_| work());
            pool_seconds().unwrap() - c0
        });
        assert!(unit > 0.0);
        assert!(
            (2.8 * unit..8.0 * unit).contains(&four),
            "4 threads {four} s, 1 thread {unit} s"
        );
    }
}
