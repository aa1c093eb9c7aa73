//! The cheap outcome of `studies/viscosity-calibration.yaml` (issue 15, item 1), run end to end:
//! the quintic kernel at nx 16 on the simple cubic lattice (stable for it), alpha 0 (the
//! baseline), alpha 1 and the explicit nu = 2e-3, through `--set` on the study file itself. The
//! measured nu / (alpha cs h) must sit near the approaching-pairs prediction
//! 0.05 x 2771/1890 = 0.0733 (docs/physics.md 3.3) and the explicit viscosity within 5% of the
//! value set, in summary.csv and in report.md.

mod common;

use std::path::Path;

use common::{csv_table as table, ok_stdout, path_str};

#[test]
fn the_glass_shear_wave_measures_the_predicted_coefficient_and_the_set_nu() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (cache, results) = (dir.path().join("cache"), dir.path().join("results"));
    let study = Path::new(env!("CARGO_MANIFEST_DIR")).join("../studies/viscosity-calibration.yaml");
    let args = [
        "run",
        path_str(&study),
        "--cache",
        path_str(&cache),
        "--results",
        path_str(&results),
        "--set",
        "grid.lattice=[cubic]",
        "--set",
        "grid.kernel=[quintic]",
        "--set",
        "grid.resolution=[16]",
        "--set",
        "grid.viscosity.alpha=[0, 1, 0]",
        "--set",
        "grid.viscosity.nu=[0, 0, 0.002]",
        "--set",
        "name=viscosity-quintic16",
    ];
    ok_stdout(&args);
    let out = results.join("viscosity-quintic16");
    let csv = std::fs::read_to_string(out.join("summary.csv")).expect("summary.csv");
    let rows = table(&csv);
    assert_eq!(rows.len(), 3, "{csv}");
    let get = |r: &std::collections::HashMap<String, String>, c: &str| -> Option<f64> {
        r.get(c).and_then(|v| v.parse().ok())
    };
    let row = |alpha: f64, nu: f64| {
        rows.iter()
            .find(|r| get(r, "alpha") == Some(alpha) && get(r, "nu_set") == Some(nu))
            .unwrap_or_else(|| panic!("no alpha {alpha} nu {nu} row: {csv}"))
    };
    let (base, av, ns) = (row(0.0, 0.0), row(1.0, 0.0), row(0.0, 0.002));
    for r in [base, av, ns] {
        assert_eq!(r["kernel"], "quintic", "{csv}");
        assert_eq!(r["nx"], "16", "{csv}");
    }
    // The baseline measures itself: nothing left, no coefficient at alpha 0.
    assert_eq!(get(base, "nu_measured"), Some(0.0), "{csv}");
    assert_eq!(base["nu_coefficient"], "", "{csv}");
    let coefficient = get(av, "nu_coefficient").expect("a coefficient");
    let nu = get(ns, "nu_measured").expect("an explicit nu");
    println!("quintic 16^3 lattice: nu / (alpha cs h) = {coefficient}, explicit nu = {nu}");
    // The damped-oscillator fit (pipeline/src/shear_wave.rs) gave 0.0696 (-5.0%) and 1.92e-3
    // (-3.9%) here; the engine's log-linear fit of the same set-up, the alpha-0 run's slope
    // subtracted, 0.0744-0.0754 and 2.06e-3 (docs/physics.md 9.2): the lattice's rigidity
    // biases one of the two by a few per cent. 5% is the bound for the explicit nu;
    // 8% for the coefficient leaves room for that and for the terms the prediction leaves out
    // (the beta term, ~1% at A = 0.01), but not for a factor such as the approaching-only 1/2
    // (100%) or another kernel's av_factor (>= 20%).
    assert!(
        (coefficient / 0.0733 - 1.0).abs() < 0.08,
        "nu / (alpha cs h) {coefficient}: {csv}"
    );
    assert!((nu / 2e-3 - 1.0).abs() < 0.05, "explicit nu {nu}: {csv}");
    let md = std::fs::read_to_string(out.join("report.md")).expect("report.md");
    assert!(md.contains("## Viscosity from the shear wave"), "{md}");
    assert!(md.contains("| quintic | cubic | 16 | 1 |"), "{md}");
}
