//! End-to-end tests of `--set PATH=VALUE` (issue 15, item 4): a `--set` of the tiny study runs
//! the changed study; overriding a setting with the file's own value changes no task key (the
//! run finds everything cached); `status` and `report` take the same overrides; a bad override
//! exits 2 with one line naming the `--set` argument.

mod common;

use common::{executed, fails_with, ok_stdout, path_str, run_in, tiny};

/// `reynolds run` of the tiny study with `sets`.
fn run_with<'a>(
    cache: &'a std::path::Path,
    results: &'a std::path::Path,
    study: &'a std::path::Path,
    sets: &[&'a str],
) -> Vec<&'a str> {
    let mut args = run_in(cache, results, study);
    for s in sets {
        args.extend(["--set", s]);
    }
    args
}

/// The `to run` column of `status`'s `all` line.
fn to_run(status: &str) -> usize {
    let line = status
        .lines()
        .find(|l| l.starts_with("all "))
        .unwrap_or_else(|| panic!("no 'all' line in: {status}"));
    line.split_whitespace()
        .nth(3)
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("bad line {line}"))
}

#[test]
fn a_set_runs_the_changed_study_and_the_files_own_value_keeps_every_key() {
    let dir = tempfile::tempdir().expect("temporary directory");
    let (cache, results) = (dir.path().join("cache"), dir.path().join("results"));
    let study = tiny();
    // Two of the eight points: nx 8, Mach 0.3, both alpha_min; a results folder of their own.
    let sets = ["grid.resolution=[8]", "grid.mach=[0.3]", "name=tiny-nx8"];
    let out = ok_stdout(&run_with(&cache, &results, &study, &sets));
    assert!(executed(&out) > 0, "{out}");
    let summary = std::fs::read_to_string(results.join("tiny-nx8/summary.csv"))
        .expect("the changed study's summary.csv");
    let rows: Vec<Vec<&str>> = summary
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(rows.len(), 2, "{summary}");
    let header: Vec<&str> = summary.lines().next().unwrap_or("").split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).expect(name);
    for row in &rows {
        assert_eq!(row[col("nx")], "8", "{summary}");
        assert_eq!(row[col("mach")], "0.3", "{summary}");
    }
    assert!(
        !results.join("tiny").exists(),
        "the study's name was changed too"
    );

    // The same study with settings equal to the file's (kernel cubic, the file's alpha_min
    // axis, time.end 1) is the same tasks: nothing runs.
    let same = [
        "grid.resolution=[8]",
        "grid.mach=[0.3]",
        "name=tiny-nx8",
        "base.kernel=cubic",
        "grid.viscosity.alpha_min=[0.1, 1.0]",
        "base.time.end=1.0",
    ];
    let out = ok_stdout(&run_with(&cache, &results, &study, &same));
    assert_eq!(executed(&out), 0, "{out}");
    let again = std::fs::read_to_string(results.join("tiny-nx8/summary.csv")).expect("summary");
    let keys = |csv: &str| -> Vec<String> {
        csv.lines()
            .map(|l| l.rsplit(',').next().unwrap_or("").to_owned())
            .collect()
    };
    assert_eq!(keys(&again), keys(&summary));

    // status and report take the overrides too: the changed study is complete, the file's own
    // is not (its nx 12 and Mach 1 points never ran).
    let c = path_str(&cache);
    let s = path_str(&study);
    let status = ok_stdout(&[
        "status",
        s,
        "--cache",
        c,
        "--set",
        "grid.resolution=[8]",
        "--set",
        "grid.mach=[0.3]",
    ]);
    assert_eq!(to_run(&status), 0, "{status}");
    let status = ok_stdout(&["status", s, "--cache", c]);
    assert!(to_run(&status) > 0, "{status}");
    let r = dir.path().join("report");
    let report = ok_stdout(&[
        "report",
        s,
        "--cache",
        c,
        "--results",
        path_str(&r),
        "--set",
        "grid.resolution=[8]",
        "--set",
        "grid.mach=[0.3]",
    ]);
    assert!(report.contains("(2 of 2 points complete)"), "{report}");

    // A changed setting is a different task: Mach 0.5 runs again.
    let other = ["grid.resolution=[8]", "grid.mach=[0.5]", "name=tiny-nx8"];
    let out = ok_stdout(&run_with(&cache, &results, &study, &other));
    assert!(executed(&out) > 0, "{out}");
}

#[test]
fn a_bad_set_exits_2_naming_the_argument() {
    let dir = tempfile::tempdir().expect("temporary directory");
    let cache = dir.path().join("cache");
    let study = tiny();
    let (s, c) = (path_str(&study), path_str(&cache));
    for (set, needles) in [
        (
            "grid.mach=[x]",
            &["error: --set grid.mach=[x]: grid.mach: value x: invalid type: string"][..],
        ),
        (
            "base.resoltion=32",
            &["error: --set base.resoltion=32: base: unknown field `resoltion`", "did you mean `resolution`?"],
        ),
        ("grid.resolution=[2]", &["error: --set grid.resolution=[2]: grid.resolution: 2 particles per side: allowed 4 to 1024"]),
        ("base.resolution=32", &["error: --set base.resolution=32: the grid axis `resolution` sets it"]),
        ("nothing=1", &["error: --set nothing=1: unknown field `nothing`"]),
        ("base.mach", &["error: --set base.mach: expected PATH=VALUE"]),
        ("grid.mach=[0.3", &["error: --set grid.mach=[0.3: grid.mach: did not find expected"]),
        ("grid.mach=[.inf]", &["error: --set grid.mach=[.inf]: grid.mach[0]: inf is not a finite number"]),
        ("grid.mach=[]", &["error: --set grid.mach=[]: grid.mach: an axis needs at least one value"]),
        ("base.viscosity.switch=fast", &["error: --set base.viscosity.switch=fast: base.viscosity.switch: unknown variant `fast`"]),
    ] {
        for command in ["plan", "run"] {
            let args = [command, s, "--cache", c, "--set", set];
            fails_with(&args, 2, needles);
            let out = common::reynolds(&args);
            let err = String::from_utf8_lossy(&out.stderr);
            assert_eq!(err.lines().count(), 1, "one line: {err}");
            assert!(!err.contains("panicked"), "{err}");
        }
    }
}
