//! Errors of the cache. IO errors always carry the path; a full disk has its own variant so the
//! message can say what to do.

use std::io;
use std::path::{Path, PathBuf};

/// Why a value has no canonical form (and so no key).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum KeyError {
    /// NaN or an infinity: no parameter may be one.
    #[error(
        "{}{value} is not a finite number; keys are only defined for finite floats",
        at(path)
    )]
    NonFinite {
        /// Where in the value (dotted path).
        path: String,
        /// The offending value as text.
        value: String,
    },
    /// The same key twice in one map.
    #[error("{}duplicate key {key:?}", at(path))]
    DuplicateKey {
        /// Where in the value (dotted path).
        path: String,
        /// The repeated key.
        key: String,
    },
    /// Anything else serde reported (non-string map keys, out-of-range integers, custom errors).
    #[error("{}{message}", at(path))]
    Custom {
        /// Where in the value (dotted path).
        path: String,
        /// What went wrong.
        message: String,
    },
}

fn at(path: &str) -> String {
    if path.is_empty() {
        String::new()
    } else {
        format!("at {path}: ")
    }
}

impl KeyError {
    /// The same error one level further out (`segment` is a field name or an array index).
    pub(crate) fn within(mut self, segment: &str) -> KeyError {
        let path = match &mut self {
            KeyError::NonFinite { path, .. }
            | KeyError::DuplicateKey { path, .. }
            | KeyError::Custom { path, .. } => path,
        };
        *path = if path.is_empty() {
            segment.to_owned()
        } else {
            format!("{segment}.{path}")
        };
        self
    }
}

/// An error of the store.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A file-system operation failed.
    #[error("cannot {op} {}: {source}", path.display())]
    Io {
        /// What was being done ("create", "read", "rename", ...).
        op: &'static str,
        /// The file or folder.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: io::Error,
    },
    /// The disk (or quota) is full. Nothing partial was published.
    #[error(
        "no space left on the device while writing {}: the entry was not stored and the cache \
         is unchanged; free some space (`reynolds cache gc`) or point --cache elsewhere",
        path.display()
    )]
    DiskFull {
        /// The file being written.
        path: PathBuf,
        /// The OS error (ENOSPC or EDQUOT).
        #[source]
        source: io::Error,
    },
    /// The task description has no canonical form.
    #[error("invalid task description: {0}")]
    Key(#[from] KeyError),
    /// An entry's bytes do not match its manifest (it must not be used).
    #[error("cache entry {key} is corrupt: {reason}")]
    Corrupt {
        /// The entry's key (hex).
        key: String,
        /// What does not match.
        reason: String,
    },
    /// No entry has this key (or key prefix).
    #[error("no cache entry matches {0}")]
    NotFound(String),
    /// A key prefix matches more than one entry.
    #[error("key prefix {prefix} matches {count} entries; give more characters")]
    Ambiguous {
        /// The prefix given.
        prefix: String,
        /// How many entries it matches.
        count: usize,
    },
    /// Not a key: keys are 64 lowercase hex characters (prefixes of at least 4 where allowed).
    #[error("{0:?} is not a cache key (64 hex characters, or a unique prefix of at least 4 where one is accepted)")]
    InvalidKey(String),
    /// A file name an entry may not hold.
    #[error("invalid file name {name:?} in a cache entry: {reason}")]
    InvalidName {
        /// The name given.
        name: String,
        /// Why it is refused.
        reason: &'static str,
    },
}

/// Result with the cache's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Map an IO error on `path` to [`Error`], singling out a full disk.
pub(crate) fn io_err<'a>(op: &'static str, path: &'a Path) -> impl FnOnce(io::Error) -> Error + 'a {
    move |source| match source.kind() {
        io::ErrorKind::StorageFull | io::ErrorKind::QuotaExceeded => Error::DiskFull {
            path: path.to_owned(),
            source,
        },
        _ => Error::Io {
            op,
            path: path.to_owned(),
            source,
        },
    }
}
