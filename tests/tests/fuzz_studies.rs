//! A fuzz target for study files, as a bounded proptest: valid studies (the shipped ones and
//! two small ones) are mutated (lines deleted, duplicated or swapped, tokens replaced by random
//! bytes, `.nan`, `-1e308`, deep brackets, YAML indicators or random unicode inserted) and
//! loaded and expanded through the library, which must never panic: it either accepts the
//! study or returns an error whose message starts by naming the file.
//!
//! Each case must also take less than [`BOUND`], to catch inputs that make parsing slow.
//!
//! Deterministic: a fixed seed and 2000 cases by default (under a second in release on 2
//! shared cores, 0.3 ms a case); `PROPTEST_CASES=N` runs more, `FUZZ_SEED=N` another sequence.
//! 90 000 cases (seeds 1 to 3) found no failure and nothing slower than 50 ms.

mod seeds;

use std::path::Path;
use std::time::{Duration, Instant};

use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};
use reynolds::study;

/// The most one case may take: thousands of times what one takes (a behaviour bound, not a
/// benchmark; debug builds are about ten times slower and still far below it).
const BOUND: Duration = Duration::from_secs(1);

/// One edit of a study's bytes; indices are taken modulo what is there.
#[derive(Debug, Clone)]
enum Mutation {
    DeleteLine(Index),
    DuplicateLine(Index),
    SwapLines(Index, Index),
    /// Replace a whitespace-separated token.
    ReplaceToken(Index, Vec<u8>),
    /// Insert at a byte offset.
    Insert(Index, Vec<u8>),
}

/// What goes into a study: values no study means, YAML indicators, deep brackets, random
/// unicode and random bytes.
fn fragment() -> impl Strategy<Value = Vec<u8>> {
    let special = prop::sample::select(vec![
        ".nan",
        ".NaN",
        "-1e308",
        "1e308",
        "1e999",
        ".inf",
        "-.inf",
        "-0",
        "0",
        "-1",
        "1e-300",
        "18446744073709551616",
        "0x10",
        "~",
        "null",
        "true",
        "[]",
        "{}",
        "''",
        "!tag ",
        "!!float ",
        "&a ",
        "*a",
        "<<: *a",
        "? ",
        "- ",
        ": ",
        ",",
        "\"",
        "'",
        "#",
        "|",
        ">",
        "\t",
        "\n",
        "---\n",
        "{",
        "}",
        "[",
        "]",
        "\u{feff}",
        "\u{2028}",
        "é",
        "\0",
    ]);
    prop_oneof![
        4 => special.prop_map(|s| s.as_bytes().to_vec()),
        1 => (1..300usize, any::<bool>()).prop_map(|(n, flow_map)| {
            let (open, close) = if flow_map { ("{a: ", "}") } else { ("[", "]") };
            format!("{}1{}", open.repeat(n), close.repeat(n)).into_bytes()
        }),
        2 => "\\PC{0,12}".prop_map(String::into_bytes),
        2 => prop::collection::vec(any::<u8>(), 0..16),
    ]
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        any::<Index>().prop_map(Mutation::DeleteLine),
        any::<Index>().prop_map(Mutation::DuplicateLine),
        (any::<Index>(), any::<Index>()).prop_map(|(a, b)| Mutation::SwapLines(a, b)),
        (any::<Index>(), fragment()).prop_map(|(i, f)| Mutation::ReplaceToken(i, f)),
        (any::<Index>(), fragment()).prop_map(|(i, f)| Mutation::Insert(i, f)),
    ]
}

fn apply(text: &mut Vec<u8>, m: &Mutation) {
    let mut lines: Vec<Vec<u8>> = text.split(|&b| b == b'\n').map(<[u8]>::to_vec).collect();
    let n = lines.len();
    match m {
        Mutation::DeleteLine(i) => {
            lines.remove(i.index(n));
        }
        Mutation::DuplicateLine(i) => {
            let line = lines[i.index(n)].clone();
            lines.insert(i.index(n), line);
        }
        Mutation::SwapLines(a, b) => lines.swap(a.index(n), b.index(n)),
        Mutation::ReplaceToken(i, with) => {
            let tokens: Vec<(usize, usize)> = tokens(text);
            if let Some(&(start, end)) = tokens.get(i.index(tokens.len().max(1))) {
                text.splice(start..end, with.iter().copied());
            }
            return;
        }
        Mutation::Insert(i, what) => {
            let at = i.index(text.len() + 1);
            text.splice(at..at, what.iter().copied());
            return;
        }
    }
    *text = lines.join(&b'\n');
}

/// Byte ranges of the whitespace-separated tokens of `text`.
fn tokens(text: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut start = None;
    for (i, b) in text.iter().enumerate() {
        match (b.is_ascii_whitespace(), start) {
            (false, None) => start = Some(i),
            (true, Some(s)) => {
                out.push((s, i));
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s) = start {
        out.push((s, text.len()));
    }
    out
}

fn fs_write(path: &Path, bytes: &[u8]) {
    std::fs::write(path, bytes).expect("write study");
}

/// Load and expand `bytes` as the study file `path`: an error must start with the file's name
/// (or, when it cannot be read, name it).
fn check(path: &Path, bytes: &[u8]) -> Result<(), TestCaseError> {
    fs_write(path, bytes);
    let name = path.display().to_string();
    let start = Instant::now();
    let outcome = study::load(path).and_then(|loaded| study::expand(&loaded).map(drop));
    let took = start.elapsed();
    prop_assert!(took < BOUND, "took {took:?}");
    match outcome {
        Ok(()) => Ok(()),
        Err(e @ study::StudyError::Io { .. }) => {
            prop_assert!(e.to_string().contains(&name), "{e}");
            Ok(())
        }
        Err(e) => {
            let message = e.to_string();
            prop_assert!(message.starts_with(&name), "{message}");
            let rest = &message[name.len()..];
            prop_assert!(rest.starts_with(':'), "{message}");
            Ok(())
        }
    }
}

#[test]
fn mutated_studies_never_panic_and_their_errors_name_the_file() {
    let env = |var: &str, default: u64| {
        std::env::var(var)
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(default)
    };
    let cases = u32::try_from(env("PROPTEST_CASES", 2000)).unwrap_or(u32::MAX);
    let config = Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    };
    let mut seed = [0u8; 32];
    seed[..8].copy_from_slice(&env("FUZZ_SEED", 1).to_le_bytes());
    let mut runner =
        TestRunner::new_with_rng(config, TestRng::from_seed(RngAlgorithm::ChaCha, &seed));

    let mut starts: Vec<&str> = seeds::SHIPPED.iter().map(|(_, text)| *text).collect();
    starts.extend([seeds::GOOD, seeds::FULL]);
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("fuzzed.yaml");
    for text in &starts {
        fs_write(&path, text.as_bytes());
        let loaded = study::load(&path).unwrap_or_else(|e| panic!("{e}"));
        study::expand(&loaded).unwrap_or_else(|e| panic!("{e}"));
    }
    let strategy = (
        prop::sample::select(starts),
        prop::collection::vec(mutation(), 1..5),
    );
    let result = runner.run(&strategy, |(start, mutations)| {
        let mut bytes = start.as_bytes().to_vec();
        for m in &mutations {
            apply(&mut bytes, m);
        }
        check(&path, &bytes)
    });
    if let Err(e) = result {
        panic!("{e}");
    }
}
