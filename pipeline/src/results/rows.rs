//! A study's results as read back from the cache: one [`PointResult`] per complete point, what
//! every output format (CSV, markdown, plots, MCAP) is written from.

use reynolds_cache::{Key, Store};
use reynolds_engine::analysis::AveragedSpectrum;

use super::conservation::{self, Conservation};
use super::ResultsError;
use crate::entries::reynolds::ReynoldsOut;
use crate::entries::spectra;
use crate::graph::{Graph, PointTasks};
use crate::shear_wave::{self, Decay};
use crate::sound_wave;
use crate::study::Field;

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
        });
    }
    Ok((rows, incomplete))
}
