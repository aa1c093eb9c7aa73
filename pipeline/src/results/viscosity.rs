//! The viscosity a shear-wave point measured (docs/physics.md 9.2), as summary.csv and
//! report.md give it: the wave's decay, less that of its baseline twin where the study has one,
//! over alpha cs h.
//!
//! The baseline twin is the point that differs only by having no viscosity to measure (constant
//! alpha 0, no explicit viscosity; the same initial conditions, kernel, beta and times). What it
//! decays by is not the viscosity under study: the glass's noise scattering the wave into other
//! modes, and the signal velocity's beta term (~ beta (v_ab . e)^2, independent of alpha, so it
//! adds to the alpha term and cancels in the difference). The engine's own test subtracts the
//! same run (engine/tests/shear_viscosity.rs).

use reynolds_engine::{EngineConfig, Switch};

use super::rows::PointResult;
use crate::graph::{Graph, PointTasks, Source, Spec};
use crate::initial::sound_speed;
use crate::shear_wave::Decay;

/// One shear-wave point's viscosity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measured {
    /// The fitted decay.
    pub decay: Decay,
    /// The baseline twin's nu (rate / k^2), if the study has the twin.
    pub baseline: Option<f64>,
    /// decay.nu less the baseline's (decay.nu without a twin).
    pub nu: f64,
    /// nu / (alpha cs h) with the point's constant alpha, the mean h of its run and its initial
    /// sound speed; `None` at alpha 0 or with a switch (no one alpha).
    pub coefficient: Option<f64>,
}

/// A point's constant alpha: the constant switch's, or a switch whose floor is its ceiling.
pub fn constant_alpha(p: &crate::study::Point) -> Option<f64> {
    let v = &p.engine.viscosity;
    (p.switch == Switch::Constant || v.alpha_min == v.alpha_max).then_some(v.alpha_max)
}

/// The key of the initial conditions a point's first segment starts from.
fn initial_key(graph: &Graph, pt: &PointTasks) -> Option<reynolds_cache::Key> {
    let first = *pt.segments.first()?;
    match graph.dag[first].spec {
        Spec::Simulate {
            from: Source::Initial(ic),
            ..
        } => Some(graph.dag[ic].key),
        _ => None,
    }
}

/// The configuration with nothing to measure: constant alpha 0, no explicit viscosity.
fn without_viscosity(e: &EngineConfig) -> EngineConfig {
    let mut e = *e;
    let v = &mut e.viscosity;
    v.switch = Switch::Constant;
    (v.alpha, v.nu, v.bulk) = (0.0, 0.0, 0.0);
    e.normalised()
}

/// Per row (in order), its viscosity if it is a shear-wave point.
pub fn of_rows(graph: &Graph, rows: &[PointResult<'_>]) -> Vec<Option<Measured>> {
    let ics: Vec<_> = rows.iter().map(|r| initial_key(graph, r.tasks)).collect();
    let is_baseline = |j: usize| {
        let e = &rows[j].tasks.point.engine;
        without_viscosity(e) == *e
    };
    rows.iter()
        .enumerate()
        .map(|(i, row)| {
            let decay = row.shear?;
            let p = &row.tasks.point;
            let off = without_viscosity(&p.engine);
            let twin = (0..rows.len()).find(|&j| {
                let q = &rows[j].tasks.point;
                is_baseline(j)
                    && rows[j].shear.is_some()
                    && ics[j].is_some()
                    && ics[j] == ics[i]
                    && q.engine == off
                    && q.segments == p.segments
            });
            let baseline = twin.and_then(|j| rows[j].shear).map(|d| d.nu);
            let nu = decay.nu - baseline.unwrap_or(0.0);
            let cs = sound_speed(&p.engine.eos);
            let coefficient = constant_alpha(p)
                .filter(|&a| a > 0.0)
                .map(|a| nu / (a * cs * decay.h_mean));
            Some(Measured {
                decay,
                baseline,
                nu,
                coefficient,
            })
        })
        .collect()
}

/// report.md's section on the measured viscosities (empty without shear-wave points): the
/// coefficient nu / (alpha cs h) per kernel, resolution and alpha against the paper's 1/10 and
/// the approaching-pairs prediction, then the explicit viscosities against the value set.
pub fn section(rows: &[PointResult<'_>], measured: &[Option<Measured>]) -> String {
    use std::fmt::Write as _;
    let all: Vec<(&PointResult<'_>, &Measured)> = rows
        .iter()
        .zip(measured)
        .filter_map(|(r, m)| Some((r, m.as_ref()?)))
        .collect();
    if all.is_empty() {
        return String::new();
    }
    let mut md = String::from(
        "## Viscosity from the shear wave\n\n\
         nu from the viscous rate of the wave v_y = A sin(2 pi x) (nu = rate / (2 pi)^2; the \
         rate fitted together with the arrangement's rigidity, as a damped oscillator), less \
         that of the same run at alpha 0 where the study has it (its column: the glass's noise \
         and the beta term), over alpha cs h (h the run's mean). Prediction: the \
         approaching-pairs limit 0.05 av_factor of the kernel (docs/physics.md 3.3); Price \
         (2012) Eq. 3 assumes 1/10.\n\n\
         | kernel | lattice | nx | alpha | nu (alpha 0) | nu measured | nu / (alpha cs h) \
         | predicted | measured / predicted | measured / (1/10) |\n\
         |---|---|---|---|---|---|---|---|---|---|\n",
    );
    let sci = |v: Option<f64>| v.map_or("-".to_owned(), |v| format!("{v:.3e}"));
    for (r, m) in &all {
        let (p, Some(c)) = (&r.tasks.point, m.coefficient) else {
            continue;
        };
        let predicted = crate::shear_wave::predicted_coefficient(p.engine.kernel);
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {:.3e} | {c:.4} | {predicted:.4} | {:.3} | {:.3} |",
            p.engine.kernel,
            lattice(p),
            p.base.resolution,
            p.engine.viscosity.alpha,
            sci(m.baseline),
            m.nu,
            c / predicted,
            c / crate::shear_wave::PAPER_COEFFICIENT,
        );
    }
    let explicit: Vec<_> = all
        .iter()
        .filter(|(r, _)| r.tasks.point.engine.viscosity.nu > 0.0)
        .collect();
    if !explicit.is_empty() {
        md.push_str(
            "\nExplicit Navier-Stokes viscosity (the measured nu against the one set):\n\n\
             | kernel | lattice | nx | alpha | nu set | nu (alpha 0) | nu measured \
             | measured / set |\n|---|---|---|---|---|---|---|---|\n",
        );
        for (r, m) in explicit {
            let p = &r.tasks.point;
            let set = p.engine.viscosity.nu;
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {set} | {} | {:.3e} | {:.3} |",
                p.engine.kernel,
                lattice(p),
                p.base.resolution,
                p.engine.viscosity.alpha,
                sci(m.baseline),
                m.nu,
                m.nu / set,
            );
        }
    }
    md.push('\n');
    md
}

/// The point's particle arrangement as the study names it.
fn lattice(p: &crate::study::Point) -> &'static str {
    match p.base.lattice {
        crate::initial::Lattice::Cubic => "cubic",
        crate::initial::Lattice::ClosePacked => "close-packed",
        crate::initial::Lattice::Glass => "glass",
    }
}
