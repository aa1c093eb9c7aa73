//! End-to-end tests of the driving calibration (issue 12, deliverable 5): a driven study's
//! points reach their Mach numbers over the analysis window, the trials are replayed from the
//! cache (a rerun, and a rerun after `cache gc`, execute nothing), and contradictory
//! calibration settings exit 2.

mod common;

use std::path::Path;

use common::{executed, fails_with, ok_stdout, path_str};

/// Driven 8^3 boxes to t = 3, window t = 1.5-3: a second each. The guess's anchors come from
/// 16^3-32^3 boxes over t = 5-10, so here it misses by up to 40% (measured: 0.063 for 0.1 at
/// alpha = 1, 0.17 for 0.3), which is what the calibration must correct.
const STUDY: &str = "name: driven
base:
  kernel: cubic
  resolution: 8
  viscosity: { switch: morris-monaghan, alpha_max: 1.0 }
  driving: { kind: ornstein-uhlenbeck, decay: 1.0, seed: 1 }
  time: { end: 3.0 }
grid:
  viscosity.alpha_min: [0.05, 1.0]
  mach: [0.1, 0.3, 3.0]
analysis:
  spectra: { from: 1.5, to: 3.0, every: 0.5, fields: [velocity] }
report: [summary]
";

/// (column name -> value) rows of a CSV file.
fn rows(path: &Path) -> Vec<std::collections::HashMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    lines
        .map(|l| {
            header
                .iter()
                .cloned()
                .zip(l.split(',').map(String::from))
                .collect()
        })
        .collect()
}

fn num(row: &std::collections::HashMap<String, String>, col: &str) -> f64 {
    row[col]
        .parse()
        .unwrap_or_else(|_| panic!("{col} = {:?} is not a number", row[col]))
}

#[test]
fn driven_points_reach_their_mach_number_and_reruns_replay_the_trials() {
    let dir = tempfile::tempdir().expect("temp dir");
    let study = dir.path().join("driven.yaml");
    std::fs::write(&study, STUDY).unwrap();
    let (cache, results) = (dir.path().join("cache"), dir.path().join("results"));
    let run = || {
        ok_stdout(&[
            "run",
            path_str(&study),
            "--cache",
            path_str(&cache),
            "--results",
            path_str(&results),
        ])
    };
    let first = run();
    let out = results.join("driven");
    let summary = rows(&out.join("summary.csv"));
    assert_eq!(summary.len(), 6, "{first}");
    for r in &summary {
        // The default tolerance, 5%: the acceptance is 10%.
        let (asked, achieved) = (num(r, "mach"), num(r, "mach_rms"));
        assert!(
            (achieved / asked - 1.0).abs() <= 0.05,
            "{}: asked {asked}, achieved {achieved}",
            r["point"]
        );
    }
    let trials = rows(&out.join("calibration.csv"));
    let accepted: Vec<_> = trials
        .iter()
        .filter(|t| t["status"] == "accepted")
        .collect();
    assert_eq!(
        accepted.len(),
        6,
        "one accepted trial per point: {trials:?}"
    );
    // The first guesses miss by more than the acceptance somewhere: the calibration is what
    // brings the points in (without it this study's Mach numbers are 20-40% low).
    let worst_first = trials
        .iter()
        .filter(|t| t["trial"] == "1")
        .map(|t| (num(t, "mach_rms") / num(t, "mach") - 1.0).abs())
        .fold(0.0, f64::max);
    assert!(
        worst_first > 0.1,
        "first guesses all within 10%: {trials:?}"
    );
    // Each accepted trial is the summary's row: the same Mach number to the last digit.
    for a in &accepted {
        let row = summary.iter().find(|r| r["point"] == a["point"]).unwrap();
        assert_eq!(row["mach_rms"], a["mach_rms"], "{}", a["point"]);
    }

    // Replayed from the cache: nothing runs again, the same results come out.
    let csv = std::fs::read_to_string(out.join("calibration.csv")).unwrap();
    assert_eq!(executed(&run()), 0);
    assert_eq!(
        std::fs::read_to_string(out.join("calibration.csv")).unwrap(),
        csv
    );
    // gc keeps the rejected trials' Reynolds entries the replay reads (their simulations go).
    ok_stdout(&["cache", "gc", path_str(&study), "--cache", path_str(&cache)]);
    assert_eq!(executed(&run()), 0, "gc lost a trial the replay needs");
    assert_eq!(
        std::fs::read_to_string(out.join("calibration.csv")).unwrap(),
        csv
    );
    let plan = ok_stdout(&[
        "plan",
        path_str(&study),
        "--cache",
        path_str(&cache),
        "--no-estimate",
    ]);
    assert!(plan.contains("6 points, 6 accepted"), "{plan}");
}

#[test]
fn contradictory_calibration_settings_exit_2() {
    let dir = tempfile::tempdir().expect("temp dir");
    let study = dir.path().join("bad.yaml");
    let plan = |driving: &str, needles: &[&str]| {
        let text = STUDY.replace(
            "driving: { kind: ornstein-uhlenbeck, decay: 1.0, seed: 1 }",
            driving,
        );
        std::fs::write(&study, text).unwrap();
        fails_with(&["plan", path_str(&study)], 2, needles);
    };
    plan(
        "driving: { kind: ornstein-uhlenbeck, energy: 1e-4, calibration: { tolerance: 0.05 } }",
        &[
            "bad.yaml:6:",
            "base.driving.calibration",
            "explicit driving.energy",
        ],
    );
    plan(
        "driving: { kind: ornstein-uhlenbeck, calibration: { tolerance: 0 } }",
        &["base.driving.calibration.tolerance", "between 0 and 1"],
    );
    plan(
        "driving: { kind: ornstein-uhlenbeck, calibration: { max_trials: 0 } }",
        &["base.driving.calibration.max_trials", "1 to 20"],
    );
    plan(
        "driving: { kind: ornstein-uhlenbeck, calibration: { tolerence: 0.1 } }",
        &["unknown field `tolerence`", "did you mean `tolerance`?"],
    );
}
