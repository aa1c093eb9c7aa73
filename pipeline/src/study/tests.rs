//! Expansion: deterministic points, zip and exclude, tidy times, pinned settings and the checks
//! of the resolved values.

use std::path::PathBuf;

use super::{expand, yaml, Loaded, Point, Study};

/// A study from its text (named `test.yaml`); the graph's tests use it too.
pub(crate) fn load(text: &str) -> Loaded {
    let path = PathBuf::from("test.yaml");
    let study: Study = yaml::parse(&path, text).unwrap_or_else(|e| panic!("{e}"));
    Loaded {
        study,
        path,
        text: text.to_owned(),
        overrides: Vec::new(),
    }
}

/// The points of a study's text.
pub(crate) fn points(text: &str) -> Vec<Point> {
    expand(&load(text)).unwrap_or_else(|e| panic!("{e}"))
}

fn ids(text: &str) -> Vec<String> {
    points(text).into_iter().map(|p| p.id).collect()
}

/// A minimal analysis section.
pub(crate) const ANALYSIS: &str = "analysis:\n  spectra: { from: 0.1, to: 0.2, every: 0.1 }\n";

/// Object-valued axes name their points by keys and values, not by their JSON.
#[test]
fn object_valued_axes_give_readable_point_names() {
    let text = format!(
        "name: a\ngrid:\n  eos: [{{ kind: isothermal, cs: 1.0 }}, {{ kind: adiabatic, gamma: 1.6667 }}]\n{ANALYSIS}"
    );
    assert_eq!(
        ids(&text),
        ["eoscs1.0-kindisothermal", "eosgamma1.6667-kindadiabatic"]
    );
}

#[test]
fn the_product_is_sorted_by_axis_with_the_first_varying_slowest() {
    let text = format!("name: a\ngrid:\n  resolution: [8, 12]\n  mach: [0.3, 1.0]\n{ANALYSIS}");
    assert_eq!(
        ids(&text),
        [
            "mach0.3_resolution8",
            "mach0.3_resolution12",
            "mach1.0_resolution8",
            "mach1.0_resolution12"
        ]
    );
    let p = &points(&text)[3];
    assert_eq!((p.base.resolution, p.base.mach), (12, 1.0));
    assert_eq!(p.engine.eta, 1.2, "the kernel's default eta");
    assert_eq!(p.segments, [1.0], "one segment up to time.end by default");
    assert_eq!(p.snapshots, [0.1, 0.2]);
}

#[test]
fn zip_advances_axes_together_and_exclude_drops_points() {
    let text = format!(
        "name: a\ngrid:\n  resolution: [8, 12]\n  mach: [0.3, 1.0]\n  seed: [1, 2]\n\
         zip: [[resolution, mach]]\nexclude:\n  - {{ resolution: 12, seed: 2 }}\n{ANALYSIS}"
    );
    assert_eq!(
        ids(&text),
        [
            "mach0.3_resolution8_seed1",
            "mach0.3_resolution8_seed2",
            "mach1.0_resolution12_seed1"
        ]
    );
}

/// A zip group lists cases, one setting changed at a time: its axes may repeat values, its
/// cases may not.
#[test]
fn zipped_axes_may_repeat_values_but_not_cases() {
    let text = format!(
        "name: a\ngrid:\n  resolution: [8, 8, 12]\n  mach: [0.3, 1.0, 0.3]\n\
         zip: [[resolution, mach]]\n{ANALYSIS}"
    );
    assert_eq!(
        ids(&text),
        [
            "mach0.3_resolution8",
            "mach1.0_resolution8",
            "mach0.3_resolution12"
        ]
    );
    let text = format!(
        "name: a\ngrid:\n  resolution: [8, 12, 8]\n  mach: [0.3, 1, 0.3]\n\
         zip: [[resolution, mach]]\n{ANALYSIS}"
    );
    let err = expand(&load(&text))
        .expect_err("a repeated case")
        .to_string();
    assert!(err.contains("zip.0: cases 0 and 2 are the same"), "{err}");
    // Outside a zip group a repeated value is still an error.
    let text = format!("name: a\ngrid:\n  resolution: [8, 8]\n{ANALYSIS}");
    let err = expand(&load(&text))
        .expect_err("a repeated value")
        .to_string();
    assert!(err.contains("appears twice"), "{err}");
}

/// Zipped problems: an `analysis.` axis gives each case its own window, a `case` axis names the
/// group's points alone, and neither enters the engine's configuration.
#[test]
fn cases_carry_their_own_analysis_window_and_name_their_points() {
    let text = format!(
        "name: a\ngrid:\n  case: [wave, turbulence]\n  time.end: [1.0, 4.0]\n  \
         analysis.spectra: [{{ from: 1, to: 1, every: 1 }}, {{ from: 2, to: 4, every: 1 }}]\n  \
         resolution: [8, 12]\nzip: [[case, time.end, analysis.spectra]]\n{ANALYSIS}"
    );
    let pts = points(&text);
    let names: Vec<&str> = pts.iter().map(|p| p.id.as_str()).collect();
    assert_eq!(
        names,
        [
            "wave_resolution8",
            "wave_resolution12",
            "turbulence_resolution8",
            "turbulence_resolution12"
        ]
    );
    assert_eq!(pts[0].snapshots, [1.0]);
    assert_eq!(pts[2].snapshots, [2.0, 3.0, 4.0]);
    assert_eq!(pts[2].base.case, "turbulence");
    // The case is a name only: the same physics under another case is the same engine.
    assert_eq!(
        pts[0].engine,
        points(&format!("name: a\n{ANALYSIS}"))[0].engine
    );
    // A window past a case's end is refused at the axis that set it.
    let bad = text.replace("from: 2, to: 4", "from: 2, to: 5");
    let err = expand(&load(&bad)).expect_err("to > end").to_string();
    assert!(err.contains("grid.analysis.spectra"), "{err}");
    // Two cases of one name would be two points of one name.
    let twice = text.replace("[wave, turbulence]", "[wave, wave]");
    let err = expand(&load(&twice))
        .expect_err("a repeated name")
        .to_string();
    assert!(err.contains("case wave appears twice"), "{err}");
    // An analysis axis must name a setting of the analysis.
    let typo = text.replace("analysis.spectra:", "analysis.spectre:");
    let typo = typo.replace("analysis.spectra]]", "analysis.spectre]]");
    let err = expand(&load(&typo)).expect_err("a typo").to_string();
    assert!(
        err.contains("grid.analysis.spectre") && err.contains("spectra"),
        "{err}"
    );
}

#[test]
fn times_are_tidy_and_segments_end_at_time_end() {
    let text = "name: a\nbase: { time: { end: 1.0 } }\nsegments: 0.3\nanalysis:\n  spectra: { from: 0.0, to: 0.9, every: 0.3 }\n";
    let p = &points(text)[0];
    assert_eq!(p.segments, [0.3, 0.6, 0.9, 1.0]);
    assert_eq!(p.snapshots, [0.0, 0.3, 0.6, 0.9]);
}

#[test]
fn the_constant_switch_pins_what_it_ignores() {
    let text = format!("name: a\nbase: {{ viscosity: {{ alpha: 0.5 }} }}\n{ANALYSIS}");
    let v = points(&text)[0].engine.viscosity;
    assert_eq!((v.alpha, v.alpha_min, v.alpha_max), (0.5, 0.5, 0.5));
    let text = format!("name: a\nbase: {{ viscosity: {{ alpha_min: 0.1 }} }}\n{ANALYSIS}");
    let err = expand(&load(&text))
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(
        err.contains("base.viscosity.alpha_min: only a viscosity switch uses it"),
        "{err}"
    );
}

#[test]
fn the_commented_example_in_studies_readme_is_a_valid_study() {
    let readme = include_str!("../../../studies/README.md");
    let block = readme
        .split("```yaml\n")
        .nth(1)
        .and_then(|rest| rest.split("```").next())
        .unwrap_or_default();
    let pts = points(block);
    // 2 zipped (resolution, mach) pairs x 2 alpha_min, less the excluded (12, 0.1).
    assert_eq!(pts.len(), 3);
    assert_eq!(pts[0].snapshots.len(), 6);
    assert_eq!(pts[0].segments, [0.25, 0.5, 0.75, 1.0]);
}

#[test]
fn the_initial_mach_number_must_be_zero_or_positive() {
    for (value, ok) in [
        ("0", true),
        ("0.5", true),
        ("-0.1", false),
        ("-1e-300", false),
    ] {
        let text = format!("name: a\nbase:\n  initial: {{ mach: {value} }}\n{ANALYSIS}");
        let got = expand(&load(&text));
        assert_eq!(got.is_ok(), ok, "initial.mach {value}");
        if let Err(e) = got {
            let e = e.to_string();
            assert!(e.contains("initial.mach"), "{e}");
        }
    }
    // Without it the initial field takes the point's Mach number, as before.
    let p = &points(&format!("name: a\nbase: {{ mach: 0.7 }}\n{ANALYSIS}"))[0];
    assert_eq!(p.base.initial.mach, None);
}

/// The points of `text` with `--set` overrides, or the error's text.
fn with_sets(text: &str, sets: &[&str]) -> Result<Vec<Point>, String> {
    let sets: Vec<String> = sets.iter().map(|s| (*s).to_owned()).collect();
    let loaded = super::apply(load(text), &sets).map_err(|e| e.to_string())?;
    expand(&loaded).map_err(|e| e.to_string())
}

/// Points as everything that enters their keys (Point holds only resolved settings).
fn resolved(points: &[Point]) -> Vec<String> {
    points.iter().map(|p| format!("{p:?}")).collect()
}

const SET_BASE: &str =
    "name: a\nbase:\n  resolution: 8\n  viscosity: { switch: morris-monaghan }\n\
                        grid:\n  mach: [0.3, 1.0]\n  viscosity.alpha_min: [0.1, 1.0]\n";

#[test]
fn set_changes_the_study_as_the_same_keys_in_the_file_would() {
    let text = format!("{SET_BASE}{ANALYSIS}");
    let got = with_sets(
        &text,
        &[
            "base.resolution=12",
            "grid.mach=[0.3]",
            "grid.viscosity.alpha_min=[0.05]",
            "base.time.end=2",
            "analysis.spectra={ from: 1, to: 2, every: 0.5 }",
            "grid.seed=[1, 2]",
        ],
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let written = "name: a\nbase:\n  resolution: 12\n  viscosity: { switch: morris-monaghan }\n  \
                   time: { end: 2 }\ngrid:\n  mach: [0.3]\n  viscosity.alpha_min: [0.05]\n  \
                   seed: [1, 2]\nanalysis:\n  spectra: { from: 1, to: 2, every: 0.5 }\n";
    assert_eq!(resolved(&got), resolved(&points(written)));
    assert_eq!(got.len(), 2);
    assert_eq!((got[0].base.resolution, got[0].base.mach), (12, 0.3));
    assert_eq!(got[1].snapshots, [1.0, 1.5, 2.0]);
    // An item of a sequence by its index.
    let zipped = format!("{SET_BASE}zip: [[mach, viscosity.alpha_min]]\n{ANALYSIS}");
    let got = with_sets(
        &zipped,
        &["grid.mach=[0.3, 3]", "zip.0=[viscosity.alpha_min, mach]"],
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let ids: Vec<&str> = got.iter().map(|p| p.id.as_str()).collect();
    assert_eq!(
        ids,
        [
            "mach0.3_viscosity.alpha_min0.1",
            "mach3_viscosity.alpha_min1.0"
        ]
    );
    // An item of an axis, whose key holds dots.
    let got = with_sets(
        &text,
        &["grid.viscosity.alpha_min.1=0.5", "grid.mach.0=0.2"],
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let ids: Vec<&str> = got.iter().map(|p| p.id.as_str()).collect();
    assert_eq!(
        ids,
        [
            "mach0.2_viscosity.alpha_min0.1",
            "mach0.2_viscosity.alpha_min0.5",
            "mach1.0_viscosity.alpha_min0.1",
            "mach1.0_viscosity.alpha_min0.5"
        ]
    );
    // Later overrides apply on top of earlier ones.
    let got = with_sets(
        &text,
        &[
            "base.viscosity={ switch: cullen-dehnen }",
            "base.viscosity.decay=0.2",
        ],
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(got[0].switch, super::Switch::CullenDehnen);
    assert_eq!(got[0].engine.viscosity.decay, 0.2);
}

#[test]
fn set_to_the_files_own_value_changes_nothing() {
    let text = format!("{SET_BASE}{ANALYSIS}");
    let same = with_sets(
        &text,
        &[
            "base.resolution=8",
            "grid.mach=[0.3, 1.0]",
            "base.kernel=cubic",
            "name=b",
        ],
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(resolved(&same), resolved(&points(&text)));
    let other = with_sets(&text, &["base.resolution=12"]).unwrap_or_else(|e| panic!("{e}"));
    assert_ne!(resolved(&other), resolved(&points(&text)));
}

#[test]
fn a_bad_set_is_refused_naming_the_argument() {
    let text =
        format!("{SET_BASE}exclude:\n  - {{ mach: 1.0, viscosity.alpha_min: 0.1 }}\n{ANALYSIS}");
    for (sets, want) in [
        (
            &["grid.mach=[x]"][..],
            "--set grid.mach=[x]: grid.mach: value x: invalid type",
        ),
        (
            &["base.resoltion=32"],
            "--set base.resoltion=32: base: unknown field `resoltion`",
        ),
        (
            &["base.resolution=2"],
            "--set base.resolution=2: base.resolution: 2 particles per side: allowed 4 to 1024",
        ),
        (
            &["base.resolution.x=1"],
            "--set base.resolution.x=1: base.resolution.x: `base.resolution` is a number, which \
             has no `x`",
        ),
        // Not in the file: the mapping is made, and the typed pass refuses it.
        (
            &["base.mach.x=1"],
            "--set base.mach.x=1: base.mach: invalid type: map, expected f64",
        ),
        (
            &["base.resolution"],
            "--set base.resolution: expected PATH=VALUE",
        ),
        (
            &["base..mach=1"],
            "--set base..mach=1: `base..mach` is not a path",
        ),
        (&["=1"], "--set =1: `` is not a path"),
        (
            &["grid.mach=[.nan]"],
            "--set grid.mach=[.nan]: grid.mach[0]: NaN is not a finite number",
        ),
        (
            &["base.mach=2"],
            "--set base.mach=2: the grid axis `mach` sets it at every point",
        ),
        (&["grid.mach=[0.3"], "--set grid.mach=[0.3: grid.mach: "),
        (
            &["grid.mach=[]"],
            "--set grid.mach=[]: grid.mach: an axis needs at least one value",
        ),
        (&["zip.1=[mach]"], "--set zip.1=[mach]: zip: "),
        (&["grid.mach=null"], "--set grid.mach=null: grid.mach: "),
        (&["nothing=1"], "--set nothing=1: unknown field `nothing`"),
        (
            &["base.mach=1", "base.mach=2"],
            "--set base.mach=2: `base.mach` is set twice",
        ),
        (&["grid.mach=!x [1]"], "YAML tags"),
        // Not the override's field: located in the file, naming the overrides it came with.
        (
            &["grid.mach=[0.3]"],
            "test.yaml:9:5: exclude.0: matches no point: each of its values must be one its \
             parameter takes (with --set grid.mach=[0.3])",
        ),
    ] {
        let e = with_sets(&text, sets).err().unwrap_or_default();
        assert!(e.starts_with(want) || e.contains(want), "{sets:?}: {e}");
    }
    let e = with_sets(&text, &["base.resoltion=32"])
        .err()
        .unwrap_or_default();
    assert!(e.ends_with("did you mean `resolution`?"), "{e}");
}

/// Hostile overrides are refused, never a panic: every path shape (empty segments, indices,
/// through scalars and sequences) and every value shape (broken YAML, tags, aliases, deep
/// nesting, control characters, huge numbers).
#[test]
fn no_set_panics() {
    let text = format!("{SET_BASE}zip: [[mach, viscosity.alpha_min]]\n{ANALYSIS}");
    let deep = format!("[{}", "[".repeat(100_000));
    let values = [
        "",
        "[",
        "{a: ",
        "]",
        "!!binary AAAA",
        "*a",
        "&a [1]",
        "- - -",
        "\u{0}",
        "1e999",
        "-.inf",
        "~",
        "[[[[]]]]",
        "{x: {y: {z: 1}}}",
        "'",
        "\"\\u\"",
        &deep,
        "18446744073709551616",
        "-1",
        "0",
        "true",
    ];
    let paths = [
        "base",
        "base.resolution",
        "base.viscosity.switch",
        "grid",
        "grid.mach",
        "grid.x.y",
        "zip",
        "zip.0",
        "zip.0.0",
        "zip.9",
        "zip.0.x",
        "exclude.0.mach",
        "analysis.spectra.fit",
        "analysis.spectra.fit.1",
        "report.0",
        "name",
        "segments",
        "base.driving.kind",
        "base.eos",
        "base.mach.x.y",
        "grid.mach.0",
        "grid.mach.0.x",
    ];
    for path in paths {
        for value in values {
            let set = format!("{path}={value}");
            // Either outcome is fine; an error names the argument.
            if let Err(e) = with_sets(&text, &[set.as_str()]) {
                assert!(
                    e.starts_with(&format!("--set {path}=")) || e.starts_with("test.yaml"),
                    "{set}: {e}"
                );
            }
        }
    }
}
