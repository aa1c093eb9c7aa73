//! The derivative evaluation of a step: sort and neighbour lists, the grad-h density solve (with
//! list rebuilds where h outgrew them), the Cullen & Dehnen alpha update, the force inputs, the SPH
//! force and the driving acceleration.

use super::Simulation;
use crate::config::Switch;
use crate::density::{self, Status};
use crate::error::{EngineError, Result};
use crate::force::{self, AvParams, ForceIn};
use crate::kernel::Kernel;
use crate::timing::Stopwatch;
use crate::viscosity;
use crate::with_kernel;
use rayon::prelude::*;

/// Relative margin of the search smoothing length over the predicted h: the lists stay valid while
/// no h grows by more than this within a step's density solve (else the solver asks for a
/// rebuild). The prediction from div v is first-order accurate: decaying random boxes at nx 24
/// over one crossing time (Mach 0.3, 1, 3 and 10; 246-442 steps each) needed no rebuild even
/// with a 0.3% margin; 2% keeps a wide safety factor and lists 8% fewer pairs than 5% did.
const SEARCH_MARGIN: f64 = 0.02;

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

    fn derivatives_k<K: Kernel>(&mut self, sw: &mut Stopwatch, dt: f64) -> Result<u32> {
        let domain = self.domain;
        let half_box = 0.5 * domain.min_side();
        // The largest support the minimum image allows: searching further would alias images.
        let hs_cap = half_box / K::RADIUS * (1.0 - 1e-12);
        let par = density::Params {
            eta: self.config.eta,
            tolerance: self.config.density.tolerance,
            max_iterations: self.config.density.max_iterations,
        };
        let ws = &mut self.ws;
        let p = &mut self.particles;
        let mut passes = 0;
        // Search smoothing lengths are computed after each sort from the predicted h and raised,
        // by particle id, only where the solver asked for more reach.
        let mut wanted: Option<Vec<(u32, f64)>> = None;
        loop {
            passes += 1;
            let mut hmax: f64 = 0.0;
            for &h in &p.h {
                hmax = hmax.max(h);
            }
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
            ws.search.sort(&domain, p, K::RADIUS * hs_max);
            ws.hs.clear();
            ws.hs
                .extend(p.h.iter().map(|&h| (h * (1.0 + SEARCH_MARGIN)).min(hs_cap)));
            if let Some(w) = wanted.take() {
                // Particles whose h outgrew the lists get the search length they asked for.
                let mut by_id = w;
                by_id.sort_unstable_by_key(|&(id, _)| id);
                for (i, &id) in p.id.iter().enumerate() {
                    if let Ok(k) = by_id.binary_search_by_key(&id, |&(id, _)| id) {
                        ws.hs[i] = by_id[k].1.min(hs_cap);
                    }
                }
            }
            ws.search.build(&domain, p, &ws.hs, K::RADIUS);
            self.timings.neighbours += sw.lap();
            // Cullen & Dehnen's gradients are summed inside the solve, where each particle's
            // neighbours are in cache.
            // The density reads positions, velocities and masses from the force records (their
            // other fields are filled once the density is known).
            ws.force_in.resize(p.len(), ForceIn::default());
            ws.force_in.par_iter_mut().enumerate().for_each(|(a, f)| {
                f.x = p.x[a];
                f.y = p.y[a];
                f.z = p.z[a];
                f.vx = p.vpx[a];
                f.vy = p.vpy[a];
                f.vz = p.vpz[a];
                f.m = p.m[a];
            });
            let grads =
                (self.config.viscosity.switch == Switch::CullenDehnen).then_some(&mut ws.gradients);
            density::solve::<K>(
                p,
                &ws.force_in,
                &domain,
                &ws.search,
                &ws.hs,
                par,
                &mut ws.density,
                grads,
            );
            self.timings.density += sw.lap();
            let mut retry = Vec::new();
            for (a, d) in ws.density.iter().enumerate() {
                match d.status {
                    Status::Converged => {}
                    Status::NeedsSearch(h) => {
                        if h > hs_cap || ws.hs[a] >= hs_cap {
                            return Err(EngineError::SupportTooLarge {
                                step: self.step,
                                particle: p.id[a],
                                support: K::RADIUS * h,
                                half_box,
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
            if retry.is_empty() {
                break;
            }
            if passes >= 4 {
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
        // Store density results: one pass over the solver's output.
        (
            p.h.par_iter_mut(),
            p.rho.par_iter_mut(),
            p.omega.par_iter_mut(),
            p.divv.par_iter_mut(),
            p.curlx.par_iter_mut(),
            p.curly.par_iter_mut(),
            p.curlz.par_iter_mut(),
            ws.density.par_iter(),
        )
            .into_par_iter()
            .for_each(|(h, rho, omega, divv, cx, cy, cz, d)| {
                *h = d.h;
                *rho = d.rho;
                *omega = d.omega;
                *divv = d.divv;
                *cx = d.curl[0];
                *cy = d.curl[1];
                *cz = d.curl[2];
            });
        // Cullen & Dehnen: alpha from D(div v)/Dt at the new positions, before the force uses
        // it (at t = 0, dt = 0 makes this alpha = max(alpha, alpha_loc), Phantom's start).
        let visc = self.config.viscosity;
        if visc.switch == Switch::CullenDehnen {
            let eos = self.config.eos;
            let grads = &ws.gradients;
            p.alpha
                .par_iter_mut()
                .enumerate()
                .with_min_len(1024)
                .for_each(|(a, alpha)| {
                    let cs = eos.sound_speed(p.upred[a]);
                    *alpha = viscosity::cullen_dehnen(*alpha, &grads[a], p.h[a], cs, dt, &visc);
                });
            self.timings.density += sw.lap();
        }
        // Force inputs.
        let eos = self.config.eos;
        let energy = eos.evolves_energy();
        let balsara = self.config.viscosity.balsara;
        let beta = self.config.viscosity.beta;
        let beta_scales = self.config.viscosity.beta_scales_with_alpha;
        // Positions, velocities and masses are in the records since the density solve.
        ws.force_in.par_iter_mut().enumerate().for_each(|(a, f)| {
            let u = if energy { p.upred[a] } else { 0.0 };
            let (pr, cs) = eos.pressure_and_cs(p.rho[a], u);
            let orho = 1.0 / (p.omega[a] * p.rho[a]);
            let limiter = if balsara {
                viscosity::balsara(p.divv[a], [p.curlx[a], p.curly[a], p.curlz[a]], cs, p.h[a])
            } else {
                1.0
            };
            let alpha = p.alpha[a] * limiter;
            f.hinv = 1.0 / p.h[a];
            f.pfac = pr * orho / p.rho[a];
            f.qfac = orho;
            f.cs = cs;
            f.acs = alpha * cs;
            f.beta = if beta_scales { alpha * beta } else { beta };
            f.rho = p.rho[a];
        });
        self.timings.other += sw.lap();
        let av = AvParams {
            beta,
            energy,
            nu: self.config.viscosity.nu,
            bulk: self.config.viscosity.bulk,
        };
        force::evaluate::<K>(&domain, &ws.search, &ws.force_in, av, &mut ws.force);
        (
            p.ax.par_iter_mut(),
            p.ay.par_iter_mut(),
            p.az.par_iter_mut(),
            ws.force.par_iter(),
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
                .zip(ws.force.par_iter())
                .for_each(|(v, f)| *v = f.dudt);
        }
        if let Some(d) = &self.driving {
            // The driving acceleration at the new positions, added to the SPH force (Phantom
            // writes it into the acceleration before the SPH forces; the sum is the same).
            let size = domain.size;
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
        self.timings.force += sw.lap();
        Ok(passes)
    }
}
