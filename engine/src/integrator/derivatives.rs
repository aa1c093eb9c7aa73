//! The derivative evaluation of a step: sort and neighbour lists, the grad-h density solve (with
//! list rebuilds where h outgrew them), the Cullen & Dehnen alpha update, the force inputs, the SPH
//! force and the driving acceleration. Each phase is its own function, in that order.

use super::Simulation;
use crate::config::Switch;
use crate::density::{self, Status};
use crate::error::{EngineError, Result};
use crate::force::{self, AvParams};
use crate::kernel::Kernel;
use crate::pairs::record::Record;
use crate::timing::Stopwatch;
use crate::viscosity::{self, FlowRates};
use crate::with_kernel;
use rayon::prelude::*;

/// Relative margin of the search smoothing length over the predicted h: the lists stay valid while
/// no h grows by more than this within a step's density solve (else the solver asks for a
/// rebuild). With Phantom's first-order prediction from div v, decaying random boxes at nx 24
/// over one crossing time (Mach 0.3, 1, 3 and 10; 246-442 steps each) needed no rebuild even
/// with a 0.3% margin (the second-order one is closer still); 2% keeps a wide safety factor and
/// lists 8% fewer pairs than 5% did.
const SEARCH_MARGIN: f64 = 0.02;

/// Density passes (list builds) a step may take before a smoothing length that keeps outgrowing
/// its lists is an error.
const MAX_PASSES: u32 = 4;

/// How far a search may reach in the box: the minimum image holds within half the shortest side.
#[derive(Clone, Copy)]
struct Reach {
    /// Half the shortest side of the box.
    half_box: f64,
    /// The largest search smoothing length: its support stays just inside `half_box`, since
    /// searching further would alias images.
    hs_cap: f64,
}

impl Reach {
    fn of<K: Kernel>(sim: &Simulation) -> Reach {
        let half_box = 0.5 * sim.domain.min_side();
        Reach {
            half_box,
            hs_cap: half_box / K::RADIUS * (1.0 - 1e-12),
        }
    }
}

impl Simulation {
    /// Neighbours, density and forces at the current positions and predicted velocities.
    pub(super) fn derivatives(&mut self) -> Result<u32> {
        let mut sw = Stopwatch::start();
        self.derivatives_timed(&mut sw, 0.0)
    }

    /// `dt` is the step being completed (0 at start), for the switches evolved inside it.
    pub(super) fn derivatives_timed(&mut self, sw: &mut Stopwatch, dt: f64) -> Result<u32> {
        with_kernel!(self.config.kernel, K => self.derivatives_k::<K>(sw, dt))
    }

    /// The phases in order, monomorphised over the kernel; returns the density passes taken.
    fn derivatives_k<K: Kernel>(&mut self, sw: &mut Stopwatch, dt: f64) -> Result<u32> {
        let passes = self.density_passes::<K>(sw, dt)?;
        self.kick_half(dt);
        self.store_density(dt);
        // Cullen & Dehnen: alpha from D(div v)/Dt at the new positions, before the force uses
        // it (at t = 0, dt = 0 makes this alpha = max(alpha, alpha_loc), Phantom's start).
        if self.config.viscosity.switch == Switch::CullenDehnen {
            self.cullen_dehnen_alpha(dt);
            self.timings.density += sw.lap();
        }
        self.force_inputs();
        self.timings.other += sw.lap();
        self.sph_force::<K>();
        self.add_driving();
        self.timings.force += sw.lap();
        Ok(passes)
    }

    /// Lists and density solve until every h fits its lists: a particle whose h outgrew them
    /// gets the reach it asked for at the next pass, at most [`MAX_PASSES`] passes in all.
    fn density_passes<K: Kernel>(&mut self, sw: &mut Stopwatch, dt: f64) -> Result<u32> {
        let reach = Reach::of::<K>(self);
        let mut passes = 0;
        // Search smoothing lengths are computed after each sort from the predicted h and raised,
        // by particle id, only where the solver asked for more reach.
        let mut wanted: Option<Vec<(u32, f64)>> = None;
        loop {
            passes += 1;
            self.prepare_search::<K>(reach, wanted.take())?;
            self.timings.neighbours += sw.lap();
            self.solve_density::<K>(dt);
            self.timings.density += sw.lap();
            let retry = self.unconverged::<K>(reach)?;
            if retry.is_empty() {
                return Ok(passes);
            }
            if passes >= MAX_PASSES {
                let (id, h) = retry[0];
                return Err(EngineError::SmoothingLength {
                    step: self.step,
                    particle: id,
                    iterations: 0,
                    h,
                    residual: f64::NAN,
                });
            }
            wanted = Some(retry);
        }
    }

    /// Sort the particles into cells and make the search ready for lists at search lengths h (1 +
    /// margin), or the length a particle of `wanted` (by id) asked for (the density solve builds
    /// the lists, chunk by chunk); an error if some support already exceeds the minimum image.
    fn prepare_search<K: Kernel>(
        &mut self,
        reach: Reach,
        wanted: Option<Vec<(u32, f64)>>,
    ) -> Result<()> {
        let Reach { half_box, hs_cap } = reach;
        let domain = self.domain;
        let ws = &mut self.ws;
        let p = &mut self.particles;
        // Max is exact in any order: the same value on any thread count.
        let mut hmax: f64 =
            p.h.par_iter()
                .with_min_len(4096)
                .copied()
                .reduce(|| 0.0, f64::max);
        if let Some(w) = &wanted {
            for &(_, hw) in w {
                hmax = hmax.max(hw);
            }
        }
        let hs_max = (hmax * (1.0 + SEARCH_MARGIN)).min(hs_cap);
        if K::RADIUS * hmax > half_box {
            let a =
                p.h.iter()
                    .position(|&h| K::RADIUS * h > half_box)
                    .unwrap_or(0);
            return Err(EngineError::SupportTooLarge {
                step: self.step,
                particle: p.id[a],
                support: K::RADIUS * hmax,
                half_box,
            });
        }
        // The sort's scratch: the outputs' buffer and the solved h's array, neither live now.
        ws.force_current = false;
        (ws.search).sort_in(
            &domain,
            p,
            K::RADIUS * hs_max,
            &mut ws.outputs,
            &mut ws.h_solved,
        );
        let mut hs = ws.search.take_hs(p.len());
        hs.par_extend(
            p.h.par_iter()
                .with_min_len(4096)
                .map(|&h| (h * (1.0 + SEARCH_MARGIN)).min(hs_cap)),
        );
        if let Some(w) = wanted {
            // Particles whose h outgrew the lists get the search length they asked for.
            let mut by_id = w;
            by_id.sort_unstable_by_key(|&(id, _)| id);
            for (i, &id) in p.id.iter().enumerate() {
                if let Ok(k) = by_id.binary_search_by_key(&id, |&(id, _)| id) {
                    hs[i] = by_id[k].1.min(hs_cap);
                }
            }
        }
        ws.search.prepare(&domain, p, hs, K::RADIUS);
        Ok(())
    }

    /// The grad-h density solve on the current lists (Cullen & Dehnen's gradients are summed
    /// inside it, where each particle's neighbours are in cache), at the predicted velocities
    /// v + dt a of the step `dt` being completed (the velocities themselves at the first
    /// evaluation, dt = 0): `v` is still the step's starting velocity (see [`Self::kick_half`]).
    fn solve_density<K: Kernel>(&mut self, dt: f64) {
        let par = density::Params {
            eta: self.config.eta,
            tolerance: self.config.density.tolerance,
            max_iterations: self.config.density.max_iterations,
        };
        let ws = &mut self.ws;
        let p = &self.particles;
        // The density reads positions, velocities, 1 / h and masses from the pair records (their
        // other fields are filled once the density is known).
        ws.records.resize(p.len(), Record::default());
        // The predicted velocity only in the records: v + dt a, as a particle array held it
        // before (the same bits); at dt = 0 the velocity itself, exactly.
        let predict = |v: f64, a: f64| if dt > 0.0 { v + dt * a } else { v };
        ws.records.par_iter_mut().enumerate().for_each(|(a, f)| {
            f.x = p.x[a];
            f.y = p.y[a];
            f.z = p.z[a];
            f.vx = predict(p.vx[a], p.ax[a]);
            f.vy = predict(p.vy[a], p.ay[a]);
            f.vz = predict(p.vz[a], p.az[a]);
            // The predicted h's, for the pairwise first iteration (the force's come later).
            f.hinv = 1.0 / p.h[a];
            f.m = p.m[a];
        });
        let rates =
            (self.config.viscosity.switch == Switch::CullenDehnen).then_some(&mut ws.ddivv_dt);
        ws.h_solved.resize(p.len(), 0.0);
        ws.force_current = false;
        let p = &mut self.particles;
        let inputs = density::Inputs {
            h: &p.h,
            m: &p.m,
            a: [&p.ax, &p.ay, &p.az],
        };
        let out = density::Outputs {
            h: &mut ws.h_solved,
            rho: &mut p.rho,
            omega: &mut p.omega,
            divv: &mut p.divv,
            curl: (!p.curlx.is_empty()).then_some([&mut p.curlx, &mut p.curly, &mut p.curlz]),
        };
        ws.solved = density::solve::<K>(
            &inputs,
            &ws.records,
            &self.domain,
            &ws.search,
            par,
            out,
            &mut ws.upper,
            rates,
            &mut ws.outputs,
        );
    }

    /// The step's first half kick, v += dt/2 a with the step's starting acceleration, once the
    /// last density pass has packed the predicted velocities into the records (a pass sorts the
    /// particles, so every pass packs them again from v and a). Nothing at dt = 0.
    fn kick_half(&mut self, dt: f64) {
        if dt <= 0.0 {
            return;
        }
        let half = 0.5 * dt;
        let p = &mut self.particles;
        for (v, a) in [(&mut p.vx, &p.ax), (&mut p.vy, &p.ay), (&mut p.vz, &p.az)] {
            v.par_iter_mut()
                .zip(a.par_iter())
                .with_min_len(4096)
                .for_each(|(v, &a)| *v += half * a);
        }
    }

    /// The particles (id, h asked for) whose h outgrew their lists; an error for one that
    /// failed to converge or that would need more reach than the box allows.
    fn unconverged<K: Kernel>(&self, reach: Reach) -> Result<Vec<(u32, f64)>> {
        let (ws, p) = (&self.ws, &self.particles);
        let mut retry = Vec::new();
        for d in &ws.solved.unsettled {
            let a = d.index;
            match d.status {
                Status::Converged => {}
                Status::NeedsSearch(h) => {
                    if h > reach.hs_cap || ws.search.hs()[a] >= reach.hs_cap {
                        return Err(EngineError::SupportTooLarge {
                            step: self.step,
                            particle: p.id[a],
                            support: K::RADIUS * h,
                            half_box: reach.half_box,
                        });
                    }
                    retry.push((p.id[a], h));
                }
                Status::Failed { residual } => {
                    return Err(EngineError::SmoothingLength {
                        step: self.step,
                        particle: p.id[a],
                        iterations: d.iterations,
                        h: d.h,
                        residual,
                    })
                }
            }
        }
        Ok(retry)
    }

    /// The solved h into the particles (rho, Omega, div v and curl v are there already): the
    /// two arrays trade places, the predicted h becoming the next solve's scratch.
    fn store_density(&mut self, dt: f64) {
        std::mem::swap(&mut self.particles.h, &mut self.ws.h_solved);
        // The h predictor's rate of div v: the array held the step's starting div v (see
        // `predict_h`); none at the first evaluation (dt = 0), which has no earlier one.
        let p = &mut self.particles;
        p.divv_rate
            .par_iter_mut()
            .zip(p.divv.par_iter())
            .with_min_len(4096)
            .for_each(|(rate, &dv)| *rate = if dt > 0.0 { (dv - *rate) / dt } else { 0.0 });
    }

    /// Cullen & Dehnen's alpha update over `dt` from the gradients summed in the density solve:
    /// div v and curl v as the solve stored them in the particles, and D(div v)/Dt.
    fn cullen_dehnen_alpha(&mut self, dt: f64) {
        let visc = self.config.viscosity;
        let eos = self.config.eos;
        let rates = &self.ws.ddivv_dt;
        let energy = eos.evolves_energy();
        let p = &mut self.particles;
        let (divv, curl) = (&p.divv, [&p.curlx, &p.curly, &p.curlz]);
        p.alpha
            .par_iter_mut()
            .enumerate()
            .with_min_len(1024)
            .for_each(|(a, alpha)| {
                let cs = eos.sound_speed(if energy { p.upred[a] } else { 0.0 });
                let f = FlowRates {
                    divv: divv[a],
                    curl: [curl[0][a], curl[1][a], curl[2][a]],
                    ddivv_dt: rates[a],
                };
                *alpha = viscosity::cullen_dehnen(*alpha, &f, p.h[a], cs, dt, &visc);
            });
    }

    /// The per-particle factors of the force loop: pressure, sound speed, the (Balsara-limited)
    /// viscosity and beta, and 1/h, from the density just solved.
    fn force_inputs(&mut self) {
        let eos = self.config.eos;
        let energy = eos.evolves_energy();
        let balsara = self.config.viscosity.balsara;
        let alpha0 = self.config.viscosity.alpha;
        let beta = self.config.viscosity.beta;
        let beta_scales = self.config.viscosity.beta_scales_with_alpha;
        let p = &self.particles;
        // Positions, velocities and masses are in the records since the density solve.
        self.ws
            .records
            .par_iter_mut()
            .enumerate()
            .for_each(|(a, f)| {
                let u = if energy { p.upred[a] } else { 0.0 };
                let (pr, cs) = eos.pressure_and_cs(p.rho[a], u);
                let orho = 1.0 / (p.omega[a] * p.rho[a]);
                let limiter = if balsara {
                    viscosity::balsara(p.divv[a], [p.curlx[a], p.curly[a], p.curlz[a]], cs, p.h[a])
                } else {
                    1.0
                };
                let alpha = p.alpha_of(a, alpha0) * limiter;
                f.hinv = 1.0 / p.h[a];
                f.pfac = pr * orho / p.rho[a];
                f.qfac = orho;
                f.cs = cs;
                f.acs = alpha * cs;
                f.beta = if beta_scales { alpha * beta } else { beta };
                f.rho = p.rho[a];
            });
    }

    /// The SPH pair force (and du/dt under an evolved energy) into the particles' accelerations.
    fn sph_force<K: Kernel>(&mut self) {
        let visc = &self.config.viscosity;
        let energy = self.config.eos.evolves_energy();
        let av = AvParams {
            beta: visc.beta,
            energy,
            nu: visc.nu,
            bulk: visc.bulk,
        };
        let ws = &mut self.ws;
        let p = &mut self.particles;
        let out = ws.outputs.view::<force::ForceOut>(p.len());
        force::evaluate::<K>(&self.domain, &ws.search, &ws.upper, &ws.records, av, out);
        ws.force_current = true;
        let out: &[force::ForceOut] = out;
        (
            p.ax.par_iter_mut(),
            p.ay.par_iter_mut(),
            p.az.par_iter_mut(),
            out.par_iter(),
        )
            .into_par_iter()
            .for_each(|(ax, ay, az, f)| {
                *ax = f.a[0];
                *ay = f.a[1];
                *az = f.a[2];
            });
        if energy {
            p.dudt
                .par_iter_mut()
                .zip(out.par_iter())
                .for_each(|(v, f)| *v = f.dudt);
        }
    }

    /// The driving acceleration at the new positions, added to the SPH force (Phantom writes it
    /// into the acceleration before the SPH forces; the sum is the same). Kept in the workspace
    /// for the driving power. Nothing without driving.
    fn add_driving(&mut self) {
        let Some(d) = &self.driving else {
            return;
        };
        let size = self.domain.size;
        let ws = &mut self.ws;
        let p = &mut self.particles;
        let (x, y, z) = (&p.x, &p.y, &p.z);
        ws.drive.resize(p.len(), [0.0; 3]);
        // Chunks are a multiple of the lanes, so the batches (and the values) do not depend
        // on the thread count.
        const BLOCK: usize = 64 * crate::driving::LANES;
        ws.drive
            .par_chunks_mut(BLOCK)
            .enumerate()
            .for_each(|(c, out)| {
                let r = c * BLOCK..c * BLOCK + out.len();
                d.accelerations(&x[r.clone()], &y[r.clone()], &z[r], size, out);
            });
        let drive = &ws.drive;
        p.ax.par_iter_mut()
            .zip(p.ay.par_iter_mut().zip(p.az.par_iter_mut()))
            .enumerate()
            .for_each(|(a, (ax, (ay, az)))| {
                *ax += drive[a][0];
                *ay += drive[a][1];
                *az += drive[a][2];
            });
    }
}
