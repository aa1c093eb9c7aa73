//! The cost model of a simulation segment: how many steps it takes (a timestep model) and what a
//! step costs (a fixed part plus a part per particle). `plan`'s estimate uses both; each
//! simulate entry records the model's steps beside the real ones so the estimate calibrates.

use reynolds_engine::EngineConfig;

use crate::initial;

/// A simulation segment as the cost model sees it.
#[derive(Debug, Clone, Copy)]
pub struct SegmentCost {
    /// Particles per side.
    pub nx: usize,
    /// Initial rms Mach number.
    pub mach: f64,
    /// Start time (the previous segment's end).
    pub t_start: f64,
}

/// Steps the model expects for a segment: the Courant limit dt = C h / v_sig with h = eta / nx and
/// a signal speed of cs (1 + 2 M) (sound plus beta times the approach speed).
pub fn model_steps(engine: &EngineConfig, c: &SegmentCost, t_end: f64) -> f64 {
    let cs = initial::sound_speed(&engine.eos);
    let h = engine.eta / c.nx as f64;
    let dt = engine.timestep.courant * h / (cs * (1.0 + 2.0 * c.mach));
    ((t_end - c.t_start) / dt).max(1.0)
}

/// CPU seconds of a step of an n-particle box: a fixed part (the sort, the serial bookkeeping,
/// thread hand-offs) plus a part per particle. One rate per particle-step would make small boxes
/// look as cheap as large ones, or large ones as dear as small ones.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Speed {
    /// CPU seconds per step whatever the size.
    pub per_step: f64,
    /// CPU seconds per particle-step.
    pub per_particle_step: f64,
}

impl Speed {
    /// CPU seconds of `steps` steps of `particles` particles.
    pub fn seconds(&self, particles: f64, steps: f64) -> f64 {
        steps * (self.per_step + particles * self.per_particle_step)
    }

    /// Least squares in relative error through samples (particles, steps, CPU seconds): minimises
    /// sum (predicted / measured - 1)^2. With one box size (or a fit that would make a part
    /// negative) all the cost goes per particle-step.
    pub fn fit(samples: &[(f64, f64, f64)]) -> Option<Speed> {
        let (mut uu, mut uv, mut vv, mut u1, mut v1) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for &(n, steps, secs) in samples.iter().filter(|s| s.2 > 0.0 && s.1 > 0.0) {
            let (u, v) = (steps / secs, steps * n / secs);
            uu += u * u;
            uv += u * v;
            vv += v * v;
            u1 += u;
            v1 += v;
        }
        if vv <= 0.0 {
            return None;
        }
        let det = uu * vv - uv * uv;
        if det > 1e-9 * uu * vv {
            let a = (u1 * vv - v1 * uv) / det;
            let b = (v1 * uu - u1 * uv) / det;
            if a >= 0.0 && b > 0.0 {
                return Some(Speed {
                    per_step: a,
                    per_particle_step: b,
                });
            }
        }
        Some(Speed {
            per_step: 0.0,
            per_particle_step: v1 / vv,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The fit recovers a per-step and a per-particle cost from exact samples at two sizes, and
    /// puts everything per particle-step when there is only one size.
    #[test]
    fn speed_fit_recovers_both_parts() {
        let truth = Speed {
            per_step: 2e-3,
            per_particle_step: 3e-6,
        };
        let samples: Vec<_> = [(512.0, 40.0), (4096.0, 80.0), (32768.0, 160.0)]
            .iter()
            .map(|&(n, s)| (n, s, truth.seconds(n, s)))
            .collect();
        let fit = Speed::fit(&samples).unwrap();
        assert!(
            (fit.per_step / truth.per_step - 1.0).abs() < 1e-9,
            "{fit:?}"
        );
        assert!((fit.per_particle_step / truth.per_particle_step - 1.0).abs() < 1e-9);

        let one = Speed::fit(&[(4096.0, 10.0, 0.2), (4096.0, 20.0, 0.4)]).unwrap();
        assert_eq!(one.per_step, 0.0);
        assert!((one.seconds(4096.0, 10.0) - 0.2).abs() < 1e-12, "{one:?}");
        assert!(Speed::fit(&[]).is_none());
    }
}
