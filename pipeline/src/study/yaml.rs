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

/// Largest study file, in bytes (studies/README.md). A study is a few hundred bytes; a bigger
/// file is refused by its size before it is read, so that a mistaken path (a log, a data file,
/// /dev/zero) fails at once instead of filling memory.
pub const MAX_BYTES: u64 = 1 << 20;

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

/// 1-based line and column (in characters) of byte `offset` of `text` (which may be invalid
/// UTF-8 from there on).
pub fn line_column(text: &[u8], offset: usize) -> (usize, usize) {
    let before = &text[..offset];
    let line_start = before
        .iter()
        .rposition(|&b| b == b'\n')
        .map_or(0, |p| p + 1);
    let column = String::from_utf8_lossy(&before[line_start..])
        .chars()
        .count()
        + 1;
    (before.iter().filter(|&&b| b == b'\n').count() + 1, column)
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

/// Best-effort 1-based (line, column) of the key at dotted `path` (e.g. `base.viscosity.switch`,
/// `grid.viscosity.alpha_min`, an axis whose key holds dots, or `zip.0`, an item of a sequence)
/// in block or flow YAML, for errors found after parsing, when serde's marks are gone. Returns
/// (0, 0) when it cannot find a key (the message still names the path); an item it cannot find
/// is placed at its sequence's key.
pub fn locate(text: &str, path: &str) -> (usize, usize) {
    let lines: Vec<&str> = text.lines().collect();
    let segs: Vec<&str> = path.split('.').collect();
    // The parent's line and indentation: children are on later lines indented deeper, or on the
    // parent's own line inside a flow mapping.
    let mut parent: Option<(usize, usize)> = None;
    let mut found = (0, 0);
    let mut i = 0;
    while i < segs.len() {
        if let (Ok(index), Some((n, _))) = (segs[i].parse::<usize>(), parent) {
            let Some((n, ind, col)) = item(&lines, n, found.1 - 1, index) else {
                return found;
            };
            (found, parent, i) = ((n + 1, col + 1), Some((n, ind)), i + 1);
            continue;
        }
        // The longest run of segments that is one key first: grid axes are dotted paths.
        let hit = (i + 1..=segs.len())
            .rev()
            .find_map(|k| key(&lines, parent, &segs[i..k].join(".")).map(|h| (k, h)));
        let Some((k, (n, ind, col))) = hit else {
            return (0, 0);
        };
        (found, parent, i) = ((n + 1, col + 1), Some((n, ind)), k);
    }
    found
}

/// The text of a line before its comment.
fn body(line: &str) -> &str {
    line.split(" #").next().unwrap_or("")
}

/// Line, indentation and column (0-based) of `name:` below `parent`.
fn key(
    lines: &[&str],
    parent: Option<(usize, usize)>,
    name: &str,
) -> Option<(usize, usize, usize)> {
    let key = format!("{name}:");
    for (n, line) in lines.iter().enumerate().skip(parent.map_or(0, |p| p.0)) {
        let body = body(line);
        if body.trim().is_empty() || body.trim_start().starts_with('#') {
            continue;
        }
        let ind = body.len() - body.trim_start().len();
        let own_line = parent.is_some_and(|p| p.0 == n);
        if let Some((_, pind)) = parent {
            if !own_line && ind <= pind {
                return None;
            }
        }
        if !own_line && body.trim_start().starts_with(&key) {
            return Some((n, ind, ind));
        }
        // In a flow mapping, or the first key of a block mapping that is a sequence item.
        let flow = ["{ ", "{", ", ", ",", "- "]
            .iter()
            .find_map(|pre| body.find(&format!("{pre}{key}")).map(|p| p + pre.len()));
        if let Some(col) = flow {
            return Some((n, ind, col));
        }
    }
    None
}

/// Line, indentation and column (0-based) of item `index` of the sequence that is the value of
/// the key at line `n`, column `col`: a flow sequence on that line or block items (`- `) below.
fn item(lines: &[&str], n: usize, col: usize, mut index: usize) -> Option<(usize, usize, usize)> {
    let line = body(lines[n]);
    let value = col + line.get(col..)?.find(':')? + 1;
    let rest = &line[value..];
    if rest.trim().is_empty() {
        let mut items = None;
        for (m, line) in lines.iter().enumerate().skip(n + 1) {
            let body = body(line);
            let trimmed = body.trim_start();
            if trimmed.is_empty() || trimmed.starts_with('#') {
                continue;
            }
            let ind = body.len() - trimmed.len();
            let dash = trimmed == "-" || trimmed.starts_with("- ");
            let item_ind = *items.get_or_insert(ind);
            if ind < item_ind || (ind == item_ind && !dash) {
                return None;
            }
            if ind > item_ind {
                continue;
            }
            if index == 0 {
                let content = trimmed[1..].len() - trimmed[1..].trim_start().len();
                return Some((m, ind, ind + 1 + content));
            }
            index -= 1;
        }
        return None;
    }
    // A flow sequence on the key's line: items are separated by commas at depth 1.
    let start = value + rest.find('[')?;
    let (mut depth, mut count, mut quote) = (0usize, 0usize, None);
    let mut next_item = false;
    for (p, c) in line[start..].char_indices().map(|(p, c)| (p + start, c)) {
        if next_item && !c.is_whitespace() {
            if count == index {
                return Some((n, line.len() - line.trim_start().len(), p));
            }
            next_item = false;
        }
        match (quote, c) {
            (Some(q), c) if c == q => quote = None,
            (Some(_), _) => {}
            (None, '"' | '\'') => quote = Some(c),
            (None, '[' | '{') => {
                depth += 1;
                next_item |= depth == 1;
            }
            (None, ']' | '}') => {
                if depth <= 1 {
                    return None;
                }
                depth -= 1;
            }
            (None, ',') if depth == 1 => {
                count += 1;
                next_item = true;
            }
            _ => {}
        }
    }
    None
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

    #[test]
    fn locate_finds_dotted_axes_and_sequence_items() {
        let text =
            "grid:\n  viscosity.alpha_min: [0.1]\n  mach: [1, 2]\nzip: [[mach, seed], [a, b]]\n\
                    exclude:\n  - { mach: 1 }\n  # note\n  -   seed: 2\n    mach: 2\nreport: []\n";
        assert_eq!(locate(text, "grid.viscosity.alpha_min"), (2, 3));
        assert_eq!(locate(text, "zip.0"), (4, 7));
        assert_eq!(locate(text, "zip.1"), (4, 21));
        assert_eq!(locate(text, "exclude.0"), (6, 5));
        assert_eq!(locate(text, "exclude.1"), (8, 7));
        assert_eq!(locate(text, "exclude.1.mach"), (9, 5));
        // An item that is not there: its sequence's key.
        assert_eq!(locate(text, "exclude.2"), (5, 1));
        assert_eq!(locate(text, "zip.2"), (4, 1));
    }
}
