//! Property tests of keys (issue 4, item 1): how a description is ordered or spelled never changes
//! its key; any change of a value does.

use proptest::prelude::*;
use reynolds_cache::{Key, Task, KEY_CONTEXT, LAYOUT_VERSION};
use serde::ser::{SerializeMap, SerializeSeq};
use serde::{Serialize, Serializer};

/// A parameter tree whose maps keep the order they were built in (as YAML maps do), so the test
/// controls the order the cache sees.
#[derive(Debug, Clone)]
enum V {
    Null,
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(String),
    List(Vec<V>),
    Map(Vec<(String, V)>),
}

impl Serialize for V {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            V::Null => s.serialize_unit(),
            V::Bool(b) => s.serialize_bool(*b),
            V::Int(i) => s.serialize_i64(*i),
            V::Float(x) => s.serialize_f64(*x),
            V::Str(t) => s.serialize_str(t),
            V::List(items) => {
                let mut seq = s.serialize_seq(Some(items.len()))?;
                for i in items {
                    seq.serialize_element(i)?;
                }
                seq.end()
            }
            V::Map(pairs) => {
                let mut m = s.serialize_map(Some(pairs.len()))?;
                for (k, v) in pairs {
                    m.serialize_entry(k, v)?;
                }
                m.end()
            }
        }
    }
}

fn finite() -> impl Strategy<Value = f64> {
    prop_oneof![
        any::<f64>().prop_filter("finite", |x| x.is_finite()),
        (-1000i32..1000, 0u32..6).prop_map(|(m, e)| f64::from(m) / 10f64.powi(e as i32)),
    ]
}

fn tree() -> impl Strategy<Value = V> {
    let leaf = prop_oneof![
        Just(V::Null),
        any::<bool>().prop_map(V::Bool),
        any::<i64>().prop_map(V::Int),
        finite().prop_map(V::Float),
        "[a-z_.é ]{0,8}".prop_map(V::Str),
    ];
    leaf.prop_recursive(4, 48, 6, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..5).prop_map(V::List),
            prop::collection::btree_map("[a-z_]{1,6}", inner, 0..6)
                .prop_map(|m| V::Map(m.into_iter().collect())),
        ]
    })
}

/// The same tree with every map's entries in another order (a seeded shuffle).
fn reorder(v: &V, seed: &mut u64) -> V {
    match v {
        V::List(items) => V::List(items.iter().map(|i| reorder(i, seed)).collect()),
        V::Map(pairs) => {
            let mut p: Vec<_> = pairs
                .iter()
                .map(|(k, v)| (k.clone(), reorder(v, seed)))
                .collect();
            for i in (1..p.len()).rev() {
                *seed = seed
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                p.swap(i, (*seed >> 33) as usize % (i + 1));
            }
            V::Map(p)
        }
        other => other.clone(),
    }
}

/// Ways a YAML file may spell the same float: trailing zeros, exponents, a leading `+`.
fn respell(x: f64, style: u8) -> String {
    match style % 4 {
        0 => format!("{x:?}"),
        1 if x.fract() != 0.0 && x.abs() < 1e15 && x.abs() > 1e-5 => format!("{x}000"),
        2 => format!("{x:E}"),
        _ => format!("{x:e}"),
    }
}

/// Every float re-read from another spelling, as a YAML parser (`str::parse`) would read it.
fn respelled(v: &V, style: u8) -> V {
    match v {
        V::Float(x) => V::Float(respell(*x, style).parse().unwrap_or(f64::NAN)),
        V::List(items) => V::List(items.iter().map(|i| respelled(i, style)).collect()),
        V::Map(pairs) => V::Map(
            pairs
                .iter()
                .map(|(k, v)| (k.clone(), respelled(v, style)))
                .collect(),
        ),
        other => other.clone(),
    }
}

fn leaves(v: &V) -> usize {
    match v {
        V::List(items) => items.iter().map(leaves).sum::<usize>() + 1,
        V::Map(pairs) => pairs.iter().map(|(_, v)| leaves(v)).sum::<usize>() + 1,
        _ => 1,
    }
}

/// Change the `n`-th node (pre-order): a scalar gets another value (or type), a list grows, a map
/// gets a new key.
fn mutate(v: &V, n: &mut usize) -> V {
    let here = *n == 0;
    *n = n.wrapping_sub(1);
    match v {
        V::List(items) if here => V::List([items.clone(), vec![V::Null]].concat()),
        V::Map(pairs) if here => {
            let mut p = pairs.clone();
            p.push((format!("new{}", p.len()), V::Null));
            V::Map(p)
        }
        V::List(items) => V::List(items.iter().map(|i| mutate(i, n)).collect()),
        V::Map(pairs) => V::Map(
            pairs
                .iter()
                .map(|(k, v)| (k.clone(), mutate(v, n)))
                .collect(),
        ),
        _ if !here => v.clone(),
        V::Null => V::Bool(false),
        V::Bool(b) => V::Bool(!b),
        V::Int(i) if i.unsigned_abs() < (1 << 52) => V::Float(*i as f64), // same number, other type
        V::Int(i) => V::Int(i.wrapping_add(1)),
        V::Float(x) if x.fract() == 0.0 && x.abs() < 1e15 => V::Int(*x as i64),
        V::Float(x) => V::Float(if *x == f64::MAX { 0.0 } else { x.next_up() }),
        V::Str(s) => V::Str(format!("{s}x")),
    }
}

fn key(v: &V) -> Key {
    match Task::new("kind", "1", v) {
        Ok(t) => t.key(),
        Err(e) => panic!("finite tree refused: {e}"),
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn key_order_never_changes_a_key(v in tree(), seed in any::<u64>()) {
        let mut s = seed;
        prop_assert_eq!(key(&v), key(&reorder(&v, &mut s)));
    }

    #[test]
    fn float_spelling_never_changes_a_key(v in tree(), style in any::<u8>()) {
        prop_assert_eq!(key(&v), key(&respelled(&v, style)));
    }

    #[test]
    fn any_value_change_changes_the_key(v in tree(), pick in any::<usize>()) {
        let mut n = pick % leaves(&v);
        let changed = mutate(&v, &mut n);
        prop_assert_ne!(key(&v), key(&changed), "changed: {:?}", changed);
    }

    #[test]
    fn canonical_json_parses_back_to_itself(v in tree()) {
        let t = Task::new("kind", "1", &v).map_err(|e| TestCaseError::fail(e.to_string()))?;
        let text = t.canonical_json();
        let parsed = reynolds_cache::Canon::parse(&text).map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert_eq!(parsed.to_compact(), text);
    }
}

#[test]
fn yaml_style_decimals_give_one_key() {
    let a = V::Map(vec![(
        "alpha".into(),
        V::Float("0.10".parse().unwrap_or(0.0)),
    )]);
    let b = V::Map(vec![(
        "alpha".into(),
        V::Float("0.1".parse().unwrap_or(1.0)),
    )]);
    let c = V::Map(vec![(
        "alpha".into(),
        V::Float("1e-1".parse().unwrap_or(2.0)),
    )]);
    assert_eq!(key(&a), key(&b));
    assert_eq!(key(&a), key(&c));
}

#[test]
fn integers_and_floats_are_distinct_and_non_finite_is_refused() {
    assert_ne!(key(&V::Int(1)), key(&V::Float(1.0)));
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        assert!(Task::new("k", "1", &V::List(vec![V::Float(bad)])).is_err());
    }
    assert_eq!(key(&V::Float(0.0)), key(&V::Float(-0.0)), "-0.0 is 0.0");
}

#[test]
fn serde_json_values_and_structs_agree() {
    #[derive(Serialize)]
    struct P {
        mach: f64,
        nx: u32,
        kernel: &'static str,
    }
    let s = Task::new(
        "sim",
        "1",
        &P {
            mach: 0.3,
            nx: 32,
            kernel: "cubic",
        },
    );
    let j: Result<serde_json::Value, _> =
        serde_json::from_str(r#"{"nx":32,"kernel":"cubic","mach":0.30}"#);
    let j = j
        .map_err(|e| e.to_string())
        .and_then(|j| Task::new("sim", "1", &j).map_err(|e| e.to_string()));
    let (s, j) = (s.expect("a struct's task"), j.expect("a JSON value's task"));
    assert_eq!(s.key(), j.key());
}

#[test]
fn known_key_is_stable() {
    // Pins the encoding: if this changes, every cached result in the world is orphaned, so bump
    // LAYOUT_VERSION (which KEY_CONTEXT ends in) deliberately instead.
    assert_eq!(LAYOUT_VERSION, 2);
    assert_eq!(KEY_CONTEXT, "reynolds-cache 2026 task key v2");
    let t = Task::new("sim", "1", &V::Map(vec![("mach".into(), V::Float(0.3))]));
    let k = t.map(|t| (t.canonical_json(), t.key().to_hex()));
    let (json, hex) = k.unwrap_or_default();
    assert_eq!(
        json,
        r#"{"inputs":{},"kind":"sim","model_version":"1","params":{"mach":0.3}}"#
    );
    // blake3 in derive-key mode with KEY_CONTEXT over that JSON, computed independently (the
    // Python `blake3` package: blake3(json, derive_key_context=KEY_CONTEXT)); a literal, so a
    // change of context or hashing fails here.
    assert_eq!(
        hex,
        "19d3339dc2341f24a532a1e6960addc68a3f40d874c553b92a232a8686f8abbf"
    );
}
