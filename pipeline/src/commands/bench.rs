//! `reynolds bench`: the engine's speed on the benchmark box (docs/design.md CLI): a periodic
//! cube, cubic lattice, random subsonic velocity field, constant alpha. Prints the median
//! particle-steps per second over the measured steps and the time split per phase.

use std::time::Instant;

use clap::Args;
use reynolds_engine::{initial, EngineConfig, PeriodicBox, Simulation, StepTimings};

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
    /// rms Mach number of the random velocity field.
    #[arg(long, default_value_t = 0.3)]
    pub mach: f64,
    /// Viscosity switch, to measure its cost: constant, morris-monaghan or cullen-dehnen.
    #[arg(long, default_value = "constant")]
    pub switch: reynolds_engine::Switch,
    /// Floor of the switch (with `--switch`).
    #[arg(long, default_value_t = 0.05)]
    pub alpha_min: f64,
    /// Turn on the Ornstein-Uhlenbeck driving (the paper's parameters).
    #[arg(long)]
    pub driving: bool,
    /// Explicit Navier-Stokes shear viscosity nu (0 = off).
    #[arg(long, default_value_t = 0.0)]
    pub nu: f64,
}

/// Measure and print.
pub fn run(args: &BenchArgs) -> Result<(), CliError> {
    initial::check_resolution(args.nx).map_err(|e| CliError::Input(format!("--nx: {e}")))?;
    if args.steps == 0 {
        return Err(CliError::Input("--steps must be at least 1".into()));
    }
    let threads = args.threads.unwrap_or_else(rayon::current_num_threads);
    if threads == 0 {
        return Err(CliError::Input("--threads must be at least 1".into()));
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| CliError::Input(format!("cannot start {threads} threads: {e}")))?;
    pool.install(|| measure(args, threads))
}

fn measure(args: &BenchArgs, threads: usize) -> Result<(), CliError> {
    let mut config = EngineConfig {
        kernel: args.kernel,
        eta: args.kernel.default_eta(),
        ..EngineConfig::default()
    };
    config.viscosity.alpha = args.alpha;
    config.viscosity.switch = args.switch;
    config.viscosity.alpha_min = args.alpha_min.min(args.alpha);
    config.viscosity.nu = args.nu;
    if args.driving {
        config.driving.kind = reynolds_engine::DrivingKind::OrnsteinUhlenbeck;
    }
    config
        .validate()
        .map_err(|e| CliError::Input(format!("bench: {e}")))?;
    let domain = PeriodicBox::cube(1.0);
    let mut p = initial::uniform_box(&domain, initial::Lattice::Cubic, args.nx, 1.0, config.eta);
    initial::random_velocity(&mut p, &domain, args.mach, 1.0, 1, 3);
    p.alpha.fill(args.alpha);
    let n = p.len();
    println!(
        "reynolds bench: nx = {} ({n} particles), {} kernel (eta {}, {:.1} neighbours), rms Mach {}, alpha {}",
        args.nx,
        args.kernel.name(),
        config.eta,
        args.kernel.neighbours(config.eta),
        args.mach,
        args.alpha
    );
    println!(
        "physics: switch {}{}, driving {}, explicit nu {}",
        args.switch.name(),
        if args.switch == reynolds_engine::Switch::Constant {
            String::new()
        } else {
            format!(" (alpha_min {})", config.viscosity.alpha_min)
        },
        if args.driving { "on" } else { "off" },
        args.nu
    );
    let setup = Instant::now();
    let mut sim = Simulation::new(config, domain, p)?;
    println!(
        "set-up (lattice, first density and force): {:.3} s",
        setup.elapsed().as_secs_f64()
    );
    for _ in 0..args.warmup {
        sim.step()?;
    }
    sim.timings = StepTimings::default();
    let mut rates = Vec::with_capacity(args.steps);
    let mut max_iters = 0;
    let mut mean_iters = 0.0;
    for _ in 0..args.steps {
        let t0 = Instant::now();
        let report = sim.step()?;
        rates.push(n as f64 / t0.elapsed().as_secs_f64());
        max_iters = max_iters.max(report.max_h_iterations);
        mean_iters += report.mean_h_iterations / args.steps as f64;
    }
    rates.sort_by(f64::total_cmp);
    let median = if rates.len() % 2 == 1 {
        rates[rates.len() / 2]
    } else {
        0.5 * (rates[rates.len() / 2 - 1] + rates[rates.len() / 2])
    };
    let t = sim.timings;
    let total = t.total().as_secs_f64();
    let pct = |d: std::time::Duration| 100.0 * d.as_secs_f64() / total;
    println!("threads: {threads}");
    println!(
        "steps: {} measured after {} warm-up; mean {:.1} listed neighbours; h iterations: mean {mean_iters:.2}, max {max_iters}",
        args.steps,
        args.warmup,
        sim.pair_count() as f64 / n as f64
    );
    println!("{median:.0} particle-steps/s");
    println!(
        "time split: neighbours {:.1}%, density {:.1}%, force {:.1}%, other {:.1}% (median step {:.4} s)",
        pct(t.neighbours),
        pct(t.density),
        pct(t.force),
        pct(t.other),
        n as f64 / median
    );
    Ok(())
}
