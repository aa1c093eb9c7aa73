//! `plan`'s cost estimate of the simulations still to run: steps from a timestep model, CPU seconds
//! per step from a fixed part plus a part per particle ([`Speed`]). Both are refined from the
//! simulate entries already in the cache (their `run.json`: particles, steps and the model's
//! prediction; their manifest: CPU seconds); without any, the speed is fitted to a short benchmark
//! of two box sizes run now. CPU seconds, not wall seconds, so that timings taken with tasks side
//! by side apply to any `--jobs`. Analysis tasks are cheap next to simulations and are not counted.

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
    model_steps: f64,
}

/// CPU seconds of a step of an n-particle box: a fixed part (the sort, the serial bookkeeping,
/// thread hand-offs) plus a part per particle. One rate per particle-step would make small boxes
/// look as cheap as large ones, or large ones as dear as small ones.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Speed {
    /// CPU seconds per step whatever the size.
    pub per_step: f64,
    /// CPU seconds per particle-step.
    pub per_particle_step: f64,
}

impl Speed {
    /// CPU seconds of `steps` steps of `particles` particles.
    pub fn seconds(&self, particles: f64, steps: f64) -> f64 {
        steps * (self.per_step + particles * self.per_particle_step)
    }

    /// Least squares in relative error through samples (particles, steps, CPU seconds): minimises
    /// sum (predicted / measured - 1)^2. With one box size (or a fit that would make a part
    /// negative) all the cost goes per particle-step.
    pub fn fit(samples: &[(f64, f64, f64)]) -> Option<Speed> {
        let (mut uu, mut uv, mut vv, mut u1, mut v1) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for &(n, steps, secs) in samples.iter().filter(|s| s.2 > 0.0 && s.1 > 0.0) {
            let (u, v) = (steps / secs, steps * n / secs);
            uu += u * u;
            uv += u * v;
            vv += v * v;
            u1 += u;
            v1 += v;
        }
        if vv <= 0.0 {
            return None;
        }
        let det = uu * vv - uv * uv;
        if det > 1e-9 * uu * vv {
            let a = (u1 * vv - v1 * uv) / det;
            let b = (v1 * uu - u1 * uv) / det;
            if a >= 0.0 && b > 0.0 {
                return Some(Speed {
                    per_step: a,
                    per_particle_step: b,
                });
            }
        }
        Some(Speed {
            per_step: 0.0,
            per_particle_step: v1 / vv,
        })
    }
}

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
                let bytes = e.read("run.json").ok()?;
                let run = serde_json::from_slice::<Run>(&bytes).ok()?;
                Some((run, e.manifest().cpu_seconds?))
            });
            if let Some((r, cpu)) = sample.filter(|(r, cpu)| *cpu > 0.0 && r.model_steps > 0.0) {
                measured.push((r.particles, r.steps, cpu));
                steps += r.steps;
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
            samples.push((n, steps as f64, crate::cpu::pool_seconds()? - c0));
        }
        Speed::fit(&samples)
    })
    .unwrap_or(fallback)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The fit recovers a per-step and a per-particle cost from exact samples at two sizes, and
    /// puts everything per particle-step when there is only one size.
    #[test]
    fn speed_fit_recovers_both_parts() {
        let truth = Speed {
            per_step: 2e-3,
            per_particle_step: 3e-6,
        };
        let samples: Vec<_> = [(512.0, 40.0), (4096.0, 80.0), (32768.0, 160.0)]
            .iter()
            .map(|&(n, s)| (n, s, truth.seconds(n, s)))
            .collect();
        let fit = Speed::fit(&samples).unwrap();
        assert!(
            (fit.per_step / truth.per_step - 1.0).abs() < 1e-9,
            "{fit:?}"
        );
        assert!((fit.per_particle_step / truth.per_particle_step - 1.0).abs() < 1e-9);

        let one = Speed::fit(&[(4096.0, 10.0, 0.2), (4096.0, 20.0, 0.4)]).unwrap();
        assert_eq!(one.per_step, 0.0);
        assert!((one.seconds(4096.0, 10.0) - 0.2).abs() < 1e-12, "{one:?}");
        assert!(Speed::fit(&[]).is_none());
    }
}
