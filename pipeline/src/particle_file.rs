//! Particle data from other codes, in three documented plain formats, all with the columns
//! x, y, z, vx, vy, vz, m, h and optionally rho (any other column is ignored):
//!
//! * CSV: UTF-8 text (a leading byte-order mark is skipped) with a header line naming the
//!   columns, in any order and any case, each at most once, then one particle per line with
//!   exactly as many comma-separated fields as the header. Blank lines and lines starting with
//!   `#` are skipped. Fields of the known columns must be numbers (Rust's float syntax, so `nan`
//!   and `inf` parse, and then fail the value rules below); fields of other columns are not
//!   read.
//! * NumPy `.npy`: a 1D structured array with fields of those names, in any case (other
//!   fixed-size fields are skipped), or a 2D float array of shape (N, 8) or (N, 9) whose
//!   columns are x, y, z, vx, vy, vz, m, h[, rho] in that order, C or Fortran order.
//! * NumPy `.npz` (`numpy.savez` / `savez_compressed`): one 1D array per column, named after it;
//!   or a single member holding one of the `.npy` layouts above. Member names are matched
//!   exactly (`x.npy`, not `X.npy`).
//!
//! The format is recognised from the file's first bytes (`\x93NUMPY`, `PK`), not its name; any
//! other file is read as CSV. NumPy numbers must be float64 or float32 (widened exactly), of
//! either byte order: integer, float16, complex and object dtypes are refused rather than
//! converted, as is an array whose header promises more data than the file holds (extra bytes
//! after the data are ignored).
//!
//! Rules on the values, checked by [`read`]: at least one particle; every value finite; m, h and
//! rho strictly positive. h is in the Price/Phantom convention (the cubic spline's support is
//! 2h). Against a periodic box of side L (`spectrum --box L`, [`ParticleData::check_box`]):
//! positions must lie in [-L, 2L) and are wrapped into [0, L), so a centred box [-L/2, L/2)
//! and particles that drifted out of the box are fine, while positions further out mean other
//! units or a wrong L and are refused; h must be at most L.
//!
//! A file that breaks a rule gives a [`FileError`] that names the file and the first problem;
//! a bad value is located by `line 7` in a CSV (the file's line, as an editor counts) or `row 5
//! (0-based)` in NumPy data (the index numpy gives it), and its column.

use npyz::{DType, Endianness, NpyFile, Order, TypeChar, TypeStr};
use std::io::{Cursor, Read};
use std::path::{Path, PathBuf};

/// Columns every file must have, in the order of the 2D `.npy` layout.
pub const COLUMNS: [&str; 8] = ["x", "y", "z", "vx", "vy", "vz", "m", "h"];

/// Particle data as read, one vector per column.
#[derive(Clone, Debug, PartialEq)]
pub struct ParticleData {
    /// Positions, velocities, masses and smoothing lengths, in the order of [`COLUMNS`].
    pub columns: [Vec<f64>; 8],
    /// Densities, if the file has a `rho` column.
    pub rho: Option<Vec<f64>>,
    /// The CSV line of each particle (from 1, as an editor counts); `None` for NumPy data,
    /// whose particles are named by their row index (from 0, as numpy counts).
    pub lines: Option<Vec<usize>>,
}

impl ParticleData {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.columns[0].len()
    }

    /// Whether the file held no particles.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Column by name (one of [`COLUMNS`]).
    pub fn column(&self, name: &str) -> &[f64] {
        let i = COLUMNS
            .iter()
            .position(|c| *c == name)
            .expect("known column");
        &self.columns[i]
    }

    /// Where particle `i` is in its file, for messages: `line 7` (CSV) or `row 5 (0-based)`.
    pub fn locate(&self, i: usize) -> String {
        match &self.lines {
            Some(lines) => format!("line {}", lines[i]),
            None => format!("row {i} (0-based)"),
        }
    }

    /// Check the particles against the periodic box [0, side)^3 (the module doc's box rules):
    /// positions in [-side, 2 side), h at most side.
    pub fn check_box(&self, side: f64) -> Result<(), String> {
        let h = self.column("h");
        let side_shown = number(side);
        for i in 0..self.len() {
            for (name, c) in COLUMNS.iter().zip(&self.columns).take(3) {
                // Wrapping a position many sides away would silently fold particles from a box
                // in other units (or a wrong --box) onto this one.
                if !(-side..2.0 * side).contains(&c[i]) {
                    return Err(format!(
                        "{}, column '{name}': {} is more than a box side outside [0, {side_shown}) \
                         (are the positions in the units of --box {side_shown}?)",
                        self.locate(i),
                        number(c[i])
                    ));
                }
            }
            // A support many times the box wraps onto itself: meaningless, and the
            // interpolation's cost grows as (h / side)^3 (h = 100 side ran for minutes).
            if h[i] > side {
                return Err(format!(
                    "{}, column 'h': {} is larger than the box side {side_shown} \
                     (are h and --box in the same units?)",
                    self.locate(i),
                    number(h[i])
                ));
            }
        }
        Ok(())
    }
}

/// A value for a message: shortest round trip, in exponent form outside [1e-4, 1e15) (plain
/// `{}` writes 1e300 as 301 digits).
pub(crate) fn number(v: f64) -> String {
    if v == 0.0 || !v.is_finite() || (1e-4..1e15).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// A particle file that could not be read, with the path and the problem.
#[derive(Debug, thiserror::Error)]
#[error("{}: {problem}", path.display())]
pub struct FileError {
    /// The file.
    pub path: PathBuf,
    /// What is wrong with it.
    pub problem: String,
}

/// Read a particle file in any of the formats above.
pub fn read(path: &Path) -> Result<ParticleData, FileError> {
    let fail = |problem: String| FileError {
        path: path.to_path_buf(),
        problem,
    };
    let bytes = std::fs::read(path).map_err(|e| fail(format!("cannot read it: {e}")))?;
    let (table, lines) = if bytes.starts_with(b"\x93NUMPY") {
        (npy_table(&bytes).map_err(fail)?, None)
    } else if bytes.starts_with(b"PK\x03\x04") || bytes.starts_with(b"PK\x05\x06") {
        (npz_table(&bytes).map_err(fail)?, None)
    } else {
        let (table, lines) = csv_table(&bytes).map_err(fail)?;
        (table, Some(lines))
    };
    let data = select(table, lines).map_err(fail)?;
    validate(&data).map_err(fail)?;
    Ok(data)
}

type Table = Vec<(String, Vec<f64>)>;

fn select(mut table: Table, lines: Option<Vec<usize>>) -> Result<ParticleData, String> {
    let mut take = |name: &str| {
        table
            .iter_mut()
            .find(|(n, _)| n == name)
            .map(|(_, v)| std::mem::take(v))
    };
    let mut columns: [Vec<f64>; 8] = Default::default();
    let mut missing = Vec::new();
    for (i, name) in COLUMNS.iter().enumerate() {
        match take(name) {
            Some(v) => columns[i] = v,
            None => missing.push(*name),
        }
    }
    if !missing.is_empty() {
        return Err(format!(
            "missing column(s) {}: expected x, y, z, vx, vy, vz, m, h",
            missing.join(", ")
        ));
    }
    let rho = take("rho");
    let n = columns[0].len();
    for (name, c) in COLUMNS
        .iter()
        .zip(&columns)
        .chain(rho.iter().map(|r| (&"rho", r)))
    {
        if c.len() != n {
            return Err(format!(
                "column '{name}' has {} values but 'x' has {n}",
                c.len()
            ));
        }
    }
    if n == 0 {
        return Err("no particles in it".into());
    }
    Ok(ParticleData {
        columns,
        rho,
        lines,
    })
}

/// The value rules: all finite, m, h and rho positive. Row by row, so the message names the
/// first bad particle in the file, with its line or row (the engine's own checks would only
/// give an index into one column).
fn validate(d: &ParticleData) -> Result<(), String> {
    let named: Vec<(&str, &[f64])> = COLUMNS
        .iter()
        .copied()
        .zip(d.columns.iter().map(Vec::as_slice))
        .chain(d.rho.as_deref().map(|r| ("rho", r)))
        .collect();
    for i in 0..d.len() {
        for &(name, c) in &named {
            let v = c[i];
            let why = if !v.is_finite() {
                "not a finite number".to_string()
            } else if v <= 0.0 && matches!(name, "m" | "h" | "rho") {
                format!("{name} must be positive")
            } else {
                continue;
            };
            return Err(format!(
                "{}, column '{name}': {} ({why})",
                d.locate(i),
                number(v)
            ));
        }
    }
    Ok(())
}

/// The CSV's columns by header name, and the file line of each particle.
fn csv_table(bytes: &[u8]) -> Result<(Table, Vec<usize>), String> {
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let at = e.valid_up_to();
        let line = bytes[..at].iter().filter(|&&b| b == b'\n').count() + 1;
        format!(
            "line {line}: not UTF-8 text (byte {at}), so not a CSV file; nor a .npy or .npz \
             file, which start with \\x93NUMPY or PK"
        )
    })?;
    // Excel and some Windows tools start UTF-8 text with a byte-order mark, which would
    // otherwise become part of the first column's name.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let (hline, header) = lines.next().ok_or("empty: expected a CSV header line")?;
    let names: Vec<String> = header
        .split(',')
        .map(|s| s.trim().trim_matches('"').to_ascii_lowercase())
        .collect();
    // A file that names none of the columns is not particle CSV at all (numbers without a
    // header, another separator, some other text): show what was found, not a list of misses.
    if !names.iter().any(|n| COLUMNS.contains(&n.as_str())) {
        let found: String = header.chars().take(60).collect();
        return Err(format!(
            "line {hline}: expected a header naming x, y, z, vx, vy, vz, m, h, found '{found}'"
        ));
    }
    for (i, n) in names.iter().enumerate() {
        if names[..i].contains(n) {
            return Err(format!(
                "line {hline}: column '{n}' appears twice in the header"
            ));
        }
    }
    let wanted: Vec<bool> = names
        .iter()
        .map(|n| COLUMNS.contains(&n.as_str()) || n == "rho")
        .collect();
    let mut cols: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
    let mut rows = Vec::new();
    for (ln, line) in lines {
        let mut count = 0;
        for (c, field) in line.split(',').enumerate() {
            count += 1;
            if c >= names.len() || !wanted[c] {
                continue;
            }
            let v: f64 = field.trim().parse().map_err(|_| {
                format!(
                    "line {ln}, column '{}': cannot read '{}' as a number",
                    names[c],
                    field.trim()
                )
            })?;
            cols[c].push(v);
        }
        if count != names.len() {
            return Err(format!(
                "line {ln}: {count} fields, but the header names {}",
                names.len()
            ));
        }
        rows.push(ln);
    }
    Ok((names.into_iter().zip(cols).collect(), rows))
}

/// Reads one float from the start of a byte slice; the flag says big-endian.
type Decoder = fn(&[u8], bool) -> f64;

/// Decoder of one float of a given numpy type.
fn float_reader(ts: &TypeStr, what: &str) -> Result<Decoder, String> {
    if ts.type_char() != TypeChar::Float || !matches!(ts.size_field(), 4 | 8) {
        return Err(format!(
            "{what} has dtype {ts}; expected float32 or float64"
        ));
    }
    Ok(if ts.size_field() == 8 {
        |b, big| {
            let a: [u8; 8] = b[..8].try_into().expect("8 bytes");
            if big {
                f64::from_be_bytes(a)
            } else {
                f64::from_le_bytes(a)
            }
        }
    } else {
        |b, big| {
            let a: [u8; 4] = b[..4].try_into().expect("4 bytes");
            f64::from(if big {
                f32::from_be_bytes(a)
            } else {
                f32::from_le_bytes(a)
            })
        }
    })
}

fn npy_table(bytes: &[u8]) -> Result<Table, String> {
    match npy_content(bytes)? {
        NpyContent::Table(t) => Ok(t),
        NpyContent::Vector(_) => {
            Err("a 1D array; expected a structured array or a 2D array of shape (N, 8)".into())
        }
    }
}

enum NpyContent {
    Table(Table),
    Vector(Vec<f64>),
}

fn npy_content(bytes: &[u8]) -> Result<NpyContent, String> {
    let npy = NpyFile::new(bytes).map_err(|e| match e.kind() {
        std::io::ErrorKind::UnexpectedEof => {
            "truncated: the file ends inside its .npy header".into()
        }
        _ => format!("not a readable .npy array: {e}"),
    })?;
    let shape: Vec<usize> = npy.shape().iter().map(|&s| s as usize).collect();
    let order = npy.order();
    let dtype = npy.dtype();
    let data: &[u8] = npy.into_inner();
    let rows = shape.first().copied().unwrap_or(1);
    // The header's shape is untrusted: its byte count is computed with checked arithmetic (a
    // wrapped product let a tiny file claim 2^61 rows and crashed the reader).
    let short = |need: Option<usize>| match need {
        Some(need) => format!(
            "truncated: the header promises {need} data bytes, the file has {}",
            data.len()
        ),
        None => format!("truncated: the header's shape {shape:?} is more data than any file holds"),
    };
    let fits = |need: Option<usize>| need.is_some_and(|need| data.len() >= need);
    match dtype {
        DType::Plain(ts) => {
            let read = float_reader(&ts, "the array")?;
            let size = ts.size_field() as usize;
            let big = ts.endianness() == Endianness::Big;
            let need = shape
                .iter()
                .try_fold(size, |bytes, &s| bytes.checked_mul(s));
            if !fits(need) {
                return Err(short(need));
            }
            let at = |e: usize| read(&data[e * size..], big);
            match shape.as_slice() {
                [n] => Ok(NpyContent::Vector((0..*n).map(at).collect())),
                [n, c] if *c == 8 || *c == 9 => {
                    let names = COLUMNS.iter().copied().chain(["rho"]);
                    let cols = names
                        .take(*c)
                        .enumerate()
                        .map(|(j, name)| {
                            let v = (0..*n)
                                .map(|i| match order {
                                    Order::C => at(i * c + j),
                                    Order::Fortran => at(j * n + i),
                                })
                                .collect();
                            (name.to_string(), v)
                        })
                        .collect();
                    Ok(NpyContent::Table(cols))
                }
                _ => Err(format!(
                    "array of shape {shape:?}; expected (N, 8) with columns x, y, z, vx, vy, vz, \
                     m, h, (N, 9) with rho after them, or a structured array"
                )),
            }
        }
        DType::Record(fields) => {
            if shape.len() != 1 {
                return Err(format!("structured array of shape {shape:?}; expected 1D"));
            }
            let mut offset = 0;
            let mut layout = Vec::new();
            for f in &fields {
                let size = f
                    .dtype
                    .num_bytes()
                    .ok_or_else(|| format!("field '{}' has a variable-size dtype", f.name))?;
                let name = f.name.to_ascii_lowercase();
                if COLUMNS.contains(&name.as_str()) || name == "rho" {
                    let DType::Plain(ts) = &f.dtype else {
                        return Err(format!("field '{}' is not a scalar", f.name));
                    };
                    let read = float_reader(ts, &format!("field '{}'", f.name))?;
                    layout.push((name, offset, read, ts.endianness() == Endianness::Big));
                }
                offset += size;
            }
            let need = rows.checked_mul(offset);
            if !fits(need) {
                return Err(short(need));
            }
            Ok(NpyContent::Table(
                layout
                    .into_iter()
                    .map(|(name, off, read, big)| {
                        let v = (0..rows)
                            .map(|i| read(&data[i * offset + off..], big))
                            .collect();
                        (name, v)
                    })
                    .collect(),
            ))
        }
        DType::Array(..) => Err("a sub-array dtype; expected floats".into()),
    }
}

fn npz_table(bytes: &[u8]) -> Result<Table, String> {
    let mut zip = zip::ZipArchive::new(Cursor::new(bytes))
        .map_err(|e| format!("not a readable .npz (zip) archive: {e}"))?;
    let members: Vec<String> = zip.file_names().map(str::to_string).collect();
    let mut member = |name: &str| -> Result<Vec<u8>, String> {
        let mut f = zip
            .by_name(name)
            .map_err(|e| format!("member '{name}': {e}"))?;
        let mut buf = Vec::new();
        f.read_to_end(&mut buf)
            .map_err(|e| format!("member '{name}': {e}"))?;
        Ok(buf)
    };
    let has = |c: &str| members.iter().any(|m| m == &format!("{c}.npy"));
    if COLUMNS.iter().all(|c| has(c)) {
        let mut table = Table::new();
        for c in COLUMNS.iter().copied().chain(["rho"]) {
            if !has(c) {
                continue;
            }
            match npy_content(&member(&format!("{c}.npy"))?)
                .map_err(|e| format!("member '{c}.npy': {e}"))?
            {
                NpyContent::Vector(v) => table.push((c.to_string(), v)),
                NpyContent::Table(_) => {
                    return Err(format!("member '{c}.npy' is not a 1D array"));
                }
            }
        }
        return Ok(table);
    }
    match members.as_slice() {
        [only] => {
            let bytes = member(only)?;
            npy_table(&bytes).map_err(|e| format!("member '{only}': {e}"))
        }
        _ => {
            let missing: Vec<&str> = COLUMNS.iter().copied().filter(|c| !has(c)).collect();
            Err(format!(
                "archive members {members:?}: missing {} (expected one 1D array per column, \
                 e.g. numpy.savez(f, x=x, y=y, z=z, vx=vx, vy=vy, vz=vz, m=m, h=h))",
                missing.join(", ")
            ))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn csv(text: &str) -> Result<ParticleData, String> {
        let (table, lines) = csv_table(text.as_bytes())?;
        select(table, Some(lines)).and_then(|d| validate(&d).map(|()| d))
    }

    #[test]
    fn csv_columns_in_any_order_with_extras_and_comments() {
        let d =
            csv("# from some code\nid,h,m,vz,vy,vx,z,y,x,rho\n\n1,0.1,2,3,4,5,0.6,0.7,0.8,1.5\n")
                .unwrap();
        assert_eq!(d.column("x"), &[0.8]);
        assert_eq!(d.column("vx"), &[5.0]);
        assert_eq!(d.column("h"), &[0.1]);
        assert_eq!(d.rho, Some(vec![1.5]));
        assert_eq!(d.locate(0), "line 4");
        // Excel's byte-order mark and CRLF line ends.
        let d = csv("\u{feff}X,Y,Z,VX,VY,VZ,M,H\r\n1,2,3,4,5,6,7,0.5\r\n").unwrap();
        assert_eq!(d.column("x"), &[1.0]);
    }

    #[test]
    fn csv_errors_name_the_line_and_column() {
        let e = csv("x,y,z,vx,vy,vz,m\n1,2,3,4,5,6,7\n").unwrap_err();
        assert!(e.contains("missing column(s) h"), "{e}");
        let e = csv("x,y,z,vx,vy,vz,m,h\n1,2,3,4,5,6,7,0.1\n1,2,3,oops,5,6,7,0.1\n").unwrap_err();
        assert!(
            e.contains("line 3, column 'vx'") && e.contains("'oops'"),
            "{e}"
        );
        let e = csv("x,y,z,vx,vy,vz,m,h\n1,2,3,4,5,6,7\n").unwrap_err();
        assert!(e.contains("line 2: 7 fields"), "{e}");
        let e = csv("x,y,z,vx,vy,vz,m,h\n# c\n1,2,3,4,5,6,7,-0.1\n").unwrap_err();
        assert!(
            e.contains("line 3, column 'h': -0.1 (h must be positive)"),
            "{e}"
        );
        assert!(csv("x,y,z,vx,vy,vz,m,h\n")
            .unwrap_err()
            .contains("no particles"));
        assert!(csv("1,2,3,4,5,6,7,8\n")
            .unwrap_err()
            .contains("expected a header naming x, y, z, vx, vy, vz, m, h, found '1,2,3"));
    }
}
