//! Keys and the task descriptions they are computed from.
//!
//! A key is blake3 in key-derivation mode (a fixed context string, so no other use of blake3 in the
//! world can collide with ours by construction) over the compact canonical JSON of a [`Task`]:
//! `{"inputs":{..},"kind":..,"model_version":..,"params":..}`. Changing anything in it changes
//! the key; how the caller ordered or spelled it (YAML key order, `0.10` vs `0.1`) does not.

use std::collections::BTreeMap;
use std::fmt;
use std::str::FromStr;

use serde::Serialize;

use crate::canon::{write_str, Canon};
use crate::error::{Error, KeyError};
use crate::ser::to_canon;

/// blake3 derive-key context. Changing it (or the canonical encoding) changes every key, so it ends
/// in the layout version ([`crate::LAYOUT_VERSION`], the `N` of `objects-vN`): keys of one version
/// never name entries of another.
pub const KEY_CONTEXT: &str = concat!("reynolds-cache 2026 task key v", layout_version!());

/// A 256-bit content key, shown as 64 lowercase hex characters.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Key([u8; 32]);

impl Key {
    /// The key of a canonical value.
    pub fn of_canon(value: &Canon) -> Key {
        let mut h = blake3::Hasher::new_derive_key(KEY_CONTEXT);
        h.update(value.to_compact().as_bytes());
        Key(*h.finalize().as_bytes())
    }

    /// The key of any serialisable value (via its canonical form).
    pub fn of<T: Serialize + ?Sized>(value: &T) -> Result<Key, KeyError> {
        Ok(Key::of_canon(&to_canon(value)?))
    }

    /// The raw 32 bytes.
    pub fn as_bytes(&self) -> &[u8; 32] {
        &self.0
    }

    /// 64 lowercase hex characters.
    pub fn to_hex(&self) -> String {
        blake3::Hash::from_bytes(self.0).to_hex().to_string()
    }

    /// Parse 64 hex characters (either case).
    pub fn from_hex(text: &str) -> Result<Key, Error> {
        blake3::Hash::from_hex(text)
            .map(|h| Key(*h.as_bytes()))
            .map_err(|_| Error::InvalidKey(text.to_owned()))
    }
}

impl fmt::Display for Key {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.to_hex())
    }
}

impl fmt::Debug for Key {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Key({})", self.to_hex())
    }
}

impl FromStr for Key {
    type Err = Error;
    fn from_str(s: &str) -> Result<Key, Error> {
        Key::from_hex(s)
    }
}

impl Serialize for Key {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.to_hex())
    }
}

impl<'de> serde::Deserialize<'de> for Key {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Key, D::Error> {
        let hex = String::deserialize(d)?;
        Key::from_hex(&hex).map_err(serde::de::Error::custom)
    }
}

/// What a cache entry was computed from: a kind, its fully resolved parameters (defaults
/// included), the keys of its inputs and the model version of the code that computes it.
/// The cache gives these no meaning; it only hashes and stores them.
#[derive(Debug, Clone, PartialEq)]
pub struct Task {
    kind: String,
    model_version: String,
    params: Canon,
    inputs: BTreeMap<String, Key>,
}

impl Task {
    /// A task without inputs. Fails if `params` holds NaN, infinities or non-string map keys.
    pub fn new<T: Serialize + ?Sized>(
        kind: impl Into<String>,
        model_version: impl Into<String>,
        params: &T,
    ) -> Result<Task, KeyError> {
        Ok(Task {
            kind: kind.into(),
            model_version: model_version.into(),
            params: to_canon(params).map_err(|e| e.within("params"))?,
            inputs: BTreeMap::new(),
        })
    }

    /// A task without inputs from parameters already in canonical form (e.g. an object built
    /// around a value converted once with [`to_canon`]): the same task [`Task::new`] gives for
    /// the value they stand for.
    pub fn from_params(
        kind: impl Into<String>,
        model_version: impl Into<String>,
        params: Canon,
    ) -> Task {
        Task {
            kind: kind.into(),
            model_version: model_version.into(),
            params,
            inputs: BTreeMap::new(),
        }
    }

    /// The same task with one more named input (the key of an entry it reads).
    #[must_use]
    pub fn with_input(mut self, name: impl Into<String>, key: Key) -> Task {
        self.inputs.insert(name.into(), key);
        self
    }

    /// The task kind (e.g. "simulate").
    pub fn kind(&self) -> &str {
        &self.kind
    }

    /// The model version the caller gave.
    pub fn model_version(&self) -> &str {
        &self.model_version
    }

    /// The canonical parameters.
    pub fn params(&self) -> &Canon {
        &self.params
    }

    /// Named input keys.
    pub fn inputs(&self) -> &BTreeMap<String, Key> {
        &self.inputs
    }

    /// The whole description as a canonical value.
    pub fn to_canon(&self) -> Canon {
        let inputs = self
            .inputs
            .iter()
            .map(|(k, v)| (k.clone(), Canon::Str(v.to_hex())));
        Canon::object([
            ("inputs".to_owned(), Canon::object(inputs)),
            ("kind".to_owned(), Canon::Str(self.kind.clone())),
            (
                "model_version".to_owned(),
                Canon::Str(self.model_version.clone()),
            ),
            ("params".to_owned(), self.params.clone()),
        ])
    }

    /// The exact bytes the key is computed over (what [`Task::to_canon`] renders to, written
    /// directly because this is on the lookup path).
    pub fn canonical_json(&self) -> String {
        let mut out = String::with_capacity(512);
        out.push_str("{\"inputs\":{");
        for (n, (name, key)) in self.inputs.iter().enumerate() {
            if n > 0 {
                out.push(',');
            }
            write_str(&mut out, name);
            out.push_str(":\"");
            out.push_str(&key.to_hex());
            out.push('"');
        }
        out.push_str("},\"kind\":");
        write_str(&mut out, &self.kind);
        out.push_str(",\"model_version\":");
        write_str(&mut out, &self.model_version);
        out.push_str(",\"params\":");
        self.params.write_compact(&mut out);
        out.push('}');
        out
    }

    /// The task's key.
    pub fn key(&self) -> Key {
        let mut h = blake3::Hasher::new_derive_key(KEY_CONTEXT);
        h.update(self.canonical_json().as_bytes());
        Key(*h.finalize().as_bytes())
    }

    /// Read back a description stored by [`Task::to_canon`].
    pub(crate) fn from_canon(value: &Canon) -> Option<Task> {
        let Canon::Object(map) = value else {
            return None;
        };
        if map.len() != 4 {
            return None;
        }
        let Some(Canon::Object(inputs)) = map.get("inputs") else {
            return None;
        };
        let inputs = inputs
            .iter()
            .map(|(k, v)| Some((k.clone(), Key::from_hex(v.as_str()?).ok()?)))
            .collect::<Option<BTreeMap<_, _>>>()?;
        Some(Task {
            kind: map.get("kind")?.as_str()?.to_owned(),
            model_version: map.get("model_version")?.as_str()?.to_owned(),
            params: map.get("params")?.clone(),
            inputs,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_hex_roundtrip_and_rejects_junk() {
        let k = Key::of(&("a", 1)).unwrap_or(Key([0; 32]));
        assert_eq!(Key::from_hex(&k.to_hex()).ok(), Some(k));
        assert!(Key::from_hex("abc").is_err());
        assert!(Key::from_hex(&"g".repeat(64)).is_err());
    }

    #[test]
    fn task_roundtrips_and_inputs_matter() {
        let a = Task::new("spectrum", "1", &[1.5, 2.0]).unwrap_or_else(|e| panic!("{e}"));
        let b = a.clone().with_input("snapshot", a.key());
        assert_ne!(a.key(), b.key());
        assert_eq!(Task::from_canon(&b.to_canon()), Some(b.clone()));
        assert!(b.canonical_json().starts_with(r#"{"inputs":{"snapshot":""#));
        assert_eq!(b.canonical_json(), b.to_canon().to_compact());
        assert_eq!(b.key(), Key::of_canon(&b.to_canon()));
        let c = Task::new("spectrum", "2", &[1.5, 2.0]).unwrap_or_else(|e| panic!("{e}"));
        assert_ne!(a.key(), c.key(), "model version must be in the key");
    }

    #[test]
    fn params_built_from_parts_give_the_task_of_the_whole_value() {
        #[derive(Serialize)]
        struct Engine {
            eta: f64,
            kernel: &'static str,
            steps: Vec<u32>,
        }
        #[derive(Serialize)]
        struct Segment<'a> {
            engine: &'a Engine,
            t_end: f64,
        }
        let engine = Engine {
            eta: 1.2,
            kernel: "cubic \"M4\"",
            steps: vec![1, 2],
        };
        let whole = Task::new(
            "simulate",
            "1",
            &Segment {
                engine: &engine,
                t_end: 0.25,
            },
        )
        .unwrap_or_else(|e| panic!("{e}"));
        let params = Canon::object([
            (
                "engine".to_owned(),
                to_canon(&engine).unwrap_or_else(|e| panic!("{e}")),
            ),
            ("t_end".to_owned(), Canon::Float(0.25)),
        ]);
        let built = Task::from_params("simulate", "1", params);
        assert_eq!(built.key(), whole.key());
        assert_eq!(built, whole, "equal descriptions compare equal");
    }

    #[test]
    fn nan_is_rejected_with_its_path() {
        #[derive(Serialize)]
        struct P {
            viscosity: V,
        }
        #[derive(Serialize)]
        struct V {
            alpha: Vec<f64>,
        }
        let p = P {
            viscosity: V {
                alpha: vec![0.1, f64::NAN],
            },
        };
        let err = Task::new("x", "1", &p).err().map(|e| e.to_string());
        assert_eq!(
            err.as_deref(),
            Some("at params.viscosity.alpha.1: NaN is not a finite number; keys are only defined for finite floats")
        );
    }
}
