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
