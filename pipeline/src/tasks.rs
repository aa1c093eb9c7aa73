//! Executing one node of the graph into a cache writer. Inputs are read back from the cache by
//! key (every read is hash-checked), outputs written into the writer's staging folder; the
//! caller commits. The files are those of `entries`.

use std::time::Instant;

use petgraph::graph::NodeIndex;
use reynolds_cache::{Entry, Lookup, Store, TryLookup, Writer};
use reynolds_engine::analysis::{
    self, fit_power_law, interpolate, rho13_spectrum, velocity_spectrum, Fft3, GridSpec, Spectrum,
    TimeAverage,
};
use reynolds_engine::{EngineConfig, NeighbourLists, PeriodicBox, Simulation};

use crate::cost;
use crate::entries::particles::{self, Snapshot};
use crate::entries::reynolds::ReynoldsOut;
use crate::entries::run_record::RunRecord;
use crate::entries::spectra;
use crate::entries::steps::StepLog;
use crate::entries::{EntryError, CHECKPOINT_FILE};
use crate::graph::{engine_task, Graph, Source, Spec};
use crate::initial;
use crate::progress::TaskProgress;
use crate::study::Field;
use crate::study::VelocityField;
use crate::{shear_wave, sound_wave};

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
    /// An entry's file could not be read or written (its message names the file and entry).
    #[error(transparent)]
    Entry(#[from] EntryError),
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

impl TaskError {
    /// A task's panic as its failure, with the panic's message.
    pub fn panicked(payload: &(dyn std::any::Any + Send)) -> TaskError {
        let what = payload
            .downcast_ref::<&str>()
            .map(ToString::to_string)
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_default();
        TaskError::Panic(what)
    }

    /// The input entry found corrupt, if that is why the task failed (see
    /// [`crate::entries::corrupt_key`]).
    pub fn corrupt_key(&self) -> Option<reynolds_cache::Key> {
        match self {
            TaskError::Cache(e) => crate::entries::corrupt_key(e),
            TaskError::Entry(e) => e.corrupt_key(),
            _ => None,
        }
    }
}

/// Runs tasks against one store.
pub struct Runner<'a> {
    /// The cache.
    pub store: &'a Store,
    /// The graph the nodes belong to.
    pub graph: &'a Graph,
    /// How simulations keep their neighbour lists (the same results either way).
    pub lists: NeighbourLists,
}

impl Runner<'_> {
    fn entry(&self, n: NodeIndex) -> Result<Entry, TaskError> {
        let node = &self.graph.dag[n];
        self.store.get(&node.key)?.ok_or_else(|| TaskError::Input {
            what: node.label.clone(),
            why: format!("not in the cache (key {})", node.key),
        })
    }

    /// Keep the engine configuration a simulation runs with as an entry of its own (no files),
    /// so the `engine` input of its description can be explained; written once per
    /// configuration, before the first segment or snapshot that uses it.
    fn record_engine(&self, engine: &EngineConfig) -> Result<(), TaskError> {
        if let TryLookup::Miss(w) = self.store.try_get_or_lock(&engine_task(engine)?)? {
            w.commit()?;
        }
        Ok(())
    }

    /// Compute node `n` into `w` (not committed).
    pub fn execute(
        &self,
        n: NodeIndex,
        w: &mut Writer,
        tp: &TaskProgress,
    ) -> Result<(), TaskError> {
        match &self.graph.dag[n].spec {
            Spec::Initial(p) => particles::write_initial(w, &initial::particles(p)?)?,
            Spec::Simulate { engine, .. } => {
                self.record_engine(engine)?;
                self.simulate(n, w, tp)?;
            }
            Spec::Snapshot {
                engine, from, t, ..
            } => {
                self.record_engine(engine)?;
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
                let s = self.spectrum(*field, *grid, *kernel, *snapshot)?;
                spectra::write_spectrum(w, &s)?;
            }
            Spec::TimeAverage { spectra: inputs } => {
                let mut avg = TimeAverage::new();
                for &s in inputs {
                    avg.add(&spectra::read_spectrum(&self.entry(s)?)?)?;
                }
                spectra::write_average(w, &avg.result()?)?;
            }
            Spec::Reynolds {
                snapshots,
                averages,
                fit,
                estimate,
                cs,
            } => {
                let out = self.reynolds(snapshots, averages, *fit, *estimate, *cs)?;
                out.write(w)?;
            }
        }
        Ok(())
    }

    /// The power spectrum of `field` of a snapshot, interpolated to a `grid`^3 mesh.
    fn spectrum(
        &self,
        field: Field,
        grid: usize,
        kernel: reynolds_engine::KernelKind,
        snapshot: NodeIndex,
    ) -> Result<Spectrum, TaskError> {
        let snap = Snapshot::read(&self.entry(snapshot)?)?;
        let spec = GridSpec::new(grid, 1.0)?;
        let g = interpolate(kernel, &snap.sph(), &snap.velocities(), spec)?;
        let fft = Fft3::new(grid);
        Ok(match field {
            Field::Velocity => velocity_spectrum(&g, &fft)?,
            Field::Rho13 => rho13_spectrum(&g, &fft)?,
        })
    }

    /// A simulation at the state `from` names.
    fn start(&self, engine: &EngineConfig, from: Source) -> Result<Simulation, TaskError> {
        match from {
            Source::Initial(n) => {
                let mut p = particles::read_initial(&self.entry(n)?)?;
                // The constant switch: every particle has alpha from the start.
                p.alpha.fill(engine.viscosity.alpha);
                let domain = PeriodicBox::cube(1.0);
                Ok(Simulation::new_with(*engine, domain, p, self.lists)?)
            }
            Source::Checkpoint(n) => {
                let bytes = self.entry(n)?.read(CHECKPOINT_FILE)?;
                let mut sim = Simulation::resume(*engine, &bytes)?;
                sim.set_neighbour_lists(self.lists);
                Ok(sim)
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
            wave,
            ..
        } = &self.graph.dag[n].spec
        else {
            return Ok(());
        };
        let (from, t_end) = (*from, *t_end);
        let model_steps = cost::model_steps(engine, cost, t_end);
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
        // A wave's run logs it too: a shear wave's amplitude (its decay is the measured
        // viscosity), a sound wave's phase (its rate is the measured sound speed).
        let step_log = |sim: &Simulation, dt: f64| StepLog {
            shear_amplitude: (*wave == VelocityField::ShearWave)
                .then(|| shear_wave::amplitude(&sim.particles, 1.0)),
            sound_phase: (*wave == VelocityField::SoundWave)
                .then(|| sound_wave::phase(&sim.particles, 1.0)),
            ..StepLog::new(&sim.diagnostics(), dt, sim.step)
        };
        let mut log = String::new();
        if let Source::Initial(_) = from {
            // The state at t = 0 opens the series (the reference of the energy budget).
            log.push_str(&step_log(&sim, 0.0).line());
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
            log.push_str(&step_log(&sim, report.dt).line());
        }
        w.write_with(CHECKPOINT_FILE, |f| sim.write_checkpoint(f))?;
        w.write(crate::entries::steps::LOG_FILE, log.as_bytes())?;
        let record = RunRecord {
            model_steps,
            particles: sim.particles.len() as u64,
            seconds: started.elapsed().as_secs_f64(),
            steps,
            t_end: sim.time,
            t_start,
        };
        record.write(w)?;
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
            let d = StepLog::read_snapshot(&self.entry(s)?)?;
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
        let avg = spectra::read_average(&self.entry(*a)?)?;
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

fn write_snapshot(sim: &Simulation, w: &mut Writer) -> Result<(), TaskError> {
    Snapshot::write(w, sim)?;
    StepLog::new(&sim.diagnostics(), sim.dt, sim.step).write_snapshot(w)?;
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
