//! Helpers shared by the end-to-end tests: find the `reynolds` binary and run it.

// Each test binary that includes this module uses only some of the helpers.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The `reynolds` binary of the same profile as this test: tests run from
/// `target/<profile>/deps/`, the binary is `target/<profile>/reynolds`.
pub(crate) fn reynolds_bin() -> PathBuf {
    let exe = std::env::current_exe().expect("path of the test executable");
    let profile_dir = exe
        .parent()
        .and_then(Path::parent)
        .expect("test executable lives in target/<profile>/deps");
    let bin = profile_dir.join(format!("reynolds{}", std::env::consts::EXE_SUFFIX));
    assert!(
        bin.is_file(),
        "the reynolds binary is missing at {}: build it first with \
         `cargo build --release -p reynolds` (`cargo test --workspace --release` builds it too)",
        bin.display()
    );
    bin
}

/// Run `reynolds` with `args`; returns its output (never panics on a non-zero exit).
pub(crate) fn reynolds(args: &[&str]) -> Output {
    Command::new(reynolds_bin())
        .args(args)
        .output()
        .expect("reynolds runs")
}

/// Standard output as text, asserting success with the stderr shown if not.
pub(crate) fn ok_stdout(args: &[&str]) -> String {
    let out = reynolds(args);
    assert!(
        out.status.success(),
        "reynolds {args:?} failed ({}): {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("UTF-8 output")
}

/// Assert `reynolds args` exits with `code` and its stderr contains each of `needles`.
pub(crate) fn fails_with(args: &[&str], code: i32, needles: &[&str]) {
    let out = reynolds(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(code), "reynolds {args:?}: {err}");
    for n in needles {
        assert!(
            err.contains(n),
            "reynolds {args:?}: stderr lacks {n:?}: {err}"
        );
    }
}

/// A temporary path as the `&str` argument lists take.
pub(crate) fn path_str(p: &Path) -> &str {
    p.to_str().expect("temporary paths are UTF-8")
}

/// The task count of `reynolds run`'s `executed N tasks, ...` line.
pub(crate) fn executed(stdout: &str) -> usize {
    let line = stdout
        .lines()
        .find(|l| l.starts_with("executed "))
        .unwrap_or_else(|| panic!("no 'executed' line in: {stdout}"));
    line.split_whitespace()
        .nth(1)
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("bad line {line}"))
}

/// summary.csv without the time columns (cpu_seconds, wall_seconds), which measure this
/// machine's speed rather than the physics, and so differ between any two runs.
pub(crate) fn physics_columns(csv: &str) -> Vec<String> {
    let header: Vec<&str> = csv.lines().next().unwrap_or("").split(',').collect();
    let drop: Vec<usize> = ["cpu_seconds", "wall_seconds"]
        .iter()
        .filter_map(|c| header.iter().position(|h| h == c))
        .collect();
    csv.lines()
        .map(|l| {
            l.split(',')
                .enumerate()
                .filter(|(i, _)| !drop.contains(i))
                .map(|(_, v)| v)
                .collect::<Vec<_>>()
                .join(",")
        })
        .collect()
}

/// `cache verify` found entries and none bad (its exit code 0 alone would pass an empty cache).
pub(crate) fn assert_clean(verify: &str) {
    let counts = verify
        .lines()
        .find(|l| l.contains("entries verified"))
        .unwrap_or_else(|| panic!("no count line: {verify}"));
    let ok: usize = counts
        .split_whitespace()
        .next()
        .and_then(|n| n.parse().ok())
        .unwrap_or(0);
    assert!(ok > 0 && counts.ends_with(", 0 bad"), "{verify}");
}
