//! A serde `Serializer` into [`Canon`], so any `Serialize` type (a study's resolved parameters, a
//! `serde_json::Value`, a map) gets the same canonical form without passing through `serde_json`,
//! which would silently turn NaN into `null`. Enums use serde's externally tagged form, as JSON does.

use std::collections::BTreeMap;

use serde::ser::{self, Serialize};

use crate::canon::Canon;
use crate::error::KeyError;

/// Canonical form of any serialisable value; fails on NaN, infinities and non-string map keys,
/// naming where in the value the problem is.
pub fn to_canon<T: Serialize + ?Sized>(value: &T) -> Result<Canon, KeyError> {
    value.serialize(CanonSerializer)
}

impl ser::Error for KeyError {
    fn custom<T: std::fmt::Display>(msg: T) -> Self {
        KeyError::Custom {
            path: String::new(),
            message: msg.to_string(),
        }
    }
}

fn float(x: f64) -> Result<Canon, KeyError> {
    // ok_or_else: the message's formatting is paid only on the error path.
    Canon::float(x).ok_or_else(|| KeyError::NonFinite {
        path: String::new(),
        value: x.to_string(),
    })
}

fn tagged(variant: &str, value: Canon) -> Canon {
    Canon::Object(BTreeMap::from([(variant.to_owned(), value)]))
}

struct CanonSerializer;

impl ser::Serializer for CanonSerializer {
    type Ok = Canon;
    type Error = KeyError;
    type SerializeSeq = SeqBuilder;
    type SerializeTuple = SeqBuilder;
    type SerializeTupleStruct = SeqBuilder;
    type SerializeTupleVariant = SeqBuilder;
    type SerializeMap = MapBuilder;
    type SerializeStruct = MapBuilder;
    type SerializeStructVariant = MapBuilder;

    fn serialize_bool(self, v: bool) -> Result<Canon, KeyError> {
        Ok(Canon::Bool(v))
    }
    fn serialize_i8(self, v: i8) -> Result<Canon, KeyError> {
        Ok(Canon::Int(v.into()))
    }
    fn serialize_i16(self, v: i16) -> Result<Canon, KeyError> {
        Ok(Canon::Int(v.into()))
    }
    fn serialize_i32(self, v: i32) -> Result<Canon, KeyError> {
        Ok(Canon::Int(v.into()))
    }
    fn serialize_i64(self, v: i64) -> Result<Canon, KeyError> {
        Ok(Canon::Int(v.into()))
    }
    fn serialize_i128(self, v: i128) -> Result<Canon, KeyError> {
        if v < i128::from(i64::MIN) || v > i128::from(u64::MAX) {
            return Err(KeyError::Custom {
                path: String::new(),
                message: format!("integer {v} is outside the 64-bit range"),
            });
        }
        Ok(Canon::Int(v))
    }
    fn serialize_u8(self, v: u8) -> Result<Canon, KeyError> {
        Ok(Canon::Int(v.into()))
    }
    fn serialize_u16(self, v: u16) -> Result<Canon, KeyError> {
        Ok(Canon::Int(v.into()))
    }
    fn serialize_u32(self, v: u32) -> Result<Canon, KeyError> {
        Ok(Canon::Int(v.into()))
    }
    fn serialize_u64(self, v: u64) -> Result<Canon, KeyError> {
        Ok(Canon::Int(v.into()))
    }
    fn serialize_u128(self, v: u128) -> Result<Canon, KeyError> {
        match i128::try_from(v) {
            Ok(i) => self.serialize_i128(i),
            Err(_) => self.serialize_i128(i128::MAX),
        }
    }
    fn serialize_f32(self, v: f32) -> Result<Canon, KeyError> {
        // Through the f32's own shortest text, so 0.1f32 keys like 0.1 rather than 0.10000000149.
        float(v.to_string().parse::<f64>().unwrap_or(f64::from(v)))
    }
    fn serialize_f64(self, v: f64) -> Result<Canon, KeyError> {
        float(v)
    }
    fn serialize_char(self, v: char) -> Result<Canon, KeyError> {
        Ok(Canon::Str(v.to_string()))
    }
    fn serialize_str(self, v: &str) -> Result<Canon, KeyError> {
        Ok(Canon::Str(v.to_owned()))
    }
    fn serialize_bytes(self, v: &[u8]) -> Result<Canon, KeyError> {
        Ok(Canon::Array(
            v.iter().map(|b| Canon::Int((*b).into())).collect(),
        ))
    }
    fn serialize_none(self) -> Result<Canon, KeyError> {
        Ok(Canon::Null)
    }
    fn serialize_some<T: Serialize + ?Sized>(self, value: &T) -> Result<Canon, KeyError> {
        value.serialize(self)
    }
    fn serialize_unit(self) -> Result<Canon, KeyError> {
        Ok(Canon::Null)
    }
    fn serialize_unit_struct(self, _name: &'static str) -> Result<Canon, KeyError> {
        Ok(Canon::Null)
    }
    fn serialize_unit_variant(
        self,
        _name: &'static str,
        _index: u32,
        variant: &'static str,
    ) -> Result<Canon, KeyError> {
        Ok(Canon::Str(variant.to_owned()))
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(
        self,
        _name: &'static str,
        value: &T,
    ) -> Result<Canon, KeyError> {
        value.serialize(self)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        _name: &'static str,
        _index: u32,
        variant: &'static str,
        value: &T,
    ) -> Result<Canon, KeyError> {
        let inner = value
            .serialize(CanonSerializer)
            .map_err(|e| e.within(variant))?;
        Ok(tagged(variant, inner))
    }
    fn serialize_seq(self, len: Option<usize>) -> Result<SeqBuilder, KeyError> {
        Ok(SeqBuilder {
            items: Vec::with_capacity(len.unwrap_or(0)),
            variant: None,
        })
    }
    fn serialize_tuple(self, len: usize) -> Result<SeqBuilder, KeyError> {
        self.serialize_seq(Some(len))
    }
    fn serialize_tuple_struct(self, _: &'static str, len: usize) -> Result<SeqBuilder, KeyError> {
        self.serialize_seq(Some(len))
    }
    fn serialize_tuple_variant(
        self,
        _name: &'static str,
        _index: u32,
        variant: &'static str,
        len: usize,
    ) -> Result<SeqBuilder, KeyError> {
        Ok(SeqBuilder {
            items: Vec::with_capacity(len),
            variant: Some(variant),
        })
    }
    fn serialize_map(self, _len: Option<usize>) -> Result<MapBuilder, KeyError> {
        Ok(MapBuilder::default())
    }
    fn serialize_struct(self, _: &'static str, _len: usize) -> Result<MapBuilder, KeyError> {
        Ok(MapBuilder::default())
    }
    fn serialize_struct_variant(
        self,
        _name: &'static str,
        _index: u32,
        variant: &'static str,
        _len: usize,
    ) -> Result<MapBuilder, KeyError> {
        Ok(MapBuilder {
            variant: Some(variant),
            ..MapBuilder::default()
        })
    }
}

/// Collects arrays and tuples.
struct SeqBuilder {
    items: Vec<Canon>,
    variant: Option<&'static str>,
}

impl SeqBuilder {
    fn push<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), KeyError> {
        let index = self.items.len().to_string();
        let v = value
            .serialize(CanonSerializer)
            .map_err(|e| e.within(&index))?;
        self.items.push(v);
        Ok(())
    }
    fn finish(self) -> Result<Canon, KeyError> {
        let arr = Canon::Array(self.items);
        Ok(match self.variant {
            Some(v) => tagged(v, arr),
            None => arr,
        })
    }
}

impl ser::SerializeSeq for SeqBuilder {
    type Ok = Canon;
    type Error = KeyError;
    fn serialize_element<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), KeyError> {
        self.push(value)
    }
    fn end(self) -> Result<Canon, KeyError> {
        self.finish()
    }
}

impl ser::SerializeTuple for SeqBuilder {
    type Ok = Canon;
    type Error = KeyError;
    fn serialize_element<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), KeyError> {
        self.push(value)
    }
    fn end(self) -> Result<Canon, KeyError> {
        self.finish()
    }
}

impl ser::SerializeTupleStruct for SeqBuilder {
    type Ok = Canon;
    type Error = KeyError;
    fn serialize_field<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), KeyError> {
        self.push(value)
    }
    fn end(self) -> Result<Canon, KeyError> {
        self.finish()
    }
}

impl ser::SerializeTupleVariant for SeqBuilder {
    type Ok = Canon;
    type Error = KeyError;
    fn serialize_field<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), KeyError> {
        self.push(value)
    }
    fn end(self) -> Result<Canon, KeyError> {
        self.finish()
    }
}

/// Collects maps and structs; keys must serialise to strings (or integers, written as strings).
#[derive(Default)]
struct MapBuilder {
    map: BTreeMap<String, Canon>,
    pending: Option<String>,
    variant: Option<&'static str>,
}

impl MapBuilder {
    fn insert<T: Serialize + ?Sized>(&mut self, key: String, value: &T) -> Result<(), KeyError> {
        let v = value
            .serialize(CanonSerializer)
            .map_err(|e| e.within(&key))?;
        if self.map.contains_key(&key) {
            return Err(KeyError::DuplicateKey {
                path: String::new(),
                key,
            });
        }
        self.map.insert(key, v);
        Ok(())
    }
    fn finish(self) -> Result<Canon, KeyError> {
        let obj = Canon::Object(self.map);
        Ok(match self.variant {
            Some(v) => tagged(v, obj),
            None => obj,
        })
    }
}

impl ser::SerializeMap for MapBuilder {
    type Ok = Canon;
    type Error = KeyError;
    fn serialize_key<T: Serialize + ?Sized>(&mut self, key: &T) -> Result<(), KeyError> {
        let k = match key.serialize(CanonSerializer)? {
            Canon::Str(s) => s,
            Canon::Int(i) => i.to_string(),
            other => {
                return Err(KeyError::Custom {
                    path: String::new(),
                    message: format!("map key {} is not a string", other.to_compact()),
                })
            }
        };
        self.pending = Some(k);
        Ok(())
    }
    fn serialize_value<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), KeyError> {
        let key = self.pending.take().ok_or_else(|| KeyError::Custom {
            path: String::new(),
            message: "map value without a key".into(),
        })?;
        self.insert(key, value)
    }
    fn end(self) -> Result<Canon, KeyError> {
        self.finish()
    }
}

impl ser::SerializeStruct for MapBuilder {
    type Ok = Canon;
    type Error = KeyError;
    fn serialize_field<T: Serialize + ?Sized>(
        &mut self,
        key: &'static str,
        value: &T,
    ) -> Result<(), KeyError> {
        self.insert(key.to_owned(), value)
    }
    fn end(self) -> Result<Canon, KeyError> {
        self.finish()
    }
}

impl ser::SerializeStructVariant for MapBuilder {
    type Ok = Canon;
    type Error = KeyError;
    fn serialize_field<T: Serialize + ?Sized>(
        &mut self,
        key: &'static str,
        value: &T,
    ) -> Result<(), KeyError> {
        self.insert(key.to_owned(), value)
    }
    fn end(self) -> Result<Canon, KeyError> {
        self.finish()
    }
}

impl Serialize for Canon {
    fn serialize<S: ser::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use ser::{SerializeMap, SerializeSeq};
        match self {
            Canon::Null => s.serialize_unit(),
            Canon::Bool(b) => s.serialize_bool(*b),
            Canon::Int(i) => match i64::try_from(*i) {
                Ok(v) => s.serialize_i64(v),
                Err(_) => s.serialize_u64(u64::try_from(*i).unwrap_or(u64::MAX)),
            },
            Canon::Float(x) => s.serialize_f64(*x),
            Canon::Str(v) => s.serialize_str(v),
            Canon::Array(items) => {
                let mut seq = s.serialize_seq(Some(items.len()))?;
                for item in items {
                    seq.serialize_element(item)?;
                }
                seq.end()
            }
            Canon::Object(map) => {
                let mut m = s.serialize_map(Some(map.len()))?;
                for (k, v) in map {
                    m.serialize_entry(k, v)?;
                }
                m.end()
            }
        }
    }
}
