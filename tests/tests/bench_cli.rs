//! `reynolds bench` keeps its contract (docs/design.md CLI): a line `<number> particle-steps/s`,
//! the threads used and the time split; bad input exits 2 with one clear line on stderr.

mod common;

#[test]
fn bench_prints_the_contract_lines() {
    let out = common::ok_stdout(&["bench", "--nx", "8", "--steps", "3", "--threads", "1"]);
    let rate = out
        .lines()
        .find_map(|l| l.strip_suffix(" particle-steps/s"))
        .unwrap_or_else(|| panic!("no particle-steps/s line in:\n{out}"));
    let rate: f64 = rate
        .parse()
        .unwrap_or_else(|_| panic!("not a plain number: {rate:?}"));
    assert!(rate > 0.0 && rate.is_finite());
    assert!(
        out.lines().any(|l| l == "threads: 1; neighbour lists kept"),
        "{out}"
    );
    assert!(
        out.lines()
            .any(|l| l.starts_with("engine memory, bytes per particle: particles ")),
        "no engine memory line in:\n{out}"
    );
    let split = out
        .lines()
        .find(|l| l.starts_with("time split:"))
        .expect("time split line");
    for phase in ["neighbours", "density", "force"] {
        assert!(split.contains(phase), "{split}");
    }
}

#[test]
fn bench_rejects_bad_input_with_exit_code_2() {
    for args in [
        &["bench", "--nx", "2"][..],
        &["bench", "--steps", "0"],
        &["bench", "--kernel", "gaussian"],
        &["bench", "--switch", "balsara"],
        &["bench", "--switch", "morris-monaghan", "--alpha-min", "-1"],
        &["bench", "--lists", "none"],
    ] {
        let out = common::reynolds(args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.trim().is_empty(), "{args:?}: no message");
    }
}

#[test]
fn bench_measures_the_physics_modules_it_is_asked_for() {
    let out = common::ok_stdout(&[
        "bench",
        "--nx",
        "8",
        "--steps",
        "2",
        "--threads",
        "1",
        "--switch",
        "cullen-dehnen",
        "--driving",
        "--nu",
        "0.001",
    ]);
    let physics = out
        .lines()
        .find(|l| l.starts_with("physics:"))
        .unwrap_or_else(|| panic!("no physics line in:\n{out}"));
    assert_eq!(
        physics,
        "physics: switch cullen-dehnen (alpha_min 0.05), driving on, explicit nu 0.001"
    );
}

#[test]
fn bench_json_reports_the_spread_and_the_split() {
    let out = common::ok_stdout(&[
        "bench",
        "--nx",
        "8",
        "--steps",
        "5",
        "--threads",
        "1",
        "--json",
    ]);
    let m: serde_json::Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"));
    let rate = &m["rate"];
    let get = |v: &serde_json::Value, k: &str| {
        v[k].as_f64()
            .unwrap_or_else(|| panic!("{k} missing in {v}"))
    };
    // Order statistics of 5 positive samples are ordered.
    let (min, q1, median, q3, max) = (
        get(rate, "min"),
        get(rate, "q1"),
        get(rate, "median"),
        get(rate, "q3"),
        get(rate, "max"),
    );
    assert!(
        0.0 < min && min <= q1 && q1 <= median && median <= q3 && q3 <= max,
        "{rate}"
    );
    assert_eq!(m["particles"], 512);
    assert_eq!(m["steps"], 5);
    // The shares of the four phases cover the measured time (rounding only).
    let shares: f64 = ["neighbours", "density", "force", "other"]
        .iter()
        .map(|p| get(&m[*p], "share"))
        .sum();
    assert!((shares - 1.0).abs() < 1e-9, "{shares}");
    // Where Linux reports it, the peak memory is at least the particle arrays (~16 f64 each).
    if let Some(rss) = m["peak_rss_bytes"].as_u64() {
        assert!(rss > 512 * 16 * 8, "{rss}");
    }
    // The engine's memory by part: the particle arrays (16 f64 and an id each, isothermal with a
    // constant alpha) and the records (14 f64 each) exactly, every part of the list present.
    let memory = &m["memory"];
    assert_eq!(memory["particles"], 512 * (4 + 16 * 8), "{memory}");
    assert_eq!(memory["records"], 512 * 112, "{memory}");
    for part in ["lists", "outputs", "search", "solve", "driving"] {
        assert!(memory[part].is_u64(), "{part} missing in {memory}");
    }
}

#[test]
fn bench_driven_measures_a_spun_up_turbulent_box() {
    let out = common::ok_stdout(&[
        "bench",
        "--nx",
        "8",
        "--steps",
        "2",
        "--threads",
        "1",
        "--json",
        "--driven",
        "--spin-up",
        "0.05",
        "--mach",
        "0.3",
    ]);
    let m: serde_json::Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"));
    assert_eq!(m["driven"], true);
    assert_eq!(m["driving"], true);
    let t = m["t_start"].as_f64().unwrap_or(-1.0);
    assert!(t >= 0.05, "measured after the spin-up: t = {t}");
    // From rest, the driving has set the gas moving by then.
    assert!(m["mach_rms"].as_f64().unwrap_or(0.0) > 0.0, "{m}");
    common::fails_with(&["bench", "--spin-up", "1"], 2, &["--driven"]);
}

/// With `--lists rebuilt` no lists are held between the loops (16^3 has slabs, where the loops
/// read the kept lists), the same pairs are listed, and the report says which lists it used.
#[test]
fn bench_with_the_lists_rebuilt_holds_none() {
    let bench = |lists: &str| {
        let args = ["bench", "--nx", "16", "--steps", "2", "--threads", "1"];
        let out = common::ok_stdout(&[&args[..], &["--json", "--lists", lists]].concat());
        serde_json::from_str::<serde_json::Value>(&out).unwrap_or_else(|e| panic!("{e}: {out}"))
    };
    let (kept, rebuilt) = (bench("kept"), bench("rebuilt"));
    assert_eq!(
        (&kept["lists"], &rebuilt["lists"]),
        (&"kept".into(), &"rebuilt".into())
    );
    assert!(kept["memory"]["lists"].as_u64().unwrap_or(0) > 0, "{kept}");
    assert_eq!(rebuilt["memory"]["lists"], 0, "{rebuilt}");
    assert_eq!(
        kept["neighbours_per_particle"], rebuilt["neighbours_per_particle"],
        "the same pairs listed"
    );
}
