//! Merging per-point subgraphs (built in parallel) into the study's graph: node references are
//! renumbered and tasks with a key already present are shared.

use petgraph::graph::NodeIndex;

use super::{Graph, Source, Spec};

impl Spec {
    /// The same spec with every node reference passed through `f`.
    fn remap(self, f: &impl Fn(NodeIndex) -> NodeIndex) -> Spec {
        let src = |s: Source| match s {
            Source::Initial(n) => Source::Initial(f(n)),
            Source::Checkpoint(n) => Source::Checkpoint(f(n)),
        };
        let all = |v: Vec<NodeIndex>| v.into_iter().map(f).collect::<Vec<_>>();
        match self {
            Spec::Initial(p) => Spec::Initial(p),
            Spec::Simulate {
                engine,
                engine_key,
                from,
                t_end,
                snapshots,
                cost,
                wave,
            } => Spec::Simulate {
                engine,
                engine_key,
                from: src(from),
                t_end,
                snapshots: all(snapshots),
                cost,
                wave,
            },
            Spec::Snapshot {
                engine,
                engine_key,
                from,
                t,
            } => Spec::Snapshot {
                engine,
                engine_key,
                from: src(from),
                t,
            },
            Spec::Spectrum {
                field,
                grid,
                kernel,
                snapshot,
            } => Spec::Spectrum {
                field,
                grid,
                kernel,
                snapshot: f(snapshot),
            },
            Spec::TimeAverage { spectra } => Spec::TimeAverage {
                spectra: all(spectra),
            },
            Spec::Reynolds {
                snapshots,
                averages,
                fit,
                estimate,
                cs,
            } => Spec::Reynolds {
                snapshots: all(snapshots),
                averages: averages.into_iter().map(|(a, n)| (a, f(n))).collect(),
                fit,
                estimate,
                cs,
            },
        }
    }
}

impl Graph {
    /// Add the nodes of `part` (built in topological order), sharing those already present.
    pub(super) fn merge(&mut self, part: Graph) {
        let mut map = Vec::with_capacity(part.dag.node_count());
        let (nodes, edges) = part.dag.into_nodes_edges();
        let mut inputs = vec![Vec::new(); nodes.len()];
        for e in &edges {
            inputs[e.target().index()].push(e.source());
        }
        // A segment lists snapshots that come after it in the part, so those lists are mapped
        // once every node has its place.
        let mut passed: Vec<(NodeIndex, Vec<NodeIndex>)> = Vec::new();
        for (i, node) in nodes.into_iter().enumerate() {
            let mut node = node.weight;
            if let Spec::Simulate { snapshots, .. } = &mut node.spec {
                passed.push((NodeIndex::new(i), std::mem::take(snapshots)));
            }
            let f = |n: NodeIndex| map[n.index()];
            let deps: Vec<NodeIndex> = inputs[i].iter().map(|&d| f(d)).collect();
            let spec = node.spec.remap(&f);
            let n = match self.by_key.get(&node.key) {
                Some(&n) => n,
                None => self.add_keyed(node.kind, spec, node.key, node.label, &deps),
            };
            map.push(n);
        }
        for (seg, local) in passed {
            // A shared segment writes the snapshots of every point that passes through it.
            if let Spec::Simulate { snapshots, .. } = &mut self.dag[map[seg.index()]].spec {
                for s in local.into_iter().map(|s| map[s.index()]) {
                    if !snapshots.contains(&s) {
                        snapshots.push(s);
                    }
                }
            }
        }
        let f = |n: NodeIndex| map[n.index()];
        for mut pt in part.points {
            pt.reynolds = f(pt.reynolds);
            pt.averages.iter_mut().for_each(|a| a.1 = f(a.1));
            pt.segments.iter_mut().for_each(|n| *n = f(*n));
            pt.spectra
                .iter_mut()
                .for_each(|(a, _, b)| (*a, *b) = (f(*a), f(*b)));
            pt.members.iter_mut().for_each(|n| *n = f(*n));
            pt.members.sort();
            pt.members.dedup();
            self.points.push(pt);
        }
    }
}
