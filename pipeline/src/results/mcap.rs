//! `points/<point>/simulation.mcap`: `/diagnostics` from every step the point's simulation
//! segments logged, `/spectrum` per analysed snapshot and field (log time = simulated time
//! t x 1e9 ns); the messages as `mcap_log`'s schemas describe them.

use std::path::Path;

use reynolds_cache::{Key, Store};
use serde::Serialize;

use super::ResultsError;
use crate::entries::spectra;
use crate::entries::steps::StepLog;
use crate::graph::{Graph, PointTasks};
use crate::mcap_log::{self, McapFile, DIAGNOSTICS_SCHEMA, SPECTRUM_SCHEMA};

/// A `/diagnostics` message: the step's log and the energy budget.
#[derive(Serialize)]
struct DiagnosticsMessage<'a> {
    #[serde(flatten)]
    step: &'a StepLog,
    /// Work of the driving since t = 0.
    energy_injected: f64,
    /// What the driving put in and the box no longer holds.
    energy_dissipated: f64,
}

/// A `/spectrum` message.
#[derive(Serialize)]
struct SpectrumMessage<'a> {
    t: f64,
    field: &'static str,
    k: &'a [f64],
    #[serde(rename = "E")]
    e: &'a [f64],
    modes: &'a [u64],
}

/// Write `<dir>/simulation.mcap` of the point `pt` from its cached entries.
pub fn simulation(
    graph: &Graph,
    store: &Store,
    pt: &PointTasks,
    dir: &Path,
) -> Result<(), ResultsError> {
    let entry = |key: Key| {
        store.get(&key)?.ok_or_else(|| ResultsError::Entry {
            key: key.to_hex(),
            why: "not in the cache".into(),
        })
    };
    let mut file = McapFile::create(&dir.join("simulation.mcap"))?;
    let diag = file.channel("/diagnostics", "reynolds.Diagnostics", DIAGNOSTICS_SCHEMA)?;
    let spec = file.channel("/spectrum", "reynolds.Spectrum", SPECTRUM_SCHEMA)?;
    let mut messages = Vec::new();
    let mut e0 = None;
    for &seg in &pt.segments {
        for step in StepLog::read_log(&entry(graph.dag[seg].key)?)? {
            let total = step.kinetic_energy + step.internal_energy;
            let e0 = *e0.get_or_insert(total);
            let message = DiagnosticsMessage {
                step: &step,
                energy_injected: step.driving_work,
                energy_dissipated: e0 + step.driving_work - total,
            };
            let data = serde_json::to_vec(&message).unwrap_or_default();
            messages.push((diag, mcap_log::sim_time_ns(step.t), data));
        }
    }
    for &(snap, field, sp) in &pt.spectra {
        let t = StepLog::read_snapshot(&entry(graph.dag[snap].key)?)?.t;
        let s = spectra::read_spectrum(&entry(graph.dag[sp].key)?)?;
        let message = SpectrumMessage {
            t,
            field: field.name(),
            k: &s.k,
            e: &s.e,
            modes: &s.modes,
        };
        let data = serde_json::to_vec(&message).unwrap_or_default();
        messages.push((spec, mcap_log::sim_time_ns(t), data));
    }
    file.write_all(messages)?;
    file.finish()?;
    Ok(())
}
