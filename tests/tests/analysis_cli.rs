//! End-to-end tests of `reynolds estimate-re` and `reynolds spectrum` (issue 3).

mod common;

use common::{fails_with, le_f64, npy, ok_stdout};
use std::f64::consts::PI;
use std::io::Write;
use std::path::Path;

fn re_of(args: &[&str]) -> f64 {
    let out = ok_stdout(args);
    let value = out
        .strip_prefix("Re = ")
        .and_then(|s| s.strip_suffix('\n'))
        .unwrap_or_else(|| panic!("expected one line `Re = <number>`, got {out:?}"));
    value.parse().expect("a number")
}

// Price 2012 Eq. 4: Re = 154, 307, 614 for nx = 64, 128, 256 at M = 0.3, alpha = 1, 64
// neighbours. Eq. 3 (what the command computes) gives 2.418 nx, the paper rounded it to 2.4 nx:
// 1 % covers that rounding (0.8 %) and nothing else.
#[test]
fn estimate_re_reproduces_the_paper() {
    for (nx, paper) in [("64", 154.0), ("128", 307.0), ("256", 614.0)] {
        let re = re_of(&[
            "estimate-re",
            "--nx",
            nx,
            "--mach",
            "0.3",
            "--alpha",
            "1",
            "--neighbours",
            "64",
        ]);
        assert!((re / paper - 1.0).abs() < 0.01, "nx = {nx}: Re = {re}");
    }
}

#[test]
fn estimate_re_with_eta_and_default() {
    let args = ["estimate-re", "--nx", "64", "--mach", "0.3", "--alpha"];
    // 10 / alpha x M x nx / eta = 10 x 0.3 x 64 / 1.2 = 160; ten times that at alpha = 0.1.
    assert_eq!(re_of(&[&args[..], &["1", "--eta", "1.2"]].concat()), 160.0);
    assert_eq!(
        re_of(&[&args[..], &["0.1", "--eta", "1.2"]].concat()),
        1600.0
    );
    // Without --eta or --neighbours: the cubic's default eta, 1.2.
    assert_eq!(re_of(&[&args[..], &["1"]].concat()), 160.0);
}

#[test]
fn estimate_re_rejects_bad_input_with_exit_2() {
    let base = ["estimate-re", "--nx", "64", "--mach", "0.3"];
    fails_with(
        &[
            &base[..],
            &["--alpha", "1", "--eta", "1.2", "--neighbours", "64"],
        ]
        .concat(),
        2,
        &["--neighbours"],
    );
    fails_with(&[&base[..], &["--alpha", "0"]].concat(), 2, &["--alpha 0"]);
    fails_with(&base, 2, &["--alpha"]);
}

/// A cubic lattice of `n`^3 particles in a box of side `side` with velocity `v(x, y, z)`.
struct Lattice {
    rows: Vec<[f64; 8]>,
}

fn lattice(n: usize, side: f64, rho: f64, v: impl Fn(f64, f64, f64) -> [f64; 3]) -> Lattice {
    let dx = side / n as f64;
    let m = rho * dx.powi(3);
    let mut rows = Vec::new();
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let p = [i, j, k].map(|a| (a as f64 + 0.5) * dx);
                let u = v(p[0], p[1], p[2]);
                rows.push([p[0], p[1], p[2], u[0], u[1], u[2], m, 1.2 * dx]);
            }
        }
    }
    Lattice { rows }
}

impl Lattice {
    fn csv(&self, path: &Path) {
        let mut s = String::from("x,y,z,vx,vy,vz,m,h\n");
        for r in &self.rows {
            let line: Vec<String> = r.iter().map(|v| format!("{v}")).collect();
            s.push_str(&line.join(","));
            s.push('\n');
        }
        std::fs::write(path, s).unwrap();
    }

    fn column(&self, c: usize) -> Vec<f64> {
        self.rows.iter().map(|r| r[c]).collect()
    }
}

fn parse_spectrum(csv: &str) -> Vec<(f64, f64, u64)> {
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("k,E,modes"));
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            assert_eq!(f.len(), 3, "{l}");
            (
                f[0].parse().unwrap(),
                f[1].parse().unwrap(),
                f[2].parse().unwrap(),
            )
        })
        .collect()
}

// A 32^3 lattice in a box of side 2 carrying vx = A sin(2 pi x / L): the spectrum peaks at
// k = 2 pi / L = pi and holds A^2/4 less the kernel's smoothing, 0.3 (kh)^2 = 1.7 % at
// kh = 0.236 (see the engine's lattice test), up to the lattice's point-sampling terms (~1e-3
// each in the interpolation and in the densities computed from h, as the file has no rho).
#[test]
fn spectrum_of_a_lattice_sine_wave() {
    let dir = tempfile::tempdir().unwrap();
    let (side, amp) = (2.0, 0.3);
    let lat = lattice(32, side, 1.0, |x, _, _| {
        [amp * (2.0 * PI * x / side).sin(), 0.0, 0.0]
    });
    let file = dir.path().join("lattice.csv");
    lat.csv(&file);
    let out = dir.path().join("spectrum.csv");
    let f = file.to_str().unwrap();
    let o = out.to_str().unwrap();
    assert_eq!(ok_stdout(&["spectrum", f, "--box", "2", "--out", o]), "");
    let text = std::fs::read_to_string(&out).unwrap();
    let s = parse_spectrum(&text);
    let dk = 2.0 * PI / side;
    assert!((s[0].0 - dk).abs() < 1e-12);
    assert_eq!(s.len(), (3f64.sqrt() * 16.0).round() as usize);
    let peak = s.iter().max_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
    assert!((peak.0 - PI).abs() < 1e-12, "peak at {}", peak.0);
    assert_eq!(
        peak.2, 18,
        "shell 1 holds the 6 + 12 vectors with |n| in [0.5, 1.5)"
    );
    let total: f64 = s.iter().map(|r| r.1).sum::<f64>() * dk;
    let kh = dk * 1.2 * side / 32.0;
    let predicted = 1.0 - 0.3 * kh * kh;
    let ratio = total / (amp * amp / 4.0);
    assert!((ratio - predicted).abs() < 4e-3, "{ratio} vs {predicted}");
    // Standard output carries the same CSV.
    assert_eq!(ok_stdout(&["spectrum", f, "--box", "2"]), text);
}

// The same particles as CSV, as a 2D .npy, as a structured .npy (mixed byte orders and widths,
// an extra field) and as an .npz give the same bytes out.
#[test]
fn spectrum_reads_csv_npy_and_npz_alike() {
    let dir = tempfile::tempdir().unwrap();
    let side = 1.0;
    let lat = lattice(8, side, 1.0, |x, y, z| {
        [
            (2.0 * PI * y).sin() + 0.1 * (6.0 * PI * z).cos(),
            (4.0 * PI * x).cos(),
            0.5 * (2.0 * PI * (x + y)).sin(),
        ]
    });
    let n = lat.rows.len();
    let csv = dir.path().join("p.csv");
    lat.csv(&csv);
    let reference = ok_stdout(&["spectrum", csv.to_str().unwrap(), "--box", "1"]);

    let plain = dir.path().join("plain.bin");
    let flat = lat.rows.iter().flat_map(|r| r.iter().copied());
    std::fs::write(&plain, npy("'<f8'", &format!("({n}, 8)"), &le_f64(flat))).unwrap();

    // Structured: an int64 id first, m as big-endian float32 (1/512 is exact), the rest <f8.
    let names = ["x", "y", "z", "vx", "vy", "vz", "m", "h"];
    let fields: Vec<String> = names
        .iter()
        .map(|c| format!("('{c}', '{}')", if *c == "m" { ">f4" } else { "<f8" }))
        .collect();
    let descr = format!("[('id', '<i8'), {}]", fields.join(", "));
    let mut data = Vec::new();
    for (i, r) in lat.rows.iter().enumerate() {
        data.extend((i as i64).to_le_bytes());
        for (c, v) in r.iter().enumerate() {
            if c == 6 {
                data.extend((*v as f32).to_be_bytes());
            } else {
                data.extend(v.to_le_bytes());
            }
        }
    }
    let structured = dir.path().join("structured.npy");
    std::fs::write(&structured, npy(&descr, &format!("({n},)"), &data)).unwrap();

    let npz = dir.path().join("p.npz");
    let mut zip = zip::ZipWriter::new(std::fs::File::create(&npz).unwrap());
    let opts = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated);
    for (c, name) in names.iter().enumerate() {
        zip.start_file(format!("{name}.npy"), opts).unwrap();
        zip.write_all(&npy("'<f8'", &format!("({n},)"), &le_f64(lat.column(c))))
            .unwrap();
    }
    zip.finish().unwrap();

    for file in [&plain, &structured, &npz] {
        let out = ok_stdout(&["spectrum", file.to_str().unwrap(), "--box", "1"]);
        assert_eq!(out, reference, "{}", file.display());
    }
}

// With a uniform density rho, w = rho^(1/3) v has rho^(2/3) times the power of v; here rho = 8
// (so 4x) up to the lattice's interpolated density, which is uniform to ~1e-3.
#[test]
fn rho13_spectrum_weights_by_density() {
    let dir = tempfile::tempdir().unwrap();
    let lat = lattice(16, 1.0, 8.0, |x, y, _| {
        [(2.0 * PI * y).sin(), (2.0 * PI * x).cos(), 0.0]
    });
    let file = dir.path().join("p.csv");
    lat.csv(&file);
    let f = file.to_str().unwrap();
    let total = |field: &str| -> f64 {
        let out = ok_stdout(&[
            "spectrum", f, "--box", "1", "--field", field, "--grid", "16",
        ]);
        parse_spectrum(&out).iter().map(|r| r.1).sum()
    };
    let ratio = total("rho13") / total("velocity");
    assert!((ratio / 4.0 - 1.0).abs() < 5e-3, "{ratio}");
}

#[test]
fn bad_particle_files_fail_with_exit_2_naming_file_and_problem() {
    let dir = tempfile::tempdir().unwrap();
    let path = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    let write = |name: &str, bytes: &[u8]| std::fs::write(dir.path().join(name), bytes).unwrap();

    write("no_h.csv", b"x,y,z,vx,vy,vz,m\n0.1,0.2,0.3,0,0,0,1\n");
    fails_with(
        &["spectrum", &path("no_h.csv"), "--box", "1"],
        2,
        &["no_h.csv", "missing column(s) h"],
    );
    write(
        "text.csv",
        b"x,y,z,vx,vy,vz,m,h\n0.1,0.2,0.3,0,0,0,1,0.1\n0.1,0.2,zz,0,0,0,1,0.1\n",
    );
    fails_with(
        &["spectrum", &path("text.csv"), "--box", "1"],
        2,
        &["text.csv", "line 3, column 'z'", "'zz'"],
    );
    fails_with(
        &["spectrum", &path("absent.csv"), "--box", "1"],
        2,
        &["absent.csv", "cannot read it"],
    );
    let mut cut = npy("'<f8'", "(10, 8)", &le_f64((0..80).map(f64::from)));
    cut.truncate(cut.len() - 8);
    write("cut.npy", &cut);
    fails_with(
        &["spectrum", &path("cut.npy"), "--box", "1"],
        2,
        &["cut.npy", "truncated"],
    );
    write(
        "wide.npy",
        &npy("'<f8'", "(10, 7)", &le_f64((0..70).map(f64::from))),
    );
    fails_with(
        &["spectrum", &path("wide.npy"), "--box", "1"],
        2,
        &["wide.npy", "(N, 8)"],
    );
    write("ints.npy", &npy("'<i8'", "(1, 8)", &[0u8; 64]));
    fails_with(
        &["spectrum", &path("ints.npy"), "--box", "1"],
        2,
        &["ints.npy", "float"],
    );
    write(
        "zero_m.csv",
        b"x,y,z,vx,vy,vz,m,h\n0.1,0.2,0.3,0,0,0,0,0.1\n",
    );
    fails_with(
        &["spectrum", &path("zero_m.csv"), "--box", "1"],
        2,
        &["zero_m.csv", "line 2, column 'm': 0 (m must be positive)"],
    );
    fails_with(
        &["spectrum", &path("no_h.csv"), "--box", "0"],
        2,
        &["--box"],
    );
}
