//! The one module that knows serde_yaml (docs/design.md Dependencies: keep it swappable for a
//! maintained fork).
//! It turns YAML text into typed values and serde_yaml's errors into [`StudyError`]s that name the
//! file, line, column and field path, with a did-you-mean for a misspelt key or variant.
//! Before the typed pass it refuses, located, what no study means and what would make parsing
//! slow: non-finite numbers, repeated keys, tags, deep nesting, alias bombs ([`parse`]).

use std::cell::Cell;
use std::collections::HashSet;
use std::path::{Path, PathBuf};

use serde::de::{self, DeserializeOwned, DeserializeSeed, Deserializer as _, Visitor};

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

/// Deepest nesting of mappings and sequences (studies/README.md). A study nests 4 levels (the
/// file, `base`, `driving`, `calibration`); serde_yaml's own limit, 128, names no field.
pub const MAX_DEPTH: usize = 32;

/// Most values (scalars, sequences, mappings) a study may hold with its aliases expanded
/// (studies/README.md). serde_yaml's repetition limit (100 alias jumps per event) still lets a
/// 300 KB file expand to 10^7 values (a second and 300 MB); this bounds the expansion itself.
pub const MAX_VALUES: usize = 100_000;

/// Bound on libyaml's work from flow collections (`[`, `{`): it rescans every open flow level at
/// each token, so 10^5 nested brackets take minutes. The sum over the bytes of the brackets opened
/// before each is an upper bound of that work whatever the brackets are (in quotes, comments);
/// 10^8 is about 0.3 s, thousands of times what a study needs.
const MAX_FLOW_WORK: u64 = 100_000_000;

/// Parse `text` (the contents of `path`) into `T`.
///
/// Before `T` is deserialised, the text must pass `flow_work` (before libyaml sees it) and a
/// first pass over the whole document (`Scan`): every number finite, no key twice in a mapping,
/// no YAML tags, at most [`MAX_DEPTH`] levels and [`MAX_VALUES`] values. Its errors are located
/// by serde_yaml like the typed pass's.
pub fn parse<T: DeserializeOwned>(path: &Path, text: &str) -> Result<T, StudyError> {
    if let Some((line, column)) = flow_work(text) {
        return Err(StudyError::Invalid {
            path: path.to_owned(),
            line,
            column,
            message: format!(
                "too many `[` and `{{` for a study file (nested too deeply or too many flow \
                 collections): a study nests at most {MAX_DEPTH} levels"
            ),
        });
    }
    let values = Cell::new(0);
    serde_yaml::Deserializer::from_str(text)
        .deserialize_any(Scan {
            depth: 0,
            values: &values,
        })
        .map_err(|e| located(path, text, &e))?;
    serde_yaml::from_str(text).map_err(|e| located(path, text, &e))
}

/// A YAML value as text that [`parse`] reads back as the same value (`--set`'s changed tree).
pub fn to_text(value: &Value) -> String {
    // A tree of JSON values always serialises: string keys, finite numbers.
    serde_yaml::to_string(value).unwrap_or_default()
}

/// A serde_yaml error as a [`StudyError`] at its line and column, with a did-you-mean.
fn located(path: &Path, text: &str, e: &serde_yaml::Error) -> StudyError {
    let (mut line, mut column) = e.location().map_or((0, 0), |l| (l.line(), l.column()));
    let mut message = e.to_string();
    // The location is ours to print (first, as file:line:col); drop serde_yaml's copy.
    if let Some(cut) = message.rfind(" at line ") {
        message.truncate(cut);
    }
    // An unknown field of a mapping read entry by entry (`driving`, `eos`) is reported at the
    // mapping; the key itself is more use.
    if let Some((field, rest)) = message.split_once(": unknown field `") {
        let key = rest.split('`').next().unwrap_or_default();
        if let (l @ 1.., c) = locate(text, &format!("{field}.{key}")) {
            (line, column) = (l, c);
        }
    }
    if let Some(hint) = did_you_mean(&message) {
        message.push_str(&hint);
    }
    // serde_yaml's alias bound comes without a mark when it is passed before [`MAX_VALUES`].
    if message == "repetition limit exceeded" {
        message.push_str(": YAML aliases (`*name`) repeat what they name too often");
    }
    StudyError::Invalid {
        path: path.to_owned(),
        line,
        column,
        message,
    }
}

/// Where (1-based line, column) the bound [`MAX_FLOW_WORK`] on libyaml's flow-level work is
/// passed, if it is. Brackets are counted as bytes, wherever they are, and closing ones are not
/// subtracted: that is what makes it an upper bound no quoting can fool.
fn flow_work(text: &str) -> Option<(usize, usize)> {
    let (mut opened, mut work) = (0u64, 0u64);
    for (i, b) in text.bytes().enumerate() {
        opened += u64::from(b == b'[' || b == b'{');
        work += opened;
        if work > MAX_FLOW_WORK {
            return Some(line_column(text.as_bytes(), i));
        }
    }
    None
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

/// The first pass over a study document: visits every value (aliases expanded) and refuses what
/// no study means. serde_yaml attaches the line, column and field path to its errors.
#[derive(Clone, Copy)]
struct Scan<'a> {
    /// Mappings and sequences around the value.
    depth: usize,
    /// Values visited so far.
    values: &'a Cell<usize>,
}

impl Scan<'_> {
    fn count<E: de::Error>(&self) -> Result<(), E> {
        self.values.set(self.values.get() + 1);
        if self.values.get() > MAX_VALUES {
            return Err(E::custom(format!(
                "more than {MAX_VALUES} values with YAML aliases expanded; a study has a few \
                 dozen"
            )));
        }
        Ok(())
    }

    /// The scan one level down, refused past [`MAX_DEPTH`].
    fn inner<E: de::Error>(&self) -> Result<Self, E> {
        self.count()?;
        if self.depth >= MAX_DEPTH {
            return Err(E::custom(format!(
                "nested more than {MAX_DEPTH} levels deep"
            )));
        }
        Ok(Scan {
            depth: self.depth + 1,
            values: self.values,
        })
    }
}

impl<'de> DeserializeSeed<'de> for Scan<'_> {
    type Value = ();
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for Scan<'_> {
    type Value = ();
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a study value")
    }
    fn visit_bool<E: de::Error>(self, _: bool) -> Result<(), E> {
        self.count()
    }
    fn visit_i64<E: de::Error>(self, _: i64) -> Result<(), E> {
        self.count()
    }
    fn visit_u64<E: de::Error>(self, _: u64) -> Result<(), E> {
        self.count()
    }
    fn visit_i128<E: de::Error>(self, _: i128) -> Result<(), E> {
        self.count()
    }
    fn visit_u128<E: de::Error>(self, _: u128) -> Result<(), E> {
        self.count()
    }
    /// `.nan` and `.inf` are YAML floats, but no study setting means them, and they do not
    /// survive the JSON form of axis values and settings (serde_json writes NaN as null, which
    /// silently became the default: `alpha_min: [0.05, .nan]` ran two identical points).
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<(), E> {
        self.count()?;
        if v.is_finite() {
            Ok(())
        } else {
            Err(E::custom(format!(
                "{v} is not a finite number; every number of a study is finite"
            )))
        }
    }
    fn visit_str<E: de::Error>(self, _: &str) -> Result<(), E> {
        self.count()
    }
    fn visit_unit<E: de::Error>(self) -> Result<(), E> {
        self.count()
    }
    fn visit_none<E: de::Error>(self) -> Result<(), E> {
        self.count()
    }
    fn visit_seq<A: de::SeqAccess<'de>>(self, mut seq: A) -> Result<(), A::Error> {
        let inner = self.inner()?;
        while seq.next_element_seed(inner)?.is_some() {}
        Ok(())
    }
    fn visit_map<A: de::MapAccess<'de>>(self, mut map: A) -> Result<(), A::Error> {
        let inner = self.inner()?;
        let mut keys = HashSet::new();
        while map
            .next_key_seed(Key {
                scan: inner,
                keys: &mut keys,
            })?
            .is_some()
        {
            map.next_value_seed(inner)?;
        }
        Ok(())
    }
    /// serde_yaml hands a value with a local tag (`!foo 1`) over as an enum; the format has none.
    fn visit_enum<A: de::EnumAccess<'de>>(self, _: A) -> Result<(), A::Error> {
        Err(de::Error::custom(
            "YAML tags (`!name`) are not part of the study format",
        ))
    }
}

/// A mapping key: scanned like any value, and refused if the mapping already has it (serde
/// refuses a repeated struct field, but into a map such as `grid` the later value silently
/// replaced the earlier). The error is raised while the key is read, so it points at the key.
struct Key<'a, 'k> {
    scan: Scan<'a>,
    keys: &'k mut HashSet<String>,
}

impl<'de> DeserializeSeed<'de> for Key<'_, '_> {
    type Value = ();
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        d.deserialize_any(self)
    }
}

impl Key<'_, '_> {
    fn once<E: de::Error>(self, key: String) -> Result<(), E> {
        self.scan.count()?;
        if self.keys.contains(&key) {
            return Err(E::custom(format!("duplicate key `{key}`")));
        }
        self.keys.insert(key);
        Ok(())
    }
}

impl<'de> Visitor<'de> for Key<'_, '_> {
    type Value = ();
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a key")
    }
    fn visit_bool<E: de::Error>(self, v: bool) -> Result<(), E> {
        self.once(v.to_string())
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<(), E> {
        self.once(v.to_string())
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<(), E> {
        self.once(v.to_string())
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<(), E> {
        self.scan.visit_f64(v)?;
        self.once(v.to_string())
    }
    fn visit_str<E: de::Error>(self, v: &str) -> Result<(), E> {
        self.once(v.to_owned())
    }
    fn visit_unit<E: de::Error>(self) -> Result<(), E> {
        self.once("null".to_owned())
    }
    // Keys that are collections (`? [a, b]`) or tagged: scanned as values; the typed pass
    // refuses them.
    fn visit_seq<A: de::SeqAccess<'de>>(self, seq: A) -> Result<(), A::Error> {
        self.scan.visit_seq(seq)
    }
    fn visit_map<A: de::MapAccess<'de>>(self, map: A) -> Result<(), A::Error> {
        self.scan.visit_map(map)
    }
    fn visit_enum<A: de::EnumAccess<'de>>(self, e: A) -> Result<(), A::Error> {
        self.scan.visit_enum(e)
    }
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

    /// The first pass's message (with its location) for `text`, parsed as any YAML value.
    fn refused(text: &str) -> String {
        match parse::<serde_json::Value>(Path::new("s.yaml"), text) {
            Ok(v) => panic!("accepted {v}"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn the_first_pass_refuses_what_no_study_means() {
        let nan = refused("a:\n  b: [0.05, .nan]\n");
        assert!(
            nan.starts_with("s.yaml:2:13: a.b[1]: NaN is not a finite"),
            "{nan}"
        );
        for inf in ["x: .inf", "x: -.Inf", "x: !!float .nan", "x: { y: +.INF }"] {
            assert!(refused(inf).contains("is not a finite number"), "{inf}");
        }
        let twice = refused("grid:\n  mach: [1]\n  mach: [2]\n");
        assert!(
            twice.starts_with("s.yaml:3:3: grid: duplicate key `mach`"),
            "{twice}"
        );
        assert!(refused("x: !foo [1]").contains("YAML tags"));
        let deep = format!("x: {}{}", "[".repeat(40), "]".repeat(40));
        assert!(refused(&deep).contains("nested more than 32 levels deep"));
        let block = format!("x:\n{}1\n", "- ".repeat(40));
        assert!(refused(&block).contains("nested more than 32 levels deep"));
        // 10 anchors of 10 aliases each: 10^10 values.
        let mut bomb = String::from("a0: &a0 [1, 2, 3, 4, 5, 6, 7, 8, 9, 0]\n");
        for i in 1..10 {
            let aliases = vec![format!("*a{}", i - 1); 10].join(", ");
            bomb.push_str(&format!("a{i}: &a{i} [{aliases}]\n"));
        }
        let e = refused(&bomb);
        assert!(
            e.contains("values with YAML aliases expanded") || e.contains("YAML aliases (`*name`)"),
            "{e}"
        );
        let flow = format!("x: {}", "[".repeat(100_000));
        assert!(refused(&flow).starts_with("s.yaml:1:"));
        // What a study holds passes: 32 levels, aliases, numbers, dotted and repeated inner keys.
        let ok = format!(
            "a: &a {{ x: 1e300, y: -0.0, z: [1, 2] }}\nb: *a\nc: {}{}\nd: {{ x: 1 }}\n",
            "[".repeat(31),
            "]".repeat(31)
        );
        assert!(parse::<serde_json::Value>(Path::new("s.yaml"), &ok).is_ok());
    }
}
