//! `reynolds bench`: the engine's speed (docs/design.md CLI). By default the benchmark box: a
//! periodic cube, cubic lattice, random subsonic velocity field, constant alpha. With `--driven`,
//! a driven turbulent box instead: at rest, Ornstein-Uhlenbeck driving at the energy of the target
//! Mach number, run for `--spin-up` time units before measuring (h iterations and neighbour
//! counts differ in turbulence from a lattice). Prints the median particle-steps per second with
//! min, max and quartiles over the measured steps, the time split per phase with each phase's
//! median per step, and the peak resident memory; `--json` prints the same as one JSON object.

use std::time::{Duration, Instant};

use clap::Args;
use reynolds_engine::mach_calibration::energy_guess;
use reynolds_engine::{
    initial, DrivingKind, EngineConfig, MemoryUse, NeighbourLists, PeriodicBox, Simulation,
    StepTimings, Switch,
};
use serde::Serialize;

use super::CliError;

/// Arguments of `reynolds bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Particles per side (nx^3 particles on a cubic lattice).
    #[arg(long, default_value_t = 32)]
    pub nx: usize,
    /// Measured steps (after the warm-up).
    #[arg(long, default_value_t = 10)]
    pub steps: usize,
    /// Rayon threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Unmeasured steps first, so lists and caches are warm.
    #[arg(long, default_value_t = 2)]
    pub warmup: usize,
    /// Smoothing kernel.
    #[arg(long, default_value = "cubic")]
    pub kernel: reynolds_engine::KernelKind,
    /// Constant artificial-viscosity alpha.
    #[arg(long, default_value_t = 1.0)]
    pub alpha: f64,
    /// rms Mach number of the random velocity field (with `--driven`: the driving's target).
    #[arg(long, default_value_t = 0.3)]
    pub mach: f64,
    /// Viscosity switch, to measure its cost: constant, morris-monaghan or cullen-dehnen.
    #[arg(long, default_value = "constant")]
    pub switch: Switch,
    /// Floor of the switch (with `--switch`).
    #[arg(long, default_value_t = 0.05)]
    pub alpha_min: f64,
    /// Turn on the Ornstein-Uhlenbeck driving (the paper's parameters).
    #[arg(long)]
    pub driving: bool,
    /// Bench a driven turbulent box: from rest, driven at the energy of `--mach`, measured after
    /// `--spin-up`.
    #[arg(long)]
    pub driven: bool,
    /// Simulated time the driven box runs before the measured steps (with `--driven`).
    #[arg(long, default_value_t = 0.25, requires = "driven")]
    pub spin_up: f64,
    /// Explicit Navier-Stokes shear viscosity nu (0 = off).
    #[arg(long, default_value_t = 0.0)]
    pub nu: f64,
    /// Neighbour lists kept from the density solve to the force, or rebuilt in the force (less
    /// memory, more time; the same results).
    #[arg(long, default_value = "kept")]
    pub lists: NeighbourLists,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Order statistics of per-step samples.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Spread {
    /// Median.
    pub median: f64,
    /// Smallest.
    pub min: f64,
    /// Largest.
    pub max: f64,
    /// First quartile.
    pub q1: f64,
    /// Third quartile.
    pub q3: f64,
}

impl Spread {
    /// Of `samples` (at least one), by linear interpolation between order statistics.
    pub fn of(samples: &[f64]) -> Spread {
        let mut s = samples.to_vec();
        s.sort_by(f64::total_cmp);
        let at = |q: f64| {
            let x = q * (s.len() - 1) as f64;
            let (lo, hi) = (x.floor() as usize, x.ceil() as usize);
            s[lo] + (s[hi] - s[lo]) * (x - lo as f64)
        };
        Spread {
            median: at(0.5),
            min: s[0],
            max: s[s.len() - 1],
            q1: at(0.25),
            q3: at(0.75),
        }
    }
}

/// One phase of a step: its median seconds per step and its share of the measured time.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Phase {
    /// Median seconds per step.
    pub median_seconds: f64,
    /// Fraction of all measured time.
    pub share: f64,
}

/// What `bench` measured (the `--json` object).
#[derive(Debug, Serialize)]
pub struct Measurement {
    /// Particles per side.
    pub nx: usize,
    /// Particles.
    pub particles: usize,
    /// Rayon threads.
    pub threads: usize,
    /// The neighbour lists: kept from the density solve to the force, or rebuilt.
    pub lists: String,
    /// Smoothing kernel.
    pub kernel: String,
    /// Viscosity switch.
    pub switch: String,
    /// Whether the driving ran.
    pub driving: bool,
    /// Whether the box was the driven turbulent one.
    pub driven: bool,
    /// Explicit shear viscosity.
    pub nu: f64,
    /// Warm-up steps (after the spin-up, if any).
    pub warmup: usize,
    /// Measured steps.
    pub steps: usize,
    /// Simulated time at the first measured step.
    pub t_start: f64,
    /// rms Mach number at the first measured step.
    pub mach_rms: f64,
    /// Particle-steps per second over the measured steps.
    pub rate: Spread,
    /// Wall seconds per step.
    pub step_seconds: Spread,
    /// The sort into cells and the search's set-up (its lists are built in the density phase).
    pub neighbours: Phase,
    /// Neighbour lists (a chunk at a time), smoothing-length iterations and density sums.
    pub density: Phase,
    /// Force evaluation.
    pub force: Phase,
    /// Kicks, drift, timestep and checks.
    pub other: Phase,
    /// Listed neighbours per particle.
    pub neighbours_per_particle: f64,
    /// Mean h iterations per particle per step.
    pub h_iterations_mean: f64,
    /// Most h iterations of any particle.
    pub h_iterations_max: u32,
    /// Seconds of the set-up (lattice, first density and force).
    pub setup_seconds: f64,
    /// Peak resident memory of the process, in bytes (Linux; null elsewhere).
    pub peak_rss_bytes: Option<u64>,
    /// Heap bytes the engine held after the last measured step, by part.
    pub memory: MemoryUse,
}

/// Measure and print.
pub fn run(args: &BenchArgs) -> Result<(), CliError> {
    initial::check_resolution(args.nx).map_err(|e| CliError::Input(format!("--nx: {e}")))?;
    if args.steps == 0 {
        return Err(CliError::Input("--steps must be at least 1".into()));
    }
    if args.driven && !(args.spin_up.is_finite() && args.spin_up >= 0.0) {
        return Err(CliError::Input(format!(
            "--spin-up {}: must be 0 or positive",
            args.spin_up
        )));
    }
    let threads = args.threads.unwrap_or_else(rayon::current_num_threads);
    if threads == 0 {
        return Err(CliError::Input("--threads must be at least 1".into()));
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| CliError::Input(format!("cannot start {threads} threads: {e}")))?;
    let m = pool.install(|| measure(args, threads))?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&m).unwrap_or_default());
    } else {
        print_text(&m, args);
    }
    Ok(())
}

/// The engine configuration the flags ask for, validated.
fn config(args: &BenchArgs) -> Result<EngineConfig, CliError> {
    let mut config = EngineConfig {
        kernel: args.kernel,
        eta: args.kernel.default_eta(),
        ..EngineConfig::default()
    };
    config.viscosity.alpha = args.alpha;
    config.viscosity.switch = args.switch;
    config.viscosity.alpha_min = args.alpha_min.min(args.alpha);
    config.viscosity.nu = args.nu;
    if args.driving || args.driven {
        config.driving.kind = DrivingKind::OrnsteinUhlenbeck;
    }
    if args.driven {
        if !(args.mach.is_finite() && args.mach > 0.0) {
            return Err(CliError::Input(format!(
                "--mach {}: the driven box needs a positive target",
                args.mach
            )));
        }
        config.driving.energy = energy_guess(args.mach);
    }
    config
        .validate()
        .map_err(|e| CliError::Input(format!("bench: {e}")))?;
    Ok(config)
}

/// The box, started, spun up (driven) and warmed up: the state the measured steps start from.
fn start(args: &BenchArgs) -> Result<(Simulation, f64), CliError> {
    let config = config(args)?;
    let domain = PeriodicBox::cube(1.0);
    let mut p = initial::uniform_box(&domain, initial::Lattice::Cubic, args.nx, 1.0, config.eta);
    if !args.driven {
        initial::random_velocity(&mut p, &domain, args.mach, 1.0, 1, 3);
    }
    p.alpha.fill(args.alpha);
    let setup = Instant::now();
    let mut sim = Simulation::new_with(config, domain, p, args.lists)?;
    let setup_seconds = setup.elapsed().as_secs_f64();
    while args.driven && sim.time < args.spin_up {
        sim.step()?;
    }
    for _ in 0..args.warmup {
        sim.step()?;
    }
    Ok((sim, setup_seconds))
}

fn measure(args: &BenchArgs, threads: usize) -> Result<Measurement, CliError> {
    let (mut sim, setup_seconds) = start(args)?;
    let (t_start, mach_rms) = (sim.time, sim.diagnostics().mach_rms);
    let n = sim.particles.len();
    sim.timings = StepTimings::default();
    let (mut seconds, mut phases) = (Vec::new(), [const { Vec::new() }; 4]);
    let (mut max_iters, mut mean_iters) = (0, 0.0);
    for _ in 0..args.steps {
        let before = sim.timings;
        let t0 = Instant::now();
        let report = sim.step()?;
        seconds.push(t0.elapsed().as_secs_f64());
        let after = sim.timings;
        let laps = [
            after.neighbours - before.neighbours,
            after.density - before.density,
            after.force - before.force,
            after.other - before.other,
        ];
        for (samples, lap) in phases.iter_mut().zip(laps) {
            samples.push(lap.as_secs_f64());
        }
        max_iters = max_iters.max(report.max_h_iterations);
        mean_iters += report.mean_h_iterations / args.steps as f64;
    }
    let rates: Vec<f64> = seconds.iter().map(|s| n as f64 / s.max(1e-12)).collect();
    let total = sim.timings.total().as_secs_f64().max(1e-12);
    let phase = |i: usize, d: Duration| Phase {
        median_seconds: Spread::of(&phases[i]).median,
        share: d.as_secs_f64() / total,
    };
    let t = sim.timings;
    Ok(Measurement {
        nx: args.nx,
        particles: n,
        threads,
        lists: args.lists.to_string(),
        kernel: args.kernel.to_string(),
        switch: args.switch.to_string(),
        driving: args.driving || args.driven,
        driven: args.driven,
        nu: args.nu,
        warmup: args.warmup,
        steps: args.steps,
        t_start,
        mach_rms,
        rate: Spread::of(&rates),
        step_seconds: Spread::of(&seconds),
        neighbours: phase(0, t.neighbours),
        density: phase(1, t.density),
        force: phase(2, t.force),
        other: phase(3, t.other),
        neighbours_per_particle: sim.pair_count() as f64 / n as f64,
        h_iterations_mean: mean_iters,
        h_iterations_max: max_iters,
        setup_seconds,
        peak_rss_bytes: peak_rss_bytes(),
        memory: sim.memory(),
    })
}

fn print_text(m: &Measurement, args: &BenchArgs) {
    let what = if m.driven {
        format!(
            "driven box from rest (target Mach {}, rms Mach {:.3} at t = {:.3})",
            args.mach, m.mach_rms, m.t_start
        )
    } else {
        format!("rms Mach {}", args.mach)
    };
    println!(
        "reynolds bench: nx = {} ({} particles), {} kernel (eta {}, {:.1} neighbours), {what}, alpha {}",
        m.nx,
        m.particles,
        m.kernel,
        args.kernel.default_eta(),
        args.kernel.neighbours(args.kernel.default_eta()),
        args.alpha
    );
    println!(
        "physics: switch {}{}, driving {}, explicit nu {}",
        m.switch,
        if args.switch == Switch::Constant {
            String::new()
        } else {
            format!(" (alpha_min {})", args.alpha_min.min(args.alpha))
        },
        if m.driving { "on" } else { "off" },
        m.nu
    );
    println!(
        "set-up (lattice, first density and force): {:.3} s",
        m.setup_seconds
    );
    println!("threads: {}; neighbour lists {}", m.threads, m.lists);
    println!(
        "steps: {} measured after {} warm-up; mean {:.1} listed neighbours; h iterations: mean {:.2}, max {}",
        m.steps, m.warmup, m.neighbours_per_particle, m.h_iterations_mean, m.h_iterations_max
    );
    let r = m.rate;
    println!("{:.0} particle-steps/s", r.median);
    println!(
        "spread: min {:.0}, quartiles {:.0} - {:.0}, max {:.0} particle-steps/s",
        r.min, r.q1, r.q3, r.max
    );
    let ms = |p: Phase| p.median_seconds * 1e3;
    println!(
        "time split: neighbours {:.1}%, density {:.1}%, force {:.1}%, other {:.1}% (median step {:.4} s)",
        100.0 * m.neighbours.share,
        100.0 * m.density.share,
        100.0 * m.force.share,
        100.0 * m.other.share,
        m.step_seconds.median
    );
    println!(
        "median per step: neighbours {:.2} ms, density {:.2} ms, force {:.2} ms, other {:.2} ms",
        ms(m.neighbours),
        ms(m.density),
        ms(m.force),
        ms(m.other)
    );
    if let Some(b) = m.peak_rss_bytes {
        println!(
            "peak memory: {:.1} MB resident ({:.0} bytes per particle)",
            b as f64 / 1e6,
            b as f64 / m.particles as f64
        );
    }
    let per = |b: usize| b as f64 / m.particles as f64;
    let parts: Vec<String> = (m.memory.parts().iter())
        .map(|(name, b)| format!("{name} {:.0}", per(*b)))
        .collect();
    println!(
        "engine memory, bytes per particle: {} (total {:.0})",
        parts.join(", "),
        per(m.memory.total())
    );
}

/// The process's peak resident set (`VmHWM` in /proc/self/status), where Linux gives it.
fn peak_rss_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

#[cfg(test)]
mod tests {
    use super::Spread;

    #[test]
    fn spread_interpolates_order_statistics() {
        let s = Spread::of(&[5.0, 1.0, 3.0, 2.0, 4.0]);
        assert_eq!(
            (s.min, s.q1, s.median, s.q3, s.max),
            (1.0, 2.0, 3.0, 4.0, 5.0)
        );
        // An even count: the median halfway between the middle two, as before this type.
        let s = Spread::of(&[4.0, 1.0, 2.0, 3.0]);
        assert_eq!(s.median, 2.5);
        assert_eq!((s.q1, s.q3), (1.75, 3.25));
        let one = Spread::of(&[7.0]);
        assert_eq!((one.min, one.median, one.max), (7.0, 7.0, 7.0));
    }
}
