//! Canonical JSON: the one byte string a value is hashed as.
//!
//! The crate writes and parses this format itself instead of going through `serde_json`, whose map
//! order and float parsing depend on features that any crate in a build can switch on
//! (`preserve_order`, `float_roundtrip`, `arbitrary_precision`). Rules:
//! - object keys sorted by their UTF-8 bytes (the order of [`BTreeMap`]); duplicates are rejected;
//! - integers and floats are distinct types: `1` is an integer, `1.0` a float, they hash differently;
//! - floats in the shortest form that parses back to the same `f64`, always with a `.` (or an
//!   exponent past 1e16 / below 1e-7); `-0.0` is stored as `0.0`; NaN and infinities are rejected;
//! - strings escape only `"`, `\` and control characters; everything else is raw UTF-8;
//! - the compact form has no whitespace; the pretty form (for people) indents by two spaces.

use std::collections::BTreeMap;
use std::fmt::Write as _;

/// A JSON value in canonical form: what keys are computed over.
#[derive(Debug, Clone, PartialEq)]
pub enum Canon {
    /// `null`.
    Null,
    /// `true` / `false`.
    Bool(bool),
    /// An integer (any `i64` or `u64`), never confused with a float.
    Int(i128),
    /// A finite float, never `-0.0` (see [`Canon::float`]).
    Float(f64),
    /// A string.
    Str(String),
    /// An array.
    Array(Vec<Canon>),
    /// An object, keys sorted.
    Object(BTreeMap<String, Canon>),
}

/// Why a text is not canonical JSON (as parsed by [`Canon::parse`]).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("invalid JSON at byte {offset}: {reason}")]
pub struct ParseError {
    /// Byte offset of the problem.
    pub offset: usize,
    /// What is wrong there.
    pub reason: &'static str,
}

impl Canon {
    /// A float value; `None` for NaN and infinities. `-0.0` becomes `0.0` (they compare equal,
    /// and a parameter study never means them to differ).
    pub fn float(x: f64) -> Option<Canon> {
        if !x.is_finite() {
            return None;
        }
        Some(Canon::Float(if x == 0.0 { 0.0 } else { x }))
    }

    /// An object from pairs (later duplicates win; use only with distinct keys).
    pub fn object<I: IntoIterator<Item = (String, Canon)>>(pairs: I) -> Canon {
        Canon::Object(pairs.into_iter().collect())
    }

    /// The field `name` of an object.
    pub fn get(&self, name: &str) -> Option<&Canon> {
        match self {
            Canon::Object(m) => m.get(name),
            _ => None,
        }
    }

    /// The string, if this is one.
    pub fn as_str(&self) -> Option<&str> {
        match self {
            Canon::Str(s) => Some(s),
            _ => None,
        }
    }

    /// The integer, if this is one.
    pub fn as_int(&self) -> Option<i128> {
        match self {
            Canon::Int(i) => Some(*i),
            _ => None,
        }
    }

    /// The number as `f64` (integers converted), if this is one.
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Canon::Float(x) => Some(*x),
            Canon::Int(i) => Some(*i as f64),
            _ => None,
        }
    }

    /// Compact canonical JSON: the exact bytes that are hashed.
    pub fn to_compact(&self) -> String {
        let mut out = String::new();
        self.write_compact(&mut out);
        out
    }

    /// Append the compact canonical JSON to `out`.
    pub fn write_compact(&self, out: &mut String) {
        write_value(out, self, None, 0);
    }

    /// Indented canonical JSON with a final newline, for files people read (`params.json`).
    pub fn to_pretty(&self) -> String {
        let mut out = String::new();
        write_value(&mut out, self, Some(2), 0);
        out.push('\n');
        out
    }

    /// Parse JSON text (either form, or any whitespace) into a value.
    pub fn parse(text: &str) -> Result<Canon, ParseError> {
        let mut p = Parser {
            s: text.as_bytes(),
            i: 0,
        };
        let v = p.value(0)?;
        p.ws();
        if p.i != p.s.len() {
            return Err(p.err("trailing characters"));
        }
        Ok(v)
    }
}

/// Shortest round-trip text of a finite float, always recognisable as a float.
pub fn format_float(x: f64) -> String {
    let mut out = String::new();
    write_float(&mut out, x);
    out
}

/// A fixed buffer for `{:e}` output (at most 24 bytes for an f64), so floats cost no allocation.
struct SciBuf {
    buf: [u8; 40],
    len: usize,
}

impl std::fmt::Write for SciBuf {
    fn write_str(&mut self, s: &str) -> std::fmt::Result {
        let end = self.len + s.len();
        self.buf
            .get_mut(self.len..end)
            .ok_or(std::fmt::Error)?
            .copy_from_slice(s.as_bytes());
        self.len = end;
        Ok(())
    }
}

fn write_float(out: &mut String, x: f64) {
    if !write_short_decimal(out, x) {
        write_float_sci(out, x);
    }
}

/// Fast path for the common parameter floats (0.3, 1.25, 6.28...): if `x` is a decimal with at
/// most 6 fractional digits, write it without going through `{:e}` (3-4x faster). Gives the same
/// text as the general path: below 2^50 the k-digit decimals are more than 2 ulp apart, so the one
/// that divides back to `x` exactly (IEEE division rounds correctly, like parsing) is unique, and
/// the smallest k after dropping trailing zeros is the shortest form.
fn write_short_decimal(out: &mut String, x: f64) -> bool {
    const LIMIT: f64 = 1_125_899_906_842_624.0; // 2^50: a margin over the 2^52 bound
    let mut scale = 1.0;
    for k in 0..=6u32 {
        let m = (x * scale).round();
        if m != 0.0 && m.abs() < LIMIT && m / scale == x {
            let mut m = m.abs() as u64;
            let mut k = k;
            while k > 0 && m.is_multiple_of(10) {
                m /= 10;
                k -= 1;
            }
            let p = 10u64.pow(k);
            if x < 0.0 {
                out.push('-');
            }
            let _ = write!(out, "{}.", m / p);
            if k == 0 {
                out.push('0');
            } else {
                let _ = write!(out, "{:0width$}", m % p, width = k as usize);
            }
            return true;
        }
        scale *= 10.0;
    }
    false
}

fn write_float_sci(out: &mut String, x: f64) {
    // `{:e}` gives the shortest digits that round-trip (std's Grisu/Ryu-style algorithm);
    // the layout around those digits is ours, so it cannot drift with std's `Display`.
    let mut sci = SciBuf {
        buf: [0; 40],
        len: 0,
    };
    if write!(sci, "{x:e}").is_err() {
        let _ = write!(out, "{x:?}"); // unreachable for f64; still a valid float text
        return;
    }
    let sci = std::str::from_utf8(&sci.buf[..sci.len]).unwrap_or("0e0");
    let (mantissa, exp) = sci.split_once('e').unwrap_or((sci, "0"));
    let exp: i32 = exp.parse().unwrap_or(0);
    if let Some(m) = mantissa.strip_prefix('-') {
        out.push('-');
        return layout(out, m, exp);
    }
    layout(out, mantissa, exp);
}

/// Place the digits of `d[.ddd]` x 10^exp as plain decimal (1e-7 <= |x| < 1e16) or exponent form.
fn layout(out: &mut String, mantissa: &str, exp: i32) {
    let (first, rest) = mantissa.split_once('.').unwrap_or((mantissa, ""));
    if (-7..=15).contains(&exp) {
        if exp >= 0 {
            let int_more = exp as usize; // integer digits after the first
            out.push_str(first);
            if rest.len() <= int_more {
                out.push_str(rest);
                out.extend(std::iter::repeat_n('0', int_more - rest.len()));
                out.push_str(".0");
            } else {
                out.push_str(&rest[..int_more]);
                out.push('.');
                out.push_str(&rest[int_more..]);
            }
        } else {
            out.push_str("0.");
            out.extend(std::iter::repeat_n('0', (-exp - 1) as usize));
            out.push_str(first);
            out.push_str(rest);
        }
    } else {
        out.push_str(first);
        out.push('.');
        out.push_str(if rest.is_empty() { "0" } else { rest });
        let _ = write!(out, "e{exp}");
    }
}

pub(crate) fn write_str(out: &mut String, s: &str) {
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            c if (c as u32) < 0x20 => {
                let _ = write!(out, "\\u{:04x}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
}

fn newline(out: &mut String, indent: Option<usize>, depth: usize) {
    if let Some(n) = indent {
        out.push('\n');
        out.extend(std::iter::repeat_n(' ', n * depth));
    }
}

fn write_value(out: &mut String, v: &Canon, indent: Option<usize>, depth: usize) {
    match v {
        Canon::Null => out.push_str("null"),
        Canon::Bool(b) => out.push_str(if *b { "true" } else { "false" }),
        Canon::Int(i) => {
            let _ = write!(out, "{i}");
        }
        Canon::Float(x) => write_float(out, *x),
        Canon::Str(s) => write_str(out, s),
        Canon::Array(items) if items.is_empty() => out.push_str("[]"),
        Canon::Array(items) => {
            out.push('[');
            for (n, item) in items.iter().enumerate() {
                if n > 0 {
                    out.push(',');
                }
                newline(out, indent, depth + 1);
                write_value(out, item, indent, depth + 1);
            }
            newline(out, indent, depth);
            out.push(']');
        }
        Canon::Object(map) if map.is_empty() => out.push_str("{}"),
        Canon::Object(map) => {
            out.push('{');
            for (n, (k, item)) in map.iter().enumerate() {
                if n > 0 {
                    out.push(',');
                }
                newline(out, indent, depth + 1);
                write_str(out, k);
                out.push(':');
                if indent.is_some() {
                    out.push(' ');
                }
                write_value(out, item, indent, depth + 1);
            }
            newline(out, indent, depth);
            out.push('}');
        }
    }
}

/// Nesting deeper than this is refused (no stack overflow on hostile input).
const MAX_DEPTH: usize = 128;

struct Parser<'a> {
    s: &'a [u8],
    i: usize,
}

impl Parser<'_> {
    fn err(&self, reason: &'static str) -> ParseError {
        ParseError {
            offset: self.i,
            reason,
        }
    }

    fn ws(&mut self) {
        while let Some(b' ' | b'\n' | b'\r' | b'\t') = self.s.get(self.i) {
            self.i += 1;
        }
    }

    fn eat(&mut self, lit: &[u8]) -> bool {
        if self.s[self.i..].starts_with(lit) {
            self.i += lit.len();
            true
        } else {
            false
        }
    }

    fn value(&mut self, depth: usize) -> Result<Canon, ParseError> {
        if depth > MAX_DEPTH {
            return Err(self.err("nesting too deep"));
        }
        self.ws();
        match self.s.get(self.i) {
            None => Err(self.err("unexpected end")),
            Some(b'n') if self.eat(b"null") => Ok(Canon::Null),
            Some(b't') if self.eat(b"true") => Ok(Canon::Bool(true)),
            Some(b'f') if self.eat(b"false") => Ok(Canon::Bool(false)),
            Some(b'"') => Ok(Canon::Str(self.string()?)),
            Some(b'[') => {
                self.i += 1;
                let mut items = Vec::new();
                self.ws();
                if self.eat(b"]") {
                    return Ok(Canon::Array(items));
                }
                loop {
                    items.push(self.value(depth + 1)?);
                    self.ws();
                    if self.eat(b"]") {
                        return Ok(Canon::Array(items));
                    }
                    if !self.eat(b",") {
                        return Err(self.err("expected ',' or ']'"));
                    }
                }
            }
            Some(b'{') => {
                self.i += 1;
                let mut map = BTreeMap::new();
                self.ws();
                if self.eat(b"}") {
                    return Ok(Canon::Object(map));
                }
                loop {
                    self.ws();
                    if self.s.get(self.i) != Some(&b'"') {
                        return Err(self.err("expected a string key"));
                    }
                    let at = self.i;
                    let k = self.string()?;
                    self.ws();
                    if !self.eat(b":") {
                        return Err(self.err("expected ':'"));
                    }
                    let v = self.value(depth + 1)?;
                    if map.insert(k, v).is_some() {
                        return Err(ParseError {
                            offset: at,
                            reason: "duplicate key",
                        });
                    }
                    self.ws();
                    if self.eat(b"}") {
                        return Ok(Canon::Object(map));
                    }
                    if !self.eat(b",") {
                        return Err(self.err("expected ',' or '}'"));
                    }
                }
            }
            Some(b'-' | b'0'..=b'9') => self.number(),
            Some(_) => Err(self.err("unexpected character")),
        }
    }

    fn number(&mut self) -> Result<Canon, ParseError> {
        let start = self.i;
        let mut is_float = false;
        while let Some(&b) = self.s.get(self.i) {
            match b {
                b'0'..=b'9' | b'-' | b'+' => {}
                b'.' | b'e' | b'E' => is_float = true,
                _ => break,
            }
            self.i += 1;
        }
        // The slice is ASCII by construction, so this cannot fail.
        let text = std::str::from_utf8(&self.s[start..self.i]).unwrap_or("");
        let bad = ParseError {
            offset: start,
            reason: "invalid number",
        };
        if is_float {
            let x: f64 = text.parse().map_err(|_| bad.clone())?;
            Canon::float(x).ok_or(ParseError {
                offset: start,
                reason: "number out of range",
            })
        } else {
            let i: i128 = text.parse().map_err(|_| bad)?;
            if i < i128::from(i64::MIN) || i > i128::from(u64::MAX) {
                return Err(ParseError {
                    offset: start,
                    reason: "integer out of range",
                });
            }
            Ok(Canon::Int(i))
        }
    }

    fn hex4(&mut self) -> Result<u32, ParseError> {
        let h = self
            .s
            .get(self.i..self.i + 4)
            .ok_or(self.err("short \\u escape"))?;
        let h = std::str::from_utf8(h).map_err(|_| self.err("bad \\u escape"))?;
        let v = u32::from_str_radix(h, 16).map_err(|_| self.err("bad \\u escape"))?;
        self.i += 4;
        Ok(v)
    }

    fn string(&mut self) -> Result<String, ParseError> {
        self.i += 1; // opening quote
        let mut out = Vec::new();
        loop {
            let Some(&b) = self.s.get(self.i) else {
                return Err(self.err("unterminated string"));
            };
            self.i += 1;
            match b {
                b'"' => break,
                b'\\' => {
                    let Some(&e) = self.s.get(self.i) else {
                        return Err(self.err("unterminated escape"));
                    };
                    self.i += 1;
                    let c = match e {
                        b'"' => '"',
                        b'\\' => '\\',
                        b'/' => '/',
                        b'b' => '\u{8}',
                        b'f' => '\u{c}',
                        b'n' => '\n',
                        b'r' => '\r',
                        b't' => '\t',
                        b'u' => {
                            let hi = self.hex4()?;
                            let code = if (0xD800..0xDC00).contains(&hi) {
                                if !self.eat(b"\\u") {
                                    return Err(self.err("lone surrogate"));
                                }
                                let lo = self.hex4()?;
                                if !(0xDC00..0xE000).contains(&lo) {
                                    return Err(self.err("lone surrogate"));
                                }
                                0x10000 + ((hi - 0xD800) << 10) + (lo - 0xDC00)
                            } else {
                                hi
                            };
                            char::from_u32(code).ok_or(self.err("invalid code point"))?
                        }
                        _ => return Err(self.err("unknown escape")),
                    };
                    let mut buf = [0u8; 4];
                    out.extend_from_slice(c.encode_utf8(&mut buf).as_bytes());
                }
                0..=0x1f => return Err(self.err("control character in string")),
                _ => out.push(b),
            }
        }
        String::from_utf8(out).map_err(|_| self.err("invalid UTF-8 in string"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floats_are_shortest_and_typed() {
        let cases = [
            (0.1, "0.1"),
            (1.0, "1.0"),
            (-2.5, "-2.5"),
            (100.0, "100.0"),
            (1e15, "1000000000000000.0"),
            (1e16, "1.0e16"),
            (1.5e300, "1.5e300"),
            (1e-7, "0.0000001"),
            (1.25e-8, "1.25e-8"),
            (-0.0, "0.0"),
            (0.30000000000000004, "0.30000000000000004"),
        ];
        for (x, want) in cases {
            let got = Canon::float(x).map(|v| v.to_compact());
            assert_eq!(got.as_deref(), Some(want), "{x:e}");
            assert_eq!(
                Canon::parse(want),
                Ok(Canon::float(x).unwrap_or(Canon::Null))
            );
        }
        assert_eq!(Canon::float(f64::NAN), None);
        assert_eq!(Canon::float(f64::NEG_INFINITY), None);
        assert_ne!(Canon::Int(1).to_compact(), Canon::Float(1.0).to_compact());
    }

    proptest::proptest! {
        #[test]
        fn fast_float_path_agrees_with_the_general_one(
            x in proptest::prelude::any::<f64>(),
            m in -10_000_000i64..10_000_000,
            k in 0i32..8,
        ) {
            for v in [x, m as f64 / 10f64.powi(k), m as f64 * 1e8] {
                if v.is_finite() && v != 0.0 {
                    let (mut fast, mut slow) = (String::new(), String::new());
                    write_float(&mut fast, v);
                    write_float_sci(&mut slow, v);
                    proptest::prop_assert_eq!(&fast, &slow, "{:e}", v);
                    proptest::prop_assert_eq!(fast.parse::<f64>().ok(), Some(v));
                }
            }
        }
    }

    #[test]
    fn parse_roundtrips_both_forms_and_rejects_junk() {
        let text = r#"{"b":[1,2.0,"x\"\\\n\u0001é"],"a":{"z":null,"y":true},"c":-7}"#;
        let v = Canon::parse(text).unwrap_or(Canon::Null);
        assert_eq!(
            v.to_compact(),
            r#"{"a":{"y":true,"z":null},"b":[1,2.0,"x\"\\\n\u0001é"],"c":-7}"#
        );
        assert_eq!(Canon::parse(&v.to_pretty()), Ok(v.clone()));
        for bad in [
            "",
            "{",
            r#"{"a":1,"a":2}"#,
            "[1,]",
            "1e999",
            "nul",
            "[1] x",
            "\"\u{1}\"",
        ] {
            assert!(Canon::parse(bad).is_err(), "{bad:?} parsed");
        }
        let deep = "[".repeat(1000);
        assert!(Canon::parse(&deep).is_err());
    }
}
