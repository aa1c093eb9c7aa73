//! The task graph of a study, built backwards from what it asks for: per point, the Reynolds task
//! needs time averages of spectra, which need spectra of snapshots at the analysed times only,
//! which need the simulation chain up to those times, which starts from initial conditions.
//!
//! ```text
//! initial-conditions -> simulate [0,t1] -> simulate [t1,t2] -> ...        (chained checkpoints)
//!        \__________________\__ snapshot(t) (from the checkpoint before t; the segment that
//!                                 passes t writes it on the way, so it is usually a cache hit)
//!                                   -> spectrum(field) -> time-average -> reynolds(point)
//! ```
//! Every node's key is that of its [`Task`] (kind, resolved parameters, input keys, model
//! version), derived from its spec by `task_of`, so it follows the Key contract; identical tasks
//! (same key) are one node, shared by points. Segments and snapshots name their engine
//! configuration by key ([`engine_task`]).
//! A snapshot's key names the checkpoint it starts from, not the segment that passes its time,
//! so a segment's key does not depend on the analysis.

use std::collections::HashMap;

use petgraph::graph::{DiGraph, NodeIndex};
use reynolds_cache::{Key, KeyError, Task};
use reynolds_engine::{EngineConfig, KernelKind, MODEL_VERSION};
use serde::Serialize;

use crate::cost::SegmentCost;
use crate::initial::{self, InitialParams};
use crate::study::{Field, Point, VelocityField};
use crate::{shear_wave, sod_tube, sound_wave};

mod merge;
#[cfg(test)]
mod tests;

/// Version of the pipeline's task implementations (file formats, spectrum and average code).
/// Bump it, like the engine's `MODEL_VERSION`, whenever a task's results would change.
pub const TASKS_VERSION: u32 = 1;

/// The model version in every key: the engine's and the tasks'.
pub fn model_version() -> String {
    format!("engine {MODEL_VERSION}, tasks {TASKS_VERSION}")
}

/// Task kinds, in data-flow order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Kind {
    /// Lattice or glass, and the velocity field.
    InitialConditions,
    /// One segment of a simulation, from a checkpoint (or the initial conditions) to the next.
    Simulate,
    /// The particle state at an analysed time.
    Snapshot,
    /// The power spectrum of one field of a snapshot.
    Spectrum,
    /// Mean and 1-sigma band of spectra over the analysis window.
    TimeAverage,
    /// Reynolds numbers and the summary values of a point.
    Reynolds,
}

impl Kind {
    /// Every kind, in data-flow order.
    pub const ALL: [Kind; 6] = [
        Kind::InitialConditions,
        Kind::Simulate,
        Kind::Snapshot,
        Kind::Spectrum,
        Kind::TimeAverage,
        Kind::Reynolds,
    ];

    /// The kind's name in keys, logs and `plan`.
    pub fn name(self) -> &'static str {
        match self {
            Kind::InitialConditions => "initial-conditions",
            Kind::Simulate => "simulate",
            Kind::Snapshot => "snapshot",
            Kind::Spectrum => "spectrum",
            Kind::TimeAverage => "time-average",
            Kind::Reynolds => "reynolds",
        }
    }
}

impl std::str::FromStr for Kind {
    type Err = String;

    /// The kind named as [`Kind::name`] writes it.
    fn from_str(name: &str) -> Result<Kind, String> {
        Kind::ALL
            .into_iter()
            .find(|k| k.name() == name)
            .ok_or_else(|| {
                let names: Vec<&str> = Kind::ALL.iter().map(|k| k.name()).collect();
                format!(
                    "unknown task kind '{name}' (expected one of {})",
                    names.join(", ")
                )
            })
    }
}

/// Where a simulation task starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// From initial conditions (a fresh `Simulation::new`).
    Initial(NodeIndex),
    /// From the checkpoint a simulate task left.
    Checkpoint(NodeIndex),
}

impl Source {
    /// The node it comes from.
    pub fn node(self) -> NodeIndex {
        match self {
            Source::Initial(n) | Source::Checkpoint(n) => n,
        }
    }
}

/// What a node computes, with the graph nodes of its inputs.
#[derive(Debug, Clone)]
pub enum Spec {
    /// Initial conditions.
    Initial(InitialParams),
    /// A simulation segment up to `t_end`; writes the snapshots passed on the way.
    Simulate {
        /// Engine configuration.
        engine: EngineConfig,
        /// Its key ([`engine_task`]), the description's `engine` input.
        engine_key: Key,
        /// Where it starts.
        from: Source,
        /// It steps while the time is below this.
        t_end: f64,
        /// Snapshot nodes whose time lies in this segment.
        snapshots: Vec<NodeIndex>,
        /// What the cost model needs (not in the key: the inputs determine them).
        cost: SegmentCost,
        /// The wave whose amplitude or phase the run logs every step, if it is a wave's (not
        /// in the key: the initial conditions' key says whether the run is a wave's).
        wave: VelocityField,
    },
    /// The state at the first step at or after `t`.
    Snapshot {
        /// Engine configuration.
        engine: EngineConfig,
        /// Its key, the description's `engine` input.
        engine_key: Key,
        /// Where to step from if no segment wrote it.
        from: Source,
        /// The analysed time.
        t: f64,
    },
    /// Spectrum of one field of a snapshot.
    Spectrum {
        /// Which field.
        field: Field,
        /// Grid cells per side.
        grid: usize,
        /// Interpolation kernel.
        kernel: KernelKind,
        /// The snapshot node.
        snapshot: NodeIndex,
    },
    /// Time average of spectra (in time order).
    TimeAverage {
        /// Spectrum nodes.
        spectra: Vec<NodeIndex>,
    },
    /// A point's Reynolds numbers and summary values.
    Reynolds {
        /// Snapshot nodes of the window (their diagnostics are averaged).
        snapshots: Vec<NodeIndex>,
        /// Averaged spectra per field.
        averages: Vec<(Field, NodeIndex)>,
        /// Fit range of the velocity spectrum.
        fit: Option<[f64; 2]>,
        /// Whether to estimate Re.
        estimate: bool,
        /// Sound speed at the start (rms velocity = Mach x cs).
        cs: f64,
    },
}

/// A node: what to compute and its cache task.
#[derive(Debug, Clone)]
pub struct Node {
    /// Its kind.
    pub kind: Kind,
    /// What to compute (its cache description is derived from it: [`Graph::task`]).
    pub spec: Spec,
    /// Its key.
    pub key: Key,
    /// For people: the kind, the first point that needs it and the time or field.
    pub label: String,
}

/// The nodes of one point that results/ needs.
#[derive(Debug, Clone)]
pub struct PointTasks {
    /// The point.
    pub point: Point,
    /// Its Reynolds node.
    pub reynolds: NodeIndex,
    /// Its averaged spectra.
    pub averages: Vec<(Field, NodeIndex)>,
    /// Its simulation segments, in chain order.
    pub segments: Vec<NodeIndex>,
    /// Its spectra: snapshot node, field, spectrum node.
    pub spectra: Vec<(NodeIndex, Field, NodeIndex)>,
    /// Every node it depends on (for the time columns of summary.csv).
    pub members: Vec<NodeIndex>,
}

/// Hashing for maps keyed by task keys: a key is already a uniform blake3 hash, so its first
/// eight bytes serve (SipHash over all 32 was a visible share of planning a large study).
#[derive(Clone, Copy, Default)]
struct KeyHasher(u64);

impl std::hash::Hasher for KeyHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        for (i, &b) in bytes.iter().take(8).enumerate() {
            self.0 ^= u64::from(b) << (8 * i);
        }
    }
}

type KeyHash = std::hash::BuildHasherDefault<KeyHasher>;

/// A study's task graph.
#[derive(Debug, Default)]
pub struct Graph {
    /// Edges point from an input to the task that needs it.
    pub dag: DiGraph<Node, ()>,
    /// Per point, its result nodes.
    pub points: Vec<PointTasks>,
    by_key: HashMap<Key, NodeIndex, KeyHash>,
}

impl Graph {
    /// Add a node computing `spec` from `inputs` (graph dependencies, a superset of the key's
    /// inputs), or return the node with the same key.
    fn add(
        &mut self,
        kind: Kind,
        spec: Spec,
        label: String,
        inputs: &[NodeIndex],
    ) -> Result<NodeIndex, KeyError> {
        let key = self.task_of(kind, &spec)?.key();
        Ok(self.add_keyed(kind, spec, key, label, inputs))
    }

    /// [`Graph::add`] with the key already computed (hashing is most of the cost).
    fn add_keyed(
        &mut self,
        kind: Kind,
        spec: Spec,
        key: Key,
        label: String,
        inputs: &[NodeIndex],
    ) -> NodeIndex {
        if let Some(&n) = self.by_key.get(&key) {
            return n;
        }
        let n = self.dag.add_node(Node {
            kind,
            spec,
            key,
            label,
        });
        for &i in inputs {
            self.dag.add_edge(i, n, ());
        }
        self.by_key.insert(key, n);
        n
    }

    /// The keys of the engine configurations the simulations run with (each an entry of its
    /// own, see [`engine_task`]).
    pub fn engine_keys(&self) -> impl Iterator<Item = Key> + '_ {
        let mut keys: Vec<Key> = self
            .dag
            .node_weights()
            .filter_map(|n| match n.spec {
                Spec::Simulate { engine_key, .. } | Spec::Snapshot { engine_key, .. } => {
                    Some(engine_key)
                }
                _ => None,
            })
            .collect();
        keys.sort();
        keys.dedup();
        keys.into_iter()
    }

    fn key(&self, n: NodeIndex) -> Key {
        self.dag[n].key
    }

    /// The cache description of node `n` (what its key was computed from). Derived from the
    /// spec when needed rather than kept, so a graph of 10^5 tasks stays small.
    pub fn task(&self, n: NodeIndex) -> Result<Task, KeyError> {
        let node = &self.dag[n];
        self.task_of(node.kind, &node.spec)
    }

    /// The one definition of every task's description: kind, resolved parameters (Key
    /// contract), named input keys and the model version.
    fn task_of(&self, kind: Kind, spec: &Spec) -> Result<Task, KeyError> {
        static MODEL: std::sync::OnceLock<String> = std::sync::OnceLock::new();
        let mv = MODEL.get_or_init(model_version).as_str();
        let name = kind.name();
        Ok(match spec {
            Spec::Initial(ic) => Task::new(name, mv, ic)?,
            Spec::Simulate {
                engine_key,
                from,
                t_end,
                ..
            } => Task::new(name, mv, &SimParams { t_end: *t_end })?
                .with_input("engine", *engine_key)
                .with_input("from", self.key(from.node())),
            Spec::Snapshot {
                engine_key,
                from,
                t,
                ..
            } => Task::new(name, mv, &SnapParams { t: *t })?
                .with_input("engine", *engine_key)
                .with_input("from", self.key(from.node())),
            Spec::Spectrum {
                field,
                grid,
                kernel,
                snapshot,
            } => {
                let params = SpectrumParams {
                    field: *field,
                    grid: *grid,
                    kernel: *kernel,
                    side: 1.0,
                };
                Task::new(name, mv, &params)?.with_input("snapshot", self.key(*snapshot))
            }
            Spec::TimeAverage { spectra } => {
                let params = AverageParams {
                    count: spectra.len(),
                };
                let mut task = Task::new(name, mv, &params)?;
                for (i, &n) in spectra.iter().enumerate() {
                    task = task.with_input(format!("spectrum-{i:05}"), self.key(n));
                }
                task
            }
            Spec::Reynolds {
                snapshots,
                averages,
                fit,
                estimate,
                cs,
            } => {
                let params = ReynoldsParams {
                    cs: *cs,
                    fit: *fit,
                    estimate: *estimate,
                    side: 1.0,
                };
                let mut task = Task::new(name, mv, &params)?;
                for (i, &s) in snapshots.iter().enumerate() {
                    task = task.with_input(format!("snapshot-{i:05}"), self.key(s));
                }
                for &(field, a) in averages {
                    task = task.with_input(format!("average-{}", field.name()), self.key(a));
                }
                task
            }
        })
    }
}

/// A segment's parameters; its engine is an input key ([`engine_task`]).
#[derive(Serialize)]
struct SimParams {
    t_end: f64,
}

/// A snapshot's parameters; its engine is an input key.
#[derive(Serialize)]
struct SnapParams {
    t: f64,
}

#[derive(Serialize)]
struct SpectrumParams {
    field: Field,
    grid: usize,
    kernel: KernelKind,
    #[serde(rename = "box")]
    side: f64,
}

#[derive(Serialize)]
struct AverageParams {
    count: usize,
}

#[derive(Serialize)]
struct ReynoldsParams {
    cs: f64,
    fit: Option<[f64; 2]>,
    estimate: bool,
    #[serde(rename = "box")]
    side: f64,
}

/// Build the graph of `points`. Fails only if a parameter has no canonical form (NaN).
///
/// Each point's subgraph is built on its own, in parallel (canonical JSON and hashing of ~20
/// tasks per point is the whole cost), then merged in point order, so the result does not
/// depend on the thread count and identical tasks of different points become one node.
pub fn build(points: &[Point]) -> Result<Graph, KeyError> {
    use rayon::prelude::*;
    let parts: Vec<Graph> = points
        .par_iter()
        .map(build_point)
        .collect::<Result<_, _>>()?;
    let mut g = Graph::default();
    // Room for every node up front: growing a 10^5-node graph step by step is mostly copying.
    let nodes = parts.iter().map(|p| p.dag.node_count()).sum();
    g.dag.reserve_nodes(nodes);
    g.dag
        .reserve_edges(parts.iter().map(|p| p.dag.edge_count()).sum());
    g.by_key.reserve(nodes);
    g.points.reserve(points.len());
    for part in parts {
        g.merge(part);
    }
    Ok(g)
}

/// The description of an engine configuration: its key is every simulation's `engine` input,
/// so a segment's description holds 64 hex characters, not the whole configuration, and the
/// configuration is hashed once per point. The store keeps it as an entry without files, so
/// `cache explain` shows it.
pub fn engine_task(engine: &EngineConfig) -> Result<Task, KeyError> {
    Task::new("engine", model_version(), &engine.normalised())
}

/// Builds one point's subgraph, node by node in data-flow order.
struct PointBuilder<'p> {
    g: Graph,
    p: &'p Point,
    engine_key: Key,
    /// Every node of the point (its `PointTasks::members`).
    members: Vec<NodeIndex>,
}

impl PointBuilder<'_> {
    fn add(
        &mut self,
        kind: Kind,
        spec: Spec,
        label: String,
        inputs: &[NodeIndex],
    ) -> Result<NodeIndex, KeyError> {
        let n = self.g.add(kind, spec, label, inputs)?;
        self.members.push(n);
        Ok(n)
    }

    fn initial_conditions(&mut self) -> Result<NodeIndex, KeyError> {
        let (p, eng) = (self.p, &self.p.engine);
        let init = &p.base.initial;
        let shear_wave = (init.field == VelocityField::ShearWave)
            .then(|| init.amplitude.unwrap_or(shear_wave::DEFAULT_AMPLITUDE));
        let sound_wave = (init.field == VelocityField::SoundWave)
            .then(|| init.amplitude.unwrap_or(sound_wave::DEFAULT_AMPLITUDE));
        let sod_tube = (init.field == VelocityField::SodTube)
            .then(|| init.density_ratio.unwrap_or(sod_tube::DEFAULT_RATIO));
        let mach = if init.field.is_problem() {
            0.0
        } else {
            init.mach.unwrap_or(p.base.mach)
        };
        let glass = p.base.lattice == initial::Lattice::Glass;
        // What nothing uses is pinned, so it cannot split identical initial conditions' keys:
        // the random field's modes without a random field, the seed without it or a glass.
        let kmax = if mach > 0.0 { init.kmax } else { 3 };
        let seed = if mach > 0.0 || glass { p.base.seed } else { 1 };
        let ic = InitialParams {
            nx: p.base.resolution,
            lattice: p.base.lattice,
            seed,
            mach,
            eos: eng.eos,
            eta: eng.eta,
            kmax,
            side: 1.0,
            kernel: glass.then_some(eng.kernel),
            relaxation: glass.then_some(initial::GLASS_RELAXATION),
            shear_wave,
            sound_wave,
            sod_tube,
        };
        let label = format!("initial-conditions {}", p.id);
        self.add(Kind::InitialConditions, Spec::Initial(ic), label, &[])
    }

    /// The chain of segments; returns each segment's node and where it starts.
    fn segments(&mut self, ic: NodeIndex) -> Result<Vec<(NodeIndex, Source)>, KeyError> {
        let p = self.p;
        let mut from = Source::Initial(ic);
        let mut segs = Vec::with_capacity(p.segments.len());
        let mut t_start = 0.0;
        for &t_end in &p.segments {
            let label = format!("simulate {} to t={t_end}", p.id);
            let spec = Spec::Simulate {
                engine: p.engine,
                engine_key: self.engine_key,
                from,
                t_end,
                snapshots: Vec::new(),
                cost: SegmentCost {
                    nx: p.base.resolution,
                    mach: p.base.mach,
                    t_start,
                },
                wave: p.base.initial.field,
            };
            t_start = t_end;
            let n = self.add(Kind::Simulate, spec, label, &[from.node()])?;
            segs.push((n, from));
            from = Source::Checkpoint(n);
        }
        Ok(segs)
    }

    /// The analysed snapshots, each scheduled after the segment that passes its time (which
    /// usually writes it on the way).
    fn snapshots(
        &mut self,
        ic: NodeIndex,
        segs: &[(NodeIndex, Source)],
    ) -> Result<Vec<NodeIndex>, KeyError> {
        let p = self.p;
        let mut snaps = Vec::with_capacity(p.snapshots.len());
        for &t in &p.snapshots {
            // Segment i covers (t_{i-1}, t_i]; t = 0 is the initial state itself.
            let seg = p.segments.iter().position(|&e| t <= e);
            let (start, passing) = match seg {
                Some(i) if t > 0.0 => (segs[i].1, Some(segs[i].0)),
                _ => (Source::Initial(ic), None),
            };
            let label = format!("snapshot {} at t={t}", p.id);
            let spec = Spec::Snapshot {
                engine: p.engine,
                engine_key: self.engine_key,
                from: start,
                t,
            };
            let deps: Vec<NodeIndex> = std::iter::once(start.node()).chain(passing).collect();
            let n = self.add(Kind::Snapshot, spec, label, &deps)?;
            if let Some(s) = passing {
                if let Spec::Simulate { snapshots, .. } = &mut self.g.dag[s].spec {
                    if !snapshots.contains(&n) {
                        snapshots.push(n);
                    }
                }
            }
            snaps.push(n);
        }
        Ok(snaps)
    }

    /// Per field, a spectrum of every snapshot and their time average; returns the averages
    /// and every (snapshot, field, spectrum).
    #[allow(clippy::type_complexity)]
    fn spectra(
        &mut self,
        snaps: &[NodeIndex],
    ) -> Result<(Vec<(Field, NodeIndex)>, Vec<(NodeIndex, Field, NodeIndex)>), KeyError> {
        let p = self.p;
        let (mut averages, mut all) = (Vec::new(), Vec::new());
        for &field in &p.fields {
            let mut spectra = Vec::with_capacity(snaps.len());
            for (i, &s) in snaps.iter().enumerate() {
                let label = format!("spectrum {} {} t={}", p.id, field.name(), p.snapshots[i]);
                let spec = Spec::Spectrum {
                    field,
                    grid: p.grid,
                    kernel: p.engine.kernel,
                    snapshot: s,
                };
                let n = self.add(Kind::Spectrum, spec, label, &[s])?;
                all.push((s, field, n));
                spectra.push(n);
            }
            let label = format!("time-average {} {}", p.id, field.name());
            let deps = spectra.clone();
            let n = self.add(
                Kind::TimeAverage,
                Spec::TimeAverage { spectra },
                label,
                &deps,
            )?;
            averages.push((field, n));
        }
        Ok((averages, all))
    }

    fn reynolds(
        &mut self,
        snaps: &[NodeIndex],
        averages: &[(Field, NodeIndex)],
    ) -> Result<NodeIndex, KeyError> {
        let p = self.p;
        let deps: Vec<NodeIndex> = snaps
            .iter()
            .chain(averages.iter().map(|a| &a.1))
            .copied()
            .collect();
        let spec = Spec::Reynolds {
            snapshots: snaps.to_vec(),
            averages: averages.to_vec(),
            fit: p.fit,
            estimate: p.reynolds,
            cs: initial::sound_speed(&p.engine.eos),
        };
        self.add(Kind::Reynolds, spec, format!("reynolds {}", p.id), &deps)
    }
}

/// The subgraph of one point (its node indices are local until merged).
fn build_point(p: &Point) -> Result<Graph, KeyError> {
    let mut b = PointBuilder {
        g: Graph::default(),
        p,
        engine_key: engine_task(&p.engine)?.key(),
        members: Vec::new(),
    };
    let ic = b.initial_conditions()?;
    let segs = b.segments(ic)?;
    let snaps = b.snapshots(ic, &segs)?;
    let (averages, spectra) = b.spectra(&snaps)?;
    let reynolds = b.reynolds(&snaps, &averages)?;
    let PointBuilder {
        mut g, mut members, ..
    } = b;
    members.sort();
    members.dedup();
    g.points.push(PointTasks {
        point: p.clone(),
        reynolds,
        averages,
        segments: segs.iter().map(|s| s.0).collect(),
        spectra,
        members,
    });
    Ok(g)
}
