//! The manifest: the last file written into an entry, whose presence means the entry is complete.
//!
//! It is pretty canonical JSON holding the task description, every file's blake3 and size, timings,
//! the engine version and the host, plus a checksum over all of that. A manifest is accepted only
//! if its bytes are exactly the canonical rendering of what it parses to and the checksum matches,
//! so any changed byte in it is caught, not only changes in the fields that are checked.

use std::collections::BTreeMap;

use crate::canon::Canon;
use crate::key::{Key, Task};

/// File name of the manifest inside an entry.
pub const MANIFEST: &str = "manifest.json";
/// File name of the readable copy of the parameters inside an entry.
pub const PARAMS: &str = "params.json";
/// Manifest format written by this version of the crate.
const FORMAT: i128 = 1;
/// blake3 derive-key context of the manifest checksum (distinct from the task key context).
const CHECKSUM_CONTEXT: &str = "reynolds-cache 2026 manifest checksum v1";

/// One file of an entry as recorded in its manifest.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FileRecord {
    /// Path relative to the entry folder, `/`-separated.
    pub name: String,
    /// Size in bytes.
    pub size: u64,
    /// blake3 of the contents, 64 hex characters.
    pub blake3: String,
}

/// Everything an entry's manifest says.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Manifest {
    /// The entry's key (that of `task`).
    pub key: Key,
    /// The description the entry was computed from.
    pub task: Task,
    /// The entry's files, sorted by name, `params.json` included.
    pub files: Vec<FileRecord>,
    /// When the entry was committed (seconds since the Unix epoch).
    pub created_unix: u64,
    /// Wall-clock seconds from the start of the write to the commit.
    pub wall_seconds: f64,
    /// CPU seconds, if the computing code reported them.
    pub cpu_seconds: Option<f64>,
    /// Version of the code that computed it, as given to the store.
    pub engine_version: String,
    /// Host name of the machine that computed it.
    pub host: String,
}

impl Manifest {
    /// Total size of the entry's files in bytes.
    pub fn size(&self) -> u64 {
        self.files.iter().map(|f| f.size).sum()
    }

    fn body(&self) -> BTreeMap<String, Canon> {
        let files = self.files.iter().map(|f| {
            Canon::object([
                ("blake3".to_owned(), Canon::Str(f.blake3.clone())),
                ("name".to_owned(), Canon::Str(f.name.clone())),
                ("size".to_owned(), Canon::Int(f.size.into())),
            ])
        });
        let opt_float = |x: Option<f64>| x.and_then(Canon::float).unwrap_or(Canon::Null);
        BTreeMap::from([
            (
                "created_unix".to_owned(),
                Canon::Int(self.created_unix.into()),
            ),
            (
                "engine_version".to_owned(),
                Canon::Str(self.engine_version.clone()),
            ),
            ("files".to_owned(), Canon::Array(files.collect())),
            ("format".to_owned(), Canon::Int(FORMAT)),
            ("host".to_owned(), Canon::Str(self.host.clone())),
            ("key".to_owned(), Canon::Str(self.key.to_hex())),
            ("task".to_owned(), self.task.to_canon()),
            (
                "timings".to_owned(),
                Canon::object([
                    ("cpu_seconds".to_owned(), opt_float(self.cpu_seconds)),
                    (
                        "wall_seconds".to_owned(),
                        opt_float(Some(self.wall_seconds)),
                    ),
                ]),
            ),
        ])
    }

    /// The manifest file's text.
    pub fn render(&self) -> String {
        let mut body = self.body();
        let sum = checksum(&Canon::Object(body.clone()));
        body.insert("checksum".to_owned(), Canon::Str(sum));
        Canon::Object(body).to_pretty()
    }

    /// Parse and check a manifest file's text; `Err` says why it cannot be trusted.
    pub fn parse(text: &str, expected: &Key) -> Result<Manifest, String> {
        let value = Canon::parse(text).map_err(|e| format!("{MANIFEST}: {e}"))?;
        if value.to_pretty() != text {
            return Err(format!(
                "{MANIFEST} is not in canonical form (edited or damaged)"
            ));
        }
        let Canon::Object(mut body) = value else {
            return Err(format!("{MANIFEST} is not an object"));
        };
        let stored = body.remove("checksum");
        let body = Canon::Object(body);
        if stored.as_ref().and_then(Canon::as_str) != Some(checksum(&body).as_str()) {
            return Err(format!("{MANIFEST} checksum mismatch"));
        }
        let m = from_body(&body).ok_or_else(|| format!("{MANIFEST} lacks a required field"))?;
        if m.key != *expected {
            return Err(format!("{MANIFEST} belongs to key {}", m.key));
        }
        if m.task.key() != m.key {
            return Err(format!(
                "{MANIFEST}: the task does not hash to the entry's key"
            ));
        }
        Ok(m)
    }
}

fn checksum(body: &Canon) -> String {
    let mut h = blake3::Hasher::new_derive_key(CHECKSUM_CONTEXT);
    h.update(body.to_compact().as_bytes());
    h.finalize().to_hex().to_string()
}

fn from_body(body: &Canon) -> Option<Manifest> {
    if body.get("format")?.as_int()? != FORMAT {
        return None;
    }
    let Canon::Array(files) = body.get("files")? else {
        return None;
    };
    let files = files
        .iter()
        .map(|f| {
            Some(FileRecord {
                name: f.get("name")?.as_str()?.to_owned(),
                size: u64::try_from(f.get("size")?.as_int()?).ok()?,
                blake3: f.get("blake3")?.as_str()?.to_owned(),
            })
        })
        .collect::<Option<Vec<_>>>()?;
    let timings = body.get("timings")?;
    Some(Manifest {
        key: Key::from_hex(body.get("key")?.as_str()?).ok()?,
        task: Task::from_canon(body.get("task")?)?,
        files,
        created_unix: u64::try_from(body.get("created_unix")?.as_int()?).ok()?,
        wall_seconds: timings.get("wall_seconds")?.as_f64()?,
        cpu_seconds: timings.get("cpu_seconds").and_then(Canon::as_f64),
        engine_version: body.get("engine_version")?.as_str()?.to_owned(),
        host: body.get("host")?.as_str()?.to_owned(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Manifest {
        let task = Task::new("k", "1", &[0.5]).unwrap_or_else(|e| panic!("{e}"));
        Manifest {
            key: task.key(),
            task,
            files: vec![FileRecord {
                name: "a".into(),
                size: 3,
                blake3: "00".repeat(32),
            }],
            created_unix: 1_700_000_000,
            wall_seconds: 0.25,
            cpu_seconds: None,
            engine_version: "0.1.0".into(),
            host: "h".into(),
        }
    }

    #[test]
    fn manifest_roundtrips() {
        let m = sample();
        assert_eq!(Manifest::parse(&m.render(), &m.key), Ok(m));
    }

    #[test]
    fn every_single_byte_change_is_caught() {
        let m = sample();
        let text = m.render().into_bytes();
        for i in 0..text.len() {
            for flip in [0x01u8, 0x20, 0x80] {
                let mut t = text.clone();
                t[i] ^= flip;
                if let Ok(s) = String::from_utf8(t) {
                    assert!(
                        Manifest::parse(&s, &m.key).is_err(),
                        "byte {i} ^ {flip:#x} missed"
                    );
                }
            }
        }
    }
}
