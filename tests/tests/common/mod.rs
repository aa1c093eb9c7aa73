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

/// The CI study, `studies/tiny.yaml`.
pub(crate) fn tiny() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../studies/tiny.yaml")
}

/// `reynolds run STUDY --cache CACHE --results RESULTS`.
pub(crate) fn run_in<'a>(cache: &'a Path, results: &'a Path, study: &'a Path) -> Vec<&'a str> {
    let (c, r, s) = (path_str(cache), path_str(results), path_str(study));
    vec!["run", s, "--cache", c, "--results", r]
}

/// The physics columns of the tiny study's summary.csv under `results`.
pub(crate) fn tiny_summary(results: &Path) -> Vec<String> {
    physics_columns(
        &std::fs::read_to_string(results.join("tiny/summary.csv")).expect("summary.csv"),
    )
}

/// A version 1.0 .npy file: magic, header dict padded to a multiple of 64 bytes, raw data.
pub(crate) fn npy(descr: &str, shape: &str, data: &[u8]) -> Vec<u8> {
    let mut header = format!("{{'descr': {descr}, 'fortran_order': False, 'shape': {shape}, }}");
    let pad = (64 - (10 + header.len() + 1) % 64) % 64;
    header.push_str(&" ".repeat(pad));
    header.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend((header.len() as u16).to_le_bytes());
    out.extend(header.as_bytes());
    out.extend(data);
    out
}

/// Little-endian f64 bytes.
pub(crate) fn le_f64(v: impl IntoIterator<Item = f64>) -> Vec<u8> {
    v.into_iter().flat_map(f64::to_le_bytes).collect()
}

/// The rows of a CSV table, each cell by its column's name.
pub(crate) fn csv_table(csv: &str) -> Vec<std::collections::HashMap<String, String>> {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    lines
        .map(|l| {
            let cells = l.split(',').map(str::to_owned);
            header.iter().map(ToString::to_string).zip(cells).collect()
        })
        .collect()
}
