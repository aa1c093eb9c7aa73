//! The driven box of the PHANTOM comparison (docs/phantom-comparison.md), run on this engine
//! outside the pipeline, optionally replaying PHANTOM's own forcing sequence.
//!
//! ```text
//! cargo run --release -p reynolds-engine --example phantom_box -- \
//!     [--switch cd|mm|constant] [--alpha A] [--beta B] [--nx 32] [--seed S] [--update U] \
//!     [--schedule per-interval|once-per-step] [--tend T] [--every 0.1] \
//!     [--trace SEQUENCE.bin:SCHEDULE.csv] \
//!     [--energy E] [--initial-mach M]
//! cargo run --release -p reynolds-engine --example phantom_box -- --forcing-variance 40
//! ```
//! Prints `t,steps,mach_rms,kinetic_energy,alpha_mean,alpha_max,driving_work` every `--every`.
//! `--trace` takes the OU phases PHANTOM used at each of its derivative evaluations (the format
//! of `reynolds_engine::phantom_trace`, made as reference/phantom/README.md says): each of our
//! evaluations at time t then uses the phases of PHANTOM's last evaluation at or before t, so
//! both codes see the same forcing.
//! A measurement tool, not part of the product: arguments are parsed by hand and errors panic.

// A command-line program: its output is the table it prints.
#![allow(clippy::print_stdout, clippy::print_stderr)]

use reynolds_engine::driving::{modes, DrivingConfig, DrivingKind, DrivingSchedule};
use reynolds_engine::phantom_trace::{replay, ForcingTrace};
use reynolds_engine::{initial, EngineConfig, Lattice, PeriodicBox, Simulation, Switch};

fn arg(args: &[String], name: &str) -> Option<String> {
    args.iter()
        .position(|a| a == name)
        .map(|i| args[i + 1].clone())
}

fn num(args: &[String], name: &str, default: f64) -> f64 {
    arg(args, name).map_or(default, |v| v.parse().expect(name))
}

/// `--forcing-variance N`: the mean of |f|^2 over the 32^3 lattice at t = 0 for seeds 1..=N.
fn forcing_variance(seeds: u64) {
    let domain = PeriodicBox::cube(1.0);
    let p = initial::uniform_box(&domain, Lattice::Cubic, 32, 1.0, 1.2);
    println!("seed,mean_f2");
    for seed in 1..=seeds {
        let c = DrivingConfig {
            kind: DrivingKind::OrnsteinUhlenbeck,
            energy: 1.2e-4,
            seed,
            ..DrivingConfig::default()
        };
        let d = reynolds_engine::driving::Driving::new(c, [1.0; 3]);
        let mut f = vec![[0.0; 3]; p.len()];
        d.accelerations(&p.x, &p.y, &p.z, [1.0; 3], &mut f);
        let f2: f64 = f
            .iter()
            .map(|a| a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
            .sum();
        println!("{seed},{:.6}", f2 / p.len() as f64);
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if let Some(n) = arg(&args, "--forcing-variance") {
        forcing_variance(n.parse().expect("--forcing-variance N"));
        return;
    }
    let nx = num(&args, "--nx", 32.0) as usize;
    let t_end = num(&args, "--tend", 3.0);
    let every = num(&args, "--every", 0.1);
    let trace = arg(&args, "--trace");
    let mut c = EngineConfig::default();
    let v = &mut c.viscosity;
    match arg(&args, "--switch").as_deref().unwrap_or("cd") {
        "cd" => {
            (v.switch, v.alpha, v.alpha_min, v.alpha_max) = (Switch::CullenDehnen, 0.0, 0.0, 1.0);
        }
        "mm" => {
            let start = num(&args, "--alpha", 0.05);
            (v.switch, v.alpha, v.alpha_min, v.alpha_max) =
                (Switch::MorrisMonaghan, start, 0.05, 1.0);
        }
        _ => {
            let a = num(&args, "--alpha", 1.0);
            (v.switch, v.alpha, v.alpha_min, v.alpha_max) = (Switch::Constant, a, a, a);
        }
    }
    v.beta = num(&args, "--beta", 2.0);
    c.driving = DrivingConfig {
        kind: DrivingKind::OrnsteinUhlenbeck,
        energy: num(&args, "--energy", 1.2e-4),
        update: num(&args, "--update", 0.005),
        seed: num(&args, "--seed", 1.0) as u64,
        schedule: match arg(&args, "--schedule").as_deref() {
            Some("once-per-step") => DrivingSchedule::OncePerStep,
            _ => DrivingSchedule::PerInterval,
        },
        ..DrivingConfig::default()
    };
    let trace = trace.map(|path| {
        // The replayed phases are never advanced by our own schedule.
        c.driving.update = 1e6;
        // SEQUENCE.bin:SCHEDULE.csv
        let (seq, sched) = path
            .split_once(':')
            .expect("--trace SEQUENCE.bin:SCHEDULE.csv");
        let seq = std::fs::read(seq).expect("phase sequence");
        let sched = std::fs::read_to_string(sched).expect("schedule");
        ForcingTrace::from_parts(&seq, &sched, &modes(&c.driving, [1.0; 3])).expect("trace")
    });
    let domain = PeriodicBox::cube(1.0);
    let mut p = initial::uniform_box(&domain, Lattice::Cubic, nx, 1.0, c.eta);
    let initial_mach = num(&args, "--initial-mach", 0.0);
    if initial_mach > 0.0 {
        initial::random_velocity(&mut p, &domain, initial_mach, 1.0, 1, 3);
    }
    let mut sim = Simulation::new(c, domain, p).expect("start");
    println!("t,steps,mach_rms,kinetic_energy,alpha_mean,alpha_max,driving_work");
    let mut next = 0.0;
    let mut print = |sim: &Simulation| {
        if sim.time >= next - 1e-12 {
            let d = sim.diagnostics();
            println!(
                "{:.4},{},{:.6},{:.6e},{:.5},{:.4},{:.6e}",
                sim.time,
                sim.step,
                d.mach_rms,
                d.kinetic_energy,
                d.alpha_mean,
                d.alpha_max,
                d.driving_work
            );
            next += every;
        }
    };
    match trace {
        Some(trace) => replay(&mut sim, &trace, t_end, print).expect("run"),
        None => {
            print(&sim);
            while sim.time < t_end {
                sim.step().expect("step");
                print(&sim);
            }
        }
    }
}
