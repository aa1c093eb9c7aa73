//! Planning queries: which nodes of a study's graph are cached, and which must run to complete
//! the study (or only a `--target` kind). `plan`, the cost estimate and the executor ask them.

use petgraph::graph::NodeIndex;
use petgraph::Direction;
use reynolds_cache::Store;

use crate::graph::{Graph, Kind};

/// The state of each node before running: cached, needed (to run) or not needed.
pub struct Needs {
    /// Per node: cached in the store.
    pub cached: Vec<bool>,
    /// Per node: must run.
    pub to_run: Vec<bool>,
}

/// Which nodes must run to complete the study, or with `target` only the nodes of that kind.
///
/// Walks back from the targets, stopping at cached nodes: a cached node is not expanded, so a
/// study whose results are cached runs nothing and one interrupted mid-simulation restarts
/// from its last cached segment.
pub fn needs(
    graph: &Graph,
    store: &Store,
    target: Option<Kind>,
) -> Result<Needs, reynolds_cache::Error> {
    use rayon::prelude::*;
    let n = graph.dag.node_count();
    // One listing of the store, then a checked lookup only for the nodes it holds (side by side):
    // a large study's plan would otherwise be mostly lookups of absent keys.
    let present = store.keys()?;
    let cached = (0..n)
        .into_par_iter()
        .map(|i| {
            let key = &graph.dag[NodeIndex::new(i)].key;
            Ok(present.contains(key) && store.get(key)?.is_some())
        })
        .collect::<Result<Vec<bool>, reynolds_cache::Error>>()?;
    let mut to_run = vec![false; n];
    // What the results read: each point's reynolds and averages (the tables, the spectra CSV),
    // every segment (diagnostics to MCAP, to time.end even where the analysis window ends
    // earlier) and every spectrum with its snapshot (MCAP). An entry of these that went missing
    // (quarantined as corrupt, say) is computed again rather than failing the results.
    let mut stack: Vec<NodeIndex> = graph
        .points
        .iter()
        .flat_map(|p| {
            let spectra = p.spectra.iter().flat_map(|&(snap, _, sp)| [snap, sp]);
            std::iter::once(p.reynolds)
                .chain(p.averages.iter().map(|a| a.1))
                .chain(p.segments.iter().copied())
                .chain(spectra)
        })
        .collect();
    if let Some(kind) = target {
        stack = graph
            .dag
            .node_indices()
            .filter(|&i| graph.dag[i].kind == kind)
            .collect();
    }
    let mut seen = vec![false; n];
    while let Some(i) = stack.pop() {
        if std::mem::replace(&mut seen[i.index()], true) || cached[i.index()] {
            continue;
        }
        to_run[i.index()] = true;
        stack.extend(graph.dag.neighbors_directed(i, Direction::Incoming));
    }
    Ok(Needs { cached, to_run })
}
