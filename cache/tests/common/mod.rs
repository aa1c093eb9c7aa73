//! Helpers shared by the cache's integration tests.
#![allow(dead_code)]

use std::path::Path;

use reynolds_cache::{Entry, Lookup, Store, Task};

/// A task with one parameter, so tests can make many distinct keys.
pub(crate) fn task(n: i64) -> Task {
    let params = serde_json::json!({ "n": n, "mach": 0.3, "kernel": "cubic", "alpha": [0.1, 1.0] });
    Task::new("test", "1", &params).unwrap_or_else(|e| panic!("{e}"))
}

/// Panic with context on an error (tests only).
pub(crate) fn ok<T, E: std::fmt::Display>(r: Result<T, E>) -> T {
    r.unwrap_or_else(|e| panic!("{e}"))
}

/// Compute `task` if missing, with one data file whose contents derive from the key.
pub(crate) fn put(store: &Store, task: &Task) -> Entry {
    match ok(store.get_or_lock(task)) {
        Lookup::Hit(e) => e,
        Lookup::Miss(w) => {
            ok(w.write("data.bin", &payload(task, 1000)));
            ok(w.commit())
        }
    }
}

/// Deterministic bytes for `task`.
pub(crate) fn payload(task: &Task, len: usize) -> Vec<u8> {
    let seed = task.key();
    (0..len)
        .map(|i| seed.as_bytes()[i % 32] ^ (i as u8))
        .collect()
}

/// Every folder directly inside `dir`.
pub(crate) fn children(dir: &Path) -> Vec<std::path::PathBuf> {
    match std::fs::read_dir(dir) {
        Ok(items) => items.flatten().map(|i| i.path()).collect(),
        Err(_) => Vec::new(),
    }
}
