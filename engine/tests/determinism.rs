//! Determinism: the same state whatever the thread count, and a resumed run equal to an
//! uninterrupted one, bit for bit.

mod common;

use reynolds_engine::{EngineConfig, Simulation};

fn run(threads: usize, steps: usize) -> Vec<u8> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut sim = common::random_box(12, 0.5, EngineConfig::default(), 11);
        for _ in 0..steps {
            sim.step().unwrap();
        }
        sim.checkpoint()
    })
}

#[test]
fn state_after_50_steps_is_bitwise_identical_on_1_and_2_threads() {
    let one = run(1, 50);
    let two = run(2, 50);
    assert!(one == two, "1-thread and 2-thread states differ");
}

#[test]
fn resume_from_step_25_matches_the_uninterrupted_run() {
    let full = run(2, 50);
    let config = EngineConfig::default();
    let mut sim = common::random_box(12, 0.5, config, 11);
    for _ in 0..25 {
        sim.step().unwrap();
    }
    let bytes = sim.checkpoint();
    drop(sim);
    let mut resumed = Simulation::resume(config, &bytes).unwrap();
    assert_eq!(resumed.step, 25);
    for _ in 0..25 {
        resumed.step().unwrap();
    }
    assert!(
        resumed.checkpoint() == full,
        "resumed run differs from the uninterrupted one"
    );
}

#[test]
fn truncated_checkpoint_is_an_error_not_a_panic() {
    let sim = common::random_box(6, 0.1, EngineConfig::default(), 1);
    let bytes = sim.checkpoint();
    assert!(Simulation::resume(EngineConfig::default(), &bytes[..bytes.len() - 3]).is_err());
    assert!(Simulation::resume(EngineConfig::default(), b"garbage").is_err());
}
