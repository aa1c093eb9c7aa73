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
    assert!(out.lines().any(|l| l == "threads: 1"), "{out}");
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
