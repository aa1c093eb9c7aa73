//! Particle data as structure-of-arrays. Particles are re-ordered by neighbour cell every step for
//! memory locality, so each carries a stable `id` that errors and outputs refer to.

use crate::domain::PeriodicBox;
use rayon::prelude::*;

/// Apply `$m!(field)` to every per-particle `f64` array (persistent and transient), so that
/// re-ordering and validation can never forget one.
macro_rules! for_each_f64_field {
    ($m:ident) => {
        $m!(m);
        $m!(x);
        $m!(y);
        $m!(z);
        $m!(vx);
        $m!(vy);
        $m!(vz);
        $m!(ax);
        $m!(ay);
        $m!(az);
        $m!(h);
        $m!(rho);
        $m!(omega);
        $m!(divv);
        $m!(divv_rate);
        $m!(curlx);
        $m!(curly);
        $m!(curlz);
        $m!(alpha);
        $m!(u);
        $m!(dudt);
        $m!(upred);
    };
}

/// Structure-of-arrays particle state.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Particles {
    /// Stable identity, unchanged by re-ordering.
    pub id: Vec<u32>,
    /// Mass.
    pub m: Vec<f64>,
    /// Position (wrapped into the box).
    pub x: Vec<f64>,
    /// Position.
    pub y: Vec<f64>,
    /// Position.
    pub z: Vec<f64>,
    /// Velocity.
    pub vx: Vec<f64>,
    /// Velocity.
    pub vy: Vec<f64>,
    /// Velocity.
    pub vz: Vec<f64>,
    /// Acceleration from the last force evaluation.
    pub ax: Vec<f64>,
    /// Acceleration.
    pub ay: Vec<f64>,
    /// Acceleration.
    pub az: Vec<f64>,
    /// Smoothing length, h = eta (m / rho)^(1/3).
    pub h: Vec<f64>,
    /// SPH density.
    pub rho: Vec<f64>,
    /// Grad-h correction Omega.
    pub omega: Vec<f64>,
    /// Velocity divergence from the density loop.
    pub divv: Vec<f64>,
    /// Its rate of change between the last two density evaluations (the h predictor's
    /// extrapolation to mid-step; 0 before the first step). Within a step, from the prediction
    /// to the density's store, it holds the div v the step started from.
    pub divv_rate: Vec<f64>,
    /// Velocity curl from the density loop.
    pub curlx: Vec<f64>,
    /// Velocity curl.
    pub curly: Vec<f64>,
    /// Velocity curl.
    pub curlz: Vec<f64>,
    /// Artificial-viscosity parameter per particle (empty in a simulation under the constant
    /// switch, whose alpha is the configuration's for every particle).
    pub alpha: Vec<f64>,
    /// Specific internal energy (adiabatic EOS only; zero otherwise).
    pub u: Vec<f64>,
    /// du/dt from the last force evaluation (adiabatic EOS only: a simulation of an isothermal
    /// gas holds it empty).
    pub dudt: Vec<f64>,
    /// Predicted internal energy (adiabatic EOS only: a simulation of an isothermal gas holds
    /// it empty).
    pub upred: Vec<f64>,
}

impl Particles {
    /// `n` particles at the origin, at rest, with zero mass.
    pub fn zeros(n: usize) -> Self {
        let mut p = Particles {
            id: (0..n as u32).collect(),
            ..Default::default()
        };
        macro_rules! alloc {
            ($f:ident) => {
                p.$f = vec![0.0; n];
            };
        }
        for_each_f64_field!(alloc);
        p
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.id.len()
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }

    /// Keep the predicted internal energy only where the EOS evolves u (`energy`), starting from
    /// u, and du/dt; an isothermal run, whose sound speed is a constant, holds no array for
    /// either (its du/dt is zero; the checkpoint writes the zeros).
    pub(crate) fn predict_u_only_if(&mut self, energy: bool) {
        if energy {
            self.upred.clone_from(&self.u);
            self.dudt.resize(self.len(), 0.0);
        } else {
            self.upred = Vec::new();
            self.dudt = Vec::new();
        }
    }

    /// Keep alpha per particle only where a switch evolves it (`evolves`), starting from `alpha`;
    /// the constant switch's is one number, the configuration's.
    pub(crate) fn alpha_only_if(&mut self, evolves: bool, alpha: f64) {
        if evolves {
            self.alpha.clear();
            self.alpha.resize(self.len(), alpha);
        } else {
            self.alpha = Vec::new();
        }
    }

    /// The alpha of particle `a`: its own, or `constant` where the run holds none.
    #[inline]
    pub(crate) fn alpha_of(&self, a: usize, constant: f64) -> f64 {
        self.alpha.get(a).copied().unwrap_or(constant)
    }

    /// Keep curl v only where the viscosity reads it (`needed`, see
    /// [`crate::config::Viscosity::needs_curl`]); the density solve then writes it before any
    /// use. Another run holds no arrays for it.
    pub(crate) fn curl_only_if(&mut self, needed: bool) {
        let n = self.len();
        for c in [&mut self.curlx, &mut self.curly, &mut self.curlz] {
            if needed {
                c.resize(n, 0.0);
            } else {
                *c = Vec::new();
            }
        }
    }

    /// Re-order every array so that new index `i` holds old index `order[i]` (an empty array,
    /// one the run does not need, stays empty), through `scratch` and, for the ids, `ids`
    /// (one per particle): the caller's buffers, so that no step allocates a copy.
    pub(crate) fn permute(&mut self, order: &[u32], scratch: &mut Vec<f64>, ids: &mut [u32]) {
        debug_assert_eq!(order.len(), self.len());
        // In parallel: a pure gather, the same result on any thread count; serial, it cost
        // about 5% of a step at 2 threads.
        let id = &self.id;
        ids.par_iter_mut()
            .zip(order.par_iter())
            .with_min_len(4096)
            .for_each(|(to, &o)| *to = id[o as usize]);
        self.id.copy_from_slice(ids);
        macro_rules! perm {
            ($f:ident) => {
                if !self.$f.is_empty() {
                    scratch.resize(order.len(), 0.0);
                    let src = &self.$f;
                    scratch
                        .par_iter_mut()
                        .zip(order.par_iter())
                        .with_min_len(4096)
                        .for_each(|(s, &o)| *s = src[o as usize]);
                    std::mem::swap(&mut self.$f, scratch);
                }
            };
        }
        for_each_f64_field!(perm);
    }

    /// Wrap every position into the box.
    pub fn wrap_positions(&mut self, domain: &PeriodicBox) {
        for v in &mut self.x {
            *v = domain.wrap(0, *v);
        }
        for v in &mut self.y {
            *v = domain.wrap(1, *v);
        }
        for v in &mut self.z {
            *v = domain.wrap(2, *v);
        }
    }

    /// Heap bytes of the arrays (at their capacity).
    pub fn heap_bytes(&self) -> usize {
        let mut bytes = crate::memory::held(&self.id);
        macro_rules! add {
            ($f:ident) => {
                bytes += crate::memory::held(&self.$f);
            };
        }
        for_each_f64_field!(add);
        bytes
    }

    /// Index of the particle with the given id (linear search; for tests and error reports).
    pub fn index_of(&self, id: u32) -> Option<usize> {
        self.id.iter().position(|&i| i == id)
    }
}
