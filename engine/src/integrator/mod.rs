//! The simulation and its KDK leapfrog step (Phantom's `step_leapfrog.f90` with global timesteps):
//!
//! v^(n+1/2) = v^n + dt/2 a^n;  x^(n+1) = x^n + dt v^(n+1/2);  v* = v^n + dt a^n (predicted, used by
//! the viscosity and the velocity divergence);  a^(n+1) = a(x^(n+1), v*);  v^(n+1) = v^(n+1/2) + dt/2 a^(n+1).
//!
//! dt = min over particles of C_cour h / v_sig and C_force sqrt(h / |a|). The whole state needed by
//! the next step lives in [`Particles`] and the few scalars here, so a checkpoint resumes bit for bit.

use crate::config::{EngineConfig, Switch};
use crate::density::Solved;
use crate::domain::PeriodicBox;
use crate::driving::{Driving, DrivingKind};
use crate::error::{EngineError, Result};
use crate::force::ForceOut;
use crate::gradients::{self, Gradients};
use crate::memory::MemoryUse;
use crate::pairs::neighbours::NeighbourSearch;
use crate::pairs::outputs::SharedOutputs;
use crate::pairs::record::Record;
use crate::pairs::upper::{NeighbourLists, UpperLists};
use crate::particles::Particles;
use crate::reduce;
use crate::timing::{StepTimings, Stopwatch};
use crate::viscosity;
use crate::with_kernel;
use rayon::prelude::*;

mod derivatives;

/// Scratch reused between steps so the step allocates nothing once warmed up.
#[derive(Clone, Debug, Default)]
struct Workspace {
    search: NeighbourSearch,
    /// Each particle's neighbours of higher index, kept by the density solve for the force.
    upper: UpperLists,
    /// The density solve's h (swapped into the particles once every particle settled).
    h_solved: Vec<f64>,
    /// What the last density solve did.
    solved: Solved,
    records: Vec<Record>,
    /// The density's first-iteration sums (where each pair is taken once), then the force's
    /// outputs: one buffer, as they are never live together.
    outputs: SharedOutputs,
    /// Whether `outputs` holds the force of the current particles (the timestep reads it).
    force_current: bool,
    /// Cullen & Dehnen only: each particle's D(div v)/Dt from the density solve.
    ddivv_dt: Vec<f64>,
    /// Driving acceleration of each particle at the last derivative evaluation.
    drive: Vec<[f64; 3]>,
}

/// A running SPH simulation in a periodic box.
#[derive(Clone, Debug)]
pub struct Simulation {
    /// Engine configuration (validated).
    pub config: EngineConfig,
    /// The periodic box.
    pub domain: PeriodicBox,
    /// Particle state.
    pub particles: Particles,
    /// Simulated time.
    pub time: f64,
    /// Completed steps.
    pub step: u64,
    /// Timestep the next step will take.
    pub dt: f64,
    /// Timestep at t = 0, the reference of the collapse check.
    pub dt_initial: f64,
    /// Wall-clock time per phase, summed over steps since the last reset.
    pub timings: StepTimings,
    /// Turbulence driving, when enabled.
    pub(crate) driving: Option<Driving>,
    /// Work done by the driving so far (trapezoidal in time over the power at full steps).
    pub(crate) driving_work: f64,
    /// Power sum m f . v of the driving at the last full step.
    pub(crate) driving_power: f64,
    ws: Workspace,
}

/// What one step did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepReport {
    /// Timestep taken.
    pub dt: f64,
    /// Time after the step.
    pub time: f64,
    /// Density passes (list rebuilds + 1).
    pub density_passes: u32,
    /// Largest number of h iterations of any particle.
    pub max_h_iterations: u32,
    /// Mean number of h iterations (density sums) per particle.
    pub mean_h_iterations: f64,
}

impl Simulation {
    /// Start a simulation: validates the configuration, wraps positions, computes densities and
    /// forces at t = 0 (with the predicted velocity equal to the velocity) and the first timestep.
    /// `particles.h` is the initial guess of the smoothing lengths.
    pub fn new(config: EngineConfig, domain: PeriodicBox, particles: Particles) -> Result<Self> {
        Simulation::new_with(config, domain, particles, NeighbourLists::Kept)
    }

    /// [`Simulation::new`] with the neighbour lists `lists` from the first evaluation on (see
    /// [`Simulation::set_neighbour_lists`]).
    pub fn new_with(
        config: EngineConfig,
        domain: PeriodicBox,
        mut particles: Particles,
        lists: NeighbourLists,
    ) -> Result<Self> {
        config.validate()?;
        particles.wrap_positions(&domain);
        // The configuration is the one source of the starting alpha.
        let visc = config.viscosity;
        particles.alpha_only_if(visc.switch != Switch::Constant, visc.alpha);
        particles.predict_u_only_if(config.eos.evolves_energy());
        particles.curl_only_if(config.viscosity.needs_curl());
        let driving = match config.driving.kind {
            DrivingKind::Off => None,
            DrivingKind::OrnsteinUhlenbeck => {
                if !Driving::supported(&config.driving, domain.size) {
                    return Err(EngineError::Config {
                        field: "driving.kmax",
                        value: config.driving.kmax.to_string(),
                        reason: "drives wavenumbers above 8 (2 pi / L); use a smaller kmax",
                    });
                }
                Some(Driving::new(config.driving, domain.size))
            }
        };
        let mut sim = Simulation {
            config,
            domain,
            particles,
            time: 0.0,
            step: 0,
            dt: 0.0,
            dt_initial: 0.0,
            timings: StepTimings::default(),
            driving,
            driving_work: 0.0,
            driving_power: 0.0,
            ws: Workspace::default(),
        };
        sim.set_neighbour_lists(lists);
        sim.check_finite()?;
        if let Some(d) = &mut sim.driving {
            // The evaluation at t = 0 (starts the once-per-step schedule's clock).
            d.advance_to(0.0);
        }
        sim.derivatives()?;
        sim.check_finite()?;
        sim.driving_power = sim.power();
        let (dt, _, _) = sim.timestep();
        sim.dt = dt;
        sim.dt_initial = dt;
        Ok(sim)
    }

    /// Rebuild a simulation from its saved parts (see [`crate::checkpoint`]); no derivative is
    /// recomputed, so the next step is bitwise the one the saved run would have taken.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn from_parts(
        config: EngineConfig,
        domain: PeriodicBox,
        mut particles: Particles,
        time: f64,
        step: u64,
        dt: f64,
        dt_initial: f64,
        driving: Option<(Driving, f64, f64)>,
    ) -> Result<Self> {
        config.validate()?;
        particles.predict_u_only_if(config.eos.evolves_energy());
        particles.curl_only_if(config.viscosity.needs_curl());
        if config.viscosity.switch == Switch::Constant {
            particles.alpha = Vec::new();
        }
        let (driving, driving_work, driving_power) = match driving {
            Some((d, w, p)) => (Some(d), w, p),
            None => (None, 0.0, 0.0),
        };
        Ok(Simulation {
            config,
            domain,
            particles,
            time,
            step,
            dt,
            dt_initial,
            timings: StepTimings::default(),
            driving,
            driving_work,
            driving_power,
            ws: Workspace::default(),
        })
    }

    /// Sum of m f . v of the driving force at the current state (0 without driving).
    fn power(&self) -> f64 {
        if self.driving.is_none() {
            return 0.0;
        }
        // The force of the last derivative evaluation, at these positions.
        let (p, drive) = (&self.particles, &self.ws.drive);
        let [w] = reduce::sum(p.len(), |a| {
            let f = drive[a];
            [p.m[a] * (f[0] * p.vx[a] + f[1] * p.vy[a] + f[2] * p.vz[a])]
        });
        w
    }

    /// Advance one KDK step.
    pub fn step(&mut self) -> Result<StepReport> {
        let mut sw = Stopwatch::start();
        // A value corrupted between steps (by a caller or a bad initial condition) is named as
        // it is, before it spreads to neighbours.
        self.check_finite()?;
        let dt = self.dt;
        let half = 0.5 * dt;
        let energy = self.config.eos.evolves_energy();
        let domain = self.domain;
        {
            let p = &mut self.particles;
            // Drift on the half-kicked velocity. The half kick itself waits until the density
            // solve has packed the predicted velocity v + dt a into its records, so that no
            // particle array holds it (`Simulation::kick_half`). Each array is updated by its
            // own parallel loop (SoA).
            drift(&mut p.x, &p.vx, &p.ax, dt, |x| domain.wrap(0, x));
            drift(&mut p.y, &p.vy, &p.ay, dt, |y| domain.wrap(1, y));
            drift(&mut p.z, &p.vz, &p.az, dt, |z| domain.wrap(2, z));
            if energy {
                p.upred
                    .par_iter_mut()
                    .zip(p.u.par_iter_mut())
                    .zip(p.dudt.par_iter())
                    .for_each(|((up, u), &du)| {
                        *up = *u + dt * du;
                        *u += half * du;
                    });
            }
            // The switch uses div v and h of the last density evaluation, like Phantom's predictor.
            viscosity::evolve(&self.config.viscosity, &self.config.eos, p, dt);
            predict_h(p, dt);
        }
        if let Some(d) = &mut self.driving {
            d.advance_to(self.time + dt);
        }
        self.timings.other += sw.lap();
        let passes = self.derivatives_timed(&mut sw, dt)?;
        let p = &mut self.particles;
        for (v, a) in [(&mut p.vx, &p.ax), (&mut p.vy, &p.ay), (&mut p.vz, &p.az)] {
            v.par_iter_mut()
                .zip(a.par_iter())
                .for_each(|(v, &a)| *v += half * a);
        }
        if energy {
            p.u.par_iter_mut()
                .zip(p.dudt.par_iter())
                .for_each(|(u, &du)| *u += half * du);
        }
        self.time += dt;
        self.step += 1;
        if self.driving.is_some() {
            self.remove_bulk_motion();
            let power = self.power();
            self.driving_work += 0.5 * dt * (self.driving_power + power);
            self.driving_power = power;
        }
        self.check_finite()?;
        let (dt_next, limiter, quantity) = self.timestep();
        let fraction = self.config.timestep.collapse_fraction;
        if dt_next < fraction * self.dt_initial || !dt_next.is_finite() {
            return Err(EngineError::TimestepCollapse {
                step: self.step,
                particle: self.particles.id[limiter],
                quantity,
                dt: dt_next,
                dt_initial: self.dt_initial,
                fraction,
            });
        }
        self.dt = dt_next;
        self.timings.other += sw.lap();
        self.timings.steps += 1;
        let solved = &self.ws.solved;
        let (max_h_iterations, total) = (solved.max_iterations, solved.iterations);
        let mean_h_iterations = total as f64 / self.particles.len().max(1) as f64;
        Ok(StepReport {
            dt,
            time: self.time,
            density_passes: passes,
            max_h_iterations,
            mean_h_iterations,
        })
    }

    /// The next global timestep, the index of the particle that sets it, and which limit it is.
    fn timestep(&self) -> (f64, usize, &'static str) {
        let p = &self.particles;
        let c = self.config.timestep;
        let fo: &[ForceOut] = if self.ws.force_current {
            self.ws.outputs.read(p.len())
        } else {
            &[]
        };
        // Explicit viscosity's diffusive limit, Phantom's dt_visc = 0.4 C_force h^2 / nu.
        let visc = self.config.viscosity.nu.max(self.config.viscosity.bulk);
        let best = (0..p.len())
            .into_par_iter()
            .with_min_len(4096)
            .map(|a| {
                let h = p.h[a];
                let vsig = fo.get(a).map_or(1.0, |f| f.vsig);
                let dtc = c.courant * h / vsig;
                let amag = (p.ax[a] * p.ax[a] + p.ay[a] * p.ay[a] + p.az[a] * p.az[a]).sqrt();
                let dtf = if amag > 0.0 {
                    c.force * (h / amag).sqrt()
                } else {
                    f64::INFINITY
                };
                let dtv = if visc > 0.0 {
                    0.4 * c.force * h * h / visc
                } else {
                    f64::INFINITY
                };
                if dtv < dtc.min(dtf) {
                    (dtv, a, 2u8)
                } else if dtf < dtc {
                    (dtf, a, 1u8)
                } else {
                    (dtc, a, 0u8)
                }
            })
            // Ties broken by index: a total order, so the choice is thread-count independent.
            .min_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)))
            .unwrap_or((f64::INFINITY, 0, 0));
        let quantity = match best.2 {
            2 => "viscous",
            1 => "force",
            _ => "courant",
        };
        (best.0, best.1, quantity)
    }

    /// Stop with a typed error if any particle quantity is NaN or infinite; the particle named is
    /// the one with the smallest id among those affected.
    fn check_finite(&self) -> Result<()> {
        let p = &self.particles;
        let fields: [(&'static str, &[f64]); 12] = [
            ("x", &p.x),
            ("y", &p.y),
            ("z", &p.z),
            ("vx", &p.vx),
            ("vy", &p.vy),
            ("vz", &p.vz),
            ("ax", &p.ax),
            ("ay", &p.ay),
            ("az", &p.az),
            ("h", &p.h),
            ("rho", &p.rho),
            ("u", &p.u),
        ];
        // The common case in one branch-free pass per array; only a failure pays for the scan
        // that names the particle (that scan cost 150 instructions a particle, twice a step).
        if fields.iter().all(|(_, f)| all_finite(f)) {
            return Ok(());
        }
        let bad = (0..p.len())
            .into_par_iter()
            .with_min_len(4096)
            .filter_map(|a| {
                fields
                    .iter()
                    .find(|(_, f)| !f[a].is_finite())
                    .map(|&(name, f)| (p.id[a], name, f[a]))
            })
            .min_by_key(|&(id, _, _)| id);
        match bad {
            Some((particle, quantity, value)) => Err(EngineError::NonFinite {
                step: self.step,
                particle,
                quantity,
                value,
            }),
            None => Ok(()),
        }
    }

    /// Subtract the mass-weighted mean velocity (Phantom `correct_bulk_motion`): the driving
    /// injects momentum in its k-space sum only to round-off, but that drift must not accumulate.
    fn remove_bulk_motion(&mut self) {
        let p = &mut self.particles;
        let [mx, my, mz, m] = reduce::sum(p.len(), |a| {
            [p.m[a] * p.vx[a], p.m[a] * p.vy[a], p.m[a] * p.vz[a], p.m[a]]
        });
        for (v, mean) in [
            (&mut p.vx, mx / m),
            (&mut p.vy, my / m),
            (&mut p.vz, mz / m),
        ] {
            v.par_iter_mut().for_each(|v| *v -= mean);
        }
    }

    /// Matrix-corrected velocity and acceleration gradients at the current state (of the
    /// velocity and the last acceleration, at the accepted h), for analysis and tests. The
    /// Cullen & Dehnen switch takes the same estimator inside a step, of the predicted velocity
    /// and at the h of the step's first density iteration, where it is summed: the predicted h,
    /// before the solve's Newton corrections.
    /// Empty on a run resumed from a checkpoint until its first step has built the neighbour
    /// lists.
    pub fn gradients(&self) -> Vec<Gradients> {
        let mut out = Vec::new();
        if self.ws.search.len() != self.particles.len() {
            return out;
        }
        with_kernel!(self.config.kernel, K => gradients::compute::<K>(
            &self.particles, &self.domain, &self.ws.search, &mut out));
        out
    }

    /// Work done by the driving since t = 0.
    pub fn driving_work(&self) -> f64 {
        self.driving_work
    }

    /// Replace the driving's OU phases (6 per mode in [`Driving::modes`] order), e.g. to replay
    /// another code's forcing sequence: the next derivative evaluation uses them (after the
    /// schedule's own advance). `false` (nothing changed) without driving or if the count does
    /// not fit.
    pub fn set_driving_phases(&mut self, phases: &[f64]) -> bool {
        self.driving.as_mut().is_some_and(|d| d.set_phases(phases))
    }

    /// Swap the driving term of the current accelerations for the current phases' (after
    /// [`set_driving_phases`](Self::set_driving_phases) on a simulation just started, so its
    /// first kick uses them; a resumed one has no driving term stored until its first step).
    pub fn reevaluate_driving(&mut self) {
        let Some(d) = &self.driving else {
            return;
        };
        let p = &mut self.particles;
        let mut drive = vec![[0.0; 3]; p.len()];
        d.accelerations(&p.x, &p.y, &p.z, self.domain.size, &mut drive);
        for (a, (new, old)) in drive.iter().zip(&self.ws.drive).enumerate() {
            p.ax[a] += new[0] - old[0];
            p.ay[a] += new[1] - old[1];
            p.az[a] += new[2] - old[2];
        }
        self.ws.drive = drive;
        self.driving_power = self.power();
    }

    /// The driving's state, when driven.
    pub fn driving(&self) -> Option<&Driving> {
        self.driving.as_ref()
    }

    /// Heap bytes the simulation holds now, by part.
    pub fn memory(&self) -> MemoryUse {
        use crate::memory::held;
        let ws = &self.ws;
        MemoryUse {
            particles: self.particles.heap_bytes(),
            records: held(&ws.records),
            lists: ws.upper.resident_bytes(),
            outputs: ws.outputs.heap_bytes(),
            search: ws.search.heap_bytes(),
            solve: held(&ws.h_solved) + held(&ws.ddivv_dt),
            driving: held(&ws.drive),
        }
    }

    /// Keep each particle's neighbours of higher index from the density solve to the force, or
    /// build them again in the force (less memory, more time; the same bits).
    pub fn set_neighbour_lists(&mut self, lists: NeighbourLists) {
        self.ws.upper.set_policy(lists);
    }

    /// Neighbour pairs in the current lists (each unordered pair counted twice).
    pub fn pair_count(&self) -> usize {
        2 * self.ws.upper.pair_count(&self.ws.search)
    }
}

/// x += dt (v + dt/2 a), wrapped: the drift on the half-kicked velocity, which is not stored
/// yet (the same bits as storing it first).
fn drift(x: &mut [f64], v: &[f64], a: &[f64], dt: f64, wrap: impl Fn(f64) -> f64 + Sync) {
    let half = 0.5 * dt;
    x.par_iter_mut()
        .zip(v.par_iter())
        .zip(a.par_iter())
        .with_min_len(4096)
        .for_each(|((x, &v), &a)| *x = wrap(*x + dt * (v + half * a)));
}

/// Whether every value is finite: an or over the chunk without an early exit, so the loop
/// vectorises (one pass over the array).
fn all_finite(values: &[f64]) -> bool {
    values
        .par_chunks(1 << 14)
        .all(|c| !c.iter().fold(false, |bad, x| bad | !x.is_finite()))
}

/// Predict h over `dt` from the continuity equation, dh/dt = h div v / 3, to second order:
/// h exp(dt div v / 3) (its Taylor form to the square) with div v at mid-step, extrapolated
/// from the last two evaluations. Phantom's first-order h (1 + dt div v / 3) misses the tolerance
/// on a third of the particles of a Mach 1 box, each then solved again over a full list; this
/// one settles nearly all on the first Newton-Raphson step. `divv_rate` is left holding the
/// div v the step starts from, for the density's store to difference.
fn predict_h(p: &mut Particles, dt: f64) {
    p.h.par_iter_mut()
        .zip(p.divv.par_iter())
        .zip(p.divv_rate.par_iter_mut())
        .with_min_len(4096)
        .for_each(|((h, &dv), rate)| {
            let x = dt * (dv + 0.5 * dt * *rate) / 3.0;
            *h *= (1.0 + x * (1.0 + 0.5 * x)).clamp(0.8, 1.2);
            *rate = dv;
        });
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Where div v changes linearly in time, div v(t) = d + r t, the continuity equation gives
    /// h(dt) = h exp((d dt + r dt^2 / 2) / 3): the prediction must have it to third order in
    /// x = dt div v / 3 (Phantom's first order misses it by x^2 / 2 and r dt^2 / 6, above the
    /// bound in every case here), and leave the step's starting div v for the store.
    #[test]
    fn h_is_predicted_to_second_order_in_the_step() {
        let cases: Vec<(f64, f64)> = [-30.0, -3.0, 0.5, 8.0]
            .iter()
            .flat_map(|&d| [-200.0, 0.0, 100.0].map(|r| (d, r)))
            .collect();
        for dt in [0.002, 0.01] {
            let mut p = Particles::zeros(cases.len());
            for (a, &(d, r)) in cases.iter().enumerate() {
                (p.h[a], p.divv[a], p.divv_rate[a]) = (0.02, d, r);
            }
            predict_h(&mut p, dt);
            for (a, &(d, r)) in cases.iter().enumerate() {
                let exponent = (d * dt + 0.5 * r * dt * dt) / 3.0;
                let exact = 0.02 * exponent.exp();
                // The exponent's Taylor remainder after its square, with margin for rounding.
                let bound = 0.02 * (exponent.abs().powi(3) / 6.0 * exponent.abs().exp() + 1e-15);
                let err = (p.h[a] - exact).abs();
                assert!(err <= bound, "d {d}, r {r}, dt {dt}: {err:e} > {bound:e}");
                let first_order = 0.02 * (1.0 + dt * d / 3.0);
                assert!((first_order - exact).abs() > bound, "d {d}, r {r}, dt {dt}");
                assert_eq!(p.divv_rate[a], d);
            }
        }
    }
}
