//! The thin binary itself: it parses the command line and maps outcomes to exit codes (0, 1, 2),
//! the contract of docs/design.md CLI. (Being an integration test of this package, it also makes
//! `cargo test` build the `reynolds` binary that the end-to-end tests in `tests/` run.)

use std::process::Command;

fn run(args: &[&str]) -> (Option<i32>, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_reynolds"))
        .args(args)
        .env_remove("REYNOLDS_CACHE")
        .output()
        .unwrap_or_else(|e| panic!("cannot run reynolds: {e}"));
    let text = |b: &[u8]| String::from_utf8_lossy(b).into_owned();
    (out.status.code(), text(&out.stdout), text(&out.stderr))
}

#[test]
fn help_lists_every_command_and_exits_0() {
    let (code, out, _) = run(&["--help"]);
    assert_eq!(code, Some(0));
    for command in [
        "run",
        "plan",
        "status",
        "report",
        "cache",
        "bench",
        "estimate-re",
        "spectrum",
    ] {
        assert!(out.contains(command), "--help lacks {command}: {out}");
    }
}

#[test]
fn bad_arguments_exit_2_with_one_clear_line() {
    // clap's usage error.
    let (code, _, err) = run(&["bench", "--kernel", "gaussian"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("unknown kernel 'gaussian' (expected cubic, quintic or wendland-c4)"),
        "{err}"
    );
    // A command's own input error, through `CliError`.
    let (code, _, err) = run(&["plan", "/nonexistent/study.yaml"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.starts_with("error: "), "{err}");
}
