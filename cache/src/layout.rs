//! The store's layout on disk: the names of its folders, where a key's entry and lock file live
//! under a root, and the suffix that keeps staging and trash names apart.
//!
//! ```text
//! <root>/CACHEDIR.TAG                  so backup tools skip the cache
//! <root>/objects-v2/<2 hex>/<key>/     complete entries: files, params.json, manifest.json
//! <root>/staging-v1/<key>.<pid>.<n>/   entries being written (renamed into objects when done)
//! <root>/locks-v1/<2 hex>/<key>        one lock file per key, held while computing it
//! <root>/quarantine-v1/<key>.<..>/     entries that failed verification (never read again)
//! ```
//! Staging lives inside the root so the final rename stays on one file system and is atomic.
//! Suffixes are bumped instead of migrating (as uv does with its cache buckets). The objects
//! folder carries [`LAYOUT_VERSION`], which the key context carries too: whatever changes keys or
//! entries bumps it, and the entries of other versions are never read. Staging, locks and
//! quarantine keep `-v1` while their own formats stay as they are. Kept apart from the store, so
//! that everything that reads or writes these folders depends on this one place and on nothing
//! above it.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::key::Key;

/// Version of the entries' layout and of their keys ([`crate::KEY_CONTEXT`]), bumped together.
pub const LAYOUT_VERSION: u32 = layout_version!();
pub(crate) const OBJECTS: &str = concat!("objects-v", layout_version!());
pub(crate) const STAGING: &str = "staging-v1";
pub(crate) const LOCKS: &str = "locks-v1";
pub(crate) const QUARANTINE: &str = "quarantine-v1";
/// The file that marks the root as a cache (the CACHEDIR.TAG convention).
pub(crate) const TAG_FILE: &str = "CACHEDIR.TAG";
/// What [`TAG_FILE`] says: the convention's signature line, then a comment.
pub(crate) const TAG: &str = "Signature: 8a477f597d28d172789f06886806bc55\n\
# This file marks a reynolds cache; backup tools that honour CACHEDIR.TAG skip it.\n";

/// Where the entry of `key` lives under `root` (whether or not it exists).
pub(crate) fn entry_dir(root: &Path, key: &Key) -> PathBuf {
    let hex = key.to_hex();
    root.join(OBJECTS).join(&hex[..2]).join(hex)
}

/// Where the lock file of `key` lives under `root`.
pub(crate) fn lock_path(root: &Path, key: &Key) -> PathBuf {
    let hex = key.to_hex();
    root.join(LOCKS).join(&hex[..2]).join(hex)
}

static COUNTER: AtomicU64 = AtomicU64::new(0);

/// A name no other writer in any process will pick: `<pid>.<counter>`.
pub(crate) fn unique_suffix() -> String {
    format!(
        "{}.{}",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    )
}
