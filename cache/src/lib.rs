//! reynolds-cache: a content-addressed store that never serves a wrong or half-written result.
//!
//! A [`Task`] (kind, resolved parameters, input keys, model version) has a [`Key`]: blake3 over its
//! canonical JSON ([`canon`]). [`Store::get_or_lock`] either returns the complete [`Entry`] or a
//! [`Writer`] holding the key's kernel lock; the writer fills a staging folder and
//! [`Writer::commit`] publishes it with one rename, manifest last. [`Store::ls`],
//! [`Store::verify`], [`Store::gc`] and [`Store::explain`] operate on the whole store; `ls` and
//! `gc` also list and remove what older layouts left ([`StaleLayout`]). [`Store::open_existing`]
//! opens a store only where there is one, for commands that must not create one.
//!
//! ```
//! use reynolds_cache::{Lookup, Store, Task};
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! # let dir = tempfile::tempdir()?;
//! let store = Store::open(dir.path())?.with_engine_version("0.1.0");
//! let params = serde_json::json!({ "nx": 32, "mach": 0.3 }); // any `Serialize` value
//! let task = Task::new("spectrum", "model 1", &params)?;
//! let entry = match store.get_or_lock(&task)? {
//!     Lookup::Hit(entry) => entry,
//!     Lookup::Miss(writer) => {
//!         writer.write("spectrum.csv", b"k,E\n1,0.5\n")?; // or writer.path(..) for own writers
//!         writer.commit()?
//!     }
//! };
//! assert_eq!(entry.read("spectrum.csv")?, b"k,E\n1,0.5\n");
//! # Ok(()) }
//! ```
//!
//! **Architecture invariant:** this crate knows nothing of SPH, studies or the engine; parameters
//! are opaque serialisable values and kinds are strings.
//!
//! **Architecture invariant:** an entry is visible only complete; a visible entry whose bytes do
//! not match its manifest is never returned as a hit once detected (verify quarantines it).
#![warn(missing_docs)]

/// The layout version as a literal, so `concat!` can spell it into the objects folder's name and
/// the key context: one edit bumps both (see [`LAYOUT_VERSION`]).
macro_rules! layout_version {
    () => {
        2
    };
}

pub mod canon;
mod entry;
mod error;
mod fsutil;
mod key;
mod layout;
mod lock;
mod manifest;
mod ops;
mod place;
mod ser;
mod stale;
mod store;
mod writer;

pub use canon::{Canon, ParseError};
pub use entry::Entry;
pub use error::{Error, KeyError, Result};
pub use key::{Key, Task, KEY_CONTEXT};
pub use layout::LAYOUT_VERSION;
pub use manifest::{FileRecord, Manifest, MANIFEST, PARAMS};
pub use ops::{EntryInfo, Explanation, GcReport, Listing, Problem, VerifyReport};
pub use ser::to_canon;
pub use stale::StaleLayout;
pub use store::{Lookup, Store, TryLookup};
pub use writer::{Writer, COMMIT_STEPS, COMMIT_STEP_HOOK};
