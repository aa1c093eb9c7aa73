//! A study's results as read back from the cache: one [`PointResult`] per complete point, what
//! every output format (CSV, markdown, plots, MCAP) is written from.

use reynolds_cache::{Key, Store};
use reynolds_engine::analysis::AveragedSpectrum;

use super::conservation::{self, Conservation};
use super::ResultsError;
use crate::entries::particles::Snapshot;
use crate::entries::reynolds::ReynoldsOut;
use crate::entries::spectra;
use crate::graph::Spec;
use crate::graph::{Graph, PointTasks};
use crate::initial::sound_speed;
use crate::shear_wave::{self, Decay};
use crate::study::Field;
use crate::study::VelocityField;
use crate::{sod_tube, sound_wave};
use petgraph::graph::NodeIndex;

/// A complete point's results.
pub struct PointResult<'g> {
    /// Its tasks (and its point).
    pub tasks: &'g PointTasks,
    /// Its reynolds entry's key (the summary's `key` column).
    pub key: Key,
    /// Its summary values.
    pub reynolds: ReynoldsOut,
    /// Wall seconds of its tasks.
    pub wall_seconds: f64,
    /// CPU seconds, where every task recorded them (a store shared with an older build may
    /// hold entries without).
    pub cpu_seconds: Option<f64>,
    /// Its time-averaged spectra that are cached, per field (read only when asked for).
    pub averages: Vec<(Field, AveragedSpectrum)>,
    /// What its simulation conserved (`None` where a segment is no longer cached).
    pub conservation: Option<Conservation>,
    /// A shear wave's decay (`None` for other runs, or where a segment is no longer cached).
    pub shear: Option<Decay>,
    /// A sound wave's measured speed (`None` for other runs, or where a segment is gone).
    pub sound: Option<f64>,
    /// A Sod tube's plateau density at its last snapshot, measured and exact (`None` for other
    /// runs, or where no particle lies in the plateau).
    pub plateau: Option<(f64, f64)>,
}

/// The last analysed snapshot of `pt`: its time, node and particles (`None` without one, or
/// where it is not cached).
pub fn last_snapshot(
    graph: &Graph,
    store: &Store,
    pt: &PointTasks,
) -> Result<Option<(f64, NodeIndex, Snapshot)>, ResultsError> {
    let last = pt
        .spectra
        .iter()
        .filter_map(|&(snap, _, _)| match &graph.dag[snap].spec {
            Spec::Snapshot { t, .. } => Some((*t, snap)),
            _ => None,
        })
        .max_by(|a, b| a.0.total_cmp(&b.0));
    let Some((t, snap)) = last else {
        return Ok(None);
    };
    let Some(entry) = store.get(&graph.dag[snap].key)? else {
        return Ok(None);
    };
    Ok(Some((t, snap, Snapshot::read(&entry)?)))
}

/// A Sod-tube point's plateau density at its last snapshot, measured and exact.
fn plateau(
    graph: &Graph,
    store: &Store,
    pt: &PointTasks,
) -> Result<Option<(f64, f64)>, ResultsError> {
    let init = &pt.point.base.initial;
    if init.field != VelocityField::SodTube {
        return Ok(None);
    }
    let Some((t, _, snap)) = last_snapshot(graph, store, pt)? else {
        return Ok(None);
    };
    let ratio = init.density_ratio.unwrap_or(sod_tube::DEFAULT_RATIO);
    let exact = sod_tube::exact(ratio, sound_speed(&pt.point.engine.eos));
    let s = snap.sph();
    Ok(sod_tube::plateau(s.x, s.h, s.rho, &exact, t, 1.0).map(|m| (m, exact.rho)))
}

/// The complete points of `graph` (with their spectra when `spectra`), and how many are not.
pub fn collect<'g>(
    graph: &'g Graph,
    store: &Store,
    spectra: bool,
) -> Result<(Vec<PointResult<'g>>, usize), ResultsError> {
    let (mut rows, mut incomplete) = (Vec::new(), 0);
    for pt in &graph.points {
        let key = graph.dag[pt.reynolds].key;
        let Some(entry) = store.get(&key)? else {
            incomplete += 1;
            continue;
        };
        let reynolds = ReynoldsOut::read(&entry)?;
        let (mut wall_seconds, mut cpu_seconds) = (0.0, Some(0.0));
        for &m in &pt.members {
            if let Some(e) = store.get(&graph.dag[m].key)? {
                wall_seconds += e.manifest().wall_seconds;
                cpu_seconds = cpu_seconds
                    .zip(e.manifest().cpu_seconds)
                    .map(|(a, b)| a + b);
            }
        }
        let mut averages = Vec::new();
        for &(field, a) in pt.averages.iter().filter(|_| spectra) {
            if let Some(e) = store.get(&graph.dag[a].key)? {
                averages.push((field, spectra::read_average(&e)?));
            }
        }
        let log = conservation::point_log(graph, store, pt)?;
        let log = log.as_deref();
        rows.push(PointResult {
            tasks: pt,
            key,
            reynolds,
            wall_seconds,
            cpu_seconds,
            averages,
            conservation: log.and_then(|l| conservation::of_point(pt, l)),
            shear: log.and_then(|l| shear_wave::decay(l, 1.0)),
            sound: log.and_then(|l| sound_wave::speed(l, 1.0)),
            plateau: plateau(graph, store, pt)?,
        });
    }
    Ok((rows, incomplete))
}
