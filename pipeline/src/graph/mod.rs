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
//! Every node carries its [`Task`] (kind, resolved parameters, input keys, model version), so
//! its key follows the Key contract; identical tasks (same key) are one node, shared by points.
//! A snapshot's key names the checkpoint it starts from, not the segment that passes its time,
//! so a segment's key does not depend on the analysis.

use std::collections::HashMap;

use petgraph::graph::{DiGraph, NodeIndex};
use reynolds_cache::{Canon, Key, KeyError, Task};
use reynolds_engine::{EngineConfig, Eos, KernelKind, Lattice, MODEL_VERSION};
use serde::Serialize;

use crate::study::{Field, Point};

mod merge;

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
    /// Lattice and random velocity field.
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

    /// The kind named `name` (as [`Kind::name`] writes it).
    pub fn from_name(name: &str) -> Option<Kind> {
        Kind::ALL.into_iter().find(|k| k.name() == name)
    }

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

/// Parameters of initial conditions (all of them enter the key).
#[derive(Debug, Clone, Serialize)]
pub struct InitialParams {
    /// Particles per side.
    pub nx: usize,
    /// Lattice.
    pub lattice: Lattice,
    /// Velocity-field seed.
    pub seed: u64,
    /// rms Mach number of the velocity field.
    pub mach: f64,
    /// Equation of state (sets the sound speed and the internal energy).
    pub eos: Eos,
    /// Initial h = eta (m / rho)^(1/3).
    pub eta: f64,
    /// Largest mode of the velocity field (units of 2 pi / L).
    pub kmax: u32,
    /// Side of the periodic cube.
    #[serde(rename = "box")]
    pub side: f64,
}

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

/// What a node computes, with the graph nodes of its inputs.
#[derive(Debug, Clone)]
pub enum Spec {
    /// Initial conditions.
    Initial(InitialParams),
    /// A simulation segment up to `t_end`; writes the snapshots passed on the way.
    Simulate {
        /// Engine configuration.
        engine: EngineConfig,
        /// Where it starts.
        from: Source,
        /// It steps while the time is below this.
        t_end: f64,
        /// Snapshot nodes whose time lies in this segment.
        snapshots: Vec<NodeIndex>,
        /// What the cost model needs (not in the key: the inputs determine them).
        cost: SegmentCost,
    },
    /// The state at the first step at or after `t`.
    Snapshot {
        /// Engine configuration.
        engine: EngineConfig,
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
    /// The engine configuration of the point being built, rendered once for the descriptions
    /// of all its segments and snapshots (most of the bytes hashed when planning).
    rendered_engine: Option<(EngineConfig, Canon)>,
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

    fn key(&self, n: NodeIndex) -> Key {
        self.dag[n].key
    }

    /// The cache description of node `n` (what its key was computed from). Derived from the
    /// spec when needed rather than kept, so a graph of 10^5 tasks stays small.
    pub fn task(&self, n: NodeIndex) -> Result<Task, KeyError> {
        let node = &self.dag[n];
        self.task_of(node.kind, &node.spec)
    }

    /// A segment's or snapshot's description serialised from its parameter struct, the way
    /// every other task's is: what the shared engine rendering must reproduce exactly.
    #[cfg(test)]
    pub(crate) fn reference_task(&self, n: NodeIndex) -> Option<Task> {
        let mv = model_version();
        let name = self.dag[n].kind.name();
        let (task, from) = match &self.dag[n].spec {
            Spec::Simulate {
                engine,
                from,
                t_end,
                ..
            } => {
                let params = SimParams {
                    engine,
                    t_end: *t_end,
                };
                (Task::new(name, mv, &params), *from)
            }
            Spec::Snapshot { engine, from, t } => {
                (Task::new(name, mv, &SnapParams { engine, t: *t }), *from)
            }
            _ => return None,
        };
        Some(task.ok()?.with_input("from", self.key(from.node())))
    }

    /// The one definition of every task's description: kind, resolved parameters (Key
    /// contract), named input keys and the model version.
    fn task_of(&self, kind: Kind, spec: &Spec) -> Result<Task, KeyError> {
        static MODEL: std::sync::OnceLock<String> = std::sync::OnceLock::new();
        let mv = MODEL.get_or_init(model_version).as_str();
        let name = kind.name();
        // {"engine": ..., time_name: time}, the engine rendered once per point where it can be.
        let with_engine = |engine: &EngineConfig, time_name: &str, time: f64| {
            let rendered = match &self.rendered_engine {
                Some((e, c)) if e == engine => c.clone(),
                _ => Canon::rendered(&reynolds_cache::to_canon(engine)?),
            };
            let time = Canon::float(time).ok_or_else(|| KeyError::NonFinite {
                path: time_name.to_owned(),
                value: time.to_string(),
            })?;
            let params = Canon::object([
                ("engine".to_owned(), rendered),
                (time_name.to_owned(), time),
            ]);
            Ok::<_, KeyError>(Task::from_params(name, mv, params))
        };
        Ok(match spec {
            Spec::Initial(ic) => Task::new(name, mv, ic)?,
            Spec::Simulate {
                engine,
                from,
                t_end,
                ..
            } => with_engine(engine, "t_end", *t_end)?.with_input("from", self.key(from.node())),
            Spec::Snapshot { engine, from, t } => {
                with_engine(engine, "t", *t)?.with_input("from", self.key(from.node()))
            }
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

/// What the engine-carrying descriptions render (built by hand in `task_of`; these structs are
/// the reference the test compares that with).
#[cfg(test)]
#[derive(Serialize)]
struct SimParams<'a> {
    engine: &'a EngineConfig,
    t_end: f64,
}

#[cfg(test)]
#[derive(Serialize)]
struct SnapParams<'a> {
    engine: &'a EngineConfig,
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

/// The subgraph of one point (its node indices are local until merged).
fn build_point(p: &Point) -> Result<Graph, KeyError> {
    let mut g = Graph::default();
    let mut members = Vec::new();
    let eng = &p.engine;
    g.rendered_engine = Some((*eng, Canon::rendered(&reynolds_cache::to_canon(eng)?)));
    let mach = p.base.initial.mach.unwrap_or(p.base.mach);
    // At rest the velocity field's seed and modes are unused: pinned, so they cannot split
    // identical initial conditions' keys.
    let (seed, kmax) = if mach > 0.0 {
        (p.base.seed, p.base.initial.kmax)
    } else {
        (1, 3)
    };
    let ic = InitialParams {
        nx: p.base.resolution,
        lattice: p.base.lattice,
        seed,
        mach,
        eos: eng.eos,
        eta: eng.eta,
        kmax,
        side: 1.0,
    };
    let label = format!("initial-conditions {}", p.id);
    let ic = g.add(Kind::InitialConditions, Spec::Initial(ic), label, &[])?;
    members.push(ic);

    // The chain; `starts[i]` is where segment i starts.
    let mut from = Source::Initial(ic);
    let mut starts = Vec::with_capacity(p.segments.len());
    let mut segs = Vec::with_capacity(p.segments.len());
    let mut t_start = 0.0;
    for &t_end in &p.segments {
        let label = format!("simulate {} to t={t_end}", p.id);
        let spec = Spec::Simulate {
            engine: *eng,
            from,
            t_end,
            snapshots: Vec::new(),
            cost: SegmentCost {
                nx: p.base.resolution,
                mach: p.base.mach,
                t_start,
            },
        };
        t_start = t_end;
        let n = g.add(Kind::Simulate, spec, label, &[from.node()])?;
        starts.push(from);
        segs.push(n);
        members.push(n);
        from = Source::Checkpoint(n);
    }

    let mut snaps = Vec::with_capacity(p.snapshots.len());
    for &t in &p.snapshots {
        // Segment i covers (t_{i-1}, t_i]; t = 0 is the initial state itself.
        let seg = p.segments.iter().position(|&e| t <= e);
        let (start, passing) = match seg {
            Some(i) if t > 0.0 => (starts[i], Some(segs[i])),
            _ => (Source::Initial(ic), None),
        };
        let label = format!("snapshot {} at t={t}", p.id);
        let spec = Spec::Snapshot {
            engine: *eng,
            from: start,
            t,
        };
        // Scheduled after the segment that passes t, which usually writes it.
        let deps: Vec<NodeIndex> = std::iter::once(start.node()).chain(passing).collect();
        let n = g.add(Kind::Snapshot, spec, label, &deps)?;
        if let Some(s) = passing {
            if let Spec::Simulate { snapshots, .. } = &mut g.dag[s].spec {
                if !snapshots.contains(&n) {
                    snapshots.push(n);
                }
            }
        }
        snaps.push(n);
        members.push(n);
    }

    let mut averages = Vec::new();
    let mut all_spectra = Vec::new();
    for &field in &p.fields {
        let mut spectra = Vec::with_capacity(snaps.len());
        for (i, &s) in snaps.iter().enumerate() {
            let label = format!("spectrum {} {} t={}", p.id, field.name(), p.snapshots[i]);
            let spec = Spec::Spectrum {
                field,
                grid: p.grid,
                kernel: eng.kernel,
                snapshot: s,
            };
            let n = g.add(Kind::Spectrum, spec, label, &[s])?;
            all_spectra.push((s, field, n));
            spectra.push(n);
            members.push(n);
        }
        let label = format!("time-average {} {}", p.id, field.name());
        let deps = spectra.clone();
        let n = g.add(
            Kind::TimeAverage,
            Spec::TimeAverage { spectra },
            label,
            &deps,
        )?;
        averages.push((field, n));
        members.push(n);
    }

    // Initial conditions start every EOS at cs = 1 unless isothermal says otherwise.
    let cs = match eng.eos {
        Eos::Isothermal { cs } => cs,
        Eos::Adiabatic { .. } => 1.0,
    };
    let deps: Vec<NodeIndex> = snaps
        .iter()
        .chain(averages.iter().map(|a| &a.1))
        .copied()
        .collect();
    let spec = Spec::Reynolds {
        snapshots: snaps.clone(),
        averages: averages.clone(),
        fit: p.fit,
        estimate: p.reynolds,
        cs,
    };
    let r = g.add(Kind::Reynolds, spec, format!("reynolds {}", p.id), &deps)?;
    members.push(r);
    members.sort();
    members.dedup();
    g.points.push(PointTasks {
        point: p.clone(),
        reynolds: r,
        averages,
        segments: segs,
        spectra: all_spectra,
        members,
    });
    Ok(g)
}
