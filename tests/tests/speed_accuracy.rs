//! The cheap outcome of `studies/speed-accuracy.yaml` (issue 15, item 2), run end to end at
//! nx 8 and 16 with one Courant factor through `--set` on the study file itself: every point
//! gets the error its problem defines, the errors behave as the numerics say they must, and
//! report.md names the reference, the cheapest setting per level and a Pareto front that is one.

mod common;

use std::collections::HashMap;
use std::path::Path;

use common::{csv_table, ok_stdout, run_in};

type Row = HashMap<String, String>;

fn num(r: &Row, c: &str) -> Option<f64> {
    r.get(c).and_then(|v| v.parse().ok())
}

#[test]
fn the_speed_accuracy_study_measures_errors_and_a_pareto_front() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (cache, results) = (dir.path().join("cache"), dir.path().join("results"));
    let study = Path::new(env!("CARGO_MANIFEST_DIR")).join("../studies/speed-accuracy.yaml");
    let mut args = run_in(&cache, &results, &study);
    args.extend([
        "--set",
        "grid.resolution=[8, 16]",
        "--set",
        "grid.timestep.courant=[0.3]",
        // The quintic at eta 1.2 reaches past half the box at nx 8 (3h = 0.57 in the tube's
        // light half): the engine refuses it (studies/README.md, the extremes).
        "--set",
        "exclude=[{ resolution: 8, kernel: quintic, eta: 1.2 }]",
        "--set",
        "name=speed-accuracy-small",
    ]);
    ok_stdout(&args);
    let out = results.join("speed-accuracy-small");
    let csv = std::fs::read_to_string(out.join("summary.csv")).expect("summary.csv");
    let rows = csv_table(&csv);
    // 5 cases x 2 resolutions x 6 kernel settings, less the quintic at eta 1.2 at nx 8.
    assert_eq!(rows.len(), 55, "{csv}");
    let case = |r: &Row| r["point"].split('_').next().unwrap_or("").to_owned();
    let find = |c: &str, kernel: &str, eta: &str, nx: &str| -> &Row {
        rows.iter()
            .find(|r| case(r) == c && r["kernel"] == kernel && r["eta"] == eta && r["nx"] == nx)
            .unwrap_or_else(|| panic!("no {c} {kernel} {eta} {nx}: {csv}"))
    };
    for r in &rows {
        let want = match case(r).as_str() {
            "sound-wave" => "sound-speed",
            "shear-wave" => "shear-viscosity",
            "driven" => "driving-range-spectrum",
            // The tube's plateau is 0.37 wide at t = 0.2: no particle is 2h clear of both its
            // ends at nx 8 (h >= 0.12), nor with Wendland C4 at eta 1.5 at nx 16 (h = 0.093).
            "sod" if r["nx"] == "16" && !(r["kernel"] == "wendland-c4" && r["eta"] == "1.5") => {
                "sod-plateau"
            }
            // The baseline sets no viscosity: nothing to compare with.
            _ => "",
        };
        assert_eq!(r["accuracy"], want, "{}: {csv}", r["point"]);
    }
    for (kernel, eta) in [
        ("cubic", "1"),
        ("cubic", "1.2"),
        ("quintic", "1"),
        ("quintic", "1.2"),
        ("wendland-c4", "1.3"),
        ("wendland-c4", "1.5"),
    ] {
        let e16 = find("sound-wave", kernel, eta, "16");
        let c16 = num(e16, "sound_speed").unwrap();
        // At nx 8 (not run for the quintic at eta 1.2) the error is larger.
        let c8 = if (kernel, eta) == ("quintic", "1.2") {
            f64::INFINITY
        } else {
            num(find("sound-wave", kernel, eta, "8"), "sound_speed").unwrap()
        };
        // The error column is |c / cs - 1| of the speed column (cs = 1).
        assert!((num(e16, "error").unwrap() - (c16 - 1.0).abs()).abs() < 1e-12);
        // SPH's dispersion error is O((kh)^2): from 8 to 16 particles per wavelength it must
        // shrink (by 4 in the limit; measured by 2-3, the lattice's own error taking over), and
        // at 16 it is a few per cent (measured 2.2-4.1%), not tens.
        assert!(
            (c16 - 1.0).abs() < 0.7 * (c8 - 1.0).abs(),
            "{kernel} {eta}: c {c8} -> {c16}"
        );
        assert!((c16 - 1.0).abs() < 0.06, "{kernel} {eta}: c {c16}");
        // The tube's plateau against the exact 0.7065: measured 0.24% (quintic), 1.9% and 5.4%
        // (cubic at eta 1.0 and 1.2) at nx 16; 10% still catches a wrong wave (no shock puts the plateau at the
        // rarefaction's 0.5-0.6, 15-30% off).
        if (kernel, eta) != ("wendland-c4", "1.5") {
            let sod = find("sod", kernel, eta, "16");
            assert!(
                num(sod, "error").unwrap() < 0.1,
                "{kernel} {eta} sod: {csv}"
            );
        }
    }
    // The explicit viscosity by the damped-oscillator fit, its inviscid twin's rate
    // subtracted: the quintic measured 3.7% off 2e-3 at nx 16; 5% (the bound for the
    // explicit nu) catches a wrong operator (a factor 2 in the viscous stress) or a fit that
    // ignores the lattice's rigidity (a log-linear fit reads the twin alone as 1.2e-3, 60%).
    let shear = find("shear-wave", "quintic", "1", "16");
    assert!(num(shear, "error").unwrap() < 0.05, "quintic shear: {csv}");
    assert!(
        num(shear, "nu_baseline").is_some(),
        "no baseline twin: {csv}"
    );
    // The driven reference is the best-resolved point (nx 16, the quintic by the tie rule) and
    // has error 0; every other driven point differs from it.
    let reference = find("driven", "quintic", "1", "16");
    assert_eq!(num(reference, "error"), Some(0.0), "{csv}");
    for r in rows
        .iter()
        .filter(|r| case(r) == "driven" && r["point"] != reference["point"])
    {
        assert!(num(r, "error").unwrap() > 0.0, "{}: {csv}", r["point"]);
    }
    let md = std::fs::read_to_string(out.join("report.md")).expect("report.md");
    assert!(md.contains("## Speed and accuracy"), "{md}");
    assert!(
        md.contains(&format!("Reference: {}", reference["point"])),
        "{md}"
    );
    // One front per measure.
    assert_eq!(fronts(&md), 4, "{md}");
    assert!(out.join("speed-accuracy.png").is_file());
}

/// The number of Pareto-front tables in `md`, each checked to be a front: cost rising, error
/// falling, down the table.
fn fronts(md: &str) -> usize {
    let mut fronts = 0;
    for table in md.split("Pareto front (cheapest").skip(1) {
        let cells: Vec<(f64, f64)> = table
            .lines()
            .skip(4)
            .take_while(|l| l.starts_with('|'))
            .map(|l| {
                let c: Vec<&str> = l.split('|').map(str::trim).collect();
                (
                    c[3].trim_end_matches('%').parse().unwrap(),
                    c[4].parse().unwrap(),
                )
            })
            .collect();
        assert!(!cells.is_empty(), "{table}");
        for w in cells.windows(2) {
            assert!(w[1].0 < w[0].0 && w[1].1 >= w[0].1, "not a front: {table}");
        }
        fronts += 1;
    }
    fronts
}
