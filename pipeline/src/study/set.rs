//! `--set PATH=VALUE`: a study changed from the command line (studies/README.md). The value is
//! YAML and enters the file's own tree at PATH as if the file had it there; the changed tree is
//! then read as a study exactly as a file is (the same first pass, the same typed pass, the same
//! expansion), so an override is refused with the file's own messages, only located at the
//! `--set` argument instead of a line.

use std::path::{Path, PathBuf};

use super::{yaml, Loaded, Study, StudyError, Value};

/// One `--set PATH=VALUE`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Override {
    /// The argument as given (`grid.mach=[0.3]`): errors name it.
    pub arg: String,
    /// Its dotted path (`grid.mach`).
    pub path: String,
}

impl Override {
    /// Whether an error about `field` (a dotted path; serde_yaml's `a[0]` is `a.0`) is this
    /// override's: the overridden setting itself, a part of its value, or a mapping around it.
    pub(super) fn covers(&self, field: &str) -> bool {
        let field = field.replace('[', ".").replace(']', "");
        !field.is_empty()
            && (field == self.path
                || field.starts_with(&format!("{}.", self.path))
                || self.path.starts_with(&format!("{field}.")))
    }

    /// An error of this override: `--set ARG: message`.
    pub(super) fn error(&self, message: impl std::fmt::Display) -> StudyError {
        StudyError::Invalid {
            path: PathBuf::from(format!("--set {}", self.arg)),
            line: 0,
            column: 0,
            message: message.to_string(),
        }
    }
}

/// `loaded` with `args` (each `PATH=VALUE`) applied in order; without any, `loaded` itself.
/// A path names the keys of the file from its top (`base.viscosity.switch`); below `grid` and an
/// `exclude` filter the rest of the path is one key, an axis (`grid.viscosity.alpha_min`); an
/// item of a sequence is its index (`zip.0`, `grid.mach.0`). Keys the file lacks are added, so
/// any setting with a default can be set; a key the format does not have is refused by the typed
/// pass.
pub fn apply(loaded: Loaded, args: &[String]) -> Result<Loaded, StudyError> {
    if args.is_empty() {
        return Ok(loaded);
    }
    let mut tree: Value = yaml::parse(&loaded.path, &loaded.text)?;
    let mut overrides: Vec<Override> = Vec::new();
    for arg in args {
        let Some((path, text)) = arg.split_once('=') else {
            return Err(Override {
                arg: arg.clone(),
                path: String::new(),
            }
            .error("expected PATH=VALUE, e.g. `--set base.resolution=32`"));
        };
        let o = Override {
            arg: arg.clone(),
            path: path.trim().to_owned(),
        };
        if o.path.split('.').any(|s| s.trim().is_empty()) {
            return Err(o.error(format!(
                "`{path}` is not a path: keys of the study joined by `.`, e.g. base.resolution"
            )));
        }
        if overrides.iter().any(|p| p.path == o.path) {
            return Err(o.error(format!("`{}` is set twice", o.path)));
        }
        let value: Value = yaml::parse(Path::new(""), text).map_err(|e| match e {
            // A path inside the value (`.[0]: NaN ...`) continues the override's.
            StudyError::Invalid { message, .. } => match message.strip_prefix('.') {
                Some(inner) if inner.starts_with('[') => o.error(format!("{}{inner}", o.path)),
                _ => o.error(format!("{}: {message}", o.path)),
            },
            e @ StudyError::Io { .. } => e,
        })?;
        insert(&mut tree, &o.path, value).map_err(|m| o.error(format!("{}: {m}", o.path)))?;
        overrides.push(o);
    }
    let study: Study =
        yaml::parse(&loaded.path, &yaml::to_text(&tree)).map_err(|e| attribute(&overrides, e))?;
    // A base setting that a grid axis gives at every point would be silently ignored (the axis
    // wins, as in a file, where base is then only the default of other studies' copies).
    // The same holds for an analysis setting under an `analysis.` axis.
    for o in &overrides {
        let param = match o.path.strip_prefix("base.") {
            Some(p) => p,
            None if o.path.starts_with("analysis.") => o.path.as_str(),
            None => continue,
        };
        let axis = study
            .grid
            .keys()
            .find(|a| param == a.as_str() || param.starts_with(&format!("{a}.")));
        if let Some(axis) = axis {
            return Err(o.error(format!(
                "the grid axis `{axis}` sets it at every point, so this would change nothing; \
                 set the axis instead, e.g. `--set grid.{axis}=[...]`"
            )));
        }
    }
    Ok(Loaded {
        study,
        overrides,
        ..loaded
    })
}

/// The override (the most specific one) an error of the typed pass is about, or all of them
/// when the message names no field they cover (`missing field`). The file alone passed, so it
/// is theirs.
fn attribute(overrides: &[Override], e: StudyError) -> StudyError {
    let StudyError::Invalid { message, .. } = e else {
        return e;
    };
    let field = message.split_once(": ").map_or("", |(f, _)| f);
    match overrides
        .iter()
        .filter(|o| o.covers(field))
        .max_by_key(|o| o.path.len())
    {
        Some(o) => o.error(message),
        None => StudyError::Invalid {
            path: PathBuf::from(describe(overrides)),
            line: 0,
            column: 0,
            message,
        },
    }
}

/// `--set A --set B`, as the overrides were given.
pub(super) fn describe(overrides: &[Override]) -> String {
    let args: Vec<String> = overrides
        .iter()
        .map(|o| format!("--set {}", o.arg))
        .collect();
    args.join(" ")
}

/// Put `value` at `path` in `tree`, creating the mappings on the way; the message says why not.
fn insert(tree: &mut Value, path: &str, value: Value) -> Result<(), String> {
    let segs: Vec<&str> = path.split('.').map(str::trim).collect();
    let mut node = tree;
    let mut at = String::new();
    let mut i = 0;
    loop {
        // Below `grid` and an exclude filter a key is a whole parameter path.
        let whole = at == "grid" || (at.starts_with("exclude.") && at.matches('.').count() == 1);
        let (key, next) = if whole {
            // An existing axis followed by more (`grid.mach.0`, an item of it) is that axis;
            // anything else is one new key.
            let existing = (i + 1..segs.len())
                .rev()
                .find(|&k| node.get(segs[i..k].join(".")).is_some_and(|v| !v.is_null()));
            match existing {
                Some(k) => (segs[i..k].join("."), k),
                None => (segs[i..].join("."), segs.len()),
            }
        } else {
            (segs[i].to_owned(), i + 1)
        };
        let last = next == segs.len();
        if node.is_null() {
            *node = Value::Object(serde_json::Map::new());
        }
        node = match node {
            Value::Object(map) if last => {
                map.insert(key, value);
                return Ok(());
            }
            Value::Object(map) => map.entry(key.clone()).or_insert(Value::Null),
            Value::Array(items) => {
                let n = items.len();
                let Some(item) = key.parse::<usize>().ok().and_then(|k| items.get_mut(k)) else {
                    return Err(format!(
                        "`{at}` is a sequence of {n} items: `{key}` is not one of their indices \
                         (0 to {})",
                        n.saturating_sub(1)
                    ));
                };
                if last {
                    *item = value;
                    return Ok(());
                }
                item
            }
            other => {
                return Err(format!(
                    "`{at}` is {}, which has no `{key}`",
                    match other {
                        Value::Bool(_) => "a boolean",
                        Value::Number(_) => "a number",
                        Value::String(_) => "a string",
                        _ => "not a mapping",
                    }
                ))
            }
        };
        at = if at.is_empty() {
            key
        } else {
            format!("{at}.{key}")
        };
        i = next;
    }
}
