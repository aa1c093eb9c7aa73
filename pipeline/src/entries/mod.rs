//! The files of cache entries, one module per format: each type is written and read by the
//! same code, so a format is defined once. Which task writes which file:
//!
//! | task               | files                                                   |
//! |--------------------|---------------------------------------------------------|
//! | initial-conditions | `particles.bin` ([`particles`])                          |
//! | simulate           | `checkpoint.bin` (the engine's), `diagnostics.jsonl` ([`steps`]), `run.json` ([`run_record`]) |
//! | snapshot           | `snapshot.bin` ([`particles`]), `diagnostics.json` ([`steps`]) |
//! | spectrum           | `spectrum.json` ([`spectra`])                            |
//! | time-average       | `average.json` ([`spectra`])                             |
//! | reynolds           | `reynolds.json` ([`reynolds`])                           |
//!
//! A change of any of these formats changes what a cached entry means: bump
//! `graph::TASKS_VERSION`, which enters every key.

pub mod particles;
pub mod reynolds;
pub mod run_record;
pub mod spectra;
pub mod steps;

use reynolds_cache::{Entry, Key, Writer};

/// A simulate entry's state at its end: the engine's checkpoint bytes, as they are.
pub const CHECKPOINT_FILE: &str = "checkpoint.bin";
use serde::{de::DeserializeOwned, Serialize};

/// Why a cached file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum EntryError {
    /// The cache could not give the file (missing, corrupt).
    #[error(transparent)]
    Cache(#[from] reynolds_cache::Error),
    /// The file is not of its format.
    #[error("{file} of {key}: {why}")]
    Malformed {
        /// The file.
        file: &'static str,
        /// The entry's key.
        key: String,
        /// What is wrong.
        why: String,
    },
}

/// The key of the entry a cache error found corrupt (its bytes differ from its manifest), if
/// that is what it is: the caller quarantines it, so it is recomputed rather than failed on
/// forever.
pub fn corrupt_key(e: &reynolds_cache::Error) -> Option<Key> {
    match e {
        reynolds_cache::Error::Corrupt { key, .. } => Key::from_hex(key).ok(),
        _ => None,
    }
}

impl EntryError {
    /// See [`corrupt_key`].
    pub fn corrupt_key(&self) -> Option<Key> {
        match self {
            EntryError::Cache(e) => corrupt_key(e),
            EntryError::Malformed { .. } => None,
        }
    }

    fn malformed(file: &'static str, e: &Entry, why: &dyn std::fmt::Display) -> Self {
        EntryError::Malformed {
            file,
            key: e.key().to_hex(),
            why: why.to_string(),
        }
    }
}

/// `value` as JSON into `file` of `w`.
fn write_json<T: Serialize>(w: &mut Writer, file: &str, value: &T) -> Result<(), EntryError> {
    // Plain structs of numbers and strings always serialise (NaN becomes null).
    let bytes = serde_json::to_vec(value).unwrap_or_default();
    Ok(w.write(file, &bytes)?)
}

/// `file` of `e` parsed as JSON.
fn read_json<T: DeserializeOwned>(e: &Entry, file: &'static str) -> Result<T, EntryError> {
    let bytes = e.read(file)?;
    serde_json::from_slice(&bytes).map_err(|why| EntryError::malformed(file, e, &why))
}
