//! Objects folders of older layouts (`objects-vN`, N below [`LAYOUT_VERSION`]), left in a store
//! by older versions of the tool. Their keys were computed differently, so nothing reads them:
//! [`Store::ls`](crate::Store::ls) lists them and [`Store::gc`](crate::Store::gc) removes them,
//! by a rename into staging first (as it does entries), so an interrupted gc leaves trash that the
//! next one deletes. Functions of a store's root, so the store and its operations call them and
//! this module needs only the layout on disk.
//!
//! A newer layout's folder (N above ours) is neither listed nor touched: only the version that
//! wrote it knows what is garbage there. Nothing that is not an `objects-v<digits>` directory is
//! touched either.

use std::fs;
use std::io;
use std::path::Path;

use crate::error::{io_err, Result};
use crate::fsutil::{read_dir_tolerant, remove_any};
use crate::layout::{unique_suffix, LAYOUT_VERSION, STAGING};

/// An objects folder of an older layout, as listed by [`Store::ls`](crate::Store::ls) or removed
/// by [`Store::gc`](crate::Store::gc).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StaleLayout {
    /// Its name in the store's root, e.g. `objects-v1`.
    pub name: String,
    /// Entry folders in it (two levels down, `<2 hex>/<key>`, as in every layout so far).
    pub entries: usize,
    /// Total size of its files in bytes. What cannot be read is not counted.
    pub bytes: u64,
}

/// The layout version an objects folder's name carries (`objects-v<digits>`).
fn version_of(name: &str) -> Option<u64> {
    let digits = name.strip_prefix("objects-v")?;
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    digits.parse().ok()
}

/// Names of the objects folders of older layouts in `root`, sorted; real directories only (a
/// symlink is neither followed nor touched).
pub(crate) fn stale_names(root: &Path) -> Result<Vec<String>> {
    let mut names: Vec<String> = read_dir_tolerant(root)?
        .into_iter()
        .filter(|item| item.file_type().is_ok_and(|t| t.is_dir()))
        .filter_map(|item| item.file_name().into_string().ok())
        .filter(|name| version_of(name).is_some_and(|v| v < u64::from(LAYOUT_VERSION)))
        .collect();
    names.sort();
    Ok(names)
}

/// Count the entry folders and file bytes under `dir`, skipping whatever cannot be read (an old
/// layout must never make `ls` fail). Iterative, and symlinks are not followed, so no tree can
/// recurse forever.
fn measure(dir: &Path) -> (usize, u64) {
    let (mut entries, mut bytes) = (0, 0);
    let mut todo = vec![(dir.to_path_buf(), 0)];
    while let Some((dir, depth)) = todo.pop() {
        let Ok(items) = fs::read_dir(&dir) else {
            continue;
        };
        for item in items.flatten() {
            let Ok(kind) = item.file_type() else {
                continue;
            };
            if kind.is_dir() {
                entries += usize::from(depth == 1);
                todo.push((item.path(), depth + 1));
            } else if kind.is_file() {
                bytes += item.metadata().map_or(0, |md| md.len());
            }
        }
    }
    (entries, bytes)
}

/// The objects folders of older layouts in the store at `root`, with what they hold.
pub(crate) fn stale_layouts(root: &Path) -> Result<Vec<StaleLayout>> {
    Ok(stale_names(root)?
        .into_iter()
        .map(|name| {
            let (entries, bytes) = measure(&root.join(&name));
            StaleLayout {
                name,
                entries,
                bytes,
            }
        })
        .collect())
}

/// Remove the objects folders of older layouts in the store at `root` (with `dry_run`, only
/// report them): each is renamed into staging as trash, so it vanishes whole, then deleted.
pub(crate) fn remove_stale_layouts(root: &Path, dry_run: bool) -> Result<Vec<StaleLayout>> {
    let mut removed = Vec::new();
    for layout in stale_layouts(root)? {
        if !dry_run && !trash_layout(root, &layout.name)? {
            continue;
        }
        removed.push(layout);
    }
    Ok(removed)
}

/// Rename the folder `name` in `root` into staging and delete it; false if it was already gone
/// (another gc took it).
fn trash_layout(root: &Path, name: &str) -> Result<bool> {
    let from = root.join(name);
    let staging = root.join(STAGING);
    fs::create_dir_all(&staging).map_err(io_err("create", &staging))?;
    let trash = staging.join(format!("trash.{name}.{}", unique_suffix()));
    match fs::rename(&from, &trash) {
        Ok(()) => remove_any(&trash).map(|()| true),
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(false),
        Err(e) => Err(io_err("move to trash", &from)(e)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_objects_v_digits_names_carry_a_version() {
        assert_eq!(version_of("objects-v1"), Some(1));
        assert_eq!(version_of("objects-v12"), Some(12));
        for other in [
            "objects-v",
            "objects-v1x",
            "objects-v-1",
            "objects",
            "staging-v1",
        ] {
            assert_eq!(version_of(other), None, "{other}");
        }
        assert_eq!(version_of(&format!("objects-v{}0", u64::MAX)), None);
    }
}
