//! Hostile particle files for `reynolds spectrum` (robustness deliverable 4): each broken CSV,
//! .npy or .npz file exits 2 within 2 s, with a first stderr line `error: <path>: <problem>`
//! that says what is wrong (and where, for a value), and never a panic. Odd but valid files
//! (byte-order mark, CRLF, extra columns, float32, wrapped positions) give the reference
//! spectrum. The rules are in the module doc of pipeline/src/particle_file.rs.

mod common;

use common::{le_f64, npy, ok_stdout, path_str, reynolds_bin};
use std::io::{Read, Write};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// A zip of deflated members, as `numpy.savez_compressed` writes.
fn zip_of(members: &[(&str, Vec<u8>)]) -> Vec<u8> {
    let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let opts = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated);
    for (name, bytes) in members {
        zip.start_file(*name, opts).unwrap();
        zip.write_all(bytes).unwrap();
    }
    zip.finish().unwrap().into_inner()
}

const HEADER: &str = "x,y,z,vx,vy,vz,m,h";

/// 4^3 particles on a lattice in the unit box, every value a dyadic fraction (exact in float32
/// and under wrapping by whole box sides), columns as in [`HEADER`].
fn lattice() -> Vec<[f64; 8]> {
    let mut rows = Vec::new();
    for k in 0..4 {
        for j in 0..4 {
            for i in 0..4 {
                let p = [i, j, k].map(|a| (f64::from(a) + 0.5) / 4.0);
                let vx = if i % 2 == 0 { 0.5 } else { -0.25 };
                let (vy, vz) = (0.125 * f64::from(j), 0.0625 * f64::from(k));
                rows.push([p[0], p[1], p[2], vx, vy, vz, 1.0 / 64.0, 0.3125]);
            }
        }
    }
    rows
}

fn csv_of(header: &str, rows: &[[f64; 8]]) -> String {
    let mut s = format!("{header}\n");
    for r in rows {
        let fields: Vec<String> = r.iter().map(f64::to_string).collect();
        s.push_str(&fields.join(","));
        s.push('\n');
    }
    s
}

/// Three good particles (lines 2 to 4) with field `col` of the second, on line 3, set to `value`.
fn csv_with(col: usize, value: &str) -> String {
    let mut rows: Vec<Vec<String>> = lattice()[..3]
        .iter()
        .map(|r| r.iter().map(f64::to_string).collect())
        .collect();
    rows[1][col] = value.to_string();
    let lines: Vec<String> = rows.iter().map(|r| r.join(",")).collect();
    format!("{HEADER}\n{}\n", lines.join("\n"))
}

/// The lattice as a C-order (N, 8) float64 .npy with `f(row, column)` replacing some values.
fn npy_with(f: impl Fn(usize, usize, f64) -> f64) -> Vec<u8> {
    let rows = lattice();
    let flat = rows
        .iter()
        .enumerate()
        .flat_map(|(i, r)| r.iter().enumerate().map(move |(c, &v)| (i, c, v)));
    let data = le_f64(flat.map(|(i, c, v)| f(i, c, v)));
    npy("'<f8'", &format!("({}, 8)", rows.len()), &data)
}

/// One 1D float64 .npy per column, `n` values each, as `numpy.savez` stores them.
fn column_members(names: &[&str], n: usize) -> Vec<(String, Vec<u8>)> {
    let rows = lattice();
    names
        .iter()
        .map(|name| {
            let c = HEADER.split(',').position(|h| h == *name).unwrap();
            let data = le_f64(rows[..n].iter().map(|r| r[c]));
            (
                format!("{name}.npy"),
                npy("'<f8'", &format!("({n},)"), &data),
            )
        })
        .collect()
}

fn zip_owned(members: &[(String, Vec<u8>)]) -> Vec<u8> {
    let borrowed: Vec<(&str, Vec<u8>)> = members
        .iter()
        .map(|(n, b)| (n.as_str(), b.clone()))
        .collect();
    zip_of(&borrowed)
}

enum Content {
    Bytes(Vec<u8>),
    Missing,
    Directory,
}

/// A file named `name` and the phrases its first stderr line must contain.
struct Case {
    name: String,
    content: Content,
    wants: Vec<String>,
}

fn case(name: &str, bytes: impl Into<Vec<u8>>, wants: &[&str]) -> Case {
    Case {
        name: name.to_string(),
        content: Content::Bytes(bytes.into()),
        wants: wants.iter().map(|w| (*w).to_string()).collect(),
    }
}

fn csv_structure_cases() -> Vec<Case> {
    let ok = csv_of(HEADER, &lattice()[..2]);
    let body = ok.split_once('\n').unwrap().1;
    let marked = csv_with(3, "BAD");
    let at = marked.find("BAD").unwrap();
    let mut not_utf8 = marked.into_bytes();
    not_utf8[at] = 0xff;
    vec![
        case("empty.csv", "", &["empty: expected a CSV header line"]),
        case("only_comments.csv", "# nothing\n\n", &["empty"]),
        case("header_only.csv", format!("{HEADER}\n"), &["no particles"]),
        case(
            "missing_h.csv",
            "x,y,z,vx,vy,vz,m\n0.1,0.2,0.3,0,0,0,1\n",
            &["missing column(s) h"],
        ),
        case(
            "missing_three.csv",
            "x,y,z,vx,vy\n0.1,0.2,0.3,0,0\n",
            &["missing column(s) vz, m, h"],
        ),
        case(
            "short_row.csv",
            csv_with(7, "DROP").replace(",DROP", ""),
            &["line 3: 7 fields, but the header names 8"],
        ),
        case(
            "long_row.csv",
            csv_with(7, "0.3125,7"),
            &["line 3: 9 fields, but the header names 8"],
        ),
        case(
            "duplicate_header.csv",
            format!("{HEADER},x\n{}", body.replace('\n', ",0\n")),
            &["line 1: column 'x' appears twice in the header"],
        ),
        case(
            "duplicate_header_case.csv",
            format!("{HEADER},H\n{}", body.replace('\n', ",0\n")),
            &["line 1: column 'h' appears twice in the header"],
        ),
        case("not_utf8.csv", not_utf8, &["line 3: not UTF-8 text"]),
        case(
            "numbers_only.csv",
            body.to_string(),
            &["line 1: expected a header naming x, y, z, vx, vy, vz, m, h, found '0.125,"],
        ),
        case(
            "semicolons.csv",
            ok.replace(',', ";"),
            &["line 1: expected a header naming", "found 'x;y;z;vx"],
        ),
        case(
            "comments_count_as_lines.csv",
            format!(
                "# from a code\n{HEADER}\n\n{}",
                csv_with(2, "oops").split_once('\n').unwrap().1
            ),
            &["line 5, column 'z': cannot read 'oops' as a number"],
        ),
    ]
}

/// CSV files of three particles whose second (line 3) has one bad field: the file name, the
/// column index, the field and what the error must say.
const VALUE_RULES: [(&str, usize, &str, &str); 13] = [
    (
        "x_huge.csv",
        0,
        "1e300",
        "line 3, column 'x': 1e300 is more than a box side outside",
    ),
    (
        "h_zero.csv",
        7,
        "0",
        "line 3, column 'h': 0 (h must be positive)",
    ),
    (
        "h_minus_zero.csv",
        7,
        "-0",
        "line 3, column 'h': -0 (h must be positive)",
    ),
    (
        "h_negative.csv",
        7,
        "-0.3",
        "line 3, column 'h': -0.3 (h must be positive)",
    ),
    (
        "m_zero.csv",
        6,
        "0",
        "line 3, column 'm': 0 (m must be positive)",
    ),
    (
        "m_negative.csv",
        6,
        "-1",
        "line 3, column 'm': -1 (m must be positive)",
    ),
    (
        "vy_text.csv",
        4,
        "fast",
        "line 3, column 'vy': cannot read 'fast' as a number",
    ),
    (
        "m_blank.csv",
        6,
        "",
        "line 3, column 'm': cannot read '' as a number",
    ),
    (
        "x_far_out.csv",
        0,
        "3.5",
        "line 3, column 'x': 3.5 is more than a box side outside",
    ),
    (
        "z_far_below.csv",
        2,
        "-1.5",
        "line 3, column 'z': -1.5 is more than a box side",
    ),
    (
        "h_above_box.csv",
        7,
        "100",
        "line 3, column 'h': 100 is larger than the box side 1",
    ),
    (
        "h_tiny.csv",
        7,
        "1e-120",
        "line 3: its SPH density from m and h is inf",
    ),
    (
        "v_huge.csv",
        3,
        "1e300",
        "the spectrum overflows float64; the fastest particle, at line 3, has |v| = 1e300 (",
    ),
];

fn csv_value_cases() -> Vec<Case> {
    let mut cases = Vec::new();
    let names: Vec<&str> = HEADER.split(',').collect();
    for (col, bad) in [(0, "nan"), (1, "inf"), (2, "-inf"), (3, "NaN"), (4, "inf")]
        .into_iter()
        .chain([(5, "-inf"), (6, "nan"), (7, "inf")])
    {
        let shown = bad.replace("nan", "NaN");
        let want = format!(
            "line 3, column '{}': {shown} (not a finite number)",
            names[col]
        );
        cases.push(case(
            &format!("{}_{bad}.csv", names[col]),
            csv_with(col, bad),
            &[&want],
        ));
    }
    for (name, col, value, want) in VALUE_RULES {
        cases.push(case(name, csv_with(col, value), &[want]));
    }
    let with_rho = |v: &str| {
        let good = csv_with(7, "0.3125").replace('\n', ",1\n");
        let mut lines: Vec<String> = good.lines().map(str::to_string).collect();
        lines[0] = format!("{HEADER},rho");
        lines[2] = lines[2].replace(",0.3125,1", &format!(",0.3125,{v}"));
        lines.join("\n") + "\n"
    };
    cases.push(case(
        "rho_zero.csv",
        with_rho("0"),
        &["line 3, column 'rho': 0 (rho must be positive)"],
    ));
    cases.push(case(
        "rho_nan.csv",
        with_rho("nan"),
        &["line 3, column 'rho': NaN (not a finite number)"],
    ));
    cases
}

/// Plain .npy arrays of the wrong size, dtype or shape.
fn npy_layout_cases() -> Vec<Case> {
    let good = npy_with(|_, _, v| v);
    vec![
        case(
            "cut_data.npy",
            &good[..good.len() - 8],
            &[
                "truncated: the header promises 4096 data bytes",
                "the file has 4088",
            ],
        ),
        case(
            "cut_header.npy",
            &good[..40],
            &["truncated: the file ends inside its .npy header"],
        ),
        case(
            "magic_only.npy",
            &b"\x93NUMPY"[..],
            &["not a readable .npy array"],
        ),
        case(
            "int32.npy",
            npy("'<i4'", "(4, 8)", &[0; 128]),
            &["the array has dtype <i4; expected float32 or float64"],
        ),
        case(
            "float16.npy",
            npy("'<f2'", "(4, 8)", &[0; 64]),
            &["dtype <f2; expected float32 or float64"],
        ),
        case(
            "complex.npy",
            npy("'<c16'", "(4, 8)", &[0; 512]),
            &["dtype <c16; expected float32 or float64"],
        ),
        case(
            "one_d.npy",
            npy("'<f8'", "(8,)", &[0; 64]),
            &[
                "a 1D array; expected a structured array",
                "2D array of shape (N, 8)",
            ],
        ),
        case(
            "seven_columns.npy",
            npy("'<f8'", "(4, 7)", &[0; 224]),
            &["array of shape [4, 7]; expected (N, 8)"],
        ),
        case(
            "three_d.npy",
            npy("'<f8'", "(4, 8, 1)", &[0; 256]),
            &["array of shape [4, 8, 1]"],
        ),
    ]
}

/// Structured .npy arrays, zero rows, shapes whose byte count overflows, and bad values.
fn npy_content_cases() -> Vec<Case> {
    let field = |name: &str, t: &str| format!("('{name}', '{t}')");
    let all_f8: Vec<String> = HEADER.split(',').map(|c| field(c, "<f8")).collect();
    let no_h = format!("[{}]", all_f8[..7].join(", "));
    let int_x = format!("[{}, {}]", field("x", "<i8"), all_f8[1..].join(", "));
    let structured = format!("[{}]", all_f8.join(", "));
    let set = |row, col, to| npy_with(|i, c, v| if (i, c) == (row, col) { to } else { v });
    vec![
        case(
            "structured_no_h.npy",
            npy(&no_h, "(1,)", &[0; 56]),
            &["missing column(s) h"],
        ),
        case(
            "structured_int_x.npy",
            npy(&int_x, "(1,)", &[0; 64]),
            &["field 'x' has dtype <i8; expected float32 or float64"],
        ),
        case(
            "structured_2d.npy",
            npy(&structured, "(1, 1)", &[0; 64]),
            &["structured array of shape [1, 1]; expected 1D"],
        ),
        case(
            "zero_rows.npy",
            npy("'<f8'", "(0, 8)", &[]),
            &["no particles"],
        ),
        case(
            "zero_rows_structured.npy",
            npy(&structured, "(0,)", &[]),
            &["no particles"],
        ),
        // Shapes whose byte count wraps in 64 bits once crashed the reader with a panic.
        case(
            "huge_shape.npy",
            npy("'<f8'", "(2305843009213693952, 8)", &[0; 64]),
            &[
                "truncated: the header's shape [2305843009213693952, 8]",
                "more data than any file holds",
            ],
        ),
        case(
            "huge_structured.npy",
            npy(&structured, "(288230376151711744,)", &[0; 64]),
            &["truncated"],
        ),
        case(
            "nan_h.npy",
            set(2, 7, f64::NAN),
            &["row 2 (0-based), column 'h': NaN (not a finite"],
        ),
        case(
            "zero_h.npy",
            set(1, 7, 0.0),
            &["row 1 (0-based), column 'h': 0 (h must be positive)"],
        ),
        case(
            "x_far_out.npy",
            set(3, 0, 40.0),
            &["row 3 (0-based), column 'x': 40 is more than a box side"],
        ),
    ]
}

fn npz_cases() -> Vec<Case> {
    let names: Vec<&str> = HEADER.split(',').collect();
    let all = column_members(&names, 4);
    let swap = |name: &str, bytes: Vec<u8>| {
        let mut m = all.clone();
        let slot = m.iter_mut().find(|(n, _)| n == name).unwrap();
        slot.1 = bytes;
        zip_owned(&m)
    };
    let good_h = &all[7].1;
    let mut zero_h = good_h.clone();
    let at = zero_h.len() - 3 * 8;
    zero_h[at..at + 8].copy_from_slice(&0f64.to_le_bytes());
    let good_zip = zip_owned(&all);
    let single = npy_with(|_, _, v| v);
    vec![
        case(
            "not_a_zip.npz",
            [&b"PK\x03\x04"[..], &[7u8; 60]].concat(),
            &["not a readable .npz (zip) archive"],
        ),
        case(
            "cut.npz",
            &good_zip[..good_zip.len() / 2],
            &["not a readable .npz (zip) archive"],
        ),
        case(
            "text.npz",
            "hello\n",
            &[
                "line 1: expected a header naming x, y, z, vx, vy, vz, m, h",
                "found 'hello'",
            ],
        ),
        case(
            "binary.npz",
            [0x1f, 0x8b, 0xff, 0x00],
            &["line 1: not UTF-8 text"],
        ),
        case(
            "empty_zip.npz",
            zip_of(&[]),
            &["archive members []: missing x, y, z, vx, vy, vz, m, h"],
        ),
        case(
            "only_positions.npz",
            zip_owned(&column_members(&names[..3], 4)),
            &["missing vx, vy, vz, m, h"],
        ),
        case(
            "cut_member.npz",
            swap("h.npy", good_h[..good_h.len() - 5].to_vec()),
            &["member 'h.npy': truncated"],
        ),
        case(
            "two_d_member.npz",
            swap("x.npy", npy("'<f8'", "(4, 2)", &[0; 64])),
            &["member 'x.npy'", "array of shape [4, 2]"],
        ),
        case(
            "int_member.npz",
            swap("m.npy", npy("'<i8'", "(4,)", &[1; 32])),
            &["member 'm.npy': the array has dtype <i8"],
        ),
        case(
            "short_member.npz",
            swap("y.npy", column_members(&["y"], 3).remove(0).1),
            &["column 'y' has 3 values but 'x' has 4"],
        ),
        case(
            "zero_h_member.npz",
            swap("h.npy", zero_h),
            &["row 1 (0-based), column 'h': 0 (h must be positive)"],
        ),
        case(
            "cut_single.npz",
            zip_of(&[("arr_0.npy", single[..single.len() - 1].to_vec())]),
            &["member 'arr_0.npy': truncated"],
        ),
        case(
            "single_not_npy.npz",
            zip_of(&[("notes.txt", b"hi".to_vec())]),
            &["member 'notes.txt': not a readable .npy array"],
        ),
    ]
}

/// Run `spectrum` on `path` the way the issue asks: backtraces on, so a panic could not hide,
/// and killed after 20 s, so a hang (h = 100 box sides once ran for minutes) fails the case
/// rather than the whole test run.
fn spectrum(path: &Path) -> (Option<i32>, String, Duration) {
    let start = Instant::now();
    let mut child = Command::new(reynolds_bin())
        .args(["spectrum", path_str(path), "--box", "1", "--grid", "8"])
        .env("RUST_BACKTRACE", "1")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("reynolds runs");
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break Some(status);
        }
        if start.elapsed() > Duration::from_secs(20) {
            child.kill().unwrap();
            child.wait().unwrap();
            break None;
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    (status.and_then(|s| s.code()), err, start.elapsed())
}

#[test]
fn hostile_particle_files_exit_2_naming_file_and_problem() {
    let dir = tempfile::tempdir().unwrap();
    let mut cases = csv_structure_cases();
    cases.extend(csv_value_cases());
    cases.extend(npy_layout_cases());
    cases.extend(npy_content_cases());
    cases.extend(npz_cases());
    cases.push(Case {
        name: "absent.csv".into(),
        content: Content::Missing,
        wants: vec!["cannot read it: No such file".into()],
    });
    cases.push(Case {
        name: "a_directory".into(),
        content: Content::Directory,
        wants: vec!["cannot read it".into()],
    });
    let mut failures = Vec::new();
    for c in &cases {
        let path = dir.path().join(&c.name);
        match &c.content {
            Content::Bytes(b) => std::fs::write(&path, b).unwrap(),
            Content::Directory => std::fs::create_dir(&path).unwrap(),
            Content::Missing => {}
        }
        let (code, err, took) = spectrum(&path);
        let first = err.lines().next().unwrap_or("");
        let prefix = format!("error: {}: ", path.display());
        let mut wrong = Vec::new();
        if code != Some(2) {
            wrong.push(format!("exit {code:?}, not 2"));
        }
        if !first.starts_with(&prefix) {
            wrong.push("first line does not start with `error: <path>: `".into());
        }
        for w in &c.wants {
            if !first.contains(w.as_str()) {
                wrong.push(format!("first line lacks {w:?}"));
            }
        }
        if err.contains("panicked") || err.contains("stack backtrace") {
            wrong.push("panicked".into());
        }
        if took > Duration::from_secs(2) {
            wrong.push(format!("took {took:?}"));
        }
        if !wrong.is_empty() {
            failures.push(format!(
                "{}: {}\n    stderr: {err}",
                c.name,
                wrong.join("; ")
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} cases wrong:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}

// What the rules accept gives the same bytes out as the plain CSV of the same particles: a
// byte-order mark, CRLF line ends, comments, upper-case names in another order, unknown columns
// (not read: text is fine there), positions wrapped by whole box sides, float32 .npy (the values
// are exact in float32), a big-endian float32 structured array and trailing bytes after the data.
#[test]
fn odd_but_valid_particle_files_give_the_reference_spectrum() {
    let dir = tempfile::tempdir().unwrap();
    let rows = lattice();
    let write = |name: &str, bytes: &[u8]| {
        let p = dir.path().join(name);
        std::fs::write(&p, bytes).unwrap();
        p
    };
    let run = |p: &Path| ok_stdout(&["spectrum", path_str(p), "--box", "1", "--grid", "8"]);
    let reference = run(&write("plain.csv", csv_of(HEADER, &rows).as_bytes()));
    assert!(reference.lines().count() > 2, "{reference}");

    let mut excel = String::from("\u{feff}# exported\r\nID,H,M,VZ,VY,VX,Z,Y,X,Note\r\n");
    for (i, r) in rows.iter().enumerate() {
        let f: Vec<String> = [7, 6, 5, 4, 3, 2, 1, 0]
            .iter()
            .map(|&c| r[c].to_string())
            .collect();
        excel.push_str(&format!("p{i},{},no. {i}\r\n", f.join(",")));
    }
    let mut moved = rows.clone();
    for (i, r) in moved.iter_mut().enumerate() {
        let shift = [1.0, -1.0, 0.0][i % 3];
        r[i % 3] += shift;
    }
    let f32_flat: Vec<u8> = rows
        .iter()
        .flatten()
        .flat_map(|&v| (v as f32).to_le_bytes())
        .collect();
    let names: Vec<String> = HEADER
        .split(',')
        .map(|c| format!("('{c}', '>f4')"))
        .collect();
    let be_flat: Vec<u8> = rows
        .iter()
        .flatten()
        .flat_map(|&v| (v as f32).to_be_bytes())
        .collect();
    let mut trailing = npy_with(|_, _, v| v);
    trailing.extend([0u8; 13]);
    let files = [
        write("excel.csv", excel.as_bytes()),
        write("wrapped.csv", csv_of(HEADER, &moved).as_bytes()),
        write("f32.npy", &npy("'<f4'", "(64, 8)", &f32_flat)),
        write(
            "f32_be_structured.npy",
            &npy(&format!("[{}]", names.join(", ")), "(64,)", &be_flat),
        ),
        write("trailing.npy", &trailing),
    ];
    for f in &files {
        assert_eq!(run(f), reference, "{}", f.display());
    }
    // h of exactly the box side is the largest accepted.
    let mut wide = rows.clone();
    wide[5][7] = 1.0;
    run(&write("h_is_box.csv", csv_of(HEADER, &wide).as_bytes()));
}
