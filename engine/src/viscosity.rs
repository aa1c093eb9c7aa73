//! Viscosity switches: how the per-particle alpha of the artificial viscosity evolves, and the
//! Balsara (1995) shear limiter. Only the switch a configuration names runs.

use crate::config::{Eos, Switch, Viscosity};
use crate::gradients::Gradients;
use crate::particles::Particles;
use rayon::prelude::*;

/// Advance every particle's alpha over `dt` with the configured switch, from the velocity
/// divergence of the last density evaluation (Phantom does this once per step, before the force).
pub(crate) fn evolve(v: &Viscosity, eos: &Eos, p: &mut Particles, dt: f64) {
    match v.switch {
        Switch::Constant | Switch::CullenDehnen => {}
        Switch::MorrisMonaghan => {
            p.alpha
                .par_iter_mut()
                .zip(p.divv.par_iter())
                .zip(p.h.par_iter().zip(p.u.par_iter()))
                .with_min_len(4096)
                .for_each(|((alpha, &divv), (&h, &u))| {
                    *alpha = morris_monaghan(*alpha, divv, h, eos.sound_speed(u), dt, v);
                });
        }
    }
}

/// One implicit step of Morris & Monaghan (1997) in Phantom's form:
/// alpha' = min[(alpha + dt (S + alpha_min / tau)) / (1 + dt / tau), alpha_max],
/// S = max(-div v, 0), 1/tau = sigma cs / h (sigma = `v.decay`). Implicit in the decay, so stable
/// for any dt.
#[inline]
pub fn morris_monaghan(alpha: f64, divv: f64, h: f64, cs: f64, dt: f64, v: &Viscosity) -> f64 {
    let rate = v.decay * cs / h;
    let source = (-divv).max(0.0);
    ((alpha + dt * (source + v.alpha_min * rate)) / (1.0 + dt * rate)).min(v.alpha_max)
}

/// What the Cullen & Dehnen switch reads of a particle's flow: div v, curl v and D(div v)/Dt
/// (from the matrix-corrected gradients, [`Gradients`]). The step keeps only these, not the
/// gradients (24 f64 a particle fewer): div v and curl v are in the particles already.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FlowRates {
    /// div v.
    pub divv: f64,
    /// curl v.
    pub curl: [f64; 3],
    /// D(div v)/Dt.
    pub ddivv_dt: f64,
}

impl From<&Gradients> for FlowRates {
    fn from(g: &Gradients) -> FlowRates {
        FlowRates {
            divv: g.divv(),
            curl: g.curl(),
            ddivv_dt: g.ddivv_dt(),
        }
    }
}

/// Cullen & Dehnen (2010) as Phantom implements it (`get_alphaloc`, `xi_limiter`): the local
/// target alpha_loc = clamp(10 h^2 xi max(-D(div v)/Dt, 0) / cs^2, alpha_min, alpha_max) with the
/// shear limiter xi = max(-div v, 0)^2 / (max(-div v, 0)^2 + |curl v|^2); alpha jumps up to
/// alpha_loc and otherwise decays towards it, implicitly, over tau = h / (sigma cs).
pub fn cullen_dehnen(alpha: f64, f: &FlowRates, h: f64, cs: f64, dt: f64, v: &Viscosity) -> f64 {
    let alpha_loc = cullen_dehnen_local(f, h, cs, v);
    if alpha < alpha_loc {
        alpha_loc
    } else {
        let rate = v.decay * cs / h;
        (alpha + dt * alpha_loc * rate) / (1.0 + dt * rate)
    }
}

/// The target alpha_loc of [`cullen_dehnen`].
pub fn cullen_dehnen_local(f: &FlowRates, h: f64, cs: f64, v: &Viscosity) -> f64 {
    let conv = (-f.divv).max(0.0);
    let curl = f.curl;
    let curl2 = curl[0] * curl[0] + curl[1] * curl[1] + curl[2] * curl[2];
    let xi = if conv * conv + curl2 > 0.0 {
        conv * conv / (conv * conv + curl2)
    } else {
        0.0
    };
    let source = (-f.ddivv_dt).max(0.0);
    (10.0 * h * h * xi * source / (cs * cs))
        .min(v.alpha_max)
        .max(v.alpha_min)
}

/// Balsara (1995) factor |div v| / (|div v| + |curl v| + 1e-4 cs/h): near 1 in compression,
/// near 0 in shear. The 1e-4 cs/h keeps it finite in a flow at rest.
#[inline]
pub fn balsara(divv: f64, curl: [f64; 3], cs: f64, h: f64) -> f64 {
    let d = divv.abs();
    let c = (curl[0] * curl[0] + curl[1] * curl[1] + curl[2] * curl[2]).sqrt();
    d / (d + c + 1e-4 * cs / h)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn morris_monaghan_steady_state_and_cap() {
        // Repeated steps converge to the fixed point alpha = (alpha_min/tau + S)/(1/tau).
        let (h, cs, dt) = (0.05, 1.0, 0.01);
        let v = Viscosity::default(); // alpha_min 0.05, alpha_max 1, decay 0.1
        let tau = h / (0.1 * cs);
        let mut a = 0.05;
        for _ in 0..20_000 {
            a = morris_monaghan(a, -0.3, h, cs, dt, &v);
        }
        assert!((a - (0.05 + 0.3 * tau)).abs() < 1e-12, "alpha = {a}");
        // Strong compression saturates at alpha_max; expansion is no source.
        assert_eq!(morris_monaghan(0.9, -1e3, h, cs, dt, &v), 1.0);
        assert!(morris_monaghan(0.5, 10.0, h, cs, dt, &v) < 0.5);
    }

    #[test]
    fn balsara_separates_compression_from_shear() {
        assert!(balsara(-1.0, [0.0; 3], 1.0, 0.01) > 0.99);
        assert!(balsara(0.0, [0.0, 0.0, 1.0], 1.0, 0.01) == 0.0);
        // Equal divergence and curl: 1 / (2 + 1e-4 cs / h).
        assert!((balsara(-1.0, [0.0, 1.0, 0.0], 1.0, 0.01) - 1.0 / 2.01).abs() < 1e-12);
    }
}
