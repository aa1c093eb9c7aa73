//! The graph of expanded studies and the Key contract: keys that do not depend on the study's
//! name, the order of keys or axes, or the other points; descriptions that name their engine by
//! key; identical tasks shared between points.

use std::collections::HashSet;

use super::{Kind, Spec};
use crate::graph;
use crate::study::tests::{points, ANALYSIS};

fn keys(text: &str) -> HashSet<String> {
    let g = graph::build(&points(text)).unwrap_or_else(|e| panic!("{e}"));
    g.dag.node_weights().map(|n| n.key.to_hex()).collect()
}

#[test]
fn keys_ignore_the_name_key_order_axis_order_and_other_points() {
    let a = keys(&format!(
        "name: a\nbase:\n  mach: 0.5\n  kernel: cubic\ngrid:\n  resolution: [8]\n  seed: [1]\n{ANALYSIS}"
    ));
    let b = keys(&format!(
        "name: b\nbase:\n  kernel: cubic\n  mach: 0.50\ngrid:\n  seed: [1, 2]\n  resolution: [8]\n{ANALYSIS}"
    ));
    assert!(a.is_subset(&b), "a's tasks are all in b");
    assert!(b.len() > a.len());
    let c = keys(&format!(
        "name: a\nbase:\n  mach: 0.5\n  eta: 1.3\ngrid:\n  resolution: [8]\n  seed: [1]\n{ANALYSIS}"
    ));
    assert!(
        a.is_disjoint(&c),
        "eta reaches every task, initial conditions included"
    );
}

#[test]
fn every_node_key_is_the_hash_of_its_description_and_simulations_name_their_engine_by_key() {
    let text = format!(
        "name: a\nbase:\n  viscosity: {{ switch: morris-monaghan }}\nsegments: 0.1\ngrid:\n  resolution: [8, 10]\n  viscosity.alpha_min: [0.05, 0.1]\n{ANALYSIS}"
    );
    let pts = points(&text);
    let g = graph::build(&pts).unwrap_or_else(|e| panic!("{e}"));
    let mut engine_tasks = 0;
    for n in g.dag.node_indices() {
        let task = g.task(n).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(task.key(), g.dag[n].key, "{}", g.dag[n].label);
        if let Spec::Simulate { engine, .. } | Spec::Snapshot { engine, .. } = &g.dag[n].spec {
            let engine_key = graph::engine_task(engine).map(|t| t.key()).ok();
            assert_eq!(task.inputs().get("engine").copied(), engine_key);
            assert!(task.params().get("engine").is_none(), "{}", g.dag[n].label);
            engine_tasks += 1;
        }
    }
    assert!(engine_tasks >= 8, "segments and snapshots were checked");
    // One engine entry per distinct configuration: alpha_min splits them, resolution does not.
    let mut distinct: Vec<_> = Vec::new();
    for p in &pts {
        if !distinct.contains(&p.engine.normalised()) {
            distinct.push(p.engine.normalised());
        }
    }
    assert_eq!(distinct.len(), 2);
    assert_eq!(g.engine_keys().count(), distinct.len());
}

#[test]
fn identical_tasks_are_shared_between_points() {
    // Two points that differ only in the analysis grid share the whole simulation: initial
    // conditions, segments and snapshots are one node each, spectra and what follows are two.
    let study = |grid: usize| {
        format!("name: a\ngrid:\n  resolution: [8]\nanalysis:\n  spectra: {{ from: 0.1, to: 0.2, every: 0.1, grid: {grid} }}\n")
    };
    let one = graph::build(&points(&study(8))).unwrap_or_else(|e| panic!("{e}"));
    let mut both = points(&study(8));
    both.extend(points(&study(16)));
    let g = graph::build(&both).unwrap_or_else(|e| panic!("{e}"));
    let count =
        |g: &graph::Graph, kind: Kind| g.dag.node_weights().filter(|n| n.kind == kind).count();
    for kind in [Kind::InitialConditions, Kind::Simulate, Kind::Snapshot] {
        assert_eq!(count(&g, kind), count(&one, kind), "{kind:?} shared");
    }
    for kind in [Kind::Spectrum, Kind::TimeAverage, Kind::Reynolds] {
        assert_eq!(count(&g, kind), 2 * count(&one, kind), "{kind:?} per grid");
    }
    assert_eq!(g.points.len(), 2);
}

#[test]
fn shipped_studies_expand() {
    let tiny = include_str!("../../../studies/tiny.yaml");
    assert_eq!(points(tiny).len(), 8);
    // Parts built in parallel share what is identical: initial conditions do not depend on
    // alpha_min, so 2 resolutions x 2 Mach numbers give 4 of them for 8 points.
    let g = graph::build(&points(tiny)).unwrap_or_else(|e| panic!("{e}"));
    let count = |k: graph::Kind| g.dag.node_weights().filter(|n| n.kind == k).count();
    use graph::Kind::*;
    let counts = [
        InitialConditions,
        Simulate,
        Snapshot,
        Spectrum,
        TimeAverage,
        Reynolds,
    ]
    .map(count);
    assert_eq!(counts, [4, 32, 48, 96, 16, 8]);
    assert!(petgraph::algo::toposort(&g.dag, None).is_ok());
    for p in &g.points {
        assert_eq!(g.dag[p.reynolds].kind, Reynolds);
        assert_eq!(p.segments.len(), 4);
        assert!(p.segments.iter().all(|&s| g.dag[s].kind == Simulate));
    }
    // Two arrangements x three kernels x two resolutions x five viscosity cases, one set of
    // initial conditions per arrangement, kernel and resolution (a lattice's by its kernel's
    // eta), one segment and one snapshot each.
    let visc = include_str!("../../../studies/viscosity-calibration.yaml");
    let g = graph::build(&points(visc)).unwrap_or_else(|e| panic!("{e}"));
    let count = |k: graph::Kind| g.dag.node_weights().filter(|n| n.kind == k).count();
    let counts = [
        InitialConditions,
        Simulate,
        Snapshot,
        Spectrum,
        TimeAverage,
        Reynolds,
    ]
    .map(count);
    assert_eq!(counts, [12, 60, 60, 60, 60, 60]);
}

#[test]
fn a_driven_study_can_start_at_rest_on_phantoms_schedule() {
    let text = include_str!("../../../studies/phantom-turbdrive-32.yaml");
    let pts = points(text);
    use reynolds_engine::Switch::*;
    // Three switches with PHANTOM's floors (Morris & Monaghan 0.05, Cullen & Dehnen 0, constant
    // alpha 1), each started at its floor as PHANTOM's are, for forcing seeds 1-3.
    let mut runs: Vec<_> = pts
        .iter()
        .map(|p| {
            let v = p.engine.viscosity;
            assert_eq!(v.alpha, v.alpha_min, "{}", p.id);
            (
                p.engine.driving.seed,
                format!("{:?}", v.switch),
                v.alpha_min,
            )
        })
        .collect();
    runs.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let mut want = Vec::new();
    for seed in 1..=3 {
        for (s, floor) in [(Constant, 1.0), (CullenDehnen, 0.0), (MorrisMonaghan, 0.05)] {
            want.push((seed, format!("{s:?}"), floor));
        }
    }
    assert_eq!(runs, want);
    for p in &pts {
        let d = p.engine.driving;
        assert_eq!(d.schedule, reynolds_engine::DrivingSchedule::OncePerStep);
        assert_eq!((d.energy, d.update), (1.2e-4, 0.005));
        assert_eq!(p.base.initial.mach, Some(0.0), "starts at rest");
    }
    // The initial conditions are the same for all nine: one task, at rest.
    let g = graph::build(&pts).unwrap_or_else(|e| panic!("{e}"));
    let ics = g
        .dag
        .node_weights()
        .filter(|n| n.kind == graph::Kind::InitialConditions)
        .count();
    assert_eq!(ics, 1);
}

#[test]
fn at_rest_the_unused_seed_and_modes_do_not_split_initial_conditions() {
    // At rest, the unused seed and modes of the velocity field do not split the initial
    // conditions.
    let ics = |extra: &str, seed: u64| {
        let text =
            format!("name: a\nbase:\n  initial: {{ mach: 0{extra} }}\n  seed: {seed}\n{ANALYSIS}");
        let g = graph::build(&points(&text)).unwrap_or_else(|e| panic!("{e}"));
        g.dag
            .node_weights()
            .filter(|n| n.kind == Kind::InitialConditions)
            .map(|n| n.key.to_string())
            .collect::<Vec<_>>()
    };
    assert_eq!(ics("", 1), ics(", kmax: 5", 7));
}

/// The initial conditions' descriptions of a study.
fn initial_params(text: &str) -> Vec<String> {
    let g = graph::build(&points(text)).unwrap_or_else(|e| panic!("{e}"));
    g.dag
        .node_indices()
        .filter(|&n| g.dag[n].kind == Kind::InitialConditions)
        .map(|n| g.task(n).expect("task").params().to_compact())
        .collect()
}

#[test]
fn lattices_and_the_random_field_describe_initial_conditions_as_before_the_shear_wave() {
    // The glass's kernel and the shear wave are absent from a lattice's random field, so keys
    // of studies from before them are unchanged.
    let random = initial_params(&format!("name: a\n{ANALYSIS}"));
    assert_eq!(
        random,
        [
            r#"{"box":1.0,"eos":{"cs":1.0,"kind":"isothermal"},"eta":1.2,"kmax":3,"lattice":"cubic","mach":0.3,"nx":16,"seed":1}"#
        ]
    );
    // A glass names its kernel, and its seed places the particles even without a random
    // field; the shear wave has no Mach number or modes of its own.
    let wave = initial_params(&format!(
        "name: a\nbase:\n  lattice: glass\n  kernel: quintic\n  seed: 4\n  \
         initial: {{ field: shear-wave }}\n{ANALYSIS}"
    ));
    assert_eq!(
        wave,
        [
            r#"{"box":1.0,"eos":{"cs":1.0,"kind":"isothermal"},"eta":1.0,"kernel":"quintic","kmax":3,"lattice":"glass","mach":0.0,"nx":16,"relaxation":2,"seed":4,"shear_wave":0.01}"#
        ]
    );
}

#[test]
fn the_viscosity_cases_of_one_kernel_and_resolution_share_one_glass() {
    let text = format!(
        "name: a\nbase:\n  lattice: glass\n  initial: {{ field: shear-wave }}\n\
         grid:\n  viscosity.alpha: [0, 1, 0]\n  viscosity.nu: [0, 0, 0.002]\n  \
         kernel: [cubic, quintic]\nzip: [[viscosity.alpha, viscosity.nu]]\n{ANALYSIS}"
    );
    assert_eq!(initial_params(&text).len(), 2);
}
