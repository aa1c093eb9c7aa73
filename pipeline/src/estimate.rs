//! `plan`'s cost estimate of the simulations still to run: steps from a timestep model, CPU seconds
//! per step from a fixed part plus a part per particle ([`Speed`]). Both are refined from the
//! simulate entries already in the cache (their `run.json`: particles, steps and the model's
//! prediction; their manifest: CPU seconds); without any, the speed is fitted to a short benchmark
//! of two box sizes run now. CPU seconds, not wall seconds, so that timings taken with tasks side
//! by side apply to any `--jobs`. Analysis tasks are cheap next to simulations and are not counted.

use reynolds_cache::Store;
use reynolds_engine::{initial, EngineConfig, PeriodicBox, Simulation};

use crate::cost::{model_steps, Speed};
use crate::entries::run_record::RunRecord;
use crate::graph::{Graph, Spec};
use crate::plan::Needs;

/// The estimate.
#[derive(Debug, Clone, Copy)]
pub struct Cost {
    /// CPU seconds of simulation still to run.
    pub cpu_seconds: f64,
    /// Particle-steps still to run.
    pub particle_steps: f64,
    /// The speed assumed.
    pub speed: Speed,
    /// Measured steps over modelled steps of cached segments (1 without any).
    pub calibration: f64,
    /// Cached simulate entries the speed and calibration come from (0: a benchmark now).
    pub samples: usize,
}

/// Estimate what `needs` still has to simulate.
pub fn estimate(graph: &Graph, store: Option<&Store>, needs: Option<&Needs>) -> Cost {
    let (mut steps, mut model) = (0.0, 0.0);
    let mut measured = Vec::new();
    // Segments still to run: (particles, modelled steps).
    let mut todo = Vec::new();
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
            todo.push(((cost.nx as f64).powi(3), model_steps(engine, cost, *t_end)));
        } else if let (true, Some(store)) = (cached, store) {
            let sample = store.get(&graph.dag[i].key).ok().flatten().and_then(|e| {
                let run = RunRecord::read(&e).ok()?;
                Some((run, e.manifest().cpu_seconds?))
            });
            if let Some((r, cpu)) = sample.filter(|(r, cpu)| *cpu > 0.0 && r.model_steps > 0.0) {
                let (particles, run_steps) = (r.particles as f64, r.steps as f64);
                measured.push((particles, run_steps, cpu));
                steps += run_steps;
                model += r.model_steps;
            }
        }
    }
    let fitted = Speed::fit(&measured);
    let (speed, calibration, samples) = match fitted {
        Some(s) if model > 0.0 => (s, steps / model, measured.len()),
        _ => (bench_speed(), 1.0, 0),
    };
    // Folds from +0: an empty f64 sum is -0, which would print as "-0.0 s".
    let particle_steps = todo.iter().fold(0.0, |acc, (n, s)| acc + n * s) * calibration;
    let cpu_seconds = todo
        .iter()
        .fold(0.0, |acc, &(n, s)| acc + speed.seconds(n, s * calibration));
    Cost {
        cpu_seconds,
        particle_steps,
        speed,
        calibration,
        samples,
    }
}

/// CPU seconds of a few steps of an 8^3 and a 16^3 box (about 0.1 s on 2 cores), fitted. Run on
/// a pool of its own, so that every thread the steps use, the caller's included, is counted.
fn bench_speed() -> Speed {
    let fallback = Speed {
        per_step: 1e-3,
        per_particle_step: 5e-6,
    };
    let Ok(pool) = rayon::ThreadPoolBuilder::new()
        .num_threads(rayon::current_num_threads())
        .build()
    else {
        return fallback;
    };
    pool.install(|| {
        let mut samples = Vec::new();
        for nx in [8, 16] {
            let config = EngineConfig::default();
            let domain = PeriodicBox::cube(1.0);
            let mut p = initial::uniform_box(&domain, initial::Lattice::Cubic, nx, 1.0, config.eta);
            initial::random_velocity(&mut p, &domain, 0.3, 1.0, 1, 3);
            let n = p.len() as f64;
            let mut sim = Simulation::new(config, domain, p).ok()?;
            sim.step().ok()?;
            let c0 = crate::cpu::pool_seconds()?;
            let steps = 5;
            for _ in 0..steps {
                sim.step().ok()?;
            }
            samples.push((n, f64::from(steps), crate::cpu::pool_seconds()? - c0));
        }
        Speed::fit(&samples)
    })
    .unwrap_or(fallback)
}
