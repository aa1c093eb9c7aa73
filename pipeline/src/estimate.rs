//! `plan`'s cost estimate of the simulations still to run: particle-steps from a timestep model,
//! at the engine's speed on this machine. Both are refined from the timings of simulate entries
//! already in the cache (their `run.json`: particles, steps, seconds and the model's prediction);
//! without any, the speed comes from a short benchmark run now. Analysis tasks are cheap next to
//! simulations and are not counted.

use std::time::Instant;

use reynolds_cache::Store;
use reynolds_engine::{initial, EngineConfig, Eos, PeriodicBox, Simulation};
use serde::Deserialize;

use crate::executor::Needs;
use crate::graph::{Graph, SegmentCost, Spec};

/// Steps the model expects for a segment: the Courant limit dt = C h / v_sig with h = eta / nx and
/// a signal speed of cs (1 + 2 M) (sound plus beta times the approach speed).
pub fn model_steps(engine: &EngineConfig, c: &SegmentCost, t_end: f64) -> f64 {
    let cs = match engine.eos {
        Eos::Isothermal { cs } => cs,
        Eos::Adiabatic { .. } => 1.0,
    };
    let h = engine.eta / c.nx as f64;
    let dt = engine.timestep.courant * h / (cs * (1.0 + 2.0 * c.mach));
    ((t_end - c.t_start) / dt).max(1.0)
}

#[derive(Deserialize)]
struct Run {
    particles: f64,
    steps: f64,
    seconds: f64,
    model_steps: f64,
}

/// The estimate.
#[derive(Debug, Clone, Copy)]
pub struct Cost {
    /// Seconds of simulation still to run (one task at a time).
    pub seconds: f64,
    /// Particle-steps still to run.
    pub particle_steps: f64,
    /// The speed assumed.
    pub rate: f64,
    /// Measured steps over modelled steps of cached segments (1 without any).
    pub calibration: f64,
    /// Cached simulate entries the speed and calibration come from (0: a benchmark now).
    pub samples: usize,
}

/// Estimate what `needs` still has to simulate.
pub fn estimate(graph: &Graph, store: Option<&Store>, needs: Option<&Needs>) -> Cost {
    let (mut ps, mut secs, mut steps, mut model, mut samples) = (0.0, 0.0, 0.0, 0.0, 0);
    let mut todo = 0.0;
    for i in graph.dag.node_indices() {
        let Spec::Simulate {
            engine,
            t_end,
            cost,
            ..
        } = &graph.dag[i].spec
        else {
            continue;
        };
        let cached = needs.is_some_and(|n| n.cached[i.index()]);
        let runs = needs.is_none_or(|n| n.to_run[i.index()]);
        if runs {
            let n = (cost.nx as f64).powi(3);
            todo += n * model_steps(engine, cost, *t_end);
        } else if let (true, Some(store)) = (cached, store) {
            let run = store.get(&graph.dag[i].key).ok().flatten().and_then(|e| {
                let bytes = e.read("run.json").ok()?;
                serde_json::from_slice::<Run>(&bytes).ok()
            });
            if let Some(r) = run.filter(|r| r.seconds > 0.0 && r.model_steps > 0.0) {
                ps += r.particles * r.steps;
                secs += r.seconds;
                steps += r.steps;
                model += r.model_steps;
                samples += 1;
            }
        }
    }
    let (rate, calibration) = if samples > 0 && secs > 0.0 {
        (ps / secs, steps / model)
    } else {
        (bench_rate(), 1.0)
    };
    let particle_steps = todo * calibration;
    Cost {
        seconds: particle_steps / rate.max(1.0),
        particle_steps,
        rate,
        calibration,
        samples,
    }
}

/// Particle-steps per second of a 12^3 box over a few steps (about 0.05 s on 2 cores).
fn bench_rate() -> f64 {
    let config = EngineConfig::default();
    let domain = PeriodicBox::cube(1.0);
    let mut p = initial::uniform_box(&domain, initial::Lattice::Cubic, 12, 1.0, config.eta);
    initial::random_velocity(&mut p, &domain, 0.3, 1.0, 1, 3);
    let n = p.len() as f64;
    let Ok(mut sim) = Simulation::new(config, domain, p) else {
        return 4e5;
    };
    let _ = sim.step();
    let t0 = Instant::now();
    let steps = 5;
    for _ in 0..steps {
        if sim.step().is_err() {
            return 4e5;
        }
    }
    n * steps as f64 / t0.elapsed().as_secs_f64().max(1e-9)
}
