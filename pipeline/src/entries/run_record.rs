//! `run.json` of a simulate entry: what the segment did, and what the cost model had predicted,
//! so `plan` calibrates its estimate on this machine from the cache.

use reynolds_cache::{Entry, Writer};
use serde::{Deserialize, Serialize};

use super::{read_json, write_json, EntryError};

/// The file.
pub const FILE: &str = "run.json";

/// A segment's record (fields in alphabetical order: the order of the file since model 1).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RunRecord {
    /// Steps the cost model predicted (`cost::model_steps`).
    pub model_steps: f64,
    /// Particles simulated.
    pub particles: u64,
    /// Wall seconds the segment took.
    pub seconds: f64,
    /// Steps taken.
    pub steps: u64,
    /// Simulated time at the end.
    pub t_end: f64,
    /// Simulated time at the start.
    pub t_start: f64,
}

impl RunRecord {
    /// Write into a simulate entry.
    pub fn write(&self, w: &mut Writer) -> Result<(), EntryError> {
        write_json(w, FILE, self)
    }

    /// Read from a simulate entry.
    pub fn read(e: &Entry) -> Result<RunRecord, EntryError> {
        read_json(e, FILE)
    }
}
