//! End-to-end tests of `reynolds run` and `reynolds plan` on studies/tiny.yaml (issue 5): a full
//! run writes one summary row per point, a rerun executes nothing, and a run killed with SIGKILL
//! after its first simulation segment continues to the same summary. Bad studies exit 2 with a
//! located message.

mod common;

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use common::{
    assert_clean, executed, fails_with, ok_stdout, path_str, physics_columns, reynolds_bin, tiny,
};

fn run_args<'a>(study: &'a str, cache: &'a str, results: &'a str) -> Vec<&'a str> {
    vec!["run", study, "--cache", cache, "--results", results]
}

/// The report: both plots in both formats, the slices (PNG, six points a file), and report.md
/// showing them with one table row per point.
fn check_report(dir: &std::path::Path) {
    for slices in ["slices.png", "slices-2.png"] {
        let png = std::fs::read(dir.join(slices)).expect(slices);
        assert_eq!(&png[..4], b"\x89PNG", "{slices}");
    }
    for plot in ["re-vs-mach", "spectra"] {
        let png = std::fs::read(dir.join(format!("{plot}.png"))).expect("png");
        assert_eq!(&png[..4], b"\x89PNG", "{plot}");
        let svg = std::fs::read_to_string(dir.join(format!("{plot}.svg"))).expect("svg");
        assert!(svg.starts_with("<svg"), "{plot}");
    }
    let md = std::fs::read_to_string(dir.join("report.md")).expect("report.md");
    assert!(md.contains("![re-vs-mach](re-vs-mach.png)"), "{md}");
    assert!(
        md.contains("![slices](slices.png)") && !md.contains("slices.svg"),
        "{md}"
    );
    assert_eq!(
        md.lines().filter(|l| l.starts_with("| mach")).count(),
        8,
        "{md}"
    );
}

/// Every row of summary.csv: Re_estimate is Eq. 3 of its own columns, Re_measured finite and
/// positive, CPU seconds within the wall time per thread. Returns Re_estimate per (alpha_min,
/// mach, nx).
fn check_rows<'a>(rows: &[&'a str]) -> std::collections::HashMap<(&'a str, &'a str, u32), f64> {
    let mut estimates = std::collections::HashMap::new();
    for row in rows {
        let cols: Vec<&str> = row.split(',').collect();
        assert_eq!(cols.len(), 29, "{row}");
        let col = |i: usize| -> f64 {
            cols[i]
                .parse()
                .unwrap_or_else(|_| panic!("column {i} in {row}"))
        };
        // Price 2012 Eq. 3 from the row's own mean alpha, rms Mach and mean h (box side 1):
        // the columns are shortest round-trip decimals, so only the division's rounding differs.
        let re = col(8);
        let eq3 = 10.0 / col(6) * col(5) / col(7);
        assert!(
            (re / eq3 - 1.0).abs() < 1e-12,
            "Re_estimate {re} vs Eq. 3 {eq3}: {row}"
        );
        estimates.insert((cols[2], cols[3], col(1) as u32), re);
        let measured: f64 = cols[9]
            .parse()
            .unwrap_or_else(|_| panic!("Re_measured in {row}"));
        assert!(measured.is_finite() && measured > 0.0, "{row}");
        // Each task's CPU seconds are its job pool's threads' over the task, so they are positive
        // and at most the task's wall time per thread (slack: both columns are rounded to ms).
        // Momentum is conserved to round-off (pair forces antisymmetric to the last bit; ~1e-16
        // seen); the isothermal gas has no closed energy budget, so energy_error is empty.
        let momentum: f64 = cols[11].parse().expect("momentum_error");
        assert!(momentum < 1e-13, "{row}");
        assert!(cols[12].is_empty(), "{row}");
        let cpu: f64 = cols[13]
            .parse()
            .unwrap_or_else(|_| panic!("cpu_seconds in {row}"));
        let wall: f64 = cols[14].parse().expect("wall_seconds");
        let threads = std::thread::available_parallelism().map_or(1, std::num::NonZero::get) as f64;
        assert!(cpu > 0.0 && cpu <= wall * threads + 0.01, "{row}");
    }
    estimates
}

#[test]
fn tiny_study_writes_one_row_per_point_and_a_rerun_executes_nothing() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (cache, results) = (dir.path().join("cache"), dir.path().join("results"));
    let study = tiny();
    let args = run_args(path_str(&study), path_str(&cache), path_str(&results));

    let first = ok_stdout(&args);
    assert!(executed(&first) > 0, "{first}");
    let summary = std::fs::read_to_string(results.join("tiny/summary.csv")).expect("summary.csv");
    let lines: Vec<&str> = summary.lines().collect();
    assert_eq!(
        lines[0],
        "point,nx,alpha_min,mach,switch,mach_rms,alpha_mean,h_mean,Re_estimate,Re_measured,\
         slope,momentum_error,energy_error,cpu_seconds,wall_seconds,key,kernel,alpha,nu_set,\
         nu_decay,nu_baseline,nu_measured,nu_coefficient,eta,courant,sound_speed,plateau_density,\
         accuracy,error"
    );
    assert_eq!(
        lines.len(),
        1 + 8,
        "one row per point of the 2x2x2 grid: {summary}"
    );
    for row in &lines[1..] {
        // The viscosity columns: no shear wave here, so nothing measured; the switch whose
        // floor is its ceiling (alpha_min 1) is the constant alpha 1, the others have none.
        // Then eta and Courant factor, and no wave or driving: no accuracy measured.
        let cols: Vec<&str> = row.split(',').collect();
        let alpha = if cols[2] == "1" { "1" } else { "" };
        assert_eq!(
            cols[16..],
            ["cubic", alpha, "0", "", "", "", "", "1.2", "0.3", "", "", "", ""],
            "{row}"
        );
    }
    check_report(&results.join("tiny"));
    let mut points: Vec<&str> = lines[1..]
        .iter()
        .map(|l| l.split(',').next().unwrap_or(""))
        .collect();
    points.sort();
    points.dedup();
    assert_eq!(points.len(), 8, "{summary}");
    let estimates = check_rows(&lines[1..]);
    // Re grows with resolution at every alpha and Mach number: h is 2/3 as large at 12^3 as at
    // 8^3, while the Mach number and alpha change by less (decaying turbulence over t = 0.5-1).
    for (&(alpha_min, mach, nx), &re) in &estimates {
        if nx == 8 {
            let finer = estimates[&(alpha_min, mach, 12)];
            assert!(
                finer > re * 1.2,
                "alpha_min {alpha_min}, Mach {mach}: Re {re} -> {finer}"
            );
        }
    }
    let spectra = std::fs::read_dir(results.join("tiny/spectra"))
        .expect("spectra/")
        .count();
    assert_eq!(spectra, 8 * 2, "velocity and rho13 per point");

    check_mcap(&results.join("tiny"));

    // With the lists rebuilt in the force: the same results, so the same keys.
    let second = ok_stdout(&[args.as_slice(), &["--lists", "rebuilt"]].concat());
    assert_eq!(executed(&second), 0, "a rerun computes nothing: {second}");
    let again = std::fs::read_to_string(results.join("tiny/summary.csv")).expect("summary.csv");
    assert_eq!(
        again, summary,
        "a rerun rebuilds the same table from the cache"
    );

    std::fs::remove_file(results.join("tiny/summary.csv")).expect("remove summary.csv");
    ok_stdout(&[
        "report",
        path_str(&study),
        "--cache",
        path_str(&cache),
        "--results",
        path_str(&results),
    ]);
    let rebuilt = std::fs::read_to_string(results.join("tiny/summary.csv")).expect("summary.csv");
    assert_eq!(
        rebuilt, summary,
        "report rebuilds the table from the cache alone"
    );

    let gc = ok_stdout(&["cache", "gc", path_str(&study), "--cache", path_str(&cache)]);
    assert!(
        gc.starts_with("removed 0 entries"),
        "the study keeps all it made: {gc}"
    );

    let plan = ok_stdout(&["plan", path_str(&study), "--cache", path_str(&cache)]);
    let all = plan.lines().find(|l| l.starts_with("all ")).unwrap_or("");
    assert!(
        all.ends_with(" 0"),
        "everything cached, nothing to run: {plan}"
    );
    // The estimate's speed now comes from the CPU seconds all 32 segments (8 points x 4)
    // recorded.
    let estimate = plan.lines().find(|l| l.starts_with("estimated cost"));
    assert!(
        estimate.is_some_and(|l| l.contains("32 cached segments")),
        "{plan}"
    );
}

/// Start `reynolds` with `args` and read its stderr until the first simulation segment is done:
/// the child, the rest of its stderr, and the lines seen so far.
fn start_until_first_segment(
    args: &[&str],
) -> (
    std::process::Child,
    std::io::Lines<BufReader<std::process::ChildStderr>>,
    Vec<String>,
) {
    let mut child = Command::new(reynolds_bin())
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("reynolds starts");
    let mut lines = BufReader::new(child.stderr.take().expect("piped stderr")).lines();
    let mut seen = Vec::new();
    for line in lines.by_ref() {
        let line = line.expect("UTF-8 progress");
        let first_segment = line.contains(" done simulate ");
        seen.push(line);
        if first_segment {
            break;
        }
    }
    (child, lines, seen)
}

#[test]
fn a_run_killed_or_interrupted_after_its_first_segment_continues_to_the_same_summary() {
    let dir = tempfile::tempdir().expect("temp dir");
    let study = tiny();
    let reference = dir.path().join("reference");
    ok_stdout(&run_args(
        path_str(&study),
        path_str(&reference.join("cache")),
        path_str(&reference.join("results")),
    ));
    let full =
        std::fs::read_to_string(reference.join("results/tiny/summary.csv")).expect("summary");

    let (cache, results) = (dir.path().join("cache"), dir.path().join("results"));
    let args = run_args(path_str(&study), path_str(&cache), path_str(&results));
    let (mut child, _, seen) = start_until_first_segment(&args);
    child.kill().expect("SIGKILL"); // Child::kill is SIGKILL on Unix: no chance to clean up.
    let status = child.wait().expect("reaped");
    assert!(!status.success(), "killed, not finished: {seen:?}");
    assert!(
        !results.join("tiny/summary.csv").exists(),
        "the kill came before the end of the run: {seen:?}"
    );

    let rerun = ok_stdout(&args);
    let executed_again = executed(&rerun);
    let executed_full = 204 - 48; // every task but the snapshots segments write on the way
    assert!(
        executed_again < executed_full,
        "the rerun reuses the cached segment(s): {rerun}"
    );
    let resumed = std::fs::read_to_string(results.join("tiny/summary.csv")).expect("summary");
    assert_eq!(physics_columns(&resumed), physics_columns(&full));
    assert_clean(&ok_stdout(&[
        "cache",
        "verify",
        "--cache",
        path_str(&cache),
    ]));

    // Ctrl-C (SIGINT) after the first segment: the run stops by itself with exit code 130 and a
    // message saying how to continue, the cache verifies, and the same command finishes the study.
    let (cache, results) = (dir.path().join("cache-int"), dir.path().join("results-int"));
    let args = run_args(path_str(&study), path_str(&cache), path_str(&results));
    let (mut child, lines, mut seen) = start_until_first_segment(&args);
    let sent = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .expect("kill runs");
    assert!(sent.success());
    seen.extend(lines.map_while(Result::ok));
    let status = child.wait().expect("reaped");
    assert_eq!(status.code(), Some(130), "{seen:#?}");
    assert!(
        seen.iter()
            .any(|l| l.contains("interrupted:") && l.contains("rerun")),
        "{seen:#?}"
    );
    assert_clean(&ok_stdout(&[
        "cache",
        "verify",
        "--cache",
        path_str(&cache),
    ]));
    let rerun = ok_stdout(&args);
    assert!(executed(&rerun) < executed_full, "{rerun}");
    let resumed = std::fs::read_to_string(results.join("tiny/summary.csv")).expect("summary");
    assert_eq!(physics_columns(&resumed), physics_columns(&full));
}

fn write_study(dir: &Path, text: &str) -> PathBuf {
    let path = dir.join("study.yaml");
    std::fs::write(&path, text).expect("write study");
    path
}

const GOOD: &str = "name: t\nbase:\n  viscosity: { switch: constant, alpha: 1.0 }\n  time: { end: 0.2 }\ngrid:\n  mach: [0.3]\nanalysis:\n  spectra: { from: 0.1, to: 0.2, every: 0.1 }\n";

#[test]
fn bad_studies_exit_2_with_file_line_column_and_a_suggestion() {
    let dir = tempfile::tempdir().expect("temp dir");
    let plan = |text: &str, needles: &[&str]| {
        let path = write_study(dir.path(), text);
        fails_with(&["plan", path_str(&path)], 2, needles);
    };
    plan(
        &GOOD.replace("alpha: 1.0", "alpah: 1.0"),
        &[
            "study.yaml:3:",
            "base.viscosity",
            "unknown field `alpah`",
            "did you mean `alpha`?",
        ],
    );
    plan(
        &GOOD.replace("  mach: [0.3]", "  machh: [0.3]"),
        &[
            "study.yaml:6:3",
            "grid.machh",
            "unknown parameter",
            "did you mean `mach`?",
        ],
    );
    plan(
        &GOOD.replace(
            "switch: constant, alpha: 1.0",
            "switch: cullen-dehnen, alpha_min: 0.5, alpha_max: 0.2",
        ),
        &["base.viscosity.alpha_max", "at least viscosity.alpha_min"],
    );
    plan(
        &GOOD.replace("switch: constant", "switch: morris-monaghn"),
        &[
            "study.yaml:3:",
            "unknown variant",
            "did you mean `morris-monaghan`?",
        ],
    );
    plan(
        &GOOD.replace(
            "  time:",
            "  driving: { kind: ornstein-uhlenbeck, decay: -1.0 }\n  time:",
        ),
        &["study.yaml:4:", "base.driving.decay", "must be positive"],
    );
    plan(
        &GOOD.replace("  time:", "  driving: { kind: ornstein-uhlenbek }\n  time:"),
        &[
            "study.yaml:4:",
            "unknown variant",
            "did you mean `ornstein-uhlenbeck`?",
        ],
    );
    plan(
        &GOOD.replace("[0.3]", "[0.3, -1]"),
        &["study.yaml:6:3", "grid.mach", "must be positive"],
    );
    plan(
        &GOOD.replace("to: 0.2", "to: 0.5"),
        &["analysis.spectra", "to <= time.end"],
    );
    // A name is never a path: results/<name>/ must stay inside results/.
    for name in [
        "../../escaped",
        "/tmp/abs",
        "a/b",
        "..",
        ".hidden",
        "tab\\there",
        "''",
    ] {
        plan(
            &GOOD.replace("name: t", &format!("name: {name}")),
            &["study.yaml:1:", "name:", "a name is"],
        );
    }
    let long = "x".repeat(201);
    plan(
        &GOOD.replace("name: t", &format!("name: {long}")),
        &["1 to 200"],
    );
    fails_with(
        &["plan", "/nonexistent/study.yaml"],
        2,
        &["cannot read study", "/nonexistent/study.yaml"],
    );
    let ok = write_study(dir.path(), GOOD);
    let out = ok_stdout(&[
        "plan",
        path_str(&ok),
        "--cache",
        path_str(&dir.path().join("none")),
    ]);
    assert!(out.contains("study t: 1 points"), "{out}");
    assert!(!dir.path().join("none").exists(), "plan creates no cache");
}

/// Messages of one topic in an MCAP file: (schema name, schema encoding, log time, JSON).
fn messages(path: &Path, topic: &str) -> Vec<(String, String, u64, serde_json::Value)> {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    mcap::MessageStream::new(&bytes)
        .expect("an MCAP file with its footer")
        .map(|m| m.expect("a readable message"))
        .filter(|m| m.channel.topic == topic)
        .map(|m| {
            let schema = m
                .channel
                .schema
                .as_ref()
                .expect("every channel has a schema");
            assert_eq!(m.channel.message_encoding, "json");
            let json = serde_json::from_slice(&m.data).expect("JSON message");
            (
                schema.name.clone(),
                schema.encoding.clone(),
                m.log_time,
                json,
            )
        })
        .collect()
}

/// docs/design.md MCAP: per point `/diagnostics` every step from t = 0 to time.end with
/// log_time = t x 1e9 ns, `/spectrum` per analysed snapshot and field; events.mcap per task.
fn check_mcap(dir: &Path) {
    let sim = dir.join("points/mach0.3_resolution8_viscosity.alpha_min0.1/simulation.mcap");
    let diag = messages(&sim, "/diagnostics");
    assert!(diag.len() > 10, "one message per step: {}", diag.len());
    assert!(diag
        .iter()
        .all(|m| m.0 == "reynolds.Diagnostics" && m.1 == "jsonschema"));
    assert!(
        diag.windows(2).all(|w| w[0].2 < w[1].2),
        "log times increase"
    );
    for (_, _, log_time, json) in &diag {
        let t = json["t"].as_f64().expect("t");
        assert_eq!(*log_time, (t * 1e9).round() as u64);
        for field in [
            "dt",
            "kinetic_energy",
            "mach_rms",
            "alpha_mean",
            "alpha_max",
            "h_mean",
            "energy_injected",
            "energy_dissipated",
        ] {
            assert!(json[field].is_number(), "{field} in {json}");
        }
    }
    assert_eq!(diag[0].2, 0, "the series opens at t = 0");
    assert!(
        diag[diag.len() - 1].3["t"].as_f64() >= Some(1.0),
        "and reaches time.end"
    );
    let spectra = messages(&sim, "/spectrum");
    assert_eq!(
        spectra.len(),
        6 * 2,
        "6 snapshots (0.5 to 1.0 every 0.1) x 2 fields"
    );
    assert!(spectra.windows(2).all(|w| w[0].2 <= w[1].2));
    assert!(spectra
        .iter()
        .all(|m| m.3["k"].is_array() && m.3["E"].is_array()));
    let events = messages(&dir.join("events.mcap"), "/events");
    let finished = events.iter().filter(|m| m.3["event"] == "finished").count();
    assert_eq!(finished, 204 - 48, "every task this run computed");
    let leftovers: Vec<_> = std::fs::read_dir(dir)
        .expect("results folder")
        .filter_map(Result::ok)
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
}

#[test]
fn a_failing_task_exits_1_lists_its_log_and_keeps_going() {
    let dir = tempfile::tempdir().expect("temp dir");
    // eta 2.4 at nx = 4: the kernel support exceeds half the box, which the engine refuses.
    let bad = GOOD
        .replace(
            "name: t\nbase:\n",
            "name: t\nbase:\n  resolution: 4\n  eta: 2.4\n",
        )
        .replace("[0.3]", "[0.3, 0.5]");
    let study = write_study(dir.path(), &bad);
    let (cache, results) = (dir.path().join("cache"), dir.path().join("results"));
    let args = run_args(path_str(&study), path_str(&cache), path_str(&results));
    fails_with(
        &args,
        1,
        &["error: 2 task(s) failed", "kernel support", "(log: "],
    );
    let logs = std::fs::read_dir(results.join("t/logs"))
        .expect("logs/")
        .count();
    assert_eq!(logs, 2, "both points were tried: keep-going is the default");
    let fast = [args.as_slice(), &["--fail-fast", "--jobs", "1"]].concat();
    fails_with(&fast, 1, &["error: 1 task(s) failed"]);
}
