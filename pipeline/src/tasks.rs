//! Executing one node of the graph into a cache writer. Inputs are read back from the cache by
//! key (every read is hash-checked), outputs written into the writer's staging folder; the
//! caller commits. File formats are private to this module (their version is `TASKS_VERSION`).
//!
//! Entries: initial-conditions `particles.bin`; simulate `checkpoint.bin`, `diagnostics.jsonl`
//! (one line per step), `run.json`; snapshot `snapshot.bin`, `diagnostics.json`; spectrum
//! `spectrum.json`; time-average `average.json`; reynolds `reynolds.json`.

use std::time::Instant;

use petgraph::graph::NodeIndex;
use reynolds_cache::{Entry, Lookup, Store, TryLookup, Writer};
use reynolds_engine::analysis::{
    self, fit_power_law, interpolate, rho13_spectrum, velocity_spectrum, Fft3, GridSpec, Spectrum,
    SphParticles, TimeAverage,
};
use reynolds_engine::{
    initial, Diagnostics, EngineConfig, Eos, Particles, PeriodicBox, Simulation,
};
use serde::{Deserialize, Serialize};

use crate::graph::{Graph, InitialParams, Source, Spec};
use crate::progress::TaskProgress;
use crate::study::Field;

/// Why a task failed.
#[derive(Debug, thiserror::Error)]
pub enum TaskError {
    /// The engine stopped the run.
    #[error(transparent)]
    Engine(#[from] reynolds_engine::EngineError),
    /// An analysis could not be done.
    #[error(transparent)]
    Analysis(#[from] analysis::AnalysisError),
    /// The cache failed.
    #[error(transparent)]
    Cache(#[from] reynolds_cache::Error),
    /// The task panicked (a bug): reported as its failure.
    #[error("internal error (a bug; please report it): {0}")]
    Panic(String),
    /// The task's description could not be formed (a bug: the graph was built from it).
    #[error(transparent)]
    Key(#[from] reynolds_cache::KeyError),
    /// Ctrl-C stopped the task before it finished (nothing of it is cached).
    #[error("interrupted")]
    Interrupted,
    /// An input entry is missing or unreadable.
    #[error("input {what}: {why}")]
    Input {
        /// Which input.
        what: String,
        /// What is wrong with it.
        why: String,
    },
}

/// Per-step diagnostics as logged (docs/design.md MCAP: the `/diagnostics` fields).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct StepLog {
    /// Simulated time after the step.
    pub t: f64,
    /// Timestep taken.
    pub dt: f64,
    /// Completed steps.
    pub step: u64,
    /// Kinetic energy.
    pub kinetic_energy: f64,
    /// Internal energy (isothermal: sum m cs^2 ln rho).
    pub internal_energy: f64,
    /// Mass-weighted rms Mach number.
    pub mach_rms: f64,
    /// Mean alpha.
    pub alpha_mean: f64,
    /// Largest alpha.
    pub alpha_max: f64,
    /// Total momentum.
    pub momentum: [f64; 3],
    /// Mean smoothing length.
    pub h_mean: f64,
    /// Work done by the driving since t = 0.
    pub driving_work: f64,
}

impl StepLog {
    fn new(d: &Diagnostics, dt: f64, step: u64) -> Self {
        StepLog {
            t: d.time,
            dt,
            step,
            kinetic_energy: d.kinetic_energy,
            internal_energy: d.internal_energy,
            mach_rms: d.mach_rms,
            alpha_mean: d.alpha_mean,
            alpha_max: d.alpha_max,
            momentum: d.momentum,
            h_mean: d.h_mean,
            driving_work: d.driving_work,
        }
    }
}

/// What reynolds.json holds: the summary values of a point.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ReynoldsOut {
    /// Mean rms Mach number over the analysed snapshots.
    pub mach_rms: f64,
    /// Mean alpha over them.
    pub alpha_mean: f64,
    /// Mean h over them.
    pub h_mean: f64,
    /// Price 2012 Eq. 3 from those means.
    pub re_estimate: Option<f64>,
    /// V L / nu_eff, nu_eff = epsilon / <|curl v|^2>: epsilon from the energy budget over the
    /// snapshots, the enstrophy from the mean velocity spectrum.
    pub re_measured: Option<f64>,
    /// Slope of the mean velocity spectrum over the fit range.
    pub slope: Option<f64>,
    /// Its standard error.
    pub slope_error: Option<f64>,
}

/// What spectrum.json holds.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SpectrumOut {
    /// Shell wavenumbers.
    pub k: Vec<f64>,
    /// E(k).
    pub e: Vec<f64>,
    /// Modes per shell.
    pub modes: Vec<u64>,
}

/// What average.json holds.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct AverageOut {
    /// Shell wavenumbers.
    pub k: Vec<f64>,
    /// Mean E(k).
    pub mean: Vec<f64>,
    /// 1-sigma across snapshots.
    pub sigma: Vec<f64>,
    /// Modes per shell.
    pub modes: Vec<u64>,
    /// Snapshots averaged.
    pub count: usize,
}

const IC_MAGIC: &[u8; 8] = b"RYNDIC1\0";
const SNAP_MAGIC: &[u8; 8] = b"RYNDSN1\0";

fn encode(magic: &[u8; 8], arrays: &[&[f64]]) -> Vec<u8> {
    let n = arrays.first().map_or(0, |a| a.len());
    let mut out = Vec::with_capacity(16 + 8 * n * arrays.len());
    out.extend_from_slice(magic);
    out.extend_from_slice(&(n as u64).to_le_bytes());
    for a in arrays {
        for v in *a {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    out
}

fn decode(
    magic: &[u8; 8],
    bytes: &[u8],
    count: usize,
    what: &str,
) -> Result<Vec<Vec<f64>>, TaskError> {
    let bad = |why: String| TaskError::Input {
        what: what.to_owned(),
        why,
    };
    if bytes.len() < 16 || &bytes[..8] != magic {
        return Err(bad("not a file of this format".into()));
    }
    let mut n8 = [0u8; 8];
    n8.copy_from_slice(&bytes[8..16]);
    let n = u64::from_le_bytes(n8) as usize;
    if bytes.len() != 16 + 8 * n * count {
        return Err(bad(format!("{} bytes for {n} particles", bytes.len())));
    }
    let mut it = bytes[16..].chunks_exact(8).map(|c| {
        let mut b = [0u8; 8];
        b.copy_from_slice(c);
        f64::from_le_bytes(b)
    });
    Ok((0..count).map(|_| it.by_ref().take(n).collect()).collect())
}

fn json<T: Serialize>(v: &T) -> Vec<u8> {
    // Serialising plain structs of numbers cannot fail; NaN would become null, never a panic.
    serde_json::to_vec(v).unwrap_or_default()
}

fn read_json<T: for<'a> Deserialize<'a>>(e: &Entry, name: &str) -> Result<T, TaskError> {
    let bytes = e.read(name)?;
    serde_json::from_slice(&bytes).map_err(|err| TaskError::Input {
        what: format!("{name} of {}", e.key()),
        why: err.to_string(),
    })
}

/// Runs tasks against one store.
pub struct Runner<'a> {
    /// The cache.
    pub store: &'a Store,
    /// The graph the nodes belong to.
    pub graph: &'a Graph,
}

impl Runner<'_> {
    fn entry(&self, n: NodeIndex) -> Result<Entry, TaskError> {
        let node = &self.graph.dag[n];
        self.store.get(&node.key)?.ok_or_else(|| TaskError::Input {
            what: node.label.clone(),
            why: format!("not in the cache (key {})", node.key),
        })
    }

    /// Compute node `n` into `w` (not committed).
    pub fn execute(
        &self,
        n: NodeIndex,
        w: &mut Writer,
        tp: &TaskProgress,
    ) -> Result<(), TaskError> {
        match &self.graph.dag[n].spec {
            Spec::Initial(p) => w.write("particles.bin", &initial_conditions(p))?,
            Spec::Simulate { .. } => self.simulate(n, w, tp)?,
            Spec::Snapshot { engine, from, t } => {
                let mut sim = self.start(engine, *from)?;
                let t0 = Instant::now();
                let mut steps = 0u64;
                while sim.time < *t {
                    if crate::interrupt::requested() {
                        return Err(TaskError::Interrupted);
                    }
                    sim.step()?;
                    steps += 1;
                    tp.simulated(sim.time, *t, rate(sim.particles.len(), steps, t0));
                }
                write_snapshot(&sim, w)?;
            }
            Spec::Spectrum {
                field,
                grid,
                kernel,
                snapshot,
            } => {
                let e = self.entry(*snapshot)?;
                let a = decode(SNAP_MAGIC, &e.read("snapshot.bin")?, 9, "snapshot.bin")?;
                let parts = SphParticles {
                    x: &a[0],
                    y: &a[1],
                    z: &a[2],
                    m: &a[6],
                    h: &a[7],
                    rho: &a[8],
                };
                let spec = GridSpec::new(*grid, 1.0)?;
                let g = interpolate(*kernel, &parts, &[&a[3], &a[4], &a[5]], spec)?;
                let fft = Fft3::new(*grid);
                let s = match field {
                    Field::Velocity => velocity_spectrum(&g, &fft)?,
                    Field::Rho13 => rho13_spectrum(&g, &fft)?,
                };
                let out = SpectrumOut {
                    k: s.k,
                    e: s.e,
                    modes: s.modes,
                };
                w.write("spectrum.json", &json(&out))?;
            }
            Spec::TimeAverage { spectra } => {
                let mut avg = TimeAverage::new();
                for &s in spectra {
                    let o: SpectrumOut = read_json(&self.entry(s)?, "spectrum.json")?;
                    avg.add(&Spectrum {
                        k: o.k,
                        e: o.e,
                        modes: o.modes,
                    })?;
                }
                let r = avg.result()?;
                let out = AverageOut {
                    k: r.k,
                    mean: r.mean,
                    sigma: r.sigma,
                    modes: r.modes,
                    count: r.count,
                };
                w.write("average.json", &json(&out))?;
            }
            Spec::Reynolds {
                snapshots,
                averages,
                fit,
                estimate,
                cs,
            } => {
                let out = self.reynolds(snapshots, averages, *fit, *estimate, *cs)?;
                w.write("reynolds.json", &json(&out))?;
            }
        }
        Ok(())
    }

    /// A simulation at the state `from` names.
    fn start(&self, engine: &EngineConfig, from: Source) -> Result<Simulation, TaskError> {
        match from {
            Source::Initial(n) => {
                let bytes = self.entry(n)?.read("particles.bin")?;
                let a = decode(IC_MAGIC, &bytes, 9, "particles.bin")?;
                let mut p = Particles::zeros(a[0].len());
                for (dst, src) in [
                    &mut p.x, &mut p.y, &mut p.z, &mut p.vx, &mut p.vy, &mut p.vz, &mut p.m,
                    &mut p.h, &mut p.u,
                ]
                .into_iter()
                .zip(a)
                {
                    *dst = src;
                }
                p.rho.fill(1.0);
                p.omega.fill(1.0);
                // The constant switch: every particle has alpha from the start.
                p.alpha.fill(engine.viscosity.alpha);
                Ok(Simulation::new(*engine, PeriodicBox::cube(1.0), p)?)
            }
            Source::Checkpoint(n) => {
                let bytes = self.entry(n)?.read("checkpoint.bin")?;
                Ok(Simulation::resume(*engine, &bytes)?)
            }
        }
    }

    fn simulate(&self, n: NodeIndex, w: &mut Writer, tp: &TaskProgress) -> Result<(), TaskError> {
        let Spec::Simulate {
            engine,
            from,
            t_end,
            snapshots,
            cost,
        } = &self.graph.dag[n].spec
        else {
            return Ok(());
        };
        let (from, t_end) = (*from, *t_end);
        let model_steps = crate::estimate::model_steps(engine, cost, t_end);
        let started = Instant::now();
        let mut sim = self.start(engine, from)?;
        let t_start = sim.time;
        let mut pending: Vec<(f64, NodeIndex)> = snapshots
            .iter()
            .filter_map(|&s| match self.graph.dag[s].spec {
                Spec::Snapshot { t, .. } => Some((t, s)),
                _ => None,
            })
            .collect();
        pending.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut log = String::new();
        if let Source::Initial(_) = from {
            // The state at t = 0 opens the series (the reference of the energy budget).
            log.push_str(&String::from_utf8_lossy(&json(&StepLog::new(
                &sim.diagnostics(),
                0.0,
                0,
            ))));
            log.push('\n');
        }
        let mut steps = 0u64;
        loop {
            // Snapshots due at the current state (the first state at or after their time).
            while let Some(&(t, s)) = pending.first() {
                if sim.time < t {
                    break;
                }
                self.write_snapshot_entry(&sim, s)?;
                pending.remove(0);
            }
            if sim.time >= t_end {
                break;
            }
            if crate::interrupt::requested() {
                return Err(TaskError::Interrupted);
            }
            let report = sim.step()?;
            steps += 1;
            tp.simulated(sim.time, t_end, rate(sim.particles.len(), steps, started));
            let line = json(&StepLog::new(&sim.diagnostics(), report.dt, sim.step));
            log.push_str(&String::from_utf8_lossy(&line));
            log.push('\n');
        }
        w.write("checkpoint.bin", &sim.checkpoint())?;
        w.write("diagnostics.jsonl", log.as_bytes())?;
        let run = serde_json::json!({
            "particles": sim.particles.len(),
            "steps": steps,
            "t_start": t_start,
            "t_end": sim.time,
            "seconds": started.elapsed().as_secs_f64(),
            // What `plan`'s cost model predicted: calibrates it on this machine.
            "model_steps": model_steps,
        });
        w.write("run.json", &json(&run))?;
        Ok(())
    }

    /// Store the snapshot of node `s` from a running segment, unless it is cached or being
    /// computed elsewhere (then that copy serves).
    fn write_snapshot_entry(&self, sim: &Simulation, s: NodeIndex) -> Result<(), TaskError> {
        if let TryLookup::Miss(mut w) = self.store.try_get_or_lock(&self.graph.task(s)?)? {
            write_snapshot(sim, &mut w)?;
            // Its CPU time is counted in the segment that produced it.
            w.set_cpu_seconds(0.0);
            w.commit()?;
        }
        Ok(())
    }

    fn reynolds(
        &self,
        snapshots: &[NodeIndex],
        averages: &[(Field, NodeIndex)],
        fit: Option<[f64; 2]>,
        estimate: bool,
        cs: f64,
    ) -> Result<ReynoldsOut, TaskError> {
        let (mut mach, mut alpha, mut h) = (0.0, 0.0, 0.0);
        let (mut t, mut kinetic, mut injected) = (Vec::new(), Vec::new(), Vec::new());
        for &s in snapshots {
            let d: StepLog = read_json(&self.entry(s)?, "diagnostics.json")?;
            mach += d.mach_rms;
            alpha += d.alpha_mean;
            h += d.h_mean;
            // Energies per unit mass: the box holds unit mass (rho0 = 1, side 1).
            t.push(d.t);
            kinetic.push(d.kinetic_energy);
            injected.push(d.driving_work);
        }
        let n = snapshots.len().max(1) as f64;
        let (mach, alpha, h) = (mach / n, alpha / n, h / n);
        let mut out = ReynoldsOut {
            mach_rms: mach,
            alpha_mean: alpha,
            h_mean: h,
            re_estimate: (estimate && alpha > 0.0)
                .then(|| analysis::re_estimate(alpha, mach, 1.0, h)),
            re_measured: None,
            slope: None,
            slope_error: None,
        };
        let Some((_, a)) = averages.iter().find(|a| a.0 == Field::Velocity) else {
            return Ok(out);
        };
        let avg: AverageOut = read_json(&self.entry(*a)?, "average.json")?;
        let mean = Spectrum {
            k: avg.k.clone(),
            e: avg.mean.clone(),
            modes: avg.modes.clone(),
        };
        let enstrophy = analysis::enstrophy_from_spectrum(&mean);
        // Not measurable (one snapshot, a flow gaining energy) leaves the column empty.
        out.re_measured = analysis::epsilon_from_budget(&t, &kinetic, &injected)
            .and_then(|eps| analysis::measured_reynolds(eps, enstrophy, mach * cs, 1.0))
            .ok()
            .map(|m| m.re);
        if let Some([lo, hi]) = fit {
            let sigma = (avg.count > 1).then_some(avg.sigma.as_slice());
            // Too few shells in the range is a property of the study, not a failure: no slope.
            if let Ok(f) = fit_power_law(&avg.k, &avg.mean, sigma, lo, hi) {
                out.slope = Some(f.slope);
                out.slope_error = Some(f.slope_error);
            }
        }
        Ok(out)
    }
}

fn rate(particles: usize, steps: u64, since: Instant) -> f64 {
    particles as f64 * steps as f64 / since.elapsed().as_secs_f64().max(1e-9)
}

fn initial_conditions(p: &InitialParams) -> Vec<u8> {
    let domain = PeriodicBox::cube(p.side);
    let mut parts = initial::uniform_box(&domain, p.lattice, p.nx, 1.0, p.eta);
    // Sound speed 1 for both EOS: an adiabatic gas gets u with gamma (gamma - 1) u = 1.
    let cs = match p.eos {
        Eos::Isothermal { cs } => cs,
        Eos::Adiabatic { gamma } => {
            parts.u.fill(1.0 / (gamma * (gamma - 1.0)));
            1.0
        }
    };
    // At rest (velocities exactly +0) or a random field of that rms Mach number.
    if p.mach > 0.0 {
        initial::random_velocity(&mut parts, &domain, p.mach, cs, p.seed, p.kmax as i32);
    }
    let q = &parts;
    encode(
        IC_MAGIC,
        &[&q.x, &q.y, &q.z, &q.vx, &q.vy, &q.vz, &q.m, &q.h, &q.u],
    )
}

fn write_snapshot(sim: &Simulation, w: &mut Writer) -> Result<(), TaskError> {
    let q = &sim.particles;
    let bytes = encode(
        SNAP_MAGIC,
        &[&q.x, &q.y, &q.z, &q.vx, &q.vy, &q.vz, &q.m, &q.h, &q.rho],
    );
    w.write("snapshot.bin", &bytes)?;
    w.write(
        "diagnostics.json",
        &json(&StepLog::new(&sim.diagnostics(), sim.dt, sim.step)),
    )?;
    Ok(())
}

/// Look `n` up and compute it if missing. Returns whether it was computed here (false: another
/// process or an earlier segment had stored it). Run inside the job's own rayon pool, so the CPU
/// seconds of that pool's threads are the task's.
pub fn run_node(r: &Runner<'_>, n: NodeIndex, tp: &TaskProgress) -> Result<bool, TaskError> {
    match r.store.get_or_lock(&r.graph.task(n)?)? {
        Lookup::Hit(_) => Ok(false),
        Lookup::Miss(mut w) => {
            // Only inside a job's own pool are its threads' CPU seconds this task's alone.
            let metered = rayon::current_thread_index().is_some();
            let cpu0 = metered.then(crate::cpu::pool_seconds).flatten();
            r.execute(n, &mut w, tp)?;
            if let Some(cpu) = cpu0.and_then(|c0| Some(crate::cpu::pool_seconds()? - c0)) {
                w.set_cpu_seconds(cpu);
            }
            w.commit()?;
            Ok(true)
        }
    }
}
