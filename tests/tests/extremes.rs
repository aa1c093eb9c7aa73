//! The cheap points of `studies/extremes.yaml` (the same cases at nx 8): every one finishes,
//! with momentum conserved to round-off and, in the adiabatic gas, the energy budget closed to
//! the integrator's accuracy, except eta 2.5, whose kernel support (2 eta / nx = 0.625) exceeds
//! half the box at nx 8 and which fails at step 0 with that diagnosis. A setting that starts
//! failing here is a finding to look at, not a tolerance to widen.

mod common;

/// extremes.yaml at nx 8 (the nx 64 case is left to the study itself).
const STUDY: &str = "name: extremes8\nbase:\n  resolution: 8\n  kernel: cubic\n  \
    viscosity: { switch: morris-monaghan, alpha_min: 0.05 }\n  mach: 0.3\n  time: { end: 0.2 }\n\
    grid:\n  viscosity.switch: [morris-monaghan, cullen-dehnen]\n  \
    eos: [{ kind: adiabatic, gamma: 1.6667 }, { kind: isothermal, cs: 1.0 }]\n  \
    mach:                [0.3,  0.3,  0.01, 10,   0.3,  0.3,  0.3,  10,   0.01]\n  \
    viscosity.alpha_min: [0.05, 0,    0.05, 0.05, 0.05, 0.05, 0.05, 0,    0]\n  \
    timestep.courant:    [0.3,  0.3,  0.3,  0.3,  0.9,  0.3,  0.3,  0.9,  0.9]\n  \
    eta:                 [1.2,  1.2,  1.2,  1.2,  1.2,  0.81, 2.5,  1.2,  1.2]\n\
    zip:\n  - [eta, mach, timestep.courant, viscosity.alpha_min]\n\
    analysis:\n  spectra: { from: 0.1, to: 0.2, every: 0.1, fields: [velocity] }\n\
    report: [summary]\n";

#[test]
fn every_extreme_point_finishes_conserving_what_it_must() {
    let dir = tempfile::tempdir().expect("temp dir");
    let study = dir.path().join("extremes8.yaml");
    std::fs::write(&study, STUDY).expect("study");
    let (cache, results) = (dir.path().join("cache"), dir.path().join("results"));
    let out = common::reynolds(&common::run_in(&cache, &results, &study));
    let (stdout, err) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(stdout.contains("(32 of 36 points)"), "{stdout}");
    assert!(err.contains("error: 4 task(s) failed"), "{err}");
    let failures: Vec<&str> = err
        .lines()
        .filter(|l| l.starts_with("  simulate "))
        .collect();
    assert_eq!(failures.len(), 4, "{err}");
    for f in failures {
        assert!(f.contains("_eta2.5_"), "only eta 2.5 fails: {f}");
        assert!(f.contains("step 0: kernel support of particle"), "{f}");
        assert!(f.contains("exceeds half the smallest box side"), "{f}");
    }
    let csv = std::fs::read_to_string(results.join("extremes8/summary.csv")).expect("summary");
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).expect(name);
    let (point, dp, de) = (col("point"), col("momentum_error"), col("energy_error"));
    let mut adiabatic = 0;
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        let id = f[point];
        // Pair forces are antisymmetric to the last bit: only the sums' round-off (~1e-16 seen
        // on every point) moves the momentum; a force evaluated differently from the two sides
        // would show at 1e-6 or more.
        let momentum: f64 = f[dp]
            .parse()
            .unwrap_or_else(|_| panic!("{id}: momentum_error"));
        assert!(momentum < 1e-13, "{id}: momentum error {momentum}");
        if id.contains("adiabatic") {
            adiabatic += 1;
            // The leapfrog's energy error grows as dt^2: seen at most 1.3e-4 at Courant 0.3 and
            // 4.1e-3 at 0.9 (Mach 10, alpha_min 0); the bounds leave a factor of 2.5 to 8.
            let energy: f64 = f[de]
                .parse()
                .unwrap_or_else(|_| panic!("{id}: energy_error"));
            let bound = if id.contains("courant0.9") {
                1e-2
            } else {
                1e-3
            };
            assert!(
                energy < bound,
                "{id}: energy error {energy} (bound {bound})"
            );
        } else {
            assert!(
                f[de].is_empty(),
                "{id}: the isothermal budget is not closed: {line}"
            );
        }
    }
    assert_eq!(adiabatic, 16);
}
