//! Turbulence driving in the engine: the work it does is what the gas gains, runs are
//! thread-count independent and resume bit for bit with the OU state in the checkpoint.

mod common;

use reynolds_engine::{
    initial, DrivingKind, DrivingSchedule, EngineConfig, Lattice, PeriodicBox, Simulation, Switch,
};

fn driven(alpha: f64, beta: f64) -> EngineConfig {
    let mut c = EngineConfig::default();
    c.driving.kind = DrivingKind::OrnsteinUhlenbeck;
    c.viscosity.alpha = alpha;
    c.viscosity.beta = beta;
    c
}

fn start(config: EngineConfig, nx: usize) -> Simulation {
    let domain = PeriodicBox::cube(1.0);
    let p = initial::uniform_box(&domain, Lattice::Cubic, nx, 1.0, config.eta);
    Simulation::new(config, domain, p).unwrap()
}

#[test]
fn driving_work_is_the_energy_the_inviscid_gas_gains() {
    // No viscosity: kinetic plus internal energy change only by the driving's work (and the
    // leapfrog's bounded O(dt^2) error, ~1e-3 of the energy here).
    let mut sim = start(driven(0.0, 0.0), 12);
    let e0 = sim.diagnostics().total_energy();
    while sim.time < 0.5 {
        sim.step().unwrap();
    }
    let d = sim.diagnostics();
    assert!(d.kinetic_energy > 0.0 && d.driving_work > 0.0);
    let gained = d.total_energy() - e0;
    assert!(
        (gained / d.driving_work - 1.0).abs() < 0.02,
        "energy gained {gained} vs work {}",
        d.driving_work
    );
    // Bulk motion is removed every step.
    for k in 0..3 {
        assert!(d.momentum[k].abs() < 1e-12 * d.momentum_scale);
    }
}

#[test]
fn driven_runs_are_thread_count_independent_and_resume_bitwise() {
    // Both schedules; at nx 10 every step (dt ~ 0.03) spans several update intervals (0.005),
    // so PHANTOM's once-per-step rule and the exact process differ, and the once-per-step
    // clock's pending update is in flight at the checkpoint.
    let mut ends = Vec::new();
    for schedule in [DrivingSchedule::PerInterval, DrivingSchedule::OncePerStep] {
        let mut config = driven(1.0, 2.0);
        config.viscosity.switch = Switch::MorrisMonaghan;
        config.viscosity.alpha_min = 0.05;
        config.driving.schedule = schedule;
        let run = |threads: usize, steps: usize| -> Simulation {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mut sim = start(config, 10);
                for _ in 0..steps {
                    sim.step().unwrap();
                }
                sim
            })
        };
        let sim = run(2, 40);
        let full = sim.checkpoint();
        let updates = sim.driving().unwrap().updates();
        match schedule {
            // One update per evaluation, each applied before the next: 40 after 40 steps.
            DrivingSchedule::OncePerStep => assert_eq!(updates, 40),
            DrivingSchedule::PerInterval => {
                assert_eq!(updates, (sim.time / config.driving.update).floor() as u64);
            }
        }
        assert!(
            run(1, 40).checkpoint() == full,
            "{schedule:?}: 1 and 2 threads differ"
        );
        let bytes = run(2, 20).checkpoint();
        let mut resumed = Simulation::resume(config, &bytes).unwrap();
        for _ in 0..20 {
            resumed.step().unwrap();
        }
        assert!(
            resumed.checkpoint() == full,
            "{schedule:?}: resumed run differs"
        );
        // A checkpoint of a driven run does not resume an undriven configuration.
        assert!(Simulation::resume(EngineConfig::default(), &bytes).is_err());
        ends.push(sim.diagnostics().kinetic_energy);
    }
    assert!(ends[0] != ends[1], "the schedules drive alike");
}
