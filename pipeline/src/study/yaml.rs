//! The one module that knows serde_yaml (docs/design.md Dependencies: keep it swappable for a
//! maintained fork).
//! It turns YAML text into typed values and serde_yaml's errors into [`StudyError`]s that name the
//! file, line, column and field path, with a did-you-mean for a misspelt key or variant.

use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;

/// A problem with a study file; every variant names the file. Bad input: exit 2.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// The file could not be read.
    #[error("cannot read study {}: {source}", path.display())]
    Io {
        /// The study file.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The file is not a valid study: syntax, an unknown field, a value of the wrong type or an
    /// impossible setting. `field` is the dotted path; `line`/`column` are 1-based, 0 if unknown.
    #[error("{}{}: {message}", path.display(), at(*line, *column))]
    Invalid {
        /// The study file.
        path: PathBuf,
        /// 1-based line, 0 when not known.
        line: usize,
        /// 1-based column, 0 when not known.
        column: usize,
        /// What is wrong, starting with the field path, ending with what is allowed.
        message: String,
    },
}

fn at(line: usize, column: usize) -> String {
    match (line, column) {
        (0, _) => String::new(),
        (l, 0) => format!(":{l}"),
        (l, c) => format!(":{l}:{c}"),
    }
}

/// Parse `text` (the contents of `path`) into `T`.
pub fn parse<T: DeserializeOwned>(path: &Path, text: &str) -> Result<T, StudyError> {
    serde_yaml::from_str(text).map_err(|e| {
        let (line, column) = e.location().map_or((0, 0), |l| (l.line(), l.column()));
        let mut message = e.to_string();
        // The location is ours to print (first, as file:line:col); drop serde_yaml's copy.
        if let Some(cut) = message.rfind(" at line ") {
            message.truncate(cut);
        }
        if let Some(hint) = did_you_mean(&message) {
            message.push_str(&hint);
        }
        StudyError::Invalid {
            path: path.to_owned(),
            line,
            column,
            message,
        }
    })
}

/// A loosely typed YAML value (grid axis values, exclude filters) as JSON, the form the rest of
/// the pipeline manipulates; YAML-only features (tags, non-string keys) are refused.
pub type Value = serde_json::Value;

/// From serde's "unknown field `x`, expected one of `a`, `b`" (or "unknown variant"), a
/// "; did you mean `a`?" for the closest allowed name.
fn did_you_mean(message: &str) -> Option<String> {
    let rest = message
        .split_once("unknown field `")
        .or_else(|| message.split_once("unknown variant `"))?
        .1;
    let (given, allowed) = rest.split_once('`')?;
    let candidates: Vec<&str> = allowed.split('`').skip(1).step_by(2).collect();
    suggest(given, &candidates).map(|s| format!("; did you mean `{s}`?"))
}

/// The candidate closest to `given` by edit distance, if it is close enough to be a typo.
pub fn suggest<'a>(given: &str, candidates: &[&'a str]) -> Option<&'a str> {
    let limit = (given.chars().count() / 3).max(2);
    candidates
        .iter()
        .map(|c| (levenshtein(given, c), *c))
        .filter(|(d, _)| *d <= limit)
        .min_by_key(|(d, _)| *d)
        .map(|(_, c)| c)
}

fn levenshtein(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != *cb)).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

/// Best-effort 1-based (line, column) of the key at dotted `path` (e.g. `base.viscosity.switch`
/// or `grid.mach`) in block or flow YAML, for errors found after parsing, when serde's marks are
/// gone. Returns (0, 0) when it cannot tell; the message still names the path.
pub fn locate(text: &str, path: &str) -> (usize, usize) {
    let lines: Vec<&str> = text.lines().collect();
    // The parent key's line and indentation: children are on later lines indented deeper, or on
    // the parent's own line inside a flow mapping.
    let mut parent: Option<(usize, usize)> = None;
    let mut found = (0, 0);
    for seg in path.split('.') {
        let key = format!("{seg}:");
        let mut hit = None;
        for (n, line) in lines.iter().enumerate().skip(parent.map_or(0, |p| p.0)) {
            let body = line.split(" #").next().unwrap_or("");
            if body.trim().is_empty() || body.trim_start().starts_with('#') {
                continue;
            }
            let ind = body.len() - body.trim_start().len();
            let own_line = parent.is_some_and(|p| p.0 == n);
            if let Some((_, pind)) = parent {
                if !own_line && ind <= pind {
                    break;
                }
            }
            if !own_line && body.trim_start().starts_with(&key) {
                hit = Some((n, ind, ind));
                break;
            }
            let flow = ["{ ", "{", ", ", ","]
                .iter()
                .find_map(|pre| body.find(&format!("{pre}{key}")).map(|p| p + pre.len()));
            if let Some(col) = flow {
                hit = Some((n, ind, col));
                break;
            }
        }
        let Some((n, ind, col)) = hit else {
            return (0, 0);
        };
        found = (n + 1, col + 1);
        parent = Some((n, ind));
    }
    found
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn suggestions_pick_the_close_name_only() {
        assert_eq!(suggest("alpah", &["alpha", "beta"]), Some("alpha"));
        assert_eq!(
            suggest("resolutoin", &["resolution", "mach"]),
            Some("resolution")
        );
        assert_eq!(suggest("zzzzzz", &["alpha", "beta"]), None);
    }

    #[test]
    fn locate_finds_block_and_flow_keys() {
        let text = "name: x\nbase:\n  mach: 1\n  viscosity: { switch: constant, alpha: 1 }\ngrid:\n  mach: [1, 2]\n";
        assert_eq!(locate(text, "base.mach"), (3, 3));
        assert_eq!(locate(text, "grid.mach"), (6, 3));
        assert_eq!(locate(text, "base.viscosity.alpha"), (4, 34));
        assert_eq!(locate(text, "base.nothing"), (0, 0));
    }
}
